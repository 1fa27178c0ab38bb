"""The flow-field contract shared by analytic and gridded fields.

A field is lowered, once, to a :class:`FlowField` named tuple of plain arrays so that
Numba kernels (dynamics, tracker, filter) take any field through one argument.
``sample_flow(field, position, time, out)`` (see :mod:`sensorfish.fields.sampling`)
fills ``out`` (length ``FLOW_SIZE``) in the *absolute inertial frame*, SI units:

========================  =====  =====================================================
slot                      width  meaning
========================  =====  =====================================================
``FLOW_VELOCITY``         3      V_e, m/s
``FLOW_GRADIENT``         9      dV_i/dx_j, row-major (i = component, j = direction), 1/s
``FLOW_DVDT``             3      local time derivative dV/dt at a fixed point, m/s^2
``FLOW_VORTICITY_GRAD``   9      d(omega_i)/dx_j with omega = 1/2 curl V (seed 001 eq. 3.3), 1/(m s)
``FLOW_DVORTICITY_DT``    3      local time derivative of omega, 1/s^2
``FLOW_PRESSURE``         1      static pressure of the field, Pa (NaN when the field has none)
``FLOW_TKE``              1      turbulent kinetic energy k, m^2/s^2 (NaN when absent)
``FLOW_DISSIPATION``      1      dissipation rate epsilon, m^2/s^3 (NaN when absent)
========================  =====  =====================================================

It returns a status: ``STATUS_OK``, ``STATUS_OUTSIDE`` (outside the domain) or
``STATUS_IN_SOLID``. A sample that is not ``STATUS_OK`` leaves ``out`` filled with NaN:
a field never extrapolates and never returns a silent zero.

``sample_solids(field, position, time, out)`` fills ``out`` (length ``SOLID_SIZE``):
signed distance to the nearest solid (m, positive in the fluid, +inf when the field has
no solids), the outward unit normal of that solid (3), its integer tag, and the velocity of
the solid surface at that point (3, m/s; non-zero for a rotating runner).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

FLOW_VELOCITY = 0
FLOW_GRADIENT = 3
FLOW_DVDT = 12
FLOW_VORTICITY_GRAD = 15
FLOW_DVORTICITY_DT = 24
FLOW_PRESSURE = 27
FLOW_TKE = 28
FLOW_DISSIPATION = 29
FLOW_SIZE = 30

SOLID_DISTANCE = 0
SOLID_NORMAL = 1
SOLID_TAG = 4
SOLID_VELOCITY = 5
SOLID_SIZE = 8
NO_SOLID_TAG = -1

STATUS_OK = 0
STATUS_OUTSIDE = 1
STATUS_IN_SOLID = 2

# Field kinds. Analytic kinds are < KIND_GRID.
KIND_UNIFORM = 0
KIND_PARABOLIC = 1
KIND_SIMPLE_SHEAR = 2
KIND_SOLID_ROTATION = 3
KIND_GRID = 10


class FlowField(NamedTuple):
    """A field lowered to arrays for the Numba kernels.

    ``kind`` selects the sampler; ``params`` holds analytic parameters or, for a grid,
    its frame description (see :mod:`sensorfish.fields.grid`). The grid members are
    empty (but of the right dimensionality) for analytic fields.
    """

    kind: int
    params: np.ndarray  # float64[:]
    x: np.ndarray  # float64[nx], grid axis
    y: np.ndarray  # float64[ny]
    z: np.ndarray  # float64[nz]
    times: np.ndarray  # float64[nt], snapshot times
    velocity: np.ndarray  # [nt, nx, ny, nz, 3]
    pressure: np.ndarray  # [nt, nx, ny, nz] or empty
    tke: np.ndarray  # [nt, nx, ny, nz] or empty
    dissipation: np.ndarray  # [nt, nx, ny, nz] or empty
    sdf: np.ndarray  # [nx, ny, nz] signed distance, m, or empty
    solid_tag: np.ndarray  # int32 [nx, ny, nz] or empty
    nodal_gradient: np.ndarray  # float64 [nt, nx, ny, nz, 9] (interpolation.nodal_gradients) or empty


def empty_grid_members(dtype=np.float64) -> dict:
    """Empty arrays of the right ndim and dtype, for fields with no grid."""
    empty1 = np.zeros(0, dtype=np.float64)
    return dict(
        x=empty1,
        y=empty1,
        z=empty1,
        times=np.zeros(1, dtype=np.float64),
        velocity=np.zeros((0, 0, 0, 0, 3), dtype=dtype),
        pressure=np.zeros((0, 0, 0, 0), dtype=dtype),
        tke=np.zeros((0, 0, 0, 0), dtype=dtype),
        dissipation=np.zeros((0, 0, 0, 0), dtype=dtype),
        sdf=np.zeros((0, 0, 0), dtype=dtype),
        solid_tag=np.zeros((0, 0, 0), dtype=np.int32),
        nodal_gradient=np.zeros((0, 0, 0, 0, 9)),
    )
