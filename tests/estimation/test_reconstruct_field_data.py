"""Issue 6 targets on the field_data Kaplan passages (tracker truth, full instrument model).

field_data recordings start with a 1 s hold in the release pipe: the release is at recording
time 1.0 s and the field's clock is 0 there (``field_time_offset = -1``, docs/reconstruction.md).
``flow_error_sd`` is set to the RMS CFD error per axis each file was made with, as
docs/reconstruction.md asks of a user who knows it: ``kaplan_clean`` was tracked through the
model field itself (no CFD error; 0.07 m/s leaves room for the filter's own model error),
``kaplan_cfd_error`` through the field plus 0.3 m/s RMS (0.17 m/s per axis) at 4 m scale.
"""

from pathlib import Path

import numpy as np
import pytest

from sensorfish.estimation import FilterSettings, accuracy, consistency, read_truth_csv, reconstruct
from sensorfish.fields.native import load_field
from sensorfish.sensors.recording import read_recording

REPO = Path(__file__).resolve().parents[2]


def _passage(name, flow_error_sd, **settings):
    recording = read_recording(REPO / "field_data" / name / "recording.h5")
    truth = read_truth_csv(REPO / "field_data" / name / "truth.csv")
    release = truth.position[np.searchsorted(truth.time_s, 1.0)]
    field = load_field(REPO / "cfd_fields" / "kaplan.h5").to_flow_field()
    rec = reconstruct(recording, field, release, release_time=1.0, field_time_offset=-1.0,
                      settings=FilterSettings(flow_error_sd=flow_error_sd, **settings))
    return rec, truth


PASSAGES = {"clean_passage": ("kaplan_clean", 0.07), "cfd_error_passage": ("kaplan_cfd_error", 0.17)}


@pytest.fixture(scope="module")
def clean_passage():
    return _passage(*PASSAGES["clean_passage"])


@pytest.fixture(scope="module")
def cfd_error_passage():
    return _passage(*PASSAGES["cfd_error_passage"])


def _metrics(track, truth):
    out = accuracy(track.time_s, track.position, track.quaternion, track.velocity_inertial(), truth)
    if track.covariance9 is not None:
        out.update(consistency(track.time_s, track.position, track.quaternion, track.velocity_body,
                               track.covariance9, truth))
    return out


@pytest.mark.parametrize("name", ["clean_passage", "cfd_error_passage"])
def test_kaplan_passage_meets_the_accuracy_targets(name, request):
    rec, truth = request.getfixturevalue(name)
    s = _metrics(rec.smoothed, truth)
    strap = _metrics(rec.strapdown, truth)
    assert s["coverage"] == 1.0
    assert s["position_rmse_m"] < 0.25
    assert s["position_rmse_m"] < strap["position_rmse_m"] / 3.0
    assert s["attitude_rmse_deg"] < 3.0
    assert not rec.diagnostics.diverged


@pytest.mark.xfail(strict=True, reason="issue 6: 99.5 % inside 2 sigma (benchmarks/RESULTS.md, round 30; 99.4 % "
                   "since the recordings were made with the continuous gradient, round 24; 96.3 % before): the full model error is "
                   "kept, the half's and the quarter's smoothed disturbance exceeding their sigma")
def test_cfd_error_passage_is_consistent(cfd_error_passage):
    rec, truth = cfd_error_passage
    assert 0.90 <= _metrics(rec.smoothed, truth)["within_2sigma_all"] <= 0.98


def test_clean_passage_is_not_under_confident(clean_passage):
    """99.3 % inside 2 sigma at the full model error for any flow_error_sd from 0.005 to 0.07 m/s
    (RESULTS.md, round 7); the likelihood chooses a sixteenth of it here (a quarter, 98.8 %, is
    above the band; round 24). Measured 94.7 % (round 30)."""
    rec, truth = clean_passage
    assert rec.diagnostics.model_error_selection["chosen_scale"] == 0.0625
    assert 0.90 <= _metrics(rec.smoothed, truth)["within_2sigma_all"] <= 0.98


@pytest.mark.xfail(strict=True, reason="issue 6: measured 0.125 m (0.090 m on the baseline's own span) against a "
                   "model-only baseline of 0.141 m (benchmarks/RESULTS.md, section Reconstruction, round 30; 0.135 "
                   "in round 24, 0.113 "
                   "against 0.149 m on the recording before it, round 16); the smoother is not a third of it on this "
                   "file")
def test_cfd_error_passage_beats_the_better_baseline_threefold(cfd_error_passage):
    rec, truth = cfd_error_passage
    s = _metrics(rec.smoothed, truth)
    better = min(_metrics(rec.strapdown, truth)["position_rmse_m"], _metrics(rec.model_only, truth)["position_rmse_m"])
    assert s["position_rmse_m"] <= better / 3.0


def test_the_flow_error_is_seen_by_the_accelerometer(cfd_error_passage):
    """A velocity error dV of the field adds (grad V) dV to the flow's acceleration, which the
    probe follows and the accelerometer measures: with it in the model (the field's sample with dV
    added to its velocity) the smoother beats the model-only baseline on the baseline's own span,
    0.090 m against 0.141 m (rounds 24 and 30; 0.099 against 0.149 m on the recording before it, round 16,
    and without the term 0.155 m: the flow error moved only the slip)."""
    rec, truth = cfd_error_passage
    valid = np.all(np.isfinite(rec.model_only.position), axis=1)
    end = rec.model_only.time_s[valid][-1]
    s = rec.smoothed
    span = s.time_s <= end
    smoothed = accuracy(s.time_s[span], s.position[span], s.quaternion[span], s.velocity_inertial()[span], truth)
    assert smoothed["coverage"] == 1.0
    assert smoothed["position_rmse_m"] < 0.75 * _metrics(rec.model_only, truth)["position_rmse_m"]


@pytest.mark.parametrize("name", ["clean_passage", "cfd_error_passage"])
def test_the_magnetometer_scale_factors_are_calibrated_in_flight(name, request):
    """The filter estimates the magnetometer's per-axis scale factor (soft iron), which the device
    profile puts at 1-2 % (about 1 uT, a degree of heading): on both passages the smoothed
    estimate is less than half the device's error away from it, and with the scale factors pinned
    at zero the attitude is worse."""
    from sensorfish.estimation import navigation as nav
    from sensorfish.sensors.instrument import load_profile

    rec, truth = request.getfixturevalue(name)
    device = np.array(load_profile().magnetometer.scale_factor_error)
    column = nav.N_SM - nav.N_D  # Track.biases starts at the disturbance
    estimate = rec.smoothed.biases[-1, column:column + 3]
    assert np.linalg.norm(estimate - device) < 0.5 * np.linalg.norm(device)
    pinned, _ = _passage(*PASSAGES[name], magnetometer_scale_sd=1e-9)
    assert _metrics(rec.smoothed, truth)["attitude_rmse_deg"] < _metrics(pinned.smoothed, truth)["attitude_rmse_deg"]


@pytest.mark.parametrize("name", ("kaplan_clean", "kaplan_strike"))
def test_the_filter_model_moves_as_the_truth_moved(name):
    """The filter's process model at the truth's own states gives the truth's inertial
    acceleration: the tracker and the filter read the same field on the same clock, frames and
    quaternions. Measured: median |model - truth| 1.1e-4 and 1.4e-4 m/s^2 against a median
    acceleration of 1.4 m/s^2 (the truth's a central difference of its velocity at 0.5 ms), 0.2
    and 1.2 % of the samples beyond 0.05 m/s^2 (14 and 15 % while the field's gradient jumped at
    cell faces, benchmarks/RESULTS.md rounds 23-24); with the field's clock one second off (the
    runner at another phase) 0.049 and 0.029."""
    from sensorfish.estimation.navigation import model_acceleration_along
    from sensorfish.physics.body import Fluid, body_model, sensor_fish

    truth = read_truth_csv(REPO / "field_data" / name / "truth.csv")
    field = load_field(REPO / "cfd_fields" / "kaplan.h5").to_flow_field()
    model = body_model(sensor_fish(), Fluid())
    inside = np.flatnonzero(truth.time_s >= 1.0)[1:-1]
    velocity = truth.velocity_inertial()
    kinematic = ((velocity[inside + 1] - velocity[inside - 1])
                 / (truth.time_s[inside + 1] - truth.time_s[inside - 1])[:, None])

    def errors(field_time_offset):
        predicted = model_acceleration_along(truth.time_s[inside], truth.position[inside], truth.quaternion[inside],
                                             truth.velocity_body[inside], truth.omega_body[inside], model, field,
                                             field_time_offset)
        error = np.linalg.norm(predicted - kinematic, axis=1)
        sampled = np.isfinite(error)
        assert sampled.sum() > 4000  # 2.2 s in the field at 2 kHz
        return error[sampled]

    right, wrong = errors(-1.0), errors(0.0)
    assert np.median(right) < 1e-3
    assert np.mean(right > 0.05) < 0.03
    assert np.median(wrong) > 100.0 * np.median(right)
