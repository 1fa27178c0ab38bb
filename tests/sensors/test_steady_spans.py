"""Steady spans of a recording (a hold before release, a uniform drift): found where the truth is steady."""

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from sensorfish.cli.main import main
from sensorfish.sensors.recording import FLAG_NAN, Recording, read_recording
from sensorfish.sensors.summary import steady_spans

REPO = Path(__file__).resolve().parents[2]
RATE = 2048.0


def _truth_steady_intervals(path, min_duration_s=0.25):
    """Intervals in which the truth neither turns nor changes its specific force."""
    truth = pd.read_csv(path, comment="#")
    omega = truth[["p", "q", "r"]].to_numpy()
    force = truth[["accel_x_g", "accel_y_g", "accel_z_g"]].to_numpy()
    time_s = truth["time_s"].to_numpy()
    quiet = np.all(np.abs(omega) < 1e-9, axis=1)
    quiet[1:] &= np.all(np.abs(np.diff(force, axis=0)) < 1e-9, axis=1)
    intervals, start = [], None
    for i, q in enumerate(np.append(quiet, False)):
        if q and start is None:
            start = i
        elif not q and start is not None:
            if time_s[i - 1] - time_s[start] >= min_duration_s:
                intervals.append((time_s[start], time_s[i - 1]))
            start = None
    return intervals


@pytest.mark.parametrize("name", ["kaplan_clean", "strong_shear", "spillway_plunge", "kaplan_strike"])
def test_the_spans_are_where_the_truth_is_steady(name):
    """The pipe hold (and the tailrace drift, where the device left through an outlet) of the
    bundled deployments, to within two 8 ms blocks of the truth's own."""
    spans = steady_spans(read_recording(REPO / "field_data" / name / "recording.h5"))
    expected = _truth_steady_intervals(REPO / "field_data" / name / "truth.csv")
    assert len(expected) >= 1
    assert len(spans) == len(expected)
    for span, (start, end) in zip(spans, expected):
        assert abs(span.t_start - start) < 0.016 and abs(span.t_end - end) < 0.016


def _held(duration_s, seed=0, gravity_axis=(0.3, -0.5, 0.81)):
    """A probe at rest with the Sensor Fish's noise, a gyro bias of 2 deg/s and gravity along an
    arbitrary body axis."""
    rng = np.random.default_rng(seed)
    n = int(duration_s * RATE)
    g = 9.81 * np.asarray(gravity_axis) / np.linalg.norm(gravity_axis)
    accel = g + 0.8 * rng.standard_normal((n, 3))
    gyro = np.array([0.035, -0.02, 0.01]) + 0.008 * rng.standard_normal((n, 3))
    return accel, gyro


def _recording(accel, gyro, flags=None):
    n = accel.shape[0]
    return Recording(time_s=np.arange(n) / RATE, accel=accel, gyro=gyro, pressure=np.full(n, 1.5e5),
                     temperature=np.full(n, 288.0), flags=np.zeros(n, np.uint16) if flags is None else flags,
                     sample_rate_hz=RATE, metadata={})


def test_a_brief_turn_or_a_flagged_sample_splits_a_hold_and_short_spans_are_left_out():
    accel, gyro = _held(2.0)
    turn = slice(int(0.8 * RATE), int(0.82 * RATE))  # 20 ms at 0.3 rad/s: a 0.3 deg nudge
    gyro[turn, 2] += 0.3
    spans = steady_spans(_recording(accel, gyro))
    assert len(spans) == 2
    assert spans[0].t_start == 0.0 and abs(spans[0].t_end - 0.8) < 0.009
    assert abs(spans[1].t_start - 0.82) < 0.009 and abs(spans[1].t_end - 2.0) < 0.002
    flags = np.zeros(accel.shape[0], np.uint16)
    flags[int(1.9 * RATE)] = FLAG_NAN
    spans = steady_spans(_recording(*_held(2.0), flags=flags))
    assert len(spans) == 1 and abs(spans[0].t_end - 1.9) < 0.009  # the 0.1 s after the flag is too short


def test_a_release_shows_within_a_block():
    """Held, then pulled by the flow at 3 m/s^2 and turning at 0.2 rad/s: the span ends within 8 ms."""
    accel, gyro = _held(1.5)
    moving = slice(int(1.0 * RATE), None)
    accel[moving, 0] += 3.0
    gyro[moving, 1] += 0.2
    spans = steady_spans(_recording(accel, gyro))
    assert len(spans) == 1 and 0.992 <= spans[0].t_end < 1.0


def test_recording_info_reports_the_hold_and_its_end(capsys):
    path = str(REPO / "field_data" / "kaplan_clean" / "recording.h5")
    assert main(["recording", "info", path]) == 0
    text = capsys.readouterr().out
    assert "a hold before release ends at 1.000 s" in text
    assert main(["recording", "info", path, "--json"]) == 0
    spans = json.loads(capsys.readouterr().out)["steady_spans"]
    # the hold, and no tailrace span: the probe leaves the runner turning and spins down there
    expected = _truth_steady_intervals(REPO / "field_data" / "kaplan_clean" / "truth.csv")
    assert len(spans) == len(expected) == 1 and spans[0]["t_start_s"] == 0.0


def test_reconstruct_is_released_at_the_end_of_the_hold_by_default(tmp_path, capsys):
    """`kaplan_clean` is held in its pipe for the first second: without --release-time the
    reconstruction starts at the hold's end, as the bench's explicit 1.0 s does, and is as accurate."""
    from sensorfish.estimation import read_truth_csv

    name = REPO / "field_data" / "kaplan_clean"
    truth = read_truth_csv(name / "truth.csv")
    release = truth.position[np.searchsorted(truth.time_s, 1.0)]
    out = tmp_path / "o"
    assert main(["reconstruct", str(name / "recording.h5"), "--field", str(REPO / "cfd_fields" / "kaplan.h5"),
                 "--release", *map(str, release), "--field-time-offset", "-1.0", "--model-error-scales", "0.0625",
                 "--truth", str(name / "truth.csv"), "--out", str(out)]) == 0
    assert "released at 0.9995 s, the end of the hold 0.000-1.000 s" in capsys.readouterr().out
    metrics = json.loads((out / "metrics.json").read_text())["smoothed"]
    assert metrics["position_rmse_m"] < 0.03 and metrics["attitude_rmse_deg"] < 1.5
    trajectory = pd.read_csv(out / "trajectory.csv")
    assert abs(trajectory["time_s"].iloc[0] - 0.9995) < 1e-3
