"""Reconstruction of short synthetic Kaplan passages: accuracy, consistency, robustness and the CLI."""

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from sensorfish.cli.main import main
from sensorfish.estimation import FilterSettings, accuracy, consistency, read_truth_csv, reconstruct, write_truth_csv
from sensorfish.estimation.synthetic import perturbed_field, synthetic_deployment
from sensorfish.fields.native import load_field
from sensorfish.sensors.instrument import load_profile
from sensorfish.sensors.recording import FLAG_ACCEL_SATURATED, write_recording_hdf5

REPO = Path(__file__).resolve().parents[2]
KAPLAN = REPO / "cfd_fields" / "kaplan.h5"
RELEASE = (2.5 * np.cos(2.0), 2.5 * np.sin(2.0), -6.8)  # a path between the runner blades


@pytest.fixture(scope="module")
def kaplan():
    return load_field(KAPLAN)


@pytest.fixture(scope="module")
def exact_deployment(kaplan):
    """Noise-free sensors and the model field as truth: the measurement models must agree."""
    model = kaplan.to_flow_field()
    return synthetic_deployment(model, model, RELEASE, 0.8, seed=3, field_pressure=True,
                                profile=load_profile().noise_free())


@pytest.fixture(scope="module")
def deployment(kaplan):
    """The full instrument model and a CFD error of 0.2 m/s RMS at 8 m scale."""
    truth = perturbed_field(kaplan, 0.2, 8.0, 1).to_flow_field()
    return synthetic_deployment(truth, kaplan.to_flow_field(), RELEASE, 3.0, seed=3, field_pressure=True)


def test_exact_model_and_clean_sensors_are_tracked_to_millimetres(exact_deployment):
    dep = exact_deployment
    rec = reconstruct(dep.recording, dep.model_field, dep.release, initial_quaternion=dep.truth.quaternion[0])
    for track in (rec.filtered, rec.smoothed):
        a = accuracy(track.time_s, track.position, track.quaternion, track.velocity_inertial(), dep.truth)
        assert a["position_rmse_m"] < 0.005
        assert a["velocity_rmse_m_s"] < 0.02
        assert a["attitude_rmse_deg"] < 0.05
    assert not rec.diagnostics.diverged
    assert sum(rec.diagnostics.rejected.values()) == 0


def test_a_measured_spin_is_tracked_through_the_magnetometer_filter(kaplan):
    """Noise-free sensors but the magnetometer's own 100 Hz filter, released spinning at 25 rad/s
    (inside the gyro's range): the filter reads the field 4.16 ms late, 6 degrees at this rate
    (``navigation.filter_delay_turn``). Compared with the delayed field, the release alignment
    and every update hold the attitude to 0.03 deg (measured); compared with the field at the
    sample, 4.4 deg."""
    base = load_profile()
    clean = base.noise_free()
    profile = replace(clean, magnetometer=replace(clean.magnetometer, bandwidth_hz=base.magnetometer.bandwidth_hz))
    model = kaplan.to_flow_field()
    dep = synthetic_deployment(model, model, RELEASE, 0.8, seed=3, field_pressure=True, profile=profile,
                               omega=(25.0, 3.0, -2.0))
    assert np.abs(dep.recording.gyro).max() < profile.gyroscope.range_max
    rec = reconstruct(dep.recording, dep.model_field, dep.release)
    a = accuracy(rec.smoothed.time_s, rec.smoothed.position, rec.smoothed.quaternion,
                 rec.smoothed.velocity_inertial(), dep.truth)
    assert a["attitude_rmse_deg"] < 0.2
    assert a["position_rmse_m"] < 0.005


def test_noisy_passage_beats_strapdown_and_reports_its_state(deployment):
    dep = deployment
    rec = reconstruct(dep.recording, dep.model_field, dep.release, recovery=dep.recovery)
    smoothed = accuracy(rec.smoothed.time_s, rec.smoothed.position, rec.smoothed.quaternion,
                        rec.smoothed.velocity_inertial(), dep.truth)
    strap = accuracy(rec.strapdown.time_s, rec.strapdown.position, rec.strapdown.quaternion,
                     rec.strapdown.velocity_inertial(), dep.truth)
    assert smoothed["coverage"] == 1.0
    assert smoothed["position_rmse_m"] < strap["position_rmse_m"] / 3.0
    d = rec.diagnostics
    assert d.epochs_completed == d.epochs
    assert d.accepted["accelerometer"] > 0 and d.accepted["pressure"] > 0


def _issue_figures(dep):
    rec = reconstruct(dep.recording, dep.model_field, dep.release, recovery=dep.recovery)
    s = rec.smoothed
    a = accuracy(s.time_s, s.position, s.quaternion, s.velocity_inertial(), dep.truth)
    m = rec.model_only
    base = accuracy(m.time_s, m.position, m.quaternion, m.velocity_inertial(), dep.truth)
    c = consistency(s.time_s, s.position, s.quaternion, s.velocity_body, s.covariance9, dep.truth)
    return a, base, c


def test_position_and_attitude_targets_on_a_turbine_passage(deployment):
    """Issue 6 with a CFD error (0.2 m/s at 8 m): 0.060 m (0.37 of the model-only 0.163 m), 0.7 deg
    (benchmarks/RESULTS.md, round 7). Half the model-only error is this test's guard, not the
    issue's third (below)."""
    a, base, _ = _issue_figures(deployment)
    assert a["position_rmse_m"] < min(0.25, base["position_rmse_m"] / 2.0)
    assert a["attitude_rmse_deg"] < 3.0


@pytest.mark.xfail(strict=True, reason="issue 6: 0.060 m against a third of the model-only 0.163 m (0.054 m) and "
                   "99.1 % inside 2 sigma at the default flow_error_sd 0.2; over twelve such passages none meets "
                   "every target (bench_reconstruct.py --ensemble 12, benchmarks/RESULTS.md round 7)")
def test_third_of_the_model_and_consistency_band_on_a_turbine_passage(deployment):
    a, base, c = _issue_figures(deployment)
    assert a["position_rmse_m"] <= base["position_rmse_m"] / 3.0
    assert 0.90 <= c["within_2sigma_all"] <= 0.98


def test_saturated_samples_are_not_used(exact_deployment):
    dep = exact_deployment
    rec = dep.recording
    flags = rec.flags.copy()
    accel = rec.accel.copy()
    # a burst of garbage flagged as saturated must change nothing
    flags[600:700] |= FLAG_ACCEL_SATURATED
    accel[600:700] = 1960.0
    from dataclasses import replace

    broken = replace(rec, flags=flags, accel=accel)
    q0 = dep.truth.quaternion[0]
    clean = reconstruct(rec, dep.model_field, dep.release, initial_quaternion=q0, baselines=False)
    dirty = reconstruct(broken, dep.model_field, dep.release, initial_quaternion=q0, baselines=False)
    a = accuracy(dirty.smoothed.time_s, dirty.smoothed.position, dirty.smoothed.quaternion,
                 dirty.smoothed.velocity_inertial(), dep.truth)
    assert a["position_rmse_m"] < 0.01
    assert np.abs(dirty.smoothed.position - clean.smoothed.position).max() < 0.01


def test_outlier_epochs_are_gated_out(exact_deployment):
    dep = exact_deployment
    from dataclasses import replace

    accel = dep.recording.accel.copy()
    accel[800:832] += 40.0  # an unflagged 4 g glitch over one epoch
    rec = reconstruct(replace(dep.recording, accel=accel), dep.model_field, dep.release,
                      initial_quaternion=dep.truth.quaternion[0], baselines=False)
    assert rec.diagnostics.rejected["accelerometer"] >= 1


def test_settings_are_validated():
    from sensorfish.errors import InputError

    with pytest.raises(InputError, match="epoch_samples"):
        FilterSettings(epoch_samples=30, jacobian_samples=8)
    with pytest.raises(InputError, match="flow_error_sd"):
        FilterSettings(flow_error_sd=-1.0)


def test_truth_csv_round_trip_and_errors(tmp_path, exact_deployment):
    path = tmp_path / "truth.csv"
    write_truth_csv(exact_deployment.truth, path)
    back = read_truth_csv(path)
    np.testing.assert_allclose(back.position, exact_deployment.truth.position, atol=1e-8)
    np.testing.assert_allclose(back.quaternion, exact_deployment.truth.quaternion, atol=1e-8)
    text = path.read_text().splitlines()
    bad = tmp_path / "bad.csv"
    bad.write_text("\n".join([text[0].replace(",e4", ",e5")] + text[1:]))
    from sensorfish.errors import InputError

    with pytest.raises(InputError, match="e4"):
        read_truth_csv(bad)


def test_cli_writes_trajectory_and_metrics(tmp_path, exact_deployment, capsys):
    dep = exact_deployment
    recording = tmp_path / "rec.h5"
    write_recording_hdf5(dep.recording, recording)
    truth = tmp_path / "truth.csv"
    write_truth_csv(dep.truth, truth)
    out = tmp_path / "out"
    code = main(["reconstruct", str(recording), "--field", str(KAPLAN), "--release", *map(str, dep.release),
                 "--recovery", *map(str, dep.recovery.position), "--out", str(out), "--truth", str(truth)])
    assert code == 0
    import pandas as pd

    table = pd.read_csv(out / "trajectory.csv")
    from sensorfish.estimation.output import TRAJECTORY_COLUMNS

    assert tuple(table.columns) == TRAJECTORY_COLUMNS
    assert np.all(table["sigma_x"] > 0)
    metrics = json.loads((out / "metrics.json").read_text())
    for name in ("smoothed", "filtered", "strapdown", "model_only"):
        assert metrics[name]["position_rmse_m"] is not None
    assert metrics["smoothed"]["position_rmse_m"] < 0.05
    printed = capsys.readouterr().out
    assert "position RMSE" in printed
    # the model error the data chose, with every candidate's figures
    selection = json.loads((out / "diagnostics.json").read_text())["model_error_selection"]
    assert [c["scale"] for c in selection["candidates"]] == [1.0, 0.25, 0.0625]
    assert f"model error x {selection['chosen_scale']:g}" in printed


def test_cli_reports_bad_release_as_input_error(tmp_path, exact_deployment, capsys):
    recording = tmp_path / "rec.h5"
    write_recording_hdf5(exact_deployment.recording, recording)
    code = main(["reconstruct", str(recording), "--field", str(KAPLAN), "--release", "100", "0", "0",
                 "--out", str(tmp_path / "o")])
    assert code == 2
    assert "release point (100, 0, 0) m is outside the field's grid" in capsys.readouterr().err


@pytest.mark.parametrize("flag,value,message", (("--restitution", "1.5", "contact_restitution"),
                                                ("--friction", "-0.1", "contact_friction"),
                                                ("--model-error-scales", "0", "model_error_scales")))
def test_cli_reports_bad_contact_coefficients(tmp_path, exact_deployment, capsys, flag, value, message):
    recording = tmp_path / "rec.h5"
    write_recording_hdf5(exact_deployment.recording, recording)
    out = tmp_path / "o"
    code = main(["reconstruct", str(recording), "--field", str(KAPLAN), "--release", *map(str, exact_deployment.release),
                 flag, value, "--out", str(out)])
    assert code == 2
    assert message in capsys.readouterr().err
    assert not out.exists() or not any(out.iterdir())


def test_smoother_is_compared_with_a_stopped_baseline_over_the_span_it_covers():
    """metrics.json: the model-only run stops at the domain's edge; the ratio uses the same epochs."""
    from types import SimpleNamespace

    from sensorfish.estimation.metrics import Truth
    from sensorfish.estimation.output import evaluate
    from sensorfish.estimation.reconstruction import Diagnostics, Track

    t = np.linspace(0.0, 1.0, 11)
    still = np.tile([0.0, 0.0, 0.0, 1.0], (11, 1))
    zeros = np.zeros((11, 3))
    truth = Truth(t, zeros.copy(), still, zeros, zeros)

    def track(error_x):
        position = zeros.copy()
        position[:, 0] = error_x
        return Track(t, position, still, zeros, zeros, covariance9=np.tile(np.eye(9), (11, 1, 1)))

    smoothed_error = np.where(t <= 0.5, 0.1, 1.0)  # good while the model runs, poor after
    model_error = np.where(t <= 0.5, 0.2, np.nan)  # stops half-way
    reconstruction = SimpleNamespace(
        smoothed=track(smoothed_error), filtered=track(smoothed_error), strapdown=track(np.full(11, 5.0)),
        model_only=track(model_error), model_only_status="outside_domain",
        diagnostics=Diagnostics(11, 11, {}, {}, {}, 1.0))
    metrics = evaluate(reconstruction, truth)
    assert metrics["better_baseline"] == "model_only"
    assert metrics["model_only"]["position_rmse_m"] == pytest.approx(0.2)
    assert metrics["smoothed_position_rmse_on_baseline_span_m"] == pytest.approx(0.1)
    assert metrics["smoothed_over_better_baseline"] == pytest.approx(0.5)
    # over the whole passage the smoother is worse than the stopped baseline
    assert metrics["smoothed"]["position_rmse_m"] > 0.2
