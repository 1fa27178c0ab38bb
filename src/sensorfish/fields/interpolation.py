"""Numba kernels for gridded fields: cell search, trilinear interpolation, rotating frames.

Interpolation (all on a rectilinear grid, uniform or non-uniform per axis):

* values: trilinear in the cell containing the point;
* velocity gradient: the trilinear interpolant of *nodal* gradients, each a three-point
  finite difference that is exact for quadratics on non-uniform axes (one-sided at the ends
  or next to a node without data). So the gradient, and with it the flow acceleration
  ``dV/dt + (grad V) V`` that the added-mass and Froude-Krylov forces read, is continuous
  across cell faces and second-order accurate. The derivative of the trilinear velocity
  itself is first order and jumps at every face (each derivative is constant along its own
  axis): a body crossing a face saw a step in its fluid acceleration, tens of m/s^2 in the
  Kaplan runner, and a filter a few centimetres off saw it at another time. Values and
  gradient are both exact for a linear field, the gradient also for a quadratic one;
* second derivatives (for the vorticity gradient): the exact derivative of that gradient
  interpolant, symmetrised in its two derivative indices (the trilinear velocity's own
  Hessian has only mixed terms, d2/dx2 = 0 inside a cell). The nodal gradients are
  precomputed once per field (:func:`nodal_gradients`, 9 float64 per node and snapshot)
  when they fit ``NODAL_GRADIENT_BUDGET_BYTES``, else formed at each sample from the same
  expressions (the same bits either way; forming them is then most of a sample's cost);
* time: linear between snapshots (``dV/dt`` is the slope of that interpolant) with an
  optional periodic wrap from the last snapshot back to the first plus one period.

Rotating frame (see ``docs/field_format.md``). The frame turns about the unit axis ``a``
through the centre ``c`` at ``Omega`` rad/s; its angle is ``theta = Omega (t - t_ref)``
and ``R(t)`` (Rodrigues) maps frame components to inertial ones. A point ``x`` has frame
coordinates ``xi = R^T (x - c)``. The stored velocity ``U(xi, t)`` is either the relative
velocity (what a rotating-frame solver exports) or the absolute velocity in frame
components; ``W = U + w x xi`` (``w = Omega a``) or ``W = U``. Then, in the inertial frame,

    V(x, t)      = R W(xi, t)
    dV/dx        = R (dW/dxi) R^T
    dV/dt|_x     = R [ w x W - (dW/dxi)(w x xi) + dW/dt|_xi ]
    d(omega)/dx  = R (d omega_W / dxi) R^T
    d(omega)/dt  = R [ w x omega_W - (d omega_W / dxi)(w x xi) + d omega_W/dt|_xi ]

with ``omega_W = 1/2 curl_xi W`` (it includes ``w`` when ``U`` is relative), because
``dR/dt = [w]x R`` and ``d xi/dt = -w x xi`` at a fixed inertial point.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from .base import (
    FLOW_DISSIPATION,
    FLOW_DVDT,
    FLOW_DVORTICITY_DT,
    FLOW_GRADIENT,
    FLOW_PRESSURE,
    FLOW_SIZE,
    FLOW_TKE,
    FLOW_VELOCITY,
    FLOW_VORTICITY_GRAD,
    NO_SOLID_TAG,
    SOLID_DISTANCE,
    SOLID_NORMAL,
    SOLID_SIZE,
    SOLID_TAG,
    SOLID_VELOCITY,
    STATUS_IN_SOLID,
    STATUS_OK,
    STATUS_OUTSIDE,
)

# Layout of FlowField.params for KIND_GRID (written by GriddedField.to_flow_field).
P_UNIFORM = 0  # 3 flags: axis spacing is uniform (fast cell search)
P_PERIOD = 3  # time period of the snapshots, s; 0 = not periodic
P_ROTATING = 4  # 1 = stored in a rotating frame
P_RELATIVE = 5  # 1 = stored velocity is relative to the rotating frame
P_OMEGA = 6  # frame rate, rad/s (right-handed about the axis)
P_AXIS = 7  # 3: unit rotation axis (inertial components)
P_CENTRE = 10  # 3: a point on the axis, m
P_REFERENCE_TIME = 13  # time at which the frame coincides with the inertial frame, s
P_HAS_SOLIDS = 14
P_N_TAGS = 15  # number of rotating-flag slots that follow
P_TAG_ROTATES = 16  # flags: solid with tag i rotates with the frame
PARAMS_FIXED_SIZE = 16


@njit(cache=True, inline="always")
def find_cell(axis, uniform, p):
    """Index ``i`` of the cell ``[axis[i], axis[i+1]]`` holding ``p`` and the fraction in it.

    Returns ``(-1, nan)`` when ``p`` is outside ``[axis[0], axis[-1]]`` or not finite.
    Uniform axes are indexed directly; others by binary search.
    """
    n = axis.shape[0]
    if not (p >= axis[0] and p <= axis[n - 1]):
        return -1, np.nan
    if uniform:
        i = int((p - axis[0]) * (n - 1) / (axis[n - 1] - axis[0]))
        if i > n - 2:
            i = n - 2
        # guard against rounding in the direct index
        while i > 0 and p < axis[i]:
            i -= 1
        while i < n - 2 and p > axis[i + 1]:
            i += 1
    else:
        i = np.searchsorted(axis, p, side="right") - 1
        if i > n - 2:
            i = n - 2
        if i < 0:
            i = 0
    return i, (p - axis[i]) / (axis[i + 1] - axis[i])


# --- the point sampler ----------------------------------------------------------------
#
# sample_grid_flow / grid_solids_in_frame run several times per right-hand side of every
# particle, so they allocate nothing and make no call that is not inlined:
#
# * the FlowField is unpacked once (the public samplers are inlined wrappers), so no call
#   takes the whole tuple;
# * the kernel behind each makes no Numba-level call on any path: an array that is live
#   across such a call costs an atomic incref/decref pair per call (and a contended cache
#   line when threads share the field), so every helper below is ``inline="always"`` and
#   ``error_model="numpy"`` (IEEE results instead of a ZeroDivisionError branch; no
#   division here can see a zero for a valid field);
# * small vectors and matrices are tuples (row-major); tuples are indexed by constants
#   only (a runtime index adds an IndexError path); the Hessian accumulates in ``out``,
#   which is overwritten before the kernel returns;
# * every sum is formed in the order of the straightforward loops (corner n = 4a + 2b + e
#   for offsets a, b, e along x, y, z), so the results are bit-identical to them; the
#   frozen copy in tests/fields/reference_sampler.py checks that.
#
# ``fastmath`` is deliberately off: the results must stay IEEE and reproducible.

_JIT = dict(cache=True, inline="always", error_model="numpy")
_SCALAR_JIT = dict(cache=True, error_model="numpy")


@njit(**_SCALAR_JIT)
def rotation_entries(ax, ay, az, angle):
    """Rodrigues rotation by ``angle`` about the unit axis (ax, ay, az), a row-major 9-tuple."""
    c = np.cos(angle)
    s = np.sin(angle)
    t = 1.0 - c
    return (c + t * ax * ax, t * ax * ay - s * az, t * ax * az + s * ay,
            t * ay * ax + s * az, c + t * ay * ay, t * ay * az - s * ax,
            t * az * ax - s * ay, t * az * ay + s * ax, c + t * az * az)


@njit(cache=True)
def rotation_matrix(axis, angle, out):
    """Rodrigues rotation by ``angle`` about the unit ``axis`` (frame -> inertial components)."""
    r = rotation_entries(axis[0], axis[1], axis[2], angle)
    for m in range(9):
        out[m // 3, m % 3] = r[m]


@njit(**_SCALAR_JIT)
def _cross3(a0, a1, a2, b0, b1, b2):
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


@njit(**_SCALAR_JIT)
def _rotate_vector(r, v0, v1, v2):
    """R v for a row-major 9-tuple R."""
    return (((0.0 + r[0] * v0) + r[1] * v1) + r[2] * v2,
            ((0.0 + r[3] * v0) + r[4] * v1) + r[5] * v2,
            ((0.0 + r[6] * v0) + r[7] * v1) + r[8] * v2)


@njit(**_SCALAR_JIT)
def _rotate_tensor(r, g):
    """R G R^T for row-major 9-tuples R and G."""
    t0 = _rotate_vector(r, g[0], g[3], g[6])  # column 0 of R G
    t1 = _rotate_vector(r, g[1], g[4], g[7])
    t2 = _rotate_vector(r, g[2], g[5], g[8])
    a = _rotate_vector(r, t0[0], t1[0], t2[0])  # row 0 of (R G) R^T
    b = _rotate_vector(r, t0[1], t1[1], t2[1])
    c = _rotate_vector(r, t0[2], t1[2], t2[2])
    return (a[0], a[1], a[2], b[0], b[1], b[2], c[0], c[1], c[2])


# a steady frame: not rotating, R = I, no frame rate
STEADY_FRAME = (False, (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0), (0.0, 0.0, 0.0))


@njit(**_JIT)
def frame_rotation(params, time):
    """(rotating, R as a row-major 9-tuple, frame rate vector w) of a grid's frame at ``time``.

    Everything of :func:`_frame_of` that does not depend on the point: a caller sampling many
    points at one time (a body's contact probes) computes it once (:func:`grid_solids_in_frame`).
    """
    if params[P_ROTATING] != 0.0:
        omega = params[P_OMEGA]
        ax = params[P_AXIS]
        ay = params[P_AXIS + 1]
        az = params[P_AXIS + 2]
        r = rotation_entries(ax, ay, az, omega * (time - params[P_REFERENCE_TIME]))
        return True, r, (omega * ax, omega * ay, omega * az)
    return STEADY_FRAME


@njit(**_JIT)
def _frame_coordinates(params, rotating, r, px, py, pz):
    """The frame coordinates xi = R^T (x - c) of an inertial point (the point itself if steady)."""
    if rotating:
        dx = px - params[P_CENTRE]
        dy = py - params[P_CENTRE + 1]
        dz = pz - params[P_CENTRE + 2]
        return (((0.0 + r[0] * dx) + r[3] * dy) + r[6] * dz,
                ((0.0 + r[1] * dx) + r[4] * dy) + r[7] * dz,
                ((0.0 + r[2] * dx) + r[5] * dy) + r[8] * dz)
    return (px, py, pz)


@njit(**_JIT)
def _frame_of(params, px, py, pz, time):
    """(rotating, R as a row-major 9-tuple, frame coordinates xi, frame rate vector w)."""
    rotating, r, wv = frame_rotation(params, time)
    return rotating, r, _frame_coordinates(params, rotating, r, px, py, pz), wv


@njit(**_SCALAR_JIT)
def _trilinear_weights(fx, fy, fz):
    """Trilinear weights of the 8 corners (an 8-tuple, the order of :func:`_corners3`)."""
    x0, x1 = 1.0 - fx, fx
    y0, y1 = 1.0 - fy, fy
    z0, z1 = 1.0 - fz, fz
    return (x0 * y0 * z0, x0 * y0 * z1, x0 * y1 * z0, x0 * y1 * z1,
            x1 * y0 * z0, x1 * y0 * z1, x1 * y1 * z0, x1 * y1 * z1)


@njit(**_SCALAR_JIT)
def _corner_weights(fx, fy, fz, dx0, dx1, dy0, dy1, dz0, dz1):
    """Trilinear weights of the 8 corners and their x, y, z derivatives (8-tuples).

    ``dx0, dx1 = -1/hx, 1/hx`` (and so on): the derivatives of the 1-D weights.
    """
    x0, x1 = 1.0 - fx, fx
    y0, y1 = 1.0 - fy, fy
    z0, z1 = 1.0 - fz, fz
    w = _trilinear_weights(fx, fy, fz)
    gx = (dx0 * y0 * z0, dx0 * y0 * z1, dx0 * y1 * z0, dx0 * y1 * z1,
          dx1 * y0 * z0, dx1 * y0 * z1, dx1 * y1 * z0, dx1 * y1 * z1)
    gy = (x0 * dy0 * z0, x0 * dy0 * z1, x0 * dy1 * z0, x0 * dy1 * z1,
          x1 * dy0 * z0, x1 * dy0 * z1, x1 * dy1 * z0, x1 * dy1 * z1)
    gz = (x0 * y0 * dz0, x0 * y0 * dz1, x0 * y1 * dz0, x0 * y1 * dz1,
          x1 * y0 * dz0, x1 * y0 * dz1, x1 * y1 * dz0, x1 * y1 * dz1)
    return w, gx, gy, gz


@njit(**_SCALAR_JIT)
def _dot8(w, v):
    acc = 0.0
    acc += w[0] * v[0]
    acc += w[1] * v[1]
    acc += w[2] * v[2]
    acc += w[3] * v[3]
    acc += w[4] * v[4]
    acc += w[5] * v[5]
    acc += w[6] * v[6]
    acc += w[7] * v[7]
    return acc


@njit(**_SCALAR_JIT)
def _finite8(v):
    return (np.isfinite(v[0]) and np.isfinite(v[1]) and np.isfinite(v[2]) and np.isfinite(v[3])
            and np.isfinite(v[4]) and np.isfinite(v[5]) and np.isfinite(v[6]) and np.isfinite(v[7]))


@njit(**_JIT)
def _corners3(arr, i, j, k):
    return (float(arr[i, j, k]), float(arr[i, j, k + 1]), float(arr[i, j + 1, k]), float(arr[i, j + 1, k + 1]),
            float(arr[i + 1, j, k]), float(arr[i + 1, j, k + 1]), float(arr[i + 1, j + 1, k]),
            float(arr[i + 1, j + 1, k + 1]))


@njit(**_JIT)
def _corners4(arr, s, i, j, k):
    return (float(arr[s, i, j, k]), float(arr[s, i, j, k + 1]), float(arr[s, i, j + 1, k]),
            float(arr[s, i, j + 1, k + 1]), float(arr[s, i + 1, j, k]), float(arr[s, i + 1, j, k + 1]),
            float(arr[s, i + 1, j + 1, k]), float(arr[s, i + 1, j + 1, k + 1]))


@njit(**_JIT)
def _corners5(vel, s, i, j, k, c):
    return (float(vel[s, i, j, k, c]), float(vel[s, i, j, k + 1, c]), float(vel[s, i, j + 1, k, c]),
            float(vel[s, i, j + 1, k + 1, c]), float(vel[s, i + 1, j, k, c]), float(vel[s, i + 1, j, k + 1, c]),
            float(vel[s, i + 1, j + 1, k, c]), float(vel[s, i + 1, j + 1, k + 1, c]))


@njit(**_JIT)
def _central_coefficients(axis, m):
    """Three-point central-difference weights at nodes m and m + 1, the ends of cell m.

    ``((lo_m, lo_0, lo_p), (hi_m, hi_0, hi_p))``, NaN for a node at the end of the axis.
    The expressions of the reference's nodal difference, so the same bits.
    """
    lo = (np.nan, np.nan, np.nan)
    hi = (np.nan, np.nan, np.nan)
    if m > 0:
        hm = axis[m] - axis[m - 1]
        hp = axis[m + 1] - axis[m]
        lo = (-hp / (hm * (hm + hp)), (hp - hm) / (hm * hp), hm / (hp * (hm + hp)))
    if m + 2 < axis.shape[0]:
        hm = axis[m + 1] - axis[m]
        hp = axis[m + 2] - axis[m + 1]
        hi = (-hp / (hm * (hm + hp)), (hp - hm) / (hm * hp), hm / (hp * (hm + hp)))
    return lo, hi


@njit(**_JIT)
def _node_along(vel, s, i, j, k, c, d, q):
    """Velocity component ``c`` at node (i, j, k) with its index along axis ``d`` replaced by ``q``."""
    if d == 0:
        return float(vel[s, q, j, k, c])
    if d == 1:
        return float(vel[s, i, q, k, c])
    return float(vel[s, i, j, q, c])


@njit(**_JIT)
def _nodal_derivative(vel, s, i, j, k, c, d, m, axis, cf):
    """dV_c/dx_d at node (i, j, k), whose index along ``d`` is ``m``.

    A three-point difference exact for quadratics on any spacing: central where both
    neighbours hold data (weights ``cf`` from :func:`_central_coefficients`; both
    neighbours exist only at an interior node, where they were computed), else one-sided
    (three-point, else two-point) at the ends of the axis or next to a node without data.
    """
    n = axis.shape[0]
    f0 = _node_along(vel, s, i, j, k, c, d, m)
    fm = np.nan
    fp = np.nan
    if m > 0:
        fm = _node_along(vel, s, i, j, k, c, d, m - 1)
    if m < n - 1:
        fp = _node_along(vel, s, i, j, k, c, d, m + 1)
    if np.isfinite(fm) and np.isfinite(fp):
        return (cf[0] * fm + cf[1] * f0) + cf[2] * fp
    if np.isfinite(fp):
        h1 = axis[m + 1] - axis[m]
        if m + 2 < n:
            f2 = _node_along(vel, s, i, j, k, c, d, m + 2)
            if np.isfinite(f2):
                h2 = axis[m + 2] - axis[m + 1]
                return (-(2.0 * h1 + h2) / (h1 * (h1 + h2)) * f0 + (h1 + h2) / (h1 * h2) * fp
                        - h1 / (h2 * (h1 + h2)) * f2)
        return (fp - f0) / h1
    if np.isfinite(fm):
        h1 = axis[m] - axis[m - 1]
        if m - 2 >= 0:
            f2 = _node_along(vel, s, i, j, k, c, d, m - 2)
            if np.isfinite(f2):
                h2 = axis[m - 1] - axis[m - 2]
                return ((2.0 * h1 + h2) / (h1 * (h1 + h2)) * f0 - (h1 + h2) / (h1 * h2) * fm
                        + h1 / (h2 * (h1 + h2)) * f2)
        return (f0 - fm) / h1
    return np.nan


@njit(**_JIT)
def _cell_coefficients(nodal, xs, ys, zs, i, j, k):
    """The central-difference weights at the ends of cell (i, j, k) on each axis, needed only
    where the nodal gradients are formed at the sample (``nodal`` empty); NaN otherwise."""
    nan3 = (np.nan, np.nan, np.nan)
    if nodal.shape[0] > 0:
        return (nan3, nan3), (nan3, nan3), (nan3, nan3)
    return _central_coefficients(xs, i), _central_coefficients(ys, j), _central_coefficients(zs, k)


@njit(cache=True, error_model="numpy")
def _formed_corner(vel, s, ii, jj, kk, xs, ys, zs, cx, cy, cz):
    """The nine nodal dV_c/dx_d at node (ii, jj, kk), row-major, formed from the velocities.

    Not inlined: only a field whose nodal gradients exceed the budget needs it, and inlined at
    each of a cell's eight corners it made every sampler (the tracker's particle loop included)
    several times larger and slower (benchmarks/RESULTS.md, round 24).
    """
    return (_nodal_derivative(vel, s, ii, jj, kk, 0, 0, ii, xs, cx),
            _nodal_derivative(vel, s, ii, jj, kk, 0, 1, jj, ys, cy),
            _nodal_derivative(vel, s, ii, jj, kk, 0, 2, kk, zs, cz),
            _nodal_derivative(vel, s, ii, jj, kk, 1, 0, ii, xs, cx),
            _nodal_derivative(vel, s, ii, jj, kk, 1, 1, jj, ys, cy),
            _nodal_derivative(vel, s, ii, jj, kk, 1, 2, kk, zs, cz),
            _nodal_derivative(vel, s, ii, jj, kk, 2, 0, ii, xs, cx),
            _nodal_derivative(vel, s, ii, jj, kk, 2, 1, jj, ys, cy),
            _nodal_derivative(vel, s, ii, jj, kk, 2, 2, kk, zs, cz))


@njit(**_JIT)
def _accumulate3(raw, at, l0, l1, l2, g):
    raw[at] += l0 * g
    raw[at + 1] += l1 * g
    raw[at + 2] += l2 * g


@njit(**_JIT)
def _interpolant_from(precomputed, vel, nodal, s, i, j, k, xs, ys, zs, fx, fy, fz, dx0, dx1, dy0, dy1, dz0, dz1,
                      sx, sy, sz, hessian, raw):
    """The velocity gradient of snapshot ``s``, row-major 9-tuple: the trilinear interpolant of
    the nodal gradients (module docstring); with ``hessian`` also its exact derivative,
    ``raw[9 c + 3 d + l] = d/dx_l`` of the interpolated dV_c/dx_d.

    Accumulated corner by corner in the same order with or without ``hessian``, so the
    gradient has the same bits either way; ``nodal`` holds the nodal gradients precomputed
    (:func:`nodal_gradients`, ``precomputed``) or is empty, and they are formed here.
    """
    xlo, xhi = sx
    ylo, yhi = sy
    zlo, zhi = sz
    if hessian:
        for m in range(27):
            raw[m] = 0.0
    g00 = g01 = g02 = g10 = g11 = g12 = g20 = g21 = g22 = 0.0
    for a in range(2):
        wx = fx if a else 1.0 - fx
        dwx = dx1 if a else dx0
        cx = xhi if a else xlo
        for b in range(2):
            wy = fy if b else 1.0 - fy
            dwy = dy1 if b else dy0
            cy = yhi if b else ylo
            for e in range(2):
                wz = fz if e else 1.0 - fz
                dwz = dz1 if e else dz0
                cz = zhi if e else zlo
                weight = wx * wy * wz
                ii = i + a
                jj = j + b
                kk = k + e
                if precomputed:
                    n00 = nodal[s, ii, jj, kk, 0]
                    n01 = nodal[s, ii, jj, kk, 1]
                    n02 = nodal[s, ii, jj, kk, 2]
                    n10 = nodal[s, ii, jj, kk, 3]
                    n11 = nodal[s, ii, jj, kk, 4]
                    n12 = nodal[s, ii, jj, kk, 5]
                    n20 = nodal[s, ii, jj, kk, 6]
                    n21 = nodal[s, ii, jj, kk, 7]
                    n22 = nodal[s, ii, jj, kk, 8]
                else:
                    n00, n01, n02, n10, n11, n12, n20, n21, n22 = _formed_corner(vel, s, ii, jj, kk, xs, ys, zs,
                                                                                 cx, cy, cz)
                g00 += weight * n00
                g01 += weight * n01
                g02 += weight * n02
                g10 += weight * n10
                g11 += weight * n11
                g12 += weight * n12
                g20 += weight * n20
                g21 += weight * n21
                g22 += weight * n22
                if hessian:
                    l0 = dwx * wy * wz
                    l1 = wx * dwy * wz
                    l2 = wx * wy * dwz
                    _accumulate3(raw, 0, l0, l1, l2, n00)
                    _accumulate3(raw, 3, l0, l1, l2, n01)
                    _accumulate3(raw, 6, l0, l1, l2, n02)
                    _accumulate3(raw, 9, l0, l1, l2, n10)
                    _accumulate3(raw, 12, l0, l1, l2, n11)
                    _accumulate3(raw, 15, l0, l1, l2, n12)
                    _accumulate3(raw, 18, l0, l1, l2, n20)
                    _accumulate3(raw, 21, l0, l1, l2, n21)
                    _accumulate3(raw, 24, l0, l1, l2, n22)
    return (g00, g01, g02, g10, g11, g12, g20, g21, g22)


@njit(**_JIT)
def _nodal_interpolant(vel, nodal, s, i, j, k, xs, ys, zs, fx, fy, fz, dx0, dx1, dy0, dy1, dz0, dz1, sx, sy, sz,
                       hessian, raw):
    """:func:`_interpolant_from` with the corner source decided once, outside its loops: each
    branch inlines a copy in which ``precomputed`` is a constant, so the stored copy carries
    no trace of the formed path (kept in one loop, the branch and the call it guards cost the
    bulk probe a third of its time)."""
    if nodal.shape[0] > 0:
        return _interpolant_from(True, vel, nodal, s, i, j, k, xs, ys, zs, fx, fy, fz, dx0, dx1, dy0, dy1, dz0, dz1,
                                 sx, sy, sz, hessian, raw)
    return _interpolant_from(False, vel, nodal, s, i, j, k, xs, ys, zs, fx, fy, fz, dx0, dx1, dy0, dy1, dz0, dz1,
                             sx, sy, sz, hessian, raw)


NODAL_GRADIENT_BUDGET_BYTES = 1 << 30  # above this the nodal gradients are formed at each sample
NO_NODAL_GRADIENTS = np.zeros((0, 0, 0, 0, 9))


@njit(cache=True)
def _nodal_gradients_into(vel, xs, ys, zs, out):
    nx, ny, nz = xs.shape[0], ys.shape[0], zs.shape[0]
    for i in range(nx):
        cx = _central_coefficients(xs, i)[0] if i < nx - 1 else (np.nan, np.nan, np.nan)
        for s in range(vel.shape[0]):
            for j in range(ny):
                cy = _central_coefficients(ys, j)[0] if j < ny - 1 else (np.nan, np.nan, np.nan)
                for k in range(nz):
                    cz = _central_coefficients(zs, k)[0] if k < nz - 1 else (np.nan, np.nan, np.nan)
                    for c in range(3):
                        out[s, i, j, k, 3 * c] = _nodal_derivative(vel, s, i, j, k, c, 0, i, xs, cx)
                        out[s, i, j, k, 3 * c + 1] = _nodal_derivative(vel, s, i, j, k, c, 1, j, ys, cy)
                        out[s, i, j, k, 3 * c + 2] = _nodal_derivative(vel, s, i, j, k, c, 2, k, zs, cz)


def nodal_gradients(velocity, x, y, z, budget_bytes: int = NODAL_GRADIENT_BUDGET_BYTES) -> np.ndarray:
    """dV_c/dx_d at every node and snapshot, ``[nt, nx, ny, nz, 3 c + d]`` (float64), as the
    second-derivative sampler forms them; empty (formed at each sample instead) when the
    array would exceed ``budget_bytes``."""
    shape = velocity.shape[:4] + (9,)
    if velocity.size == 0 or 8 * int(np.prod(shape)) > budget_bytes:
        return NO_NODAL_GRADIENTS
    out = np.empty(shape)
    _nodal_gradients_into(velocity, x, y, z, out)
    return out


@njit(**_JIT)
def _hessian_parts(raw):
    """The symmetrised Hessian entries the vorticity gradient needs, for l = x, y, z.

    hs[c, d, l] = 1/2 (raw[c, d, l] + raw[c, l, d]); for each l the 6-tuple
    (hs[2,1,l], hs[1,2,l], hs[0,2,l], hs[2,0,l], hs[1,0,l], hs[0,1,l]).
    """
    h0 = (0.5 * (raw[21] + raw[19]), 0.5 * (raw[15] + raw[11]), 0.5 * (raw[6] + raw[2]),
          0.5 * (raw[18] + raw[18]), 0.5 * (raw[9] + raw[9]), 0.5 * (raw[3] + raw[1]))
    h1 = (0.5 * (raw[22] + raw[22]), 0.5 * (raw[16] + raw[14]), 0.5 * (raw[7] + raw[5]),
          0.5 * (raw[19] + raw[21]), 0.5 * (raw[10] + raw[12]), 0.5 * (raw[4] + raw[4]))
    h2 = (0.5 * (raw[23] + raw[25]), 0.5 * (raw[17] + raw[17]), 0.5 * (raw[8] + raw[8]),
          0.5 * (raw[20] + raw[24]), 0.5 * (raw[11] + raw[15]), 0.5 * (raw[5] + raw[7]))
    return h0, h1, h2


@njit(**_JIT)
def _trilinear_velocity(vel, s, i, j, k, w):
    """(ok, velocity 3-tuple) of snapshot ``s``; ok is False when a corner holds no data."""
    v0 = _corners5(vel, s, i, j, k, 0)
    v1 = _corners5(vel, s, i, j, k, 1)
    v2 = _corners5(vel, s, i, j, k, 2)
    ok = _finite8(v0) and _finite8(v1) and _finite8(v2)
    return ok, (_dot8(w, v0), _dot8(w, v1), _dot8(w, v2))


@njit(**_SCALAR_JIT)
def _lerp3(a, b, alpha):
    u = 1.0 - alpha
    return (u * a[0] + alpha * b[0], u * a[1] + alpha * b[1], u * a[2] + alpha * b[2])


@njit(**_SCALAR_JIT)
def _lerp6(a, b, alpha):
    u = 1.0 - alpha
    return (u * a[0] + alpha * b[0], u * a[1] + alpha * b[1], u * a[2] + alpha * b[2],
            u * a[3] + alpha * b[3], u * a[4] + alpha * b[4], u * a[5] + alpha * b[5])


@njit(**_SCALAR_JIT)
def _lerp9(a, b, alpha):
    u = 1.0 - alpha
    return (u * a[0] + alpha * b[0], u * a[1] + alpha * b[1], u * a[2] + alpha * b[2],
            u * a[3] + alpha * b[3], u * a[4] + alpha * b[4], u * a[5] + alpha * b[5],
            u * a[6] + alpha * b[6], u * a[7] + alpha * b[7], u * a[8] + alpha * b[8])


@njit(**_SCALAR_JIT)
def _vorticity9(g):
    """omega = 1/2 curl V from a row-major gradient dV_i/dx_j."""
    return 0.5 * (g[7] - g[5]), 0.5 * (g[2] - g[6]), 0.5 * (g[3] - g[1])


@njit(**_SCALAR_JIT)
def _vorticity_gradient9(h0, h1, h2):
    """d(omega_i)/dx_l (seed 001 eq. 3.3), row-major, from the Hessian parts of l = 0, 1, 2."""
    return (0.5 * (h0[0] - h0[1]), 0.5 * (h1[0] - h1[1]), 0.5 * (h2[0] - h2[1]),
            0.5 * (h0[2] - h0[3]), 0.5 * (h1[2] - h1[3]), 0.5 * (h2[2] - h2[3]),
            0.5 * (h0[4] - h0[5]), 0.5 * (h1[4] - h1[5]), 0.5 * (h2[4] - h2[5]))


@njit(**_JIT)
def _time_bracket(times, period, t):
    """Snapshots (s0, s1), weight of s1 and 1/(t1 - t0) for linear time interpolation.

    s0 < 0 means ``t`` is outside a non-periodic record.
    """
    nt = times.shape[0]
    if nt == 1:
        return 0, 0, 0.0, 0.0
    t0 = times[0]
    if period > 0.0:
        tau = t0 + ((t - t0) % period)
        if tau >= times[nt - 1]:
            span = t0 + period - times[nt - 1]
            return nt - 1, 0, (tau - times[nt - 1]) / span, 1.0 / span
    else:
        if not (t >= t0 and t <= times[nt - 1]):
            return -1, -1, np.nan, np.nan
        tau = t
    i = np.searchsorted(times, tau, side="right") - 1
    if i > nt - 2:
        i = nt - 2
    if i < 0:
        i = 0
    span = times[i + 1] - times[i]
    return i, i + 1, (tau - times[i]) / span, 1.0 / span


@njit(**_JIT)
def _scalar_at(arr, s0, s1, alpha, i, j, k, w):
    if arr.shape[0] == 0:
        return np.nan
    v0 = _dot8(w, _corners4(arr, s0, i, j, k))
    if alpha == 0.0:
        return v0
    v1 = _dot8(w, _corners4(arr, s1, i, j, k))
    return (1.0 - alpha) * v0 + alpha * v1


@njit(**_JIT)
def _fill_nan(out, n):
    for m in range(n):
        out[m] = np.nan


@njit(**_JIT)
def _write3(out, start, v):
    out[start] = v[0]
    out[start + 1] = v[1]
    out[start + 2] = v[2]


@njit(**_JIT)
def _write9(out, start, v):
    out[start] = v[0]
    out[start + 1] = v[1]
    out[start + 2] = v[2]
    out[start + 3] = v[3]
    out[start + 4] = v[4]
    out[start + 5] = v[5]
    out[start + 6] = v[6]
    out[start + 7] = v[7]
    out[start + 8] = v[8]


@njit(**_JIT)
def _write_rotating(out, relative, second, r, xi, wv, W, G, VG, dW, dom):
    """Fill the kinematic slots of ``out`` from frame quantities (module docstring formulas).

    Without ``second`` the vorticity-gradient slots are left to the caller.
    """
    if relative:
        c = _cross3(wv[0], wv[1], wv[2], xi[0], xi[1], xi[2])
        W = (W[0] + c[0], W[1] + c[1], W[2] + c[2])
        # gradient of w x xi is the cross-product matrix [w]x
        G = (G[0], G[1] - wv[2], G[2] + wv[1],
             G[3] + wv[2], G[4], G[5] - wv[0],
             G[6] - wv[1], G[7] + wv[0], G[8])
    wxi = _cross3(wv[0], wv[1], wv[2], xi[0], xi[1], xi[2])
    wW = _cross3(wv[0], wv[1], wv[2], W[0], W[1], W[2])
    accel = ((((wW[0] + dW[0]) - G[0] * wxi[0]) - G[1] * wxi[1]) - G[2] * wxi[2],
             (((wW[1] + dW[1]) - G[3] * wxi[0]) - G[4] * wxi[1]) - G[5] * wxi[2],
             (((wW[2] + dW[2]) - G[6] * wxi[0]) - G[7] * wxi[1]) - G[8] * wxi[2])
    _write3(out, FLOW_VELOCITY, _rotate_vector(r, W[0], W[1], W[2]))
    _write9(out, FLOW_GRADIENT, _rotate_tensor(r, G))
    _write3(out, FLOW_DVDT, _rotate_vector(r, accel[0], accel[1], accel[2]))
    if second:
        om = _vorticity9(G)
        wom = _cross3(wv[0], wv[1], wv[2], om[0], om[1], om[2])
        domega = ((((wom[0] + dom[0]) - VG[0] * wxi[0]) - VG[1] * wxi[1]) - VG[2] * wxi[2],
                  (((wom[1] + dom[1]) - VG[3] * wxi[0]) - VG[4] * wxi[1]) - VG[5] * wxi[2],
                  (((wom[2] + dom[2]) - VG[6] * wxi[0]) - VG[7] * wxi[1]) - VG[8] * wxi[2])
        _write9(out, FLOW_VORTICITY_GRAD, _rotate_tensor(r, VG))
        _write3(out, FLOW_DVORTICITY_DT, _rotate_vector(r, domega[0], domega[1], domega[2]))


@njit(**_JIT)
def _grid_flow_slots(params, xs, ys, zs, times, vel, nodal, pressure, tke, dissipation, sdf, px, py, pz, time, out,
                     second):
    """:func:`sample_grid_flow` on the unpacked field members (allocation-free, no calls).

    ``second`` (a constant at each call site) selects the second-derivative slots: without
    it the vorticity gradient and its rate are NaN and no Hessian is formed; every other
    slot has the same bits either way (the same expressions in the same order).
    """
    rotating, r, xi, wv = _frame_of(params, px, py, pz, time)
    i, fx = find_cell(xs, params[P_UNIFORM] != 0.0, xi[0])
    j, fy = find_cell(ys, params[P_UNIFORM + 1] != 0.0, xi[1])
    k, fz = find_cell(zs, params[P_UNIFORM + 2] != 0.0, xi[2])
    if i < 0 or j < 0 or k < 0:
        _fill_nan(out, FLOW_SIZE)
        return STATUS_OUTSIDE
    hx = xs[i + 1] - xs[i]
    hy = ys[j + 1] - ys[j]
    hz = zs[k + 1] - zs[k]
    dx0, dx1 = -1.0 / hx, 1.0 / hx
    dy0, dy1 = -1.0 / hy, 1.0 / hy
    dz0, dz1 = -1.0 / hz, 1.0 / hz
    w = _trilinear_weights(fx, fy, fz)
    if params[P_HAS_SOLIDS] != 0.0:
        if _dot8(w, _corners3(sdf, i, j, k)) < 0.0:
            _fill_nan(out, FLOW_SIZE)
            return STATUS_IN_SOLID
    s0, s1, alpha, inv_dt = _time_bracket(times, params[P_PERIOD], time)
    if s0 < 0:
        _fill_nan(out, FLOW_SIZE)
        return STATUS_OUTSIDE
    sx, sy, sz = _cell_coefficients(nodal, xs, ys, zs, i, j, k)
    # snapshot s0, then (unsteady record) s1; a steady field skips all time-derivative work
    nan3 = (np.nan, np.nan, np.nan)
    nan6 = (np.nan, np.nan, np.nan, np.nan, np.nan, np.nan)
    nan9 = (np.nan, np.nan, np.nan, np.nan, np.nan, np.nan, np.nan, np.nan, np.nan)
    W, G, h0, h1, h2 = nan3, nan9, nan6, nan6, nan6
    W1, G1, k0, k1, k2 = nan3, nan9, nan6, nan6, nan6
    for q in range(1 if times.shape[0] == 1 else 2):
        s = s0 if q == 0 else s1
        ok, value = _trilinear_velocity(vel, s, i, j, k, w)
        if not ok:
            _fill_nan(out, FLOW_SIZE)
            return STATUS_OUTSIDE
        # with ``second``, ``out`` is scratch for the 27 second derivatives until the results are written
        grad = _nodal_interpolant(vel, nodal, s, i, j, k, xs, ys, zs, fx, fy, fz, dx0, dx1, dy0, dy1, dz0, dz1,
                                  sx, sy, sz, second, out)
        parts = (nan6, nan6, nan6)
        if second:
            parts = _hessian_parts(out)
        if q == 0:
            W, G = value, grad
            h0, h1, h2 = parts
        else:
            W1, G1 = value, grad
            k0, k1, k2 = parts
    dW = (0.0, 0.0, 0.0)
    dom = (0.0, 0.0, 0.0)
    if times.shape[0] > 1:
        dW = ((W1[0] - W[0]) * inv_dt, (W1[1] - W[1]) * inv_dt, (W1[2] - W[2]) * inv_dt)
        dom = (0.5 * ((G1[7] - G[7]) * inv_dt - (G1[5] - G[5]) * inv_dt),
               0.5 * ((G1[2] - G[2]) * inv_dt - (G1[6] - G[6]) * inv_dt),
               0.5 * ((G1[3] - G[3]) * inv_dt - (G1[1] - G[1]) * inv_dt))
        W = _lerp3(W, W1, alpha)
        G = _lerp9(G, G1, alpha)
        if second:
            h0 = _lerp6(h0, k0, alpha)
            h1 = _lerp6(h1, k1, alpha)
            h2 = _lerp6(h2, k2, alpha)
    VG = nan9
    if second:
        VG = _vorticity_gradient9(h0, h1, h2)
    else:
        _write9(out, FLOW_VORTICITY_GRAD, nan9)
        _write3(out, FLOW_DVORTICITY_DT, nan3)
    if rotating:
        _write_rotating(out, params[P_RELATIVE] != 0.0, second, r, xi, wv, W, G, VG, dW, dom)
    else:
        _write3(out, FLOW_VELOCITY, W)
        _write9(out, FLOW_GRADIENT, G)
        _write3(out, FLOW_DVDT, dW)
        if second:
            _write9(out, FLOW_VORTICITY_GRAD, VG)
            _write3(out, FLOW_DVORTICITY_DT, dom)
    out[FLOW_PRESSURE] = _scalar_at(pressure, s0, s1, alpha, i, j, k, w)
    out[FLOW_TKE] = _scalar_at(tke, s0, s1, alpha, i, j, k, w)
    out[FLOW_DISSIPATION] = _scalar_at(dissipation, s0, s1, alpha, i, j, k, w)
    return STATUS_OK


@njit(cache=True, error_model="numpy", _nrt=False)
def _grid_flow(params, xs, ys, zs, times, vel, nodal, pressure, tke, dissipation, sdf, px, py, pz, time, out):
    """Every slot of :func:`sample_grid_flow`."""
    return _grid_flow_slots(params, xs, ys, zs, times, vel, nodal, pressure, tke, dissipation, sdf, px, py, pz, time,
                            out, True)


@njit(cache=True, error_model="numpy", _nrt=False)
def _grid_flow_first_order(params, xs, ys, zs, times, vel, nodal, pressure, tke, dissipation, sdf, px, py, pz, time,
                           out):
    """:func:`sample_grid_flow` without the second-derivative slots (NaN there)."""
    return _grid_flow_slots(params, xs, ys, zs, times, vel, nodal, pressure, tke, dissipation, sdf, px, py, pz, time,
                            out, False)


@njit(cache=True, inline="always")
def sample_grid_flow(field, position, time, out):
    """``sample_flow`` for KIND_GRID (layout of ``out`` in :mod:`sensorfish.fields.base`).

    Inlined, so that the kernel receives only the members it reads.
    """
    return _grid_flow(field.params, field.x, field.y, field.z, field.times, field.velocity, field.nodal_gradient,
                      field.pressure, field.tke, field.dissipation, field.sdf,
                      position[0], position[1], position[2], time, out)


@njit(cache=True, inline="always")
def sample_grid_flow_first_order(field, position, time, out):
    """``sample_grid_flow`` less the vorticity gradient and its rate (NaN): no Hessian.

    For a caller that needs no second derivatives (a passive tracer); the other slots
    are bit-identical to ``sample_grid_flow``'s.
    """
    return _grid_flow_first_order(field.params, field.x, field.y, field.z, field.times, field.velocity,
                                  field.nodal_gradient, field.pressure, field.tke, field.dissipation, field.sdf,
                                  position[0], position[1], position[2], time, out)


@njit(cache=True, error_model="numpy", _nrt=False)
def _grid_solids(params, xs, ys, zs, sdf, solid_tag, px, py, pz, frame, out):
    """:func:`grid_solids_in_frame` on the unpacked field members (allocation-free, no calls)."""
    if params[P_HAS_SOLIDS] == 0.0:
        for m in range(SOLID_SIZE):
            out[m] = 0.0
        out[SOLID_DISTANCE] = np.inf
        out[SOLID_TAG] = NO_SOLID_TAG
        return STATUS_OK
    rotating, r, wv = frame
    xi = _frame_coordinates(params, rotating, r, px, py, pz)
    i, fx = find_cell(xs, params[P_UNIFORM] != 0.0, xi[0])
    j, fy = find_cell(ys, params[P_UNIFORM + 1] != 0.0, xi[1])
    k, fz = find_cell(zs, params[P_UNIFORM + 2] != 0.0, xi[2])
    if i < 0 or j < 0 or k < 0:
        _fill_nan(out, SOLID_SIZE)
        return STATUS_OUTSIDE
    hx = xs[i + 1] - xs[i]
    hy = ys[j + 1] - ys[j]
    hz = zs[k + 1] - zs[k]
    w, gx, gy, gz = _corner_weights(fx, fy, fz, -1.0 / hx, 1.0 / hx, -1.0 / hy, 1.0 / hy, -1.0 / hz, 1.0 / hz)
    d8 = _corners3(sdf, i, j, k)
    dist = _dot8(w, d8)
    g0 = _dot8(gx, d8)
    g1 = _dot8(gy, d8)
    g2 = _dot8(gz, d8)
    norm = np.sqrt(g0 ** 2 + g1 ** 2 + g2 ** 2)
    normal = (0.0, 0.0, 0.0)
    if norm > 0.0:
        normal = (g0 / norm, g1 / norm, g2 / norm)
        if rotating:
            normal = _rotate_vector(r, normal[0], normal[1], normal[2])
    tag = solid_tag[i + (1 if fx >= 0.5 else 0), j + (1 if fy >= 0.5 else 0), k + (1 if fz >= 0.5 else 0)]
    out[SOLID_DISTANCE] = dist
    _write3(out, SOLID_NORMAL, normal)
    out[SOLID_TAG] = tag
    v = (0.0, 0.0, 0.0)
    if 0 <= tag < int(params[P_N_TAGS]) and params[P_TAG_ROTATES + tag] != 0.0:
        v = _cross3(wv[0], wv[1], wv[2], px - dist * normal[0] - params[P_CENTRE],
                    py - dist * normal[1] - params[P_CENTRE + 1], pz - dist * normal[2] - params[P_CENTRE + 2])
    _write3(out, SOLID_VELOCITY, v)
    return STATUS_OK


@njit(cache=True, inline="always")
def grid_solids_in_frame(field, position, frame, out):
    """``sample_solids`` for KIND_GRID: distance, outward normal, nearest tag, surface velocity,
    at a time whose :func:`frame_rotation` is ``frame``.

    Inside the domain the status is STATUS_OK even within a solid (the distance is then
    negative, the penetration depth); outside the domain it is STATUS_OUTSIDE with NaN.
    """
    return _grid_solids(field.params, field.x, field.y, field.z, field.sdf, field.solid_tag,
                        position[0], position[1], position[2], frame, out)


@njit(cache=True, inline="always")
def trilinear_velocity_point(xs, ys, zs, uniform, vel, px, py, pz):
    """(ok, u, v, w): the trilinear velocity of snapshot 0 at one point, nothing else.

    The value of :func:`_velocity_gradient_point` (the same expressions, so the same bits)
    without its gradient; ok is False outside the grid or in a cell without data.
    """
    i, fx = find_cell(xs, uniform[0], px)
    j, fy = find_cell(ys, uniform[1], py)
    k, fz = find_cell(zs, uniform[2], pz)
    if i < 0 or j < 0 or k < 0:
        return False, np.nan, np.nan, np.nan
    u0 = _trilinear_component(vel, i, j, k, 0, fx, fy, fz)
    u1 = _trilinear_component(vel, i, j, k, 1, fx, fy, fz)
    u2 = _trilinear_component(vel, i, j, k, 2, fx, fy, fz)
    ok = np.isfinite(u0) and np.isfinite(u1) and np.isfinite(u2)
    return ok, u0, u1, u2


@njit(**_JIT)
def steady_grid_velocity(params, xs, ys, zs, vel, px, py, pz, t, frame, out):
    """The inertial flow velocity alone (``out[0:3]``) at a point of a steady grid; a status.

    The velocity of :func:`sample_grid_flow` without gradients, Hessian or solids test (a
    passive tracer's intermediate RK stages): the trilinear velocity at the frame
    coordinates ``xi = R^T (x - c)``, plus ``w x xi`` where the stored velocity is relative,
    rotated back, ``V = R W`` (module docstring). ``frame`` (10) caches the rotation between
    calls at one time: ``frame[0]`` the time it belongs to (NaN: none yet), ``frame[1:10]``
    R row-major.
    """
    rotating = params[P_ROTATING] != 0.0
    x0, x1, x2 = px, py, pz
    if rotating:
        if frame[0] != t:
            _, r, _ = frame_rotation(params, t)
            frame[0] = t
            for m in range(9):
                frame[1 + m] = r[m]
        d0 = x0 - params[P_CENTRE]
        d1 = x1 - params[P_CENTRE + 1]
        d2 = x2 - params[P_CENTRE + 2]
        x0 = frame[1] * d0 + frame[4] * d1 + frame[7] * d2
        x1 = frame[2] * d0 + frame[5] * d1 + frame[8] * d2
        x2 = frame[3] * d0 + frame[6] * d1 + frame[9] * d2
    uniform = (params[P_UNIFORM] != 0.0, params[P_UNIFORM + 1] != 0.0, params[P_UNIFORM + 2] != 0.0)
    ok, w0, w1, w2 = trilinear_velocity_point(xs, ys, zs, uniform, vel, x0, x1, x2)
    if not ok:
        for i in range(3):
            out[i] = np.nan
        return STATUS_OUTSIDE
    if not rotating:
        out[0] = w0
        out[1] = w1
        out[2] = w2
        return STATUS_OK
    if params[P_RELATIVE] != 0.0:
        omega = params[P_OMEGA]
        a0 = omega * params[P_AXIS]
        a1 = omega * params[P_AXIS + 1]
        a2 = omega * params[P_AXIS + 2]
        c = _cross3(a0, a1, a2, x0, x1, x2)
        w0 += c[0]
        w1 += c[1]
        w2 += c[2]
    for i in range(3):
        out[i] = frame[1 + 3 * i] * w0 + frame[2 + 3 * i] * w1 + frame[3 + 3 * i] * w2
    return STATUS_OK


@njit(cache=True, inline="always")
def _corner_values(vel, i, j, k, c):
    """Component ``c`` of snapshot 0 at the cell's corners, (v000, v100, v010, v110, v001, v101, v011, v111)."""
    return (float(vel[0, i, j, k, c]), float(vel[0, i + 1, j, k, c]), float(vel[0, i, j + 1, k, c]),
            float(vel[0, i + 1, j + 1, k, c]), float(vel[0, i, j, k + 1, c]), float(vel[0, i + 1, j, k + 1, c]),
            float(vel[0, i, j + 1, k + 1, c]), float(vel[0, i + 1, j + 1, k + 1, c]))


@njit(cache=True, inline="always")
def _bilinear_faces(v, fy, fz):
    """Bilinear in (y, z) on the two x faces of the corner values ``v``: (a00, a10, b00, b10, face0, face1)."""
    a00 = v[0] + fz * (v[4] - v[0])
    a10 = v[2] + fz * (v[6] - v[2])
    b00 = v[1] + fz * (v[5] - v[1])
    b10 = v[3] + fz * (v[7] - v[3])
    return a00, a10, b00, b10, a00 + fy * (a10 - a00), b00 + fy * (b10 - b00)


@njit(cache=True, inline="always")
def _trilinear_component(vel, i, j, k, c, fx, fy, fz):
    """Component ``c`` of snapshot 0: bilinear in (y, z) on the two x faces, then along x."""
    faces = _bilinear_faces(_corner_values(vel, i, j, k, c), fy, fz)
    return faces[4] + fx * (faces[5] - faces[4])


@njit(cache=True, inline="always")
def _velocity_gradient_point(xs, ys, zs, uniform, vel, nodal, px, py, pz, p, velocity_out, gradient_out):
    """Allocation-free velocity and gradient at one point (snapshot 0), the values of
    :func:`sample_grid_flow`'s; False if no data."""
    i, fx = find_cell(xs, uniform[0], px)
    if i < 0:
        return False
    j, fy = find_cell(ys, uniform[1], py)
    if j < 0:
        return False
    k, fz = find_cell(zs, uniform[2], pz)
    if k < 0:
        return False
    for c in range(3):
        faces = _bilinear_faces(_corner_values(vel, i, j, k, c), fy, fz)
        value = faces[4] + fx * (faces[5] - faces[4])
        if not np.isfinite(value):
            return False
        velocity_out[p, c] = value
    sx, sy, sz = _cell_coefficients(nodal, xs, ys, zs, i, j, k)
    # no Hessian: the scratch argument (a row of the output) is not written
    g = _nodal_interpolant(vel, nodal, 0, i, j, k, xs, ys, zs, fx, fy, fz, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
                           sx, sy, sz, False, gradient_out[p, 0])
    for c in range(3):
        for d in range(3):
            gradient_out[p, c, d] = g[3 * c + d]
    return True


LOCALITY_BINS = 16


@njit(cache=True)
def locality_order(field, points):
    """A permutation of ``points`` grouping them by coarse blocks of the grid (counting sort).

    Visiting random points block by block keeps each block's nodes in cache; the result
    does not depend on the order, only the speed does.
    """
    n = points.shape[0]
    nb = LOCALITY_BINS
    lo = np.array([field.x[0], field.y[0], field.z[0]])
    span = np.array([field.x[-1] - field.x[0], field.y[-1] - field.y[0], field.z[-1] - field.z[0]])
    keys = np.empty(n, dtype=np.int64)
    counts = np.zeros(nb * nb * nb + 1, dtype=np.int64)
    for p in range(n):
        key = 0
        for d in range(3):
            b = int((points[p, d] - lo[d]) / span[d] * nb)
            if b < 0 or b != b:
                b = 0
            elif b >= nb:
                b = nb - 1
            key = key * nb + b
        keys[p] = key
        counts[key + 1] += 1
    for m in range(nb * nb * nb):
        counts[m + 1] += counts[m]
    order = np.empty(n, dtype=np.int64)
    for p in range(n):
        order[counts[keys[p]]] = p
        counts[keys[p]] += 1
    return order


LOCALITY_BLOCK = 4096  # points gathered, sampled and scattered together


@njit(cache=True, parallel=True)
def velocity_and_gradient(field, points, velocity_out, gradient_out):
    """Velocity (N, 3) and gradient (N, 3, 3) at many points of a non-rotating steady grid.

    The light path for bulk probing and benchmarks: no Hessian, no solids check, no frame.
    Points outside the grid or in cells without data get NaN. Returns how many did.

    Points are visited in :func:`locality_order`, a block at a time: the block's points are
    gathered into a contiguous scratch, sampled there and scattered back. Sampling straight
    from and into the caller's arrays in that order spent as long on their scattered rows as
    on the grid (each point's result is the same either way).
    """
    n = points.shape[0]
    order = locality_order(field, points)
    xs, ys, zs, vel, nodal = field.x, field.y, field.z, field.velocity, field.nodal_gradient
    uniform = (field.params[P_UNIFORM] != 0.0, field.params[P_UNIFORM + 1] != 0.0,
               field.params[P_UNIFORM + 2] != 0.0)
    bad = 0
    for block in prange((n + LOCALITY_BLOCK - 1) // LOCALITY_BLOCK):
        start = block * LOCALITY_BLOCK
        size = min(n, start + LOCALITY_BLOCK) - start
        at = np.empty((size, 3))
        velocity = np.empty((size, 3))
        gradient = np.empty((size, 3, 3))
        for q in range(size):
            for c in range(3):
                at[q, c] = points[order[start + q], c]
        for q in range(size):
            if not _velocity_gradient_point(xs, ys, zs, uniform, vel, nodal, at[q, 0], at[q, 1], at[q, 2], q,
                                            velocity, gradient):
                bad += 1
                for c in range(3):
                    velocity[q, c] = np.nan
                    for d in range(3):
                        gradient[q, c, d] = np.nan
        for q in range(size):
            p = order[start + q]
            for c in range(3):
                velocity_out[p, c] = velocity[q, c]
                for d in range(3):
                    gradient_out[p, c, d] = gradient[q, c, d]
    return bad
