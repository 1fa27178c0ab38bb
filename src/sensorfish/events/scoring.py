"""Score detected events against ground truth: precision, recall and timing per class.

Truth CSV layout (header row required, ``#`` lines are comments, column order free)::

    kind,t_start,t_end,t_peak,peak_accel_g
    strike,12.3040,12.3070,12.3055,84.2
    scrape,20.100,20.350,,
    shear,31.00,31.40,31.20,
    pressure_nadir,40.2,41.0,40.5,

``kind``, ``t_start`` and ``t_end`` (s) are required; ``t_peak`` (s) and ``peak_accel_g``
are optional and may be left empty. An optional ``resolvable`` column (``True``/``False``,
empty = True) marks truth events the instrument cannot resolve (the synthetic
deployments' rule, ``sensorfish.sensors.deployment``): they are **not expected**.

Not-expected truth events never count as false negatives; after the assignment against
the expected ones, a leftover detection that can match a not-expected event of its kind
(same rule) is counted as ``detected_not_expected`` instead of a false positive. Both
counts are reported per class, so nothing is dropped silently.

Matching rule (one-to-one, per class): a detection and a truth event of the same kind
*can* match when

* for the kinds in ``peak_matched_kinds`` (default: strike), when the truth has a peak
  time: ``|t_peak(det) - t_peak(true)| <= peak_tolerance_s``;
* otherwise (scrape, shear, pressure nadir, or no true peak time): when their intervals,
  each widened by ``interval_tolerance_s``, overlap.

Among the pairs that can match, the assignment minimising the total
``|t_peak(det) - t_peak(true)|`` (interval-centre distance when a peak time is missing)
is taken (Hungarian algorithm), so each event matches at most once. Unmatched detections
are false positives, unmatched truth events false negatives. The confusion matrix is the
same assignment done ignoring kind: each truth event against the kind of the detection it
pairs with, or ``"missed"``.
"""

from __future__ import annotations

import csv
import dataclasses
import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.optimize import linear_sum_assignment

from ..errors import InputError
from ..io_utils import atomic_path, read_csv_rows
from .records import EVENT_KINDS, Event, event_from_json_dict
from .synthetic import TruthEvent


@dataclass(frozen=True)
class ScoredTruthEvent(TruthEvent):
    """A truth event with its resolvability (False: the instrument cannot resolve it)."""

    resolvable: bool = True


def is_expected(event) -> bool:
    return bool(getattr(event, "resolvable", True))


@dataclass(frozen=True)
class ScoringConfig:
    peak_tolerance_s: float = 0.010
    interval_tolerance_s: float = 0.020
    peak_accel_tolerance: float = 0.05  # relative, for the strike peak-acceleration target
    peak_matched_kinds: tuple[str, ...] = ("strike",)


@dataclass(frozen=True)
class ClassScore:
    kind: str
    n_true: int
    n_detected: int
    true_positives: int
    precision: float  # NaN when nothing was detected
    recall: float  # NaN when there was nothing to find
    mean_abs_peak_error_s: float
    max_abs_peak_error_s: float
    mean_abs_start_error_s: float
    mean_abs_end_error_s: float
    mean_abs_peak_accel_rel_error: float
    max_abs_peak_accel_rel_error: float
    peak_accel_within_tolerance_or_flagged: float  # fraction of matched events with a true peak
    n_not_expected: int = 0  # truth events marked not resolvable (not in n_true)
    detected_not_expected: int = 0  # detections matching one of them (not in n_detected)

    @property
    def false_positives(self) -> int:
        return self.n_detected - self.true_positives

    @property
    def false_negatives(self) -> int:
        return self.n_true - self.true_positives

    def to_json_dict(self) -> dict:
        data = {
            "kind": self.kind, "n_true": self.n_true, "n_detected": self.n_detected,
            "true_positives": self.true_positives, "false_positives": self.false_positives,
            "false_negatives": self.false_negatives,
            "n_not_expected": self.n_not_expected, "detected_not_expected": self.detected_not_expected,
        }
        for name in ("precision", "recall", "mean_abs_peak_error_s", "max_abs_peak_error_s",
                     "mean_abs_start_error_s", "mean_abs_end_error_s", "mean_abs_peak_accel_rel_error",
                     "max_abs_peak_accel_rel_error", "peak_accel_within_tolerance_or_flagged"):
            value = getattr(self, name)
            data[name] = None if not math.isfinite(value) else value
        return data


@dataclass(frozen=True)
class ScoreReport:
    classes: tuple[ClassScore, ...]
    confusion: dict = field(default_factory=dict)  # truth kind -> {detected kind | "missed": count}
    config: ScoringConfig = ScoringConfig()

    def by_kind(self, kind: str) -> ClassScore:
        for score in self.classes:
            if score.kind == kind:
                return score
        raise KeyError(kind)

    def to_json_dict(self) -> dict:
        return {
            "classes": {score.kind: score.to_json_dict() for score in self.classes},
            "confusion": self.confusion,
            "matching": {
                "peak_tolerance_s": self.config.peak_tolerance_s,
                "interval_tolerance_s": self.config.interval_tolerance_s,
                "peak_accel_tolerance": self.config.peak_accel_tolerance,
                "peak_matched_kinds": list(self.config.peak_matched_kinds),
            },
        }


def _can_match(det: Event, true: TruthEvent, config: ScoringConfig) -> bool:
    if true.kind in config.peak_matched_kinds and math.isfinite(true.t_peak) and math.isfinite(det.t_peak):
        return abs(det.t_peak - true.t_peak) <= config.peak_tolerance_s
    return _overlaps(det, true, config)


def _distance(det: Event, true: TruthEvent) -> float:
    if math.isfinite(true.t_peak) and math.isfinite(det.t_peak):
        return abs(det.t_peak - true.t_peak)
    return abs(0.5 * (det.t_start + det.t_end) - 0.5 * (true.t_start + true.t_end))


def match_events(detected, truth, config: ScoringConfig = ScoringConfig(), *, same_kind: bool = True):
    """One-to-one pairs ``(i_detected, i_truth)`` under the documented rule.

    With ``same_kind=False`` (confusion matrix) kinds are ignored and a pair may match by
    either criterion, since a misclassified strike and a scrape have different peak times.
    """
    if not detected or not truth:
        return []
    big = 1e9
    cost = np.full((len(detected), len(truth)), big)
    for i, det in enumerate(detected):
        for j, true in enumerate(truth):
            if same_kind:
                if det.kind != true.kind or not _can_match(det, true, config):
                    continue
            elif not (_can_match(det, true, config) or _overlaps(det, true, config)):
                continue
            cost[i, j] = _distance(det, true)
    rows, cols = linear_sum_assignment(cost)
    return [(int(i), int(j)) for i, j in zip(rows, cols) if cost[i, j] < big]


def _overlaps(det, true, config) -> bool:
    tol = config.interval_tolerance_s
    return det.t_start - tol <= true.t_end + tol and true.t_start - tol <= det.t_end + tol


def score_events(detected, truth, config: ScoringConfig = ScoringConfig(), kinds=None) -> ScoreReport:
    """Per-class precision, recall and timing errors, and the cross-class confusion."""
    detected = list(detected)
    truth = list(truth)
    if kinds is None:
        present = {e.kind for e in detected} | {e.kind for e in truth}
        kinds = [kind for kind in EVENT_KINDS if kind in present]
    classes = []
    for kind in kinds:
        det_k = [e for e in detected if e.kind == kind]
        true_k = [e for e in truth if e.kind == kind and is_expected(e)]
        hidden_k = [e for e in truth if e.kind == kind and not is_expected(e)]
        pairs = match_events(det_k, true_k, config)
        paired = {i for i, _ in pairs}
        leftover = [e for i, e in enumerate(det_k) if i not in paired]
        explained = {i for i, _ in match_events(leftover, hidden_k, config)}
        kept = [e for i, e in enumerate(leftover) if i not in explained]
        matched = [det_k[i] for i, _ in pairs]
        pairs = [(k, j) for k, (_, j) in enumerate(pairs)]
        score = _class_score(kind, matched + kept, true_k, pairs, config)
        classes.append(dataclasses.replace(score, n_not_expected=len(hidden_k), detected_not_expected=len(explained)))
    confusion: dict = {}
    pairs = match_events(detected, truth, config, same_kind=False)
    paired = {j: i for i, j in pairs}
    for j, true in enumerate(truth):
        row = confusion.setdefault(true.kind, {})
        label = detected[paired[j]].kind if j in paired else "missed"
        row[label] = row.get(label, 0) + 1
    return ScoreReport(tuple(classes), confusion, config)


def _mean(values):
    return float(np.mean(values)) if len(values) else math.nan


def _max(values):
    return float(np.max(values)) if len(values) else math.nan


def _class_score(kind, detected, truth, pairs, config) -> ClassScore:
    peak_errors, start_errors, end_errors, accel_errors, accel_ok = [], [], [], [], []
    for i, j in pairs:
        det, true = detected[i], truth[j]
        if math.isfinite(true.t_peak):
            peak_errors.append(abs(det.t_peak - true.t_peak))
        start_errors.append(abs(det.t_start - true.t_start))
        end_errors.append(abs(det.t_end - true.t_end))
        if math.isfinite(true.peak_accel_g) and true.peak_accel_g > 0:
            rel = abs(det.peak_accel_g - true.peak_accel_g) / true.peak_accel_g
            accel_errors.append(rel)
            accel_ok.append(rel <= config.peak_accel_tolerance or det.saturated)
    tp = len(pairs)
    return ClassScore(
        kind=kind, n_true=len(truth), n_detected=len(detected), true_positives=tp,
        precision=tp / len(detected) if detected else math.nan,
        recall=tp / len(truth) if truth else math.nan,
        mean_abs_peak_error_s=_mean(peak_errors), max_abs_peak_error_s=_max(peak_errors),
        mean_abs_start_error_s=_mean(start_errors), mean_abs_end_error_s=_mean(end_errors),
        mean_abs_peak_accel_rel_error=_mean(accel_errors), max_abs_peak_accel_rel_error=_max(accel_errors),
        peak_accel_within_tolerance_or_flagged=_mean(accel_ok),
    )


def read_truth_csv(path) -> list[TruthEvent]:
    """Read a truth CSV (layout in the module docstring); errors name the line and column."""
    header, rows = read_csv_rows(path, ("kind", "t_start", "t_end"), "truth event file")
    events = []
    for number, row in rows:
        if len(row) != len(header):
            raise InputError(f"{path}: line {number}: {len(row)} fields, header has {len(header)}")
        record = dict(zip(header, row))
        kind = record["kind"]
        if kind not in EVENT_KINDS:
            raise InputError(f"{path}: line {number}, column 'kind': unknown kind {kind!r} "
                             f"(expected one of {', '.join(EVENT_KINDS)})")
        values = {}
        for column in ("t_start", "t_end", "t_peak", "peak_accel_g"):
            text = record.get(column, "")
            if text == "":
                if column in ("t_start", "t_end"):
                    raise InputError(f"{path}: line {number}, column {column!r}: value required")
                values[column] = math.nan
                continue
            try:
                values[column] = float(text)
            except ValueError:
                raise InputError(f"{path}: line {number}, column {column!r}: not a number: {text!r}") from None
        if values["t_end"] < values["t_start"]:
            raise InputError(f"{path}: line {number}: t_end < t_start")
        flag = record.get("resolvable", "").lower()
        if flag not in ("", "true", "false", "1", "0"):
            raise InputError(f"{path}: line {number}, column 'resolvable': expected True or False, got {flag!r}")
        events.append(ScoredTruthEvent(kind, values["t_start"], values["t_end"], values["t_peak"],
                                       values["peak_accel_g"], resolvable=flag not in ("false", "0")))
    return events


def write_truth_csv(path, truth) -> None:
    with atomic_path(path) as tmp, open(tmp, "w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["kind", "t_start", "t_end", "t_peak", "peak_accel_g"])
        for event in truth:
            writer.writerow([event.kind, repr(event.t_start), repr(event.t_end),
                             "" if not math.isfinite(event.t_peak) else repr(event.t_peak),
                             "" if not math.isfinite(event.peak_accel_g) else repr(event.peak_accel_g)])


def read_events_json(path) -> list[Event]:
    """Read the output of ``sensorfish events --json`` (a list of event objects)."""
    path = Path(path)
    try:
        data = json.loads(path.read_text())
    except json.JSONDecodeError as error:
        raise InputError(f"{path}: not valid JSON: line {error.lineno}, column {error.colno}: {error.msg}") from None
    if isinstance(data, dict) and "events" in data:
        data = data["events"]
    if not isinstance(data, list):
        raise InputError(f"{path}: expected a JSON list of events")
    return [event_from_json_dict(item, source=f"{path}: event {index}") for index, item in enumerate(data)]


__all__ = ["ScoredTruthEvent", "is_expected", "ScoringConfig", "ClassScore", "ScoreReport", "match_events", "score_events",
           "read_truth_csv", "write_truth_csv", "read_events_json"]
