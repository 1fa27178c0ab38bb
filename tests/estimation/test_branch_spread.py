"""The runs with perturbed tuning where the reconstruction chose a branch: the likeliest reported,
the others' spread about it folded into its smoothed covariance.

``kaplan_scrape``'s strike hypothesis test sits on a near tie (benchmarks/RESULTS.md, round 24;
``kaplan_wall_scrape``'s before it, round 15): with four runs its nominal run is the likeliest
and stays the estimate, and with the branches' spread in its covariance it is less
over-confident. On ``kaplan_strikes_saturated`` a re-run's innovations are the likelier by
hundreds and it is reported (rounds 19, 24). ``kaplan_clean`` makes no discrete choice, so
nothing is re-run there.
"""

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from sensorfish.cli.main import main
from sensorfish.errors import InputError
from sensorfish.estimation import FilterSettings, read_truth_csv
from sensorfish.estimation.output import evaluate
from sensorfish.estimation.sensitivity import perturbed_runs, sensitivity, spread_about, with_spread

REPO = Path(__file__).resolve().parents[2]
# the branches under one model of the contact law's error (test_strike_impulse_error.py has the choice)
ONE = dict(strike_impulse_errors=("independent",))


@pytest.fixture(scope="module")
def scrape(field_data_passage):
    run, truth = field_data_passage("kaplan_scrape")
    # four runs, among which the nominal is the likeliest (with the default eight, run 3 is)
    return run, truth, run(FilterSettings(branch_runs=4, **ONE)), run(FilterSettings(branch_runs=0, **ONE))


def test_the_fold_adds_the_runs_second_moment_and_leaves_the_estimate(scrape):
    run, _, folded, one_branch = scrape
    record = folded.diagnostics.branch_spread
    assert record["folded"] and record["runs"] == 4 and record["discrete_choices"] >= 1
    assert record["chosen_run"] == 0 and record["log_likelihood_gain"] == 0.0  # the nominal is the likeliest
    assert folded.settings == FilterSettings(model_error_scales=(1.0,), model_error_accel_sd=0.25,
                                             flow_error_sd=0.0125, branch_runs=4, **ONE)
    assert one_branch.diagnostics.branch_spread is None
    for name in ("position", "quaternion", "velocity_body"):
        np.testing.assert_array_equal(getattr(folded.smoothed, name), getattr(one_branch.smoothed, name))
    np.testing.assert_array_equal(folded.filtered.covariance9, one_branch.filtered.covariance9)
    # the same four draws by hand: each run's difference from the nominal, its mean outer product added
    spread = sensitivity(one_branch, run, 4, 0.01, 0)
    np.testing.assert_allclose(folded.smoothed.covariance9, one_branch.smoothed.covariance9 + spread.spread_covariance9,
                               rtol=0, atol=1e-12)
    diagonal = np.einsum("nii->ni", spread.spread_covariance9)
    np.testing.assert_allclose(np.sqrt(diagonal[:, 0:3].sum(axis=1)), spread.position_spread_m, rtol=1e-12)
    assert np.all(np.linalg.eigvalsh(spread.spread_covariance9) > -1e-12)  # a second moment is semi-definite
    assert record["position_spread_max_m"] == pytest.approx(spread.summary()["position_spread_max_m"])


def test_the_near_tie_is_no_longer_hidden_by_the_covariance(scrape):
    _, truth, folded, one_branch = scrape
    before, after = evaluate(one_branch, truth)["smoothed"], evaluate(folded, truth)["smoothed"]
    # measured 0.936 -> 0.947 inside 2 sigma and NEES 14.4 -> 12.1 (9 expected: 57 % of the excess
    # left; 0.961 -> 0.977 and 13.0 -> 9.7 on the recording before its tailrace spun down, RESULTS.md
    # round 30); accuracy the same
    assert before["within_2sigma_all"] < after["within_2sigma_all"]
    assert before["nees_mean"] > 12.0 and abs(after["nees_mean"] - 9.0) < 0.75 * (before["nees_mean"] - 9.0)
    assert after["position_rmse_m"] == before["position_rmse_m"]


def test_a_passage_without_choices_is_not_rerun(field_data_passage):
    run, _ = field_data_passage("kaplan_clean")
    default, one_branch = run(FilterSettings()), run(FilterSettings(branch_runs=0))
    assert default.diagnostics.branch_spread is None
    assert not default.diagnostics.strike_impulses and not default.diagnostics.realignments
    np.testing.assert_array_equal(default.smoothed.covariance9, one_branch.smoothed.covariance9)


def test_with_spread_needs_the_same_epochs(scrape):
    run, _, _, one_branch = scrape
    spread = sensitivity(one_branch, run, 1, 0.01, 0)
    shorter = replace(one_branch.smoothed, time_s=one_branch.smoothed.time_s + 1e-3)
    with pytest.raises(ValueError, match="epochs"):
        with_spread(shorter, spread)


@pytest.mark.parametrize("setting, value", [("branch_runs", -1), ("branch_runs", 1.5), ("branch_seed", -2),
                                            ("branch_sd", 0.0), ("branch_sd", float("nan"))])
def test_bad_branch_settings_name_the_setting(setting, value):
    with pytest.raises(InputError, match=setting):
        FilterSettings(**{setting: value})


def test_the_cli_reports_the_spread_it_folded(tmp_path, capsys):
    truth = read_truth_csv(REPO / "field_data" / "kaplan_scrape" / "truth.csv")
    release = truth.position[np.searchsorted(truth.time_s, 1.0)]
    out = tmp_path / "o"
    code = main(["reconstruct", str(REPO / "field_data" / "kaplan_scrape" / "recording.h5"), "--field",
                 str(REPO / "cfd_fields" / "kaplan.h5"), "--release", *map(str, release), "--release-time", "1.0",
                 "--field-time-offset", "-1.0", "--sensitivity", "3", "--out", str(out)])
    assert code == 0
    record = json.loads((out / "diagnostics.json").read_text())["branch_spread"]
    assert record["folded"] and record["runs"] == 8 and record["chosen_run"] == 3
    printed = capsys.readouterr().out
    assert "re-run 8 times" in printed and "re-run 3 is the likeliest" in printed
    # under the episode model of the contact law's error, the likelier of the two (+6.2)
    assert "the contact law's error taken as episode" in printed
    assert "included in trajectory.csv's sigmas" in printed
    # --sensitivity's runs still move it beyond its sigma: said as tuning, not as hidden spread
    assert "turns on its tuning" in printed and "understates" not in printed
    # the sigma columns are the folded covariance's: the position's exceeds the spread's median
    table = np.genfromtxt(out / "trajectory.csv", delimiter=",", names=True)
    radius = np.sqrt(table["sigma_x"] ** 2 + table["sigma_y"] ** 2 + table["sigma_z"] ** 2)
    assert np.median(radius) > record["position_spread_median_m"]


def test_a_run_that_cannot_be_compared_leaves_the_covariance_and_says_why(scrape, monkeypatch):
    from sensorfish.estimation import reconstruction

    def stopped_early(*args, **kwargs):
        raise ValueError("a perturbed run's epochs differ from the reference run's")

    run, _, _, one_branch = scrape
    monkeypatch.setattr(reconstruction, "spread_about", stopped_early)
    rec = run.__wrapped__(FilterSettings(branch_runs=4, **ONE))  # not the session's memo: patched, it differs
    record = rec.diagnostics.branch_spread
    assert record["folded"] is False and "epochs differ" in record["reason"]
    np.testing.assert_array_equal(rec.smoothed.covariance9, one_branch.smoothed.covariance9)


def test_the_likeliest_run_is_reported_with_the_others_spread_about_it(field_data_passage):
    """``kaplan_strikes_saturated`` at the full model error: the nominal diverged (and so did the
    third re-run), the first re-run's innovations are the likeliest (by 452 over the nominal) and
    it is reported as it ran, 0.12 m / 4.9 deg against the nominal's 1.6 m / 14 deg (round 24;
    rounds 19-22 on the recordings before it), and the other eight fold their spread about it."""
    run, truth = field_data_passage("kaplan_strikes_saturated")
    rec = run(FilterSettings(model_error_scales=(1.0,), **ONE))
    nominal = run(FilterSettings(branch_runs=0, model_error_scales=(1.0,), **ONE))
    record = rec.diagnostics.branch_spread
    runs = perturbed_runs(nominal.settings, run, 8, 0.01, 0)  # the same draws by hand
    members = [nominal, *runs]
    likelihoods = np.array([m.diagnostics.log_likelihood for m in members])
    usable = np.array([not m.diagnostics.diverged for m in members])
    chosen = int(np.argmax(np.where(usable, likelihoods, -np.inf)))
    assert not usable[0] and not usable.all()
    assert record["folded"] and record["chosen_run"] == chosen != 0 and not rec.diagnostics.diverged
    assert record["log_likelihood_gain"] == pytest.approx(likelihoods[chosen] - likelihoods[0], abs=1e-6)
    assert record["log_likelihood_gain"] > 100.0
    best = members[chosen]
    for name in ("position", "quaternion", "velocity_body"):
        np.testing.assert_array_equal(getattr(rec.smoothed, name), getattr(best.smoothed, name))
    spread = spread_about(best.smoothed, [m.smoothed for i, m in enumerate(members) if i != chosen], 0.01, 0)
    np.testing.assert_allclose(rec.smoothed.covariance9, best.smoothed.covariance9 + spread.spread_covariance9,
                               rtol=0, atol=1e-12)
    np.testing.assert_array_equal(rec.filtered.covariance9, best.filtered.covariance9)
    assert rec.settings == replace(best.settings, branch_runs=8)
    # the spread is what keeps a wrong choice honest: the truth is inside the folded 2 sigma more
    # often than inside the chosen run's own
    own, folded = evaluate(best, truth)["smoothed"], evaluate(rec, truth)["smoothed"]
    assert folded["within_2sigma_all"] > own["within_2sigma_all"]


def test_a_diverged_run_is_never_chosen_however_likely():
    from types import SimpleNamespace

    from sensorfish.estimation.reconstruction import _score

    def run(log_likelihood, diverged):
        return SimpleNamespace(diagnostics=SimpleNamespace(log_likelihood=log_likelihood, diverged=diverged))

    assert _score(run(1500.0, False)) == 1500.0
    assert _score(run(2000.0, True)) == -np.inf
    assert _score(run(np.nan, False)) == -np.inf
