"""Frozen copy of the gridded-field sampler as it was before the allocation-free rewrite.

Test-only reference: ``tests/fields/test_sampler_reference.py`` checks that the fast
``sample_grid_flow`` / ``sample_grid_solids`` give the same results (to 1e-12 relative) as
this straightforward implementation (nodal three-point differences at every corner, small
temporary arrays, the whole FlowField passed to each helper). Do not optimise this file.
Changed once since it was frozen, with the sampler: the velocity gradient is the trilinear
interpolant of the nodal gradients (continuous across cell faces), no longer the derivative of
the trilinear velocity.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from sensorfish.fields.base import (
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

# params layout of KIND_GRID, frozen here (grid.py writes it)
P_UNIFORM = 0
P_PERIOD = 3
P_ROTATING = 4
P_RELATIVE = 5
P_OMEGA = 6
P_AXIS = 7
P_CENTRE = 10
P_REFERENCE_TIME = 13
P_HAS_SOLIDS = 14
P_N_TAGS = 15
P_TAG_ROTATES = 16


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


@njit(cache=True)
def rotation_matrix(axis, angle, out):
    """Rodrigues rotation by ``angle`` about the unit ``axis`` (frame -> inertial components)."""
    c = np.cos(angle)
    s = np.sin(angle)
    ax, ay, az = axis[0], axis[1], axis[2]
    t = 1.0 - c
    out[0, 0] = c + t * ax * ax
    out[0, 1] = t * ax * ay - s * az
    out[0, 2] = t * ax * az + s * ay
    out[1, 0] = t * ay * ax + s * az
    out[1, 1] = c + t * ay * ay
    out[1, 2] = t * ay * az - s * ax
    out[2, 0] = t * az * ax - s * ay
    out[2, 1] = t * az * ay + s * ax
    out[2, 2] = c + t * az * az


@njit(cache=True)
def _cross(a, b, out):
    out[0] = a[1] * b[2] - a[2] * b[1]
    out[1] = a[2] * b[0] - a[0] * b[2]
    out[2] = a[0] * b[1] - a[1] * b[0]


@njit(cache=True)
def _locate(field, xi, cell, frac):
    """Cell indices and fractions of ``xi`` in the grid; False when outside."""
    params = field.params
    axes = (field.x, field.y, field.z)
    for d in range(3):
        i, f = find_cell(axes[d], params[P_UNIFORM + d] != 0.0, xi[d])
        if i < 0:
            return False
        cell[d] = i
        frac[d] = f
    return True


@njit(cache=True)
def _trilinear_scalar(arr, i, j, k, frac, h, grad):
    """Value of a node array [nx, ny, nz] in a cell and the gradient of its interpolant."""
    fx, fy, fz = frac[0], frac[1], frac[2]
    value = 0.0
    grad[0] = 0.0
    grad[1] = 0.0
    grad[2] = 0.0
    for a in range(2):
        wx = fx if a else 1.0 - fx
        dwx = (1.0 if a else -1.0) / h[0]
        for b in range(2):
            wy = fy if b else 1.0 - fy
            dwy = (1.0 if b else -1.0) / h[1]
            for c in range(2):
                wz = fz if c else 1.0 - fz
                dwz = (1.0 if c else -1.0) / h[2]
                v = float(arr[i + a, j + b, k + c])
                value += wx * wy * wz * v
                grad[0] += dwx * wy * wz * v
                grad[1] += wx * dwy * wz * v
                grad[2] += wx * wy * dwz * v
    return value


@njit(cache=True)
def _trilinear_vector(vel, s, i, j, k, frac, h, value, grad):
    """Trilinear velocity (3) and its exact gradient grad[c, d] at snapshot ``s``.

    Returns False when a corner holds no data (NaN).
    """
    fx, fy, fz = frac[0], frac[1], frac[2]
    for c in range(3):
        value[c] = 0.0
        for d in range(3):
            grad[c, d] = 0.0
    for a in range(2):
        wx = fx if a else 1.0 - fx
        dwx = (1.0 if a else -1.0) / h[0]
        for b in range(2):
            wy = fy if b else 1.0 - fy
            dwy = (1.0 if b else -1.0) / h[1]
            for cc in range(2):
                wz = fz if cc else 1.0 - fz
                dwz = (1.0 if cc else -1.0) / h[2]
                w = wx * wy * wz
                gx = dwx * wy * wz
                gy = wx * dwy * wz
                gz = wx * wy * dwz
                for c in range(3):
                    v = float(vel[s, i + a, j + b, k + cc, c])
                    if not np.isfinite(v):
                        return False
                    value[c] += w * v
                    grad[c, 0] += gx * v
                    grad[c, 1] += gy * v
                    grad[c, 2] += gz * v
    return True


@njit(cache=True)
def _node_value(vel, s, idx, c):
    return float(vel[s, idx[0], idx[1], idx[2], c])


@njit(cache=True)
def _nodal_derivative(vel, s, node, c, d, axis):
    """dV_c/dx_d at a node: three-point difference exact for quadratics on any spacing.

    Central where both neighbours hold data, one-sided (three-point, else two-point)
    at the ends of the axis or next to a node without data.
    """
    n = axis.shape[0]
    m = node[d]
    idx = node.copy()
    f0 = _node_value(vel, s, idx, c)
    fm = np.nan
    fp = np.nan
    if m > 0:
        idx[d] = m - 1
        fm = _node_value(vel, s, idx, c)
    if m < n - 1:
        idx[d] = m + 1
        fp = _node_value(vel, s, idx, c)
    if np.isfinite(fm) and np.isfinite(fp):
        hm = axis[m] - axis[m - 1]
        hp = axis[m + 1] - axis[m]
        return (-hp / (hm * (hm + hp)) * fm + (hp - hm) / (hm * hp) * f0
                + hm / (hp * (hm + hp)) * fp)
    if np.isfinite(fp):
        h1 = axis[m + 1] - axis[m]
        if m + 2 < n:
            idx[d] = m + 2
            f2 = _node_value(vel, s, idx, c)
            if np.isfinite(f2):
                h2 = axis[m + 2] - axis[m + 1]
                return (-(2.0 * h1 + h2) / (h1 * (h1 + h2)) * f0 + (h1 + h2) / (h1 * h2) * fp
                        - h1 / (h2 * (h1 + h2)) * f2)
        return (fp - f0) / h1
    if np.isfinite(fm):
        h1 = axis[m] - axis[m - 1]
        if m - 2 >= 0:
            idx[d] = m - 2
            f2 = _node_value(vel, s, idx, c)
            if np.isfinite(f2):
                h2 = axis[m - 1] - axis[m - 2]
                return ((2.0 * h1 + h2) / (h1 * (h1 + h2)) * f0 - (h1 + h2) / (h1 * h2) * fm
                        + h1 / (h2 * (h1 + h2)) * f2)
        return (f0 - fm) / h1
    return np.nan


@njit(cache=True)
def _hessian(field, s, cell, frac, h, hess, grad):
    """grad[c, d]: the trilinear interpolant of the nodal gradients dV_c/dx_d; hess[c, d, l] =
    d2 V_c / dx_d dx_l, its derivative (symmetrised)."""
    axes = (field.x, field.y, field.z)
    vel = field.velocity
    raw = np.zeros((3, 3, 3))
    node = np.zeros(3, dtype=np.int64)
    fx, fy, fz = frac[0], frac[1], frac[2]
    for c in range(3):
        for d in range(3):
            grad[c, d] = 0.0
    for a in range(2):
        wx = fx if a else 1.0 - fx
        dwx = (1.0 if a else -1.0) / h[0]
        for b in range(2):
            wy = fy if b else 1.0 - fy
            dwy = (1.0 if b else -1.0) / h[1]
            for cc in range(2):
                wz = fz if cc else 1.0 - fz
                dwz = (1.0 if cc else -1.0) / h[2]
                w = wx * wy * wz
                node[0] = cell[0] + a
                node[1] = cell[1] + b
                node[2] = cell[2] + cc
                dl0 = dwx * wy * wz
                dl1 = wx * dwy * wz
                dl2 = wx * wy * dwz
                for c in range(3):
                    for d in range(3):
                        g = _nodal_derivative(vel, s, node, c, d, axes[d])
                        grad[c, d] += w * g
                        raw[c, d, 0] += dl0 * g
                        raw[c, d, 1] += dl1 * g
                        raw[c, d, 2] += dl2 * g
    for c in range(3):
        for d in range(3):
            for l in range(3):
                hess[c, d, l] = 0.5 * (raw[c, d, l] + raw[c, l, d])


@njit(cache=True)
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


@njit(cache=True)
def _frame(field, position, time, rot, xi, wvec):
    """Frame rotation ``rot``, frame coordinates ``xi`` and frame rate vector ``wvec``."""
    params = field.params
    if params[P_ROTATING] != 0.0:
        omega = params[P_OMEGA]
        axis = params[P_AXIS:P_AXIS + 3]
        rotation_matrix(axis, omega * (time - params[P_REFERENCE_TIME]), rot)
        for d in range(3):
            wvec[d] = omega * axis[d]
        for d in range(3):
            acc = 0.0
            for e in range(3):
                acc += rot[e, d] * (position[e] - params[P_CENTRE + e])
            xi[d] = acc
        return True
    for d in range(3):
        xi[d] = position[d]
        wvec[d] = 0.0
        for e in range(3):
            rot[d, e] = 1.0 if d == e else 0.0
    return False


@njit(cache=True)
def _cell_widths(field, cell, h):
    h[0] = field.x[cell[0] + 1] - field.x[cell[0]]
    h[1] = field.y[cell[1] + 1] - field.y[cell[1]]
    h[2] = field.z[cell[2] + 1] - field.z[cell[2]]


@njit(cache=True)
def _scalar_at(arr, s0, s1, alpha, cell, frac, h, tmp):
    if arr.shape[0] == 0:
        return np.nan
    v0 = _trilinear_scalar(arr[s0], cell[0], cell[1], cell[2], frac, h, tmp)
    if alpha == 0.0:
        return v0
    v1 = _trilinear_scalar(arr[s1], cell[0], cell[1], cell[2], frac, h, tmp)
    return (1.0 - alpha) * v0 + alpha * v1


@njit(cache=True)
def _vorticity(grad, out):
    out[0] = 0.5 * (grad[2, 1] - grad[1, 2])
    out[1] = 0.5 * (grad[0, 2] - grad[2, 0])
    out[2] = 0.5 * (grad[1, 0] - grad[0, 1])


@njit(cache=True)
def _vorticity_gradient(hess, out):
    """d(omega_i)/dx_l for omega = 1/2 curl V (seed 001 eq. 3.3) from the Hessian."""
    for l in range(3):
        out[0, l] = 0.5 * (hess[2, 1, l] - hess[1, 2, l])
        out[1, l] = 0.5 * (hess[0, 2, l] - hess[2, 0, l])
        out[2, l] = 0.5 * (hess[1, 0, l] - hess[0, 1, l])


@njit(cache=True)
def _fill_nan(out, n):
    for m in range(n):
        out[m] = np.nan


@njit(cache=True)
def sample_grid_flow(field, position, time, out):
    """``sample_flow`` for KIND_GRID (layout of ``out`` in :mod:`sensorfish.fields.base`)."""
    _fill_nan(out, FLOW_SIZE)
    params = field.params
    rot = np.empty((3, 3))
    xi = np.empty(3)
    wvec = np.empty(3)
    rotating = _frame(field, position, time, rot, xi, wvec)
    cell = np.empty(3, dtype=np.int64)
    frac = np.empty(3)
    if not _locate(field, xi, cell, frac):
        return STATUS_OUTSIDE
    h = np.empty(3)
    _cell_widths(field, cell, h)
    tmp = np.empty(3)
    if params[P_HAS_SOLIDS] != 0.0:
        if _trilinear_scalar(field.sdf, cell[0], cell[1], cell[2], frac, h, tmp) < 0.0:
            return STATUS_IN_SOLID
    s0, s1, alpha, inv_dt = _time_bracket(field.times, params[P_PERIOD], time)
    if s0 < 0:
        return STATUS_OUTSIDE

    v0 = np.empty(3)
    g0 = np.empty((3, 3))
    hs0 = np.empty((3, 3, 3))
    if not _trilinear_vector(field.velocity, s0, cell[0], cell[1], cell[2], frac, h, v0, g0):
        return STATUS_OUTSIDE
    _hessian(field, s0, cell, frac, h, hs0, g0)
    W = v0.copy()
    GW = g0.copy()
    HW = hs0.copy()
    dWdt = np.zeros(3)
    dGdt = np.zeros((3, 3))
    dHdt = np.zeros((3, 3, 3))
    if field.times.shape[0] > 1:
        v1 = np.empty(3)
        g1 = np.empty((3, 3))
        hs1 = np.empty((3, 3, 3))
        if not _trilinear_vector(field.velocity, s1, cell[0], cell[1], cell[2], frac, h, v1, g1):
            return STATUS_OUTSIDE
        _hessian(field, s1, cell, frac, h, hs1, g1)
        W = (1.0 - alpha) * v0 + alpha * v1
        GW = (1.0 - alpha) * g0 + alpha * g1
        HW = (1.0 - alpha) * hs0 + alpha * hs1
        dWdt = (v1 - v0) * inv_dt
        dGdt = (g1 - g0) * inv_dt
        dHdt = (hs1 - hs0) * inv_dt

    if rotating and params[P_RELATIVE] != 0.0:
        wx = np.empty(3)
        _cross(wvec, xi, wx)
        for c in range(3):
            W[c] += wx[c]
        # gradient of w x xi is the cross-product matrix [w]x
        GW[0, 1] -= wvec[2]
        GW[0, 2] += wvec[1]
        GW[1, 0] += wvec[2]
        GW[1, 2] -= wvec[0]
        GW[2, 0] -= wvec[1]
        GW[2, 1] += wvec[0]

    omW = np.empty(3)
    _vorticity(GW, omW)
    domWdt = np.empty(3)
    _vorticity(dGdt, domWdt)
    VG = np.empty((3, 3))
    _vorticity_gradient(HW, VG)
    dVGdt = np.empty((3, 3))
    _vorticity_gradient(dHdt, dVGdt)

    if rotating:
        wxi = np.empty(3)
        _cross(wvec, xi, wxi)
        wW = np.empty(3)
        _cross(wvec, W, wW)
        wom = np.empty(3)
        _cross(wvec, omW, wom)
        accel = np.empty(3)
        dom = np.empty(3)
        for c in range(3):
            a1 = wW[c] + dWdt[c]
            a2 = wom[c] + domWdt[c]
            for d in range(3):
                a1 -= GW[c, d] * wxi[d]
                a2 -= VG[c, d] * wxi[d]
            accel[c] = a1
            dom[c] = a2
        Vabs = rot @ W
        Gabs = rot @ GW @ rot.T
        VGabs = rot @ VG @ rot.T
        Aabs = rot @ accel
        DOabs = rot @ dom
    else:
        Vabs = W
        Gabs = GW
        VGabs = VG
        Aabs = dWdt
        DOabs = domWdt
    for c in range(3):
        out[FLOW_VELOCITY + c] = Vabs[c]
        out[FLOW_DVDT + c] = Aabs[c]
        out[FLOW_DVORTICITY_DT + c] = DOabs[c]
        for d in range(3):
            out[FLOW_GRADIENT + 3 * c + d] = Gabs[c, d]
            out[FLOW_VORTICITY_GRAD + 3 * c + d] = VGabs[c, d]
    out[FLOW_PRESSURE] = _scalar_at(field.pressure, s0, s1, alpha, cell, frac, h, tmp)
    out[FLOW_TKE] = _scalar_at(field.tke, s0, s1, alpha, cell, frac, h, tmp)
    out[FLOW_DISSIPATION] = _scalar_at(field.dissipation, s0, s1, alpha, cell, frac, h, tmp)
    return STATUS_OK


@njit(cache=True)
def sample_grid_solids(field, position, time, out):
    """``sample_solids`` for KIND_GRID: distance, outward normal, nearest tag, surface velocity.

    Inside the domain the status is STATUS_OK even within a solid (the distance is then
    negative, the penetration depth); outside the domain it is STATUS_OUTSIDE with NaN.
    """
    params = field.params
    if params[P_HAS_SOLIDS] == 0.0:
        for m in range(SOLID_SIZE):
            out[m] = 0.0
        out[SOLID_DISTANCE] = np.inf
        out[SOLID_TAG] = NO_SOLID_TAG
        return STATUS_OK
    _fill_nan(out, SOLID_SIZE)
    rot = np.empty((3, 3))
    xi = np.empty(3)
    wvec = np.empty(3)
    _frame(field, position, time, rot, xi, wvec)
    cell = np.empty(3, dtype=np.int64)
    frac = np.empty(3)
    if not _locate(field, xi, cell, frac):
        return STATUS_OUTSIDE
    h = np.empty(3)
    _cell_widths(field, cell, h)
    grad = np.empty(3)
    dist = _trilinear_scalar(field.sdf, cell[0], cell[1], cell[2], frac, h, grad)
    norm = np.sqrt(grad[0] ** 2 + grad[1] ** 2 + grad[2] ** 2)
    normal = np.zeros(3)
    if norm > 0.0:
        normal = rot @ (grad / norm)
    tag = field.solid_tag[cell[0] + (1 if frac[0] >= 0.5 else 0),
                          cell[1] + (1 if frac[1] >= 0.5 else 0),
                          cell[2] + (1 if frac[2] >= 0.5 else 0)]
    out[SOLID_DISTANCE] = dist
    for c in range(3):
        out[SOLID_NORMAL + c] = normal[c]
        out[SOLID_VELOCITY + c] = 0.0
    out[SOLID_TAG] = tag
    n_tags = int(params[P_N_TAGS])
    if 0 <= tag < n_tags and params[P_TAG_ROTATES + tag] != 0.0:
        r = np.empty(3)
        for c in range(3):
            r[c] = position[c] - dist * normal[c] - params[P_CENTRE + c]
        v = np.empty(3)
        _cross(wvec, r, v)
        for c in range(3):
            out[SOLID_VELOCITY + c] = v[c]
    return STATUS_OK


@njit(cache=True)
def reference_flow_points(field, points, times):
    """Reference ``sample_grid_flow`` at each point (serial): (out [N, FLOW_SIZE], status [N])."""
    n = points.shape[0]
    out = np.empty((n, FLOW_SIZE))
    status = np.empty(n, dtype=np.int64)
    for p in range(n):
        status[p] = sample_grid_flow(field, points[p], times[p], out[p])
    return out, status


@njit(cache=True)
def reference_solids_points(field, points, times):
    """Reference ``sample_grid_solids`` at each point (serial): (out [N, SOLID_SIZE], status [N])."""
    n = points.shape[0]
    out = np.empty((n, SOLID_SIZE))
    status = np.empty(n, dtype=np.int64)
    for p in range(n):
        status[p] = sample_grid_solids(field, points[p], times[p], out[p])
    return out, status
