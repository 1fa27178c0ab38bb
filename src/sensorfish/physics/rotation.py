"""Attitude kinematics with quaternions (seed 001 section 2.1).

Quaternion ``e = (e1, e2, e3, e4)``, scalar part ``e4`` last, unit norm (eq. 2.7).
``Q(e)`` maps inertial vectors to body vectors (eq. 2.8); its transpose maps back.
Euler angles (roll, pitch, yaw; eqs. 2.1, 2.14) are for input and output only: they are
singular at pitch = +-90 deg.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def rotation_matrix(e):
    """Q(e): inertial -> body rotation matrix, seed 001 eq. 2.8."""
    Q = np.empty((3, 3))
    rotation_matrix_into(e, Q)
    return Q


@njit(cache=True, inline="always")
def rotation_matrix_into(e, Q):
    """Fill Q with Q(e), seed 001 eq. 2.8 (no allocation, for the right-hand side's inner loop)."""
    e1, e2, e3, e4 = e[0], e[1], e[2], e[3]
    Q[0, 0] = 1.0 - 2.0 * (e2 * e2 + e3 * e3)
    Q[0, 1] = 2.0 * (e1 * e2 + e3 * e4)
    Q[0, 2] = 2.0 * (e1 * e3 - e2 * e4)
    Q[1, 0] = 2.0 * (e1 * e2 - e3 * e4)
    Q[1, 1] = 1.0 - 2.0 * (e1 * e1 + e3 * e3)
    Q[1, 2] = 2.0 * (e2 * e3 + e1 * e4)
    Q[2, 0] = 2.0 * (e1 * e3 + e2 * e4)
    Q[2, 1] = 2.0 * (e2 * e3 - e1 * e4)
    Q[2, 2] = 1.0 - 2.0 * (e1 * e1 + e2 * e2)


@njit(cache=True, inline="always")
def quaternion_rate(e, omega_body, out):
    """de/dt from the body rates (p, q, r), seed 001 eq. 2.13; written into ``out[0:4]``."""
    p, q, r = omega_body[0], omega_body[1], omega_body[2]
    out[0] = 0.5 * (r * e[1] - q * e[2] + p * e[3])
    out[1] = 0.5 * (-r * e[0] + p * e[2] + q * e[3])
    out[2] = 0.5 * (q * e[0] - p * e[1] + r * e[3])
    out[3] = 0.5 * (-p * e[0] - q * e[1] - r * e[2])


def euler_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """Inertial -> body matrix from roll, pitch, yaw (rad), seed 001 eq. 2.1 (z-y-x sequence)."""
    cf, sf = np.cos(roll), np.sin(roll)
    ct, st = np.cos(pitch), np.sin(pitch)
    cp, sp = np.cos(yaw), np.sin(yaw)
    return np.array([
        [ct * cp, ct * sp, -st],
        [sf * st * cp - cf * sp, sf * st * sp + cf * cp, sf * ct],
        [cf * st * cp + sf * sp, cf * st * sp - sf * cp, cf * ct],
    ])


def quaternion_from_matrix(Q: np.ndarray) -> np.ndarray:
    """Unit quaternion with ``rotation_matrix(e) == Q`` (seed 001 eqs. 2.10-2.12).

    The seed divides by e4 and so loses accuracy as e4 -> 0; this picks the largest of the
    four components first (Shepperd's method), which is exact to rounding everywhere.
    The result has e4 >= 0.
    """
    Q = np.asarray(Q, dtype=float)
    trace = Q[0, 0] + Q[1, 1] + Q[2, 2]
    squares = np.array([1 + 2 * Q[0, 0] - trace, 1 + 2 * Q[1, 1] - trace,
                        1 + 2 * Q[2, 2] - trace, 1 + trace]) / 4.0
    k = int(np.argmax(squares))
    e = np.empty(4)
    e[k] = np.sqrt(squares[k])
    f = 4.0 * e[k]
    if k == 3:
        e[0] = (Q[1, 2] - Q[2, 1]) / f
        e[1] = (Q[2, 0] - Q[0, 2]) / f
        e[2] = (Q[0, 1] - Q[1, 0]) / f
    elif k == 0:
        e[1] = (Q[0, 1] + Q[1, 0]) / f
        e[2] = (Q[0, 2] + Q[2, 0]) / f
        e[3] = (Q[1, 2] - Q[2, 1]) / f
    elif k == 1:
        e[0] = (Q[0, 1] + Q[1, 0]) / f
        e[2] = (Q[1, 2] + Q[2, 1]) / f
        e[3] = (Q[2, 0] - Q[0, 2]) / f
    else:
        e[0] = (Q[0, 2] + Q[2, 0]) / f
        e[1] = (Q[1, 2] + Q[2, 1]) / f
        e[3] = (Q[0, 1] - Q[1, 0]) / f
    if e[3] < 0:
        e = -e
    return e / np.linalg.norm(e)


def quaternion_from_euler(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """Quaternion from roll, pitch, yaw in radians (eqs. 2.1 and 2.10-2.12)."""
    return quaternion_from_matrix(euler_matrix(roll, pitch, yaw))


def euler_from_quaternion(e) -> np.ndarray:
    """(roll, pitch, yaw) in radians from quaternion(s), seed 001 eq. 2.14.

    Accepts shape (4,) or (N, 4); singular (gimbal lock) at pitch = +-90 deg.
    """
    single = np.ndim(e) == 1
    e = np.atleast_2d(np.asarray(e, dtype=float))
    e1, e2, e3, e4 = e[:, 0], e[:, 1], e[:, 2], e[:, 3]
    q13 = 2.0 * (e1 * e3 - e2 * e4)
    q23 = 2.0 * (e2 * e3 + e1 * e4)
    q33 = 1.0 - 2.0 * (e1 * e1 + e2 * e2)
    q12 = 2.0 * (e1 * e2 + e3 * e4)
    q11 = 1.0 - 2.0 * (e2 * e2 + e3 * e3)
    pitch = np.arcsin(np.clip(-q13, -1.0, 1.0))
    roll = np.arctan2(q23, q33)
    yaw = np.arctan2(q12, q11)
    out = np.stack([roll, pitch, yaw], axis=1)
    return out[0] if single else out


def random_quaternions(rng: np.random.Generator, n: int) -> np.ndarray:
    """Uniformly distributed random unit quaternions (Shoemake), shape (n, 4), e4 scalar."""
    u1, u2, u3 = rng.random(n), rng.random(n), rng.random(n)
    a, b = np.sqrt(1 - u1), np.sqrt(u1)
    return np.stack([a * np.sin(2 * np.pi * u2), a * np.cos(2 * np.pi * u2),
                     b * np.sin(2 * np.pi * u3), b * np.cos(2 * np.pi * u3)], axis=1)
