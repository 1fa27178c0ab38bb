"""Linear-Gaussian building blocks shared by every filter in this package (Numba kernels).

All vectors are 1-D arrays and all matrices 2-D, never column vectors. The equations are
the textbook ones (Bar-Shalom, Li & Kirubarajan 2001, "Estimation with Applications to
Tracking and Navigation", sections 5.2 and 8.6; Groves 2013, "Principles of GNSS,
Inertial, and Multisensor Integrated Navigation Systems", 2nd ed., sections 3.2 and 3.4):

* prediction ``P <- F P F^T + Q`` (Bar-Shalom eq. 5.2.3-4);
* update in Joseph form ``P <- (I - K H) P (I - K H)^T + K R K^T`` with
  ``K = P H^T S^-1`` and ``S = H P H^T + R`` (Bar-Shalom eq. 5.2.3-18), which stays
  symmetric positive semi-definite for any gain, unlike ``(I - K H) P``;
* the normalised innovation squared ``y^T S^-1 y`` (Mahalanobis distance squared, chi-square
  with ``dim(y)`` degrees of freedom when the filter is consistent; Bar-Shalom 5.4.2), used
  for gating, and with ``log det S`` the innovation's log-likelihood
  ``-(y^T S^-1 y + log det S + dim(y) log 2 pi) / 2`` (Bar-Shalom eq. 5.2.5-3, the measurements'
  likelihood given the model, whose sum over a run the model's noise levels are chosen by);
* the Rauch-Tung-Striebel backward pass (Rauch, Tung & Striebel 1965; Bar-Shalom eq.
  8.6.2-1 to 8.6.2-5): ``C_k = P_k F_k^T (P^-_{k+1})^-1``,
  ``x^s_k = x_k + C_k (x^s_{k+1} - x^-_{k+1})``,
  ``P^s_k = P_k + C_k (P^s_{k+1} - P^-_{k+1}) C_k^T``.

These functions are tested equal to filterpy's ``KalmanFilter``, ``ExtendedKalmanFilter``
and ``rts_smoother`` to 1e-9 (``tests/estimation/test_kalman.py``).
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def symmetrise(P):
    """Replace ``P`` by ``(P + P^T) / 2`` in place (rounding makes the two halves drift apart)."""
    n = P.shape[0]
    for i in range(n):
        for j in range(i + 1, n):
            value = 0.5 * (P[i, j] + P[j, i])
            P[i, j] = value
            P[j, i] = value


@njit(cache=True)
def predict_covariance(P, F, Q):
    """``F P F^T + Q`` (Bar-Shalom eq. 5.2.3-4), returned as a new symmetric array."""
    out = F @ P @ F.T + Q
    symmetrise(out)
    return out


@njit(cache=True)
def joseph_update(x, P, innovation, H, R, gate):
    """One Kalman update in Joseph form, in place on ``x`` and ``P``.

    ``innovation`` is ``z - h(x)`` at the current ``x``; ``H`` its Jacobian. With
    ``gate > 0`` an innovation whose squared Mahalanobis distance ``y^T S^-1 y`` exceeds
    ``gate`` is rejected (``x`` and ``P`` untouched). Returns ``(accepted, nis, log_det_S)``;
    a non-finite or singular innovation covariance is rejected with ``nis = log_det_S = inf``.
    """
    n = P.shape[0]
    PHt = P @ H.T
    S = H @ PHt + R
    symmetrise(S)
    for i in range(S.shape[0]):
        if not np.isfinite(S[i, i]) or S[i, i] <= 0.0 or not np.isfinite(innovation[i]):
            return False, np.inf, np.inf
    sign, log_det = np.linalg.slogdet(S)
    if not sign > 0.0:
        return False, np.inf, np.inf
    Sinv_y = np.linalg.solve(S, innovation)
    nis = 0.0
    for i in range(innovation.shape[0]):
        nis += innovation[i] * Sinv_y[i]
    if gate > 0.0 and not nis <= gate:
        return False, nis, log_det
    K = np.linalg.solve(S, PHt.T).T  # S is symmetric: K = P H^T S^-1
    x += K @ innovation
    I_KH = np.eye(n) - K @ H
    P[:, :] = I_KH @ P @ I_KH.T + K @ R @ K.T
    symmetrise(P)
    return True, nis, log_det


def innovation_log_likelihood(nis, log_det_S, dof):
    """``-(nis + log det S + dof log 2 pi) / 2``: the log-density of an innovation (Bar-Shalom eq. 5.2.5-3)."""
    return -0.5 * (nis + log_det_S + dof * np.log(2.0 * np.pi))


@njit(cache=True)
def rts_gain(P_post, P_prior_next, F):
    """Smoother gain ``C = P F^T (P^-_{k+1})^-1`` (Bar-Shalom eq. 8.6.2-4), via a solve."""
    return np.linalg.solve(P_prior_next, F @ P_post).T


@njit(cache=True)
def rts_smooth(x_post, P_post, x_prior, P_prior, F):
    """Rauch-Tung-Striebel pass over a whole run.

    ``x_post[k]``, ``P_post[k]``: filtered estimates; ``x_prior[k]``, ``P_prior[k]``: the
    predictions at ``k`` from ``k - 1`` (index 0 unused); ``F[k]`` the transition from
    ``k`` to ``k + 1``. Returns the smoothed states, covariances and gains.
    """
    n = x_post.shape[0]
    xs = x_post.copy()
    Ps = P_post.copy()
    gains = np.zeros_like(P_post)
    for k in range(n - 2, -1, -1):
        C = rts_gain(P_post[k], P_prior[k + 1], F[k])
        gains[k] = C
        xs[k] = x_post[k] + C @ (xs[k + 1] - x_prior[k + 1])
        Ps[k] = P_post[k] + C @ (Ps[k + 1] - P_prior[k + 1]) @ C.T
        symmetrise(Ps[k])
    return xs, Ps, gains


@njit(cache=True)
def error_state_rts(P_post, P_prior, F, corrections):
    """RTS pass for an error-state filter whose nominal state absorbs every correction.

    After the update at ``k`` the filter's error state is zero about the corrected nominal
    ``x_k``; ``corrections[k]`` is what that update added to the predicted nominal. With
    ``d_k`` the smoothed error about ``x_k``, the RTS recursion becomes
    ``d_k = C_k (corrections[k + 1] + d_{k+1})`` (because the smoothed state minus the
    prediction at ``k + 1`` is the correction plus ``d_{k+1}``), ``d_N = 0``, and the
    covariance recursion is unchanged. Returns ``(d, P_smoothed)``.
    """
    n = P_post.shape[0]
    d = np.zeros((n, P_post.shape[1]))
    Ps = P_post.copy()
    for k in range(n - 2, -1, -1):
        C = rts_gain(P_post[k], P_prior[k + 1], F[k])
        d[k] = C @ (corrections[k + 1] + d[k + 1])
        Ps[k] = P_post[k] + C @ (Ps[k + 1] - P_prior[k + 1]) @ C.T
        symmetrise(Ps[k])
    return d, Ps


def linear_error_state_filter(x0, P0, F, Q, H, R, measurements, gate=0.0):
    """Error-state run of a linear model (nominal absorbs each correction): a reference for tests.

    Returns ``(x_post, P_post, x_prior, P_prior, corrections)`` with index 0 the initial
    state; ``measurements[k - 1]`` is applied at step ``k`` (NaN rows are skipped).
    """
    n_steps = len(measurements)
    dim = len(x0)
    x_post = np.zeros((n_steps + 1, dim))
    P_post = np.zeros((n_steps + 1, dim, dim))
    x_prior = np.zeros_like(x_post)
    P_prior = np.zeros_like(P_post)
    corrections = np.zeros_like(x_post)
    x_post[0] = x0
    P_post[0] = P0
    x_prior[0] = x0
    P_prior[0] = P0
    for k in range(1, n_steps + 1):
        nominal = F @ x_post[k - 1]
        P = predict_covariance(P_post[k - 1], F, Q)
        x_prior[k] = nominal
        P_prior[k] = P
        dx = np.zeros(dim)
        z = np.asarray(measurements[k - 1], dtype=float)
        if np.all(np.isfinite(z)):
            joseph_update(dx, P, z - H @ nominal, H, R, gate)
        corrections[k] = dx
        x_post[k] = nominal + dx
        P_post[k] = P
    return x_post, P_post, x_prior, P_prior, corrections
