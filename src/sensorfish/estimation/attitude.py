"""Attitude for the error-state filter: rotation-vector perturbations of the quaternion.

Conventions are those of :mod:`sensorfish.physics.rotation`: quaternion ``e`` with the
scalar ``e4`` last, ``Q(e)`` mapping inertial to body vectors, and ``de/dt = 1/2 Omega(w) e``
for body rates ``w`` (seed 001 eq. 2.13, :func:`~sensorfish.physics.rotation.quaternion_rate`).

The attitude error is a rotation vector ``phi`` in **body axes**: the true body is the
estimated one turned by ``phi`` about its own axes, ``e_true = rotate_body(e_hat, phi)``,
so that ``Q_true = exp(-[phi x]) Q_hat`` (Groves 2013 section 14.2.1, the "body-frame"
attitude error). Three numbers, no singularity, and the quaternion stays unit length.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..physics.rotation import quaternion_rate, rotation_matrix


@njit(cache=True)
def rotate_body(e, phi, out):
    """``out`` = the attitude ``e`` turned by the body-axes rotation vector ``phi`` (rad).

    The exact solution of seed 001 eq. 2.13 for a constant rate ``phi`` over unit time:
    since ``Omega(phi)^2 = -|phi|^2 I``, ``e(1) = (cos(a/2) I + sin(a/2)/a Omega(phi)) e``
    with ``a = |phi|``. Renormalised against rounding.
    """
    a2 = phi[0] * phi[0] + phi[1] * phi[1] + phi[2] * phi[2]
    a = np.sqrt(a2)
    if a < 1e-8:
        c = 1.0 - a2 / 8.0
        s = 0.5 - a2 / 48.0
    else:
        c = np.cos(0.5 * a)
        s = np.sin(0.5 * a) / a
    rate = np.empty(4)
    quaternion_rate(e, phi, rate)  # = 1/2 Omega(phi) e
    norm = 0.0
    for i in range(4):
        out[i] = c * e[i] + 2.0 * s * rate[i]
        norm += out[i] * out[i]
    norm = np.sqrt(norm)
    for i in range(4):
        out[i] /= norm


@njit(cache=True)
def rotation_vector_from_matrix(R, out):
    """``psi`` with ``exp([psi x]) = R`` for a rotation matrix ``R`` (angle below pi)."""
    cos_angle = 0.5 * (R[0, 0] + R[1, 1] + R[2, 2] - 1.0)
    cos_angle = min(1.0, max(-1.0, cos_angle))
    angle = np.arccos(cos_angle)
    sin_angle = np.sin(angle)
    factor = 0.5 if angle < 1e-6 else 0.5 * angle / sin_angle
    out[0] = factor * (R[2, 1] - R[1, 2])
    out[1] = factor * (R[0, 2] - R[2, 0])
    out[2] = factor * (R[1, 0] - R[0, 1])


@njit(cache=True)
def attitude_error(e_hat, e_true, out):
    """The body-axes rotation vector ``phi`` with ``e_true = rotate_body(e_hat, phi)``.

    ``Q_true Q_hat^T = exp(-[phi x])``, so ``phi = -log(Q_true Q_hat^T)``.
    """
    R = rotation_matrix(e_true) @ rotation_matrix(e_hat).T
    rotation_vector_from_matrix(R, out)
    for i in range(3):
        out[i] = -out[i]


def attitude_errors(e_hat, e_true) -> np.ndarray:
    """Row-wise :func:`attitude_error` for (N, 4) arrays: (N, 3) rotation vectors (rad)."""
    e_hat = np.atleast_2d(np.asarray(e_hat, dtype=float))
    e_true = np.atleast_2d(np.asarray(e_true, dtype=float))
    out = np.empty((e_hat.shape[0], 3))
    for i in range(e_hat.shape[0]):
        attitude_error(np.ascontiguousarray(e_hat[i]), np.ascontiguousarray(e_true[i]), out[i])
    return out


def triad(body_a, body_b, inertial_a, inertial_b) -> np.ndarray:
    """Quaternion from two vector pairs seen in body and inertial axes (TRIAD; Black 1964).

    ``a`` is trusted fully (its direction is matched exactly), ``b`` fixes the rotation about
    it. Returns ``e`` with ``Q(e) inertial_a`` parallel to ``body_a``.
    """
    from ..physics.rotation import quaternion_from_matrix

    def frame(a, b):
        t1 = np.asarray(a, float) / np.linalg.norm(a)
        t2 = np.cross(t1, np.asarray(b, float))
        norm = np.linalg.norm(t2)
        if norm < 1e-9:
            # b parallel to a: any perpendicular fixes the (then unobservable) rotation about a
            helper = np.eye(3)[int(np.argmin(np.abs(t1)))]
            t2 = np.cross(t1, helper)
            norm = np.linalg.norm(t2)
        t2 /= norm
        return np.column_stack([t1, t2, np.cross(t1, t2)])

    Q = frame(body_a, body_b) @ frame(inertial_a, inertial_b).T  # inertial -> body
    return quaternion_from_matrix(Q)
