"""Sample fields: divergence-free, the design discharge/head/tip speed, blade geometry, strike fraction."""

import numpy as np
import pytest

from sensorfish.fields import synthetic
from sensorfish.fields.base import STATUS_IN_SOLID, STATUS_OK
from sensorfish.fields.sampling import sample_flow_points, sample_solids_points


@pytest.fixture(scope="module")
def fields():
    return {name: getattr(synthetic, name)() for name in ("kaplan", "spillway", "rotor")}


@pytest.mark.parametrize("name", ["kaplan", "spillway", "rotor"])
def test_divergence_small_away_from_solids(fields, rng, name):
    field = fields[name]
    ff = field.to_flow_field()
    lo, hi = field.bounds[:, 0], field.bounds[:, 1]
    pts = lo + (hi - lo) * rng.random((20000, 3))
    out, status = sample_flow_points(ff, pts, 0.3)
    solid, _ = sample_solids_points(ff, pts, 0.3)
    h = max(np.diff(a).max() for a in (field.x, field.y, field.z))
    ok = (status == STATUS_OK) & (solid[:, 0] > 2 * h)
    assert ok.sum() > 2000
    G = out[ok, 3:12].reshape(-1, 3, 3)
    ratio = np.abs(np.trace(G, axis1=1, axis2=2)) / np.linalg.norm(G, axis=(1, 2))
    assert np.median(ratio) < 0.05
    assert np.percentile(ratio, 95) < 0.15


def _section_flux(ff, z, radius, n=161, time=0.0):
    """Discharge through the disc at depth z (trapezoid on the absolute u_z)."""
    s = np.linspace(-radius, radius, n)
    X, Y = np.meshgrid(s, s, indexing="ij")
    pts = np.column_stack([X.ravel(), Y.ravel(), np.full(X.size, z)])
    out, status = sample_flow_points(ff, pts, time)
    uz = np.where(status == STATUS_OK, out[:, 2], 0.0).reshape(n, n)
    return np.trapezoid(np.trapezoid(uz, s, axis=1), s)


def test_kaplan_design_point(fields):
    spec = synthetic.KaplanSpec()
    ff = fields["kaplan"].to_flow_field()
    # discharge through the intake and the draft tube
    for z in (-5.0, 5.0):
        assert _section_flux(ff, z, 3.95, time=0.2) == pytest.approx(spec.discharge, rel=0.04)
    tip_speed = spec.omega * spec.runner_diameter / 2
    assert 30 < tip_speed < 40 and 75 <= spec.rpm <= 120
    # Euler's turbine equation from the sampled swirl above and below the runner
    def angular_momentum(z):
        r = 2.2
        angles = np.linspace(0, 2 * np.pi, 73)[:-1]
        pts = np.column_stack([r * np.cos(angles), r * np.sin(angles), np.full(angles.size, z)])
        out, status = sample_flow_points(ff, pts, 0.37)
        assert np.all(status == STATUS_OK)
        u_theta = -out[:, 0] * np.sin(angles) + out[:, 1] * np.cos(angles)
        return r * u_theta.mean(), out
    k_in, above = angular_momentum(-1.9)
    k_out, below = angular_momentum(1.9)
    assert spec.omega * (k_in - k_out) / 9.80665 == pytest.approx(spec.head * spec.efficiency, rel=0.05)
    assert 5 < above[:, 2].mean() < 10
    assert k_out / k_in < 0.2


def test_kaplan_blades_rotate_with_the_runner(fields):
    spec = synthetic.KaplanSpec()
    ff = fields["kaplan"].to_flow_field()
    r, z = 2.0, 0.0
    angles = np.linspace(0, 2 * np.pi, 721)[:-1]
    pts = np.column_stack([r * np.cos(angles), r * np.sin(angles), np.full(angles.size, z)])

    def blade_centres(time):
        solid, status = sample_solids_points(ff, pts, time)
        inside = (solid[:, 0] < 0) & (solid[:, 4] == 2)
        starts = np.flatnonzero(inside & ~np.roll(inside, 1))
        return starts, solid
    starts, solid = blade_centres(0.0)
    assert starts.size == spec.n_blades
    # surface velocity of a blade is Omega x r
    on_blade = (solid[:, 4] == 2) & (np.abs(solid[:, 0]) < 0.3)
    expected = np.cross([0, 0, spec.omega], pts[on_blade] - solid[on_blade, 0:1] * solid[on_blade, 1:4])
    np.testing.assert_allclose(solid[on_blade, 5:8], expected, atol=1e-6)
    dt = 0.05
    later, _ = blade_centres(dt)
    shift = np.degrees(spec.omega * dt)
    moved = ((later[:, None] - starts[None, :]) * 0.5) % 360
    assert np.min(np.abs(moved - shift), axis=1).max() < 1.0


def test_spillway_unit_discharge_jet_and_roller(fields):
    spec = synthetic.SpillwaySpec()
    field = fields["spillway"]
    ff = field.to_flow_field()
    z = np.linspace(field.z[0], field.z[-1], 4001)
    for x in (17.0, 30.0, 55.0):
        pts = np.column_stack([np.full(z.size, x), np.full(z.size, 2.0), z])
        out, status = sample_flow_points(ff, pts)
        u = np.where(status == STATUS_OK, out[:, 0], 0.0)
        # the cell next to the surface reports outside; allow for its share
        assert np.trapezoid(u, z) == pytest.approx(spec.unit_discharge, rel=0.06)
    jet, _ = sample_flow_points(ff, [[1.0, 2.0, spec.chute_top - 0.5 * spec.chute_depth]])
    assert np.linalg.norm(jet[0, :3]) == pytest.approx(spec.unit_discharge / spec.chute_depth, rel=0.15)
    roller, st = sample_flow_points(ff, [[20.0, 2.0, 1.0], [20.0, 2.0, 9.0]])
    assert np.all(st == STATUS_OK) and roller[0, 0] < 0 < roller[1, 0]
    assert roller[1, 0] - roller[0, 0] > 5.0  # a strong shear layer
    air, st = sample_flow_points(ff, [[40.0, 2.0, -1.0]])
    assert st[0] != STATUS_OK


def test_rotor_uniform_absolute_flow_and_blade_time_fraction(fields):
    spec = synthetic.RotorSpec()
    ff = fields["rotor"].to_flow_field()
    rng = np.random.default_rng(3)
    pts = np.column_stack([rng.uniform(-0.3, 0.3, (500, 2)), rng.uniform(-0.5, 0.5, 500)])
    out, status = sample_flow_points(ff, pts, rng.uniform(0, 1))
    ok = status == STATUS_OK
    np.testing.assert_allclose(out[ok, :3], np.tile([0, 0, spec.axial_velocity], (ok.sum(), 1)), atol=1e-5)
    np.testing.assert_allclose(out[ok, 3:12], 0.0, atol=1e-4)
    # a fixed point in the blade plane is inside a blade N t / (2 pi r) of the time
    r = 0.3
    times = np.linspace(0, 1.0 / spec.rev_per_s, 4001)[:-1]
    _, status = sample_flow_points(ff, np.tile([r, 0.0, 0.0], (times.size, 1)), times)
    inside = status == STATUS_IN_SOLID
    expected = spec.n_blades * spec.blade_thickness / (2 * np.pi * r)
    assert np.mean(inside) == pytest.approx(expected, rel=0.2)


@pytest.mark.parametrize("name", ["kaplan", "spillway", "rotor"])
def test_committed_sample_is_what_its_generator_makes(fields, name):
    from pathlib import Path

    from sensorfish.fields.native import load_field

    stored = load_field(Path(__file__).resolve().parents[2] / "cfd_fields" / f"{name}.h5")
    made = fields[name]
    assert stored.shape == made.shape and stored.dtype == made.dtype
    # to the stored precision, not bit for bit: the generators call NumPy's transcendental
    # functions, whose last bit moves between NumPy releases (2.4.6 moved four near-zero
    # spillway values by 2e-12 m/s); a changed generator moves values by far more
    resolution = np.finfo(stored.dtype).eps * np.nanmax(np.abs(stored.velocity))
    np.testing.assert_allclose(stored.velocity, made.velocity, rtol=0.0, atol=resolution)
    assert np.array_equal(np.isnan(stored.velocity), np.isnan(made.velocity))
    np.testing.assert_array_equal(stored.solids.tag, made.solids.tag)
    assert stored.solids.names == made.solids.names and stored.frame == made.frame
