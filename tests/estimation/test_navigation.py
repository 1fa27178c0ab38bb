"""Linearisation of the navigation filter against finite differences of its own nonlinear model."""

import numpy as np
import pytest

from sensorfish.estimation import navigation as nav
from sensorfish.estimation.attitude import attitude_error, rotate_body, triad
from sensorfish.fields.base import FLOW_SIZE
from sensorfish.fields.native import field_from_file
from sensorfish.physics.body import Fluid, body_model, sensor_fish
from sensorfish.physics.rotation import quaternion_from_euler, rotation_matrix

from pathlib import Path

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def kaplan():
    return field_from_file(REPO / "cfd_fields" / "kaplan.h5")


def nominal_state(seed=0):
    rng = np.random.default_rng(seed)
    nom = np.zeros(nav.NOM)
    nom[nav.N_P:nav.N_P + 3] = (-1.0, 2.0, -6.0)
    nom[nav.N_E:nav.N_E + 4] = quaternion_from_euler(0.3, -0.2, 1.1)
    Q = rotation_matrix(nom[nav.N_E:nav.N_E + 4])
    nom[nav.N_V:nav.N_V + 3] = Q @ np.array([0.0, 0.0, 5.3]) + rng.normal(0, 0.3, 3)
    nom[nav.N_D:nav.N_D + 3] = rng.normal(0, 0.3, 3)
    nom[nav.N_BA:nav.N_BA + 3] = rng.normal(0, 0.5, 3)
    nom[nav.N_BG:nav.N_BG + 3] = rng.normal(0, 0.01, 3)
    nom[nav.N_SG:nav.N_SG + 3] = rng.normal(0, 0.01, 3)
    nom[nav.N_BM:nav.N_BM + 3] = rng.normal(0, 2e-6, 3)
    nom[nav.N_DV:nav.N_DV + 3] = rng.normal(0, 0.2, 3)
    nom[nav.N_SM:nav.N_SM + 3] = rng.normal(0, 0.02, 3)
    return nom


def difference(a, b):
    """Error-state difference a - b of two nominal states (attitude as a body rotation vector,
    velocity as an inertial difference in b's body axes: the inverse of ``nav.inject``)."""
    out = np.zeros(nav.NX)
    out[nav.X_P:nav.X_P + 3] = a[nav.N_P:nav.N_P + 3] - b[nav.N_P:nav.N_P + 3]
    # velocity error: a's inertial velocity in b's body axes minus b's body velocity
    Qa = rotation_matrix(a[nav.N_E:nav.N_E + 4].copy())
    Qb = rotation_matrix(b[nav.N_E:nav.N_E + 4].copy())
    out[nav.X_V:nav.X_V + 3] = Qb @ Qa.T @ a[nav.N_V:nav.N_V + 3] - b[nav.N_V:nav.N_V + 3]
    attitude_error(b[nav.N_E:nav.N_E + 4].copy(), a[nav.N_E:nav.N_E + 4].copy(), out[nav.X_TH:nav.X_TH + 3])
    for x_slot, n_slot, width in ((nav.X_D, nav.N_D, 3), (nav.X_BA, nav.N_BA, 3), (nav.X_BG, nav.N_BG, 3),
                                  (nav.X_SG, nav.N_SG, 3), (nav.X_BP, nav.N_BP, 1), (nav.X_BM, nav.N_BM, 3),
                                  (nav.X_DV, nav.N_DV, 3), (nav.X_SM, nav.N_SM, 3)):
        out[x_slot:x_slot + width] = a[n_slot:n_slot + width] - b[n_slot:n_slot + width]
    return out


def perturb(nom, dx):
    out = nom.copy()
    nav.inject(out, dx)
    return out


def test_rotate_body_inverts_attitude_error_and_matches_the_rotation_matrix():
    rng = np.random.default_rng(1)
    for _ in range(20):
        e = rng.standard_normal(4)
        e /= np.linalg.norm(e)
        phi = rng.normal(0, 0.8, 3)
        turned = np.empty(4)
        rotate_body(e, phi, turned)
        back = np.empty(3)
        attitude_error(e, turned, back)
        np.testing.assert_allclose(back, phi, atol=1e-10)
        # Q_true = exp(-[phi x]) Q_hat: a body-axes rotation of the probe
        from scipy.spatial.transform import Rotation
        expected = Rotation.from_rotvec(-phi).as_matrix() @ rotation_matrix(e)
        np.testing.assert_allclose(rotation_matrix(turned), expected, atol=1e-12)


def test_triad_recovers_a_known_attitude():
    e = quaternion_from_euler(0.4, -1.2, 2.5)
    Q = rotation_matrix(e)
    a, b = np.array([0.3, -0.2, -9.8]), np.array([19.8e-6, 0.0, 49.2e-6])
    found = triad(Q @ a, Q @ b, a, b)
    np.testing.assert_allclose(rotation_matrix(found), Q, atol=1e-12)


def run_open_loop(field, nom0, gyro_rate, n_samples, jacobian_samples, impact=False):
    """Run the filter kernel with no measurement: returns its predicted nominal and transition.
    ``gyro_rate`` is one reading for every sample, or one per sample (n_samples + 1 x 3);
    ``impact``: every sample in a detected impact."""
    fs = 2048.0
    time = np.arange(n_samples + 1) / fs
    gyro = np.array(gyro_rate, float) if np.ndim(gyro_rate) == 2 else np.tile(gyro_rate, (n_samples + 1, 1))
    zeros3 = np.zeros((n_samples + 1, 3))
    none = np.zeros(n_samples + 1, dtype=bool)
    model = body_model(sensor_fish(), Fluid())
    par = np.zeros(nav.PAR_SIZE)
    par[nav.PAR_TAU_D] = 0.2
    par[nav.PAR_TAU_V] = 0.5
    E = 1
    out = [np.zeros((E + 1, nav.NOM)), np.zeros((E + 1, nav.NOM)), np.zeros((E + 1, nav.NX, nav.NX)),
           np.zeros((E + 1, nav.NX, nav.NX)), np.zeros((E, nav.NX, nav.NX)), np.zeros((E + 1, nav.NX)),
           np.zeros((E + 1, nav.N_GROUPS)), np.zeros((E + 1, nav.N_GROUPS)),
           np.zeros((E + 1, nav.N_GROUPS), dtype=np.int8), np.zeros(E + 1), np.zeros((E + 1, 3))]
    done = nav.run_filter(time, zeros3, gyro, np.ones((n_samples + 1, 3), dtype=np.bool_), np.zeros(n_samples + 1), zeros3, none, none, none,
                          np.full(n_samples + 1, -1, dtype=np.int64), np.full(n_samples + 1, -1, dtype=np.int64),
                          np.tile([1.0, 0.0], (n_samples + 1, 1)), np.full(n_samples + 1, impact),
                          np.zeros(n_samples + 1), np.zeros(n_samples + 1), np.zeros((n_samples + 1, 3)),
                          np.zeros(n_samples + 1), 0,
                          n_samples, E, jacobian_samples, nom0, np.eye(nav.NX), model, field, par,
                          np.array([0.012, 0.0, 0.0]), np.array([0.045, 0.0, 0.0]), np.zeros(3),
                          np.zeros(0, dtype=np.int64), np.zeros((0, 3)), np.zeros(0), np.zeros(0), *out)
    assert done == E
    return out[1][1], out[4][0]


@pytest.mark.parametrize("impact", [False, True], ids=["free", "impact"])
def test_transition_matrix_matches_finite_differences_of_the_propagation(kaplan, impact):
    nom0 = nominal_state()
    gyro = np.array([0.4, -0.3, 0.8])
    steps = 16
    reference, Phi = run_open_loop(kaplan, nom0, gyro, steps, 4, impact)
    eps = np.full(nav.NX, 1e-5)
    eps[nav.X_TH:nav.X_TH + 3] = 1e-6
    eps[nav.X_BG:nav.X_BG + 3] = 1e-6
    eps[nav.X_SG:nav.X_SG + 3] = 1e-6
    eps[nav.X_BM:nav.X_BM + 3] = 1e-9
    numeric = np.zeros((nav.NX, nav.NX))
    for j in range(nav.NX):
        dx = np.zeros(nav.NX)
        dx[j] = eps[j]
        plus, _ = run_open_loop(kaplan, perturb(nom0, dx), gyro, steps, 4, impact)
        minus, _ = run_open_loop(kaplan, perturb(nom0, -dx), gyro, steps, 4, impact)
        numeric[:, j] = (difference(plus, reference) - difference(minus, reference)) / (2 * eps[j])
    # Phi is a second-order expansion over 4-sample blocks: agreement to O(dt^2) of the dynamics
    scale = np.maximum(1.0, np.abs(numeric))
    assert np.max(np.abs(Phi - numeric) / scale) < 2e-3
    # and the coupling blocks that carry the physics are really there
    assert np.abs(Phi[nav.X_V:nav.X_V + 3, nav.X_DV:nav.X_DV + 3]).max() > 1e-3
    assert np.abs(Phi[nav.X_TH:nav.X_TH + 3, nav.X_BG:nav.X_BG + 3]).max() > 1e-4
    # the flow error follows the disturbance except in contact
    assert (np.abs(Phi[nav.X_DV:nav.X_DV + 3, nav.X_D:nav.X_D + 3]).max() < 1e-12) == impact


def test_a_contact_force_moves_the_body_and_not_the_flow_error(kaplan):
    """Out of contact d is the unmodelled flow's acceleration, which the probe follows: the flow
    error integrates it as the velocity does, and the slip is left to the drag. In an impact it is
    the contact force on the body alone: the velocity integrates it, the flow error only decays."""
    nom0 = nominal_state()
    nom0[nav.N_D:nav.N_D + 3] = (400.0, -250.0, 150.0)  # m/s^2, a strike's contact force per unit mass
    steps, tau_d, tau_v = 16, 0.2, 0.5
    Q = rotation_matrix(nom0[nav.N_E:nav.N_E + 4])
    dt = steps / 2048.0
    # d decays over the steps (tau_d) and what the flow error took of it decays after (tau_v):
    # int_0^T d0 exp(-s / tau_d) exp(-(T - s) / tau_v) ds, in inertial axes (the body does not
    # turn: no rate beyond the small gyro bias)
    rate = 1.0 / tau_d - 1.0 / tau_v
    integral = Q.T @ nom0[nav.N_D:nav.N_D + 3] * np.exp(-dt / tau_v) * (1.0 - np.exp(-dt * rate)) / rate
    dV0 = nom0[nav.N_DV:nav.N_DV + 3]
    decayed = dV0 * np.exp(-dt / tau_v)
    gyro = np.zeros(3)
    free, _ = run_open_loop(kaplan, nom0, gyro, steps, 4, False)
    struck, _ = run_open_loop(kaplan, nom0, gyro, steps, 4, True)
    # to the kernel's per-sample steps (a few tenths of a percent over these 16)
    np.testing.assert_allclose(free[nav.N_DV:nav.N_DV + 3] - decayed, integral, rtol=5e-3)
    np.testing.assert_allclose(struck[nav.N_DV:nav.N_DV + 3], decayed, rtol=1e-12)
    # the velocity takes the same impulse either way: what differs is what it is relative to
    v_free = rotation_matrix(free[nav.N_E:nav.N_E + 4]).T @ free[nav.N_V:nav.N_V + 3]
    v_struck = rotation_matrix(struck[nav.N_E:nav.N_E + 4]).T @ struck[nav.N_V:nav.N_V + 3]
    v0 = Q.T @ nom0[nav.N_V:nav.N_V + 3]
    assert np.linalg.norm(v_struck - v0) > 0.5 * np.linalg.norm(integral)
    # the contact's slip, less what the drag relaxed of it over the 8 ms (~0.1 s relaxation)
    slip_change = (v_struck - struck[nav.N_DV:nav.N_DV + 3]) - (v_free - free[nav.N_DV:nav.N_DV + 3])
    assert 0.85 < np.linalg.norm(slip_change) / np.linalg.norm(integral) < 1.0
    assert slip_change @ integral / (np.linalg.norm(slip_change) * np.linalg.norm(integral)) > 0.999


def test_the_covariance_turns_with_the_nominal_through_a_noisy_spin(kaplan):
    """A spin filled from the magnetometer is read ~20 rad/s off per sample (saturation.py): the
    attitude block of the transition is the turn the nominal made over each block, not one
    sample's rate times the block (which, here, is 0.06 rad a block away from it)."""
    steps = 16
    gyro = np.zeros((steps + 1, 3))
    gyro[:, 0] = 500.0 + 30.0 * (-1.0) ** np.arange(steps + 1)
    gyro[:, 1:] = (3.0, -2.0)
    nom0 = nominal_state()
    reference, Phi = run_open_loop(kaplan, nom0, gyro, steps, 4)
    numeric = np.zeros((3, 3))
    for j in range(3):
        dx = np.zeros(nav.NX)
        dx[nav.X_TH + j] = 1e-6
        plus, _ = run_open_loop(kaplan, perturb(nom0, dx), gyro, steps, 4)
        minus, _ = run_open_loop(kaplan, perturb(nom0, -dx), gyro, steps, 4)
        numeric[:, j] = (difference(plus, reference) - difference(minus, reference))[nav.X_TH:nav.X_TH + 3] / 2e-6
    np.testing.assert_allclose(Phi[nav.X_TH:nav.X_TH + 3, nav.X_TH:nav.X_TH + 3], numeric, atol=2e-3)


def test_a_filled_axis_is_not_corrected_by_the_gyro_model():
    nom = nominal_state()
    reading = np.array([600.0, 0.4, -0.3])
    out = np.empty(3)
    nav.corrected_rate(reading, np.array([False, True, True]), nom, out)
    assert out[0] == 600.0
    np.testing.assert_allclose(out[1:], (reading[1:] - nom[nav.N_BG + 1:nav.N_BG + 3])
                               / (1.0 + nom[nav.N_SG + 1:nav.N_SG + 3]), rtol=1e-15)


def test_the_spinning_magnetometer_is_the_field_through_its_filter():
    """The transverse pair across the spin axis is the Earth's field turned and scaled by the
    filter's complex response, plus the hard iron; its Jacobian matches central differences."""
    nom = nominal_state(3)
    earth = np.array([19.8e-6, 0.0, 49.2e-6])
    gain = np.array([0.31, -0.62])
    for axis in range(3):
        b, c = (axis + 1) % 3, (axis + 2) % 3
        H = np.zeros((2, nav.NX))
        predicted = np.zeros(2)
        nav.spinning_magnetometer_model(nom, earth, axis, gain, H, predicted)
        m = (1.0 + nom[nav.N_SM:nav.N_SM + 3]) * (rotation_matrix(nom[nav.N_E:nav.N_E + 4]) @ earth)
        filtered = complex(*gain) * complex(m[b], m[c])
        np.testing.assert_allclose(predicted, [filtered.real + nom[nav.N_BM + b], filtered.imag + nom[nav.N_BM + c]],
                                   rtol=1e-12)

        def h(n):
            out = np.zeros(2)
            nav.spinning_magnetometer_model(n, earth, axis, gain, np.zeros((2, nav.NX)), out)
            return out

        numeric = np.zeros_like(H)
        for j in range(nav.NX):
            dx = np.zeros(nav.NX)
            dx[j] = 1e-6
            numeric[:, j] = (h(perturb(nom, dx)) - h(perturb(nom, -dx))) / 2e-6
        np.testing.assert_allclose(H, numeric, atol=1e-9 * np.abs(numeric).max(), rtol=1e-5)


def test_measurement_jacobians_match_central_differences(kaplan):
    model = body_model(sensor_fish(), Fluid())
    nom = nominal_state(2)
    omega = np.array([0.7, -0.4, 1.3])
    lever = np.array([0.012, 0.0, 0.0])
    state13, deriv, flow = np.empty(13), np.empty(13), np.empty(FLOW_SIZE)
    Jp, Ju, Jh = (np.zeros((3, 15)) for _ in range(3))
    assert nav.linearise_model(0.1, nom, omega, model, kaplan, lever, Jp, Ju, Jh, state13, deriv, flow) == 0
    H = np.zeros((3, nav.NX))
    nav.accel_jacobian(Jh, omega, nom, H)

    def h_accel(n):
        w = (omega * (1 + nom[nav.N_SG:nav.N_SG + 3]) + nom[nav.N_BG:nav.N_BG + 3] - n[nav.N_BG:nav.N_BG + 3]) \
            / (1 + n[nav.N_SG:nav.N_SG + 3])  # same gyro reading, different bias/scale estimate
        pdot, udot, out = np.empty(3), np.empty(3), np.empty(3)
        nav.model_rates(0.1, n, w, model, kaplan, state13, deriv, flow, pdot, udot)
        nav.specific_force(n, w, udot, lever, model.gravity, out)
        return out

    earth = np.array([19.8e-6, 0.0, 49.2e-6])
    Hm = np.zeros((3, nav.NX))
    nav.magnetometer_jacobian(nom, earth, Hm)

    def h_mag(n):
        return (1.0 + n[nav.N_SM:nav.N_SM + 3]) * (rotation_matrix(n[nav.N_E:nav.N_E + 4]) @ earth) + n[nav.N_BM:nav.N_BM + 3]

    par = np.zeros(nav.PAR_SIZE)
    par[nav.PAR_RHO_G] = 1000.0 * 9.80665
    par[nav.PAR_P_ATM] = 101325.0
    port = np.array([0.045, 0.0, 0.0])
    Hp = np.zeros((1, nav.NX))
    assert nav.pressure_jacobian(0.1, nom, model, kaplan, par, port, flow, True, Hp)

    def h_pressure(n):
        return np.array([nav.port_pressure_model(0.1, n, model, kaplan, par, port, flow, True)])

    for function, analytic, step in ((h_accel, H, 1e-6), (h_mag, Hm, 1e-6), (h_pressure, Hp, 1e-3)):
        numeric = np.zeros_like(analytic)
        for j in range(nav.NX):
            dx = np.zeros(nav.NX)
            dx[j] = step
            numeric[:, j] = (function(perturb(nom, dx)) - function(perturb(nom, -dx))) / (2 * step)
        scale = np.maximum(np.abs(numeric).max(), 1e-12)
        np.testing.assert_allclose(analytic, numeric, atol=2e-4 * scale, rtol=2e-3)


def test_transition_of_a_fast_spin_is_the_exact_exponential():
    """A struck probe turns ~2 rad per covariance step; the truncated series alone would blow up."""
    from scipy.linalg import expm

    omega = np.array([500.0, 3.0, -2.0])
    F = np.zeros((nav.NX, nav.NX))
    Jp = np.zeros((3, 15))
    Ju = np.zeros((3, 15))
    nav.system_matrix(Jp, Ju, omega, nominal_state(), 0.1, 0.5, F)
    dt = 8 / 2048.0
    Phi = nav.transition(F, dt, omega, np.eye(nav.NX))
    np.testing.assert_allclose(Phi, expm(F * dt), atol=1e-4)
    truncated = np.eye(nav.NX) + F * dt + 0.5 * (F * dt) @ (F * dt)
    assert np.abs(truncated - expm(F * dt)).max() > 0.5
    # slow rates take the single-step series unchanged
    slow = np.array([0.4, -0.3, 0.8])
    nav.system_matrix(Jp, Ju, slow, nominal_state(), 0.1, 0.5, F)
    np.testing.assert_array_equal(nav.transition(F, dt, slow, np.eye(nav.NX)),
                                  np.eye(nav.NX) + F * dt + 0.5 * (F * dt) @ (F * dt))


def _linearised(field, nom, omega, model):
    Jp, Ju, Jh = np.zeros((3, 15)), np.zeros((3, 15)), np.zeros((3, 15))
    status = nav.linearise_model(0.0, nom, omega, model, field, np.array([0.012, 0.0, 0.0]), Jp, Ju, Jh,
                                 np.empty(13), np.empty(13), np.empty(FLOW_SIZE))
    assert status == 0
    return Ju.copy(), Jh.copy()


def test_position_jacobian_is_not_differenced_across_a_cell_face():
    """The velocity gradient of a trilinear field jumps at a cell face; a 1e-4 m step across one
    read that jump as a derivative of ~1e4 /s^2 (it made the Kaplan reconstructions jump between
    two outcomes on a 0.01 deg change of the start attitude). Next to a face the position columns
    must equal those a little further inside the same cell."""
    from sensorfish.estimation.synthetic import gridded_analytic

    def velocity(X, Y, Z, t):
        return 3.0 + 0.8 * Y ** 2, 0.2 * X * Y, 0.0 * X

    spacing = 0.25
    field = gridded_analytic(velocity, [(-2.0, 2.0), (-2.0, 2.0), (-2.0, 2.0)], spacing).to_flow_field()
    model = body_model(sensor_fish(), Fluid())
    face = 0.5  # a grid plane in y
    columns = []
    for y in (face - 3e-5, face - 2e-3):
        nom = nominal_state()
        nom[nav.N_P:nav.N_P + 3] = (0.1, y, 0.3)
        nom[nav.N_DV:nav.N_DV + 3] = 0.0
        columns.append(_linearised(field, nom, np.array([0.4, -0.3, 0.8]), model))
    (Ju_face, Jh_face), (Ju_inside, Jh_inside) = columns
    scale = np.abs(Ju_inside[:, :3]).max()
    assert scale > 0.1  # the shear gives the model a real position dependence
    np.testing.assert_allclose(Ju_face[:, :3], Ju_inside[:, :3], atol=0.05 * scale)
    np.testing.assert_allclose(Jh_face[:, :3], Jh_inside[:, :3], atol=0.05 * np.abs(Jh_inside[:, :3]).max())


def test_pressure_jacobian_at_the_edge_of_the_field_stays_on_one_branch(kaplan):
    """Within one step of the field's edge the pressure is differenced on the base point's branch:
    the hydrostatic continuation outside starts from the offset of the last epoch inside, and its
    mismatch (here 800 Pa) over the 2 cm step is not a pressure gradient."""
    model = body_model(sensor_fish(), Fluid())
    par = np.zeros(nav.PAR_SIZE)
    par[nav.PAR_RHO_G] = 1000.0 * 9.80665
    par[nav.PAR_P_ATM] = 101325.0
    port = np.zeros(3)
    flow = np.empty(FLOW_SIZE)
    nom = nominal_state()
    nom[nav.N_E:nav.N_E + 4] = (0.0, 0.0, 0.0, 1.0)
    top = float(kaplan.z[-1])
    inside, edge = None, None
    for radius in np.linspace(0.3, 2.5, 23):
        nom[nav.N_P:nav.N_P + 3] = (radius, 0.0, top - 0.004)
        edge = nav.port_pressure_model(0.0, nom, model, kaplan, par, port, flow, True)
        if np.isfinite(edge):
            break
    assert np.isfinite(edge), "no fluid point found just inside the field's top"
    _, depth = nav.port_depth(nom, model, par, port)
    outside_offset = edge - par[nav.PAR_RHO_G] * depth + 800.0
    H = np.zeros((1, nav.NX))
    assert nav.pressure_jacobian(0.0, nom, model, kaplan, par, port, flow, True, H, outside_offset)
    # the field's own gradient, from two points inside
    below = nom.copy()
    below[nav.N_P + 2] -= 0.01
    inward = (edge - nav.port_pressure_model(0.0, below, model, kaplan, par, port, flow, True)) / 0.01
    # across the branches the central difference would be inward + 800 / 0.02 = inward + 4e4 Pa/m
    assert abs(H[0, nav.X_P + 2] - inward) < 0.05 * abs(inward) + 200.0


def test_the_magnetometer_delay_is_its_filter_below_the_corner():
    """The field a constant-rate body reads through the instrument's own 4th-order Butterworth
    (``scipy.signal.sosfilt``, as ``sensors.instrument`` applies it) is the field ``tau`` earlier,
    ``exp(tau [w x]) m``, with ``tau`` the analog Butterworth's DC group delay
    ``sum_k sin((2k - 1) pi / 2n) / w_c`` (4.16 ms at 100 Hz); without the turn it is 5 degrees
    behind at 23 rad/s."""
    from scipy import linalg, signal

    from sensorfish.estimation.saturation import group_delay_s

    rate_hz, bandwidth = 2048.0 * 4, 100.0
    tau = group_delay_s(bandwidth, 4, rate_hz)
    analog = sum(np.sin((2 * k - 1) * np.pi / 8) for k in range(1, 5)) / (2 * np.pi * bandwidth)
    assert abs(tau - analog) < 2e-3 * analog
    omega = np.array([3.0, 20.0, -10.0])
    D = np.empty((3, 3))
    nav.filter_delay_turn(omega, tau, D)
    cross = np.array([[0.0, -omega[2], omega[1]], [omega[2], 0.0, -omega[0]], [-omega[1], omega[0], 0.0]])
    np.testing.assert_allclose(D, linalg.expm(tau * cross), atol=1e-12)
    earth = np.array([2.0e-5, 0.3e-5, 4.5e-5])
    e = np.array([0.1, 0.2, 0.3, 0.9]) / np.linalg.norm([0.1, 0.2, 0.3, 0.9])
    field = np.empty((8192, 3))
    step = np.empty(4)
    for i in range(field.shape[0]):
        field[i] = rotation_matrix(e) @ earth
        rotate_body(e, omega / rate_hz, step)
        e = step.copy()
    sos = signal.butter(4, bandwidth, fs=rate_hz, output="sos")
    read = signal.sosfilt(sos, field, axis=0, zi=signal.sosfilt_zi(sos)[:, :, None] * field[0][None, None, :])[0][-1]

    def angle_deg(a, b):
        return np.degrees(np.arccos(np.clip(a @ b / np.linalg.norm(a) / np.linalg.norm(b), -1.0, 1.0)))

    assert angle_deg(field[-1], read) > 4.5
    assert angle_deg(D @ field[-1], read) < 0.01
    nom = nominal_state(2)
    model = np.empty(3)
    nav.delayed_magnetometer_model(rotation_matrix(nom[nav.N_E:nav.N_E + 4]), earth, nom, D, model)
    np.testing.assert_allclose(model, (1.0 + nom[nav.N_SM:nav.N_SM + 3]) * (D @ rotation_matrix(nom[nav.N_E:nav.N_E + 4]) @ earth)
                               + nom[nav.N_BM:nav.N_BM + 3], atol=1e-18)


def test_the_delayed_magnetometer_jacobian_matches_central_differences():
    earth = np.array([2.0e-5, 0.3e-5, 4.5e-5])
    D = np.empty((3, 3))
    nav.filter_delay_turn(np.array([30.0, -12.0, 8.0]), 4.16e-3, D)
    nom = nominal_state(3)
    H = np.zeros((3, nav.NX))
    nav.delayed_magnetometer_jacobian(nom, earth, D, H)

    def reading(dx):
        moved = perturb(nom, dx)
        out = np.empty(3)
        nav.delayed_magnetometer_model(rotation_matrix(moved[nav.N_E:nav.N_E + 4]), earth, moved, D, out)
        return out

    for j in list(range(nav.X_TH, nav.X_TH + 3)) + list(range(nav.X_BM, nav.X_BM + 3)) + list(range(nav.X_SM, nav.X_SM + 3)):
        dx = np.zeros(nav.NX)
        dx[j] = 1e-9 if nav.X_BM <= j < nav.X_BM + 3 else 1e-6
        numeric = (reading(dx) - reading(-dx)) / (2 * dx[j])
        np.testing.assert_allclose(H[:, j], numeric, atol=1e-6 * np.abs(H).max() + 1e-12)
