"""The fast gridded sampler gives the results of the frozen straightforward implementation.

``reference_sampler.py`` is a copy of ``sample_grid_flow`` / ``sample_grid_solids`` taken
before the allocation-free rewrite. Every slot must agree to 1e-12 relative to the size of
its block (velocity, gradient, dV/dt, ...) at that point, statuses must be equal and NaN
must appear in the same slots, over the code paths: uniform and non-uniform axes, float32
and float64, nodes without data (one-sided differences), solids, pressure/k/epsilon,
steady, unsteady and periodic records, rotating frames with relative and absolute
velocity, and the three committed sample fields.
"""

from pathlib import Path

import numpy as np
import pytest
from reference_sampler import reference_flow_points, reference_solids_points

from sensorfish.fields.base import (
    FLOW_DISSIPATION,
    FLOW_DVDT,
    FLOW_DVORTICITY_DT,
    FLOW_GRADIENT,
    FLOW_PRESSURE,
    FLOW_TKE,
    FLOW_VELOCITY,
    FLOW_VORTICITY_GRAD,
    SOLID_DISTANCE,
    SOLID_NORMAL,
    SOLID_TAG,
    SOLID_VELOCITY,
    STATUS_IN_SOLID,
    STATUS_OK,
    STATUS_OUTSIDE,
)
from sensorfish.fields.grid import RotatingFrame, Solids, from_function
from sensorfish.fields.native import load_field
from sensorfish.fields.sampling import sample_flow_points, sample_solids_points

CFD_FIELDS = Path(__file__).resolve().parents[2] / "cfd_fields"

FLOW_BLOCKS = [slice(FLOW_VELOCITY, FLOW_VELOCITY + 3), slice(FLOW_GRADIENT, FLOW_GRADIENT + 9),
               slice(FLOW_DVDT, FLOW_DVDT + 3), slice(FLOW_VORTICITY_GRAD, FLOW_VORTICITY_GRAD + 9),
               slice(FLOW_DVORTICITY_DT, FLOW_DVORTICITY_DT + 3), slice(FLOW_PRESSURE, FLOW_PRESSURE + 1),
               slice(FLOW_TKE, FLOW_TKE + 1), slice(FLOW_DISSIPATION, FLOW_DISSIPATION + 1)]
SOLID_BLOCKS = [slice(SOLID_DISTANCE, SOLID_DISTANCE + 1), slice(SOLID_NORMAL, SOLID_NORMAL + 3),
                slice(SOLID_TAG, SOLID_TAG + 1), slice(SOLID_VELOCITY, SOLID_VELOCITY + 3)]

X_AXIS = np.array([-1.0, -0.7, -0.1, 0.4, 0.45, 1.2, 2.0, 2.1])
Y_AXIS = np.array([0.0, 0.2, 0.9, 1.0, 1.6, 2.5])
Z_AXIS = np.array([-2.0, -1.0, -0.2, 0.3, 1.1, 1.5, 1.9])


def smooth(X, Y, Z, t):
    return (np.sin(1.3 * X + t) * np.cos(0.7 * Y) + Z ** 2, np.cos(X + 0.5 * Z) * Y * (1.0 + 0.3 * t),
            np.sin(Y * Z) + 0.3 * X * Y - 0.2 * t * Z)


def scalars(field, t_scale=0.0):
    X, Y, Z = np.meshgrid(field.x, field.y, field.z, indexing="ij")
    stack = []
    for t in field.times:
        stack.append(1e5 + 1e3 * Z + 50.0 * X * Y + t_scale * t)
    return np.array(stack)


def solids_for(x, y, z, rotating=frozenset()):
    X, Y, Z = np.meshgrid(x, y, z, indexing="ij")
    sdf = np.sqrt((X - 0.4) ** 2 + (Y - 1.0) ** 2 + (Z + 0.1) ** 2) - 0.45
    tag = np.where(X > 0.5, 1, 0).astype(np.int32)
    return Solids(sdf, tag, {0: "wall", 1: "blade"}, rotating=rotating)


def with_holes(field):
    """Nodes without data: a corner, an edge node, an interior node (one-sided differences)."""
    vel = field.velocity.copy()
    vel[:, 0, 0, 0] = np.nan
    vel[:, 3, 2, 6] = np.nan
    vel[:, 5, 1, 3, 1] = np.nan
    vel[:, 7, 4, 2] = np.nan
    return field.__class__(**{**field.__dict__, "velocity": vel})


def field_cases():
    steady = from_function(X_AXIS, Y_AXIS, Z_AXIS, smooth)
    steady = steady.__class__(**{**steady.__dict__, "pressure": scalars(steady), "tke": 0.01 + scalars(steady) * 1e-7,
                                 "dissipation": 0.002 + scalars(steady) * 1e-8,
                                 "solids": solids_for(X_AXIS, Y_AXIS, Z_AXIS)})
    cases = {"steady_nonuniform_holes_solids": with_holes(steady),
             "steady_nonuniform_float32": with_holes(steady).astype(np.float32)}
    uniform = np.linspace(-1.0, 2.0, 9)
    cases["steady_uniform_plain"] = from_function(uniform, np.linspace(0.0, 2.5, 7), np.linspace(-2.0, 1.9, 8), smooth)
    periodic = from_function(X_AXIS, Y_AXIS, Z_AXIS, smooth, times=(0.0, 0.4, 1.1), period=1.5)
    cases["periodic_three_snapshots"] = with_holes(
        periodic.__class__(**{**periodic.__dict__, "pressure": scalars(periodic, 7.0)}))
    frame = RotatingFrame(axis=(0.3, -0.2, 0.9), centre=(0.4, 1.0, 0.0), omega=2.3, reference_time=0.4)
    cases["rotating_relative_unsteady_solids"] = from_function(
        X_AXIS, Y_AXIS, Z_AXIS, smooth, times=(0.0, 0.5, 2.0), frame=frame,
        solids=solids_for(X_AXIS, Y_AXIS, Z_AXIS, rotating={1}))
    absolute = RotatingFrame(axis=(0.0, 0.0, 1.0), centre=(0.4, 1.0, 0.0), omega=-1.7, velocity_is_relative=False)
    cases["rotating_absolute_steady_float32"] = with_holes(
        from_function(X_AXIS, Y_AXIS, Z_AXIS, smooth, frame=absolute, dtype=np.float32))
    for name in ("kaplan", "rotor", "spillway"):
        cases[name] = load_field(CFD_FIELDS / f"{name}.h5")
    return cases


CASES = field_cases()


def probe_points(field, rng, n=1500):
    """Random points (some outside), points on nodes and on cell faces, and times."""
    lo, hi = field.bounds[:, 0], field.bounds[:, 1]
    span = hi - lo
    if field.frame is not None:
        centre = np.asarray(field.frame.centre)
        lo, hi = centre - np.max(np.abs(field.bounds - centre[:, None])), centre + np.max(
            np.abs(field.bounds - centre[:, None]))
        span = hi - lo
    random = lo - 0.05 * span + 1.1 * span * rng.random((n, 3))
    axes = (field.x, field.y, field.z)
    nodes = np.stack([a[rng.integers(0, a.size, n // 5)] for a in axes], axis=1)
    faces = lo + span * rng.random((n // 5, 3))
    faces[:, 1] = field.y[rng.integers(0, field.y.size, n // 5)]
    pts = np.concatenate([random, nodes, faces, [[np.nan, 0.0, 0.0]]])
    t0, t1 = field.times[0], field.times[-1]
    pad = 0.3 * (t1 - t0) if field.period == 0.0 else 2.0 * field.period
    times = rng.uniform(t0 - pad, t1 + pad, pts.shape[0])
    times[: n // 10] = rng.choice(field.times, n // 10)
    return pts, times


def assert_same(new, ref, new_status, ref_status, blocks):
    np.testing.assert_array_equal(new_status, ref_status)
    np.testing.assert_array_equal(np.isnan(new), np.isnan(ref))
    for block in blocks:
        a, b = new[:, block], ref[:, block]
        finite = np.isfinite(b)
        np.testing.assert_array_equal(a[~finite & ~np.isnan(b)], b[~finite & ~np.isnan(b)])
        scale = np.max(np.where(finite, np.abs(b), 0.0), axis=1, keepdims=True)
        diff = np.abs(np.where(finite, a, 0.0) - np.where(finite, b, 0.0))
        excess = diff - 1e-12 * scale
        assert np.all(excess <= 0.0), (block, float(np.max(excess)))


@pytest.mark.parametrize("name", list(CASES))
def test_sample_flow_matches_reference(name, rng):
    field = CASES[name]
    ff = field.to_flow_field()
    pts, times = probe_points(field, rng)
    new, status = sample_flow_points(ff, pts, times)
    ref, ref_status = reference_flow_points(ff, pts, times)
    assert_same(new, ref, status, ref_status, FLOW_BLOCKS)
    # the comparison must cover samples in the fluid, not only NaN
    assert np.count_nonzero(status == STATUS_OK) > 100
    if field.solids is not None and name != "rotor":
        assert np.any(status == STATUS_IN_SOLID)
    assert np.any(status == STATUS_OUTSIDE)


@pytest.mark.parametrize("name", list(CASES))
def test_sample_solids_matches_reference(name, rng):
    field = CASES[name]
    ff = field.to_flow_field()
    pts, times = probe_points(field, rng)
    new, status = sample_solids_points(ff, pts, times)
    ref, ref_status = reference_solids_points(ff, pts, times)
    assert_same(new, ref, status, ref_status, SOLID_BLOCKS)
    assert np.count_nonzero(status == STATUS_OK) > 100


def test_time_derivatives_are_exactly_zero_in_steady_inertial_fields(rng):
    """The steady fast path must report dV/dt = d(omega)/dt = 0, not skip writing them."""
    field = CASES["steady_nonuniform_holes_solids"]
    pts, times = probe_points(field, rng)
    out, status = sample_flow_points(field.to_flow_field(), pts, times)
    ok = status == STATUS_OK
    assert np.all(out[ok, FLOW_DVDT:FLOW_DVDT + 3] == 0.0)
    assert np.all(out[ok, FLOW_DVORTICITY_DT:FLOW_DVORTICITY_DT + 3] == 0.0)


@pytest.mark.parametrize("name", list(CASES))
def test_precomputed_nodal_gradients_give_the_same_bits_as_forming_them_per_sample(name, rng):
    from sensorfish.fields.interpolation import NO_NODAL_GRADIENTS, nodal_gradients

    field = CASES[name]
    ff = field.to_flow_field()
    assert ff.nodal_gradient.shape == field.velocity.shape[:4] + (9,)
    # over the memory budget the lowered field carries none and the sampler forms them
    assert nodal_gradients(field.velocity, field.x, field.y, field.z, budget_bytes=1024).size == 0
    pts, times = probe_points(field, rng)
    precomputed, status = sample_flow_points(ff, pts, times)
    formed, formed_status = sample_flow_points(ff._replace(nodal_gradient=NO_NODAL_GRADIENTS), pts, times)
    np.testing.assert_array_equal(status, formed_status)
    np.testing.assert_array_equal(precomputed, formed)  # NaN in the same slots, all else bit for bit
    assert np.count_nonzero(np.isfinite(precomputed[:, FLOW_VORTICITY_GRAD])) > 100
