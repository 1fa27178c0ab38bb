"""Right-hand side of the 13-state equations of motion, seed 001 eqs. 4.1-4.8.

State: inertial position (3), quaternion (e1, e2, e3, e4) scalar last (4), body velocity
(u, v, w) of the origin (centre of buoyancy) (3), body rates (p, q, r) (3).

    (M_RB + M_A) nu' = tau_HS + tau_FK + M_A nu_f' - C_A(nu_r) nu_r - c_RB(nu) + tau_D + tau_L

so nu' = H (...) with H = (M_RB + M_A)^-1 computed once per body (eq. 4.3-4.6). Here
nu_r = nu - nu_f is the velocity relative to the ambient flow, nu_f = (V_b, omega_b) the flow
velocity and angular velocity (1/2 curl V) in body axes (eqs. 3.3-3.5), and nu_f' their rate
of change along the body's path in body axes (eqs. 3.10-3.14):

    V_b'     = (grad V)_b v - Omega x V_b + Q dV/dt               (eq. 3.11)
    omega_b' = Q (grad omega) Q^T v - Omega x omega_b + Q d(omega)/dt   (eq. 3.12-3.14)

tau_FK = rho Vol Q DV/Dt (DV/Dt = dV/dt + (grad V) V) is the force of the undisturbed flow's
pressure gradient (the Froude-Krylov force of Maxey & Riley 1983, which seed 001 cites): the
seed's equations omit it, but without it a neutrally buoyant body cannot follow a curved or
accelerating flow. It acts at the centre of buoyancy (no moment about the origin).

The low-Re model (Appendix A) drops the Kirchhoff velocity terms C_A(nu_r) nu_r: they are
inertial (O(Re) against the viscous forces) and absent from creeping flow, where a torque-free
spheroid settles without turning (no Munk moment). The added-mass acceleration coupling and the
fluid-acceleration force stay (Maxey & Riley).

A coefficient-based vehicle (``MODEL_COEFFICIENTS``, seed 002 eq. 3) replaces tau_D + tau_L by
its hydrodynamic polynomial tau_H(nu_r, delta) (seed 002 eq. 7, :mod:`sensorfish.physics.coefficients`);
its C_A(nu_r) nu_r enters only where the polynomial does not already hold it (seed 002 eq. 6).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..fields.base import FLOW_DVDT, FLOW_DVORTICITY_DT, FLOW_GRADIENT, FLOW_VORTICITY_GRAD, STATUS_OK
from ..fields.sampling import sample_flow
from ..physics.added_mass import added_mass_coriolis_into
from ..physics.body import MODEL_COEFFICIENTS, MODEL_LOW_RE, SHAPE_CYLINDER, SHAPE_SPHERE
from ..physics.coefficients import N_VARIABLES, coefficient_table_loads_into
from ..physics.drag import (axial_drag_speed_factor, cylinder_drag_speed_factor, disk_friction_moment,
                            roll_friction_torque_per_length, sphere_drag_speed_factor)
from ..physics.hydrostatics import hydrostatic_into
from ..physics.lift import hoerner_lift_into
from ..physics.low_re import HARPER_CHANG_SCRATCH, harper_chang_lift_into, jeffery_torque_into
from ..physics.rigid_body import rigid_body_coriolis_into
from ..physics.rotation import quaternion_rate, rotation_matrix_into

STATE_SIZE = 13


@njit(cache=True, inline="always")
def flow_angular_velocity_into(gradient, out):
    """omega = 1/2 curl V from the gradient dV_i/dx_j (seed 001 eq. 3.3)."""
    out[0] = 0.5 * (gradient[2, 1] - gradient[1, 2])
    out[1] = 0.5 * (gradient[0, 2] - gradient[2, 0])
    out[2] = 0.5 * (gradient[1, 0] - gradient[0, 1])


# Small dense products written as loops: inside a kernel called millions of times, BLAS calls
# and temporary arrays cost more than the arithmetic.

@njit(cache=True, inline="always")
def mat_vec_into(M, x, out):
    for i in range(M.shape[0]):
        acc = 0.0
        for j in range(M.shape[1]):
            acc += M[i, j] * x[j]
        out[i] = acc


@njit(cache=True, inline="always")
def mat_t_vec_into(M, x, out):
    for i in range(M.shape[1]):
        acc = 0.0
        for j in range(M.shape[0]):
            acc += M[j, i] * x[j]
        out[i] = acc


@njit(cache=True, inline="always")
def rotate_tensor_into(Q, G, out):
    """out = Q G Q^T (a tensor from inertial to body axes, seed 001 eq. 3.7)."""
    for i in range(3):
        for j in range(3):
            acc = 0.0
            for k in range(3):
                for m in range(3):
                    acc += Q[i, k] * G[k, m] * Q[j, m]
            out[i, j] = acc


@njit(cache=True, inline="always")
def cross_into(a, b, out):
    out[0] = a[1] * b[2] - a[2] * b[1]
    out[1] = a[2] * b[0] - a[0] * b[2]
    out[2] = a[0] * b[1] - a[1] * b[0]


@njit(cache=True, inline="always")
def high_re_drag_into(body, velocity_rel, omega_rel, gradient_body, out):
    """Axial drag (eq. 3.36), strip-integrated cross-flow drag (eq. 3.38-3.40) and roll friction.

    The cross-flow at station x is that of the body surface point relative to the local flow,
    v + Omega x (x e1) - (V_b + (grad V)_b x e1): it handles combined translation, rotation and
    shear without the seed's separate (garbled) q|q|, r|r| coefficients. Roll: skin friction
    on the sides (per strip) and, for a cylinder, on the end caps, continuous in the spin
    Reynolds number (``physics.drag.roll_friction_torque_per_length``, ``disk_friction_moment``;
    the seed has K_p|p| = 0, which leaves roll undamped).
    """
    for i in range(6):
        out[i] = 0.0
    rho = body.fluid_density
    nu = body.kinematic_viscosity
    if body.shape == SHAPE_SPHERE:
        speed = np.sqrt(velocity_rel[0] ** 2 + velocity_rel[1] ** 2 + velocity_rel[2] ** 2)
        factor = -0.5 * rho * body.frontal_area * sphere_drag_speed_factor(speed, body.diameter, nu)
        radius = 0.5 * body.diameter
        for i in range(3):
            out[i] = factor * velocity_rel[i]
            out[3 + i] = -8.0 * np.pi * body.viscosity * radius**3 * omega_rel[i]
        return
    u_rel = velocity_rel[0]
    out[0] = -0.5 * rho * body.frontal_area * axial_drag_speed_factor(
        abs(u_rel), body.diameter, nu, body.axial_cd_high_re, body.k_axial) * u_rel
    # omega_rel already removes the flow rotation, so only the strain part of the local flow remains
    strain_yx = 0.5 * (gradient_body[1, 0] + gradient_body[0, 1])
    strain_zx = 0.5 * (gradient_body[2, 0] + gradient_body[0, 2])
    friction_radius = -1.0
    friction_per_length = 0.0
    # sums in locals, not in out[]: the compiler cannot rule out out aliasing the body's strip
    # arrays, so it would store and reload the four sums at every node
    sum_y = sum_z = sum_roll = sum_pitch = sum_yaw = 0.0
    for k in range(body.strip_x.shape[0]):
        x = body.strip_x[k]
        radius = body.strip_radius[k]
        section = 2.0 * radius
        rel_y = velocity_rel[1] + (omega_rel[2] - strain_yx) * x
        rel_z = velocity_rel[2] - (omega_rel[1] + strain_zx) * x
        speed = np.sqrt(rel_y * rel_y + rel_z * rel_z)
        factor = -0.5 * rho * section * cylinder_drag_speed_factor(speed, section, nu) * body.strip_weight[k]
        force_y = factor * rel_y
        force_z = factor * rel_z
        sum_y += force_y
        sum_z += force_z
        sum_pitch += -x * force_z
        sum_yaw += x * force_y
        if radius != friction_radius:  # a cylinder's strips share one radius: evaluate the law once
            friction_radius = radius
            friction_per_length = roll_friction_torque_per_length(omega_rel[0], radius, rho, body.viscosity)
        sum_roll += friction_per_length * body.strip_weight[k]
    out[1], out[2], out[3], out[4], out[5] = sum_y, sum_z, sum_roll, sum_pitch, sum_yaw
    if body.shape == SHAPE_CYLINDER:
        out[3] += disk_friction_moment(omega_rel[0], 0.5 * body.diameter, rho, body.viscosity)


# scratch layout of rigid_body_rhs_into (the caller owns it: no allocation per call)
_Q, _GB, _SB, _VG = 0, 9, 18, 27                       # 3x3 blocks
_VB, _WE, _WB, _T1, _T2, _T3 = 36, 39, 42, 45, 48, 51  # 3-vectors
_NU, _NUR, _NUF, _TAU, _PART, _NUDOT = 54, 60, 66, 72, 78, 84  # 6-vectors
_EXTRA = 90  # the low-Re shear lift's or the coefficient table's own scratch
RHS_SCRATCH = _EXTRA + max(HARPER_CHANG_SCRATCH, N_VARIABLES)


@njit(cache=True)
def rigid_body_rhs(t, state, body, field, deriv, flow):
    """Fill ``deriv`` (13) with d(state)/dt; ``flow`` is scratch of length FLOW_SIZE. Returns a status."""
    return rigid_body_rhs_into(t, state, body, field, deriv, flow, np.empty(RHS_SCRATCH))


@njit(cache=True, _nrt=False)
def rigid_body_rhs_into(t, state, body, field, deriv, flow, work):
    """``rigid_body_rhs`` with caller-owned scratch ``work`` (RHS_SCRATCH), for the integrators' loops.

    Compiled without reference counting (``_nrt=False``; it allocates nothing, and its helpers
    are inlined into it): otherwise every call increfs and decrefs each array of its
    arguments (the body and field tuples hold over twenty), atomic updates that perf showed
    to be about two thirds of its time. The equations themselves are
    :func:`rigid_body_rhs_sampled`, an ordinary compiled call (also without reference
    counting): inlined at Numba's IR level it doubled the tracker's time per step, passive
    tracers' included (benchmarks/RESULTS.md, reconstruction round 16).
    """
    status = sample_flow(field, state[0:3], t, flow)
    if status != STATUS_OK:
        for i in range(STATE_SIZE):
            deriv[i] = np.nan
        return status
    rigid_body_rhs_sampled(state, body, flow, deriv, work)
    return STATUS_OK


@njit(cache=True, _nrt=False)
def rigid_body_rhs_sampled(state, body, flow, deriv, work):
    """``rigid_body_rhs_into`` for a flow already sampled at ``state[0:3]`` (``flow``, the layout
    of :mod:`sensorfish.fields.base`), e.g. one the filter adds its flow-error estimate to
    (:func:`sensorfish.estimation.navigation.model_rates`)."""
    Q = work[_Q:_Q + 9].reshape((3, 3))
    G_b = work[_GB:_GB + 9].reshape((3, 3))
    G_e = flow[FLOW_GRADIENT:FLOW_GRADIENT + 9].reshape((3, 3))
    vort_grad_b = work[_VG:_VG + 9].reshape((3, 3))
    V_b, omega_e, omega_b = work[_VB:_VB + 3], work[_WE:_WE + 3], work[_WB:_WB + 3]
    t1, t2, t3 = work[_T1:_T1 + 3], work[_T2:_T2 + 3], work[_T3:_T3 + 3]
    nu, nu_r, nu_f_rate = work[_NU:_NU + 6], work[_NUR:_NUR + 6], work[_NUF:_NUF + 6]
    tau, part, nu_dot = work[_TAU:_TAU + 6], work[_PART:_PART + 6], work[_NUDOT:_NUDOT + 6]
    e = state[3:7]
    v = state[7:10]
    w = state[10:13]
    rotation_matrix_into(e, Q)

    mat_vec_into(Q, flow[0:3], V_b)                                  # eq. 3.4
    rotate_tensor_into(Q, G_e, G_b)                                  # eq. 3.7
    flow_angular_velocity_into(G_e, omega_e)                         # eq. 3.3
    mat_vec_into(Q, omega_e, omega_b)                                # eq. 3.5
    # flow velocity rate along the path, eq. 3.11: (grad V)_b v - W x V_b + Q dV/dt
    mat_vec_into(G_b, v, t1)
    cross_into(w, V_b, t2)
    mat_vec_into(Q, flow[FLOW_DVDT:FLOW_DVDT + 3], t3)
    for i in range(3):
        nu_f_rate[i] = t1[i] - t2[i] + t3[i]
    # flow angular velocity rate, eqs. 3.12-3.14: Q (grad omega) Q^T v - W x omega_b + Q d(omega)/dt
    rotate_tensor_into(Q, flow[FLOW_VORTICITY_GRAD:FLOW_VORTICITY_GRAD + 9].reshape((3, 3)), vort_grad_b)
    mat_vec_into(vort_grad_b, v, t1)
    cross_into(w, omega_b, t2)
    mat_vec_into(Q, flow[FLOW_DVORTICITY_DT:FLOW_DVORTICITY_DT + 3], t3)
    for i in range(3):
        nu_f_rate[3 + i] = t1[i] - t2[i] + t3[i]
    for i in range(3):
        nu[i] = v[i]
        nu[3 + i] = w[i]
        nu_r[i] = v[i] - V_b[i]
        nu_r[3 + i] = w[i] - omega_b[i]

    mat_vec_into(Q, body.gravity, t1)
    hydrostatic_into(body.mass, body.displaced_mass, body.center_of_mass, t1, tau)   # eq. 3.19
    # Froude-Krylov: rho Vol Q DV/Dt with DV/Dt = dV/dt + (grad V) V
    mat_vec_into(G_e, flow[0:3], t2)
    for i in range(3):
        t2[i] += flow[FLOW_DVDT + i]
    mat_vec_into(Q, t2, t3)
    for i in range(3):
        tau[i] += body.displaced_mass * t3[i]
    mat_vec_into(body.added_mass, nu_f_rate, part)                   # eq. 3.33, flow acceleration
    for i in range(6):
        tau[i] += part[i]
    if body.hydrodynamics != MODEL_LOW_RE and body.added_mass_coriolis:
        added_mass_coriolis_into(body.added_mass, nu_r, part)        # eq. 3.33, Kirchhoff terms
        for i in range(6):
            tau[i] -= part[i]
    rigid_body_coriolis_into(body.mass, body.center_of_mass, body.inertia_origin, nu, part)  # eq. 2.22
    for i in range(6):
        tau[i] -= part[i]

    if body.hydrodynamics == MODEL_LOW_RE:
        for i in range(3):
            t1[i] = V_b[i] - v[i]
        drag_scale = np.pi * body.viscosity * body.semi_minor                  # eq. A.1
        for i in range(3):
            tau[i] += drag_scale * body.translation_dyadic[i] * t1[i]
        harper_chang_lift_into(Q, body.translation_dyadic, body.semi_minor, body.viscosity,
                               body.kinematic_viscosity, G_e, t1, t2, work[_EXTRA:])  # eqs. A.5-A.14
        strain_b = work[_SB:_SB + 9].reshape((3, 3))
        for i in range(3):
            for j in range(3):
                strain_b[i, j] = 0.5 * (G_b[i, j] + G_b[j, i])
        jeffery_torque_into(body.jeffery, body.aspect_ratio, strain_b, omega_b, w, t3)  # eq. A.17
        for i in range(3):
            tau[i] += t2[i]
            tau[3 + i] += t3[i]
    elif body.hydrodynamics == MODEL_COEFFICIENTS:
        # constant deflections are folded into the table's values, so no controls are passed
        coefficient_table_loads_into(body.coefficient_terms, nu_r, work[0:0], part, work[_EXTRA:])  # seed 002 eq. 7
        for i in range(6):
            tau[i] += part[i]
    else:
        high_re_drag_into(body, nu_r[0:3], nu_r[3:6], G_b, part)              # eqs. 3.36-3.40
        for i in range(6):
            tau[i] += part[i]
        if body.shape != SHAPE_SPHERE:
            hoerner_lift_into(body.fluid_density, body.diameter, body.length, body.lift_slope,
                              nu_r[0:3], part)                                 # eqs. 3.41-3.47
            for i in range(6):
                tau[i] += part[i]

    mat_vec_into(body.inverse_mass, tau, nu_dot)                     # eq. 4.6, H = C^-1
    mat_t_vec_into(Q, v, t1)                                         # eq. 4.7
    for i in range(3):
        deriv[i] = t1[i]
    quaternion_rate(e, w, deriv[3:7])                                # eq. 4.5
    for i in range(6):
        deriv[7 + i] = nu_dot[i]
