"""The Kalman kernels against filterpy (KalmanFilter, ExtendedKalmanFilter, rts_smoother) to 1e-9."""

import numpy as np
from filterpy.kalman import ExtendedKalmanFilter, KalmanFilter, rts_smoother

from sensorfish.estimation.kalman import (error_state_rts, innovation_log_likelihood, joseph_update,
                                          linear_error_state_filter, predict_covariance, rts_smooth)


def constant_velocity_problem(seed=0, steps=60):
    rng = np.random.default_rng(seed)
    dt = 0.1
    F = np.array([[1.0, dt, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, dt], [0.0, 0.0, 0.0, 1.0]])
    q = 0.3
    block = q * np.array([[dt**3 / 3, dt**2 / 2], [dt**2 / 2, dt]])
    Q = np.zeros((4, 4))
    Q[:2, :2] = block
    Q[2:, 2:] = block
    H = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0]])
    R = np.diag([0.5**2, 0.8**2])
    x = np.array([0.0, 1.0, 2.0, -0.5])
    zs = []
    for _ in range(steps):
        x = F @ x + rng.multivariate_normal(np.zeros(4), Q)
        zs.append(H @ x + rng.multivariate_normal(np.zeros(2), R))
    return F, Q, H, R, np.array(zs), np.array([0.5, 0.0, 1.0, 0.0]), np.diag([4.0, 1.0, 4.0, 1.0])


def filterpy_run(F, Q, H, R, zs, x0, P0):
    kf = KalmanFilter(dim_x=4, dim_z=2)
    kf.x = x0.copy()
    kf.P = P0.copy()
    kf.F, kf.Q, kf.H, kf.R = F, Q, H, R
    xs, Ps = [x0.copy()], [P0.copy()]
    for z in zs:
        kf.predict()
        kf.update(z)
        xs.append(kf.x.copy())
        Ps.append(kf.P.copy())
    return np.array(xs), np.array(Ps)


def test_linear_filter_and_smoother_equal_filterpy():
    F, Q, H, R, zs, x0, P0 = constant_velocity_problem()
    ref_x, ref_P = filterpy_run(F, Q, H, R, zs, x0, P0)
    x_post, P_post, x_prior, P_prior, corrections = linear_error_state_filter(x0, P0, F, Q, H, R, zs)
    np.testing.assert_allclose(x_post, ref_x, atol=1e-9, rtol=0)
    np.testing.assert_allclose(P_post, ref_P, atol=1e-9, rtol=0)
    Fs = np.repeat(F[None], len(ref_x), axis=0)
    Qs = np.repeat(Q[None], len(ref_x), axis=0)
    ref_xs, ref_Ps, _, _ = rts_smoother(ref_x, ref_P, Fs, Qs)
    xs, Ps, _ = rts_smooth(x_post, P_post, x_prior, P_prior, Fs[:-1])
    np.testing.assert_allclose(xs, ref_xs, atol=1e-9, rtol=0)
    np.testing.assert_allclose(Ps, ref_Ps, atol=1e-9, rtol=0)
    # the error-state form the navigation filter uses gives the same smoothed states
    deltas, Ps_error = error_state_rts(P_post, P_prior, Fs[:-1], corrections)
    np.testing.assert_allclose(x_post + deltas, ref_xs, atol=1e-9, rtol=0)
    np.testing.assert_allclose(Ps_error, ref_Ps, atol=1e-9, rtol=0)
    # and smoothing helps: the smoothed variance never exceeds the filtered one
    assert np.all(np.einsum("nii->ni", Ps) <= np.einsum("nii->ni", P_post) + 1e-12)


def test_joseph_update_equals_filterpy_ekf_on_a_nonlinear_measurement():
    rng = np.random.default_rng(3)
    n = 6
    A = rng.standard_normal((n, n))
    P = A @ A.T + n * np.eye(n)
    F = np.eye(n) + 0.05 * rng.standard_normal((n, n))
    Q = 0.01 * np.eye(n)
    x = rng.standard_normal(n)
    beacon = np.array([3.0, -2.0, 1.0])

    def h(state):  # range and a bearing-like product: nonlinear in the state
        d = state[:3] - beacon
        return np.array([np.sqrt(d @ d), state[3] * state[4]])

    def jac(state):
        d = state[:3] - beacon
        J = np.zeros((2, n))
        J[0, :3] = d / np.sqrt(d @ d)
        J[1, 3] = state[4]
        J[1, 4] = state[3]
        return J

    R = np.diag([0.2, 0.05])
    z = h(x) + np.array([0.3, -0.1])
    ekf = ExtendedKalmanFilter(dim_x=n, dim_z=2)
    ekf.x = x.copy()
    ekf.P = P.copy()
    ekf.F = F
    ekf.Q = Q
    ekf.R = R
    ekf.predict()
    ekf.update(z, jac, h)
    P_ours = predict_covariance(P, F, Q)
    x_ours = F @ x
    innovation = z - h(x_ours)
    ok, nis, log_det = joseph_update(x_ours, P_ours, innovation, jac(x_ours), R, 0.0)
    assert ok
    np.testing.assert_allclose(x_ours, ekf.x, atol=1e-9, rtol=0)
    np.testing.assert_allclose(P_ours, ekf.P, atol=1e-9, rtol=0)
    S = ekf.S
    assert abs(nis - innovation @ np.linalg.solve(S, innovation)) < 1e-9
    # the innovation's log-likelihood, by which reconstruct chooses the model error, is filterpy's
    assert abs(innovation_log_likelihood(nis, log_det, 2) - ekf.log_likelihood) < 1e-9


def test_gate_rejects_an_outlier_and_leaves_the_state_alone():
    P = np.eye(2)
    x = np.zeros(2)
    H = np.eye(2)
    R = 0.01 * np.eye(2)
    ok, nis, _ = joseph_update(x, P, np.array([30.0, 0.0]), H, R, 13.8)
    assert not ok and nis > 13.8
    assert np.all(x == 0.0) and np.all(P == np.eye(2))
