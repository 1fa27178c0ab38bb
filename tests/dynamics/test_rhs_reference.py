"""The Numba right-hand side equals the independent NumPy/SciPy matrix-form assembly to 1e-10."""

import zlib

import numpy as np
import pytest

from sensorfish.dynamics.reference import reference_rhs
from sensorfish.dynamics.rhs import rigid_body_rhs
from sensorfish.fields import analytic
from sensorfish.fields.sampling import sample_flow
from sensorfish.physics.body import Body, Fluid, body_model, seed001_body, sensor_fish
from sensorfish.physics.rotation import random_quaternions, rotation_matrix

FIELDS = [
    analytic.uniform([2.0, -0.5, 0.3]),
    analytic.parabolic(4.0, 2.0, base=(0.0, 0.0, 0.5)),
    analytic.simple_shear(12.0),
    analytic.solid_rotation([0.3, -1.0, 2.0], centre=(0.1, 0.2, -0.3)),
]
BODIES = [
    sensor_fish(),
    seed001_body((0.02, 0.0, 0.0)),
    Body("cylinder", 0.1, 0.02, 0.035, center_of_mass=(0.01, -0.002, 0.003)),
    Body.from_density("spheroid", 0.05, 0.01, 1200.0),
    Body.from_density("spheroid", 0.05, 0.01, 1200.0, hydrodynamics="low_re", center_of_mass=(0, 0, 0.001)),
    Body.from_density("sphere", 1e-3, 1e-3, 1600.0),
    Body.from_density("sphere", 1e-4, 1e-4, 1600.0, hydrodynamics="low_re"),
]


@pytest.mark.parametrize("body", BODIES, ids=lambda b: f"{b.shape}-{b.hydrodynamics}")
@pytest.mark.parametrize("field", FIELDS, ids=["uniform", "parabolic", "shear", "rotation"])
def test_kernel_matches_reference(body, field):
    # a str's hash() changes with PYTHONHASHSEED, so it cannot seed a reproducible test
    rng = np.random.default_rng(zlib.crc32(f"{body.shape}-{body.hydrodynamics}-{field.kind}".encode()))
    model = body_model(body, Fluid())
    mass_norm = np.linalg.norm(np.linalg.inv(model.inverse_mass), 2)
    derivative = np.empty(13)
    flow = np.empty(30)
    # body speeds scaled with the body (a 0.1 mm sphere at 2 m/s would be far outside its model)
    speed = 2.0 * min(1.0, body.length / 0.05)
    for quaternion in random_quaternions(rng, 10):
        state = np.concatenate([rng.normal(size=3), quaternion, rng.normal(scale=speed, size=3),
                                rng.normal(scale=5.0, size=3)])
        assert rigid_body_rhs(0.3, state, model, field, derivative, flow) == 0
        expected = reference_rhs(0.3, state, model, field)
        # The velocity-product (Coriolis, Munk) terms are cross products of a momentum with a velocity,
        # each rounded at eps |M| |nu|^2 whatever the order of evaluation; on a 1 mm sphere at 8 m/s
        # slip that rounding of its Munk moment (zero in exact arithmetic) divided by its tiny inertia
        # is 1e-10 of its angular acceleration, in either engine.
        sample_flow(field, state[:3], 0.3, flow)
        slip = np.linalg.norm(state[7:10]) + np.linalg.norm(flow[:3])
        momentum_rounding = 2 * np.finfo(float).eps * mass_norm * slip**2
        # relative to each block's size: position, quaternion, linear and angular acceleration
        for block in (slice(0, 3), slice(3, 7), slice(7, 10), slice(10, 13)):
            scale = np.max(np.abs(expected[block]))
            rows = slice(block.start - 7, block.stop - 7)
            floor = np.linalg.norm(model.inverse_mass[rows], 2) * momentum_rounding if block.start >= 7 else 0.0
            assert np.max(np.abs(derivative[block] - expected[block])) <= 1e-10 * scale + floor


def coefficient_vehicles():
    """Lowered coefficient models (hydrodynamics = MODEL_COEFFICIENTS): the synthetic torpedo
    test model with constant deflections and thrust, with and without Kirchhoff terms, and
    seed 002's Visor3 polynomial (missing values zeroed) on made-up mass properties."""
    from dataclasses import replace
    from pathlib import Path

    from sensorfish.vehicles.io import load_model, shipped_model_path
    from sensorfish.vehicles.lowering import vehicle_body_model
    from sensorfish.vehicles.model import RigidBody

    torpedo = load_model(Path(__file__).parents[1] / "vehicles" / "data" / "synthetic_torpedo.toml")
    visor3 = load_model(shipped_model_path("visor3")).with_missing_as_zero().with_coefficients(
        {"X_udot": -12.0, "Y_vdot": -35.0, "Z_wdot": -40.0, "K_pdot": -0.6, "M_qdot": -1.1, "N_rdot": -1.0})
    visor3 = replace(visor3, added_mass_coriolis=True, rigid_body=RigidBody(
        50.0, (0.01, 0.0, 0.02), ((1.2, 0.0, 0.1), (0.0, 2.0, 0.0), (0.1, 0.0, 2.2)), 0.049))
    return {
        "torpedo": vehicle_body_model(torpedo, controls={"dr": 0.1, "ds": -0.05}, tau=(20.0, 0, 0, 0, 0, 0.5)),
        "torpedo-kirchhoff": vehicle_body_model(replace(torpedo, added_mass_coriolis=True)),
        "visor3": vehicle_body_model(visor3),
    }


@pytest.mark.parametrize("vehicle", ["torpedo", "torpedo-kirchhoff", "visor3"])
@pytest.mark.parametrize("field", FIELDS, ids=["uniform", "parabolic", "shear", "rotation"])
def test_kernel_matches_reference_for_coefficient_vehicles(vehicle, field):
    model = coefficient_vehicles()[vehicle]
    rng = np.random.default_rng(len(vehicle) + 100 * field.kind)
    derivative = np.empty(13)
    flow = np.empty(30)
    for quaternion in random_quaternions(rng, 10):
        state = np.concatenate([rng.normal(size=3), quaternion, rng.normal(scale=1.5, size=3),
                                rng.normal(scale=1.0, size=3)])
        assert rigid_body_rhs(0.3, state, model, field, derivative, flow) == 0
        expected = reference_rhs(0.3, state, model, field)
        for block in (slice(0, 3), slice(3, 7), slice(7, 10), slice(10, 13)):
            scale = np.max(np.abs(expected[block]))
            assert np.max(np.abs(derivative[block] - expected[block])) <= 1e-10 * scale
