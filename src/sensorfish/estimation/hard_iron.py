"""The magnetometer's hard iron (and gain) from the probe's turning before release.

A magnetometer reads ``m = (I + diag(s)) B + b`` of a field ``B`` that is uniform where the
probe is: its tip traces an ellipsoid, near enough a sphere of radius ``|B|``, centred on the
hard iron ``b`` as the probe turns (the classical compass swing; Renaudin et al. 2010, "Complete
triaxis magnetometer calibration in the magnetic domain"). The fit needs no attitude, so it works
where the gyro clips (a probe thrown or spun up) and before the filter has an attitude at all:
the residual of block ``j`` is ``r_j = |(m_j - b) / (1 + s)| / F - 1``, with ``F`` free (the field
where the probe is handled need not be the one the filter assumes), solved by Gauss-Newton under
the filter's own priors on ``b`` and ``s`` so that what the turning did not show stays as
uncertain as before (a spin about one body axis leaves that axis's hard iron to the prior).

Samples are averaged over short blocks (8 ms), and a block is used only where its
field points at least ``min_separation_deg`` away from every block already taken: the residuals
of the gain and misalignment the model leaves out are a function of the direction, not white in
time, so a still hold or a revisited direction adds no information. Where no bias axis gains
(posterior sigma below ``useful_fraction`` of its prior) the fit is not used at all; where the
residuals exceed what the blocks' variance allows, the data's weight is cut by their ratio, and
at more than ``max_residual_ratio`` times it in RMS (a field that changed while the probe turned)
there is no fit. The field must be as uniform where the probe is handled as the filter takes
the Earth's field to be in the passage; a drift that the residuals do not reveal (below the
calibration floor in the blocks' variance) is left in the fit, by at most about that floor.

Why it matters: the hard iron's prior (4 uT) against the 19.8 uT horizontal field is a heading
uncertainty of about 10 deg that a short passage does not resolve (``strong_shear``,
``spillway_plunge``: 4.2-4.4 deg of attitude error, 1.3-2.3 deg with the hard iron known;
benchmarks/RESULTS.md, round 26).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class HardIronFit:
    """The fit's estimate of the hard iron ``bias_t`` (T) and gain errors ``scale_error`` with
    their joint (6, 6) ``covariance`` over (bias, scale), the field magnitude ``field_t`` (T),
    the number of blocks used and the RMS of their residuals (T)."""

    bias_t: tuple
    scale_error: tuple
    covariance: tuple
    field_t: float
    blocks: int
    residual_rms_t: float
    t_start: float
    t_end: float

    def as_dict(self) -> dict:
        sd = np.sqrt(np.diag(np.asarray(self.covariance)))
        return {"bias_ut": [1e6 * v for v in self.bias_t], "bias_sd_ut": [1e6 * float(v) for v in sd[:3]],
                "scale_error": list(self.scale_error), "scale_error_sd": [float(v) for v in sd[3:]],
                "field_ut": 1e6 * self.field_t, "blocks": self.blocks, "residual_rms_ut": 1e6 * self.residual_rms_t,
                "t_start": self.t_start, "t_end": self.t_end}


def distinct_directions(vectors, min_separation_deg: float) -> np.ndarray:
    """Indices of ``vectors`` (N, 3) taken in order, each at least ``min_separation_deg`` from
    every one taken before it."""
    unit = vectors / np.linalg.norm(vectors, axis=1)[:, None]
    cos_limit = np.cos(np.radians(min_separation_deg))
    taken = []
    for j in range(unit.shape[0]):
        if not taken or np.max(unit[taken] @ unit[j]) <= cos_limit:
            taken.append(j)
    return np.asarray(taken, dtype=np.int64)


def fit_hard_iron(time_s, magnetometer, valid, block_samples: int, block_variance: float, bias_sd: float,
                  scale_sd: float, min_separation_deg: float = 2.0, useful_fraction: float = 0.7,
                  max_residual_ratio: float = 2.0, iterations: int = 30) -> HardIronFit | None:
    """The hard iron and gains from the samples of ``magnetometer`` (N, 3; T) flagged ``valid``,
    or None where the turning does not inform the hard iron (see the module docstring).

    ``block_variance`` (T^2) is the variance per axis of a mean over ``block_samples`` samples
    (noise, quantisation and the calibration floor: ``navigation._mag_mean_variance``); over the
    field's magnitude squared it is the variance of each block's residual ``r_j``. ``bias_sd``
    (T) and ``scale_sd`` are the priors (zero mean).
    """
    magnetometer = np.asarray(magnetometer, dtype=float)
    valid = np.asarray(valid, dtype=bool)
    n_blocks = magnetometer.shape[0] // block_samples
    cut = n_blocks * block_samples
    whole = valid[:cut].reshape(n_blocks, block_samples).all(axis=1)
    means = magnetometer[:cut].reshape(n_blocks, block_samples, 3).mean(axis=1)[whole]
    starts = np.flatnonzero(whole) * block_samples
    taken = distinct_directions(means, min_separation_deg)
    m = means[taken]
    if m.shape[0] <= 7:  # no more residuals than unknowns: nothing to judge the fit by
        return None
    # in units of the mean field, so that the hard iron, the gains and the magnitude are all of
    # order one: in tesla the normal equations span 14 decades and the solve loses the gains'
    # common mode (which only the prior holds: the free magnitude absorbs it)
    unit = float(np.mean(np.linalg.norm(m, axis=1)))
    m = m / unit
    variance = block_variance / unit**2
    prior_info = np.diag(np.r_[np.full(3, (unit / bias_sd)**2), np.full(3, scale_sd**-2.0), 0.0])
    theta = np.r_[np.zeros(6), 1.0]
    for _ in range(iterations):
        residual, J = _residuals(theta, m)
        information = J.T @ J / variance + prior_info
        gradient = J.T @ residual / variance + prior_info @ np.r_[theta[:6], 0.0]
        step = np.linalg.solve(information, -gradient)
        theta = theta + step
        if np.max(np.abs(step)) < 1e-10:
            break
    residual, J = _residuals(theta, m)
    # residuals larger than the blocks' variance says: the data's weight falls by their ratio
    # (Birge 1932), which leaves what only the prior holds at the prior; twice as large in RMS,
    # the field was not uniform where the probe turned (carried near steel) and no fit is made
    birge = float(residual @ residual) / variance / (m.shape[0] - 7)
    if birge > max_residual_ratio**2:
        return None
    variance *= max(1.0, birge)
    to_si = np.r_[np.full(3, unit), np.ones(3)]
    covariance = np.linalg.inv(J.T @ J / variance + prior_info)[:6, :6] * np.outer(to_si, to_si)
    if not np.all(np.isfinite(covariance)) or np.min(np.sqrt(np.diag(covariance))[:3]) > useful_fraction * bias_sd:
        return None
    return HardIronFit(bias_t=tuple(float(v) * unit for v in theta[:3]),
                       scale_error=tuple(float(v) for v in theta[3:6]),
                       covariance=tuple(map(tuple, covariance)), field_t=float(theta[6]) * unit, blocks=int(m.shape[0]),
                       residual_rms_t=float(np.sqrt(np.mean(residual**2)) * theta[6]) * unit,
                       t_start=float(time_s[starts[taken[0]]]), t_end=float(time_s[starts[taken[-1]] + block_samples - 1]))


def _residuals(theta, m):
    """``r_j = |u_j| / F - 1`` with ``u = (m - b) / (1 + s)``, and its Jacobian over (b, s, F).

    Relative to ``F``: a common gain error and the magnitude trade exactly (``(1 + c) F``), and an
    absolute residual would shrink with ``1 + c``, a pull on the common mode that is not in the
    data (on a tumble it moved the gains by twice their prior's spread)."""
    bias, scale, magnitude = theta[:3], theta[3:6], theta[6]
    u = (m - bias) / (1.0 + scale)
    norm = np.linalg.norm(u, axis=1)
    J = np.empty((m.shape[0], 7))
    J[:, 0:3] = -u / (norm[:, None] * magnitude * (1.0 + scale))
    J[:, 3:6] = -u**2 / (norm[:, None] * magnitude * (1.0 + scale))
    J[:, 6] = -norm / magnitude**2
    return norm / magnitude - 1.0, J
