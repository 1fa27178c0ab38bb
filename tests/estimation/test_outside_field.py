"""``d`` outside the field (``FilterSettings.outside_accel_sd``).

Where the field cannot be sampled (a tailrace, a plunge pool) the model keeps the inertial
velocity and the disturbance ``d`` is the probe's whole acceleration. At the field's model-error
level it takes any tilt the accelerometer shows, and a probe that leaves the runner spinning
loses its attitude in the tailrace (benchmarks/RESULTS.md, rounds 29-30).
"""

import numpy as np
import pytest

from sensorfish.errors import InputError
from sensorfish.estimation import FilterSettings, accuracy
from sensorfish.estimation import navigation as nav


@pytest.mark.parametrize("impact, outside, expected", [(False, False, nav.PAR_Q_D), (False, True, nav.PAR_Q_D_OUTSIDE),
                                                       (True, False, nav.PAR_Q_D_IMPACT), (True, True, nav.PAR_Q_D_IMPACT)])
def test_the_disturbance_noise_is_the_one_of_where_the_probe_is(impact, outside, expected):
    """An impact's level wins (a probe can strike the draft tube's exit); outside the field the
    open water's; else the model error's. Nothing else in the process noise depends on it."""
    par = np.zeros(nav.PAR_SIZE)
    par[[nav.PAR_Q_D, nav.PAR_Q_D_OUTSIDE, nav.PAR_Q_D_IMPACT]] = (3.0, 5.0, 7.0)
    par[nav.PAR_IMPACT_GYRO] = 1.0
    nom = np.zeros(nav.NOM)
    nom[nav.N_E] = 1.0
    dt = 0.004
    noise, reference = np.empty((nav.NX, nav.NX)), np.empty((nav.NX, nav.NX))
    nav._process_noise(par, impact, outside, dt, nom, noise)
    nav._process_noise(par, False, False, dt, nom, reference)
    d = slice(nav.X_D, nav.X_D + 3)
    np.testing.assert_array_equal(np.diag(noise)[d], np.full(3, par[expected] * dt))
    noise[d, d] = reference[d, d] = 0.0
    np.testing.assert_array_equal(noise, reference)


@pytest.mark.parametrize("value", [0.0, -1.0, float("nan")])
def test_a_bad_level_names_the_setting(value):
    with pytest.raises(InputError, match="outside_accel_sd"):
        FilterSettings(outside_accel_sd=value)


def test_a_spinning_tailrace_keeps_its_attitude(field_data_passage):
    """``kaplan_scrape`` leaves the runner turning and spins down through its 1 s tailrace. One
    branch and one contact-law model (the likelier, the episode), so that only the level outside
    differs: measured 1.7 deg over the tailrace at the default 0.25 m/s^2 against 3.5 deg at the
    field's 4 m/s^2, whose `d` takes the accelerometer's tilt."""
    run, truth = field_data_passage("kaplan_scrape")
    tailrace = {}
    for level in (0.25, 4.0):
        rec = run(FilterSettings(outside_accel_sd=level, branch_runs=0, strike_impulse_errors=("episode",),
                                 model_error_scales=(0.25,)))
        s = rec.smoothed
        after_exit = s.time_s > truth.time_s[-1] - 1.0  # the scenario's tailrace_duration
        tailrace[level] = accuracy(s.time_s[after_exit], s.position[after_exit], s.quaternion[after_exit], None,
                                   truth)["attitude_rmse_deg"]
    assert tailrace[0.25] < 2.5
    assert tailrace[0.25] < 0.7 * tailrace[4.0]
