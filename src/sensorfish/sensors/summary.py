"""A summary of one recording: duration, rate, channel ranges, saturation and time faults."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping

import numpy as np

from .recording import (
    FLAG_ACCEL_SATURATED,
    FLAG_DUPLICATE_TIME,
    FLAG_GAP_BEFORE,
    FLAG_GYRO_SATURATED,
    FLAG_NAN,
    FLAG_NON_MONOTONIC,
    FLAG_PRESSURE_SATURATED,
    Recording,
)


@dataclass(frozen=True)
class ChannelRange:
    minimum: float  # SI; NaN when the channel has no finite sample
    maximum: float
    mean: float


@dataclass(frozen=True)
class Gap:
    after_time_s: float  # the last timestamp before the gap
    duration_s: float  # the interval, s (longer than 1.5 nominal sample periods)


@dataclass(frozen=True)
class SteadySpan:
    """A span in which the IMU reads steady: no turning and no change of specific force."""

    t_start: float  # s, first sample of the span
    t_end: float  # s, last sample of the span


@dataclass(frozen=True)
class RecordingSummary:
    n_samples: int
    duration_s: float  # last minus first finite timestamp
    sample_rate_hz: float  # nominal (header) rate
    measured_rate_hz: float  # from the median positive timestamp step; NaN if none
    ranges: Mapping[str, ChannelRange]  # accel_x ... temperature, mag_x ...: SI units
    saturated_samples: Mapping[str, int]  # accel, gyro, pressure
    gap_count: int
    largest_gap_s: float
    missing_time_s: float  # total time in gaps beyond one nominal period each
    gaps: tuple[Gap, ...]  # the first few, in time order
    duplicate_time_samples: int
    non_monotonic_samples: int
    nan_samples: int
    metadata: Mapping[str, str]
    steady_spans: tuple[SteadySpan, ...] = ()  # steady_spans(): a hold before release, a drift at constant velocity


def _range(values: np.ndarray) -> ChannelRange:
    finite = values[np.isfinite(values)]
    if finite.size == 0:
        return ChannelRange(float("nan"), float("nan"), float("nan"))
    return ChannelRange(float(finite.min()), float(finite.max()), float(finite.mean()))


def steady_spans(rec: Recording, min_duration_s: float = 0.25, block_s: float = 0.008,
                 max_rate_change: float = 0.05, max_force_change: float = 1.5,
                 max_gyro_bias: float = 0.1) -> tuple[SteadySpan, ...]:
    """Spans of at least ``min_duration_s`` over which every ``block_s`` mean of the gyro stays within
    ``max_rate_change`` (rad/s) and of the accelerometer within ``max_force_change`` (m/s^2) of the
    span's first block, per axis, with no flagged sample, that first block's gyro mean within
    ``max_gyro_bias`` (rad/s; a MEMS gyro's bias, not a turn) of zero.

    The IMU cannot tell rest from uniform motion, so a span is a hold (the probe in its release
    pipe, where the gyro bias and the release time come from) or a drift at constant velocity
    (the tailrace); the end of a hold that the passage follows is the release time
    (``sensorfish reconstruct --release-time``). Relative to the span's own start, not to zero,
    so that a gyro bias of a few deg/s and gravity in any axis read as steady. 8 ms means: single
    samples' noise would break a hold, a turn of a few milliseconds still shows. The defaults are
    about 6 sigma of such a mean for the Sensor Fish (0.8 m/s^2 and 0.008 rad/s a sample, 16
    samples) and well below what a release does within 8 ms (several m/s^2, tenths of a rad/s).
    """
    n = max(1, int(round(block_s * rec.sample_rate_hz)))
    blocks = rec.n_samples // n
    if blocks == 0:
        return ()
    usable = blocks * n
    gyro = rec.gyro[:usable].reshape(blocks, n, 3).mean(axis=1)
    accel = rec.accel[:usable].reshape(blocks, n, 3).mean(axis=1)
    clean = ~np.any(rec.flags[:usable].reshape(blocks, n) != 0, axis=1)
    clean &= np.all(np.isfinite(gyro), axis=1) & np.all(np.isfinite(accel), axis=1)
    spans, start = [], None

    def close(last):
        if start is not None and rec.time_s[last * n + n - 1] - rec.time_s[start * n] >= min_duration_s:
            spans.append(SteadySpan(float(rec.time_s[start * n]), float(rec.time_s[last * n + n - 1])))

    for b in range(blocks):
        if start is not None and clean[b] and np.all(np.abs(gyro[b] - gyro[start]) <= max_rate_change) and np.all(
                np.abs(accel[b] - accel[start]) <= max_force_change):
            continue
        close(b - 1)
        start = b if clean[b] and np.all(np.abs(gyro[b]) <= max_gyro_bias) else None
    close(blocks - 1)
    return tuple(spans)


def hold_before_release(rec: Recording, spans: tuple[SteadySpan, ...] | None = None) -> SteadySpan | None:
    """The first steady span (:func:`steady_spans`) that the recording goes on after by more than
    0.1 s: the probe held (in its release pipe) until it was released at ``t_end``; None if none."""
    spans = steady_spans(rec) if spans is None else spans
    end = float(np.nanmax(rec.time_s)) if rec.n_samples else 0.0
    return next((span for span in spans if span.t_end < end - 0.1), None)


def summarise_recording(rec: Recording, max_gaps_listed: int = 20) -> RecordingSummary:
    """Summarise ``rec``; gaps are the samples carrying FLAG_GAP_BEFORE."""
    time_s = rec.time_s
    finite_time = time_s[np.isfinite(time_s)]
    duration = float(finite_time.max() - finite_time.min()) if finite_time.size else 0.0
    steps = np.diff(finite_time)
    positive = steps[steps > 0]
    measured = 1.0 / float(np.median(positive)) if positive.size else float("nan")

    channels = {f"accel_{a}": rec.accel[:, i] for i, a in enumerate("xyz")}
    channels.update({f"gyro_{a}": rec.gyro[:, i] for i, a in enumerate("xyz")})
    channels["pressure"] = rec.pressure
    channels["temperature"] = rec.temperature
    if rec.magnetometer is not None:
        channels.update({f"mag_{a}": rec.magnetometer[:, i] for i, a in enumerate("xyz")})

    gap_index = np.flatnonzero(rec.flags & FLAG_GAP_BEFORE)
    latest_before = np.fmax.accumulate(time_s)
    gap_sizes = time_s[gap_index] - latest_before[gap_index - 1] if gap_index.size else np.empty(0)
    period = 1.0 / rec.sample_rate_hz
    gaps = tuple(
        Gap(float(latest_before[i - 1]), float(size)) for i, size in zip(gap_index[:max_gaps_listed], gap_sizes)
    )
    return RecordingSummary(
        n_samples=rec.n_samples,
        duration_s=duration,
        sample_rate_hz=rec.sample_rate_hz,
        measured_rate_hz=measured,
        ranges={name: _range(values) for name, values in channels.items()},
        saturated_samples={
            "accel": rec.count(FLAG_ACCEL_SATURATED),
            "gyro": rec.count(FLAG_GYRO_SATURATED),
            "pressure": rec.count(FLAG_PRESSURE_SATURATED),
        },
        gap_count=int(gap_index.size),
        largest_gap_s=float(gap_sizes.max()) if gap_sizes.size else 0.0,
        missing_time_s=float(np.sum(gap_sizes - period)) if gap_sizes.size else 0.0,
        gaps=gaps,
        duplicate_time_samples=rec.count(FLAG_DUPLICATE_TIME),
        non_monotonic_samples=rec.count(FLAG_NON_MONOTONIC),
        nan_samples=rec.count(FLAG_NAN),
        metadata=dict(rec.metadata),
        steady_spans=steady_spans(rec),
    )
