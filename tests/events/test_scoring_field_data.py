"""Issue-7 targets on the shipped synthetic deployments (field_data/), and the scoring rules
for truth events the instrument cannot resolve."""

import dataclasses
import math
from pathlib import Path

import pytest

from sensorfish.events import EventConfig, detect_events, score_events
from sensorfish.events.records import Event
from sensorfish.events.scoring import ScoredTruthEvent, read_truth_csv
from sensorfish.sensors import deployment
from sensorfish.sensors.recording import read_recording

FIELD_DATA = Path(__file__).resolve().parents[2] / "field_data"
DEPLOYMENTS = sorted(p for p in FIELD_DATA.iterdir() if (p / "recording.csv").exists())


def _shifted(event, offset):
    return dataclasses.replace(event, t_start=event.t_start + offset, t_end=event.t_end + offset,
                               t_peak=event.t_peak + offset)


@pytest.fixture(scope="module")
def pooled():
    detected, truth, offset = [], [], 0.0
    for directory in DEPLOYMENTS:
        recording = read_recording(directory / "recording.h5")
        detected += [_shifted(e, offset) for e in detect_events(recording)]
        truth += [_shifted(e, offset) for e in read_truth_csv(directory / "truth_events.csv")]
        offset += float(recording.time_s[-1]) + 100.0
    return score_events(detected, truth)


def test_field_data_is_there():
    assert len(DEPLOYMENTS) == 8


def test_strike_targets(pooled):
    strike = pooled.by_kind("strike")
    assert strike.n_true >= 6
    assert strike.precision >= 0.95 and strike.recall >= 0.95
    assert strike.max_abs_peak_error_s <= 0.002
    assert strike.peak_accel_within_tolerance_or_flagged == 1.0


def test_shear_and_nadir_targets(pooled):
    shear = pooled.by_kind("shear")
    assert shear.precision >= 0.9 and shear.recall >= 0.9
    nadir = pooled.by_kind("pressure_nadir")
    assert nadir.precision == 1.0 and nadir.recall == 1.0


def test_scrape_target(pooled):
    """Two resolvable scrapes in field_data since the truth rule asks for the detector's minimum
    duration (a third, 12 ms behind the strike that opens it, is ``too_short``)."""
    scrape = pooled.by_kind("scrape")
    assert scrape.n_true >= 2
    assert scrape.precision >= 0.9 and scrape.recall >= 0.9


def test_not_expected_truth_is_counted_not_dropped(pooled):
    strike = pooled.by_kind("strike")
    hidden = sum(1 for d in DEPLOYMENTS for e in read_truth_csv(d / "truth_events.csv")
                 if e.kind == "strike" and not e.resolvable)
    assert strike.n_not_expected == hidden > 0


def test_resolvability_rule_uses_the_detector_defaults():
    config = EventConfig()
    assert deployment.STRIKE_THRESHOLD_G == config.strike_threshold_g
    assert deployment.STRIKE_ISOLATION_RATIO == config.strike_isolation_ratio
    assert deployment.STRIKE_MIN_PROMINENCE_G == config.strike_min_prominence_g
    assert deployment.STRIKE_MIN_SEPARATION_S == config.strike_min_separation_s
    assert deployment.STRIKE_BACKGROUND_WINDOW_S == config.strike_background_window_s
    assert deployment.HIGHPASS_WINDOW_S == config.highpass_window_s
    assert deployment.SCRAPE_ROUGHNESS_THRESHOLD_G == config.scrape_roughness_threshold_g
    assert deployment.SCRAPE_MIN_DURATION_S == config.scrape_min_duration_s


def _strike(t_peak):
    return Event(kind="strike", t_start=t_peak - 0.001, t_end=t_peak + 0.001, t_peak=t_peak, peak_accel_g=50.0,
                 peak_rate_dps=0.0, severity="medium")


def test_detections_of_not_expected_truth_are_neither_hits_nor_false_alarms():
    truth = [ScoredTruthEvent("strike", 1.0, 1.0, 1.0, 50.0),
             ScoredTruthEvent("strike", 2.0, 2.0, 2.0, 50.0, resolvable=False),
             ScoredTruthEvent("strike", 3.0, 3.0, 3.0, 50.0, resolvable=False)]
    detected = [_strike(1.001), _strike(2.001), _strike(5.0)]
    score = score_events(detected, truth).by_kind("strike")
    assert (score.n_true, score.true_positives, score.n_detected) == (1, 1, 2)
    assert score.false_positives == 1 and score.false_negatives == 0  # the one at 5 s
    assert score.n_not_expected == 2 and score.detected_not_expected == 1
    assert math.isclose(score.precision, 0.5) and score.recall == 1.0


def test_resolvable_column_is_read(tmp_path):
    path = tmp_path / "truth.csv"
    path.write_text("kind,t_start,t_end,t_peak,peak_accel_g,resolvable\n"
                    "strike,1,1,1,30,True\nstrike,2,2,2,30,False\nstrike,3,3,3,30,\n")
    assert [e.resolvable for e in read_truth_csv(path)] == [True, False, True]
    path.write_text("kind,t_start,t_end,resolvable\nstrike,1,1,maybe\n")
    from sensorfish.errors import InputError
    with pytest.raises(InputError, match="resolvable"):
        read_truth_csv(path)
