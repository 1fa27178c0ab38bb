"""contact_impulses: the reconstruction's prediction of a strike from a free state (tracking.kernel)."""

import numpy as np
import pytest

from sensorfish.physics.body import body_model
from sensorfish.tracking.contact import body_probes
from sensorfish.tracking.kernel import contact_impulses

from tracking_cases import blade_field, scenario, wall_field

DENSE = {"body": {"shape": "cylinder", "length": 0.09, "diameter": 0.0245, "density": 7800.0},
         "fluid": {"gravity": 0.0}, "run": {"duration": 0.1, "method": "rk4", "dt": 1e-4}}


def _setup(field):
    sc = scenario(DENSE, field)
    return body_model(sc.body, sc.fluid), sc.field.to_flow_field(), body_probes("cylinder", 0.09, 0.0245)


def test_head_on_wall_contact_time_and_velocity_change():
    e, speed, gap = 0.6, 2.0, 0.01
    model, field, probes = _setup(wall_field(0.3))
    state = np.zeros(13)
    state[0] = 0.3 - 0.045 - gap  # the nose 1 cm from the wall
    state[6] = 1.0
    state[7] = speed
    times = np.arange(0.0, 0.05, 5e-4)
    dv = np.zeros((times.size, 3))
    step = 1e-5
    t = contact_impulses(model, field, probes, state, 0.0, 0.05, step, e, 0.3, times, dv)
    # a dense body: drag slows it by ~0.6 % over the 5 ms (measured), so the contact is where the
    # nose meets the wall and the rebound is -(1 + e) times the speed
    assert t == pytest.approx(gap / speed, abs=0.01 * gap / speed + 2 * step)
    rows = np.flatnonzero(np.abs(dv).sum(axis=1))
    assert rows.tolist() == [int(np.searchsorted(times, t))]  # one contact: it leaves at e v from a still wall
    assert dv[rows[0], 0] == pytest.approx(-(1.0 + e) * speed, rel=1e-2)
    assert dv[rows[0], 0] > -(1.0 + e) * speed
    np.testing.assert_allclose(dv[rows[0], 1:], 0.0, atol=1e-9)


def test_no_contact_when_moving_away_or_out_of_reach():
    model, field, probes = _setup(wall_field(0.3))
    state = np.zeros(13)
    state[6] = 1.0
    state[7] = -1.0
    times = np.arange(0.0, 0.01, 5e-4)
    dv = np.zeros((times.size, 3))
    assert np.isnan(contact_impulses(model, field, probes, state, 0.0, 0.01, 1e-5, 0.5, 0.3, times, dv))
    state[7] = 1.0  # 0.255 m away: not reached in 10 ms
    assert np.isnan(contact_impulses(model, field, probes, state, 0.0, 0.01, 1e-5, 0.5, 0.3, times, dv))
    assert not dv.any()


def test_a_turning_blade_strikes_a_still_body_along_its_motion():
    omega, thickness = 100.0, 0.010  # 40 m/s at r = 0.4 m
    model, field, probes = _setup(blade_field(omega, thickness))
    state = np.zeros(13)
    state[0:3] = (0.4, 0.03, 0.0)  # beside the blade, which turns towards +y
    state[6] = 1.0
    times = np.arange(0.0, 0.005, 5e-4)
    dv = np.zeros((times.size, 3))
    t = contact_impulses(model, field, probes, state, 0.0, 0.005, 2.5e-5, 0.5, 0.3, times, dv)
    assert np.isfinite(t) and t < 0.002
    first = dv[int(np.searchsorted(times, t))]
    # knocked along the blade's motion (its normal, y; friction adds some x), in the plane of the
    # blade's turn (z = 0 by symmetry); no blow exceeds what a massive blade at 40 m/s gives a
    # still body, (1 + e) x 40 m/s
    assert first[1] > 10.0 and abs(first[0]) < 0.5 * first[1]
    np.testing.assert_allclose(dv[:, 2], 0.0, atol=1e-9)
    assert np.linalg.norm(dv, axis=1).max() < 1.5 * 40.0 * 1.02
