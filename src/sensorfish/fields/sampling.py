"""One entry point for every field kind: ``sample_flow`` and ``sample_solids``.

The dynamics, tracker and filter kernels call only these two functions; the field kind
is a runtime integer, so one compiled kernel serves every analytic field and, for each
grid dtype, every gridded field. ``sample_flow_points`` / ``sample_solids_points`` are the
batch forms (parallel over points) for probing and tests.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from .analytic import sample_analytic
from .base import (
    FLOW_SIZE,
    KIND_GRID,
    NO_SOLID_TAG,
    SOLID_DISTANCE,
    SOLID_SIZE,
    SOLID_TAG,
    STATUS_OK,
)
from .interpolation import (STEADY_FRAME, frame_rotation, grid_solids_in_frame, sample_grid_flow,
                            sample_grid_flow_first_order)


@njit(cache=True, inline="always")
def sample_flow(field, position, time, out):
    """Velocity, gradient, time derivative, vorticity gradient (and pressure, k, epsilon) at a point.

    See :mod:`sensorfish.fields.base` for the layout of ``out``. Returns a status code.
    """
    if field.kind < KIND_GRID:
        return sample_analytic(field.kind, field.params, position, time, out)
    return sample_grid_flow(field, position, time, out)


@njit(cache=True, inline="always")
def sample_flow_first_order(field, position, time, out):
    """``sample_flow`` less the second-derivative slots where they cost extra.

    On a grid the vorticity gradient and its rate (``FLOW_VORTICITY_GRAD``,
    ``FLOW_DVORTICITY_DT``) are NaN and no Hessian is formed; every other slot has the
    bits ``sample_flow`` gives. Analytic fields fill every slot. For callers that need no
    second derivatives (passive tracers).
    """
    if field.kind < KIND_GRID:
        return sample_analytic(field.kind, field.params, position, time, out)
    return sample_grid_flow_first_order(field, position, time, out)


@njit(cache=True, inline="always")
def sample_solids(field, position, time, out):
    """Signed distance, normal, tag and surface velocity of the nearest solid; returns a status."""
    return sample_solids_in_frame(field, position, solids_frame(field, time), out)


@njit(cache=True, inline="always")
def solids_frame(field, time):
    """The solids' frame at ``time`` (a rotating runner's rotation), the part of
    :func:`sample_solids` that every point sampled at that time shares."""
    if field.kind >= KIND_GRID:
        return frame_rotation(field.params, time)
    return STEADY_FRAME


@njit(cache=True, inline="always")
def sample_solids_in_frame(field, position, frame, out):
    """:func:`sample_solids` at a time whose :func:`solids_frame` is ``frame`` (the same bits)."""
    if field.kind >= KIND_GRID:
        return grid_solids_in_frame(field, position, frame, out)
    for i in range(SOLID_SIZE):
        out[i] = 0.0
    out[SOLID_DISTANCE] = np.inf
    out[SOLID_TAG] = NO_SOLID_TAG
    return STATUS_OK


@njit(cache=True, parallel=True)
def _flow_points(field, points, times, out, status):
    for p in prange(points.shape[0]):
        status[p] = sample_flow(field, points[p], times[p], out[p])


@njit(cache=True, parallel=True)
def _flow_first_order_points(field, points, times, out, status):
    for p in prange(points.shape[0]):
        status[p] = sample_flow_first_order(field, points[p], times[p], out[p])


@njit(cache=True, parallel=True)
def _solids_points(field, points, times, out, status):
    for p in prange(points.shape[0]):
        status[p] = sample_solids(field, points[p], times[p], out[p])


def _at_points(kernel, width, field, points, time):
    """Run a ``*_points`` kernel: (out [N, width], status [N]) at ``points`` (N, 3) and ``time``."""
    points = np.ascontiguousarray(np.atleast_2d(points), dtype=np.float64)
    if points.ndim != 2 or points.shape[1] != 3:
        raise ValueError(f"points must have shape (N, 3), got {points.shape}")
    times = np.broadcast_to(np.asarray(time, dtype=np.float64), (points.shape[0],)).copy()
    out = np.empty((points.shape[0], width))
    status = np.empty(points.shape[0], dtype=np.int64)
    kernel(field, points, times, out, status)
    return out, status


def sample_flow_points(field, points, time=0.0):
    """``sample_flow`` at each of ``points`` (N, 3): returns (out [N, FLOW_SIZE], status [N])."""
    return _at_points(_flow_points, FLOW_SIZE, field, points, time)


def sample_flow_first_order_points(field, points, time=0.0):
    """``sample_flow_first_order`` at each of ``points`` (N, 3): returns (out [N, FLOW_SIZE], status [N])."""
    return _at_points(_flow_first_order_points, FLOW_SIZE, field, points, time)


def sample_solids_points(field, points, time=0.0):
    """``sample_solids`` at each of ``points`` (N, 3): returns (out [N, SOLID_SIZE], status [N])."""
    return _at_points(_solids_points, SOLID_SIZE, field, points, time)
