"""Analytic flow fields with exact gradients, vorticity gradients and time derivatives.

Each field is generated in code (not shipped as data) and lowered to a
:class:`~sensorfish.fields.base.FlowField` whose ``params`` the Numba sampler reads.

* uniform: ``V = U`` everywhere.
* parabolic (seed 001 eq. 4.14 and Table 4.1): a velocity profile along ``flow_axis``
  varying across ``shear_axis``, ``V_f = peak * (1 - ((s - centre) / half_width)^2)``, plus a
  constant ``base`` velocity. Table 4.1's ``Vx = 4 - y^2, Vz = 0.5`` is peak 4, centre 0,
  half-width 2, base (0, 0, 0.5). It is not clipped at the walls: outside |s - centre| >
  half_width the profile simply keeps its parabola, as in the seed.
* simple shear: ``u_x = rate * y``.
* solid-body rotation: ``V = Omega x (x - centre)``; its flow angular velocity (1/2 curl V) is Omega.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .base import (
    FLOW_DISSIPATION,
    FLOW_GRADIENT,
    FLOW_PRESSURE,
    FLOW_SIZE,
    FLOW_TKE,
    FLOW_VELOCITY,
    FLOW_VORTICITY_GRAD,
    KIND_PARABOLIC,
    KIND_SIMPLE_SHEAR,
    KIND_SOLID_ROTATION,
    KIND_UNIFORM,
    STATUS_OK,
    FlowField,
    empty_grid_members,
)


@njit(cache=True)
def add_vorticity_gradient_of_curvature(component, axis, curvature, out, offset):
    """Add to d(omega_i)/dx_l (row-major 3x3 at ``out[offset:]``) the part from one second
    derivative ``curvature = d^2 V_component / dx_axis^2``, omega = 1/2 curl V (seed 001 eq. 3.3).

    omega_i = 1/2 eps_ijk dV_k/dx_j, so d(omega_i)/dx_axis gains 1/2 eps_(i, axis, component)
    times the curvature.
    """
    for i in range(3):
        if i != axis and i != component and axis != component:
            parity = 1.0 if (axis - i) % 3 == 1 else -1.0  # eps_(i, axis, component)
            out[offset + 3 * i + axis] += 0.5 * parity * curvature


@njit(cache=True)
def sample_analytic(kind, params, position, time, out):
    """Fill ``out`` (see :mod:`sensorfish.fields.base`) for an analytic field; returns a status."""
    for i in range(FLOW_SIZE):
        out[i] = 0.0
    out[FLOW_PRESSURE] = np.nan
    out[FLOW_TKE] = np.nan
    out[FLOW_DISSIPATION] = np.nan
    if kind == KIND_UNIFORM:
        for i in range(3):
            out[FLOW_VELOCITY + i] = params[i]
    elif kind == KIND_PARABOLIC:
        flow_axis = int(params[0])
        shear_axis = int(params[1])
        peak = params[2]
        centre = params[3]
        half_width = params[4]
        s = (position[shear_axis] - centre) / half_width
        for i in range(3):
            out[FLOW_VELOCITY + i] = params[5 + i]
        out[FLOW_VELOCITY + flow_axis] += peak * (1.0 - s * s)
        out[FLOW_GRADIENT + 3 * flow_axis + shear_axis] = -2.0 * peak * s / half_width
        add_vorticity_gradient_of_curvature(flow_axis, shear_axis, -2.0 * peak / (half_width * half_width), out,
                                            FLOW_VORTICITY_GRAD)
    elif kind == KIND_SIMPLE_SHEAR:
        rate = params[0]
        out[FLOW_VELOCITY + 0] = rate * position[1]
        out[FLOW_GRADIENT + 0 * 3 + 1] = rate
    elif kind == KIND_SOLID_ROTATION:
        wx, wy, wz = params[0], params[1], params[2]
        rx = position[0] - params[3]
        ry = position[1] - params[4]
        rz = position[2] - params[5]
        out[FLOW_VELOCITY + 0] = wy * rz - wz * ry
        out[FLOW_VELOCITY + 1] = wz * rx - wx * rz
        out[FLOW_VELOCITY + 2] = wx * ry - wy * rx
        # gradient of Omega x r is the cross-product matrix [Omega]x
        out[FLOW_GRADIENT + 0 * 3 + 1] = -wz
        out[FLOW_GRADIENT + 0 * 3 + 2] = wy
        out[FLOW_GRADIENT + 1 * 3 + 0] = wz
        out[FLOW_GRADIENT + 1 * 3 + 2] = -wx
        out[FLOW_GRADIENT + 2 * 3 + 0] = -wy
        out[FLOW_GRADIENT + 2 * 3 + 1] = wx
    return STATUS_OK


def _analytic(kind: int, params) -> FlowField:
    return FlowField(kind=kind, params=np.asarray(params, dtype=np.float64), **empty_grid_members())


def uniform(velocity) -> FlowField:
    """Uniform flow ``V = velocity`` (m/s)."""
    velocity = np.asarray(velocity, dtype=np.float64)
    if velocity.shape != (3,):
        raise ValueError(f"uniform field: velocity must have 3 components, got shape {velocity.shape}")
    return _analytic(KIND_UNIFORM, velocity)


def parabolic(peak: float, half_width: float, centre: float = 0.0, flow_axis: int = 0,
              shear_axis: int = 1, base=(0.0, 0.0, 0.0)) -> FlowField:
    """Parabolic profile of seed 001 eq. 4.14 / Table 4.1 (see module docstring)."""
    if half_width <= 0:
        raise ValueError(f"parabolic field: half_width must be > 0, got {half_width}")
    if flow_axis == shear_axis or not (0 <= flow_axis < 3 and 0 <= shear_axis < 3):
        raise ValueError("parabolic field: flow_axis and shear_axis must be distinct axes 0, 1 or 2")
    base = np.asarray(base, dtype=np.float64)
    return _analytic(KIND_PARABOLIC, [flow_axis, shear_axis, peak, centre, half_width, *base])


def simple_shear(rate: float) -> FlowField:
    """Simple shear ``u_x = rate * y`` (rate in 1/s)."""
    return _analytic(KIND_SIMPLE_SHEAR, [rate])


def solid_rotation(angular_velocity, centre=(0.0, 0.0, 0.0)) -> FlowField:
    """Solid-body rotation ``V = Omega x (x - centre)`` (Omega in rad/s)."""
    angular_velocity = np.asarray(angular_velocity, dtype=np.float64)
    return _analytic(KIND_SOLID_ROTATION, [*angular_velocity, *np.asarray(centre, dtype=np.float64)])
