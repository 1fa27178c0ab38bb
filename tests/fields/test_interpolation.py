"""Interpolation kernels: exactness, convergence order, time wrap, rotating frame, statuses."""

import numpy as np
import pytest

from sensorfish.fields import analytic
from sensorfish.fields.base import (
    FLOW_DVDT,
    FLOW_DVORTICITY_DT,
    FLOW_GRADIENT,
    FLOW_PRESSURE,
    FLOW_VELOCITY,
    FLOW_VORTICITY_GRAD,
    STATUS_IN_SOLID,
    STATUS_OK,
    STATUS_OUTSIDE,
)
from sensorfish.fields.grid import GriddedField, RotatingFrame, Solids, from_function
from sensorfish.fields.interpolation import find_cell, rotation_matrix, velocity_and_gradient
from sensorfish.fields.sampling import sample_flow_points, sample_solids_points

X_AXIS = np.array([-1.0, -0.7, -0.1, 0.4, 0.45, 1.2, 2.0])
Y_AXIS = np.array([0.0, 0.2, 0.9, 1.0, 1.6])
Z_AXIS = np.array([-2.0, -1.0, -0.2, 0.3, 1.1, 1.5])

A = np.array([[0.3, -1.2, 2.0], [0.7, 0.1, -0.4], [-1.5, 0.8, 0.25]])
B = np.array([1.0, -2.0, 0.5])


def linear(X, Y, Z, t):
    P = np.stack([X, Y, Z], axis=-1)
    V = P @ A.T + B
    return V[..., 0], V[..., 1], V[..., 2]


def random_points(rng, n, field):
    lo, hi = field.bounds[:, 0], field.bounds[:, 1]
    return lo + (hi - lo) * rng.random((n, 3))


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
def test_linear_field_exact_on_nonuniform_grid(rng, dtype):
    field = from_function(X_AXIS, Y_AXIS, Z_AXIS, linear, dtype=dtype)
    pts = random_points(rng, 300, field)
    out, status = sample_flow_points(field.to_flow_field(), pts)
    assert np.all(status == STATUS_OK)
    tol = 1e-12 if dtype == np.float64 else 2e-5
    np.testing.assert_allclose(out[:, FLOW_VELOCITY:FLOW_VELOCITY + 3], pts @ A.T + B, atol=tol)
    np.testing.assert_allclose(out[:, FLOW_GRADIENT:FLOW_GRADIENT + 9], np.tile(A.ravel(), (300, 1)),
                               atol=tol * 10)
    np.testing.assert_allclose(out[:, FLOW_VORTICITY_GRAD:FLOW_VORTICITY_GRAD + 9], 0.0, atol=tol * 100)
    np.testing.assert_allclose(out[:, FLOW_DVDT:FLOW_DVDT + 3], 0.0)
    assert np.all(np.isnan(out[:, FLOW_PRESSURE]))


@pytest.mark.parametrize("stored", [True, False], ids=["stored_nodal_gradients", "formed_nodal_gradients"])
def test_fast_light_path_matches_full_sampler(rng, stored):
    # more points than one locality block, every tenth outside the grid: the gathered,
    # sampled and scattered blocks must put each result back on its own row
    from sensorfish.fields.interpolation import LOCALITY_BLOCK, NO_NODAL_GRADIENTS

    field = from_function(np.linspace(0, 1, 9), np.linspace(0, 2, 5), np.linspace(-1, 0, 7),
                          lambda X, Y, Z, t: (np.sin(X * 3), Y * Z, np.cos(Z + X)))
    ff = field.to_flow_field()
    if not stored:
        ff = ff._replace(nodal_gradient=NO_NODAL_GRADIENTS)
    n = 2 * LOCALITY_BLOCK + 57
    pts = random_points(rng, n, field)
    outside = np.arange(n) % 10 == 3
    pts[outside, 1] += 2.5
    v = np.empty((n, 3))
    g = np.empty((n, 3, 3))
    assert velocity_and_gradient(ff, pts, v, g) == outside.sum()
    assert np.all(np.isnan(v[outside])) and np.all(np.isnan(g[outside]))
    out, status = sample_flow_points(ff, pts)
    assert np.array_equal(status != STATUS_OK, outside)
    np.testing.assert_allclose(v[~outside], out[~outside, :3], rtol=0, atol=1e-14)
    np.testing.assert_allclose(g[~outside].reshape(-1, 9), out[~outside, 3:12], rtol=0, atol=1e-12)


def test_cell_search_uniform_and_nonuniform_agree(rng):
    axis = np.linspace(-3.0, 5.0, 41)
    for p in np.concatenate([rng.uniform(-3, 5, 500), axis]):
        i_u, f_u = find_cell(axis, True, p)
        i_n, f_n = find_cell(axis, False, p)
        assert axis[i_u] <= p <= axis[i_u + 1]
        assert abs((axis[i_u] + f_u * 0.2) - (axis[i_n] + f_n * 0.2)) < 1e-12
    assert find_cell(axis, True, 5.0000001)[0] == -1
    assert find_cell(axis, False, np.nan)[0] == -1


def test_quadratic_vorticity_gradient_exact_against_analytic_parabolic(rng):
    """Nodal-gradient Hessian is exact for quadratics, even on a non-uniform axis."""
    ref = analytic.parabolic(peak=4.0, half_width=2.0, base=(0.0, 0.0, 0.5))
    field = from_function(X_AXIS, np.array([-2.0, -1.3, -0.2, 0.5, 0.6, 1.4, 2.0]), Z_AXIS,
                          lambda X, Y, Z, t: (4.0 - Y ** 2, 0 * X, 0.5 + 0 * X))
    pts = random_points(rng, 200, field)
    out, status = sample_flow_points(field.to_flow_field(), pts)
    expected, _ = sample_flow_points(ref, pts)
    assert np.all(status == STATUS_OK)
    np.testing.assert_allclose(out[:, FLOW_VORTICITY_GRAD:FLOW_VORTICITY_GRAD + 9],
                               expected[:, FLOW_VORTICITY_GRAD:FLOW_VORTICITY_GRAD + 9], atol=1e-10)
    # trilinear values of a quadratic are second-order, not exact
    np.testing.assert_allclose(out[:, :3], expected[:, :3], atol=0.5)


def _wavy(X, Y, Z, t):
    return np.sin(1.3 * X) * np.cos(0.7 * Y) + Z * Y, np.cos(X + 0.5 * Z) * Y, np.sin(Y * Z) + 0.3 * X ** 2


def test_gradient_is_the_interpolant_of_numpys_second_order_nodal_gradients(rng):
    """An independent reference: np.gradient (second order inside and at the ends, any spacing)
    at the nodes, interpolated by SciPy's RegularGridInterpolator."""
    from scipy.interpolate import RegularGridInterpolator

    field = from_function(X_AXIS, Y_AXIS, Z_AXIS, _wavy)
    pts = random_points(rng, 300, field)
    out, status = sample_flow_points(field.to_flow_field(), pts)
    assert np.all(status == STATUS_OK)
    velocity = field.velocity[0]
    expected = np.empty((300, 3, 3))
    for c in range(3):
        nodal = np.gradient(velocity[..., c], X_AXIS, Y_AXIS, Z_AXIS, edge_order=2)
        for d in range(3):
            expected[:, c, d] = RegularGridInterpolator((X_AXIS, Y_AXIS, Z_AXIS), nodal[d])(pts)
    np.testing.assert_allclose(out[:, FLOW_GRADIENT:FLOW_GRADIENT + 9], expected.reshape(300, 9), rtol=0,
                               atol=1e-12)


def test_gradient_and_flow_acceleration_are_continuous_across_cell_faces(rng):
    """A body crossing a face sees no jump in (grad V) V (the derivative of the trilinear velocity
    jumps there by O(h |V''|): 0.08-1.4 /s on this grid)."""
    field = from_function(X_AXIS, Y_AXIS, Z_AXIS, _wavy)
    ff = field.to_flow_field()
    for axis, nodes in enumerate((X_AXIS, Y_AXIS, Z_AXIS)):
        for face in nodes[1:-1]:
            p = random_points(rng, 1, field)[0]
            below, above = p.copy(), p.copy()
            below[axis] = face - 1e-9
            above[axis] = face + 1e-9
            out, status = sample_flow_points(ff, np.array([below, above]))
            assert np.all(status == STATUS_OK)
            np.testing.assert_allclose(out[0, FLOW_GRADIENT:FLOW_GRADIENT + 9], out[1, FLOW_GRADIENT:FLOW_GRADIENT + 9],
                                       rtol=0, atol=1e-6)


def test_gradient_is_exact_for_quadratic_fields(rng):
    field = from_function(X_AXIS, Y_AXIS, Z_AXIS, relative_quadratic)
    pts = random_points(rng, 200, field)
    out, _ = sample_flow_points(field.to_flow_field(), pts)
    X, Y, Z = pts.T
    zero = 0 * X
    exact = np.stack([0.3 * Y, 0.3 * X, -0.4 * Z, -X, 0.1 * Z, 0.1 * Y, 0.2 + zero, 1.4 * Y, zero], axis=-1)
    np.testing.assert_allclose(out[:, FLOW_GRADIENT:FLOW_GRADIENT + 9], exact, rtol=0, atol=1e-11)


def _errors(n, pts):
    def smooth(X, Y, Z, t):
        return np.sin(X) * np.cos(Y), np.cos(X + Z), np.sin(Y * Z) + X * Y
    axis = np.linspace(0.0, 2.0, n)
    # a fixed non-uniform stretching, refined by halving
    stretched = 2.0 * (axis / 2.0) ** 1.3
    field = from_function(stretched, axis, axis, smooth)
    out, status = sample_flow_points(field.to_flow_field(), pts)
    X, Y, Z = pts.T
    u_exact = np.stack(smooth(X, Y, Z, 0), axis=-1)
    grad_exact = np.stack([
        np.cos(X) * np.cos(Y), -np.sin(X) * np.sin(Y), 0 * X,
        -np.sin(X + Z), 0 * X, -np.sin(X + Z),
        Y + 0 * X, Z * np.cos(Y * Z) + X, Y * np.cos(Y * Z)], axis=-1)
    return (np.max(np.abs(out[:, :3] - u_exact)), np.max(np.abs(out[:, 3:12] - grad_exact)))


def test_second_order_convergence_of_values_and_gradients(rng):
    """Both second order on a stretched grid (the derivative of the trilinear velocity, the
    gradient before the nodal interpolant, was first order)."""
    pts = rng.uniform(0.05, 1.95, (400, 3))
    errs = [_errors(n, pts) for n in (9, 17, 33, 65)]
    value_orders = [np.log2(errs[i][0] / errs[i + 1][0]) for i in range(3)]
    grad_orders = [np.log2(errs[i][1] / errs[i + 1][1]) for i in range(3)]
    assert 1.8 < value_orders[-1] < 2.3, value_orders
    assert 1.8 < grad_orders[-1] < 2.3, grad_orders


def test_time_interpolation_and_periodic_wrap():
    axis = np.linspace(0, 1, 3)
    snapshots = np.array([1.0, 3.0, -1.0])
    vel = np.zeros((3, 3, 3, 3, 3))
    vel[..., 0] = snapshots[:, None, None, None]
    field = GriddedField(x=axis, y=axis, z=axis, velocity=vel, times=[0.0, 1.0, 2.0], period=4.0)
    ff = field.to_flow_field()
    p = np.array([[0.3, 0.4, 0.5]])
    cases = [(0.5, 2.0, 2.0), (1.25, 2.0, -4.0), (3.0, 0.0, 1.0), (-1.0, 0.0, 1.0), (7.5, 0.5, 1.0), (4.5, 2.0, 2.0)]
    for t, u, dudt in cases:
        out, status = sample_flow_points(ff, p, t)
        assert status[0] == STATUS_OK
        assert out[0, 0] == pytest.approx(u)
        assert out[0, FLOW_DVDT] == pytest.approx(dudt)
    not_periodic = GriddedField(x=axis, y=axis, z=axis, velocity=vel, times=[0.0, 1.0, 2.0])
    out, status = sample_flow_points(not_periodic.to_flow_field(), p, 2.5)
    assert status[0] == STATUS_OUTSIDE and np.all(np.isnan(out))


def test_outside_nan_nodes_and_solids_give_status_and_nan():
    axis = np.linspace(0, 1, 5)
    field = from_function(axis, axis, axis, linear)
    vel = field.velocity.copy()
    vel[0, 4, 4, 4] = np.nan
    sdf = np.ones(field.shape)
    sdf[0, 0, 0] = -1.0
    holed = GriddedField(x=axis, y=axis, z=axis, velocity=vel,
                         solids=Solids(sdf, np.zeros(field.shape, np.int32), {0: "wall"}))
    pts = [[0.5, 0.5, 1.01], [0.95, 0.95, 0.95], [0.01, 0.01, 0.01], [0.5, 0.5, 0.5]]
    out, status = sample_flow_points(holed.to_flow_field(), pts)
    assert list(status) == [STATUS_OUTSIDE, STATUS_OUTSIDE, STATUS_IN_SOLID, STATUS_OK]
    assert np.all(np.isnan(out[:3]))
    assert np.all(np.isfinite(out[3, :27]))


def test_grid_of_solid_rotation_matches_analytic(rng):
    omega = np.array([0.2, -0.5, 1.3])
    centre = np.array([0.1, 0.2, -0.3])
    ref = analytic.solid_rotation(omega, centre)
    field = from_function(X_AXIS, Y_AXIS, Z_AXIS,
                          lambda X, Y, Z, t: tuple(np.cross(omega, np.stack([X, Y, Z], -1) - centre)
                                                   .transpose(3, 0, 1, 2)))
    pts = random_points(rng, 100, field)
    out, _ = sample_flow_points(field.to_flow_field(), pts)
    expected, _ = sample_flow_points(ref, pts)
    np.testing.assert_allclose(out[:, :27], expected[:, :27], atol=1e-12)


# --- rotating frame -------------------------------------------------------------------

AXIS = np.array([0.3, -0.2, 0.9]) / np.linalg.norm([0.3, -0.2, 0.9])
CENTRE = np.array([0.2, -0.1, 0.3])
OMEGA = 2.3


def relative_quadratic(X, Y, Z, t):
    return (0.4 + 0.3 * X * Y - 0.2 * Z ** 2, 1.0 - 0.5 * X ** 2 + 0.1 * Y * Z, 0.2 * X + 0.7 * Y ** 2)


def absolute_exact(x, t):
    """V_abs(x, t) = R [U(xi) + w x xi], xi = R^T (x - c), computed independently in NumPy."""
    R = np.empty((3, 3))
    rotation_matrix(AXIS, OMEGA * (t - 0.4), R)
    xi = R.T @ (x - CENTRE)
    U = np.array(relative_quadratic(*xi, t))
    return R @ (U + np.cross(OMEGA * AXIS, xi))


def _rotating_field(n=41):
    axis = np.linspace(-1.5, 1.5, n)
    return from_function(axis, axis, axis, relative_quadratic,
                         frame=RotatingFrame(axis=tuple(AXIS), centre=tuple(CENTRE), omega=OMEGA,
                                             reference_time=0.4))


def test_rotating_frame_against_the_exact_field(rng):
    """The gradient is exact for this quadratic relative field (the interpolated nodal gradients
    are); dV/dt = R [w x W - (dW/dxi)(w x xi)] then carries only the trilinear value's error."""
    ff = _rotating_field().to_flow_field()
    h = 1e-5
    for _ in range(10):
        x = rng.uniform(-0.5, 0.5, 3)
        t = rng.uniform(0, 3)
        out, status = sample_flow_points(ff, x, t)
        assert status[0] == STATUS_OK
        np.testing.assert_allclose(out[0, :3], absolute_exact(x, t), atol=3e-3)
        grad_exact = np.empty((3, 3))
        for j in range(3):
            e = np.zeros(3)
            e[j] = h
            grad_exact[:, j] = (absolute_exact(x + e, t) - absolute_exact(x - e, t)) / (2 * h)
        np.testing.assert_allclose(out[0, 3:12].reshape(3, 3), grad_exact, atol=1e-8)
        dvdt_exact = (absolute_exact(x, t + h) - absolute_exact(x, t - h)) / (2 * h)
        np.testing.assert_allclose(out[0, FLOW_DVDT:FLOW_DVDT + 3], dvdt_exact, atol=OMEGA * 3e-3)


def _vorticity_exact(x, t, h=1e-4):
    G = np.empty((3, 3))
    for j in range(3):
        e = np.zeros(3)
        e[j] = h
        G[:, j] = (absolute_exact(x + e, t) - absolute_exact(x - e, t)) / (2 * h)
    return 0.5 * np.array([G[2, 1] - G[1, 2], G[0, 2] - G[2, 0], G[1, 0] - G[0, 1]])


def test_rotating_frame_vorticity_gradient_and_rate_against_exact_field(rng):
    """Vorticity gradient and d(omega)/dt exact for a quadratic field; dV/dt second order.

    d(omega)/dt carries w x omega_W, omega_W from the interpolated nodal gradients (exact here;
    with the derivative of the trilinear velocity it had converged at first order). dV/dt carries
    w x W, so the trilinear value's second-order error.
    """
    h = 1e-3
    pts = [(rng.uniform(-0.5, 0.5, 3), rng.uniform(0, 3)) for _ in range(5)]
    rate_errors = []
    dvdt_errors = []
    for n in (31, 61):
        ff = _rotating_field(n).to_flow_field()
        worst = worst_dvdt = 0.0
        for x, t in pts:
            out, _ = sample_flow_points(ff, x, t)
            vg = np.empty((3, 3))
            for j in range(3):
                e = np.zeros(3)
                e[j] = h
                vg[:, j] = (_vorticity_exact(x + e, t) - _vorticity_exact(x - e, t)) / (2 * h)
            np.testing.assert_allclose(out[0, FLOW_VORTICITY_GRAD:FLOW_VORTICITY_GRAD + 9].reshape(3, 3),
                                       vg, atol=1e-5)
            dom = (_vorticity_exact(x, t + h) - _vorticity_exact(x, t - h)) / (2 * h)
            worst = max(worst, np.max(np.abs(out[0, FLOW_DVORTICITY_DT:FLOW_DVORTICITY_DT + 3] - dom)))
            dvdt = (absolute_exact(x, t + 1e-5) - absolute_exact(x, t - 1e-5)) / 2e-5
            worst_dvdt = max(worst_dvdt, np.max(np.abs(out[0, FLOW_DVDT:FLOW_DVDT + 3] - dvdt)))
        rate_errors.append(worst)
        dvdt_errors.append(worst_dvdt)
    # the finite difference of the exact vorticity (step 1e-3) limits the comparison
    assert max(rate_errors) < 1e-5, rate_errors
    assert 3.5 < dvdt_errors[0] / dvdt_errors[1] < 4.5, dvdt_errors


def test_rotating_frame_of_uniform_axial_flow_is_uniform_and_steady(rng):
    """Relative velocity V_a a - w x xi stored in the frame returns the uniform absolute flow."""
    axis = np.linspace(-1, 1, 5)
    a = np.array([0.0, 0.0, 1.0])
    w = 3.0 * a

    def relative(X, Y, Z, t):
        P = np.stack([X, Y, Z], -1)
        V = 2.0 * a - np.cross(w, P)
        return V[..., 0], V[..., 1], V[..., 2]

    field = from_function(axis, axis, axis, relative, frame=RotatingFrame(axis=(0, 0, 1), omega=3.0))
    pts = rng.uniform(-0.6, 0.6, (50, 3))
    out, status = sample_flow_points(field.to_flow_field(), pts, rng.uniform(0, 5))
    assert np.all(status == STATUS_OK)
    np.testing.assert_allclose(out[:, :3], np.tile([0, 0, 2.0], (50, 1)), atol=1e-12)
    np.testing.assert_allclose(out[:, 3:27], 0.0, atol=1e-12)


def test_sample_solids_rotating_tag_surface_velocity(rng):
    """A plane solid z < 0 in a frame spinning about z: normal +z, surface velocity w x r."""
    axis = np.linspace(-1, 1, 9)
    Z = np.meshgrid(axis, axis, axis, indexing="ij")[2]
    tag = np.where(Z > 0.5, 1, 0).astype(np.int32)
    field = from_function(axis, axis, axis, lambda X, Y, Z, t: (0 * X, 0 * X, 0 * X + 1.0),
                          frame=RotatingFrame(axis=(0, 0, 1), omega=2.0),
                          solids=Solids(Z.copy(), tag, {0: "runner_blade", 1: "wall"}, rotating={0}))
    ff = field.to_flow_field()
    pts = np.array([[0.3, -0.2, 0.1], [0.2, 0.4, 0.9], [0.3, 0.3, -0.2], [0.0, 0.0, 2.0]])
    out, status = sample_solids_points(ff, pts, 0.7)
    assert list(status) == [STATUS_OK, STATUS_OK, STATUS_OK, STATUS_OUTSIDE]
    np.testing.assert_allclose(out[:3, 0], pts[:3, 2], atol=1e-12)
    np.testing.assert_allclose(out[:3, 1:4], np.tile([0, 0, 1.0], (3, 1)), atol=1e-12)
    assert out[0, 4] == 0 and out[1, 4] == 1
    np.testing.assert_allclose(out[0, 5:8], np.cross([0, 0, 2.0], [0.3, -0.2, 0.0]), atol=1e-12)
    np.testing.assert_allclose(out[1, 5:8], 0.0)
    flow, fstatus = sample_flow_points(ff, pts, 0.7)
    assert list(fstatus[:3]) == [STATUS_OK, STATUS_OK, STATUS_IN_SOLID]
