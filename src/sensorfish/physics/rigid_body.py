"""Rigid-body Newton-Euler equations about the centre of buoyancy (seed 001 section 2.2).

The body-frame origin is the centre of buoyancy; the centre of mass sits at ``r_g``.
F = m (v' + W' x r_g + W x v + W x (W x r_g))            (eq. 2.19)
M = m r_g x (v' + W x v) + I_o W' + W x (I_o W)          (eq. 2.20)
with ``I_o`` the inertia tensor about the origin. Split as ``M_RB nu' + c(nu) = tau``.
"""

from __future__ import annotations

import numpy as np
from numba import njit


def skew(a) -> np.ndarray:
    """Cross-product matrix: ``skew(a) @ b == a x b``."""
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def inertia_about_origin(inertia_cm, mass: float, center_of_mass) -> np.ndarray:
    """Parallel-axis theorem: inertia about the body origin from the one about the centre of mass."""
    r = np.asarray(center_of_mass, dtype=float)
    return np.asarray(inertia_cm, dtype=float) + mass * (np.dot(r, r) * np.eye(3) - np.outer(r, r))


def rigid_body_mass_matrix(mass: float, center_of_mass, inertia_origin) -> np.ndarray:
    """6x6 rigid-body mass matrix about the origin, seed 001 eq. 2.23 (seed 000 eq. 2.26)."""
    M = np.zeros((6, 6))
    M[:3, :3] = mass * np.eye(3)
    S = skew(np.asarray(center_of_mass, dtype=float))
    M[:3, 3:] = -mass * S
    M[3:, :3] = mass * S
    M[3:, 3:] = np.asarray(inertia_origin, dtype=float)
    return M


@njit(cache=True, inline="always")
def rigid_body_coriolis_into(mass, r_g, inertia_origin, nu, out):
    """The velocity-dependent terms of eqs. 2.19-2.20 (``f_i``, ``T_i`` of eq. 4.2 times m).

    ``out[0:3] = m (W x v + W x (W x r_g))``, ``out[3:6] = m r_g x (W x v) + W x (I_o W)``,
    so that ``M_RB nu' + out = tau``. Written with scalars: this runs several times per step.
    """
    u, v, w = nu[0], nu[1], nu[2]
    p, q, r = nu[3], nu[4], nu[5]
    xg, yg, zg = r_g[0], r_g[1], r_g[2]
    # W x v
    a0, a1, a2 = q * w - r * v, r * u - p * w, p * v - q * u
    # W x (W x r_g)
    b0, b1, b2 = q * zg - r * yg, r * xg - p * zg, p * yg - q * xg
    c0, c1, c2 = q * b2 - r * b1, r * b0 - p * b2, p * b1 - q * b0
    out[0] = mass * (a0 + c0)
    out[1] = mass * (a1 + c1)
    out[2] = mass * (a2 + c2)
    # I_o W
    i0 = inertia_origin[0, 0] * p + inertia_origin[0, 1] * q + inertia_origin[0, 2] * r
    i1 = inertia_origin[1, 0] * p + inertia_origin[1, 1] * q + inertia_origin[1, 2] * r
    i2 = inertia_origin[2, 0] * p + inertia_origin[2, 1] * q + inertia_origin[2, 2] * r
    out[3] = mass * (yg * a2 - zg * a1) + (q * i2 - r * i1)
    out[4] = mass * (zg * a0 - xg * a2) + (r * i0 - p * i2)
    out[5] = mass * (xg * a1 - yg * a0) + (p * i1 - q * i0)


def rigid_body_coriolis_forces(mass: float, center_of_mass, inertia_origin, nu) -> np.ndarray:
    """``c(nu)`` of ``M_RB nu' + c(nu) = tau`` (eqs. 2.19-2.22); see :func:`rigid_body_coriolis_into`."""
    out = np.empty(6)
    rigid_body_coriolis_into(float(mass), np.asarray(center_of_mass, dtype=float),
                             np.ascontiguousarray(inertia_origin, dtype=float),
                             np.asarray(nu, dtype=float), out)
    return out
