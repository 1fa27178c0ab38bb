"""Reconstruct a deployment: filter, smoother, baselines and diagnostics in one call.

:func:`reconstruct` takes a :class:`~sensorfish.sensors.recording.Recording`, the flow
field, the body and the release point and returns a :class:`Reconstruction` with the
smoothed and filtered tracks (with covariances), the two baselines and a diagnostics
record (rejected measurements, model availability, divergence). The filter equations are
in :mod:`sensorfish.estimation.navigation`; the settings and their defaults are
documented in ``docs/reconstruction.md``.
"""

from __future__ import annotations

import dataclasses
import math
import time as _time
from dataclasses import dataclass, field as dc_field

import numpy as np
from scipy import stats
from scipy.spatial.transform import Rotation

from ..errors import InputError
from ..fields.base import FLOW_DVDT, FLOW_GRADIENT, FLOW_SIZE, KIND_GRID, STATUS_IN_SOLID, STATUS_OK
from ..fields.sampling import sample_flow
from ..physics.body import Fluid, body_model, sensor_fish
from ..physics.kinematics import specific_force_into
from ..physics.rotation import quaternion_from_matrix, rotation_matrix
from ..sensors.instrument import load_profile
from ..tracking.contact import body_probes
from ..tracking.kernel import contact_impulses
from ..sensors.recording import (FLAG_ACCEL_SATURATED, FLAG_DUPLICATE_TIME, FLAG_GYRO_SATURATED, FLAG_NAN,
                                 FLAG_NON_MONOTONIC, FLAG_PRESSURE_SATURATED)
from . import navigation as nav
from .attitude import rotate_body, rotation_vector_from_matrix, triad
from .baselines import model_only, strapdown
from .hard_iron import fit_hard_iron
from .kalman import error_state_rts, innovation_log_likelihood
from .saturation import clipped_axes, fill_clipped_rates, group_delay_s, lowpass_response, passes_whole, runs
from .sensitivity import perturbed_runs, spread_about, with_spread
from .metrics import inertial_velocity


@dataclass(frozen=True)
class PositionFix:
    """A known position at a time on the recording's clock, with a 1-sigma radius per axis (m)."""

    time_s: float
    position: tuple
    sigma_m: float


# how the contact law's error adds up over an impact episode (impulse_variance)
STRIKE_IMPULSE_ERRORS = ("independent", "episode")


@dataclass(frozen=True)
class FilterSettings:
    """Tuning of the model-aided filter (SI units; ``None`` = from the recording or the device profile).

    Spectral densities are two-sided white-noise intensities ``q`` (variance grows as
    ``q t``); sensor noise densities are the one-sided amplitude densities of the device
    profile ``N`` (``q = N^2 / 2``).
    """

    epoch_samples: int = 32
    jacobian_samples: int = 8
    # model error and turbulence: disturbance acceleration d (body axes), Gauss-Markov
    # d is the acceleration of the unmodelled flow, which the probe follows: it drives the flow
    # error dV as well as the body velocity; in an impact it is the contact force, which drives
    # the body velocity alone (docs/reconstruction.md)
    model_error_accel_sd: float = 4.0  # m/s^2, steady-state 1-sigma of d
    model_error_time_s: float = 0.03  # s, correlation time of d
    # CFD velocity error: dV (inertial) added to the field's flow, Gauss-Markov
    flow_error_sd: float = 0.2  # m/s, steady-state 1-sigma per axis
    flow_error_time_s: float = 0.06  # s, correlation time along the path (scale / speed past the probe)
    # how large the two are is chosen by the data: both sigmas multiplied by each scale, the
    # likeliest innovations over the first model_error_selection_s after release winning among
    # the runs whose smoothed d stays within its sigma (reconstruct; docs/reconstruction.md,
    # "Choosing the model error"); one scale: no choice
    model_error_scales: tuple = (1.0, 0.25, 0.0625)
    model_error_selection_s: float = 30.0
    impact_accel_sd: float = 60.0  # m/s^2, 1-sigma of d reached within ~tau during an impact
    # outside the field (a tailrace, a plunge pool) d is the probe's whole acceleration, which water
    # moving on without the machine gives it; not scaled with the model error (docs/reconstruction.md)
    outside_accel_sd: float = 0.25  # m/s^2
    impact_gyro_inflation: float = 100.0  # multiplies the gyro angle-random-walk density in impacts
    impact_padding_s: float = 0.02
    # body rate where the gyro is clipped: reconstructed from the magnetometer's spin
    # (sensorfish.estimation.saturation), else unknown beyond full scale
    filled_rate_sd: float = 5.0  # rad/s, 1-sigma of a reconstructed rate sample (round 8: measured 1.5-2.8 rms at 34-56 Hz)
    clipped_rate_sd: float = 200.0  # rad/s, 1-sigma of the rate beyond full scale of a clipped sample
    clipped_accel_sd: float = 1000.0  # m/s^2, 1-sigma of the specific force beyond full scale of a saturated sample
    velocity_noise_psd: float = 1e-4  # (m/s)^2/s, white buffeting on the body velocity
    # sensors (None: recording metadata, then the device profile)
    accel_noise_density: float | None = None  # m/s^2/sqrt(Hz)
    gyro_noise_density: float | None = None  # rad/s/sqrt(Hz)
    pressure_noise_density: float | None = None  # Pa/sqrt(Hz)
    magnetometer_noise_density: float | None = None  # T/sqrt(Hz)
    accel_floor_sd: float = 0.05  # m/s^2, calibration residual independent of the signal
    # per axis, signal-proportional residual (scale factor, misalignment, anti-alias phase): sd = this * |f|
    accel_gain_error_sd: float = 0.01
    pressure_model_sd: float = 300.0  # Pa, field-pressure (or hydrostatic-model) error
    magnetometer_floor_sd: float = 1.0e-6  # T, soft-iron/misalignment residual
    magnetometer_every: int = 4  # epochs between magnetometer updates
    use_magnetometer: bool = True
    earth_field: tuple | None = None  # T, inertial; None: the device profile's
    # priors and drifts
    initial_velocity_sd: float = 0.05  # m/s, slip (body velocity relative to the flow) at release
    initial_attitude_sd: float = 0.15  # rad, per axis (yaw 1 rad without a magnetometer)
    alignment_s: float = 0.5  # s after release averaged (gyro-compensated) for the initial attitude
    accel_bias_sd: float = 1.0  # m/s^2
    # the accelerometer bias's prior mean (body axes), where the device's calibration gives its
    # offset (then accel_bias_sd is its turn-on repeatability); None: zero. The initial alignment
    # takes it off the specific force too (benchmarks/RESULTS.md, round 28: the profile's offset
    # +- its turn-on spread, 35 strike passages paired 0.89 in position and 0.90 in attitude)
    accel_bias_prior: tuple | None = None  # m/s^2
    accel_bias_walk: float = 0.3  # m/s^2/sqrt(s); also takes the slowly varying gain error x |f|
    gyro_bias_sd: float = 0.025  # rad/s
    # a still period before release (the probe held in the injection pipe) gives the gyro bias:
    # the samples [release - still_period_s, release - 0.02 s) are used when every axis stays
    # within still_max_rate of zero over 8 ms (0 s: not used)
    still_period_s: float = 0.5
    still_max_rate: float = 0.05  # rad/s
    gyro_bias_walk: float = 1e-4  # rad/s/sqrt(s)
    gyro_scale_sd: float = 0.02
    pressure_bias_sd: float = 1500.0  # Pa
    pressure_bias_walk: float = 20.0  # Pa/sqrt(s)
    magnetometer_bias_sd: float = 4.0e-6  # T
    # the soft iron's diagonal (per-axis scale-factor error), estimated: 2 % of 53 uT is a degree
    magnetometer_scale_sd: float = 0.02
    # the probe turning before release (handled, thrown, spun up) shows the magnetometer's hard
    # iron and gains: the samples [release - hard_iron_period_s, release - 0.02 s) are fitted
    # (hard_iron.py) and the fit, where it informs, replaces their priors (0 s: not used)
    hard_iron_period_s: float = 30.0
    # robustness
    gate_probability: float = 0.9999
    min_valid_fraction: float = 0.5
    divergence_window_s: float = 0.5
    divergence_nis_ratio: float = 6.0
    divergence_rejected_fraction: float = 0.5
    # faster than free fall from a 200 m head: no passage does that, the estimate has run away
    divergence_speed_m_s: float = 60.0
    solid_constraint_sd: float = 0.02  # m, of the constraint that the probe is not inside a solid; 0: not applied
    # re-alignment after an episode of lost attitude (_filter_with_realignment): measured over
    # up to realignment_window_epochs (at least realignment_min_epochs) after it, applied when
    # larger than realignment_min_turn_deg
    # a detected strike's velocity change from the tracker's contact law at the filter's state
    # (the accelerometer clips: the impulse was not measured); off where the field's solids are
    # not the real ones
    strike_impulses: bool = True
    contact_restitution: float = 0.5  # the tracker's defaults ([contact] table)
    contact_friction: float = 0.3
    strike_impulse_sd: float = 0.3  # 1-sigma per axis, as a fraction of the predicted velocity change
    # how the law's error adds up over an episode's contacts: "independent" per sample, or one
    # error for the "episode" (its start state's), so that a scrape's many small impulses err
    # together; with both, the passage is reconstructed under each and the likelier reported
    # (reconstruct; benchmarks/RESULTS.md round 20)
    strike_impulse_errors: tuple = ("independent", "episode")
    # s after an impact over which the impulse hypotheses are compared: twice the ~0.1 s in which
    # drag relaxes a strike's velocity change, so the position offset it leaves shows (round 12)
    strike_test_s: float = 0.2
    realignment: bool = True
    realignment_window_epochs: int = 64
    realignment_min_epochs: int = 8
    realignment_min_turn_deg: float = 10.0
    realignment_min_force: float = 1.5  # m/s^2, normal to the field, of the measured and the expected force
    realignment_sd: float = 0.15  # rad, 1-sigma of a measured turn
    # where the reconstruction made a discrete choice (a strike's impulse hypothesis, a
    # re-alignment), it is repeated branch_runs times with the tuning perturbed by branch_sd
    # (relative, seeded by branch_seed), the likeliest run is reported and the others' spread
    # added to its smoothed covariance (sensitivity.py; 0: not done; eight find likelier
    # branches than four, benchmarks/RESULTS.md round 19)
    branch_runs: int = 8
    branch_sd: float = 0.01
    branch_seed: int = 0

    def __post_init__(self):
        for name, least in (("epoch_samples", 1), ("jacobian_samples", 1), ("magnetometer_every", 1),
                            ("realignment_window_epochs", 1), ("realignment_min_epochs", 1), ("branch_runs", 0),
                            ("branch_seed", 0)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < least:
                kind = "positive" if least else "non-negative"
                raise InputError(f"filter setting {name} must be a {kind} integer, got {value!r}")
        if self.epoch_samples % self.jacobian_samples:
            raise InputError(f"filter setting epoch_samples ({self.epoch_samples}) must be a multiple of "
                             f"jacobian_samples ({self.jacobian_samples})")
        scales = self.model_error_scales
        if (not isinstance(scales, tuple) or not scales
                or not all(isinstance(v, (int, float)) and math.isfinite(v) and v > 0 for v in scales)):
            raise InputError(f"filter setting model_error_scales must be a non-empty tuple of positive numbers, "
                             f"got {scales!r}")
        for name in ("model_error_selection_s", "model_error_accel_sd", "model_error_time_s", "flow_error_sd",
                     "flow_error_time_s", "impact_accel_sd", "outside_accel_sd", "realignment_sd", "initial_velocity_sd",
                     "initial_attitude_sd", "accel_bias_sd", "gyro_bias_sd", "pressure_bias_sd",
                     "magnetometer_bias_sd", "pressure_model_sd", "divergence_window_s", "divergence_speed_m_s",
                     "branch_sd"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise InputError(f"filter setting {name} must be a positive number, got {value!r}")
        for name in ("accel_floor_sd", "accel_gain_error_sd", "clipped_accel_sd", "solid_constraint_sd",
                     "realignment_min_turn_deg", "realignment_min_force", "still_period_s", "still_max_rate",
                     "hard_iron_period_s", "contact_friction", "strike_impulse_sd", "strike_test_s"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise InputError(f"filter setting {name} must be a non-negative number, got {value!r}")
        errors = self.strike_impulse_errors
        if (not isinstance(errors, tuple) or not errors or len(set(errors)) != len(errors)
                or not all(e in STRIKE_IMPULSE_ERRORS for e in errors)):
            raise InputError(f"filter setting strike_impulse_errors must be a non-empty tuple of distinct names "
                             f"from {STRIKE_IMPULSE_ERRORS}, got {errors!r}")
        if not (isinstance(self.contact_restitution, (int, float)) and 0.0 <= self.contact_restitution <= 1.0):
            raise InputError(f"filter setting contact_restitution must be in [0, 1], got {self.contact_restitution!r}")
        for name, unit in (("earth_field", "T, inertial"), ("accel_bias_prior", "m/s^2, body axes")):
            value = getattr(self, name)
            if value is not None and not (
                    isinstance(value, tuple) and len(value) == 3
                    and all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
                            for v in value)):
                raise InputError(f"filter setting {name} must be None or 3 finite numbers ({unit}), got {value!r}")
        if not 0.0 < self.gate_probability <= 1.0:
            raise InputError(f"filter setting gate_probability must be in (0, 1], got {self.gate_probability}")


@dataclass(frozen=True)
class Track:
    """Estimates at the filter epochs: time on the recording's clock, SI, dynamics frames.

    ``covariance9`` is over (position, body velocity, body-axes attitude error);
    ``variance`` holds the diagonal of the whole error-state covariance (``ERROR_STATE_NAMES``).
    """

    time_s: np.ndarray
    position: np.ndarray
    quaternion: np.ndarray
    velocity_body: np.ndarray
    omega_body: np.ndarray
    covariance9: np.ndarray | None = None
    variance: np.ndarray | None = None
    biases: np.ndarray | None = None  # nominal d, b_a, b_g, s_g, b_p, b_m, dV, s_m (22 columns)

    def velocity_inertial(self) -> np.ndarray:
        return inertial_velocity(self.quaternion, self.velocity_body)


@dataclass(frozen=True)
class Diagnostics:
    """What the filter did: rejections, model availability, divergence, timings."""

    epochs: int
    epochs_completed: int
    accepted: dict
    rejected: dict
    nis_mean: dict
    model_available_fraction: float
    divergence: list = dc_field(default_factory=list)
    impact_intervals: list = dc_field(default_factory=list)
    timings_s: dict = dc_field(default_factory=dict)
    realignments: list = dc_field(default_factory=list)
    still_gyro_bias: dict | None = None  # the gyro bias from a still period before release, if one was found
    hard_iron: dict | None = None  # the magnetometer's hard iron from its turning before release, if it informed
    strike_impulses: list = dc_field(default_factory=list)  # one record per impact (_StrikeImpulses)
    log_likelihood: float = float("nan")  # of the forward pass's innovations (_log_likelihood)
    model_error_selection: dict | None = None  # the model-error scales tried (reconstruct)
    branch_spread: dict | None = None  # the perturbed runs' spread folded into the smoothed covariance (reconstruct)
    strike_impulse_error: dict | None = None  # the contact law's error models tried (reconstruct)

    @property
    def diverged(self) -> bool:
        return bool(self.divergence)

    def as_dict(self) -> dict:
        return {
            "epochs": self.epochs, "epochs_completed": self.epochs_completed, "accepted": self.accepted,
            "rejected": self.rejected, "nis_mean_over_dof": self.nis_mean,
            "model_available_fraction": self.model_available_fraction, "diverged": self.diverged,
            "divergence": self.divergence, "impact_intervals": self.impact_intervals, "timings_s": self.timings_s,
            "realignments": self.realignments, "still_gyro_bias": self.still_gyro_bias, "hard_iron": self.hard_iron,
            "strike_impulses": self.strike_impulses, "log_likelihood": self.log_likelihood,
            "model_error_selection": self.model_error_selection, "branch_spread": self.branch_spread,
            "strike_impulse_error": self.strike_impulse_error,
        }


@dataclass(frozen=True)
class Reconstruction:
    smoothed: Track
    filtered: Track
    strapdown: Track
    model_only: Track
    model_only_status: str
    diagnostics: Diagnostics
    settings: FilterSettings


def _metadata_vector(metadata, key, length):
    text = metadata.get(key)
    if text is None:
        return None
    try:
        values = [float(v) for v in str(text).split()]
    except ValueError:
        raise InputError(f"recording metadata {key}: not numbers: {text!r}") from None
    if len(values) != length:
        raise InputError(f"recording metadata {key}: expected {length} numbers, got {text!r}")
    return np.array(values)


@dataclass(frozen=True)
class _Instrument:
    lever_a: np.ndarray
    lever_p: np.ndarray
    acc_n: float
    gyro_n: float
    pressure_n: float
    mag_n: float
    acc_lsb: float
    pressure_lsb: float
    mag_lsb: float
    gravity: np.ndarray
    rho: float
    surface_z: float
    p_atm: float


def _instrument(recording, settings: FilterSettings) -> _Instrument:
    """Placement and noise of the sensors: settings, then recording metadata, then the default profile."""
    profile = load_profile()
    meta = recording.metadata

    def vector(key, fallback, length=3):
        value = _metadata_vector(meta, key, length)
        return np.asarray(fallback, float) if value is None else value

    def density(setting, key, spec):
        if setting is not None:
            return float(setting)
        value = _metadata_vector(meta, key, spec.axes)
        return float(np.max(value if value is not None else spec.noise_density))

    def lsb(key, spec):
        bits_text = meta.get(f"{key}_adc_bits")
        bits = int(bits_text) if bits_text is not None else spec.adc_bits
        span = _metadata_vector(meta, f"{key}_range_si", 2)
        lo, hi = (spec.range_min, spec.range_max) if span is None else span
        return (hi - lo) / (2**bits - 1) if bits else 0.0

    mag_spec = profile.magnetometer
    return _Instrument(
        lever_a=vector("accelerometer_position_m", profile.accelerometer.position_body),
        lever_p=vector("pressure_position_m", profile.pressure.position_body),
        acc_n=density(settings.accel_noise_density, "accelerometer_noise_density_si_per_rthz", profile.accelerometer),
        gyro_n=density(settings.gyro_noise_density, "gyroscope_noise_density_si_per_rthz", profile.gyroscope),
        pressure_n=density(settings.pressure_noise_density, "pressure_noise_density_si_per_rthz", profile.pressure),
        mag_n=(density(settings.magnetometer_noise_density, "magnetometer_noise_density_si_per_rthz", mag_spec)
               if mag_spec is not None else 0.0),
        acc_lsb=lsb("accelerometer", profile.accelerometer),
        pressure_lsb=lsb("pressure", profile.pressure),
        mag_lsb=lsb("magnetometer", mag_spec) if mag_spec is not None else 0.0,
        gravity=vector("gravity_m_s2", (0.0, 0.0, 9.80665)),
        rho=float(meta.get("fluid_density_kg_m3", 1000.0)),
        surface_z=float(meta.get("surface_z_m", 0.0)),
        p_atm=float(meta.get("atmospheric_pressure_pa", 101325.0)),
    )


def _field_has_pressure(field) -> bool:
    return field.kind >= KIND_GRID and field.pressure.size > 0


def _interval_mask(time_s, intervals, padding):
    mask = np.zeros(time_s.shape[0], dtype=bool)
    for start, end in intervals:
        lo = np.searchsorted(time_s, start - padding, side="left")
        hi = np.searchsorted(time_s, end + padding, side="right")
        mask[lo:hi] = True
    return mask


# samples whose time stamp cannot be trusted
_BAD_TIME = FLAG_NAN | FLAG_DUPLICATE_TIME | FLAG_NON_MONOTONIC


def _before_release(time_s, s0, period_s: float):
    """Sample indices ``[lo, hi)`` of ``[release - period_s, release - 0.02 s)``, the release
    at sample ``s0``; None for a period of 0 or a release at the recording's start. The 20 ms
    before release are left out for the release's own transient."""
    if period_s <= 0 or s0 < 2:
        return None
    t_release = time_s[s0]
    return (int(np.searchsorted(time_s, t_release - period_s)), int(np.searchsorted(time_s, t_release - 0.02)))


def _still_gyro_bias(time_s, gyro, flags, s0, settings: FilterSettings, gyro_noise_density: float,
                     sample_rate_hz: float):
    """The gyro bias from a still period just before release, or None if there is none.

    A probe held in the release pipe does not turn: its gyro reads its bias (``y = (1 + s) w + b``
    at ``w = 0``), known from ``T`` seconds of samples to ``N / sqrt(2 T)`` (white noise of
    one-sided density ``N``), against the prior ``gyro_bias_sd`` of ~1 deg/s that the passage
    itself resolves only partly. The samples ``[release - still_period_s, release - 0.02 s)`` are
    used when all are valid and every axis's 8 ms means stay within ``still_max_rate`` of zero
    (a spinning or tumbling hold is not still).
    """
    indices = _before_release(time_s, s0, settings.still_period_s)
    if indices is None:
        return None
    lo, hi = indices
    # means over 8 ms against the threshold: the noise of single samples would reject a still
    # hold now and then, a turn of a few milliseconds still shows
    n_mean = max(1, int(round(0.008 * sample_rate_hz)))
    if hi - lo < 2 * n_mean:
        return None
    window = gyro[lo:hi]
    if np.any(flags[lo:hi] & (_BAD_TIME | FLAG_GYRO_SATURATED)) or not np.all(np.isfinite(window)):
        return None
    sums = np.cumsum(np.vstack([np.zeros((1, 3)), window]), axis=0)
    if np.max(np.abs(sums[n_mean:] - sums[:-n_mean])) / n_mean > settings.still_max_rate:
        return None
    span = float(time_s[hi - 1] - time_s[lo])
    sigma = gyro_noise_density / math.sqrt(2.0 * span)
    return {"bias_rad_s": [float(v) for v in window.mean(axis=0)], "sigma_rad_s": sigma, "t_start": float(time_s[lo]),
            "t_end": float(time_s[hi - 1]), "samples": int(hi - lo)}


def _hard_iron(time_s, mag, valid_m, s0, settings: FilterSettings, par, sample_rate_hz: float, memo: dict):
    """The magnetometer's hard iron and gains from the samples ``[release - hard_iron_period_s,
    release - 0.02 s)`` (:func:`hard_iron.fit_hard_iron`), or None where they do not inform it.
    Blocks of 8 ms: a probe spun at the gyro's 2000 deg/s turns 16 deg in one, and longer means
    shorten the field they average (32 samples: residuals twice as large on ``strong_shear``). The
    runs of one reconstruction share the fit through ``memo`` where its inputs agree (the
    model-error candidates do; the perturbed re-runs change the floor in ``block_variance``)."""
    indices = _before_release(time_s, s0, settings.hard_iron_period_s)
    if indices is None:
        return None
    lo, hi = indices
    block = max(1, int(round(0.008 * sample_rate_hz)))
    block_variance = float(nav._mag_mean_variance(par, block / sample_rate_hz, block))
    key = ("hard_iron", lo, hi, block, block_variance, settings.magnetometer_bias_sd, settings.magnetometer_scale_sd)
    if key not in memo:
        memo[key] = fit_hard_iron(time_s[lo:hi], mag[lo:hi], valid_m[lo:hi], block, block_variance,
                                  settings.magnetometer_bias_sd, settings.magnetometer_scale_sd)
    return memo[key]


def _initial_attitude(recording, field, release, t_field, valid_acc, s0, n, earth_field, gravity, use_mag, lever,
                      gyro_bias, accel_bias, mag_bias, mag_scale, mean_acceleration=None, mag_delay_s=0.0):
    """In-motion alignment over the ``n`` samples from ``s0`` (TRIAD; Black 1964): the first after
    release, or a still hold's before it with ``mean_acceleration`` zero.

    The gyro carries every sample's specific force and magnetic field back to the body axes
    of the release instant, so that their means over the window are taken in one frame;
    the flow accelerations a drifting probe feels average out over the window far better
    than in one epoch. The magnetic field, when present, is the primary direction (it does
    not depend on the unknown acceleration); the specific force is paired with the model's
    ``DV/Dt - g`` at the release point, or with ``mean_acceleration - g`` when the model's
    mean inertial acceleration over the window is given (the second pass of :func:`reconstruct`).
    ``lever`` is the accelerometer's position in body axes (:func:`_carried_means`); the gyro's
    samples are corrected by ``gyro_bias`` (rad/s), the accelerometer's by ``accel_bias`` (m/s^2),
    the magnetometer's by ``mag_bias`` (T) and ``mag_scale`` (its gain errors), and it reads
    ``mag_delay_s`` late.
    """
    flow = np.empty(FLOW_SIZE)
    status = sample_flow(field, np.asarray(release, float), float(t_field), flow)
    if status != STATUS_OK:
        where = "inside a solid" if status == STATUS_IN_SOLID else "outside the field's grid"
        raise InputError(f"release point ({', '.join(f'{v:g}' for v in np.asarray(release, float))}) m is {where}; "
                         "give a point in the field's water (inertial, z down)")
    velocity = flow[0:3].copy()
    G = flow[FLOW_GRADIENT:FLOW_GRADIENT + 9].reshape(3, 3)
    f_inertial = flow[FLOW_DVDT:FLOW_DVDT + 3] + G @ velocity - gravity
    if mean_acceleration is not None and np.all(np.isfinite(mean_acceleration)):
        f_inertial = np.asarray(mean_acceleration, float) - gravity
    stop = min(s0 + n, recording.time_s.shape[0] - 1)
    # the means in the release body axes: the gyro carries each sample there from the identity
    at_release = np.zeros(nav.NOM)
    at_release[nav.N_E + 3] = 1.0
    at_release[nav.N_BG:nav.N_BG + 3] = gyro_bias
    at_release[nav.N_BA:nav.N_BA + 3] = accel_bias
    at_release[nav.N_BM:nav.N_BM + 3] = mag_bias
    at_release[nav.N_SM:nav.N_SM + 3] = mag_scale
    mag_valid = (np.all(np.isfinite(recording.magnetometer), axis=1) if use_mag
                 else np.zeros(recording.time_s.shape[0], dtype=bool))
    f_body, m_body, count_f, count_m = _carried_means(
        at_release, recording.time_s, recording.accel, recording.magnetometer, recording.gyro, valid_acc, mag_valid,
        s0, stop, lever, mag_delay_s=mag_delay_s)
    if not count_f:
        raise InputError("no valid accelerometer sample in the alignment window after release")
    if use_mag and count_m:
        e = triad(m_body, f_body, earth_field, f_inertial)
    else:
        # no heading reference: assume the probe starts nose along the flow
        along = velocity if np.linalg.norm(velocity) > 1e-6 else np.array([1.0, 0.0, 0.0])
        e = triad(f_body, np.array([1.0, 0.0, 0.0]), f_inertial, along)
    return e, velocity


def _check_fix(name, fix: PositionFix, release_time: float, end_time: float) -> None:
    """InputError unless ``fix`` is a finite position with a positive sigma, timed after the
    release and at most ``end_time``."""
    position = np.asarray(fix.position, dtype=float)
    if position.shape != (3,) or not np.all(np.isfinite(position)):
        raise InputError(f"{name}: position must be 3 finite numbers (m), got {np.ravel(position).tolist()}")
    if not (math.isfinite(fix.sigma_m) and fix.sigma_m > 0):
        raise InputError(f"{name}: sigma must be a positive number (m), got {float(fix.sigma_m):g}")
    if not (math.isfinite(fix.time_s) and release_time < fix.time_s <= end_time):
        raise InputError(f"{name}: time {float(fix.time_s):g} s is outside the reconstructed span, after the release "
                         f"at {release_time:g} s up to one sample after the recording's last ({end_time:g} s)")


def reconstruct(recording, field, release, *, body=None, fluid=None, settings: FilterSettings | None = None,
                release_time: float | None = None, recovery: PositionFix | None = None,
                release_sigma_m: float = 0.05, release_velocity=None, release_velocity_sigma_m_s: float = 0.1,
                waypoints=(), impacts=(), field_time_offset: float = 0.0,
                initial_quaternion=None, baselines: bool = True) -> Reconstruction:
    """Model-aided EKF and RTS smoother over ``recording`` (see the module docstrings).

    ``release`` (m, inertial) is where the probe enters the field at ``release_time``
    (recording clock; default its first sample); ``recovery`` and ``waypoints`` are further
    :class:`PositionFix` es, each compared with the track at its own time (an InputError names one
    timed before the release or after the recording). ``impacts`` are (t_start, t_end) intervals, e.g. from
    :func:`sensorfish.events.detect.detect_events`, where the process noise is inflated.
    ``field_time_offset`` is the field's clock at recording time 0 (the runner phase of a
    rotating field). ``initial_quaternion`` replaces the attitude the filter would derive
    from the first epoch's specific force and magnetic field (e.g. from a still period).
    ``release_velocity`` (m/s, inertial) is the probe's velocity at release where it is known
    (an injection pipe's exit speed), with a 1-sigma per axis of ``release_velocity_sigma_m_s``
    independent of the flow error; by default the probe starts with the model's flow there and
    a slip of ``settings.initial_velocity_sd``.

    With more than one of ``settings.model_error_scales`` the data choose how wrong the model
    is: the filter and smoother run with the model-error and flow-error sigmas multiplied by each
    scale over the first ``model_error_selection_s`` after release, and the scale whose
    innovations are the likeliest (:func:`_log_likelihood`) among the runs that did not diverge
    and whose smoothed disturbance stays within its own sigma (:func:`_disturbance_level`) is
    used for the whole recording (none such: the largest scale).
    ``Reconstruction.settings`` are then the settings of that run and
    ``diagnostics.model_error_selection`` has every candidate's log-likelihood.

    Where the reconstruction made a discrete choice (a strike's impulse hypothesis, a
    re-alignment after lost attitude), one branch's covariance understates its uncertainty: a
    near tie goes the other way when the tuning moves by 0.2 % (benchmarks/RESULTS.md, round 15).
    It is then repeated ``settings.branch_runs`` times with the tuning perturbed
    (:func:`sensorfish.estimation.sensitivity.perturbed_runs`), the likeliest of the nominal and
    its runs (the criterion of the scale choice) is reported, and the others' second moment about
    it is added to its smoothed covariance (``diagnostics.branch_spread``: ``chosen_run``, 0 the
    nominal, and its ``log_likelihood_gain``); its filtered track keeps the filter's own
    covariance, and ``Reconstruction.settings`` are that run's.

    Where a strike's impulse was predicted (:class:`_StrikeImpulses`) and
    ``settings.strike_impulse_errors`` has more than one entry, all of the above is done under each
    model of the contact law's error (:func:`impulse_variance`) and the likelier reported, by the
    same criterion (``diagnostics.strike_impulse_error``; the first entry wins a tie).
    """
    settings = settings or FilterSettings()
    time_s = np.asarray(recording.time_s, dtype=float)
    if time_s.shape[0] >= 2:
        named = ([("the recovery fix", recovery)] if recovery is not None else []) + [
            (f"waypoint {j + 1}", fix) for j, fix in enumerate(waypoints)]
        for name, fix in named:
            _check_fix(name, fix, float(time_s[0] if release_time is None else release_time),
                       float(2.0 * time_s[-1] - time_s[-2]))
    options = dict(body=body, fluid=fluid, release_time=release_time, recovery=recovery,
                   release_sigma_m=release_sigma_m, release_velocity=release_velocity,
                   release_velocity_sigma_m_s=release_velocity_sigma_m_s, waypoints=waypoints, impacts=impacts,
                   field_time_offset=field_time_offset, initial_quaternion=initial_quaternion,
                   memo={})
    errors = settings.strike_impulse_errors

    def under(error, with_baselines):
        return _branched_reconstruction(recording, field, release,
                                        dataclasses.replace(settings, strike_impulse_errors=(error,)),
                                        with_baselines, options)

    rec = under(errors[0], baselines)
    # the models differ only where an episode's law acts in more than one sample (impulse_variance);
    # judged on the reported run, whose episodes the other model's runs would start from
    if len(errors) == 1 or not any(record.get("impulse_samples", 0) > 1 for record in rec.diagnostics.strike_impulses):
        return rec
    members = [rec, *(under(error, False) for error in errors[1:])]
    chosen = max(range(len(members)), key=lambda index: _score(members[index]))
    record = {"chosen": errors[chosen], "candidates": [
        {"error": error, "log_likelihood": member.diagnostics.log_likelihood,
         "diverged": member.diagnostics.diverged} for error, member in zip(errors, members)]}
    best = _with_baselines(members[chosen], rec) if chosen else rec  # they do not depend on the law's error
    return dataclasses.replace(best, diagnostics=dataclasses.replace(best.diagnostics, strike_impulse_error=record))


def _with_baselines(rec, source):
    """``rec`` with the strapdown and model-only baselines of ``source`` (they depend on no tuning
    that the choices between runs change)."""
    return dataclasses.replace(rec, strapdown=source.strapdown, model_only=source.model_only,
                               model_only_status=source.model_only_status)


def _score(rec) -> float:
    """The log-likelihood by which runs are chosen; a run that diverged is never chosen."""
    value = rec.diagnostics.log_likelihood
    return value if np.isfinite(value) and not rec.diagnostics.diverged else -np.inf


def _branched_reconstruction(recording, field, release, settings, baselines, options):
    """:func:`reconstruct` under one model of the contact law's error: the model-error scale
    chosen, then the likeliest branch with the others' spread folded in."""
    rec = _chosen_reconstruction(recording, field, release, settings, baselines, options)
    diagnostics = rec.diagnostics
    choices = sum(record["candidates"] > 0 for record in diagnostics.strike_impulses) + len(diagnostics.realignments)
    if not (rec.settings.branch_runs and choices):
        return rec

    def rerun(perturbed):
        return _reconstruct_at(recording, field, release, settings=perturbed, baselines=False, **options)[0]

    record = {"runs": rec.settings.branch_runs, "relative_sd": rec.settings.branch_sd, "seed": rec.settings.branch_seed,
              "discrete_choices": int(choices)}
    members = [rec, *perturbed_runs(rec.settings, rerun, rec.settings.branch_runs, rec.settings.branch_sd,
                                    rec.settings.branch_seed)]

    # the likeliest innovations win, as they chose the model-error scale: each run is the passage
    # under a tuning 1 % away with the branches its choices took; a diverged run is not chosen,
    # and the nominal wins a tie
    chosen = max(range(len(members)), key=lambda index: _score(members[index]))
    try:
        spread = spread_about(members[chosen].smoothed, [m.smoothed for i, m in enumerate(members) if i != chosen],
                              rec.settings.branch_sd, rec.settings.branch_seed)
    except ValueError as error:  # a perturbed run stopped at another epoch (diverged): nothing to compare
        return dataclasses.replace(rec, diagnostics=dataclasses.replace(
            diagnostics, branch_spread={**record, "folded": False, "reason": str(error)}))
    summary = spread.summary()
    spreads = ("position_spread_median_m", "position_spread_max_m", "attitude_spread_median_deg",
               "attitude_spread_max_deg")
    record.update(folded=True, chosen_run=int(chosen),
                  log_likelihood_gain=float(members[chosen].diagnostics.log_likelihood - diagnostics.log_likelihood),
                  **{key: summary[key] for key in spreads})
    best = members[chosen]
    if chosen:  # the run's own track and tuning; the nominal's baselines, scale choice and branch settings
        best = dataclasses.replace(
            _with_baselines(best, rec),
            settings=dataclasses.replace(best.settings, branch_runs=rec.settings.branch_runs,
                                         branch_sd=rec.settings.branch_sd, branch_seed=rec.settings.branch_seed),
            diagnostics=dataclasses.replace(best.diagnostics, model_error_selection=diagnostics.model_error_selection))
    return dataclasses.replace(best, smoothed=with_spread(best.smoothed, spread),
                               diagnostics=dataclasses.replace(best.diagnostics, branch_spread=record))


def _chosen_reconstruction(recording, field, release, settings, baselines, options):
    """:func:`reconstruct` before the branch spread: the run at the chosen model-error scale."""

    def scaled(scale):
        return dataclasses.replace(settings, model_error_scales=(1.0,),
                                   model_error_accel_sd=scale * settings.model_error_accel_sd,
                                   flow_error_sd=scale * settings.flow_error_sd)

    scales = settings.model_error_scales
    if len(scales) == 1:
        rec, _ = _reconstruct_at(recording, field, release, settings=scaled(scales[0]), baselines=baselines,
                                 **options)
        return rec
    # the baselines do not depend on the scale: computed with the first candidate, kept for the winner
    best, with_baselines, selection = None, None, []
    for scale in scales:
        candidate, whole = _reconstruct_at(recording, field, release, settings=scaled(scale),
                                           baselines=baselines and with_baselines is None,
                                           selection_s=settings.model_error_selection_s, **options)
        with_baselines = with_baselines or candidate
        level = _disturbance_level(candidate)
        record = {"scale": float(scale), "log_likelihood": candidate.diagnostics.log_likelihood,
                  "diverged": candidate.diagnostics.diverged, "disturbance_level_m_s2": level,
                  "consistent": bool(level <= candidate.settings.model_error_accel_sd)}
        selection.append(record)
        # the likeliest of the consistent runs that did not diverge; failing any, the largest scale
        usable = record["consistent"] and not record["diverged"]
        rank = (0, -record["log_likelihood"]) if usable else (1, -scale)
        if best is None or rank < best_rank:
            best, best_rank, chosen = candidate, rank, scale
    if not whole:
        best, _ = _reconstruct_at(recording, field, release, settings=scaled(chosen), baselines=baselines, **options)
    elif baselines:
        if best.filtered.time_s.shape != with_baselines.filtered.time_s.shape:
            best, _ = _reconstruct_at(recording, field, release, settings=scaled(chosen), **options)
        else:
            best = _with_baselines(best, with_baselines)
    diagnostics = dataclasses.replace(best.diagnostics, model_error_selection={
        "chosen_scale": float(chosen), "selection_s": settings.model_error_selection_s, "candidates": selection})
    return dataclasses.replace(best, diagnostics=diagnostics)


def _reconstruct_at(recording, field, release, *, body=None, fluid=None, settings: FilterSettings,
                    release_time: float | None = None, recovery: PositionFix | None = None,
                    release_sigma_m: float = 0.05, release_velocity=None, release_velocity_sigma_m_s: float = 0.1,
                    waypoints=(), impacts=(), field_time_offset: float = 0.0,
                    initial_quaternion=None, baselines: bool = True, selection_s: float | None = None,
                    memo: dict | None = None):
    """:func:`reconstruct` with one set of settings; with ``selection_s``, over at most that long
    after the release. Returns (the reconstruction, whether it covers the whole recording).
    ``memo`` is shared by the runs of one :func:`reconstruct`: deterministic results they would
    otherwise repeat, keyed by every input a run can change (:class:`_StrikeImpulses`'s contact
    searches, :func:`_hard_iron`)."""
    memo = {} if memo is None else memo
    body = body or sensor_fish()
    fluid = fluid or Fluid()
    started = _time.perf_counter()
    model = body_model(body, fluid)
    time_s = np.ascontiguousarray(recording.time_s, dtype=float)
    n_samples = time_s.shape[0]
    if np.any(np.diff(time_s) <= 0):
        bad = int(np.argmax(np.diff(time_s) <= 0)) + 1
        raise InputError(f"recording time_s must increase strictly for reconstruction; it does not at sample {bad}")
    release = np.asarray(release, dtype=float)
    if release.shape != (3,) or not np.all(np.isfinite(release)):
        raise InputError(f"release must be 3 finite coordinates (m), got {release!r}")
    if release_velocity is not None:
        release_velocity = np.asarray(release_velocity, dtype=float)
        if release_velocity.shape != (3,) or not np.all(np.isfinite(release_velocity)):
            raise InputError(f"release velocity must be 3 finite components (m/s), got {release_velocity!r}")
        if not (math.isfinite(release_velocity_sigma_m_s) and release_velocity_sigma_m_s > 0):
            raise InputError(f"release velocity sigma must be a positive number (m/s), got {release_velocity_sigma_m_s!r}")
    release_time = float(time_s[0] if release_time is None else release_time)
    s0 = int(np.searchsorted(time_s, release_time - 1e-9))
    M = settings.epoch_samples
    n_epochs = (n_samples - 1 - s0) // M
    if n_epochs < 2:
        raise InputError(f"recording too short after the release time {release_time} s: needs at least "
                         f"{2 * M + 1} samples, has {n_samples - s0}")
    whole = True
    if selection_s is not None:
        limit = max(2, int(np.searchsorted(time_s[s0::M], release_time + selection_s, side="right")) - 1)
        if limit < n_epochs:
            n_epochs, whole = limit, False
    inst = _instrument(recording, settings)
    flags = np.asarray(recording.flags).astype(np.int64)
    valid_acc = ((flags & (FLAG_ACCEL_SATURATED | _BAD_TIME)) == 0) & np.all(np.isfinite(recording.accel), axis=1)
    valid_p = ((flags & (FLAG_PRESSURE_SATURATED | _BAD_TIME)) == 0) & np.isfinite(recording.pressure)
    has_mag = recording.magnetometer is not None and np.isfinite(recording.magnetometer).any()
    profile = load_profile()
    earth = np.asarray(settings.earth_field if settings.earth_field is not None else profile.earth_field, float)
    use_mag = bool(settings.use_magnetometer and has_mag and np.linalg.norm(earth) > 0)
    if use_mag:
        valid_m = ((flags & _BAD_TIME) == 0) & np.all(np.isfinite(recording.magnetometer), axis=1)
        mag = np.ascontiguousarray(np.nan_to_num(recording.magnetometer), dtype=float)
    else:
        valid_m = np.zeros(n_samples, dtype=bool)
        mag = np.zeros((n_samples, 3))
    gyro = np.ascontiguousarray(recording.gyro, dtype=float)
    if not np.all(np.isfinite(gyro[s0:])):
        raise InputError("recording gyro has non-finite samples after release: the attitude cannot be propagated")
    gyro_filled, filled_axes, unknown_rate, spin_hz = _clipped_gyro(recording, gyro, flags, use_mag, profile)
    filled = filled_axes.any(axis=1)
    gyro_measured = np.ascontiguousarray(~filled_axes)
    rate_var = np.where(unknown_rate, settings.clipped_rate_sd**2, np.where(filled, settings.filled_rate_sd**2, 0.0))
    # the magnetometer was read for the rate; spinning faster than the sensor filters pass
    # faithfully, neither it nor the accelerometer is compared with the per-sample model, except
    # their spin axis (run_filter's spin_axis_*) where every rate is known (the lever arm's
    # centripetal term needs the transverse rates a strike's impulse clips), and the
    # magnetometer's transverse pair through its filter at each epoch's last sample
    axis = np.where(filled & ~unknown_rate, np.argmax(filled_axes, axis=1), -1).astype(np.int64)
    spin_axis_acc = np.where(valid_acc, axis, -1)
    spin_axis_mag = np.where(valid_m, axis, -1)
    spin_valid_acc, spin_valid_m = valid_acc & (axis >= 0), valid_m & (axis >= 0)
    mag_readable = valid_m.copy()  # for the hard iron's fit, which needs no rate
    valid_m &= ~filled
    valid_acc &= ~filled
    accel = np.ascontiguousarray(np.nan_to_num(recording.accel), dtype=float)
    spin = (_Spin(recording, profile, accel, mag, axis, spin_hz, spin_valid_acc, spin_valid_m)
            if use_mag and filled.any() else None)
    # the magnetometer's filter response at the spin frequency, for its transverse pair
    mag_spin_gain = np.zeros((n_samples, 2))
    mag_spin_gain[:, 0] = 1.0
    spinning = axis >= 0
    if spinning.any():
        response = lowpass_response(spin_hz[spinning], _bandwidth(recording, profile, "magnetometer"),
                                    profile.filter_order, recording.sample_rate_hz * profile.oversample)
        mag_spin_gain[spinning, 0], mag_spin_gain[spinning, 1] = response.real, response.imag
    pressure = np.ascontiguousarray(np.nan_to_num(recording.pressure), dtype=float)
    impact_intervals = [(float(a), float(b)) for a, b in impacts]
    impact = _interval_mask(time_s, impact_intervals, settings.impact_padding_s)
    accel_saturated = (flags & FLAG_ACCEL_SATURATED) != 0
    impact |= accel_saturated
    # a strike's impulse can exceed the accelerometer's range ten times over (field_data: 2400 g
    # against 200 g): the velocity change beyond full scale was not measured
    force_var = np.where(accel_saturated, settings.clipped_accel_sd**2, 0.0)
    impact |= unknown_rate
    t_field = time_s + field_time_offset

    # below a fifth of its corner the magnetometer's filter is a delay (4 ms for the Sensor Fish):
    # at a measured 35 rad/s the field it reads is 8 degrees behind the attitude at its sample
    mag_delay = group_delay_s(_bandwidth(recording, profile, "magnetometer"), profile.filter_order,
                              recording.sample_rate_hz * profile.oversample) if use_mag else 0.0

    par = _parameters(settings, inst, field, use_mag, mag_delay)

    # initial state
    still = _still_gyro_bias(time_s, gyro, flags, s0, settings, inst.gyro_n, recording.sample_rate_hz)
    gyro_bias0 = np.zeros(3) if still is None else np.array(still["bias_rad_s"])
    hard_iron = (_hard_iron(time_s, mag, mag_readable, s0, settings, par, recording.sample_rate_hz, memo)
                 if use_mag else None)
    accel_bias0 = np.zeros(3) if settings.accel_bias_prior is None else np.array(settings.accel_bias_prior, float)
    mag_bias0 = np.zeros(3) if hard_iron is None else np.array(hard_iron.bias_t)
    mag_scale0 = np.zeros(3) if hard_iron is None else np.array(hard_iron.scale_error)
    alignment = max(1, int(round(settings.alignment_s * recording.sample_rate_hz)))
    # the in-motion alignment carries each sample back by the gyro, which a clipped sample cannot
    # do (a probe thrown or spun up past the gyro's range from the moment of release: 115 deg off
    # on strong_shear released at its throw); held still until the release, the hold's means are
    # the attitude at release, with the specific force -g and no turn to carry
    from_hold = still is not None and np.any(flags[s0:s0 + alignment] & FLAG_GYRO_SATURATED)
    start, stop = _before_release(time_s, s0, settings.still_period_s) if from_hold else (s0, s0 + alignment)
    e0, flow_velocity = _initial_attitude(recording, field, release, t_field[s0], valid_acc, start, stop - start, earth,
                                          inst.gravity, use_mag, inst.lever_a, gyro_bias0, accel_bias0, mag_bias0,
                                          mag_scale0, np.zeros(3) if from_hold else None, mag_delay_s=mag_delay)
    start_velocity = flow_velocity if release_velocity is None else release_velocity
    if initial_quaternion is not None:
        e0 = np.asarray(initial_quaternion, dtype=float) / np.linalg.norm(initial_quaternion)
    elif not from_hold:
        # second pass: the flow accelerates the probe from the moment of release, so pair the
        # measured mean specific force with the model's mean over the same window
        window = t_field[s0] + np.array([0.0, alignment / recording.sample_rate_hz])
        state = np.concatenate([release, e0, rotation_matrix(e0) @ start_velocity, gyro[s0]])
        states, _ = model_only(model, field, state, window)
        if np.all(np.isfinite(states[-1])):
            v_end = rotation_matrix(np.ascontiguousarray(states[-1, 3:7])).T @ states[-1, 7:10]
            mean_acceleration = (v_end - start_velocity) / (window[1] - window[0])
            e0, _ = _initial_attitude(recording, field, release, t_field[s0], valid_acc, s0, alignment, earth,
                                      inst.gravity, use_mag, inst.lever_a, gyro_bias0, accel_bias0, mag_bias0,
                                      mag_scale0, mean_acceleration, mag_delay_s=mag_delay)
    nom0 = np.zeros(nav.NOM)
    nom0[nav.N_P:nav.N_P + 3] = release
    nom0[nav.N_E:nav.N_E + 4] = e0
    nom0[nav.N_V:nav.N_V + 3] = rotation_matrix(e0) @ start_velocity
    nom0[nav.N_BG:nav.N_BG + 3] = gyro_bias0
    nom0[nav.N_BA:nav.N_BA + 3] = accel_bias0
    nom0[nav.N_BM:nav.N_BM + 3] = mag_bias0
    nom0[nav.N_SM:nav.N_SM + 3] = mag_scale0
    sd = np.zeros(nav.NX)
    sd[nav.X_P:nav.X_P + 3] = release_sigma_m
    sd[nav.X_V:nav.X_V + 3] = settings.initial_velocity_sd if release_velocity is None else release_velocity_sigma_m_s
    sd[nav.X_TH:nav.X_TH + 3] = settings.initial_attitude_sd
    if not use_mag:
        sd[nav.X_TH + 2] = 1.0
    sd[nav.X_D:nav.X_D + 3] = settings.model_error_accel_sd
    sd[nav.X_BA:nav.X_BA + 3] = settings.accel_bias_sd
    sd[nav.X_BG:nav.X_BG + 3] = settings.gyro_bias_sd if still is None else still["sigma_rad_s"]
    sd[nav.X_SG:nav.X_SG + 3] = settings.gyro_scale_sd
    sd[nav.X_BP] = settings.pressure_bias_sd
    sd[nav.X_BM:nav.X_BM + 3] = settings.magnetometer_bias_sd if use_mag else 1e-9
    sd[nav.X_SM:nav.X_SM + 3] = settings.magnetometer_scale_sd if use_mag else 1e-9
    sd[nav.X_DV:nav.X_DV + 3] = settings.flow_error_sd
    P0 = np.diag(sd**2)
    if hard_iron is not None:
        mag_states = np.r_[nav.X_BM:nav.X_BM + 3, nav.X_SM:nav.X_SM + 3]
        P0[np.ix_(mag_states, mag_states)] = np.asarray(hard_iron.covariance)
    # the initial velocity is the model's flow at release, so its error is the flow error
    # there plus the slip: v = Q (V + dV) + slip, with the slip (initial_velocity_sd)
    # independent of dV; uncorrelated v and dV would start the filter with a slip of
    # sqrt(initial_velocity_sd^2 + flow_error_sd^2) that the accelerometer hardly sees
    # (drag is quadratic in a small slip). A velocity measured at release is independent of the
    # flow error instead, and the slip's prior is then that of both
    if release_velocity is None:
        Q0 = rotation_matrix(e0)
        flow_cov = P0[nav.X_DV:nav.X_DV + 3, nav.X_DV:nav.X_DV + 3]
        P0[nav.X_V:nav.X_V + 3, nav.X_V:nav.X_V + 3] += Q0 @ flow_cov @ Q0.T
        P0[nav.X_V:nav.X_V + 3, nav.X_DV:nav.X_DV + 3] = Q0 @ flow_cov
        P0[nav.X_DV:nav.X_DV + 3, nav.X_V:nav.X_V + 3] = (Q0 @ flow_cov).T

    fixes = sorted(([recovery] if recovery is not None else []) + list(waypoints), key=lambda f: f.time_s)
    epoch_time = time_s[s0 + M * np.arange(n_epochs + 1)]
    if not whole:
        fixes = [f for f in fixes if f.time_s <= epoch_time[-1]]
    # each fix at the epoch nearest its time (never the release's, which is the initial state),
    # compared there at its own time (run_filter)
    fix_epoch = np.array([max(1, int(np.argmin(np.abs(epoch_time - f.time_s)))) for f in fixes], dtype=np.int64)
    fix_offset = np.array([f.time_s for f in fixes], dtype=float) - epoch_time[fix_epoch]
    fix_position = np.array([f.position for f in fixes], dtype=float).reshape(-1, 3)
    fix_variance = np.array([f.sigma_m**2 for f in fixes], dtype=float)

    E = n_epochs
    out = _epoch_arrays(E)
    prepared = _time.perf_counter()

    impulse_dv, impulse_var = np.zeros((n_samples, 3)), np.zeros(n_samples)
    strikes = _StrikeImpulses(settings, body, model, field, impact_intervals, epoch_time, t_field, field_time_offset,
                              s0, M, impulse_dv, impulse_var, memo)

    def filter_pass(k_start, n, nom_start, P_start, arrays):
        return nav.run_filter(
            t_field, accel, gyro_filled, gyro_measured, pressure, mag, valid_acc, valid_p, valid_m, axial_acc, axial_mag,
            mag_spin_gain, impact, rate_var, force_var, impulse_dv, impulse_var,
            s0 + k_start * M, M, n, settings.jacobian_samples, nom_start, P_start, model, field, par,
            inst.lever_a, inst.lever_p, earth, fix_epoch - k_start, fix_position, fix_variance, fix_offset,
            arrays["nom_prior"], arrays["nom_post"], arrays["P_prior"], arrays["P_post"], arrays["Phi"],
            arrays["corrections"], arrays["nis"], arrays["log_det_S"], arrays["accepted"], arrays["model_ok"],
            arrays["omega_out"])

    def run(k_start, n, nom_start, P_start, arrays):
        """The filter over epochs k_start .. k_start + n into ``arrays`` (indexed from k_start),
        stopping before each strike whose impulse is still to be predicted (:class:`_StrikeImpulses`)."""
        def from_start(k, n_epochs, nom_k, P_k, views):
            return filter_pass(k_start + k, n_epochs, nom_k, P_k, views)

        local, nom, P = 0, nom_start, P_start
        for k_pre in strikes.pending(k_start, k_start + n):
            m = k_pre - k_start - local
            if m > 0:
                done = _run_resumed(from_start, arrays, local, m, nom, P)
                if done < m:
                    return local + done
                local += m
                nom, P = arrays["nom_post"][local].copy(), arrays["P_post"][local].copy()

            def trial(k, n_trial, nom=nom, P=P):
                scratch = _epoch_arrays(n_trial)
                filter_pass(k, n_trial, nom, P, scratch)  # run_filter copies its starting state
                return scratch["nis"][1:]

            omega = np.empty(3)
            nav.corrected_rate(gyro_filled[s0 + k_pre * M], gyro_measured[s0 + k_pre * M], nom, omega)
            strikes.predict(k_pre, nom, omega, P, trial)
        return local + _run_resumed(from_start, arrays, local, n - local, nom, P)

    def window_turn(k_start, n_window, posts, P_posts, force, field_b, force_valid, field_valid, spin_axis, field_delay):
        """The correction measured over epochs [k_start, k_start + n_window) from their posts
        (:func:`_window_alignment`) with its predicted sigma (:func:`_turn_sd_deg`), or None."""
        v_start, v_end = inertial_velocity(posts[:, nav.N_E:nav.N_E + 4], posts[:, nav.N_V:nav.N_V + 3])
        turn = _window_alignment(posts[0], t_field, force, field_b, gyro_filled, force_valid, field_valid,
                                 s0 + k_start * M, s0 + (k_start + n_window) * M, v_start, v_end, inst.lever_a,
                                 inst.gravity, earth, settings.realignment_min_force, gyro_measured, field_delay)
        if turn is not None:
            span_s = epoch_time[k_start + n_window] - epoch_time[k_start]
            turn["turn_sd_deg"] = _turn_sd_deg(posts, P_posts, span_s, inst.gravity, earth, spin_axis)
        return turn

    def turn_for(kb, n_window, scratch):
        return window_turn(kb, n_window, scratch["nom_post"][[0, -1]], scratch["P_post"][[0, -1]], accel, mag,
                           valid_acc, valid_m, None, mag_delay)

    def spin_turn_for(ka, kb):
        """(epoch, turn) measured over the last readable stretch of the spin in [ka, kb), or None."""
        found = None if spin is None else spin.window(s0, M, ka, kb, settings.realignment_window_epochs,
                                                      settings.realignment_min_epochs)
        if found is None:
            return None
        kw, n_window = found
        posts = out["nom_post"][[kw, kw + n_window]]
        force, field_b = spin.unfiltered(posts[0], t_field, gyro_filled, s0 + kw * M, s0 + (kw + n_window) * M,
                                         inst.lever_a, gyro_measured)
        turn = window_turn(kw, n_window, posts, out["P_post"][[kw, kw + n_window]], force, field_b, spin.valid_acc,
                           spin.valid_m, int(spin.axis[s0 + kw * M]), 0.0)  # unfiltered: no delay left
        return None if turn is None else (kw, dict(turn, during_spin=True))

    episodes = (_realignment_episodes(unknown_rate | filled | impact, unknown_rate, s0, M, E)
                if use_mag and settings.realignment else [])

    # the spin axis's readings are used only once the episode's attitude has been re-aligned: before,
    # the attitude can be off by anything and the linear update would put the axial residual
    # into the accelerometer's bias, which the re-alignment's window then reads the force with
    axial_acc, axial_mag = np.full(n_samples, -1, dtype=np.int64), np.full(n_samples, -1, dtype=np.int64)

    def use_axial(ka, kb):
        """Compare the spin axis in epochs [ka, kb); True if it has samples there."""
        span = slice(s0 + ka * M, s0 + kb * M)
        axial_acc[span], axial_mag[span] = spin_axis_acc[span], spin_axis_mag[span]
        return bool((axial_acc[span] >= 0).any() or (axial_mag[span] >= 0).any())

    def carry(ka, kb):
        """The attitude of epoch ka's post carried to epoch kb by the gyro alone."""
        return _gyro_carried(out["nom_post"][ka], gyro_filled, t_field, s0 + ka * M, s0 + kb * M, gyro_measured)[1][-1]

    completed, realignments = _filter_with_realignment(run, out, nom0, P0, E, episodes, turn_for, spin_turn_for,
                                                       carry, use_axial, settings)
    filtered_at = _time.perf_counter()
    K = completed + 1
    # a re-alignment replaced the post at its epoch: the smoother runs on each side of it alone
    # (the turn is no small correction the linear recursion could carry back through the impact)
    deltas, P_smooth = np.zeros((K, nav.NX)), np.zeros((K, nav.NX, nav.NX))
    cuts = sorted({d["epoch"] for d in realignments if d["applied"] and 0 < d["epoch"] < K})
    for lo, hi in zip([0] + cuts, cuts + [K]):
        deltas[lo:hi], P_smooth[lo:hi] = error_state_rts(out["P_post"][lo:hi], out["P_prior"][lo:hi],
                                                         out["Phi"][lo:hi - 1], out["corrections"][lo:hi])
    nom_smooth = nav.smooth_nominal(out["nom_post"][:K], deltas, K)
    _bridge_lost_attitude(nom_smooth, episodes, unknown_rate, gyro_filled, t_field, s0, M, gyro_measured)
    smoothed_at = _time.perf_counter()

    times = epoch_time[:K]
    filtered = _track(times, out["nom_post"][:K], out["P_post"][:K], out["omega_out"][:K])
    smoothed = _track(times, nom_smooth, P_smooth, out["omega_out"][:K])
    if baselines:
        sd_track, mo_track, mo_status = _baselines(model, field, time_s, t_field, accel, gyro, s0, M, K, nom0,
                                                   inst.gravity, out["omega_out"][0])
    else:
        empty = np.full((K, 3), np.nan)
        sd_track = mo_track = Track(times, empty, np.full((K, 4), np.nan), empty, empty)
        mo_status = "not run"
    done = _time.perf_counter()
    diagnostics = _diagnostics(settings, times, out, completed, E, impact_intervals, realignments, {
        "prepare": prepared - started, "filter": filtered_at - prepared, "smoother": smoothed_at - filtered_at,
        "baselines": done - smoothed_at,
    }, still, None if hard_iron is None else hard_iron.as_dict())
    diagnostics = dataclasses.replace(diagnostics, strike_impulses=strikes.predicted,
                                      log_likelihood=_log_likelihood(out, completed))
    return Reconstruction(smoothed=smoothed, filtered=filtered, strapdown=sd_track, model_only=mo_track,
                          model_only_status=mo_status, diagnostics=diagnostics, settings=settings), whole


def impulse_variance(changes, sd: float, error: str) -> np.ndarray:
    """Velocity variance (m^2/s^2, per axis) added at each sample of an impact episode for the
    uncertainty of the contact law's velocity changes ``changes`` (samples x 3, inertial).

    ``"independent"``: each sample's change is off by ``sd`` times its size, independently, so the
    episode's total variance is ``sd^2 sum |dv_i|^2``. ``"episode"``: the law errs once for the
    whole episode (from the state it starts at, known to centimetres, where which face of a blade
    meets the body turns on millimetres), so the errors of a scrape's many small impulses add up:
    the increments ``sd^2 (C_i^2 - C_(i-1)^2)``, ``C_i = sum_(j<=i) |dv_j|``, reach
    ``sd^2 (sum |dv_i|)^2``. A single blow (one sample) gets the same from both.
    """
    size = np.linalg.norm(np.asarray(changes, dtype=float), axis=1)
    if error == "independent":
        return sd**2 * size**2
    if error == "episode":
        return sd**2 * np.diff(np.cumsum(size) ** 2, prepend=0.0)
    raise ValueError(f"unknown strike impulse error {error!r}; expected one of {STRIKE_IMPULSE_ERRORS}")


class _StrikeImpulses:
    """The velocity changes of each detected impact episode, predicted from the filter's state before it.

    A strike's impulse clips the accelerometer (field_data: 2400 g against 200 g) and its
    velocity change, 3-15 m/s on the synthetic Kaplan strikes, relaxes to the flow's through
    drag within ~0.1 s: unmeasured, it leaves the filter ~0.2 m behind; a blade sliding along the
    probe then pushes it for another 0.1 s. The contact law the tracker resolves contacts with
    (restitution and Coulomb friction at the contact point, added mass included;
    :mod:`sensorfish.tracking.contact`) predicts both: impacts that overlap (within
    ``impact_padding_s``) are one episode; the filter's post at the last epoch before it is
    moved freely through the model to the episode's end, every closing contact on the way gets
    the tracker's impulse (:func:`sensorfish.tracking.kernel.contact_impulses`), and each
    velocity change goes on the nominal state at the sample where it acts.

    Which part of the body meets which face of a blade turns on millimetres, against the
    centimetre the position is known to. So the prediction is a hypothesis test: the law is run
    from the post and from the post moved by one sigma along each position axis, and each
    distinct result, and none, is run through the filter over the episode and ``strike_test_s``
    after it; the one whose innovations are smallest (sum of NIS, each capped; a specific force
    or pressure another hypothesis compared and this one could not counts as capped) is kept.
    All run with the same added variance, that of the law's changes from the post under the
    run's model of its error (:func:`impulse_variance`, ``strike_impulse_errors[0]``), so the
    filter's covariance is the same for each and their NIS compare; the impact's inflated process
    noise stays.
    """

    search_step_s = 2.5e-5  # a 40 m/s blade moves 1 mm in a step
    nis_cap = 25.0  # one outlier epoch must not decide

    def __init__(self, settings, body, model, field, intervals, epoch_time, t_field, field_time_offset, s0, M,
                 dv_out, var_out, memo):
        self.settings, self.model, self.field = settings, model, field
        self.memo = memo
        self.epoch_time, self.t_field, self.offset, self.s0, self.M = epoch_time, t_field, field_time_offset, s0, M
        self.dv_out, self.var_out = dv_out, var_out
        self.intervals = {}
        if settings.strike_impulses:
            # an impact that starts inside the padded span of the one before (a scrape after its
            # strike, a second blow of the same blade) is part of its episode: the law follows the
            # episode's contacts from one state, and searching again from before the first would
            # find that contact twice
            episodes = []
            for t_start, t_end in sorted(intervals):
                if episodes and t_start - settings.impact_padding_s <= episodes[-1][1] + settings.impact_padding_s:
                    episodes[-1][1] = max(episodes[-1][1], t_end)
                else:
                    episodes.append([t_start, t_end])
            for t_start, t_end in episodes:
                k_pre = int(np.searchsorted(epoch_time, t_start - settings.impact_padding_s, side="right")) - 1
                if k_pre >= 0 and k_pre not in self.intervals:
                    self.intervals[k_pre] = (t_start, t_end)
        self.probes = body_probes(body.shape, body.length, body.diameter) if self.intervals else None
        self.done = set()
        self.predicted = []

    def pending(self, k_from, k_to):
        """The epochs in [k_from, k_to) before an impact whose impulse is still to be predicted."""
        return [k for k in sorted(self.intervals) if k_from <= k < k_to and k not in self.done]

    def _contacts(self, state, i0, i1):
        """(first contact time, velocity changes per sample of [i0, i1)) from ``state`` at sample i0.

        The search is deterministic, and the runs of one reconstruction (the models of the law's
        error, whose filters agree up to the first episode) often start it from the same bits, so
        its results are kept in ``memo`` by every input that a run can change.
        """
        key = (state.tobytes(), i0, i1, self.settings.contact_restitution, self.settings.contact_friction)
        if key not in self.memo:
            dv = np.zeros((i1 - i0, 3))
            first = contact_impulses(self.model, self.field, self.probes, state, self.t_field[i0],
                                     self.t_field[i1 - 1], self.search_step_s, self.settings.contact_restitution,
                                     self.settings.contact_friction, self.t_field[i0:i1], dv)
            self.memo[key] = (first, dv)
        first, dv = self.memo[key]
        return first, dv.copy()

    def predict(self, k_pre, nom, omega, P, trial):
        """Decide the impulses of the impact episode after epoch ``k_pre`` (post ``nom``, ``P``, rate ``omega``).

        ``trial(k_pre, n)`` runs the filter over ``n`` epochs from ``k_pre`` with the impulse
        arrays as they are and returns the NIS of its updates (n x groups, NaN: none).
        """
        self.done.add(k_pre)
        t_start, t_end = self.intervals[k_pre]
        i0 = self.s0 + k_pre * self.M
        i1 = min(int(np.searchsorted(self.t_field, t_end + self.offset + self.settings.impact_padding_s)) + 1,
                 self.t_field.shape[0] - 1)
        state = np.concatenate([nom[nav.N_P:nav.N_P + 3], nom[nav.N_E:nav.N_E + 4], nom[nav.N_V:nav.N_V + 3], omega])
        sigma = np.sqrt(np.maximum(np.diag(P)[nav.X_P:nav.X_P + 3], 0.0))
        candidates = []
        for axis, sign in [(0, 0.0)] + [(a, s) for a in range(3) for s in (-1.0, 1.0)]:
            moved = state.copy()
            moved[axis] += sign * sigma[axis]
            first, dv = self._contacts(moved, i0, i1)
            if np.isfinite(first) and not any(np.allclose(dv, c[1], atol=0.05) for c in candidates):
                candidates.append((first, dv))
        record = {"impact_start_s": t_start, "candidates": len(candidates), "applied": False}
        if not candidates:
            self.predicted.append(record)
            return
        # the same added variance for every hypothesis: the first candidate's (the law from the post
        # itself where that found a contact)
        variance = impulse_variance(candidates[0][1], self.settings.strike_impulse_sd,
                                    self.settings.strike_impulse_errors[0])
        record["impulse_samples"] = int(np.count_nonzero(variance))
        n = int(np.searchsorted(self.epoch_time, t_end + self.settings.strike_test_s)) - k_pre
        n = max(1, min(n, self.epoch_time.shape[0] - 1 - k_pre))
        self.var_out[i0:i1] += variance
        scores = []
        for hypothesis in [None] + candidates:
            if hypothesis is not None:
                self.dv_out[i0:i1] += hypothesis[1]
            scores.append(trial(k_pre, n))
            if hypothesis is not None:
                self.dv_out[i0:i1] -= hypothesis[1]
        # a measurement one hypothesis has and another lacks (the estimate left the field, so
        # the model's force or the field's pressure was not compared) counts as a capped outlier:
        # otherwise leaving the field would be the way to the smallest innovations
        compared = np.any([np.isfinite(nis) for nis in scores], axis=0)
        compared[:, [g for g in range(nav.N_GROUPS) if g not in (nav.GROUP_ACCEL, nav.GROUP_PRESSURE)]] = False
        scores = [float(np.where(compared, np.nan_to_num(nis, nan=self.nis_cap),
                                 np.nan_to_num(nis, nan=0.0)).clip(max=self.nis_cap).sum()) for nis in scores]
        best = int(np.argmin(scores))
        record.update(scores=[float(x) for x in scores], chosen=best)
        if best > 0:
            first, dv = candidates[best - 1]
            self.dv_out[i0:i1] += dv
            record.update(applied=True, contact_time_s=float(first - self.offset),
                          velocity_change_m_s=[float(x) for x in dv.sum(axis=0)])
        self.predicted.append(record)


def _clipped_gyro(recording, gyro, flags, use_mag, profile):
    """Gyro with clipped axes reconstructed from the magnetometer where it can be (saturation.py).

    Returns ``(rates, filled, unknown, spin_hz)``: the rates, the (n x 3) mask of the axes
    replaced, the samples with an axis at full scale that was not replaced (or flagged saturated),
    whose rate beyond full scale nothing measured, and the spin frequency the fill read at each
    filled sample (inf elsewhere). A blade strike's impulse clips the two short axes for a few
    milliseconds inside the long axis's spin: those samples are both.
    """
    meta = recording.metadata
    span = _metadata_vector(meta, "gyroscope_range_si", 2)
    full_scale = float(np.max(np.abs(span))) if span is not None else profile.gyroscope.range_max
    clipped = clipped_axes(gyro, full_scale)
    flagged = (flags & FLAG_GYRO_SATURATED) != 0
    spin_hz = np.full(gyro.shape[0], np.inf)
    if not (use_mag and clipped.any()):
        return gyro, np.zeros(gyro.shape, dtype=bool), clipped.any(axis=1) | flagged, spin_hz
    rates, filled = fill_clipped_rates(recording.time_s, gyro, clipped, recording.magnetometer,
                                       _bandwidth(recording, profile, "magnetometer"), profile.filter_order,
                                       recording.sample_rate_hz * profile.oversample,
                                       gyro_bandwidth_hz=_bandwidth(recording, profile, "gyroscope"),
                                       spin_hz_out=spin_hz)
    unknown = (clipped & ~filled).any(axis=1) | (flagged & ~filled.any(axis=1))
    return np.ascontiguousarray(rates), filled, unknown, spin_hz


def _bandwidth(recording, profile, sensor):
    """A sensor's anti-alias bandwidth (Hz): the recording's metadata, else the device profile's."""
    return float(recording.metadata.get(f"{sensor}_bandwidth_hz", getattr(profile, sensor).bandwidth_hz))


def _gauss_markov_intensity(sd: float, time_s: float) -> float:
    """White-noise intensity ``2 sd^2 / tau`` that drives a first-order Gauss-Markov process
    ``x' = -x / tau + w`` to the steady-state standard deviation ``sd`` (its stationary variance is
    ``q tau / 2``; docs/reconstruction.md, "Settings")."""
    return 2.0 * sd**2 / time_s


def _parameters(settings: FilterSettings, inst: _Instrument, field, use_mag: bool, mag_delay_s: float) -> np.ndarray:
    par = np.zeros(nav.PAR_SIZE)
    tau = settings.model_error_time_s
    par[nav.PAR_TAU_D] = tau
    par[nav.PAR_Q_D] = _gauss_markov_intensity(settings.model_error_accel_sd, tau)
    par[nav.PAR_Q_D_IMPACT] = _gauss_markov_intensity(settings.impact_accel_sd, tau)
    par[nav.PAR_Q_D_OUTSIDE] = _gauss_markov_intensity(settings.outside_accel_sd, tau)
    par[nav.PAR_Q_GYRO] = 0.5 * inst.gyro_n**2
    par[nav.PAR_IMPACT_GYRO] = settings.impact_gyro_inflation
    par[nav.PAR_Q_BA] = settings.accel_bias_walk**2
    par[nav.PAR_Q_BG] = settings.gyro_bias_walk**2
    par[nav.PAR_Q_SG] = 1e-8
    par[nav.PAR_Q_SM] = 1e-8
    par[nav.PAR_Q_BP] = settings.pressure_bias_walk**2
    par[nav.PAR_Q_BM] = 1e-16
    par[nav.PAR_Q_POS] = 1e-8
    par[nav.PAR_Q_VEL] = settings.velocity_noise_psd
    par[nav.PAR_TAU_V] = settings.flow_error_time_s
    par[nav.PAR_Q_V] = _gauss_markov_intensity(settings.flow_error_sd, settings.flow_error_time_s)
    par[nav.PAR_ACC_N2] = inst.acc_n**2
    par[nav.PAR_ACC_LSB_VAR] = inst.acc_lsb**2 / 12.0
    par[nav.PAR_ACC_FLOOR_VAR] = settings.accel_floor_sd**2
    par[nav.PAR_ACC_GAIN_VAR] = settings.accel_gain_error_sd**2
    par[nav.PAR_P_N2] = inst.pressure_n**2
    par[nav.PAR_P_LSB_VAR] = inst.pressure_lsb**2 / 12.0
    par[nav.PAR_P_MODEL_VAR] = settings.pressure_model_sd**2
    par[nav.PAR_M_N2] = inst.mag_n**2
    par[nav.PAR_M_LSB_VAR] = inst.mag_lsb**2 / 12.0
    par[nav.PAR_M_FLOOR_VAR] = settings.magnetometer_floor_sd**2
    gate = settings.gate_probability
    par[nav.PAR_GATE_3] = 0.0 if gate >= 1.0 else stats.chi2.ppf(gate, 3)
    par[nav.PAR_GATE_1] = 0.0 if gate >= 1.0 else stats.chi2.ppf(gate, 1)
    par[nav.PAR_GATE_2] = 0.0 if gate >= 1.0 else stats.chi2.ppf(gate, 2)
    par[nav.PAR_RHO_G] = inst.rho * float(np.linalg.norm(inst.gravity))
    par[nav.PAR_SURFACE_Z] = inst.surface_z
    par[nav.PAR_P_ATM] = inst.p_atm
    par[nav.PAR_FIELD_PRESSURE] = 1.0 if _field_has_pressure(field) else 0.0
    par[nav.PAR_USE_MAG] = 1.0 if use_mag else 0.0
    par[nav.PAR_MIN_VALID] = settings.min_valid_fraction
    par[nav.PAR_MAG_EVERY] = settings.magnetometer_every
    par[nav.PAR_SOLID_VAR] = settings.solid_constraint_sd**2
    par[nav.PAR_MAG_DELAY] = mag_delay_s
    return par


def _track(times, nominal, covariance, omega) -> Track:
    index9 = np.r_[nav.X_P:nav.X_P + 3, nav.X_V:nav.X_V + 3, nav.X_TH:nav.X_TH + 3]
    # the filter's velocity error is inertial (in body axes, navigation._keep_inertial_velocity);
    # the track reports the body-velocity error: dv_body = dv + [v x] dphi
    T = np.tile(np.eye(9), (len(times), 1, 1))
    v = nominal[:, nav.N_V:nav.N_V + 3]
    T[:, 3, 7], T[:, 3, 8] = -v[:, 2], v[:, 1]
    T[:, 4, 6], T[:, 4, 8] = v[:, 2], -v[:, 0]
    T[:, 5, 6], T[:, 5, 7] = -v[:, 1], v[:, 0]
    covariance9 = np.einsum("nij,njk,nlk->nil", T, covariance[:, index9][:, :, index9], T)
    variance = np.einsum("nii->ni", covariance).copy()
    variance[:, nav.X_V:nav.X_V + 3] = np.einsum("nii->ni", covariance9)[:, 3:6]
    return Track(
        time_s=times,
        position=nominal[:, nav.N_P:nav.N_P + 3].copy(),
        quaternion=nominal[:, nav.N_E:nav.N_E + 4].copy(),
        velocity_body=nominal[:, nav.N_V:nav.N_V + 3].copy(),
        omega_body=omega.copy(),
        covariance9=covariance9,
        variance=variance,
        biases=nominal[:, nav.N_D:].copy(),
    )


def _baselines(model, field, time_s, t_field, accel, gyro, s0, M, K, nom0, gravity, omega0):
    index = s0 + M * np.arange(K)
    e0 = nom0[nav.N_E:nav.N_E + 4]
    v_body0 = nom0[nav.N_V:nav.N_V + 3]
    v_inertial0 = rotation_matrix(e0).T @ v_body0
    pos, quat, vel = strapdown(time_s, accel, gyro, s0, index, nom0[nav.N_P:nav.N_P + 3], e0, v_inertial0, gravity)
    v_body = np.array([rotation_matrix(np.ascontiguousarray(q)) @ v if np.all(np.isfinite(q)) else np.full(3, np.nan)
                       for q, v in zip(quat, vel)])
    sd_track = Track(time_s[index], pos, quat, v_body, gyro[index].copy())
    state0 = np.concatenate([nom0[nav.N_P:nav.N_P + 3], e0, v_body0, omega0])
    states, status = model_only(model, field, state0, t_field[index])
    mo_track = Track(time_s[index], states[:, 0:3], states[:, 3:7], states[:, 7:10], states[:, 10:13])
    return sd_track, mo_track, status


def _windows(times, values, window):
    """Mean of ``values`` (NaN ignored) in consecutive windows of ``window`` seconds."""
    edges = np.arange(times[0], times[-1] + window, window)
    out = []
    for lo, hi in zip(edges[:-1], edges[1:]):
        sel = (times >= lo) & (times < hi)
        chunk = values[sel]
        chunk = chunk[np.isfinite(chunk)]
        out.append((lo, hi, float(chunk.mean()) if chunk.size else np.nan, int(chunk.size)))
    return out


def _realignment_episodes(lost, unknown_rate, s0, M, n_epochs):
    """(k_lost, ka, kb, k_next) for each run of samples whose body rate or specific force was
    not measured (a clipped gyro, a spin read from the magnetometer, an impact).

    ``kb`` is the first epoch whose samples all follow the run (the accelerometer and the
    magnetometer are compared with the model again), ``ka`` the first after the run's last
    sample of unknown rate (where the attitude was lost; ``kb`` if it has none), ``k_lost``
    the last before its first such sample (``ka`` if it has none), ``k_next`` the last epoch
    before the next run starts.
    """
    found = runs(lost[s0:])
    episodes = []
    for index, (start, stop) in enumerate(found):
        kb = -(-int(stop) // M) + 1
        if kb >= n_epochs:
            break
        unknown = np.flatnonzero(unknown_rate[s0 + start:s0 + stop])
        ka = -(-(int(start) + int(unknown[-1]) + 1) // M) if unknown.size else kb
        k_lost = (int(start) + int(unknown[0])) // M if unknown.size else ka
        next_lost = int(found[index + 1][0]) if index + 1 < len(found) else n_epochs * M
        if episodes and ka <= episodes[-1][2]:
            continue
        episodes.append((k_lost, ka, kb, next_lost // M))
    return episodes


def _filter_with_realignment(run, out, nom0, P0, n_epochs, episodes, turn_for, spin_turn_for, carry, use_axial,
                             settings):
    """Forward pass, re-aligned after each episode of lost attitude (``episodes`` from
    :func:`_realignment_episodes`).

    After a strike the attitude can be off by anything. The magnetometer fixes two of its three
    degrees of freedom again; the third, a turn about the Earth's field, it cannot see (the
    field is the same in body axes for every such turn), and the linearised filter keeps
    whatever turn it has with a covariance that no longer admits the truth. ``turn_for``
    measures the whole correction over the epochs after ``kb`` (:func:`_window_alignment`);
    composed with the gyro-carried attitude (``carry``), it is applied to the state at ``ka``
    (just after the rate was lost) and the pass runs again from there, so the spin between
    ``ka`` and ``kb`` carries it too: a fixed inertial rotation commutes with the gyro's
    body-axes propagation. ``use_axial(ka, kb)`` then adds the spin axis's readings over the
    episode (``run_filter``'s ``spin_axis_*``); where it has any, the pass runs again from ``ka``
    even when no turn is applied. ``spin_turn_for(ka, kb)`` measures the correction instead over
    the readable end of the spin before ``kb`` (:class:`_Spin`: a bias across the spin axis
    averages out there); the window whose predicted sigma (:func:`_turn_sd_deg`) is the smaller is
    used. Returns (epochs completed, one record per measured correction).
    """
    k, nom, P = 0, nom0, P0
    decisions = []
    psi = np.empty(3)
    for _, ka, kb, k_next in episodes:
        if ka < k:
            continue
        done = _run_resumed(run, out, k, kb - k, nom, P)
        if done < kb - k:
            return k + done, decisions
        turn, k_measured = None, kb
        n_window = min(settings.realignment_window_epochs, k_next - kb)
        if n_window >= settings.realignment_min_epochs:
            scratch = _epoch_arrays(n_window)
            if run(kb, n_window, out["nom_post"][kb].copy(), out["P_post"][kb].copy(), scratch) == n_window:
                turn = turn_for(kb, n_window, scratch)
        during_spin = spin_turn_for(ka, kb)
        if during_spin is not None and (turn is None or during_spin[1]["turn_sd_deg"] < turn["turn_sd_deg"]):
            k_measured, turn = during_spin
        if turn is not None:
            # the whole correction at the window's start (after kb: the magnetometer's update there and
            # the window's), as one inertial rotation D (C -> C D); carried back to ka by the gyro it
            # is the same D
            C_post = rotation_matrix(np.ascontiguousarray(out["nom_post"][k_measured, nav.N_E:nav.N_E + 4]))
            C_carried = carry(ka, k_measured)
            D = C_carried.T @ C_post @ turn.pop("D")
            rotation_vector_from_matrix(D, psi)
            angle = float(np.degrees(np.linalg.norm(psi)))
            applied = angle >= settings.realignment_min_turn_deg
            decisions.append({"epoch": int(ka), "measured_from_epoch": int(k_measured), "applied": applied,
                              "correction_deg": angle, **turn})
            if applied:
                nom, P = _turned(out["nom_post"][ka], out["P_post"][ka], D, settings.realignment_sd)
                out["nom_post"][ka] = nom
                out["P_post"][ka] = P
                use_axial(ka, kb)
                k = ka
                continue
        if use_axial(ka, kb):
            k, nom, P = ka, out["nom_post"][ka].copy(), out["P_post"][ka].copy()
            continue
        k, nom, P = kb, out["nom_post"][kb].copy(), out["P_post"][kb].copy()
    done = _run_resumed(run, out, k, n_epochs - k, nom, P)
    return k + done, decisions


def _bridge_lost_attitude(nominal, episodes, unknown_rate, gyro, time, s0, M, measured=None):
    """The smoothed attitudes through each run of unknown body rate (``episodes`` from
    :func:`_realignment_episodes`), in place.

    While the rate is beyond what anything measured (a strike's spin-up: ~10 ms at hundreds of
    rad/s) the filter turns the attitude by the clipped rates and can end tens of degrees off;
    the re-alignment puts the attitude right after it (``ka``) and the smoother runs on each
    side alone, so nothing carries that back. Here each epoch between ``k_lost`` and ``ka`` is
    the attitude at ``k_lost`` carried by the gyro, turned (about a fixed inertial axis, by the
    share of the run's unknown-rate samples already past) by the rotation that takes the
    carried attitude at ``ka`` onto the smoothed one there: the rate nothing measured is taken
    to have acted evenly over the samples that did not measure it. The inertial velocity is
    kept; the covariance is the smoother's, which has the impact's inflated rate noise.
    """
    n_epochs = nominal.shape[0]
    for k_lost, ka, _, _ in episodes:
        if ka >= n_epochs or ka - k_lost < 2:
            continue
        s_start, s_end = s0 + k_lost * M, s0 + ka * M
        _, carried = _gyro_carried(nominal[k_lost], gyro, time, s_start, s_end, measured)
        C_end = rotation_matrix(np.ascontiguousarray(nominal[ka, nav.N_E:nav.N_E + 4]))
        # scipy's logarithm, not attitude.rotation_vector_from_matrix: a spin-up's rotation nothing
        # measured can reach 180 degrees, where the latter divides by sin(angle)
        psi = Rotation.from_matrix(carried[-1].T @ C_end).as_rotvec()
        unknown = np.cumsum(unknown_rate[s_start:s_end])
        for k in range(k_lost + 1, ka):
            j = (k - k_lost) * M
            before = nominal[k, nav.N_E:nav.N_E + 4].copy()
            turn = Rotation.from_rotvec(unknown[j - 1] / unknown[-1] * psi).as_matrix()
            nominal[k, nav.N_E:nav.N_E + 4] = quaternion_from_matrix(carried[j] @ turn)
            nav._keep_inertial_velocity(before, nominal[k])


def _turn_sd_deg(posts, P_posts, span_s, gravity, earth, spin_axis):
    """Predicted 1-sigma (deg) of a window's turn about the Earth's field: the window's expected
    specific force ``(v_end - v_start) / T - g`` is uncertain by the end velocities' errors over T,
    and its measured mean by the accelerometer bias (across the spin axis ``spin_axis`` a bias
    turns with the body and averages out; ``None``: no spin, all of it); only the part normal to
    both the field and the force's own normal component turns the TRIAD, by that over the force's
    normal component."""
    covariance = np.zeros((3, 3))
    for j in range(2):
        # the velocity error is held in the nominal body axes (navigation._keep_inertial_velocity)
        C = rotation_matrix(np.ascontiguousarray(posts[j, nav.N_E:nav.N_E + 4]))
        covariance += C.T @ P_posts[j][nav.X_V:nav.X_V + 3, nav.X_V:nav.X_V + 3] @ C / span_s**2
    v = inertial_velocity(posts[:, nav.N_E:nav.N_E + 4], posts[:, nav.N_V:nav.N_V + 3])
    C = rotation_matrix(np.ascontiguousarray(posts[0, nav.N_E:nav.N_E + 4]))
    bias = P_posts[0][nav.X_BA:nav.X_BA + 3, nav.X_BA:nav.X_BA + 3]
    if spin_axis is not None:
        keep = np.zeros((3, 3))
        keep[spin_axis, spin_axis] = 1.0
        bias = keep @ bias @ keep
    covariance += C.T @ bias @ C
    field = earth / np.linalg.norm(earth)
    force = (v[1] - v[0]) / span_s - gravity
    normal = force - (force @ field) * field
    across = np.cross(field, normal)
    return float(np.degrees(np.sqrt(across @ covariance @ across) / (np.linalg.norm(normal) ** 2)))


class _Spin:
    """The readable part of a spin past the gyro's full scale, for measuring the re-alignment during it.

    Spinning about its long axis, a body-fixed error (the accelerometer's and magnetometer's
    biases across the axis, the lever arm's centripetal term) turns with the body and its mean
    over whole turns in the gyro-carried frame vanishes, where after the spin the accelerometer
    bias's component normal to the Earth's field turns the window's TRIAD by ~8 deg per 0.5 m/s^2
    (benchmarks/RESULTS.md, round 10). The vectors fixed in inertial axes (gravity and the flow's
    acceleration, the Earth's field) turn in body axes at the spin frequency, and each sensor's
    anti-alias filter lags them (the magnetometer's 100 Hz four-pole filter by 15 deg at 10 Hz):
    the transverse pair of each is divided by its filter's response at the spin frequency (the
    one the fill read from the magnetometer's angle, :func:`saturation.fill_clipped_rates`) before
    the window's means. Only samples whose turning field the magnetometer's filter passes nearly
    whole are used (:func:`saturation.passes_whole`): the division at one frequency holds for a
    steady spin alone.
    """

    def __init__(self, recording, profile, accel, mag, axis, spin_hz, valid_acc, valid_m):
        self.order = profile.filter_order
        self.filter_rate = recording.sample_rate_hz * profile.oversample
        self.bandwidth_acc = _bandwidth(recording, profile, "accelerometer")
        self.bandwidth_mag = _bandwidth(recording, profile, "magnetometer")
        self.accel, self.mag, self.axis, self.spin_hz = accel, mag, axis, spin_hz
        self.valid_acc, self.valid_m = valid_acc, valid_m
        self.readable = (axis >= 0) & passes_whole(spin_hz, self.bandwidth_mag)

    def window(self, s0, M, ka, kb, n_max, n_min):
        """(kw, n): the last ``n_max`` epochs (or fewer) of the last run of at least ``n_min`` epoch
        intervals in [ka, kb) whose samples all spin readably about one axis; None if there is none."""
        usable = [self.readable[s0 + k * M:s0 + (k + 1) * M + 1].all()
                  and np.unique(self.axis[s0 + k * M:s0 + (k + 1) * M + 1]).size == 1 for k in range(ka, kb)]
        for start, stop in reversed(runs(usable)):
            if stop - start >= n_min:
                n = min(n_max, stop - start)
                return ka + stop - n, n
        return None

    def unfiltered(self, nom, time, gyro, s_start, s_end, lever, measured=None):
        """Copies of the accelerometer and magnetometer with the transverse pairs of samples
        [s_start, s_end] divided by their filters' responses at the spin frequency; the static part
        in body axes (the lever arm's term from the gyro, ``nom``'s magnetometer bias) is not turned."""
        force, field_b = self.accel.copy(), self.mag.copy()
        rates = _corrected_rates(nom, gyro, s_start, s_end, measured)
        static_acc = _lever_terms(rates, time, s_start, lever)
        static_mag = np.tile(nom[nav.N_BM:nav.N_BM + 3], (s_end + 1 - s_start, 1))
        span = slice(s_start, s_end + 1)
        a = self.axis[s_start:s_end + 1]
        for values, static, bandwidth in ((force, static_acc, self.bandwidth_acc),
                                          (field_b, static_mag, self.bandwidth_mag)):
            block = values[span]
            for axis in np.unique(a[a >= 0]):
                rows = np.flatnonzero(a == axis)
                b, c = (axis + 1) % 3, (axis + 2) % 3
                pair = (block[rows, b] - static[rows, b]) + 1j * (block[rows, c] - static[rows, c])
                pair = pair / lowpass_response(self.spin_hz[s_start + rows], bandwidth, self.order, self.filter_rate)
                block[rows, b] = pair.real + static[rows, b]
                block[rows, c] = pair.imag + static[rows, c]
            values[span] = block
        return force, field_b


def _window_alignment(nom, time, accel, mag, gyro, valid_acc, valid_m, s_start, s_end, v_start, v_end, lever,
                      gravity, earth, min_force, measured=None, mag_delay_s=0.0):
    """The attitude correction D (true C = C D, C inertial -> body) measured over the samples
    ``[s_start, s_end)``: a TRIAD of window means, the magnetometer primary.

    The attitude is carried from ``nom`` by the gyro alone, so every sample's vectors reach
    the same (wrong) inertial frame: ``mean(C^T (b - b_m)) = D B`` and, for the specific force
    less the accelerometer bias and the lever arm's ``w x (w x r) + w' x r``,
    ``mean(C^T f) = D ((v_end - v_start) / T - g)``, whatever the flow did in between (T the
    span). Unlike one epoch's TRIAD, this needs no model of the acceleration within the window.
    Where the force normal to the field (measured or expected) is under ``min_force`` (m/s^2)
    the turn about the field is undefined and None is returned.
    """
    measured_force, measured_field, n_force, n_field = _carried_means(nom, time, accel, mag, gyro, valid_acc, valid_m,
                                                                      s_start, s_end, lever, measured, mag_delay_s)
    if n_force < 2 or n_field < 2:
        return None
    expected_force = (v_end - v_start) / (time[s_end] - time[s_start]) - gravity
    earth_unit = earth / np.linalg.norm(earth)
    normal = [float(np.linalg.norm(np.cross(f, u))) for f, u in ((measured_force, measured_field / np.linalg.norm(
        measured_field)), (expected_force, earth_unit))]
    if min(normal) < min_force:
        return None
    D = rotation_matrix(triad(measured_field, measured_force, earth, expected_force))
    return {"D": D, "force_normal_measured": normal[0], "force_normal_expected": normal[1]}


def _carried_means(nom, time, accel, mag, gyro, valid_acc, valid_m, s_start, s_end, lever, measured=None,
                   mag_delay_s=0.0):
    """Means over the samples ``[s_start, s_end)`` of the specific force and the magnetic field,
    each sample carried by the gyro to the frame in which ``nom``'s attitude holds (see
    :func:`_gyro_carried`): ``C^T (f - b_a - w x (w x r) - w' x r)`` and ``C^T (b - b_m)``,
    with ``nom``'s biases and the accelerometer at ``lever`` (body axes; ``w'`` by central
    differences); a field read ``mag_delay_s`` late is first turned to its sample's attitude
    (:func:`navigation.filter_delay_turn`). Returns (force mean, field mean, force count, field
    count); a mean with no valid sample is NaN."""
    accel_bias = nom[nav.N_BA:nav.N_BA + 3]
    mag_bias = nom[nav.N_BM:nav.N_BM + 3]
    mag_gain = 1.0 + nom[nav.N_SM:nav.N_SM + 3]
    rates, attitudes = _gyro_carried(nom, gyro, time, s_start, s_end, measured)
    lever_terms = _lever_terms(rates, time, s_start, lever)
    force_sum, field_sum = np.zeros(3), np.zeros(3)
    delay_turn = np.eye(3)
    n_force = n_field = 0
    for i in range(s_start, s_end):
        C = attitudes[i - s_start]
        if valid_acc[i]:
            force_sum += C.T @ (accel[i] - accel_bias - lever_terms[i - s_start])
            n_force += 1
        if valid_m[i]:
            nav.filter_delay_turn(rates[i - s_start], mag_delay_s, delay_turn)
            field_sum += C.T @ (delay_turn.T @ ((mag[i] - mag_bias) / mag_gain))
            n_field += 1
    with np.errstate(invalid="ignore", divide="ignore"):
        return force_sum / n_force, field_sum / n_field, n_force, n_field


def _lever_terms(rates, time, s_start, lever):
    """The specific force at ``lever`` (body axes) of a body whose origin does not accelerate,
    ``w x (w x r) + w' x r``, for each row of ``rates`` (the samples from ``s_start``; ``w'`` by
    central differences, one-sided at the ends)."""
    n = rates.shape[0]
    zero = np.zeros(3)
    terms = np.empty((n, 3))
    for j in range(n):
        lo, hi = max(j - 1, 0), min(j + 1, n - 1)
        w_dot = (rates[hi] - rates[lo]) / (time[s_start + hi] - time[s_start + lo])
        specific_force_into(zero, rates[j], zero, w_dot, lever, zero, terms[j])
    return terms


def _corrected_rates(nom, gyro, s_start, s_end, measured=None):
    """Body rates of samples s_start .. s_end, corrected by ``nom``'s gyro bias and scale where
    ``measured`` (n x 3; None: every axis) says the gyro read them (:func:`navigation.corrected_rate`)."""
    rates = np.empty((s_end + 1 - s_start, 3))
    every = np.ones(3, dtype=np.bool_)
    for i in range(s_start, s_end + 1):
        nav.corrected_rate(gyro[i], every if measured is None else measured[i], nom, rates[i - s_start])
    return rates


def _gyro_carried(nom, gyro, time, s_start, s_end, measured=None):
    """Body rates (:func:`_corrected_rates`) and the attitude matrices carried from ``nom`` by them
    alone (the filter's exact rotation step), at samples s_start .. s_end."""
    rates = _corrected_rates(nom, gyro, s_start, s_end, measured)
    attitudes = np.empty((s_end + 1 - s_start, 3, 3))
    e = np.ascontiguousarray(nom[nav.N_E:nav.N_E + 4]).copy()
    e_next = np.empty(4)
    for i in range(s_start, s_end + 1):
        attitudes[i - s_start] = rotation_matrix(e)
        if i < s_end:
            step = 0.5 * (rates[i - s_start] + rates[i + 1 - s_start]) * (time[i + 1] - time[i])
            rotate_body(e, np.ascontiguousarray(step), e_next)
            e[:] = e_next
    return rates, attitudes


def _run_resumed(run, out, k, n, nom, P):
    """``run`` from epoch k on the output arrays, keeping what an earlier segment wrote at k."""
    views = {key: value[k:] for key, value in out.items()}
    if k == 0:
        return run(k, n, nom, P, views)
    kept = {key: out[key][k].copy() for key in ("nom_prior", "P_prior", "nis", "log_det_S", "accepted", "model_ok")}
    done = run(k, n, np.ascontiguousarray(nom), np.ascontiguousarray(P), views)
    for key, value in kept.items():
        out[key][k] = value
    return done


def _disturbance_level(rec: Reconstruction) -> float:
    """RMS per axis of the smoothed disturbance ``d`` with its variance, outside the impacts (m/s^2).

    ``E[d^2]`` under the smoother is the expectation-maximisation estimate of ``d``'s variance
    (Shumway & Stoffer 1982); the accelerometer observes ``d`` closely, so it is the level the
    data ask for whatever the prior. A run whose level exceeds its own ``model_error_accel_sd``
    is under-noised by its own estimate and is not chosen (:func:`reconstruct`): the likelihood
    of the innovations alone prefers such runs where a CFD error drives ``d`` (RESULTS.md, round
    17). Impacts, where ``d``'s noise is inflated by design, are left out with the span after each
    over which their hypotheses are compared (``strike_test_s``).
    """
    s, settings = rec.smoothed, rec.settings
    d = s.biases[:, :3]  # Track.biases starts with d
    energy = np.sum(d**2 + s.variance[:, nav.X_D:nav.X_D + 3], axis=1) / 3.0
    keep = ~_interval_mask(s.time_s, [(a, b + settings.strike_test_s) for a, b in rec.diagnostics.impact_intervals],
                           settings.impact_padding_s)
    return float(np.sqrt(np.mean(energy[keep]))) if keep.any() else float("nan")


def _log_likelihood(out, completed) -> float:
    """Sum of the log-likelihoods of the forward pass's innovations (:func:`kalman.innovation_log_likelihood`).

    Gated-out innovations count in full: capped at the gate, a run whose innovations a too small
    covariance gates out would score well for its small ``log det S`` (measured: the quarter of
    the model error that diverged on four of twelve passages with a CFD error scored above the
    default). The solid constraint is left out: it is applied only where the state puts the
    probe inside a solid, so it is not the same data for every model.
    """
    nis = out["nis"][1:completed + 1]
    log_det = out["log_det_S"][1:completed + 1]
    total = 0.0
    for g in range(nav.N_GROUPS):
        if g == nav.GROUP_SOLID:
            continue
        used = np.isfinite(nis[:, g]) & np.isfinite(log_det[:, g])
        total += float(np.sum(innovation_log_likelihood(nis[used, g], log_det[used, g], nav.GROUP_DOF[g])))
    return total


def _epoch_arrays(n):
    """The filter's output arrays for n epochs (index 0 the starting state)."""
    return dict(
        nom_prior=np.zeros((n + 1, nav.NOM)), nom_post=np.zeros((n + 1, nav.NOM)),
        P_prior=np.zeros((n + 1, nav.NX, nav.NX)), P_post=np.zeros((n + 1, nav.NX, nav.NX)),
        Phi=np.zeros((n, nav.NX, nav.NX)), corrections=np.zeros((n + 1, nav.NX)),
        nis=np.full((n + 1, nav.N_GROUPS), np.nan), log_det_S=np.full((n + 1, nav.N_GROUPS), np.nan),
        accepted=np.full((n + 1, nav.N_GROUPS), -1, dtype=np.int8),
        model_ok=np.zeros(n + 1), omega_out=np.zeros((n + 1, 3)),
    )


def _turned(nom, P, D, sd):
    """``nom`` with its attitude C (inertial -> body) replaced by C D, inertial velocity kept, and
    ``P`` with the attitude given the variance ``sd**2`` per axis and no correlation: it was
    measured over a window (:func:`_window_alignment`), not filtered."""
    turned = np.array(nom, dtype=float)
    C = rotation_matrix(np.ascontiguousarray(nom[nav.N_E:nav.N_E + 4]))
    turned[nav.N_E:nav.N_E + 4] = quaternion_from_matrix(C @ D)
    nav._keep_inertial_velocity(np.ascontiguousarray(nom[nav.N_E:nav.N_E + 4]), turned)
    P = np.array(P, dtype=float)
    P[nav.X_TH:nav.X_TH + 3, :] = 0.0
    P[:, nav.X_TH:nav.X_TH + 3] = 0.0
    P[nav.X_TH:nav.X_TH + 3, nav.X_TH:nav.X_TH + 3] = sd**2 * np.eye(3)
    return turned, P


def _diagnostics(settings, times, out, completed, n_epochs, impact_intervals, realignments, timings,
                 still_gyro_bias=None, hard_iron=None) -> Diagnostics:
    accepted = out["accepted"][:completed + 1]
    nis = out["nis"][:completed + 1]
    summary_acc, summary_rej, summary_nis = {}, {}, {}
    divergence = []
    for g, name in enumerate(nav.GROUP_NAMES):
        summary_acc[name] = int(np.sum(accepted[:, g] == 1))
        summary_rej[name] = int(np.sum(accepted[:, g] == 0))
        used = accepted[:, g] == 1
        summary_nis[name] = float(np.mean(nis[used, g]) / nav.GROUP_DOF[g]) if used.any() else float("nan")
    # divergence: sustained large innovations or rejections of the specific force, the
    # measurement every epoch has (its spin axis alone while the gyro's spin is read from the field)
    g = np.where(accepted[:, nav.GROUP_ACCEL] >= 0, nav.GROUP_ACCEL, nav.GROUP_ACCEL_AXIS)
    rows = np.arange(accepted.shape[0])
    ratio = nis[rows, g] / np.asarray(nav.GROUP_DOF)[g]
    rejected = np.where(accepted[rows, g] >= 0, (accepted[rows, g] == 0).astype(float), np.nan)
    ratio = np.where(_interval_mask(times, impact_intervals, settings.impact_padding_s), np.nan, ratio)
    for (lo, hi, mean_ratio, count), (_, _, rej, _) in zip(_windows(times, ratio, settings.divergence_window_s),
                                                           _windows(times, rejected, settings.divergence_window_s)):
        if count and mean_ratio > settings.divergence_nis_ratio:
            divergence.append({"t_start": lo, "t_end": hi, "reason": "specific-force innovations "
                               f"{mean_ratio:.1f} x their predicted variance"})
        elif np.isfinite(rej) and rej > settings.divergence_rejected_fraction:
            divergence.append({"t_start": lo, "t_end": hi,
                               "reason": f"{100 * rej:.0f} % of specific-force updates gated out"})
    speed = np.linalg.norm(inertial_velocity(out["nom_post"][:completed + 1, nav.N_E:nav.N_E + 4],
                                             out["nom_post"][:completed + 1, nav.N_V:nav.N_V + 3]), axis=1)
    fast = np.flatnonzero(speed > settings.divergence_speed_m_s)
    if fast.size:
        divergence.append({"t_start": float(times[fast[0]]), "t_end": float(times[fast[-1]]),
                           "reason": f"estimated speed up to {speed.max():.0f} m/s, above "
                                     f"divergence_speed_m_s = {settings.divergence_speed_m_s:g}"})
    if completed < n_epochs:
        divergence.append({"t_start": float(times[-1]), "t_end": float(times[-1]),
                           "reason": "state or covariance became non-finite; filter stopped"})
    return Diagnostics(
        epochs=int(n_epochs), epochs_completed=int(completed), accepted=summary_acc, rejected=summary_rej,
        nis_mean=summary_nis, model_available_fraction=float(np.mean(out["model_ok"][1:completed + 1])),
        divergence=divergence, impact_intervals=[list(i) for i in impact_intervals], timings_s=timings,
        realignments=realignments, still_gyro_bias=still_gyro_bias, hard_iron=hard_iron)
