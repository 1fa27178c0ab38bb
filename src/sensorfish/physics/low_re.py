"""Low-Reynolds (creeping-flow) model of a prolate spheroid, seed 001 Appendix A.

Zhang et al. (2001) as restated in the seed, with the appendix's symmetry axis z mapped to
this package's body x axis (the cyclic relabelling appendix (x, y, z) -> body (y, z, x)
keeps the frame right-handed). ``a`` is the semi-minor axis, ``beta = b / a >= 1`` the
aspect ratio (semi-major over semi-minor).
"""

from __future__ import annotations

import numpy as np
from numba import njit

# Harper & Chang (1968) shear-lift matrices in the inertial frame, seed 001 eqs. A.7 and A.11
HARPER_CHANG_DX = np.array([[0.0501, 0.0329, 0.0], [0.0182, 0.0173, 0.0], [0.0, 0.0, 0.0373]])
HARPER_CHANG_DY = np.array([[0.0173, 0.0182, 0.0], [0.0329, 0.0501, 0.0], [0.0, 0.0, 0.0373]])
HARPER_CHANG_SCRATCH = 15  # floats of scratch harper_chang_lift_into needs
_NEAR_SPHERE = 1e-6


def brenner_translation_dyadic(beta: float) -> tuple[float, float]:
    """(k_axial, k_transverse) of the translation dyadic K, seed 001 eqs. A.3-A.4 (Brenner 1964).

    Drag F = pi mu a K (V - v) (eq. A.1). k_transverse = 16 (beta^2 - 1)^(3/2) /
    ((2 beta^2 - 3) ln(beta + s) + beta s), k_axial = 8 (beta^2 - 1)^(3/2) /
    ((2 beta^2 - 1) ln(beta + s) - beta s), s = sqrt(beta^2 - 1). Both -> 6 for a sphere.
    """
    if beta < 1.0:
        raise ValueError(f"low-Re model: aspect ratio beta = {beta} < 1 (only prolate spheroids)")
    if beta - 1.0 < _NEAR_SPHERE:
        return 6.0, 6.0
    s = np.sqrt(beta * beta - 1.0)
    log_term = np.log(beta + s)
    k_transverse = 16.0 * s**3 / ((2.0 * beta * beta - 3.0) * log_term + beta * s)
    k_axial = 8.0 * s**3 / ((2.0 * beta * beta - 1.0) * log_term - beta * s)
    return float(k_axial), float(k_transverse)


def jeffery_integrals(beta: float) -> tuple[float, float, float]:
    """Jeffery's shape integrals (alpha0 = beta0, gamma0), seed 001 eqs. A.18-A.19; 2/3 each for a sphere."""
    if beta - 1.0 < _NEAR_SPHERE:
        return 2.0 / 3.0, 2.0 / 3.0, 2.0 / 3.0
    b2 = beta * beta
    s = np.sqrt(b2 - 1.0)
    log_ratio = np.log((beta - s) / (beta + s))
    alpha0 = b2 / (b2 - 1.0) + beta / (2.0 * s**3) * log_ratio
    gamma0 = -2.0 / (b2 - 1.0) - beta / s**3 * log_ratio
    return float(alpha0), float(alpha0), float(gamma0)


def jeffery_torque_coefficients(semi_minor: float, beta: float, viscosity: float) -> np.ndarray:
    """Coefficients (c_axial, c_transverse) of the Jeffery torques, seed 001 eq. A.17.

    Body x (symmetry axis): T_x = c_axial (omega_x - p); transverse:
    T_y = c_transverse [(1 - beta^2) S_xz + (1 + beta^2)(omega_y - q)],
    T_z = c_transverse [(beta^2 - 1) S_xy + (1 + beta^2)(omega_z - r)],
    with c_axial = 32 pi mu a^3 beta / (3 (alpha0 + beta0)),
    c_transverse = 16 pi mu a^3 beta / (3 (beta0 + beta^2 gamma0)), S the strain rate and omega
    the flow angular velocity in the body frame. Torque-free, this is Jeffery's orbit.
    """
    alpha0, beta0, gamma0 = jeffery_integrals(beta)
    a3 = semi_minor**3
    c_axial = 32.0 * np.pi * viscosity * a3 * beta / (3.0 * (alpha0 + beta0))
    c_transverse = 16.0 * np.pi * viscosity * a3 * beta / (3.0 * (beta0 + beta * beta * gamma0))
    return np.array([c_axial, c_transverse])


@njit(cache=True)
def jeffery_torque_into(coefficients, beta, strain_body, omega_flow_body, omega_body, out):
    """Jeffery torques (eq. A.17) about the body origin into ``out[0:3]``."""
    b2 = beta * beta
    out[0] = coefficients[0] * (omega_flow_body[0] - omega_body[0])
    out[1] = coefficients[1] * ((1.0 - b2) * strain_body[0, 2] + (1.0 + b2) * (omega_flow_body[1] - omega_body[1]))
    out[2] = coefficients[1] * ((b2 - 1.0) * strain_body[0, 1] + (1.0 + b2) * (omega_flow_body[2] - omega_body[2]))


@njit(cache=True)
def harper_chang_lift_into(Q, k_diag, semi_minor, viscosity, kinematic_viscosity, gradient_inertial,
                           relative_flow_body, out, work):
    """Shear-induced lift, seed 001 eqs. A.5-A.14 (Harper & Chang 1968), body frame, into ``out[0:3]``.

    F = pi^2 mu a^2 sqrt(|dVx/dy| / nu) S_x (K D_x K) (V - v)  +  the same with D_y, S_y and
    dVy/dx, where D and S are rotated into the body frame (D_b = Q D Q^T). Valid only for a
    shear in the inertial x-y plane (as in the seed); for a sphere it is Saffman's 6.46 law.
    ``work``: scratch of length HARPER_CHANG_SCRATCH (no allocation: the right-hand side runs
    without reference counting).
    """
    KDK = work[0:9].reshape((3, 3))
    sign = work[9:12]
    inner = work[12:15]
    for i in range(3):
        out[i] = 0.0
    for shear_case in range(2):
        if shear_case == 0:
            rate = gradient_inertial[0, 1]
            D = HARPER_CHANG_DX
        else:
            rate = gradient_inertial[1, 0]
            D = HARPER_CHANG_DY
        if rate == 0.0:
            continue
        # S = diag(s): +1 except the entry of the shear direction, the sign of the rate
        for i in range(3):
            sign[i] = 1.0
        sign[1 - shear_case] = 1.0 if rate >= 0.0 else -1.0
        for i in range(3):  # K (Q D Q^T) K
            for j in range(3):
                acc = 0.0
                for k in range(3):
                    for m in range(3):
                        acc += Q[i, k] * D[k, m] * Q[j, m]
                KDK[i, j] = k_diag[i] * acc * k_diag[j]
        for i in range(3):
            acc = 0.0
            for j in range(3):
                acc += KDK[i, j] * relative_flow_body[j]
            inner[i] = acc
        scale = np.pi**2 * viscosity * semi_minor**2 * np.sqrt(abs(rate) / kinematic_viscosity)
        for i in range(3):  # (Q S Q^T) inner
            acc = 0.0
            for j in range(3):
                entry = 0.0
                for k in range(3):
                    entry += Q[i, k] * sign[k] * Q[j, k]
                acc += entry * inner[j]
            out[i] += scale * acc
