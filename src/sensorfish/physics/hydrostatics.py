"""Weight and buoyancy in the body frame (seed 001 section 3.2)."""

from __future__ import annotations

from numba import njit


@njit(cache=True, inline="always")
def hydrostatic_into(mass, displaced_mass, r_g, g_body, out):
    """Weight at the centre of mass and buoyancy at the origin, seed 001 eq. 3.19.

    ``g_body = Q g_inertial``; for gravity along +z this is g (Q13, Q23, Q33) and
    F = (W - B)(Q13, Q23, Q33), K = y_g W Q33 - z_g W Q23, M = z_g W Q13 - x_g W Q33,
    N = x_g W Q23 - y_g W Q13 (origin at the centre of buoyancy, so buoyancy has no moment).
    """
    for i in range(3):
        out[i] = (mass - displaced_mass) * g_body[i]
    wx, wy, wz = mass * g_body[0], mass * g_body[1], mass * g_body[2]
    out[3] = r_g[1] * wz - r_g[2] * wy
    out[4] = r_g[2] * wx - r_g[0] * wz
    out[5] = r_g[0] * wy - r_g[1] * wx
