"""How far a reconstruction moves when its tuning moves by a little.

A passage through saturating strikes is decided by discrete choices (which impulse hypothesis
scores best over a 0.2 s test, whether and how a spin's attitude is re-aligned) that can sit on a
near tie: on the bundled ``kaplan_wall_scrape`` a 0.2 % change of one noise setting moves the
smoothed attitude from 3.5 to 11.7 degrees RMS (benchmarks/RESULTS.md, round 15). The filter's
covariance describes one branch, not the spread between branches, so this module measures that
spread directly: the reconstruction is repeated with every tuning setting in :data:`PERTURBED`
multiplied by ``exp(relative_sd * N(0, 1))`` (one draw per setting and run, from a generator
seeded explicitly, so the result is the same for the same seed) and each run's smoothed track is
compared with the nominal one epoch by epoch.

:func:`with_spread` adds that spread to the smoothed covariance, so the reported uncertainty
covers the branches as well as the one reported: :func:`sensorfish.estimation.reconstruct` does so
wherever it made such a choice (``FilterSettings.branch_runs``), and reports the likeliest of the
nominal and its runs (:func:`perturbed_runs`) with the others' spread about it (:func:`spread_about`).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Callable

import numpy as np

from .attitude import attitude_errors

# the spectral densities, correlation times and sigmas a user sets from judgement, not from a
# data sheet; the sensors' own noise densities come from the recording or the device profile
PERTURBED = (
    "model_error_accel_sd", "model_error_time_s", "flow_error_sd", "flow_error_time_s", "velocity_noise_psd",
    "accel_floor_sd", "accel_gain_error_sd", "pressure_model_sd", "magnetometer_floor_sd", "initial_velocity_sd",
    "initial_attitude_sd", "filled_rate_sd", "strike_impulse_sd", "realignment_sd",
)
# a track is flagged when the runs move it beyond its own 1-sigma at more than this fraction of epochs
FLAG_FRACTION = 0.1


@dataclass(frozen=True)
class Sensitivity:
    """Spread of ``runs`` perturbed reconstructions' smoothed tracks about a reference track (its epochs):
    the nominal for :func:`sensitivity`, the reported run in ``reconstruct``.

    ``spread_covariance9`` (N, 9, 9) is the mean over the runs of ``e e^T``, ``e`` a run's
    difference from the reference in the layout of ``Track.covariance9`` (position, body velocity,
    body-axes attitude error, as :func:`sensorfish.estimation.metrics.consistency` takes the
    truth's difference): the second moment about the estimate that is reported.
    ``position_sigma_m`` is the reference's own 1-sigma radius, ``sqrt(trace(P_pos) / 3)``.
    """

    runs: int
    relative_sd: float
    seed: int
    time_s: np.ndarray
    position_sigma_m: np.ndarray
    spread_covariance9: np.ndarray

    @property
    def position_spread_m(self) -> np.ndarray:
        """Per epoch, the RMS over the runs of the distance between a run's smoothed position and the reference's (m)."""
        return np.sqrt(np.einsum("nii->n", self.spread_covariance9[:, 0:3, 0:3]))

    @property
    def attitude_spread_deg(self) -> np.ndarray:
        """Per epoch, the RMS over the runs of the rotation angle from the reference's attitude (deg)."""
        return np.degrees(np.sqrt(np.einsum("nii->n", self.spread_covariance9[:, 6:9, 6:9])))

    def summary(self) -> dict:
        """The figures a reader needs: medians and maxima of the spreads, and the fraction of
        epochs where the position moves by more than the nominal's own 1-sigma (``flagged`` above
        :data:`FLAG_FRACTION`)."""
        beyond = float(np.mean(self.position_spread_m > self.position_sigma_m))
        return {
            "runs": self.runs, "relative_sd": self.relative_sd, "seed": self.seed,
            "position_spread_median_m": float(np.median(self.position_spread_m)),
            "position_spread_max_m": float(np.max(self.position_spread_m)),
            "attitude_spread_median_deg": float(np.median(self.attitude_spread_deg)),
            "attitude_spread_max_deg": float(np.max(self.attitude_spread_deg)),
            "position_spread_beyond_sigma_fraction": beyond, "flagged": beyond > FLAG_FRACTION,
        }


def perturbed_settings(settings, relative_sd: float, rng: np.random.Generator):
    """``settings`` with each of :data:`PERTURBED` multiplied by ``exp(relative_sd * N(0, 1))``."""
    if not relative_sd >= 0.0:
        raise ValueError(f"relative_sd must be >= 0, got {relative_sd}")
    factors = np.exp(relative_sd * rng.standard_normal(len(PERTURBED)))
    return replace(settings, **{name: getattr(settings, name) * float(f) for name, f in zip(PERTURBED, factors)})


def perturbed_runs(settings, rerun: Callable, runs: int, relative_sd: float = 0.01, seed: int = 0) -> list:
    """``rerun(s)`` (a :class:`Reconstruction`) for ``runs`` draws of ``s`` about ``settings``, in order.

    The draws come from ``numpy.random.default_rng(seed)``, one run after the other; each run
    folds no spread of its own (``branch_runs = 0``).
    """
    if runs < 1:
        raise ValueError(f"runs must be >= 1, got {runs}")
    rng = np.random.default_rng(seed)
    return [rerun(replace(perturbed_settings(settings, relative_sd, rng), branch_runs=0)) for _ in range(runs)]


def spread_about(reference, tracks, relative_sd: float, seed: int) -> Sensitivity:
    """The second moment of ``tracks``' smoothed estimates about ``reference`` (``Track`` s at the same epochs)."""
    second_moment = np.zeros((reference.time_s.size, 9, 9))
    for track in tracks:
        if track.time_s.shape != reference.time_s.shape or not np.array_equal(track.time_s, reference.time_s):
            raise ValueError("a perturbed run's epochs differ from the reference run's (settings that change the "
                             "epochs are not perturbed)")
        difference = np.concatenate([track.position - reference.position, track.velocity_body - reference.velocity_body,
                                     attitude_errors(reference.quaternion, track.quaternion)], axis=1)
        second_moment += difference[:, :, None] * difference[:, None, :]
    second_moment /= len(tracks)
    sigma = np.sqrt(np.trace(reference.covariance9[:, 0:3, 0:3], axis1=1, axis2=2) / 3.0)
    return Sensitivity(runs=len(tracks), relative_sd=relative_sd, seed=seed, time_s=reference.time_s.copy(),
                       position_sigma_m=sigma, spread_covariance9=second_moment)


def sensitivity(nominal, rerun: Callable, runs: int, relative_sd: float = 0.01, seed: int = 0) -> Sensitivity:
    """Spread of ``rerun(settings)`` (a :class:`Reconstruction`) around ``nominal`` over ``runs`` draws
    (:func:`perturbed_runs` about ``nominal.settings``; :func:`spread_about` its smoothed track).

    ``rerun`` repeats the nominal's call with other settings (baselines are not needed).
    """
    runs_made = perturbed_runs(nominal.settings, rerun, runs, relative_sd, seed)
    return spread_about(nominal.smoothed, [run.smoothed for run in runs_made], relative_sd, seed)


def with_spread(track, spread: Sensitivity):
    """``track`` (a ``Track``) with ``spread``'s second moment added to its covariance over position,
    body velocity and attitude (``covariance9`` and the matching ``variance`` columns)."""
    if not np.array_equal(track.time_s, spread.time_s):
        raise ValueError("the spread's epochs differ from the track's")
    variance = track.variance.copy()
    # the error state's first nine entries are position, body velocity and attitude too
    # (navigation.ERROR_STATE_NAMES)
    variance[:, 0:9] += np.einsum("nii->ni", spread.spread_covariance9)
    return replace(track, covariance9=track.covariance9 + spread.spread_covariance9, variance=variance)
