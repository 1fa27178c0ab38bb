"""Body rates where the gyro clips, read from the spinning magnetometer (estimation.saturation)."""

import pytest
from pathlib import Path
import numpy as np
from scipy import signal

from sensorfish.estimation.attitude import rotate_body
from sensorfish.estimation.saturation import clipped_axes, deconvolved, fill_clipped_rates, lowpass_response, spin_centre
from sensorfish.physics.rotation import rotation_matrix
from sensorfish.sensors.recording import FLAG_GYRO_SATURATED

FS, OVERSAMPLE, ORDER = 2048.0, 4, 4
FULL_SCALE = np.radians(2000.0)
EARTH = np.array([2.0e-5, 0.3e-5, 4.5e-5])


def test_response_matches_the_filtered_rotating_vector():
    rate = FS * OVERSAMPLE
    sos = signal.butter(ORDER, 100.0, fs=rate, output="sos")
    t = np.arange(4096) / rate
    for f in (85.0, -85.0, 20.0):
        z = np.exp(2j * np.pi * f * t)
        out = signal.sosfilt(sos, z.real) + 1j * signal.sosfilt(sos, z.imag)
        steady = slice(3000, None)
        expected = lowpass_response(np.array([f]), 100.0, ORDER, rate)[0] * z[steady]
        np.testing.assert_allclose(out[steady], expected, atol=2e-4)


def _device(signal_fine, bandwidth):
    """The instrument's chain for one channel: Butterworth at the oversampled rate, then decimation."""
    sos = signal.butter(ORDER, bandwidth, fs=FS * OVERSAMPLE, output="sos")
    zi = signal.sosfilt_zi(sos)[:, :, None] * signal_fine[0][None, None, :]
    out, _ = signal.sosfilt(sos, signal_fine, axis=0, zi=zi)
    return out[::OVERSAMPLE]


def spin_case(spin=500.0, transverse=1.5, duration=0.6, start=0.1, stop=0.5, tumble=0.0, hard_iron=None, gain=None):
    """A probe spun about its long axis far past full scale by a strike, then stopped.

    ``tumble`` (rad/s) adds a transverse rate fixed in inertial axes during the spin, as
    Euler's equations give a slender body: in body axes it turns at ``-spin``. The
    magnetometer reads ``gain @ field + hard_iron`` (T, body axes) before its filter, as the
    instrument model's front end does.
    """
    n = int(duration * FS * OVERSAMPLE) + 1
    t = np.arange(n) / (FS * OVERSAMPLE)
    omega = np.zeros((n, 3))
    omega[:, 1] = transverse
    spinning = (t >= start) & (t < stop)
    omega[spinning, 0] = spin
    phase = -spin * (t[spinning] - start)
    omega[spinning, 1] += tumble * np.cos(phase)
    omega[spinning, 2] += tumble * np.sin(phase)
    e = np.array([0.1, -0.2, 0.3, 0.9])
    e /= np.linalg.norm(e)
    quats = np.empty((n, 4))
    field = np.empty((n, 3))
    nxt = np.empty(4)
    for i in range(n):
        quats[i] = e
        field[i] = rotation_matrix(e) @ EARTH
        if i + 1 < n:
            rotate_body(e, np.ascontiguousarray(omega[i] / (FS * OVERSAMPLE)), nxt)
            e = nxt.copy()
    gyro = np.clip(_device(omega, 256.0), -FULL_SCALE, FULL_SCALE)
    if gain is not None:
        field = field @ np.asarray(gain).T
    if hard_iron is not None:
        field = field + np.asarray(hard_iron)
    mag = _device(field, 100.0)
    return t[::OVERSAMPLE], gyro, mag, quats[::OVERSAMPLE]


def _attitude_errors_deg(time_s, rates, quats):
    """The attitude integrated from the truth's first by ``rates``, against the truth, at every sample."""
    e = quats[0].copy()
    nxt = np.empty(4)
    errors = np.empty(time_s.shape[0])
    for i in range(time_s.shape[0]):
        R = rotation_matrix(e) @ rotation_matrix(np.ascontiguousarray(quats[i])).T
        errors[i] = np.degrees(np.arccos(np.clip((np.trace(R) - 1.0) / 2.0, -1.0, 1.0)))
        if i + 1 < time_s.shape[0]:
            rotate_body(e, np.ascontiguousarray(0.5 * (rates[i] + rates[i + 1]) * (time_s[i + 1] - time_s[i])), nxt)
            e = nxt.copy()
    return errors


def _final_attitude_error_deg(time_s, rates, quats):
    return _attitude_errors_deg(time_s, rates, quats)[-1]


def test_spin_past_full_scale_is_recovered_from_the_magnetometer():
    time_s, gyro, mag, quats = spin_case()
    clipped = clipped_axes(gyro, FULL_SCALE)
    assert clipped[:, 0].sum() > 700 and not clipped[:, 1:].any()
    rates, filled = fill_clipped_rates(time_s, gyro, clipped, mag, 100.0, ORDER, FS * OVERSAMPLE)
    assert filled[clipped[:, 0], 0].all() and not filled[:, 1:].any()
    # 0.4 s at 500 rad/s is 200 rad of roll; the clipped gyro loses nearly all of it
    assert _final_attitude_error_deg(time_s, gyro, quats) > 30.0
    assert _final_attitude_error_deg(time_s, rates, quats) < 2.0
    spinning = filled[:, 0] & (time_s > 0.15) & (time_s < 0.45)
    assert abs(np.mean(rates[spinning, 0]) - 500.0) < 1.0


def test_the_deconvolved_pair_of_a_steady_spin_is_the_division_by_the_response():
    t = np.arange(2048) / FS
    for f in (85.0, -160.0):
        z = 3.0 * np.exp(2j * np.pi * f * t)
        fine = np.arange(2048 * OVERSAMPLE) / (FS * OVERSAMPLE)
        zf = 3.0 * np.exp(2j * np.pi * f * fine)
        measured = _device(np.column_stack([zf.real, zf.imag]), 100.0)
        found = deconvolved(measured[:, 0] + 1j * measured[:, 1], FS, 100.0, ORDER, FS * OVERSAMPLE)
        inside = slice(200, -200)  # the filter's start-up and the transform's ends
        np.testing.assert_allclose(found[inside], z[inside], atol=0.02 * 3.0)


@pytest.mark.parametrize("hard_iron", (None, [2e-6, -2.5e-6, 1e-6]))
def test_a_strike_spin_up_is_read_through_the_magnetometer_filter(hard_iron):
    """A blade spins the probe to 1000 rad/s (159 Hz) at once: the 100 Hz filter passes a sixth of
    the turning field and, for ~10 ms, a mixture of the spin before and after. Deconvolved, the
    roll is right from a millisecond on (measured 0.04-0.6 deg at 1-100 ms, 13 deg at most on the
    two samples of each step); the division by the response at one frequency had read the spin-up
    tens of degrees late, and the fill had refused a pair filtered below a fifth of the field."""
    time_s, gyro, mag, quats = spin_case(spin=1000.0, duration=0.3, start=0.1, stop=0.25, hard_iron=hard_iron)
    clipped = clipped_axes(gyro, FULL_SCALE)
    rates, filled = fill_clipped_rates(time_s, gyro, clipped, mag, 100.0, ORDER, FS * OVERSAMPLE)
    assert filled[clipped[:, 0], 0].all()
    errors = _attitude_errors_deg(time_s, rates, quats)
    after = [errors[np.searchsorted(time_s, 0.1 + ms / 1000.0)] for ms in (2, 4, 8, 30, 100)]
    assert max(after) < 1.5
    assert errors[-1] < 1.0


def test_a_spin_whose_clip_is_broken_by_the_impulse_is_read_whole():
    """A strike's impulse can drop the spin axis off full scale for a few samples just after
    the spin starts (kaplan_strike releases 41 and 43: 1.7 s of spin at up to 280 rad/s). The
    short run's widening reached into the long one, which was then left unread as if already
    filled; clips closer than the widening are one run."""
    time_s, gyro, mag, quats = spin_case()
    def n_runs(clipped):
        return len(np.flatnonzero(np.diff(clipped[:, 0].astype(int)) == 1))
    unbroken = n_runs(clipped_axes(gyro, FULL_SCALE))
    gap = np.flatnonzero(time_s > 0.11)[:4]
    gyro[gap, 0] = 0.9 * FULL_SCALE
    clipped = clipped_axes(gyro, FULL_SCALE)
    assert n_runs(clipped) == unbroken + 1
    rates, filled = fill_clipped_rates(time_s, gyro, clipped, mag, 100.0, ORDER, FS * OVERSAMPLE)
    assert filled[clipped[:, 0], 0].all() and filled[gap, 0].all()
    assert _final_attitude_error_deg(time_s, rates, quats) < 2.0


# the default device's residual hard iron (seed 3) and a gain with scale and misalignment errors of its class
HARD_IRON = np.array([1.82e-6, -1.73e-6, 2.62e-6])
GAIN = np.array([[1.02, 0.010, -0.006], [-0.008, 0.99, 0.007], [0.005, -0.009, 1.015]])


def test_the_hard_iron_across_the_spin_axis_is_the_centre_of_the_readings():
    """Spun about x, the readings lie on the sphere |m - b| = |B| whatever the tumble does to the
    axis: its centre is the hard iron across the axis (to 0.1 uT here, against 3.1 uT), where the
    mean of the transverse pair is off by the tumble's share of the field."""
    time_s, gyro, mag, _ = spin_case(spin=150.0, tumble=6.0, hard_iron=HARD_IRON, gain=GAIN)
    spinning = (time_s > 0.12) & (time_s < 0.48)
    centre = spin_centre(mag[spinning], 0)
    assert abs(centre - complex(HARD_IRON[1], HARD_IRON[2])) < 0.1e-6
    pair_mean = np.mean(mag[spinning, 1] + 1j * mag[spinning, 2])
    assert abs(pair_mean - complex(HARD_IRON[1], HARD_IRON[2])) > 0.5e-6  # measured 1.0 uT (0.03 uT the centre)
    # an arc is no circle: under two turns there is no centre to read
    assert spin_centre(mag[spinning][:80], 0) == 0


def test_the_roll_is_read_about_the_hard_iron():
    """About the origin, the transverse pair's angle wobbles once a turn by |b| / |B_perp| (3.1 uT
    against 45 uT here: +-4 deg of roll, +-10 rad/s at 150 rad/s); about the hard iron it does not."""
    time_s, gyro, mag, quats = spin_case(spin=150.0, hard_iron=HARD_IRON)
    spinning = (time_s > 0.12) & (time_s < 0.48)
    z = mag[spinning, 1] + 1j * mag[spinning, 2]
    wobble = np.unwrap(np.angle(z)) - np.unwrap(np.angle(z - complex(HARD_IRON[1], HARD_IRON[2])))
    assert np.degrees(np.ptp(wobble)) > 7.0
    clipped = clipped_axes(gyro, FULL_SCALE)
    rates, filled = fill_clipped_rates(time_s, gyro, clipped, mag, 100.0, ORDER, FS * OVERSAMPLE)
    assert filled[clipped[:, 0], 0].all()
    # measured 0.24 deg, 7.1 deg with the angle read about the origin
    assert np.max(_attitude_errors_deg(time_s, rates, quats)[spinning]) < 0.7


def test_the_tumble_is_read_through_the_gyro_filter():
    """In body axes the tumble of a spinning probe turns at the spin rate, and the gyro's own
    anti-alias filter (256 Hz) turns it by ~45 degrees at 80 Hz: integrated as recorded, the
    long axis tumbles about the wrong axis. Divided by the filter's response it does not."""
    time_s, gyro, mag, quats = spin_case(tumble=2.0)
    clipped = clipped_axes(gyro, FULL_SCALE)
    as_recorded, _ = fill_clipped_rates(time_s, gyro, clipped, mag, 100.0, ORDER, FS * OVERSAMPLE)
    corrected, filled = fill_clipped_rates(time_s, gyro, clipped, mag, 100.0, ORDER, FS * OVERSAMPLE,
                                           gyro_bandwidth_hz=256.0)
    # 0.4 s of a 2 rad/s tumble is 46 degrees of it (measured: 37 degrees off, and 2.3)
    assert _final_attitude_error_deg(time_s, as_recorded, quats) > 20.0
    assert _final_attitude_error_deg(time_s, corrected, quats) < 3.0
    outside = ~filled[:, 0]
    np.testing.assert_array_equal(corrected[outside], as_recorded[outside])


def test_a_field_along_the_spin_axis_is_not_used():
    time_s, gyro, mag, _ = spin_case()
    along = np.tile(np.array([4.0e-5, 1e-7, 0.0]), (time_s.shape[0], 1))
    rates, filled = fill_clipped_rates(time_s, gyro, clipped_axes(gyro, FULL_SCALE), along, 100.0, ORDER,
                                       FS * OVERSAMPLE)
    assert not filled.any()
    np.testing.assert_array_equal(rates, gyro)


def test_a_short_clip_of_a_second_axis_inside_the_spin_is_not_filled():
    """A strike's impulse clips the short axes for milliseconds inside the long axis's spin:
    only the spin axis is read from the magnetometer; the other clip stays unknown (its rate
    beyond full scale was measured by nothing), which the filter's rate variance must see."""
    time_s, gyro, mag, _ = spin_case()
    inside = np.flatnonzero(time_s > 0.3)[:8]
    gyro[inside, 1] = FULL_SCALE
    clipped = clipped_axes(gyro, FULL_SCALE)
    rates, filled = fill_clipped_rates(time_s, gyro, clipped, mag, 100.0, ORDER, FS * OVERSAMPLE)
    assert filled[inside, 0].all()
    assert not filled[:, 1].any()
    assert (clipped & ~filled)[inside, 1].all()


def test_a_still_hold_before_release_gives_the_gyro_bias():
    """The gyro of a probe held still reads its bias; the mean of 0.5 s is good to N / sqrt(2 T)."""
    from sensorfish.estimation.reconstruction import FilterSettings, _still_gyro_bias

    rate = 2048.0
    time_s = np.arange(int(1.5 * rate)) / rate
    density = 5.2e-4  # rad/s/sqrt(Hz), the profile's 0.03 deg/s/sqrt(Hz)
    bias = np.array([0.0138, -0.0014, 0.0143])
    rng = np.random.default_rng(4)
    gyro = bias + rng.normal(0.0, density * np.sqrt(rate / 2.0), (time_s.size, 3))
    flags = np.zeros(time_s.size, dtype=np.int64)
    s0 = int(1.0 * rate)
    gyro[s0:] += np.array([3.0, -1.0, 8.0])  # the passage
    settings = FilterSettings()
    still = _still_gyro_bias(time_s, gyro, flags, s0, settings, density, rate)
    assert still is not None
    span = still["t_end"] - still["t_start"]
    assert still["sigma_rad_s"] == pytest.approx(density / np.sqrt(2.0 * span))
    assert np.all(np.abs(np.array(still["bias_rad_s"]) - bias) < 4.0 * still["sigma_rad_s"])
    assert still["t_end"] < time_s[s0] - 0.019  # the release transient is left out
    # a hold that turns is not still; nor is one with a clipped sample, nor a disabled search
    turning = gyro.copy()
    turning[s0 - 300:s0, 2] += 0.2
    assert _still_gyro_bias(time_s, turning, flags, s0, settings, density, rate) is None
    clipped = flags.copy()
    clipped[s0 - 400] = FLAG_GYRO_SATURATED
    assert _still_gyro_bias(time_s, gyro, clipped, s0, settings, density, rate) is None
    from dataclasses import replace
    assert _still_gyro_bias(time_s, gyro, flags, s0, replace(settings, still_period_s=0.0), density, rate) is None


def test_the_spinning_hold_of_the_shear_deployment_is_not_taken_for_still():
    from sensorfish.estimation.reconstruction import FilterSettings, _still_gyro_bias
    from sensorfish.sensors.recording import read_recording

    repo = Path(__file__).resolve().parents[2]
    found = {}
    for name in ("kaplan_clean", "strong_shear"):
        rec = read_recording(repo / "field_data" / name / "recording.h5")
        s0 = int(np.searchsorted(rec.time_s, 1.0 - 1e-9))
        found[name] = _still_gyro_bias(rec.time_s, rec.gyro, np.asarray(rec.flags).astype(np.int64), s0,
                                       FilterSettings(), 5.2e-4, rec.sample_rate_hz)
    assert found["kaplan_clean"] is not None and found["kaplan_clean"]["samples"] > 900
    assert found["strong_shear"] is None  # its truth turns at 605 deg/s in the hold
