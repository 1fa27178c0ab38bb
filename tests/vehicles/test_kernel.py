"""Coefficient models through the core Numba kernels (seed 002 eq. 3 with eq. 7 loads).

The lowered term table must equal the vehicles' expression evaluation; the core right-hand
side with a lowered model must equal the vehicles' SciPy right-hand side; whole runs by the
core Dormand-Prince integrator and by the batch tracker must equal the SciPy simulator in
still water, a uniform current and a gridded field.
"""

import zlib
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from sensorfish.dynamics.integrators import STATUS_NAMES, integrate_dopri5, integrate_rk4
from sensorfish.dynamics.rhs import rigid_body_rhs
from sensorfish.errors import InputError
from sensorfish.fields import analytic
from sensorfish.fields.base import FLOW_SIZE
from sensorfish.fields.grid import from_function
from sensorfish.physics.body import MODEL_COEFFICIENTS, Fluid
from sensorfish.physics.coefficients import N_VARIABLES, coefficient_loads_into, coefficient_table_loads_into
from sensorfish.physics.rotation import random_quaternions, rotation_matrix
from sensorfish.scenario import parse_scenario
from sensorfish.tracking import kernel as tracker_kernel
from sensorfish.tracking.releases import kernel_rng_state
from sensorfish.tracking.tracker import prepare, run_kernel
from sensorfish.vehicles.io import load_model, shipped_model_path
from sensorfish.vehicles.lowering import lower_term, term_table, vehicle_body_model
from sensorfish.vehicles.model import RigidBody
from sensorfish.vehicles.simulate import VehicleSystem, initial_state, simulate
from sensorfish.vehicles.terms import CONTROLS, make_term, state_variables

TORPEDO = Path(__file__).with_name("data") / "synthetic_torpedo.toml"

# Test values only, never Visor3 data: the 13 coefficients of seed 002 eq. 7 that the OCR of
# Table 2 lacks (as in test_visor3.py) and mass properties and added masses, which the seeds
# do not publish (a 50 kg ROV, slightly buoyant, centre of mass 2 cm below the origin).
VISOR3_MISSING = {
    "X_vr": 12.0, "X_u|r|": -3.0, "Y_u|r|": 4.0, "Y_v|r|": -9.0, "Z_|v|w": -20.0,
    "K_p|p|": -0.8, "K_v|w|": -1.2, "M_q|q|": -1.5, "N_r": -1.1, "N_r|r|": -2.0,
    "N_|u|v": -6.0, "N_v|v|": 3.0, "N_v|w|": -0.9,
}
VISOR3_ADDED_MASS = {"X_udot": -12.0, "Y_vdot": -35.0, "Z_wdot": -40.0, "K_pdot": -0.6, "M_qdot": -1.1,
                     "N_rdot": -1.0}
VISOR3_RIGID_BODY = RigidBody(mass=50.0, center_of_mass=(0.0, 0.0, 0.02),
                              inertia_origin=((1.2, 0.0, 0.0), (0.0, 2.0, 0.0), (0.0, 0.0, 2.2)), volume=0.0490)


def shipped_models():
    return {"visor3": load_model(shipped_model_path("visor3")), "autosub": load_model(shipped_model_path("autosub")),
            "synthetic_torpedo": load_model(TORPEDO)}


def visor3_simulable():
    model = load_model(shipped_model_path("visor3")).with_values(VISOR3_MISSING)
    return replace(model.with_coefficients(VISOR3_ADDED_MASS, source="test values"), rigid_body=VISOR3_RIGID_BODY)


def random_relative_states(rng, n):
    """Random nu_r and deflections, with rest, axis-aligned and reversed-flow states among them."""
    nu = rng.normal(scale=1.5, size=(n, 6))
    nu[0] = 0.0
    nu[1, 1:] = 0.0
    nu[2, [0, 2]] = 0.0
    nu[3, [0, 1]] = 0.0
    nu[4, 0] = -2.0
    controls = rng.uniform(-0.4, 0.4, size=(n, 4))
    return nu, controls


def kernel_loads(table, nu, controls):
    out = np.empty(6)
    coefficient_loads_into(table.axis, table.value, table.factor_variable, table.factor_power, table.factor_kind,
                           np.ascontiguousarray(nu), np.ascontiguousarray(controls), out)
    return out


def assert_table_equals_terms(model, coefficients, nu, controls, skip_rest=False):
    for coefficient in coefficients:
        single = replace(model, coefficients=(replace(coefficient, value=1.0),))
        table = term_table(single)
        for state, deflection in zip(nu, controls):
            if skip_rest and not np.any(state[:3]):
                continue
            expected = float(coefficient.term.evaluate(state_variables(state, dict(zip(CONTROLS, deflection)))))
            loads = kernel_loads(table, state, deflection)
            assert abs(loads[coefficient.axis] - expected) <= 1e-12 * max(1.0, abs(expected)), (coefficient.name, state)
            assert not np.any(np.delete(loads, coefficient.axis))


@pytest.mark.parametrize("name", ["visor3", "autosub", "synthetic_torpedo"])
def test_lowered_table_equals_term_evaluation_for_every_shipped_coefficient(name):
    model = shipped_models()[name]
    nu, controls = random_relative_states(np.random.default_rng(len(name)), 150)
    assert model.load_coefficients
    assert_table_equals_terms(model, model.load_coefficients, nu, controls)


def test_visor3_sums_of_products_expand_into_several_rows():
    model = shipped_models()["visor3"]
    rows = lower_term(model.coefficient("M_ab1").term)  # (u^2 - w^2) u w |sin(alpha/2)|
    assert sorted(multiplier for multiplier, _ in rows) == [-1.0, 1.0]
    assert all(len(factors) == 3 for _, factors in rows)
    assert len(lower_term(model.coefficient("X_u|u|").term)) == 1


EXPRESSIONS = {
    "X_a": "sqrt(u**2 + v**2 + w**2)*u",
    "X_b": "(u + 2*v - w/4)**3",
    "Y_c": "abs(dr)**1.5*sign(u)*sign(v**3*abs(w))*u*v",
    "Z_d": "cos(beta)*w*abs(w) - V**2*sin(2*alpha)**2",
    "K_e": "-(u - 2*w)*(v + w)/2 + sqrt(u**2)*v",
    "M_f": "(u*v)**-1*w**3*V",
    "N_g": "abs(sin(beta/2))*abs(cos(dr))*u*abs(u)*dr - 3*ds*da**2*u*v + db*w**2",
    "N_h": "sqrt(4*p**2*q**2)*sign(sign(r))*abs(sign(u))",
}


def test_expansion_of_powers_quotients_roots_and_trigonometry():
    model = shipped_models()["synthetic_torpedo"]
    coefficients = [replace(model.coefficient("X_u|u|"), name=n, term=make_term(n, e)) for n, e in EXPRESSIONS.items()]
    nu, controls = random_relative_states(np.random.default_rng(11), 150)
    nu[1:5] += 0.3  # M_f divides by u v
    assert_table_equals_terms(model, coefficients, nu[1:], controls[1:])
    assert len(lower_term(coefficients[1].term)) == 10  # the trinomial cube has 10 products


@pytest.mark.parametrize("expression", ["abs(u + v)", "sin(dr*ds)", "sign(sin(alpha))", "sqrt(dr)", "dr**0.5",
                                        "1/(u + v)", "sign(u)/v*(1/sign(w))", "cos(alpha + beta)"])
def test_terms_that_are_not_sums_of_products_are_refused_by_name(expression):
    term = make_term("N_odd", expression)  # a valid term...
    with pytest.raises(InputError, match="N_odd.*cannot be lowered"):  # ...that is no sum of products
        lower_term(term)


def test_lowering_refuses_missing_values_and_misplaced_inputs():
    with pytest.raises(InputError, match="X_vr"):
        term_table(load_model(shipped_model_path("visor3")).with_values(
            {k: v for k, v in VISOR3_MISSING.items() if k != "X_vr"}))
    with pytest.raises(InputError, match="rigid_body"):
        vehicle_body_model(load_model(shipped_model_path("visor3")).with_values(VISOR3_MISSING))
    torpedo = load_model(TORPEDO)
    with pytest.raises(InputError, match="density"):
        vehicle_body_model(torpedo, Fluid(density=1000.0))
    with pytest.raises(InputError, match="rudder|unknown"):
        vehicle_body_model(torpedo, controls={"rudder": 0.1})
    with pytest.raises(InputError, match="center_of_buoyancy"):
        vehicle_body_model(replace(torpedo, rigid_body=replace(torpedo.rigid_body, center_of_buoyancy=(0.1, 0, 0))))


def test_vehicle_body_model_carries_the_mass_properties_and_folds_the_controls():
    model = load_model(TORPEDO)
    controls, tau = {"dr": 0.1, "ds": -0.05}, np.array([22.5, 0, 0, 0, 0, 1.5])
    body = vehicle_body_model(model, controls=controls, tau=tau)
    assert body.hydrodynamics == MODEL_COEFFICIENTS
    assert body.mass == model.rigid_body.mass
    np.testing.assert_array_equal(body.added_mass, model.added_mass_matrix())
    np.testing.assert_allclose(body.inverse_mass @ model.mass_matrix(), np.eye(6), atol=1e-12)
    assert body.displaced_mass == pytest.approx(model.density * model.rigid_body.volume, rel=1e-15)
    # the packed table with the deflections folded in, evaluated without controls, is the
    # model's polynomial at those deflections plus the constant load
    nu, _ = random_relative_states(np.random.default_rng(5), 50)
    for state in nu:
        loads = np.empty(6)
        coefficient_table_loads_into(body.coefficient_terms, state, np.zeros(0), loads, np.empty(N_VARIABLES))
        np.testing.assert_allclose(loads, model.hydrodynamic_loads(state, controls) + tau, rtol=1e-13, atol=1e-12)
    # each non-zero load component is a row; a zero deflection removes its rows
    rows = vehicle_body_model(model, controls=controls).coefficient_terms.shape[0]
    assert body.coefficient_terms.shape[0] == rows + 2
    assert vehicle_body_model(model).coefficient_terms.shape[0] == rows - 4


def gridded_current():
    x = np.linspace(-3.0, 9.0, 49)
    y = np.linspace(-4.0, 4.0, 33)
    z = np.linspace(-4.0, 4.0, 33)
    return from_function(x, y, z, lambda X, Y, Z, t: (0.3 + 0.05 * Z + 0.02 * Y * Y, 0.1 * np.cos(0.3 * X),
                                                      -0.02 * X)).to_flow_field()


FIELDS = {
    "still": analytic.uniform((0.0, 0.0, 0.0)),
    "uniform": analytic.uniform((0.4, -0.3, 0.1)),
    "shear": analytic.simple_shear(0.4),
    "rotation": analytic.solid_rotation((0.05, -0.1, 0.2)),
    "grid": gridded_current(),
}

CASES = {
    "torpedo": (lambda: load_model(TORPEDO), {"dr": 0.1, "ds": -0.05}, (22.5, 0, 0, 0, 0, 0)),
    "torpedo_kirchhoff": (lambda: replace(load_model(TORPEDO), added_mass_coriolis=True), {"dr": -0.2}, None),
    "visor3": (visor3_simulable, {}, (30.0, 0, -5.0, 0, 0, 1.0)),
}


@pytest.mark.parametrize("case", list(CASES))
@pytest.mark.parametrize("field", list(FIELDS))
def test_core_rhs_equals_vehicle_rhs(case, field):
    make, controls, tau = CASES[case]
    model = make()
    body = vehicle_body_model(model, controls=controls, tau=tau)
    system = VehicleSystem.build(model, FIELDS[field])
    rng = np.random.default_rng(zlib.crc32(f"{case}-{field}".encode()))
    derivative, flow = np.empty(13), np.empty(FLOW_SIZE)
    for quaternion in random_quaternions(rng, 8):
        state = np.concatenate([rng.uniform(-2, 2, 3), quaternion, rng.normal(scale=1.0, size=3),
                                rng.normal(scale=0.5, size=3)])
        assert rigid_body_rhs(0.3, state, body, FIELDS[field], derivative, flow) == 0
        expected = system.derivative(0.3, state, controls, None if tau is None else np.asarray(tau, float))
        for block in (slice(0, 3), slice(3, 7), slice(7, 10), slice(10, 13)):
            scale = max(np.max(np.abs(expected[block])), 1e-12)
            assert np.max(np.abs(derivative[block] - expected[block])) <= 1e-10 * scale


def dopri5_run(body, field, state0, times, rtol=1e-11, atol=1e-12):
    states = np.full((times.size, 13), np.nan)
    code, saved, _ = integrate_dopri5(body, field, state0, times, rtol, atol, 1e-3, np.inf, 1_000_000, states)
    assert STATUS_NAMES[code] == "ok" and saved == times.size
    return states


@pytest.mark.parametrize("case", ["torpedo", "visor3"])
@pytest.mark.parametrize("field", ["still", "uniform", "grid"])
def test_numba_dopri5_run_equals_scipy_simulator(case, field):
    make, controls, tau = CASES[case]
    model = make()
    times = np.linspace(0.0, 4.0, 41)
    state0 = initial_state(position=(0.0, 0.5, -0.3), euler=(0.1, -0.2, 0.3), nu=(1.2, 0.2, -0.1, 0.3, -0.2, 0.25))
    expected = simulate(model, state0, times, current=FIELDS[field], controls=lambda t: controls,
                        tau=None if tau is None else np.asarray(tau, float), rtol=1e-11, atol=1e-12).states
    states = dopri5_run(vehicle_body_model(model, controls=controls, tau=tau), FIELDS[field], state0, times)
    assert np.ptp(expected[:, 0]) > 1.0 and np.ptp(expected[:, 12]) > 0.05  # it goes somewhere and turns
    np.testing.assert_allclose(states, expected, rtol=0, atol=2e-8)


def test_uniform_current_only_advects_the_relative_motion_in_the_core_integrator():
    model = load_model(TORPEDO)
    body = vehicle_body_model(model, controls={"dr": 0.15}, tau=(22.5, 0, 0, 0, 0, 0))
    times = np.linspace(0.0, 4.0, 21)
    current = np.array([0.4, -0.3, 0.1])
    still = dopri5_run(body, FIELDS["still"], initial_state(euler=(0.1, 0.2, 0.3), nu=(1.2, 0.2, 0.1, 0.3, -0.2, 0.4)),
                       times)
    start = still[0].copy()
    start[7:10] += rotation_matrix(start[3:7]) @ current
    moving = dopri5_run(body, analytic.uniform(current), start, times)
    np.testing.assert_allclose(moving[:, 3:7], still[:, 3:7], atol=1e-9)
    np.testing.assert_allclose(moving[:, 0:3] - still[:, 0:3], np.outer(times, current), atol=1e-9)


def test_batch_tracker_advances_a_vehicle_like_the_core_rk4_and_the_scipy_simulator():
    model = load_model(TORPEDO)
    controls, tau = {"dr": 0.1}, (22.5, 0, 0, 0, 0, 0)
    body = vehicle_body_model(model, controls=controls, tau=tau)
    current = (0.3, 0.1, 0.0)
    dt, duration, rate = 2e-3, 2.0, 50.0
    raw = {"body": {"preset": "sensor_fish"}, "field": {"kind": "uniform", "velocity": list(current)},
           "fluid": {"density": model.density}, "run": {"duration": duration, "method": "rk4", "dt": dt}}
    setup = replace(prepare(parse_scenario(raw), output_rate=rate), body=body)
    state0 = initial_state(euler=(0.0, 0.1, 0.2), nu=(1.4, 0.1, 0.0, 0.0, 0.05, 0.2))
    _, rows, _ = run_kernel(setup, state0[None, :], np.array([0.0]), kernel_rng_state(0, [0]), parallel=False)
    rows = rows[0]
    times = rows[:, tracker_kernel.R_TIME]
    tracked = rows[:, tracker_kernel.R_STATE:tracker_kernel.R_STATE + 13]
    assert times[-1] == pytest.approx(duration, abs=dt)
    save_every = int(round(1 / (rate * dt)))
    core = np.full((times.size, 13), np.nan)
    integrate_rk4(body, setup.field, state0, 0.0, dt, (times.size - 1) * save_every, save_every, core)
    np.testing.assert_allclose(tracked, core, rtol=0, atol=1e-12)
    expected = simulate(model, state0, times, current=current, controls=lambda t: controls, tau=np.asarray(tau, float),
                        rtol=1e-11, atol=1e-12).states
    np.testing.assert_allclose(tracked, expected, rtol=0, atol=1e-8)
