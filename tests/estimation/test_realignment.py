"""Re-alignment after an episode of lost attitude, and the solid constraint (estimation.reconstruction).

The window alignment is checked on a constructed motion whose attitude, rates, acceleration and
sensor readings are known exactly; the field_data strike passages check what it is for: before it
(round 3, benchmarks/RESULTS.md) their smoothed attitude was off by 73-134 degrees.
"""

from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from scipy import signal

from sensorfish.estimation import FilterSettings, accuracy, consistency
from sensorfish.estimation import navigation as nav
from sensorfish.estimation.attitude import rotate_body
from sensorfish.physics.rigid_body import skew
from sensorfish.estimation.saturation import spin_frequency
from sensorfish.estimation.reconstruction import (_Spin, _bridge_lost_attitude, _gyro_carried, _turn_sd_deg,
                                                  _turned, _window_alignment)
from sensorfish.fields.base import SOLID_SIZE, STATUS_OK
from sensorfish.fields.native import load_field
from sensorfish.fields.sampling import sample_solids
from sensorfish.physics.rotation import quaternion_from_matrix, rotation_matrix
from sensorfish.sensors.instrument import load_profile
from sensorfish.sensors.recording import FLAG_GYRO_SATURATED, read_recording

REPO = Path(__file__).resolve().parents[2]
EARTH = np.array([1.98e-5, 0.0, 4.92e-5])
GRAVITY = np.array([0.0, 0.0, 9.80665])
LEVER = np.array([0.012, -0.004, 0.003])


def rodrigues(axis, angle):
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    K = skew(axis)
    return np.eye(3) + np.sin(angle) * K + (1.0 - np.cos(angle)) * (K @ K)


def angle_deg(D):
    return np.degrees(np.arccos(np.clip((np.trace(D) - 1.0) / 2.0, -1.0, 1.0)))


def integrate_attitudes(omega, rate_hz):
    """Attitudes (n x 3 x 3, inertial -> body) from a fixed start turned by the body rates ``omega``."""
    e = quaternion_from_matrix(rodrigues([0.3, -0.5, 0.8], 1.1))
    attitudes = np.empty((omega.shape[0], 3, 3))
    e_next = np.empty(4)
    for i in range(omega.shape[0]):
        attitudes[i] = rotation_matrix(e)
        if i < omega.shape[0] - 1:
            rotate_body(e, np.ascontiguousarray(0.5 * (omega[i] + omega[i + 1]) / rate_hz), e_next)
            e = e_next.copy()
    return attitudes


def tumbling_motion(n=1024, rate_hz=2048.0, still=False, earth=EARTH):
    """Rates, attitudes, accelerometer and magnetometer samples of a body tumbling while it
    accelerates through the water (or, ``still``, does not; readings exact: no noise, no bias)."""
    t = np.arange(n + 1) / rate_hz
    omega = np.column_stack([8.0 + 3.0 * np.sin(9.0 * t), -4.0 * np.cos(5.0 * t), 2.5 + 0.0 * t])
    omega_dot = np.column_stack([27.0 * np.cos(9.0 * t), 20.0 * np.sin(5.0 * t), 0.0 * t])
    acceleration = np.column_stack([6.0 * np.sin(3.0 * t), -2.0 + 4.0 * t, 1.5 * np.cos(7.0 * t)])
    if still:
        acceleration[:] = 0.0
    attitudes = integrate_attitudes(omega, rate_hz)
    accel = np.empty((n + 1, 3))
    mag = np.empty((n + 1, 3))
    for i in range(n + 1):
        C = attitudes[i]
        accel[i] = (C @ (acceleration[i] - GRAVITY) + np.cross(omega[i], np.cross(omega[i], LEVER))
                    + np.cross(omega_dot[i], LEVER))
        mag[i] = C @ earth
    # the velocity change the samples integrate to (the window's mean is a sample mean)
    dv = acceleration[:n].sum(axis=0) / rate_hz
    return t, omega, attitudes, accel, mag, dv


def nominal_with(C):
    nom = np.zeros(nav.NOM)
    nom[nav.N_E:nav.N_E + 4] = quaternion_from_matrix(C)
    return nom


@pytest.mark.parametrize("wrong", [rodrigues(EARTH, np.radians(140.0)), rodrigues([1.0, 2.0, -0.5], 2.0)],
                         ids=["about the Earth's field", "general"])
def test_window_alignment_recovers_the_attitude_error(wrong):
    t, omega, attitudes, accel, mag, dv = tumbling_motion()
    n = t.shape[0] - 1
    valid = np.ones(n + 1, dtype=bool)
    # C_hat = C_true wrong: the correction D with C_true = C_hat D is wrong^T
    start = nominal_with(attitudes[0] @ wrong)
    v0 = np.array([1.0, -0.5, 4.0])
    found = _window_alignment(start, t, accel, mag, omega, valid, valid, 0, n, v0, v0 + dv, LEVER, GRAVITY, EARTH, 1.5)
    assert found is not None
    assert angle_deg(found["D"].T @ wrong.T) < 0.05
    # the magnetometer alone cannot see the turn about the field: the specific force found it
    if np.allclose(wrong @ EARTH, EARTH):
        assert angle_deg(wrong) > 100.0


def test_window_alignment_declines_a_force_along_the_field():
    # a field along gravity and a probe that does not accelerate: the turn about the field is
    # undefined (the specific force is along it) and no correction is claimed
    along = np.array([0.0, 0.0, 5.0e-5])
    t, omega, attitudes, accel, mag, dv = tumbling_motion(n=256, still=True, earth=along)
    n = t.shape[0] - 1
    valid = np.ones(n + 1, dtype=bool)
    start = nominal_with(attitudes[0] @ rodrigues(along, 1.0))
    assert _window_alignment(start, t, accel, mag, omega, valid, valid, 0, n, np.zeros(3), dv, LEVER, GRAVITY,
                             along, 1.5) is None


def test_a_fixed_inertial_turn_commutes_with_the_gyro():
    """The re-alignment measures the correction at kb and applies it at ka: valid because
    carrying C D by the gyro gives (C carried) D for any inertial rotation D."""
    t, omega, attitudes, _, _, _ = tumbling_motion(n=512)
    D = rodrigues([0.2, 0.9, -0.4], 1.7)
    _, plain = _gyro_carried(nominal_with(attitudes[0]), omega, t, 0, 512)
    _, turned = _gyro_carried(nominal_with(attitudes[0] @ D), omega, t, 0, 512)
    np.testing.assert_allclose(turned[-1], plain[-1] @ D, atol=1e-10)
    np.testing.assert_allclose(plain[-1], attitudes[-1], atol=1e-10)


def test_turned_state_keeps_the_velocity_and_resets_the_attitude_covariance():
    C = rodrigues([1.0, 0.0, 1.0], 0.7)
    nom = nominal_with(C)
    nom[nav.N_V:nav.N_V + 3] = [3.0, -1.0, 0.5]
    P = np.eye(nav.NX) * 0.3 + 0.01
    D = rodrigues(EARTH, 2.2)
    turned, P_turned = _turned(nom, P, D, 0.1)
    C_turned = rotation_matrix(np.ascontiguousarray(turned[nav.N_E:nav.N_E + 4]))
    np.testing.assert_allclose(C_turned, C @ D, atol=1e-12)
    np.testing.assert_allclose(C_turned @ EARTH, C @ EARTH, atol=1e-18)  # the magnetometer cannot tell
    np.testing.assert_allclose(C_turned.T @ turned[nav.N_V:nav.N_V + 3], C.T @ nom[nav.N_V:nav.N_V + 3],
                               atol=1e-12)
    th = slice(nav.X_TH, nav.X_TH + 3)
    np.testing.assert_allclose(P_turned[th, th], 0.01 * np.eye(3))
    assert not P_turned[th, nav.X_P:nav.X_P + 3].any()
    np.testing.assert_array_equal(P_turned[nav.X_P:nav.X_P + 3, nav.X_P:nav.X_P + 3], P[0:3, 0:3])
    assert np.all(np.linalg.eigvalsh(P_turned) > 0.0)


def test_the_attitude_through_a_spin_up_nothing_measured_is_bridged():
    """A strike spins the probe up past full scale for milliseconds: the clipped gyro turns the
    attitude by too little, and the epochs between the last one before and the re-aligned one
    after keep that error. Bridged, they are the gyro-carried attitude turned by the share of the
    unmeasured rotation already past: exact for an even excess about the long axis, up to the
    tumble's turning of that axis."""
    rate_hz, M, n = 2048.0, 16, 160
    t, omega, _, _, _, _ = tumbling_motion(n=n, rate_hz=rate_hz)
    unknown = np.zeros(n + 1, dtype=bool)
    unknown[40:80] = True  # 40 samples at 100 rad/s beyond full scale: 1.95 rad nothing measured
    true_rate = omega.copy()
    true_rate[unknown, 0] += 100.0
    truth = integrate_attitudes(true_rate, rate_hz)
    gyro = omega  # the clipped axis read its full scale: the excess is what nothing measured
    epochs = np.arange(0, n + 1, M)
    nominal = np.array([nominal_with(truth[i]) for i in epochs])
    _, carried = _gyro_carried(nominal[2], gyro, t, 2 * M, 5 * M)
    for k in (3, 4):
        nominal[k] = nominal_with(carried[(k - 2) * M])
        nominal[k, nav.N_V:nav.N_V + 3] = rotation_matrix(nominal[k, nav.N_E:nav.N_E + 4]) @ [1.0, 2.0, 3.0]
    before = nominal.copy()
    episodes = [(40 // M, -(-80 // M), 6, 9)]
    assert episodes[0][:2] == (2, 5)

    def error_deg(k):
        return angle_deg(rotation_matrix(np.ascontiguousarray(nominal[k, nav.N_E:nav.N_E + 4])) @ truth[epochs[k]].T)

    assert error_deg(3) > 20.0 and error_deg(4) > 60.0
    _bridge_lost_attitude(nominal, episodes, unknown, gyro, t, 0, M)
    assert max(error_deg(3), error_deg(4)) < 3.0  # measured 1.7 and 1.9
    for k in (3, 4):
        C = rotation_matrix(np.ascontiguousarray(nominal[k, nav.N_E:nav.N_E + 4]))
        np.testing.assert_allclose(C.T @ nominal[k, nav.N_V:nav.N_V + 3], [1.0, 2.0, 3.0], atol=1e-12)
    untouched = [k for k in range(len(epochs)) if k not in (3, 4)]
    np.testing.assert_array_equal(nominal[untouched], before[untouched])


def spinning_readings(spin=60.0, duration=1.0, accel_bias=(0.0, 0.6, -0.8), mag_bias=(0.0, 2e-6, -3e-6)):
    """A probe spinning about its long axis at ``spin`` rad/s (9.5 Hz) while accelerating, read
    through the device profile's anti-alias filters (at the oversampled rate, then decimated) with
    body-fixed biases across the axis. Returns time, rates, attitudes, accel, mag, velocity change."""
    profile = load_profile()
    rate, oversample = profile.sample_rate_hz, profile.oversample
    fine = rate * oversample
    n = int(duration * fine) + 1
    t = np.arange(n) / fine
    omega = np.column_stack([spin + 0.0 * t, 1.5 * np.cos(3.0 * t), -1.0 + 0.0 * t])
    acceleration = np.column_stack([0.5 * np.sin(2.0 * t), 0.2 + 0.0 * t, 0.3 + 0.0 * t])
    attitudes = integrate_attitudes(omega, fine)
    force = np.einsum("nij,nj->ni", attitudes, acceleration - GRAVITY)
    field = np.einsum("nij,j->ni", attitudes, EARTH)

    def device(values, bandwidth):
        sos = signal.butter(profile.filter_order, bandwidth, fs=fine, output="sos")
        zi = signal.sosfilt_zi(sos)[:, :, None] * values[0][None, None, :]
        return signal.sosfilt(sos, values, axis=0, zi=zi)[0][::oversample]

    accel = device(force, profile.accelerometer.bandwidth_hz) + np.asarray(accel_bias)
    mag = device(field, profile.magnetometer.bandwidth_hz) + np.asarray(mag_bias)
    dv = acceleration[:-oversample:oversample].sum(axis=0) / rate
    return t[::oversample], omega[::oversample], attitudes[::oversample], accel, mag, dv


def test_the_turn_is_measured_during_a_readable_spin():
    """During a spin a bias across the axis turns with the body and averages out of the carried
    means, where after the spin it turns the TRIAD (0.5 m/s^2 normal to the field: 8 degrees); the
    inertial vectors turn in body axes at the spin frequency and the filters lag them (the
    magnetometer's by 14 degrees at 9.5 Hz): divided by the filters' responses, the window finds
    the attitude error; read as recorded, it does not."""
    t, omega, attitudes, accel, mag, dv = spinning_readings()
    n = t.shape[0] - 1
    axis = np.zeros(n + 1, dtype=np.int64)
    valid = np.ones(n + 1, dtype=bool)
    # the spin frequency as the fill reads it from the magnetometer (saturation.fill_clipped_rates)
    spin_hz = spin_frequency(t, mag[:, 1] + 1j * mag[:, 2])
    spin = _Spin(SimpleNamespace(metadata={}, sample_rate_hz=2048.0), load_profile(), accel, mag, axis, spin_hz,
                 valid, valid)
    assert spin.readable[20:-20].all()
    # the field turns in body axes at the spin, give or take the transverse rates' share
    assert np.mean(spin.spin_hz[20:-20]) == pytest.approx(-60.0 / (2.0 * np.pi), rel=0.05)
    wrong = rodrigues([1.0, 2.0, -0.5], 0.6)
    window = (40, n - 40)
    start = nominal_with(attitudes[window[0]] @ wrong)
    v0 = np.array([1.0, -0.5, 4.0])
    zero = np.zeros(3)
    v_start = v0 + dv * window[0] / n
    v_end = v0 + dv * window[1] / n
    force, field = spin.unfiltered(start, t, omega, window[0], window[1], zero)

    def error_deg(accel_used, mag_used):
        found = _window_alignment(start, t, accel_used, mag_used, omega, valid, valid, window[0], window[1], v_start,
                                  v_end, zero, GRAVITY, EARTH, 0.5)
        return angle_deg(found["D"].T @ wrong.T)

    assert error_deg(force, field) < 1.0  # measured 0.16 (0.007 without the biases)
    assert error_deg(accel, mag) > 5.0  # measured 29

    # the same biases on a probe that does not spin: 6.6 degrees
    t, omega, attitudes, accel, mag, dv = spinning_readings(spin=0.0)
    start = nominal_with(attitudes[window[0]] @ wrong)
    assert error_deg(accel, mag) > 3.0


def test_the_predicted_turn_sigma_counts_the_velocity_and_the_bias_across_the_spin():
    """The window whose turn is better known is taken (during the spin or after it): the turn about
    the field is uncertain by the expected force's error (the end velocities' over the span) and
    the accelerometer bias's, each only in the direction normal to both the field and the force's
    normal part, over that normal part; a spin leaves only the bias along its axis."""
    posts = np.array([nominal_with(np.eye(3)), nominal_with(np.eye(3))])
    P = np.zeros((2, nav.NX, nav.NX))
    P[:, nav.X_V:nav.X_V + 3, nav.X_V:nav.X_V + 3] = 0.3**2 * np.eye(3)
    earth = np.array([0.0, 0.0, 5.0e-5])  # vertical: gravity has no part normal to it
    posts[1, nav.N_V:nav.N_V + 3] = [2.0, 0.0, 0.0]  # 4 m/s^2 along x over 0.5 s
    # across = z x x = y: the velocity's y error at both ends, over T, over the 4 m/s^2
    expected = np.degrees(np.sqrt(2.0) * 0.3 / 0.5 / 4.0)
    assert _turn_sd_deg(posts, P, 0.5, GRAVITY, earth, None) == pytest.approx(expected, rel=1e-12)
    P[0, nav.X_BA:nav.X_BA + 3, nav.X_BA:nav.X_BA + 3] = np.diag([0.01, 0.5**2, 0.01])
    with_bias = np.degrees(np.sqrt(2.0 * (0.3 / 0.5) ** 2 + 0.25) / 4.0)
    assert _turn_sd_deg(posts, P, 0.5, GRAVITY, earth, None) == pytest.approx(with_bias, rel=1e-12)
    # spinning about x, the y bias averages out
    assert _turn_sd_deg(posts, P, 0.5, GRAVITY, earth, 0) == pytest.approx(expected, rel=1e-12)


KAPLAN_STRIKES = ("kaplan_strike", "kaplan_scrape", "kaplan_wall_scrape", "kaplan_strikes_saturated")


@pytest.fixture
def strike_passage(field_data_passage):
    """``strike_passage(name, **settings)`` -> (reconstruction, truth) of a bundled deployment."""
    def reconstructed(name, **settings):
        run, truth = field_data_passage(name)
        return run(FilterSettings(**settings)), truth

    return reconstructed


@pytest.mark.parametrize("name", KAPLAN_STRIKES)
def test_strike_passages_keep_their_attitude(name, strike_passage):
    """Measured 1.6-4.1 degrees with 0.955-0.996 inside 2 sigma (benchmarks/RESULTS.md, round 30;
    1.6-4.9 on the recordings of round 24, 1.8-7.8 before them); without the re-alignment 73-134
    degrees (round 10).

    The fraction inside 2 sigma is a floor, not a target: over the strike passages of
    ``bench_reconstruct.py --strikes`` it ranges 0.4-1.0 and one passage is one draw."""
    rec, truth = strike_passage(name)
    assert any(d["applied"] for d in rec.diagnostics.realignments)
    s = rec.smoothed
    metrics = accuracy(s.time_s, s.position, s.quaternion, s.velocity_inertial(), truth)
    metrics.update(consistency(s.time_s, s.position, s.quaternion, s.velocity_body, s.covariance9, truth))
    assert metrics["attitude_rmse_deg"] < 10.0
    assert metrics["within_2sigma_all"] > 0.8


def _position_rmse(rec, truth):
    s = rec.smoothed
    return accuracy(s.time_s, s.position, s.quaternion, s.velocity_inertial(), truth)["position_rmse_m"]


@pytest.mark.parametrize("name,without,fraction", (("kaplan_strike", 0.4, 0.1), ("kaplan_strikes_saturated", 1.5, 0.1)))
def test_the_strike_impulse_from_the_contact_law_keeps_the_position(name, without, fraction, strike_passage):
    """The strike's unmeasured velocity change predicted by the tracker's contact law and chosen
    by the hypothesis test (reconstruction._StrikeImpulses) cuts the position error of the
    impulse left to the process noise: 0.029 / 0.107 m against 0.61 / 2.96 m (benchmarks/RESULTS.md,
    round 30; 0.035 / 0.118 against 0.62 / 3.0 on the recordings of round 24, 0.016 / 0.157
    against 8.5 / 3.0 before them). A single strike passage moves by several times with any model change (round 15),
    hence the margins. Under the per-sample model of the law's error: the episode model, the
    likelier on ``kaplan_strikes_saturated`` (round 20), applies none there."""
    rec, truth = strike_passage(name, strike_impulse_errors=("independent",))
    assert any(p["applied"] for p in rec.diagnostics.strike_impulses)
    plain, _ = strike_passage(name, strike_impulses=False)
    assert not plain.diagnostics.strike_impulses
    assert _position_rmse(plain, truth) > without
    assert _position_rmse(rec, truth) < fraction * _position_rmse(plain, truth)


@pytest.mark.parametrize("name,bound", (("kaplan_strike", 0.1), ("kaplan_strikes_saturated", 0.25)))
def test_the_strike_passage_keeps_its_position(name, bound, strike_passage):
    """Smoothed position RMSE through a strike with its predicted impulse, against the issue's
    0.25 m where the passage is single-draw sensitive: measured 0.029 and 0.107 m (benchmarks/RESULTS.md,
    round 30; 0.035 and 0.118 m on the recordings of round 24, 0.016 and 0.157 m before them, the saturated one 1.68 m before round
    22: a single strike passage moves by several times with any model change)."""
    rec, truth = strike_passage(name)
    assert _position_rmse(rec, truth) < bound


@pytest.mark.parametrize("name", ("kaplan_strike", "kaplan_strikes_saturated"))
def test_the_long_axis_is_held_through_the_spin(name, strike_passage):
    """While the gyro's long axis is clipped (1.7 s at up to 30 000 deg/s after the strike) the
    spin axis's accelerometer and magnetometer readings, which the spin does not turn, are
    compared with the model. The long axis's pointing error over the spin (from 0.2 s after
    it starts): measured 1.6 and 1.0 degrees on ``kaplan_strike`` and ``kaplan_strikes_saturated``
    (benchmarks/RESULTS.md, round 30; 2.4 and 1.7 on the recordings of round 24, 1.35 and 8.8 before them, the history of
    both in rounds 10-22); 4.6 and 4.7 without the spin-axis updates (and without the tumble read
    through the gyro's filter, saturation.py), on the recordings before round 24."""
    rec, truth = strike_passage(name)
    # one update an epoch through most of the spin's ~100 epochs, counted in its own one-degree group
    assert rec.diagnostics.accepted["accelerometer_spin_axis"] > 50
    recording = read_recording(REPO / "field_data" / name / "recording.h5")
    saturated = np.flatnonzero(recording.flags & FLAG_GYRO_SATURATED)
    s = rec.smoothed
    spinning = np.flatnonzero((s.time_s > recording.time_s[saturated[0]] + 0.2) & (s.time_s < recording.time_s[saturated[-1]]))
    index = np.minimum(np.searchsorted(truth.time_s, s.time_s[spinning]), truth.time_s.size - 1)
    errors = [np.degrees(np.arccos(np.clip(rotation_matrix(np.ascontiguousarray(truth.quaternion[i]))[0]
                                           @ rotation_matrix(np.ascontiguousarray(s.quaternion[k]))[0], -1.0, 1.0)))
              for k, i in zip(spinning, index)]
    assert len(errors) > 60
    assert np.sqrt(np.mean(np.square(errors))) < 3.5


def test_the_estimate_is_kept_out_of_the_solids(strike_passage):
    rec, _ = strike_passage("kaplan_wall_scrape")
    field = load_field(REPO / "cfd_fields" / "kaplan.h5").to_flow_field()
    # the strike impulses (reconstruction._StrikeImpulses) now keep this passage's estimate out of
    # the wall on their own (the constraint is not active with them since round 13): the
    # constraint is shown without them
    constrained, _ = strike_passage("kaplan_wall_scrape", strike_impulses=False)
    free, _ = strike_passage("kaplan_wall_scrape", solid_constraint_sd=0.0, strike_impulses=False)
    out = np.empty(SOLID_SIZE)

    def deepest(track):
        depth = 0.0
        for t, p in zip(track.time_s, track.position):
            if sample_solids(field, np.ascontiguousarray(p), t - 1.0, out) == STATUS_OK:
                depth = min(depth, out[0])
        return depth

    # the constraint is a pseudo-measurement with its own sigma, so the estimate may lie a few of
    # them inside: measured 5.6 cm at most (filtered, without the impulses; 46 epochs beyond 2 cm,
    # round 30), against 1.48 m unconstrained
    within = -3.0 * FilterSettings().solid_constraint_sd
    assert deepest(rec.filtered) > within
    assert constrained.diagnostics.accepted["solid_constraint"] > 0
    assert deepest(constrained.filtered) > within
    assert deepest(free.filtered) < -0.2  # the test can fail: unconstrained, the estimate goes into the wall
