"""Body rates where the gyroscope is clipped, from the spin of a reference vector.

A probe struck by a blade can spin about its long axis far beyond the gyro's full scale
(the field_data strikes reach ~30 000 deg/s against +-2000 deg/s, for more than a second).
The clipped axis then says nothing about the rate, and no model of the contact impulse
does either. A vector fixed in inertial space, the Earth's magnetic field, still turns in
body axes with the body: ``db/dt = -w x b``. For the clipped axis ``a`` and the other
two ``(b, c)`` in cyclic order, with ``theta = atan2(b_c, b_b)`` the angle of the field's
projection on the plane normal to ``a`` and ``rho^2 = b_b^2 + b_c^2``,

    w_a = -d(theta)/dt + b_a (w_b b_b + w_c b_c) / rho^2

(rigid-body kinematics; the second term takes the rotation about the unclipped axes out
of ``theta``). The magnetometer adds the housing's hard iron, fixed in body axes: the angle is
read about it (:func:`spin_centre`, fitted over the spin itself), not about the origin, about
which it wobbles once a turn by up to ``|bias| / |projection|``. The magnetometer's
anti-alias filter, a Butterworth low-pass of the device profile's order at the channel's
bandwidth run at the oversampled rate (:mod:`sensorfish.sensors.instrument`), turns a spinning
field ``z = b_b + i b_c`` rotating at the signed frequency ``f`` into ``H(f) z``: at 85 Hz
against a 100 Hz corner the projection lags by more than 150 degrees, and at 160 Hz a sixth
of it passes. The pair is deconvolved by ``H`` (:func:`deconvolved`) before its angle is read,
so that integrating ``w_a`` gives the attitude rather than a lagged one, through a strike's
spin-up too. Integrated, ``-d(theta)/dt`` telescopes: the roll error at any time is the angle
error of the field at that time, not a random walk of the per-sample noise; the angle where
the fill starts (after a spin-up nothing measured) it does not give, which the filter's
comparison of the transverse pair supplies (``navigation.spinning_magnetometer_model``).

The gyro's unclipped axes need the same correction. Euler's equations for an axisymmetric
body turn its transverse rate in body axes at ``w_a (I_a - I_t) / I_t``; for a slender probe
(``I_a ~ 0.1 I_t`` dry, less with the transverse added inertia) that is within 5-10 % of
``-w_a``: the tumble rate is nearly fixed in inertial axes and, in body axes, spins with the
field. The gyro's own anti-alias filter (256 Hz for the Sensor Fish) delays it by ~1.6 ms,
which at a 50 Hz spin turns the tumble axis by ~30 degrees (measured on ``kaplan_strike``:
the recorded transverse rate is turned 30 degrees from the truth's) and the integrated long axis
points the wrong way. Deconvolving the transverse pair by the gyro filter's ``H`` takes that out
(to 3 degrees on the same samples).
"""

from __future__ import annotations

import numpy as np
from scipy import fft, ndimage, signal

_CYCLIC = ((0, 1, 2), (1, 2, 0), (2, 0, 1))


def clipped_axes(gyro, full_scale, tolerance=1e-6):
    """Boolean mask (n x 3) of gyro samples at the full-scale limit (rad/s)."""
    return np.abs(np.asarray(gyro, float)) >= full_scale * (1.0 - tolerance)


def lowpass_response(frequency_hz, bandwidth_hz, order, filter_rate_hz):
    """Complex response ``H(f)`` of the instrument's Butterworth anti-alias filter at signed ``f``.

    ``bandwidth_hz <= 0`` (no filter) gives 1. The phase is continuous in frequency (it
    passes -180 degrees below the corner for order 4), so it is tabulated from 0 and
    unwrapped before interpolation; ``H(-f) = conj(H(f))`` for a real filter.
    """
    f = np.asarray(frequency_hz, float)
    if bandwidth_hz <= 0:
        return np.ones(f.shape, complex)
    sos = signal.butter(order, bandwidth_hz, fs=filter_rate_hz, output="sos")
    grid = np.linspace(0.0, 0.5 * filter_rate_hz, 8193)
    _, h = signal.sosfreqz(sos, worN=grid, fs=filter_rate_hz)
    gain = np.interp(np.abs(f), grid, np.abs(h))
    phase = np.interp(np.abs(f), grid, np.unwrap(np.angle(h)))
    return gain * np.exp(1j * np.sign(f) * phase)


def group_delay_s(bandwidth_hz, order, filter_rate_hz):
    """The anti-alias filter's delay (s) well below its corner, where :func:`lowpass_response`
    is a pure delay: minus its phase's slope at 0.1 % of the corner (0 without a filter). For the
    Sensor Fish's 4th-order filters: 4.16 ms at the magnetometer's 100 Hz, 1.62 ms at the gyro's
    256 Hz; within 1 % of that to a fifth of the corner."""
    if bandwidth_hz <= 0:
        return 0.0
    frequency = 1e-3 * bandwidth_hz
    return float(-np.angle(lowpass_response(frequency, bandwidth_hz, order, filter_rate_hz)) / (2.0 * np.pi * frequency))


def deconvolved(pair, sample_rate_hz, bandwidth_hz, order, filter_rate_hz, floor=0.01, pad=64):
    """The complex transverse pair ``pair`` (device samples) before the anti-alias filter: a
    regularised inverse in the frequency domain, ``Y conj(H) / (|H|^2 + floor^2)`` with ``H`` the
    filter's response (:func:`lowpass_response`) at each signed frequency of the device grid.

    For a steady spin this is the division by ``H`` at the spin frequency. Through a strike's
    spin-up (the rate jumps by hundreds of rad/s within ~2 ms) no single frequency describes the
    filter's output: it lags by the filter's memory (~4 ms at a 100 Hz corner) and the per-sample
    division reads a smeared, late spin, tens of degrees off by its end. ``floor`` bounds the
    inverse's gain at ``1 / (2 floor)`` where the filter passes almost nothing (above ~3x the
    corner for order 4, where the recording holds only noise); the ends are padded by
    reflection over ``pad`` samples so the transform's wrap-around stays outside the pair.
    """
    pair = np.asarray(pair, complex)
    if bandwidth_hz <= 0:
        return pair.copy()
    pad = min(pad, pair.shape[0] - 1)
    extended = np.pad(pair, pad, mode="reflect")
    size = fft.next_fast_len(extended.shape[0])
    response = lowpass_response(np.fft.fftfreq(size, 1.0 / sample_rate_hz), bandwidth_hz, order, filter_rate_hz)
    spectrum = np.fft.fft(extended, size) * np.conj(response) / (np.abs(response) ** 2 + floor**2)
    return np.fft.ifft(spectrum)[pad:pad + pair.shape[0]]


def spin_frequency(time_s, pair, smoothing=17):
    """Signed frequency (Hz) at which the transverse pair ``pair`` (complex, ``b_b + i b_c``) of an
    inertially fixed vector turns in body axes: the Savitzky-Golay derivative of its unwrapped
    angle over ``smoothing`` samples."""
    dt = np.median(np.diff(time_s))
    return signal.savgol_filter(np.unwrap(np.angle(pair)), smoothing, 2, deriv=1, delta=dt) / (2.0 * np.pi)


def passes_whole(spin_hz, bandwidth_hz):
    """Where a sensor's anti-alias filter passes a field turning at ``spin_hz`` nearly whole (the
    re-alignment's windows, which divide by the response at one frequency):
    slower than half its corner (a four-pole Butterworth's gain within 0.3 %; ``bandwidth_hz <= 0``,
    no filter: everywhere). At 160 Hz against a 100 Hz corner it passes a fifth of it."""
    spin_hz = np.asarray(spin_hz, float)
    if bandwidth_hz <= 0:
        return np.ones(spin_hz.shape, dtype=bool)
    return np.abs(spin_hz) < 0.5 * bandwidth_hz


def spin_centre(field, axis, min_turns=2.0):
    """The hard iron across ``axis`` (complex, ``b_b + i b_c``) of a magnetometer spun about it.

    A magnetometer reads the Earth's field plus the housing's hard iron, fixed in body axes:
    spinning, the transverse pair turns about that bias, not about the origin, and the angle read
    about the origin wobbles once per turn by up to ``|bias| / |projection|`` (3.1 uT against
    45-50 uT: +-4 deg of roll, +-9 rad/s at 150 rad/s). Whatever the spin axis does meanwhile
    (coning, the tumble that moves it), ``|m - b| = |B|``: the bias is the centre of the sphere
    the readings ``field`` (n x 3) lie on, a linear least-squares fit (Kasa's, radius free so that
    a scale error does not pull it). The axial part is undetermined where the readings keep one
    axial value (the plain spin: a circle), which the minimum-norm solution leaves out of the
    transverse pair. Fewer than ``min_turns`` turns of the pair about the centre give 0: an arc
    does not fix a centre. Measured on the 90 synthetic strike passages of the benchmark's two
    sets (76 spins read): 0.08 uT rms and 0.4 uT at most from the instrument model's hard iron,
    fitted to the raw readings slower than half the filter's corner (round 11); the fill now fits
    the deconvolved readings of the whole run (:func:`fill_clipped_rates`), 0.18 uT rms and 0.9
    at most from that fit (round 13), so that a spin that stays fast has a centre too.
    """
    field = np.asarray(field, float)
    b, c = (axis + 1) % 3, (axis + 2) % 3
    if field.shape[0] < 8 or not np.all(np.isfinite(field)):
        return 0.0 + 0.0j
    scale = float(np.max(np.abs(field))) or 1.0
    unit = field / scale  # conditioning: tesla squared is ~1e-9
    design = np.column_stack([2.0 * unit, np.ones(unit.shape[0])])
    solution, *_ = np.linalg.lstsq(design, np.sum(unit * unit, axis=1), rcond=1e-6)
    centre = complex(solution[b], solution[c]) * scale
    pair = field[:, b] + 1j * field[:, c] - centre
    if np.sum(np.abs(np.diff(np.unwrap(np.angle(pair))))) < 2.0 * np.pi * min_turns:
        return 0.0 + 0.0j
    return centre


def runs(mask):
    """(start, stop) index pairs of the runs of True in a boolean sequence."""
    edges = np.flatnonzero(np.diff(np.r_[0, np.asarray(mask).astype(np.int8), 0]))
    return list(zip(edges[::2], edges[1::2]))


def fill_clipped_rates(time_s, gyro, clipped, reference, bandwidth_hz, order, filter_rate_hz,
                       margin=64, pad=32, smoothing=17, min_projection=0.2, gyro_bandwidth_hz=0.0, spin_hz_out=None):
    """Gyro samples with each clipped axis replaced by the rate the reference vector turns at.

    ``reference`` (n x 3, body axes) is an inertially fixed vector as the device measured
    it (the magnetometer); ``bandwidth_hz``, ``order`` and ``filter_rate_hz`` describe its
    anti-alias filter, ``gyro_bandwidth_hz`` the gyro's (same order and rate; 0: no
    correction of the unclipped axes, module docstring). ``clipped`` is the (n x 3) mask of
    :func:`clipped_axes`. Where ``spin_hz_out`` (n) is given, it receives the spin frequency at
    the samples filled: the deconvolved angle's Savitzky-Golay derivative over ``smoothing``
    samples (:func:`spin_frequency`), for the filter's model of the magnetometer's pair. Each run is
    widened by ``pad`` samples on either side (the gyro's filter transient; runs that then overlap
    are one) and read from ``margin`` samples either side. A run whose projection on the plane
    normal to the clipped axis, deconvolved (:func:`deconvolved`, about the hard iron), is below
    ``min_projection`` of the field's magnitude (the field nearly along the spin axis: no angle
    to read) or has non-finite samples is left clipped.
    Returns ``(rates, filled)``: the rates (n x 3) and the (n x 3) mask of the axes replaced.
    """
    time_s = np.asarray(time_s, float)
    rates = np.array(gyro, dtype=float, copy=True)
    reference = np.asarray(reference, float)
    filled = np.zeros(rates.shape, dtype=bool)
    n = time_s.shape[0]
    # the axis clipped longest first: while it spins, the field also turns about the other
    # axes' planes, so their short clips (the impulse itself) cannot be read from it
    for a in np.argsort(-clipped.sum(axis=0), kind="stable"):
        a, b, c = _CYCLIC[a]
        # the gyro's own anti-alias filter lags the jump into and out of the clip: the unclipped
        # samples next to it under-read the rate, so they are replaced too; clips closer than
        # that are one run (a strike's impulse drops the spin axis off full scale for a few
        # samples, and the spin's run must not be left unread because the impulse's widened
        # run reached into it)
        widened = ndimage.binary_dilation(clipped[:, a], np.ones(2 * pad + 1, dtype=bool)) if pad else clipped[:, a]
        for start, stop in runs(widened):
            if filled[start:stop].any():
                continue
            lo, hi = max(0, start - margin), min(n, stop + margin)
            window = reference[lo:hi]
            if hi - lo < smoothing + 2 or not np.all(np.isfinite(window)):
                continue
            # the pair as it was before the magnetometer's filter (deconvolved: the filter attenuates a
            # 150 Hz spin to a sixth and lags it by its memory); the hard iron across the axis does
            # not turn, and the filter passes it whole, so the angle is read about the centre of the
            # deconvolved readings (spin_centre)
            t = time_s[lo:hi]
            sample_rate = 1.0 / np.median(np.diff(t))
            unfiltered = window.copy()
            z = deconvolved(window[:, b] + 1j * window[:, c], sample_rate, bandwidth_hz, order, filter_rate_hz)
            unfiltered[:, b], unfiltered[:, c] = z.real, z.imag
            inside = slice(start - lo, stop - lo)
            z_true = z - spin_centre(unfiltered[inside], a)
            magnitude = np.sqrt(window[:, a] ** 2 + np.abs(z_true) ** 2)
            if np.median(np.abs(z_true[inside]) / magnitude[inside]) < min_projection:
                continue
            spin_hz = spin_frequency(t, z_true, smoothing)
            theta = np.unwrap(np.angle(z_true))
            rho2 = np.abs(z_true) ** 2
            w = rates[lo:hi]
            if gyro_bandwidth_hz > 0.0:
                tumble = deconvolved(w[:, b] + 1j * w[:, c], sample_rate, gyro_bandwidth_hz, order,
                                     filter_rate_hz)[inside]
                w[inside, b] = tumble.real
                w[inside, c] = tumble.imag
            coupling = window[:, a] * (w[:, b] * z_true.real + w[:, c] * z_true.imag) / rho2
            w_a = -np.gradient(theta, t) + coupling
            rates[start:stop, a] = w_a[start - lo:stop - lo]
            filled[start:stop, a] = True
            if spin_hz_out is not None:
                spin_hz_out[start:stop] = spin_hz[start - lo:stop - lo]
    return rates, filled
