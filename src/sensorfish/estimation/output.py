"""Files of a reconstruction: ``trajectory.csv`` (estimates with 1-sigma) and ``metrics.json``.

Layouts in docs/reconstruction.md. ``trajectory.csv`` carries the smoothed estimates at the
filter epochs with the 1-sigma of position, inertial and body velocity and attitude, and the
off-diagonal position covariances, so the full 3x3 position covariance can be rebuilt
(:func:`sensorfish.events.locate.read_trajectory_csv` does).
"""

from __future__ import annotations

import math

import numpy as np

from ..io_utils import atomic_path

TRAJECTORY_COLUMNS = (
    "time_s", "x", "y", "z", "vx", "vy", "vz", "u", "v", "w", "e1", "e2", "e3", "e4",
    "roll_deg", "pitch_deg", "yaw_deg", "p", "q", "r",
    "sigma_x", "sigma_y", "sigma_z", "sigma_vx", "sigma_vy", "sigma_vz", "sigma_u", "sigma_v", "sigma_w",
    "sigma_att_x_deg", "sigma_att_y_deg", "sigma_att_z_deg",
    "cov_xy", "cov_xz", "cov_yz",
)


def trajectory_table(track) -> np.ndarray:
    """The ``trajectory.csv`` columns of a :class:`~sensorfish.estimation.Track` (SI, degrees where named)."""
    from .metrics import velocity_jacobians
    from ..physics.rotation import euler_from_quaternion

    P = track.covariance9
    J = velocity_jacobians(track.quaternion, track.velocity_body)
    cov_vn = np.einsum("nij,njk,nlk->nil", J, P, J)
    sig = lambda block: np.sqrt(np.maximum(np.einsum("nii->ni", block), 0.0))  # noqa: E731
    euler = np.degrees(euler_from_quaternion(track.quaternion))
    return np.column_stack([
        track.time_s, track.position, track.velocity_inertial(), track.velocity_body, track.quaternion, euler,
        track.omega_body, sig(P[:, 0:3, 0:3]), sig(cov_vn), sig(P[:, 3:6, 3:6]), np.degrees(sig(P[:, 6:9, 6:9])),
        P[:, 0, 1], P[:, 0, 2], P[:, 1, 2],
    ])


def write_trajectory_csv(track, path) -> None:
    with atomic_path(path, suffix=".csv") as tmp:
        np.savetxt(tmp, trajectory_table(track), delimiter=",", header=",".join(TRAJECTORY_COLUMNS), comments="",
                   fmt="%.9g")


SENSITIVITY_COLUMNS = ("t", "position_spread_m", "attitude_spread_deg", "position_sigma_m")


def write_sensitivity_csv(spread, path) -> None:
    """Per-epoch spread of a :class:`sensorfish.estimation.sensitivity.Sensitivity` (SI, degrees)."""
    table = np.column_stack([spread.time_s, spread.position_spread_m, spread.attitude_spread_deg,
                             spread.position_sigma_m])
    with atomic_path(path, suffix=".csv") as tmp:
        np.savetxt(tmp, table, delimiter=",", header=",".join(SENSITIVITY_COLUMNS), comments="", fmt="%.9g")


def evaluate(reconstruction, truth) -> dict:
    """metrics.json content: accuracy of all four estimates, consistency of the two with covariances."""
    from .metrics import accuracy, consistency

    out = {}
    for name in ("smoothed", "filtered", "strapdown", "model_only"):
        track = getattr(reconstruction, name)
        entry = accuracy(track.time_s, track.position, track.quaternion, track.velocity_inertial(), truth)
        if track.covariance9 is not None:
            entry.update(consistency(track.time_s, track.position, track.quaternion, track.velocity_body,
                                     track.covariance9, truth))
        out[name] = entry
    better_name = min(("strapdown", "model_only"), key=lambda name: (
        out[name]["position_rmse_m"] if math.isfinite(out[name]["position_rmse_m"]) else math.inf))
    better = out[better_name]["position_rmse_m"]
    # a baseline that stops (the model-only run leaving the domain) is scored over the span it
    # covers; the smoother is compared with it over the same epochs, not over the whole passage
    covered = np.all(np.isfinite(getattr(reconstruction, better_name).position), axis=1)
    smoothed = reconstruction.smoothed
    same = np.isin(smoothed.time_s, getattr(reconstruction, better_name).time_s[covered])
    on_span = accuracy(smoothed.time_s[same], smoothed.position[same], smoothed.quaternion[same],
                       smoothed.velocity_inertial()[same], truth)["position_rmse_m"]
    out["better_baseline"] = better_name
    out["smoothed_position_rmse_on_baseline_span_m"] = on_span
    out["smoothed_over_better_baseline"] = (on_span / better if better and math.isfinite(better)
                                            and math.isfinite(on_span) else None)
    out["model_only_status"] = reconstruction.model_only_status
    out["diagnostics"] = reconstruction.diagnostics.as_dict()
    return out
