"""Fossen-form matrices against the core's rigid-body equations; simulator invariants."""

from pathlib import Path

import numpy as np
import pytest

from sensorfish.physics.added_mass import added_mass_coriolis_into
from sensorfish.physics.hydrostatics import hydrostatic_into
from sensorfish.physics.rigid_body import rigid_body_coriolis_forces, rigid_body_mass_matrix
from sensorfish.physics.rotation import random_quaternions, rotation_matrix
from sensorfish.vehicles.io import load_model
from sensorfish.physics.rigid_body import skew
from sensorfish.vehicles.matrices import added_mass_coriolis_matrix, restoring_forces, rigid_body_coriolis_matrix
from sensorfish.vehicles.output_error import fit_output_error
from sensorfish.vehicles.simulate import VehicleSystem, initial_state, simulate

TORPEDO = Path(__file__).with_name("data") / "synthetic_torpedo.toml"


def random_body(rng):
    mass = rng.uniform(1, 100)
    r_g = rng.normal(0, 0.1, 3)
    a = rng.normal(size=(3, 3))
    inertia = a @ a.T + 3 * np.eye(3)
    return mass, r_g, inertia


def test_fossen_form_equals_core_rigid_body_equations_for_random_states():
    rng = np.random.default_rng(0)
    for _ in range(50):
        mass, r_g, inertia = random_body(rng)
        nu = rng.normal(size=6)
        c = rigid_body_coriolis_matrix(mass, r_g, inertia, nu)
        np.testing.assert_allclose(c @ nu, rigid_body_coriolis_forces(mass, r_g, inertia, nu), rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(c, -c.T, atol=1e-12)  # Fossen's parametrisation is skew-symmetric
        blocks = np.block([[mass * np.eye(3), -mass * skew(r_g)], [mass * skew(r_g), inertia]])
        np.testing.assert_array_equal(rigid_body_mass_matrix(mass, r_g, inertia), blocks)


def test_added_mass_coriolis_matches_core_and_is_skew():
    rng = np.random.default_rng(1)
    for _ in range(20):
        a = rng.normal(size=(6, 6))
        added = a @ a.T
        nu_r = rng.normal(size=6)
        c = added_mass_coriolis_matrix(added, nu_r)
        core = np.empty(6)
        added_mass_coriolis_into(added, nu_r, core)
        np.testing.assert_allclose(c @ nu_r, core, rtol=1e-11, atol=1e-11)
        np.testing.assert_allclose(c, -c.T, atol=1e-12)


def test_restoring_forces_match_core_hydrostatics():
    rng = np.random.default_rng(2)
    for e in random_quaternions(rng, 10):
        Q = rotation_matrix(e)
        r_g = rng.normal(0, 0.05, 3)
        core = np.empty(6)
        hydrostatic_into(12.0, 10.0, r_g, Q @ np.array([0.0, 0.0, 9.80665]), core)
        ours = -restoring_forces(12.0 * 9.80665, 10.0 * 9.80665, r_g, np.zeros(3), Q)
        np.testing.assert_allclose(ours, core, rtol=1e-12, atol=1e-12)


def conservative(model):
    """The torpedo with every load coefficient zeroed and C_A from its added masses."""
    zero = {c.name: 0.0 for c in model.load_coefficients}
    return model.with_values(zero).__class__(**{**model.with_values(zero).__dict__, "added_mass_coriolis": True})


def energy(model, states):
    mass = model.mass_matrix()
    kinetic = 0.5 * np.einsum("ni,ij,nj->n", states[:, 7:13], mass, states[:, 7:13])
    r_g = np.array(model.rigid_body.center_of_mass)
    # gravity potential of the centre of mass (z down): -W z_cm; buoyancy at the origin: +B z
    z_cm = states[:, 2] + np.array([rotation_matrix(e).T @ r_g for e in states[:, 3:7]])[:, 2]
    return kinetic - model.weight * z_cm + model.buoyancy * states[:, 2]


def test_unforced_motion_conserves_energy_in_still_water():
    model = conservative(load_model(TORPEDO))
    state0 = initial_state(euler=(0.3, -0.2, 0.5), nu=(1.0, 0.3, -0.2, 0.5, 0.2, -0.3))
    run = simulate(model, state0, np.linspace(0, 5, 51), rtol=1e-11, atol=1e-12)
    e = energy(model, run.states)
    assert np.max(np.abs(e - e[0])) < 1e-7 * abs(e[0])
    assert np.max(np.abs(np.linalg.norm(run.states[:, 3:7], axis=1) - 1)) < 1e-12


def test_uniform_current_only_advects_the_relative_motion():
    model = load_model(TORPEDO)
    current = np.array([0.4, -0.3, 0.1])
    times = np.linspace(0, 4, 21)
    still = simulate(model, initial_state(euler=(0.1, 0.2, 0.3), nu=(1.2, 0.2, 0.1, 0.3, -0.2, 0.4)), times)
    start = still.states[0].copy()
    start[7:10] += rotation_matrix(start[3:7]) @ current  # same relative velocity
    moving = simulate(model, start, times, current=current)
    np.testing.assert_allclose(moving.states[:, 3:7], still.states[:, 3:7], atol=1e-7)
    np.testing.assert_allclose(moving.position - still.position, np.outer(times, current), atol=1e-7)


def test_simulation_refuses_missing_coefficients():
    model = load_model(TORPEDO)
    from dataclasses import replace
    broken = replace(model, coefficients=tuple(replace(c, value=None) if c.name == "N_r" else c for c in model.coefficients))
    with pytest.raises(Exception, match="N_r"):
        VehicleSystem.build(broken)


def test_output_error_fit_recovers_coefficients_from_free_motion():
    model = load_model(TORPEDO)
    times = np.linspace(0, 4, 41)
    state0 = initial_state(nu=(1.5, 0.3, 0.0, 0.0, 0.0, -0.3))
    tau = np.array([22.5, 0, 0, 0, 0, 0])
    record = simulate(model, state0, times, tau=tau, rtol=1e-10, atol=1e-12)
    names = ["Y_v", "N_r"]
    start = {n: 1.3 * model.coefficient(n).value for n in names}
    fit = fit_output_error(model, names, times, record.states, tau=tau, initial=start, rtol=1e-10, atol=1e-12)
    for estimate in fit.estimates:
        assert estimate.value == pytest.approx(model.coefficient(estimate.name).value, rel=1e-5)
