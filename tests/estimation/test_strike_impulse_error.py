"""How the contact law's error adds up over an impact episode, and the choice between the two models.

A strike's velocity change is predicted by the contact law from the filter's state (centimetres
off where which face of a blade meets the body turns on millimetres). Either each sample's change
errs on its own, or the episode errs as a whole, so that a scrape's many small impulses err
together; ``reconstruct`` runs the passage under both and reports the likelier (round 20 of
benchmarks/RESULTS.md: over the 37 strike passages position 0.95 and attitude 0.92 paired, over
the 54 held out 0.92 and 0.93).
"""

import numpy as np
import pytest

from sensorfish.errors import InputError
from sensorfish.estimation import FilterSettings
from sensorfish.estimation.output import evaluate
from sensorfish.estimation.reconstruction import impulse_variance


def test_a_single_blow_gets_the_same_variance_from_both_models():
    changes = np.zeros((5, 3))
    changes[2] = (3.0, -4.0, 0.0)  # 5 m/s in one sample
    for error in ("independent", "episode"):
        np.testing.assert_allclose(impulse_variance(changes, 0.3, error), [0, 0, 0.3**2 * 25.0, 0, 0], atol=1e-15)


def test_a_scrape_of_equal_impulses_errs_n_times_more_as_one_episode():
    n, size, sd = 40, 0.5, 0.3
    changes = np.tile([size, 0.0, 0.0], (n, 1))
    independent, episode = impulse_variance(changes, sd, "independent"), impulse_variance(changes, sd, "episode")
    assert independent.sum() == pytest.approx(sd**2 * n * size**2, rel=1e-12)
    assert episode.sum() == pytest.approx((sd * n * size) ** 2, rel=1e-12)  # the coherent sum's variance
    assert np.all(episode >= 0.0) and np.all(np.diff(episode) > 0.0)  # grows as the impulses add up


def test_an_unknown_model_is_refused():
    with pytest.raises(ValueError, match="unknown strike impulse error"):
        impulse_variance(np.ones((2, 3)), 0.3, "sum")


@pytest.mark.parametrize("value", [(), ("sample",), ("episode", "episode"), "episode"])
def test_bad_error_models_name_the_setting(value):
    with pytest.raises(InputError, match="strike_impulse_errors"):
        FilterSettings(strike_impulse_errors=value)


def test_the_likelier_model_is_reported_as_it_ran(field_data_passage):
    """``kaplan_scrape`` (blade strikes and a 32 ms scrape along a blade): the episode model's
    innovations are the likelier (by 6.2) and its reconstruction is reported unchanged; measured:
    attitude 1.90 -> 1.63 deg, position 0.213 -> 0.057 m, inside 2 sigma 0.953 -> 0.955 (round 30;
    1.77 -> 1.43 deg and 0.225 -> 0.027 m on the recording of round 24;
    on the recordings before it ``kaplan_wall_scrape`` showed it, by 8.3)."""
    run, truth = field_data_passage("kaplan_scrape")
    chosen = run(FilterSettings())
    each = {error: run(FilterSettings(strike_impulse_errors=(error,))) for error in ("independent", "episode")}
    record = chosen.diagnostics.strike_impulse_error
    likelihoods = {c["error"]: c["log_likelihood"] for c in record["candidates"]}
    assert likelihoods == {error: rec.diagnostics.log_likelihood for error, rec in each.items()}
    assert record["chosen"] == "episode" and likelihoods["episode"] > likelihoods["independent"]
    for name in ("position", "quaternion", "velocity_body", "covariance9"):
        np.testing.assert_array_equal(getattr(chosen.smoothed, name), getattr(each["episode"].smoothed, name))
    assert chosen.settings == each["episode"].settings  # the run's own: ("episode",)
    assert each["episode"].diagnostics.strike_impulse_error is None  # one model: no choice
    before, after = (evaluate(each["independent"], truth)["smoothed"], evaluate(chosen, truth)["smoothed"])
    assert after["attitude_rmse_deg"] < 0.9 * before["attitude_rmse_deg"]
    assert after["position_rmse_m"] < 0.5 * before["position_rmse_m"]


def test_a_passage_without_a_strike_is_run_once(field_data_passage):
    run, _ = field_data_passage("kaplan_clean")
    rec = run(FilterSettings())
    assert rec.diagnostics.strike_impulse_error is None and not rec.diagnostics.strike_impulses
    one = run(FilterSettings(strike_impulse_errors=("independent",)))
    np.testing.assert_array_equal(rec.smoothed.position, one.smoothed.position)


def test_the_contact_search_runs_once_per_state(field_data_passage, monkeypatch):
    """The two models' runs agree up to the first episode, so they ask the contact law for the
    same searches from the same bits; each distinct search runs once per ``reconstruct`` call
    (the test above shows the shared results leave the reported run unchanged to the bit)."""
    from sensorfish.estimation import reconstruction

    requests, searches = [], []
    search, contacts = reconstruction.contact_impulses, reconstruction._StrikeImpulses._contacts

    def counted_search(*args):
        searches.append(args[3].tobytes())
        return search(*args)

    def counted_request(self, state, i0, i1):
        requests.append((state.tobytes(), i0, i1))
        return contacts(self, state, i0, i1)

    monkeypatch.setattr(reconstruction, "contact_impulses", counted_search)
    monkeypatch.setattr(reconstruction._StrikeImpulses, "_contacts", counted_request)
    run, _ = field_data_passage("kaplan_wall_scrape")
    run.__wrapped__(FilterSettings())  # not the session's memo: this run is counted
    assert len(searches) == len(set(requests)) < len(requests)
