"""Drag correlations continuous in Reynolds number, and the strip-integrated drag.

Seed 001 section 3.4 gives the high-Re forms (axial Table 3.1, cross-flow slender-body strip
integral with c_dc = 1.1, eqs. 3.36-3.40) and asks for a bridge to creeping flow (Fig. 3.1;
eq. 3.39 is garbled in the transcript). The bridges used here:

* sphere (Re on diameter): Clift & Gauvin (1970)
  C_D = 24/Re (1 + 0.15 Re^0.687) + 0.42 / (1 + 42500 Re^-1.16); -> 24/Re (Stokes) as Re -> 0.
* cylinder in cross-flow (Re on diameter): Lamb's Oseen solution C_D = 8 pi / (Re (2.002 - ln Re))
  for Re <~ 0.1, White's (1991) C_D = 1.1 + 10 Re^(-2/3) (high-Re limit raised from 1.0 to the
  seed's 1.1) above Re ~ 1, blended with a smoothstep in log Re over 0.1..1, so C_D and its
  derivative are continuous.
* cylinder along its axis: C_D = C_D,inf(L/d) + 4 k_axial / Re, with C_D,inf from Table 3.1 and
  k_axial the creeping-flow axial resistance of the spheroid of the same L/d (Brenner, seed 001
  eq. A.4), so the axial force tends to pi mu (d/2) k_axial u at low Re (the 24/Re law for L = d).
The drag crisis (Re_d ~ 2e5) is not modelled: the seed's constant coefficients are kept above it.

Roll (spin about the body axis) is damped by skin friction only, which the seed omits
(K_p|p| = 0); :func:`roll_friction_torque_per_length` and :func:`disk_friction_moment` give
it, continuous in the spin Reynolds number ``Re = |omega| a^2 / nu`` from creeping flow to the
turbulent boundary layer (a spinning Sensor Fish, a = 12 mm at 500 rad/s, is at Re ~ 7e4):

* cylinder side, per unit length, ``T' = pi rho C_f omega|omega| a^4`` with the larger of
  the creeping ``C_f = 4 / Re`` (the exact unbounded Stokes solution, T' = 4 pi mu a^2 omega)
  and Theodorsen & Regier's (1944) turbulent law ``1/sqrt(C_f) = -0.6 + 4.07 log10(Re
  sqrt(C_f))`` (C_f = tau_w / (rho (omega a)^2 / 2)); the two cross near Re ~ 100, which stands
  in for a transition that is not sharply defined for a cylinder spinning in open water;
* flat end caps (one face each, together a disk wetted on both sides), ``M = C_M rho
  omega|omega| R^5 / 2`` with the largest of the Stokes disk (M = 32/3 mu omega R^3, C_M =
  64/(3 Re)), von Karman's laminar ``C_M = 3.87 / sqrt(Re)`` and turbulent ``C_M = 0.146
  Re^-0.2`` (Schlichting, Boundary-Layer Theory, ch. 5 and 21).
"""

from __future__ import annotations

import numpy as np
from numba import njit

# Hoerner via Munson et al.: axial drag of a cylinder parallel to the flow, Re > 1e5 (Table 3.1)
AXIAL_DRAG_TABLE_L_OVER_D = np.array([0.5, 1.0, 2.0, 4.0])
AXIAL_DRAG_TABLE_CD = np.array([1.1, 0.93, 0.83, 0.85])
CROSS_FLOW_CD_HIGH_RE = 1.1  # Hoerner's cylinder cross-flow coefficient, seed 001 eq. 3.38


def axial_drag_coefficient_table(length_over_diameter: float) -> float:
    """C_D of a cylinder parallel to the flow at Re > 1e5, Table 3.1, linear in L/d, held at the ends."""
    return float(np.interp(length_over_diameter, AXIAL_DRAG_TABLE_L_OVER_D, AXIAL_DRAG_TABLE_CD))


def streamlined_axial_drag_coefficient(length_over_diameter: float, skin_friction: float = 0.004) -> float:
    """Hoerner's streamlined-body axial drag on frontal area (seed 001 eq. 3.37, as in Prestero 2001).

    C_D = c_f (pi A_p / A_f) (1 + 60 / (L/d)^3 + 0.0025 (L/d)), with A_p / A_f = 4 (L/d) / pi for
    a body of projected area L d; used for spheroids. ``skin_friction`` is the turbulent
    flat-plate (Schoenherr) value at Re_L ~ 1e6.
    """
    ld = length_over_diameter
    return skin_friction * 4.0 * ld * (1.0 + 60.0 / ld**3 + 0.0025 * ld)


@njit(cache=True)
def sphere_drag_coefficient(reynolds):
    """Clift & Gauvin (1970) sphere drag, continuous from Stokes (24/Re) to Re ~ 3e5."""
    if reynolds <= 0.0:
        return np.inf
    return 24.0 / reynolds * (1.0 + 0.15 * reynolds**0.687) + 0.42 / (1.0 + 42500.0 * reynolds**-1.16)


# Lomont's magic constant for the inverse cube root of a double: subtracting a third of the bit
# pattern divides the exponent by -3 and starts within 3.5 % of x^(-1/3) for any normal x > 0
_INVERSE_CUBE_ROOT_MAGIC = 0x553EF0FF289DD796


@njit(cache=True)
def inverse_cube_root(x):
    """x^(-1/3) for a finite x > 0, within about one ulp.

    The strip drag needs Re^(-2/3) at every node of every right-hand side, where libm's pow
    costs ~15 ns and np.cbrt (libm cbrt) no less. With the residual r = 1 - x y^3, the root is
    y (1 - r)^(-1/3) = y (1 + r/3 + 2 r^2/9 + 14 r^3/81 + ...); two steps of that series cut
    at r^3 converge at fourth order from the bit-pattern start (3.4e-2 -> 1.7e-5 -> rounding)
    with no division, ~6 ns.
    """
    y = np.int64(_INVERSE_CUBE_ROOT_MAGIC - np.float64(x).view(np.int64) // 3).view(np.float64)
    for _ in range(2):
        r = 1.0 - x * (y * y * y)
        y += y * r * (1.0 / 3.0 + r * (2.0 / 9.0 + r * (14.0 / 81.0)))
    return y


@njit(cache=True)
def cylinder_cross_flow_drag_coefficient(reynolds):
    """Cross-flow drag of a circular cylinder per unit length, Lamb (Re -> 0) to Hoerner's 1.1."""
    if reynolds <= 0.0:
        return np.inf
    lamb = 0.0
    if reynolds < 1.0:
        lamb = 8.0 * np.pi / (reynolds * (2.002 - np.log(reynolds)))
        if reynolds <= 0.1:
            return lamb
    r = inverse_cube_root(reynolds)
    high = CROSS_FLOW_CD_HIGH_RE + 10.0 * (r * r)  # White's 10 Re^(-2/3)
    if reynolds >= 1.0:
        return high
    s = np.log10(reynolds) + 1.0  # 0 at Re = 0.1, 1 at Re = 1
    w = s * s * (3.0 - 2.0 * s)
    return (1.0 - w) * lamb + w * high


@njit(cache=True)
def axial_drag_coefficient(reynolds, cd_high_re, k_axial):
    """Axial C_D continuous in Re: Table 3.1 value plus the creeping-flow term 4 k_axial / Re."""
    if reynolds <= 0.0:
        return np.inf
    return cd_high_re + 4.0 * k_axial / reynolds


# The force is -1/2 rho A (C_D |U|) U. C_D |U| stays finite as U -> 0 (C_D ~ 1/Re), so the
# kernels use these "C_D times speed" forms, which have no 0 * inf at rest.

@njit(cache=True)
def sphere_drag_speed_factor(speed, diameter, kinematic_viscosity):
    """C_D(Re) |U| for a sphere (Clift-Gauvin), regular at U = 0 (limit 24 nu / d)."""
    if speed <= 0.0:
        return 24.0 * kinematic_viscosity / diameter
    return sphere_drag_coefficient(speed * diameter / kinematic_viscosity) * speed


@njit(cache=True)
def cylinder_drag_speed_factor(speed, diameter, kinematic_viscosity):
    """C_D(Re) |U| for a cylinder in cross-flow, regular at U = 0 (Lamb's limit is 0)."""
    if speed <= 0.0:
        return 0.0
    return cylinder_cross_flow_drag_coefficient(speed * diameter / kinematic_viscosity) * speed


@njit(cache=True)
def axial_drag_speed_factor(speed, diameter, kinematic_viscosity, cd_high_re, k_axial):
    """C_D(Re) |U| along the axis: cd_high_re |U| + 4 k_axial nu / d (see module docstring)."""
    return cd_high_re * speed + 4.0 * k_axial * kinematic_viscosity / diameter


# Theodorsen-Regier with s = 1/sqrt(C_f) and k = 4.07 / ln 10 reads s + k ln s = k ln Re - 0.6, so
# s = k w where w + ln w = z = ln Re - 0.6 / k - ln k: w is Wright's omega function of z
_THEODORSEN_K = 4.07 / np.log(10.0)
_THEODORSEN_Z0 = 0.6 / _THEODORSEN_K + np.log(_THEODORSEN_K)


@njit(cache=True)
def rotating_cylinder_friction_coefficient(reynolds):
    """C_f of a cylinder spinning about its axis: max(4/Re, Theodorsen-Regier turbulent) (module docstring).

    The turbulent root is Wright's omega w(z) (see ``_THEODORSEN_K``), found as in Lawrence,
    Corless & Jeffrey (2012, ACM TOMS Algorithm 917): the asymptotic start z - ln z + ln z / z,
    within 2.7 % for z >= 3 (Re >= 50), and Fritsch, Shafer & Crowley's (1973) fourth-order
    iteration, twice (2.7e-2 -> 2e-9 -> rounding). Four logarithms in all, against six log10
    and twelve divisions for the Newton iteration on s it replaces.
    """
    laminar = 4.0 / reynolds
    if reynolds < 50.0:  # the turbulent law has no meaning (nor a positive root) this low
        return laminar
    z = np.log(reynolds) - _THEODORSEN_Z0
    lz = np.log(z)
    w = z - lz + lz / z
    for _ in range(2):
        r = z - w - np.log(w)
        q = 2.0 * (1.0 + w) * (1.0 + w + (2.0 / 3.0) * r)
        w *= 1.0 + r * (q - r) / ((1.0 + w) * (q - 2.0 * r))
    s = _THEODORSEN_K * w
    turbulent = 1.0 / (s * s)
    return max(laminar, turbulent)


@njit(cache=True)
def roll_friction_torque_per_length(spin_rate, radius, density, viscosity):
    """Axial torque per unit length (N m / m) opposing ``spin_rate`` (rad/s, relative to the fluid's
    rotation); ``viscosity`` is the dynamic viscosity (Pa s)."""
    if spin_rate == 0.0 or viscosity <= 0.0:  # an inviscid fluid has no skin friction
        return 0.0
    reynolds = abs(spin_rate) * radius * radius * density / viscosity
    cf = rotating_cylinder_friction_coefficient(reynolds)
    return -np.pi * density * cf * spin_rate * abs(spin_rate) * radius**4


@njit(cache=True)
def disk_friction_moment(spin_rate, radius, density, viscosity):
    """Axial moment (N m) on a disk of ``radius`` wetted on both faces, opposing ``spin_rate``
    (module docstring); ``viscosity`` is the dynamic viscosity (Pa s)."""
    if spin_rate == 0.0 or viscosity <= 0.0:
        return 0.0
    reynolds = abs(spin_rate) * radius * radius * density / viscosity
    cm = max(64.0 / (3.0 * reynolds), 3.87 / np.sqrt(reynolds), 0.146 * reynolds**-0.2)
    return -0.5 * density * cm * spin_rate * abs(spin_rate) * radius**5

