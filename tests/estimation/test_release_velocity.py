"""A velocity known at release (an injection pipe's exit) replaces the model's flow as the start.

``strong_shear`` is released with 0.30 m/s of slip across the shear layer; the filter's default
start (the flow, 0.05 m/s of slip) cannot see it in 0.36 s and stays 0.2 m/s off throughout.
"""

from pathlib import Path

import numpy as np
import pytest

from sensorfish.cli.main import main
from sensorfish.errors import InputError
from sensorfish.estimation import read_truth_csv, reconstruct
from sensorfish.estimation.output import evaluate
from sensorfish.fields.native import load_field
from sensorfish.fields.sampling import sample_flow
from sensorfish.sensors.recording import read_recording

REPO = Path(__file__).resolve().parents[2]
SHEAR = REPO / "field_data" / "strong_shear"
SHEAR_FIELD = REPO / "field_data" / "scenarios" / "shear_layer.h5"


@pytest.fixture(scope="module")
def shear():
    recording = read_recording(SHEAR / "recording.h5")
    truth = read_truth_csv(SHEAR / "truth.csv")
    field = load_field(SHEAR_FIELD).to_flow_field()
    index = np.searchsorted(truth.time_s, 1.0)
    return recording, truth, field, truth.position[index], truth.velocity_inertial()[index]


def _run(shear, **options):
    recording, truth, field, release, _ = shear
    rec = reconstruct(recording, field, release, release_time=1.0, field_time_offset=-1.0, baselines=False, **options)
    return rec, evaluate(rec, truth)["smoothed"]


def test_the_release_slip_is_what_the_default_start_misses(shear):
    _, _, field, release, velocity = shear
    flow = np.empty(64)
    assert sample_flow(field, np.ascontiguousarray(release), 0.0, flow) == 0
    assert np.linalg.norm(velocity - flow[:3]) == pytest.approx(0.30, abs=0.01)


def test_a_known_release_velocity_is_used_and_helps(shear):
    velocity = shear[4]
    default, default_metrics = _run(shear)
    known, known_metrics = _run(shear, release_velocity=tuple(velocity), release_velocity_sigma_m_s=0.1)
    # measured: velocity 0.218 -> 0.015 m/s, position 0.049 -> 0.008 m
    assert default_metrics["velocity_rmse_m_s"] > 0.15
    assert known_metrics["velocity_rmse_m_s"] < 0.05
    assert known_metrics["position_rmse_m"] < 0.5 * default_metrics["position_rmse_m"]
    # the filter starts from it (the default from the flow, 0.3 m/s away)
    assert np.linalg.norm(known.filtered.velocity_inertial()[0] - velocity) < 0.05
    assert np.linalg.norm(default.filtered.velocity_inertial()[0] - velocity) > 0.2


def test_a_wrong_release_velocity_within_its_sigma_is_recovered_from(shear):
    velocity = shear[4] + np.array([0.15, 0.0, 0.0])  # 1.5 sigma off
    _, metrics = _run(shear, release_velocity=tuple(velocity), release_velocity_sigma_m_s=0.1)
    # measured 0.11 m/s: not worse than the default start's 0.218
    assert metrics["velocity_rmse_m_s"] < 0.15


@pytest.mark.parametrize("options, match", [
    ({"release_velocity": (1.0, float("nan"), 0.0)}, "release velocity"),
    ({"release_velocity": (1.0, 0.0)}, "release velocity"),
    ({"release_velocity": (1.0, 0.0, 0.0), "release_velocity_sigma_m_s": 0.0}, "release velocity sigma"),
])
def test_bad_release_velocities_are_named(shear, options, match):
    with pytest.raises(InputError, match=match):
        _run(shear, **options)


@pytest.mark.parametrize("argv, named", [
    (["--release-velocity", "8", "nan", "0"], "--release-velocity"),
    (["--release-velocity", "8", "0", "0", "--release-velocity-sigma", "-1"], "--release-velocity-sigma"),
])
def test_the_cli_names_a_bad_release_velocity(shear, tmp_path, capsys, argv, named):
    release = shear[3]
    out = tmp_path / "o"
    code = main(["reconstruct", str(SHEAR / "recording.h5"), "--field", str(SHEAR_FIELD), "--release",
                 *map(str, release), "--release-time", "1.0", *argv, "--out", str(out)])
    assert code == 2
    assert named in capsys.readouterr().err
    assert not out.exists()


def test_released_at_the_throw_the_attitude_comes_from_the_hold(shear):
    """Released at the end of its pipe hold (0.4995 s, the throw, the CLI's default) the probe
    spins past the gyro's range within a few milliseconds, so the in-motion alignment, which
    carries each sample back by the gyro, cannot work (measured 115 deg off); the hold before it
    gives the attitude (4 deg). With the throw's velocity known the crossing of the layer is then
    tracked: smoothed position 0.11 m and attitude 5 deg (0.73 m and 42 deg from the in-motion
    alignment)."""
    from sensorfish.estimation.attitude import attitude_errors
    from sensorfish.sensors.recording import FLAG_GYRO_SATURATED

    recording, truth, field, _, _ = shear
    release_time = 0.4995
    s0 = np.searchsorted(recording.time_s, release_time - 1e-9)
    assert np.any(recording.flags[s0:s0 + 1024] & FLAG_GYRO_SATURATED)
    thrown = np.searchsorted(truth.time_s, 0.5)
    rec = reconstruct(recording, field, truth.position[thrown], release_time=release_time, field_time_offset=-1.0,
                      release_velocity=tuple(truth.velocity_inertial()[thrown]), baselines=False)
    start = np.searchsorted(truth.time_s, release_time)
    initial_error = np.degrees(np.linalg.norm(attitude_errors(rec.filtered.quaternion[:1], truth.quaternion[start:start + 1])))
    assert initial_error < 6.0
    metrics = evaluate(rec, truth)["smoothed"]
    assert metrics["position_rmse_m"] < 0.2 and metrics["attitude_rmse_deg"] < 8.0
