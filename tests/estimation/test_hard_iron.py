"""The magnetometer's hard iron and gains from the probe's turning before release (hard_iron.py).

Synthetic readings ``m = (I + diag(s)) C^T B + b + noise`` of a uniform field ``B`` as the body
turns (``C`` body to inertial), then the bundled thrown probe (``strong_shear``), which spins
about its z axis before the filter's release at 1.0 s.
"""

from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from sensorfish.estimation import FilterSettings, read_truth_csv, reconstruct
from sensorfish.estimation.hard_iron import _residuals, distinct_directions, fit_hard_iron
from sensorfish.estimation.output import evaluate
from sensorfish.fields.native import load_field
from sensorfish.sensors.instrument import load_profile
from sensorfish.sensors.recording import read_recording

REPO = Path(__file__).resolve().parents[2]
RATE = 2048.0
BLOCK = 16
FIELD = np.array([19.8, 0.0, 49.2]) * 1e-6
BIAS_SD, SCALE_SD = 4e-6, 0.02
NOISE = 0.3e-6  # per sample and axis
BLOCK_VARIANCE = NOISE**2 / BLOCK


def _readings(attitudes, bias, scale, rng, field=FIELD):
    body = attitudes.inv().apply(field)
    return (1.0 + scale) * body + bias + NOISE * rng.standard_normal(body.shape)


def _spin(duration, rate_rad_s=20.0, axis="z", tilt_deg=30.0):
    t = np.arange(int(duration * RATE)) / RATE
    return t, Rotation.from_euler("x", tilt_deg, degrees=True) * Rotation.from_euler(axis, rate_rad_s * t[:, None])


def _tumble(duration):
    t = np.arange(int(duration * RATE)) / RATE
    return t, (Rotation.from_euler("z", 7.0 * t[:, None]) * Rotation.from_euler("x", 4.3 * t[:, None])
               * Rotation.from_euler("y", 1.1 * t[:, None]))


def _fit(t, m, **options):
    return fit_hard_iron(t, m, np.ones(len(t), dtype=bool), BLOCK, BLOCK_VARIANCE, BIAS_SD, SCALE_SD, **options)


def test_the_residuals_jacobian_matches_finite_differences():
    rng = np.random.default_rng(1)
    m = rng.normal(0.0, 40e-6, (12, 3))
    theta = np.r_[rng.normal(0, 3e-6, 3), rng.normal(0, 0.02, 3), 50e-6]
    _, J = _residuals(theta, m)
    steps = np.r_[np.full(3, 1e-9), np.full(3, 1e-6), 1e-9]
    for k, h in enumerate(steps):
        up, down = theta.copy(), theta.copy()
        up[k] += h
        down[k] -= h
        numeric = (_residuals(up, m)[0] - _residuals(down, m)[0]) / (2 * h)
        np.testing.assert_allclose(J[:, k], numeric, rtol=1e-6, atol=1e-9)


def test_a_tumble_gives_every_axis_and_its_sigmas_are_honest():
    """Over 40 draws of hard iron and gains from their priors, a tumble recovers the hard iron
    and the gains' differences: the normalised error squared of the hard iron averages its 3
    degrees of freedom (chi-square) and its sigmas are a small fraction of the prior. The
    gains' common mode trades with the free magnitude and stays with its prior (0.02 / sqrt 3)."""
    rng = np.random.default_rng(7)
    t, attitudes = _tumble(3.0)
    nees, sds, difference_sds = [], [], []
    differences = np.array([[1.0, -1.0, 0.0], [0.0, 1.0, -1.0]])
    for _ in range(40):
        bias, scale = rng.normal(0, BIAS_SD, 3), rng.normal(0, SCALE_SD, 3)
        fit = _fit(t, _readings(attitudes, bias, scale, rng))
        covariance = np.asarray(fit.covariance)
        error = np.asarray(fit.bias_t) - bias
        nees.append(error @ np.linalg.solve(covariance[:3, :3], error))
        sds.append(np.sqrt(np.diag(covariance)))
        difference_sds.append(np.sqrt(np.diag(differences @ covariance[3:, 3:] @ differences.T)))
        assert np.all(np.abs(np.asarray(fit.scale_error) - scale) < 4 * np.sqrt(np.diag(covariance))[3:])
    assert 2.0 < np.mean(nees) < 4.3
    assert np.max(np.array(sds)[:, :3]) < 0.05 * BIAS_SD
    assert np.max(difference_sds) < 0.05 * SCALE_SD
    np.testing.assert_allclose(np.array(sds)[:, 3:], SCALE_SD / np.sqrt(3.0), rtol=0.05)


def test_a_spin_about_one_axis_leaves_that_axis_to_the_prior():
    """Spun about body z, the field traces a circle about its centre's x and y: those are
    found; along z the reading is the field's component plus the hard iron, which the free
    magnitude cannot split, and z keeps its prior."""
    rng = np.random.default_rng(3)
    bias, scale = np.array([2.0, -1.5, 3.0]) * 1e-6, np.array([0.02, -0.01, 0.015])
    t, attitudes = _spin(1.0)
    fit = _fit(t, _readings(attitudes, bias, scale, rng))
    sd = np.sqrt(np.diag(np.asarray(fit.covariance)))
    assert np.all(np.abs(np.asarray(fit.bias_t)[:2] - bias[:2]) < 3 * sd[:2])
    assert np.all(sd[:2] < 0.1 * BIAS_SD)
    assert sd[2] > 0.9 * BIAS_SD


def test_a_still_hold_or_a_slow_rock_is_not_used():
    rng = np.random.default_rng(5)
    bias, scale = np.array([2.0, -1.5, 3.0]) * 1e-6, np.zeros(3)
    t, still = _spin(1.0, rate_rad_s=0.0)
    assert _fit(t, _readings(still, bias, scale, rng)) is None
    t, rock = _spin(1.0, rate_rad_s=0.1)  # 6 deg in a second
    assert _fit(t, _readings(rock, bias, scale, rng)) is None


def test_as_many_directions_as_unknowns_is_no_fit():
    """Seven directions for seven unknowns (hard iron, gains, radius) leave no residual to judge
    the fit by: no fit (it divided by the zero degrees of freedom before)."""
    rng = np.random.default_rng(2)
    bias, scale = np.array([2.0, -1.5, 3.0]) * 1e-6, np.zeros(3)
    held = Rotation.from_euler("xyz", rng.uniform(-np.pi, np.pi, (7, 3)))
    attitudes = Rotation.from_quat(np.repeat(held.as_quat(), BLOCK, axis=0))
    t = np.arange(7 * BLOCK) / RATE
    m = _readings(attitudes, bias, scale, rng)
    assert distinct_directions(m.reshape(7, BLOCK, 3).mean(axis=1), 2.0).shape[0] == 7
    assert _fit(t, m) is None


def test_revisited_directions_add_no_information():
    """The gain and misalignment residuals depend on the direction, not on time: once a turn's
    directions are all taken (2 deg apart), further turns add none and the sigmas stay."""
    rng = np.random.default_rng(11)
    bias, scale = np.array([2.0, -1.5, 3.0]) * 1e-6, np.array([0.02, -0.01, 0.015])
    turn = 2 * np.pi / 20.0
    ten = _fit(*_with_readings(_spin(10 * turn), bias, scale, rng))
    thirty = _fit(*_with_readings(_spin(30 * turn), bias, scale, rng))
    assert thirty.blocks <= 1.05 * ten.blocks
    # counted by time, thrice the turns would be sqrt(3) smaller sigmas (0.58 of them)
    ratio = np.sqrt(np.diag(thirty.covariance))[:2] / np.sqrt(np.diag(ten.covariance))[:2]
    assert np.all(ratio > 0.9)


@pytest.mark.parametrize("turn_deg, growth", [(5.0, 0.04), (10.0, 0.08), (20.0, 0.15), (40.0, 0.3)])
def test_a_field_that_is_not_uniform_is_caught_or_bounded(turn_deg, growth):
    """Carried near steel, the field the probe turns in changes: here its direction by
    ``turn_deg`` and its magnitude by ``growth`` over a 3 s tumble. Against the calibration floor
    (1 uT per block, as the filter runs it) the fit is either refused, where the residuals show
    the change, or off by less than that floor."""
    rng = np.random.default_rng(13)
    bias, scale = np.array([2.0, -1.5, 3.0]) * 1e-6, np.array([0.02, -0.01, 0.015])
    t, attitudes = _tumble(3.0)
    drift = t / t[-1]
    field = (Rotation.from_euler("z", turn_deg * drift[:, None], degrees=True).apply(FIELD)
             * (1.0 + growth * drift)[:, None])
    m = (1.0 + scale) * attitudes.inv().apply(field) + bias + NOISE * rng.standard_normal(field.shape)
    floor = 1e-6
    fit = fit_hard_iron(t, m, np.ones(len(t), dtype=bool), BLOCK, BLOCK_VARIANCE + floor**2, BIAS_SD, SCALE_SD)
    if turn_deg >= 20.0:  # measured: refused from 20 deg (residuals about 2 uT); 0.55 uT off at 10 deg
        assert fit is None
    if fit is not None:
        assert np.all(np.abs(np.asarray(fit.bias_t) - bias) < floor)


def _with_readings(spin, bias, scale, rng):
    t, attitudes = spin
    return t, _readings(attitudes, bias, scale, rng)


def test_distinct_directions_keeps_each_apart():
    rng = np.random.default_rng(2)
    vectors = rng.standard_normal((500, 3))
    taken = distinct_directions(vectors, 20.0)
    unit = vectors[taken] / np.linalg.norm(vectors[taken], axis=1)[:, None]
    cosines = unit @ unit.T - 2.0 * np.eye(len(taken))
    assert np.degrees(np.arccos(np.max(cosines))) >= 20.0
    # every vector left out is within 20 deg of one taken before it
    all_unit = vectors / np.linalg.norm(vectors, axis=1)[:, None]
    left = np.setdiff1d(np.arange(500), taken)
    assert np.all(np.max(all_unit[left] @ unit.T, axis=1) > np.cos(np.radians(20.0)))


@pytest.fixture(scope="module")
def shear():
    recording = read_recording(REPO / "field_data" / "strong_shear" / "recording.h5")
    truth = read_truth_csv(REPO / "field_data" / "strong_shear" / "truth.csv")
    field = load_field(REPO / "field_data" / "scenarios" / "shear_layer.h5").to_flow_field()
    release = truth.position[np.searchsorted(truth.time_s, 1.0)]

    def run(**settings):
        rec = reconstruct(recording, field, release, release_time=1.0, field_time_offset=-1.0, baselines=False,
                          settings=FilterSettings(**settings))
        return rec, evaluate(rec, truth)["smoothed"]

    return run


def test_the_thrown_probe_spin_before_release_gives_its_heading(shear):
    """``strong_shear`` spins about its z axis at up to 2000 deg/s between the throw (0.5 s)
    and the filter's release (1.0 s): the fit finds the device's hard iron across that axis, the
    heading it sets no longer rests on the 4 uT prior, and the attitude error falls below the
    issue's 3 deg (measured 4.21 -> 2.63 deg; 2.28 with the hard iron known exactly)."""
    device = np.array(load_profile().magnetometer.bias)
    rec, metrics = shear()
    fit = rec.diagnostics.hard_iron
    assert fit is not None and fit["t_end"] < 1.0
    sd = np.array(fit["bias_sd_ut"]) * 1e-6
    # the device's residual hard iron, its turn-on spread (0.2 uT) included
    assert np.all(np.abs(np.array(fit["bias_ut"])[:2] * 1e-6 - device[:2]) < 3 * np.hypot(sd[:2], 0.2e-6))
    assert np.all(sd[:2] < 0.3 * BIAS_SD) and sd[2] > 0.9 * BIAS_SD
    _, without = shear(hard_iron_period_s=0.0)
    assert metrics["attitude_rmse_deg"] < 3.0 < without["attitude_rmse_deg"]


def test_the_cli_reports_the_fit(tmp_path, capsys):
    import json

    from sensorfish.cli.main import main

    truth = read_truth_csv(REPO / "field_data" / "strong_shear" / "truth.csv")
    release = truth.position[np.searchsorted(truth.time_s, 1.0)]
    out = tmp_path / "o"
    arguments = ["reconstruct", str(REPO / "field_data" / "strong_shear" / "recording.h5"), "--field",
                 str(REPO / "field_data" / "scenarios" / "shear_layer.h5"), "--release", *map(str, release),
                 "--release-time", "1.0", "--field-time-offset", "-1.0", "--out", str(out)]
    assert main(arguments) == 0
    assert "magnetometer hard iron from the turning before release" in capsys.readouterr().out
    fit = json.loads((out / "diagnostics.json").read_text())["hard_iron"]
    assert fit["blocks"] >= 7 and len(fit["bias_ut"]) == 3
    # the search switched off, and a negative period refused
    assert main(arguments + ["--hard-iron-period", "0"]) == 0
    assert "hard iron" not in capsys.readouterr().out
    assert json.loads((out / "diagnostics.json").read_text())["hard_iron"] is None
    assert main(arguments + ["--hard-iron-period", "-1"]) != 0
    assert "hard_iron_period_s" in capsys.readouterr().err


def test_turning_the_probe_by_hand_before_release_gives_the_spillway_its_heading(tmp_path):
    """``spillway_plunge`` as bundled is held still in its pipe: no fit, 4.4 deg of attitude
    error (its heading rests on the hard iron's 4 uT prior). Recorded again with two turns by
    hand about x and y before the pipe hold (``[deployment] handling_turns = 2``), the fit finds
    the device's hard iron as realised in the recording (its turn-on draw included; measured
    (1.76, -1.68, 2.61) +- (0.14, 0.16, 0.11) against (1.80, -1.73, 2.63) uT) and the attitude error
    falls below 3 deg (measured 0.81 deg)."""
    import copy
    from dataclasses import replace

    from sensorfish.physics.rotation import rotation_matrix
    from sensorfish.scenario import load_scenario
    from sensorfish.sensors.deployment import synthesise_deployment, write_deployment

    scenario = load_scenario(REPO / "field_data" / "scenarios" / "spillway_plunge.toml")
    raw = copy.deepcopy(scenario.raw)
    raw["deployment"]["handling_turns"] = 2
    write_deployment(synthesise_deployment(replace(scenario, raw=raw), seed=3), tmp_path)
    recording = read_recording(tmp_path / "recording.h5")
    truth = read_truth_csv(tmp_path / "truth.csv")
    release_time = 2 * 2 + raw["deployment"]["pipe_duration"]
    release = truth.position[np.searchsorted(truth.time_s, release_time)]
    field = load_field(REPO / "cfd_fields" / "spillway.h5").to_flow_field()
    rec = reconstruct(recording, field, release, release_time=release_time, field_time_offset=-release_time,
                      baselines=False)
    fit = rec.diagnostics.hard_iron
    assert fit is not None and fit["t_end"] < release_time - 1.0  # the turns, not the still hold
    # the hard iron the recording holds, from the still hold: the reading less the field through
    # the device's gains and misalignment at the truth's attitude
    profile = load_profile()
    spec = profile.magnetometer
    gains = spec.gain_matrix()
    hold = (recording.time_s > release_time - 0.9) & (recording.time_s < release_time - 0.05)
    attitude = truth.quaternion[np.searchsorted(truth.time_s, release_time - 0.5)]
    realised = recording.magnetometer[hold].mean(axis=0) - gains @ rotation_matrix(attitude) @ np.array(profile.earth_field)
    sd = np.array(fit["bias_sd_ut"]) * 1e-6
    assert np.all(np.abs(np.array(fit["bias_ut"]) * 1e-6 - realised) < 3 * sd)
    assert np.all(sd < 0.1 * BIAS_SD)
    assert evaluate(rec, truth)["smoothed"]["attitude_rmse_deg"] < 3.0
    bundled = REPO / "field_data" / "spillway_plunge"
    truth = read_truth_csv(bundled / "truth.csv")
    held = reconstruct(read_recording(bundled / "recording.h5"), field, truth.position[np.searchsorted(truth.time_s, 1.0)],
                       release_time=1.0, field_time_offset=-1.0, baselines=False)
    assert held.diagnostics.hard_iron is None
    assert evaluate(held, truth)["smoothed"]["attitude_rmse_deg"] > 3.0
