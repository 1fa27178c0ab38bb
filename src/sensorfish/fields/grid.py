"""Gridded fields: velocity (and optional pressure, k, epsilon) on a rectilinear grid.

A :class:`GriddedField` is the validated, in-memory form of a field file. It is lowered
once with :meth:`GriddedField.to_flow_field` to the :class:`~sensorfish.fields.base.FlowField`
the Numba kernels take (kind ``KIND_GRID``; the frame is described in ``params``, layout
in :mod:`sensorfish.fields.interpolation`).

Array layout (node-based, axis order x, y, z, SI units):

* ``velocity``: ``[nt, nx, ny, nz, 3]`` m/s (float32 or float64). NaN marks a node
  without data (e.g. air above a free surface); a cell touching one reports STATUS_OUTSIDE.
* ``pressure``, ``tke``, ``dissipation``: ``[nt, nx, ny, nz]`` or None.
* ``times``: ``[nt]`` s, increasing; ``period > 0`` wraps time (the interval from the last
  snapshot to the first plus one period is interpolated too).
* ``frame``: None (inertial) or a :class:`RotatingFrame`; every array, solids included, is
  then stored in frame coordinates, so stationary solids must be axisymmetric about the
  frame axis (duct walls, draft tubes), which is how moving-machinery exports are made.
* ``solids``: a :class:`Solids` (signed distance, nearest-solid tag, tag names, which tags
  rotate with the frame) or None.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field as dc_field
from functools import cached_property

import numpy as np

from ..errors import InputError
from .base import KIND_GRID, FlowField
from .interpolation import (
    P_AXIS,
    P_CENTRE,
    P_HAS_SOLIDS,
    P_N_TAGS,
    P_OMEGA,
    P_PERIOD,
    P_REFERENCE_TIME,
    P_RELATIVE,
    P_ROTATING,
    P_TAG_ROTATES,
    P_UNIFORM,
    PARAMS_FIXED_SIZE,
    nodal_gradients,
)

UNIFORM_TOLERANCE = 1e-9


@dataclass(frozen=True)
class RotatingFrame:
    """A frame turning about ``axis`` through ``centre`` at ``omega`` rad/s (right-handed).

    At ``reference_time`` it coincides with the inertial frame. ``velocity_is_relative``:
    the stored velocity is relative to the frame (True, as rotating-domain solvers export
    it) or the absolute velocity in frame components (False, CFD-Post "in Stn Frame").
    """

    axis: tuple = (0.0, 0.0, 1.0)
    centre: tuple = (0.0, 0.0, 0.0)
    omega: float = 0.0
    reference_time: float = 0.0
    velocity_is_relative: bool = True

    def __post_init__(self):
        axis = np.asarray(self.axis, dtype=np.float64)
        centre = np.asarray(self.centre, dtype=np.float64)
        if axis.shape != (3,) or not np.all(np.isfinite(axis)) or np.linalg.norm(axis) == 0:
            raise InputError(f"rotating frame: axis must be a non-zero 3-vector, got {self.axis}")
        if centre.shape != (3,) or not np.all(np.isfinite(centre)):
            raise InputError(f"rotating frame: centre must be a finite 3-vector, got {self.centre}")
        if not np.isfinite(self.omega) or not np.isfinite(self.reference_time):
            raise InputError("rotating frame: omega and reference_time must be finite")
        object.__setattr__(self, "axis", tuple(float(a) for a in axis / np.linalg.norm(axis)))
        object.__setattr__(self, "centre", tuple(float(c) for c in centre))
        object.__setattr__(self, "omega", float(self.omega))

    @property
    def rpm(self) -> float:
        return self.omega * 60.0 / (2.0 * np.pi)


@dataclass(frozen=True, eq=False)
class Solids:
    """Solid geometry on the grid nodes.

    ``signed_distance`` [nx, ny, nz] m, positive in the fluid; ``tag`` [nx, ny, nz] int32,
    the tag of the nearest solid at each node; ``names`` tag -> name; ``rotating`` the tags
    of solids turning with the frame (their surface velocity is Omega x r).
    """

    signed_distance: np.ndarray
    tag: np.ndarray
    names: dict = dc_field(default_factory=dict)
    rotating: frozenset = frozenset()

    def __post_init__(self):
        object.__setattr__(self, "tag", np.ascontiguousarray(self.tag, dtype=np.int32))
        object.__setattr__(self, "rotating", frozenset(int(t) for t in self.rotating))
        object.__setattr__(self, "names", {int(k): str(v) for k, v in self.names.items()})
        if self.tag.shape != np.shape(self.signed_distance):
            raise InputError(f"solids: tag shape {self.tag.shape} differs from signed_distance "
                             f"shape {np.shape(self.signed_distance)}")
        if self.tag.size and self.tag.min() < 0:
            raise InputError("solids: tags must be >= 0")
        missing = set(np.unique(self.tag).tolist()) - set(self.names)
        if missing:
            raise InputError(f"solids: tags {sorted(missing)} have no name in the tag table")


def _check_axis(name, values):
    axis = np.ascontiguousarray(values, dtype=np.float64)
    if axis.ndim != 1 or axis.size < 2:
        raise InputError(f"grid axis {name}: needs at least 2 nodes, got shape {axis.shape}")
    if not np.all(np.isfinite(axis)):
        raise InputError(f"grid axis {name}: contains NaN or Inf")
    if not np.all(np.diff(axis) > 0):
        bad = int(np.argmax(~(np.diff(axis) > 0)))
        raise InputError(f"grid axis {name}: coordinates not strictly increasing at index {bad + 1}")
    return axis


def is_uniform(axis: np.ndarray) -> bool:
    steps = np.diff(axis)
    return bool(np.max(np.abs(steps - steps.mean())) <= UNIFORM_TOLERANCE * (axis[-1] - axis[0]))


@dataclass(frozen=True, eq=False)
class GriddedField:
    """A velocity field on a rectilinear grid (see the module docstring for the layout)."""

    x: np.ndarray
    y: np.ndarray
    z: np.ndarray
    velocity: np.ndarray
    times: np.ndarray = dc_field(default_factory=lambda: np.zeros(1))
    period: float = 0.0
    pressure: np.ndarray | None = None
    tke: np.ndarray | None = None
    dissipation: np.ndarray | None = None
    frame: RotatingFrame | None = None
    solids: Solids | None = None
    provenance: dict = dc_field(default_factory=dict)

    def __post_init__(self):
        x = _check_axis("x", self.x)
        y = _check_axis("y", self.y)
        z = _check_axis("z", self.z)
        times = _check_axis("times", self.times) if np.size(self.times) > 1 else \
            np.asarray(self.times, dtype=np.float64).reshape(1)
        if not np.all(np.isfinite(times)):
            raise InputError("times: contains NaN or Inf")
        shape = (x.size, y.size, z.size)
        velocity = np.asarray(self.velocity)
        if velocity.ndim == 4:
            velocity = velocity[np.newaxis]
        if velocity.dtype not in (np.float32, np.float64):
            velocity = velocity.astype(np.float64)
        expected = (times.size, *shape, 3)
        if velocity.shape != expected:
            raise InputError(f"velocity: shape {velocity.shape} does not match grid and times {expected}")
        if np.isinf(velocity).any():
            raise InputError("velocity: contains Inf")
        dtype = velocity.dtype
        period = float(self.period)
        if not np.isfinite(period) or period < 0:
            raise InputError(f"period: must be >= 0, got {self.period}")
        if period > 0 and times.size > 1 and times[-1] - times[0] >= period:
            raise InputError(f"period {period} s must exceed the span of the snapshot times "
                             f"({times[-1] - times[0]} s)")
        object.__setattr__(self, "x", x)
        object.__setattr__(self, "y", y)
        object.__setattr__(self, "z", z)
        object.__setattr__(self, "times", times)
        object.__setattr__(self, "period", period)
        object.__setattr__(self, "velocity", np.ascontiguousarray(velocity))
        for name in ("pressure", "tke", "dissipation"):
            arr = getattr(self, name)
            if arr is None:
                continue
            arr = np.asarray(arr)
            if arr.ndim == 3:
                arr = arr[np.newaxis]
            if arr.shape != expected[:4]:
                raise InputError(f"{name}: shape {arr.shape} does not match grid and times {expected[:4]}")
            if np.isinf(arr).any():
                raise InputError(f"{name}: contains Inf")
            object.__setattr__(self, name, np.ascontiguousarray(arr, dtype=dtype))
        if self.solids is not None:
            sdf = np.asarray(self.solids.signed_distance)
            if sdf.shape != shape:
                raise InputError(f"solids: signed_distance shape {sdf.shape} does not match grid {shape}")
            if not np.all(np.isfinite(sdf)):
                raise InputError("solids: signed_distance contains NaN or Inf")
            object.__setattr__(self, "solids", dataclasses.replace(
                self.solids, signed_distance=np.ascontiguousarray(sdf, dtype=dtype)))
        object.__setattr__(self, "provenance", dict(self.provenance))

    @property
    def shape(self) -> tuple:
        return (self.x.size, self.y.size, self.z.size)

    @property
    def dtype(self):
        return self.velocity.dtype

    @property
    def bounds(self) -> np.ndarray:
        """[[xmin, xmax], [ymin, ymax], [zmin, zmax]] in m (frame coordinates if rotating)."""
        return np.array([[a[0], a[-1]] for a in (self.x, self.y, self.z)])

    @property
    def nbytes(self) -> int:
        total = self.velocity.nbytes + sum(a.nbytes for a in (self.pressure, self.tke, self.dissipation)
                                           if a is not None)
        if self.solids is not None:
            total += self.solids.signed_distance.nbytes + self.solids.tag.nbytes
        return int(total)

    def variables(self) -> list:
        return ["velocity"] + [n for n in ("pressure", "tke", "dissipation") if getattr(self, n) is not None]

    def to_flow_field(self) -> FlowField:
        """Lower to the FlowField the kernels take (arrays are shared, not copied).

        Lowered once per field and kept: forming the nodal gradients takes tens of ms (68 ms
        for the Kaplan sample), and the tracker, the locator and the report each lower it.
        """
        return self._lowered

    @cached_property
    def _lowered(self) -> FlowField:
        tags = sorted(self.solids.names) if self.solids is not None else []
        n_tags = (max(tags) + 1) if tags else 0
        params = np.zeros(PARAMS_FIXED_SIZE + n_tags)
        for d, axis in enumerate((self.x, self.y, self.z)):
            params[P_UNIFORM + d] = 1.0 if is_uniform(axis) else 0.0
        params[P_PERIOD] = self.period
        if self.frame is not None:
            params[P_ROTATING] = 1.0
            params[P_RELATIVE] = 1.0 if self.frame.velocity_is_relative else 0.0
            params[P_OMEGA] = self.frame.omega
            params[P_AXIS:P_AXIS + 3] = self.frame.axis
            params[P_CENTRE:P_CENTRE + 3] = self.frame.centre
            params[P_REFERENCE_TIME] = self.frame.reference_time
        dtype = self.dtype
        empty4 = np.zeros((0, 0, 0, 0), dtype=dtype)
        if self.solids is not None:
            params[P_HAS_SOLIDS] = 1.0
            params[P_N_TAGS] = n_tags
            for t in self.solids.rotating:
                if 0 <= t < n_tags:
                    params[P_TAG_ROTATES + t] = 1.0
            sdf = self.solids.signed_distance
            tag = self.solids.tag
        else:
            sdf = np.zeros((0, 0, 0), dtype=dtype)
            tag = np.zeros((0, 0, 0), dtype=np.int32)
        return FlowField(
            kind=KIND_GRID,
            params=params,
            x=self.x,
            y=self.y,
            z=self.z,
            times=self.times,
            velocity=self.velocity,
            pressure=self.pressure if self.pressure is not None else empty4,
            tke=self.tke if self.tke is not None else empty4,
            dissipation=self.dissipation if self.dissipation is not None else empty4,
            sdf=sdf,
            solid_tag=tag,
            nodal_gradient=nodal_gradients(self.velocity, self.x, self.y, self.z),
        )

    def astype(self, dtype) -> "GriddedField":
        """The same field stored as float32 or float64."""
        def cast(a):
            return None if a is None else a.astype(dtype)
        solids = None if self.solids is None else dataclasses.replace(
            self.solids, signed_distance=self.solids.signed_distance.astype(dtype))
        return dataclasses.replace(self, velocity=self.velocity.astype(dtype), pressure=cast(self.pressure),
                                   tke=cast(self.tke), dissipation=cast(self.dissipation), solids=solids)


def from_function(x, y, z, velocity_function, times=(0.0,), dtype=np.float64, **kwargs) -> GriddedField:
    """Sample ``velocity_function(X, Y, Z, t) -> (U, V, W)`` on grid nodes (for tests and generators)."""
    x, y, z = (np.asarray(a, dtype=np.float64) for a in (x, y, z))
    X, Y, Z = np.meshgrid(x, y, z, indexing="ij")
    times = np.atleast_1d(np.asarray(times, dtype=np.float64))
    vel = np.empty((times.size, x.size, y.size, z.size, 3), dtype=dtype)
    for n, t in enumerate(times):
        u, v, w = velocity_function(X, Y, Z, t)
        vel[n, ..., 0] = u
        vel[n, ..., 1] = v
        vel[n, ..., 2] = w
    return GriddedField(x=x, y=y, z=z, velocity=vel, times=times, **kwargs)
