"""Added mass of bodies of revolution (seed 001 section 3.3, seed 000 section 4).

Matrices are returned in the positive-definite convention ``M_A = -[X_u', X_v', ...]``
(kg, kg m, kg m^2), ordered (u, v, w, p, q, r), about the body origin (centre of buoyancy).
A circular section has no potential-flow roll added mass (K_p' = 0).
"""

from __future__ import annotations

import numpy as np
from numba import njit


def lamb_factors(length: float, diameter: float) -> tuple[float, float, float]:
    """Lamb's exact potential-flow added-mass factors (k1, k2, k') of a prolate spheroid.

    Semi-axes a = L/2 >= b = d/2, eccentricity e = sqrt(1 - b^2/a^2) (Lamb 1932, art. 373;
    seed 000 quotes k1 = 0.0451829, k2 = 0.9171234, k' = 0.7623149 for 6:1):
      alpha0 = 2 (1 - e^2) / e^3 * (atanh(e) - e),  beta0 = 1/e^2 - (1 - e^2) / e^3 * atanh(e)
      k1 = alpha0 / (2 - alpha0),  k2 = beta0 / (2 - beta0)
      k' = e^4 (beta0 - alpha0) / ((2 - e^2) (2 e^2 - (2 - e^2)(beta0 - alpha0)))
    The sphere limit (e -> 0) is k1 = k2 = 1/2, k' = 0.
    """
    a, b = 0.5 * length, 0.5 * diameter
    if b > a:
        raise ValueError(f"Lamb factors are for prolate spheroids: length {length} < diameter {diameter}")
    e2 = 1.0 - (b / a) ** 2
    if e2 < 1e-6:
        return 0.5, 0.5, 0.0
    e = np.sqrt(e2)
    L = np.arctanh(e)
    alpha0 = 2.0 * (1.0 - e2) / e**3 * (L - e)
    beta0 = 1.0 / e2 - (1.0 - e2) / e**3 * L
    k1 = alpha0 / (2.0 - alpha0)
    k2 = beta0 / (2.0 - beta0)
    kp = e2**2 * (beta0 - alpha0) / ((2.0 - e2) * (2.0 * e2 - (2.0 - e2) * (beta0 - alpha0)))
    return float(k1), float(k2), float(kp)


def spheroid_added_mass(length: float, diameter: float, density: float) -> np.ndarray:
    """6x6 added mass of a prolate spheroid from Lamb's factors (seed 000 section 4).

    m11 = k1 rho V, m22 = m33 = k2 rho V, m55 = m66 = k' rho V (a^2 + b^2) / 5.
    """
    a, b = 0.5 * length, 0.5 * diameter
    volume = 4.0 / 3.0 * np.pi * a * b * b
    k1, k2, kp = lamb_factors(length, diameter)
    displaced = density * volume
    return np.diag([k1 * displaced, k2 * displaced, k2 * displaced, 0.0,
                    kp * displaced * (a * a + b * b) / 5.0, kp * displaced * (a * a + b * b) / 5.0])


def sphere_added_mass(diameter: float, density: float) -> np.ndarray:
    """Sphere: m11 = m22 = m33 = rho V / 2, no rotational added mass."""
    volume = np.pi * diameter**3 / 6.0
    return np.diag([0.5 * density * volume] * 3 + [0.0] * 3)


def blevins_axial_added_mass(length: float, diameter: float, density: float) -> float:
    """Axial added mass of a cylinder from its equivalent ellipsoid, seed 001 eq. 3.25.

    -X_u' = alpha rho (4 pi / 3) (L/2) (d/2)^2 with Blevins' factor alpha for the ellipsoid of
    the same L/d; Blevins' tabulated alpha is Lamb's k1, so it is computed exactly here.
    """
    k1, _, _ = lamb_factors(length, diameter)
    return k1 * density * 4.0 / 3.0 * np.pi * (0.5 * length) * (0.5 * diameter) ** 2


def strip_added_mass(x_nodes, weights, radius, density: float) -> np.ndarray:
    """Cross-flow added mass by strip theory, seed 001 eqs. 3.26-3.27.

    Sectional added mass m_a(x) = rho pi R(x)^2 (eq. 3.26); integrated over the length with
    quadrature nodes ``x_nodes``/``weights`` (body x, origin at the centre of buoyancy):
      m22 = m33 = int m_a,  m35 = -m26 = -int x m_a,  m55 = m66 = int x^2 m_a   (eq. 3.27).
    Axial and roll terms are left at zero (see :func:`blevins_axial_added_mass`).
    """
    x = np.asarray(x_nodes, dtype=float)
    section = density * np.pi * np.asarray(radius, dtype=float) ** 2 * np.asarray(weights, dtype=float)
    m0, m1, m2 = section.sum(), (x * section).sum(), (x * x * section).sum()
    M = np.zeros((6, 6))
    M[1, 1] = M[2, 2] = m0
    M[4, 4] = M[5, 5] = m2
    # a w-translation of a section at x adds a pitch moment -x * force (y-axis moment of r x F)
    M[2, 4] = M[4, 2] = -m1
    M[1, 5] = M[5, 1] = m1
    return M


@njit(cache=True, inline="always")
def added_mass_coriolis_into(M_A, nu_r, out):
    """Kirchhoff/Imlay velocity terms ``C_A(nu_r) nu_r`` including the Munk moment.

    seed 001 eqs. 3.20-3.33 (Newman 1977); with ``M_A = [[A11, A12], [A21, A22]]``:
      out[0:3] = w x (A11 v + A12 w)
      out[3:6] = w x (A21 v + A22 w) + v x (A11 v + A12 w)
    evaluated at the velocities relative to the ambient flow (eq. 3.33); the added-mass force
    is ``-M_A nu_r' - out``. For a slender body the v x (A11 v) part is the Munk moment
    (Z_w' - X_u') u w of eq. 3.31.
    """
    # explicit sums: BLAS calls on 6-vectors cost more than the arithmetic in a Numba kernel
    lin0 = lin1 = lin2 = ang0 = ang1 = ang2 = 0.0
    for j in range(6):
        lin0 += M_A[0, j] * nu_r[j]
        lin1 += M_A[1, j] * nu_r[j]
        lin2 += M_A[2, j] * nu_r[j]
        ang0 += M_A[3, j] * nu_r[j]
        ang1 += M_A[4, j] * nu_r[j]
        ang2 += M_A[5, j] * nu_r[j]
    lin = (lin0, lin1, lin2)
    ang = (ang0, ang1, ang2)
    v0, v1, v2 = nu_r[0], nu_r[1], nu_r[2]
    w0, w1, w2 = nu_r[3], nu_r[4], nu_r[5]
    out[0] = w1 * lin[2] - w2 * lin[1]
    out[1] = w2 * lin[0] - w0 * lin[2]
    out[2] = w0 * lin[1] - w1 * lin[0]
    out[3] = w1 * ang[2] - w2 * ang[1] + v1 * lin[2] - v2 * lin[1]
    out[4] = w2 * ang[0] - w0 * ang[2] + v2 * lin[0] - v0 * lin[2]
    out[5] = w0 * ang[1] - w1 * ang[0] + v0 * lin[1] - v1 * lin[0]
