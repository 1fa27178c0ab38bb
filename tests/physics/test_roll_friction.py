"""Roll skin friction: creeping limits, the turbulent laws, continuity, and a spin-down."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from sensorfish.physics.drag import (disk_friction_moment, roll_friction_torque_per_length,
                                     rotating_cylinder_friction_coefficient)

RHO, NU = 998.2, 1.004e-6
MU = RHO * NU


def test_creeping_limits_are_the_stokes_solutions():
    a, omega = 0.01, 1e-4  # Re = 1e-4
    assert roll_friction_torque_per_length(omega, a, RHO, MU) == pytest.approx(-4 * np.pi * RHO * NU * a**2 * omega,
                                                                               rel=1e-12)
    assert disk_friction_moment(-omega, a, RHO, MU) == pytest.approx(32 / 3 * RHO * NU * omega * a**3, rel=1e-12)
    assert roll_friction_torque_per_length(0.0, a, RHO, MU) == 0.0


@pytest.mark.parametrize("reynolds", [2e2, 1e4, 1e5, 1e6])
def test_turbulent_cylinder_law_is_theodorsen_regier(reynolds):
    def residual(cf):
        return 1 / np.sqrt(cf) - (-0.6 + 4.07 * np.log10(reynolds * np.sqrt(cf)))

    expected = brentq(residual, 1e-5, 0.5, xtol=1e-15)
    assert rotating_cylinder_friction_coefficient(reynolds) == pytest.approx(max(expected, 4 / reynolds), rel=1e-10)


def theodorsen_regier_root(reynolds):
    """s = 1/sqrt(C_f) of the turbulent law: brentq to its float64 floor, then a Newton step in
    long double (80-bit on x86; elsewhere the reference is brentq's, good to a few eps)."""
    s = brentq(lambda s: s + 0.6 - 4.07 * np.log10(reynolds / s), 1.0, 100.0, xtol=1e-15, rtol=4 * np.finfo(float).eps)
    s, re = np.longdouble(s), np.longdouble(reynolds)
    c, offset, ln10 = np.longdouble("4.07"), np.longdouble("0.6"), np.log(np.longdouble(10))
    return s - (s + offset - c * np.log10(re / s)) / (1 + c / (s * ln10))


def test_turbulent_root_is_converged_to_machine_precision():
    # the iteration count is set by the worst start over Re >= 50: one step fewer is ~5e-10 off
    reynolds = np.concatenate([[50.0, 50.0 * (1 + 1e-12)], np.geomspace(50.0, 1e8, 1500)])
    cf = np.array([rotating_cylinder_friction_coefficient(r) for r in reynolds])
    s = np.array([theodorsen_regier_root(r) for r in reynolds])
    expected = np.maximum(1 / (s * s), 4 / reynolds.astype(np.longdouble))
    error = np.abs((cf - expected) / expected).astype(float)
    assert error.max() < 8 * np.finfo(float).eps  # ~4 eps: rounding of ln Re and the constants


def test_friction_is_continuous_and_monotonic_in_spin_rate():
    a = 0.01225
    omega = np.geomspace(1e-3, 3e3, 4000)
    torque = np.array([-roll_friction_torque_per_length(w, a, RHO, MU) for w in omega])
    disk = np.array([-disk_friction_moment(w, a, RHO, MU) for w in omega])
    for values in (torque, disk):
        assert np.all(np.diff(values) > 0)
        assert np.max(np.diff(np.log(values)) / np.diff(np.log(omega))) < 2.2  # no jump between regimes


def test_a_spinning_sensor_fish_spins_down_as_the_friction_law_says():
    from sensorfish.dynamics.simulate import RunSettings, initial_state, simulate
    from sensorfish.fields import analytic
    from sensorfish.physics.body import Fluid, body_model, sensor_fish

    body, fluid = sensor_fish(), Fluid(density=RHO, viscosity=MU)
    spin0 = 500.0
    state0 = initial_state([0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0], [0.0, 0.0, 0.0], [spin0, 0.0, 0.0])
    trajectory = simulate(body, fluid, analytic.uniform([0.0, 0.0, 0.0]), state0,
                          RunSettings(duration=0.2, method="rk4", dt=2e-5, output_rate=1000.0))
    model = body_model(body, fluid)
    inertia = (body.rigid_body_mass_matrix() + model.added_mass)[3, 3]  # roll decouples: centre of mass on the axis
    a, length = body.diameter / 2, body.length

    def spin_rate(t, omega):
        return [(roll_friction_torque_per_length(omega[0], a, RHO, MU) * length
                 + disk_friction_moment(omega[0], a, RHO, MU)) / inertia]

    expected = solve_ivp(spin_rate, (0, 0.2), [spin0], t_eval=trajectory.time, rtol=1e-10, atol=1e-10).y[0]
    measured = trajectory.states[:, 10]
    assert measured[-1] < 0.5 * spin0  # turbulent skin friction, not the creeping torque, sets the decay
    np.testing.assert_allclose(measured, expected, rtol=2e-3)
