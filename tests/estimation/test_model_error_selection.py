"""The model error chosen by the innovations' likelihood (``FilterSettings.model_error_scales``).

On the field_data passage tracked through the model field itself the likelihood prefers a
sixteenth of the full model error (a quarter before the field's gradient was continuous across
cell faces), and the smoother is then inside the 90-98 % band it is under-confident against at
the full level; where the truth has a CFD error the full level is kept, by the likelihood or,
where a smaller scale's innovations are the likelier, by its own smoothed disturbance exceeding
its sigma. The choice is the run at the chosen scale, whether the candidates covered the whole
recording or only its first ``model_error_selection_s``.
"""

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from sensorfish.errors import InputError
from sensorfish.estimation import FilterSettings, consistency, read_truth_csv, reconstruct
from sensorfish.estimation.synthetic import perturbed_field, synthetic_deployment
from sensorfish.fields.native import load_field
from sensorfish.sensors.recording import read_recording

REPO = Path(__file__).resolve().parents[2]
SCALES = (1.0, 0.25)


@pytest.fixture(scope="module")
def kaplan():
    return load_field(REPO / "cfd_fields" / "kaplan.h5").to_flow_field()


def _field_data(name, kaplan):
    recording = read_recording(REPO / "field_data" / name / "recording.h5")
    truth = read_truth_csv(REPO / "field_data" / name / "truth.csv")
    release = truth.position[np.searchsorted(truth.time_s, 1.0)]
    rec = reconstruct(recording, kaplan, release, release_time=1.0, field_time_offset=-1.0, settings=FilterSettings())
    return rec, truth


def _scores(rec):
    return {c["scale"]: c["log_likelihood"] for c in rec.diagnostics.model_error_selection["candidates"]}


def test_the_exact_field_is_found_to_need_less_model_error(kaplan):
    rec, truth = _field_data("kaplan_clean", kaplan)
    scores = _scores(rec)
    assert rec.diagnostics.model_error_selection["chosen_scale"] == 0.0625
    assert scores[0.0625] > scores[0.25] + 100.0 > scores[1.0] + 200.0  # measured 537, 199 and -359 (round 30; 537, 30 and -777 before)
    default = FilterSettings()
    assert rec.settings.model_error_accel_sd == 0.0625 * default.model_error_accel_sd
    assert rec.settings.flow_error_sd == 0.0625 * default.flow_error_sd
    s = rec.smoothed
    inside = consistency(s.time_s, s.position, s.quaternion, s.velocity_body, s.covariance9, truth)
    # at a quarter: 98.8 % (above the band); measured 96.4 % (95.9 % before round 30)
    assert 0.90 <= inside["within_2sigma_all"] <= 0.98
    assert rec.model_only_status != "not run"  # the baselines of the first candidate are kept


def test_a_cfd_error_keeps_the_default_model_error(kaplan):
    rec, _ = _field_data("kaplan_cfd_error", kaplan)
    scores = _scores(rec)
    assert rec.diagnostics.model_error_selection["chosen_scale"] == 1.0
    assert scores[1.0] > scores[0.25] > scores[0.0625]  # measured -419, -1382 and -13370 (round 30; -835, -1550, -13296 before)


def test_a_likelier_but_under_noised_quarter_is_not_chosen(kaplan):
    """The first of ``bench_reconstruct.py --ensemble 12``'s passages (CFD error 0.2 m/s at 8 m):
    the quarter's innovations are the likelier, but its smoothed disturbance is above its own
    sigma; chosen, it was over-confident (56 % of the position errors inside 2 sigma, NEES 42)."""
    grid = load_field(REPO / "cfd_fields" / "kaplan.h5")
    truth = perturbed_field(grid, 0.2, 8.0, 100).to_flow_field()
    release = (2.5 * np.cos(2.0), 2.5 * np.sin(2.0), -6.8)
    dep = synthetic_deployment(truth, kaplan, release, 3.0, seed=200, field_pressure=True)
    rec = reconstruct(dep.recording, kaplan, dep.release, settings=FilterSettings(model_error_scales=SCALES))
    candidates = {c["scale"]: c for c in rec.diagnostics.model_error_selection["candidates"]}
    assert candidates[0.25]["log_likelihood"] > candidates[1.0]["log_likelihood"]  # measured -218 against -635
    assert candidates[0.25]["disturbance_level_m_s2"] > 1.0 and not candidates[0.25]["consistent"]  # 1.49
    assert candidates[1.0]["consistent"]
    assert rec.diagnostics.model_error_selection["chosen_scale"] == 1.0
    s = rec.smoothed
    inside = consistency(s.time_s, s.position, s.quaternion, s.velocity_body, s.covariance9, dep.truth)
    assert inside["within_2sigma_all"] >= 0.90


def test_the_choice_over_a_first_stretch_is_the_run_at_the_chosen_scale(kaplan):
    release = (2.5 * np.cos(2.0), 2.5 * np.sin(2.0), -6.8)
    dep = synthetic_deployment(kaplan, kaplan, release, 1.2, seed=5, field_pressure=True)
    settings = FilterSettings(model_error_scales=SCALES, model_error_selection_s=0.5)
    chosen = reconstruct(dep.recording, kaplan, dep.release, recovery=dep.recovery, settings=settings)
    scale = chosen.diagnostics.model_error_selection["chosen_scale"]
    direct = reconstruct(dep.recording, kaplan, dep.release, recovery=dep.recovery, settings=replace(
        settings, model_error_scales=(1.0,), model_error_accel_sd=scale * settings.model_error_accel_sd,
        flow_error_sd=scale * settings.flow_error_sd))
    assert chosen.smoothed.time_s[-1] > 1.1  # the whole recording, not the first 0.5 s
    for name in ("position", "quaternion", "velocity_body", "covariance9"):
        np.testing.assert_array_equal(getattr(chosen.smoothed, name), getattr(direct.smoothed, name))
    assert chosen.settings == direct.settings
    assert chosen.diagnostics.accepted["position_fix"] == 1  # the recovery, beyond the first stretch


@pytest.mark.parametrize("scales", [(), (0.0,), (1.0, -0.5), [1.0], (float("nan"),)])
def test_bad_scales_name_the_setting(scales):
    with pytest.raises(InputError, match="model_error_scales"):
        FilterSettings(model_error_scales=scales)
