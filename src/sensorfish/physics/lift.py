"""Hoerner body lift of a slender body of revolution (seed 001 section 3.5).

Y_L = -1/2 rho d^2 C_yd_beta |u_r| v_r,  Z_L = -1/2 rho d^2 C_yd_beta |u_r| w_r   (eqs. 3.42-3.43)
acting at the centre of pressure 0.65 L behind the *leading* end (Hoerner: 0.6-0.7 L). The seed
prints x_cp = -0.65 L - x_g (eq. 3.44) in a nose-origin convention about the centre of mass;
in this package's frame (origin at the centre of buoyancy, nose at +L/2, moments about the
origin) that point is x_cp = L/2 - 0.65 L = -0.15 L for flow from the nose, and +0.15 L for
flow from the tail. The moments are r_cp x F: M_L = -x_cp Z_L, N_L = x_cp Y_L.

Departure from the seed: the seed writes Y_L = Y_uvl u v, which reverses the lift of a body
moving tail-first; |u_r| keeps the lift opposed to the cross-flow for either direction, as
the symmetry of a cylinder requires.

The lift slope (eq. 3.41 is garbled in the transcript) is a body parameter; its default
C_yd_beta = c_y_beta (L/d) takes c_y_beta = 0.15 per radian, back-derived from Prestero's
(2001) Hoerner-based REMUS value C_yd_beta = 1.2 at L/d = 7.97. Fit it from captive tests when
they exist (see :mod:`sensorfish.vehicles`).
"""

from __future__ import annotations

from numba import njit

DEFAULT_LIFT_SLOPE_PER_LENGTH_RATIO = 0.15
CENTRE_OF_PRESSURE_FROM_LEADING_END = 0.65


def default_lift_slope(length: float, diameter: float) -> float:
    """Default Hoerner body-lift slope C_yd_beta (per radian) for the given L/d (see module docstring)."""
    return DEFAULT_LIFT_SLOPE_PER_LENGTH_RATIO * length / diameter


@njit(cache=True, inline="always")
def hoerner_lift_into(density, diameter, length, lift_slope, relative_velocity_body, out):
    """Body lift force and moment about the origin (eqs. 3.42-3.47, frame-converted) into ``out[0:6]``."""
    u, v, w = relative_velocity_body[0], relative_velocity_body[1], relative_velocity_body[2]
    factor = -0.5 * density * diameter * diameter * lift_slope * abs(u)
    lift_y = factor * v
    lift_z = factor * w
    x_cp = (0.5 - CENTRE_OF_PRESSURE_FROM_LEADING_END) * length
    if u < 0.0:
        x_cp = -x_cp
    out[0] = 0.0
    out[1] = lift_y
    out[2] = lift_z
    out[3] = 0.0
    out[4] = -x_cp * lift_z
    out[5] = x_cp * lift_y
