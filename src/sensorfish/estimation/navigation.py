"""The model-aided navigation filter: Numba kernels for propagation, linearisation and updates.

Design (the reasons are in ``docs/reconstruction.md``):

* **Process model.** Translation is the 6-DOF hydrodynamic model of the body in the field
  at the estimated position (:func:`sensorfish.dynamics.rhs.rigid_body_rhs_sampled`: drag, added
  mass, lift, gravity/buoyancy, Froude-Krylov, relative to the interpolated flow), with the
  body rates taken from the bias- and scale-corrected gyroscope, plus a disturbance
  acceleration ``d`` (body axes, first-order Gauss-Markov) that carries model error and
  turbulence. Rotation is integrated from the gyroscope (exact rotation-vector steps).
  The nominal state is propagated at the IMU rate with Heun's method (on the inertial velocity).
* **Error state** (``NX = 31``): position (inertial, 3), body velocity (3), attitude (a
  body-axes rotation vector, :mod:`sensorfish.estimation.attitude`, 3), disturbance
  acceleration (3), accelerometer bias (3), gyro bias (3), gyro scale-factor error (3),
  pressure bias (1), magnetometer bias (3), flow error (inertial velocity added to the
  field's, first-order Gauss-Markov: the CFD's error, 3), magnetometer scale-factor error
  (the soft iron's diagonal, 3: the reading is ``(I + diag(s_m)) Q e_m + b_m``).
* **Covariance** is propagated every ``jacobian_samples`` IMU samples with a transition
  ``I + F dt + (F dt)^2 / 2``, where the model rows of ``F`` are forward differences of the
  model over position, velocity, attitude and body rate, and the kinematic rows are
  analytic. Filter epochs (updates, smoother nodes, outputs) are ``epoch_samples`` long.
* **Measurements** at each epoch, as means over the epoch's valid samples compared with
  the mean of the model's prediction over the same samples: specific force at the
  accelerometer (model acceleration + d + rotation terms - gravity + bias), pressure at the
  port (field pressure where the field has it, hydrostatic otherwise, + bias),
  magnetometer (Earth's field in body axes as its filter delays it, scaled, + bias), and position
  fixes. Each group is a gated Joseph-form update (:func:`sensorfish.estimation.kalman.joseph_update`).

Where the field cannot be sampled (outside the grid, inside a solid) the model falls back to
"inertial velocity constant" and the disturbance takes the full unmodelled acceleration.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..dynamics.rhs import RHS_SCRATCH, rigid_body_rhs_sampled
from ..fields.base import FLOW_PRESSURE, FLOW_SIZE, FLOW_VELOCITY, SOLID_DISTANCE, SOLID_NORMAL, SOLID_SIZE, STATUS_OK
from ..fields.interpolation import rotation_entries
from ..fields.sampling import sample_flow, sample_solids
from ..physics.rotation import rotation_matrix
from .attitude import rotate_body
from .kalman import joseph_update, symmetrise

# nominal state layout
N_P, N_E, N_V, N_D, N_BA, N_BG, N_SG, N_BP, N_BM, N_DV, N_SM = 0, 3, 7, 10, 13, 16, 19, 22, 23, 26, 29
NOM = 32
# error state layout
X_P, X_V, X_TH, X_D, X_BA, X_BG, X_SG, X_BP, X_BM, X_DV, X_SM = 0, 3, 6, 9, 12, 15, 18, 21, 22, 25, 28
NX = 31
ERROR_STATE_NAMES = (
    "x", "y", "z", "u", "v", "w", "att_x", "att_y", "att_z", "d_x", "d_y", "d_z",
    "accel_bias_x", "accel_bias_y", "accel_bias_z", "gyro_bias_x", "gyro_bias_y", "gyro_bias_z",
    "gyro_scale_x", "gyro_scale_y", "gyro_scale_z", "pressure_bias", "mag_bias_x", "mag_bias_y", "mag_bias_z",
    "flow_error_x", "flow_error_y", "flow_error_z", "mag_scale_x", "mag_scale_y", "mag_scale_z",
)

# parameter vector of the kernel
(PAR_TAU_D, PAR_Q_D, PAR_Q_D_IMPACT, PAR_Q_GYRO, PAR_Q_BA, PAR_Q_BG, PAR_Q_SG, PAR_Q_BP, PAR_Q_BM, PAR_Q_POS,
 PAR_ACC_N2, PAR_ACC_LSB_VAR, PAR_ACC_FLOOR_VAR, PAR_P_N2, PAR_P_LSB_VAR, PAR_P_MODEL_VAR,
 PAR_M_N2, PAR_M_LSB_VAR, PAR_M_FLOOR_VAR, PAR_GATE_3, PAR_GATE_1, PAR_RHO_G, PAR_SURFACE_Z, PAR_P_ATM,
 PAR_FIELD_PRESSURE, PAR_USE_MAG, PAR_MIN_VALID, PAR_IMPACT_GYRO, PAR_MAG_EVERY, PAR_Q_VEL, PAR_TAU_V,
 PAR_Q_V, PAR_ACC_GAIN_VAR, PAR_SOLID_VAR, PAR_GATE_2, PAR_MAG_DELAY, PAR_Q_SM, PAR_Q_D_OUTSIDE) = range(38)
PAR_SIZE = 38

# measurement groups (columns of the per-epoch diagnostics); the spin-axis groups are the one
# axis of the accelerometer / magnetometer compared while the gyro's spin is read from the field,
# the spin-transverse group the magnetometer's other two axes at the epoch's last sample then
(GROUP_ACCEL, GROUP_PRESSURE, GROUP_MAG, GROUP_FIX, GROUP_SOLID, GROUP_ACCEL_AXIS, GROUP_MAG_AXIS,
 GROUP_MAG_SPIN) = range(8)
GROUP_NAMES = ("accelerometer", "pressure", "magnetometer", "position_fix", "solid_constraint",
               "accelerometer_spin_axis", "magnetometer_spin_axis", "magnetometer_spin_transverse")
GROUP_DOF = (3, 1, 3, 3, 1, 1, 1, 2)
N_GROUPS = 8

# forward-difference steps: position (m), velocity (m/s), attitude (rad), rate (rad/s)
_STEP_P, _STEP_V, _STEP_TH, _STEP_W = 1e-4, 1e-5, 1e-6, 1e-6
_N_LIN = 15  # perturbed quantities: dp, dv, dtheta, domega, flow error


@njit(cache=True)
def corrected_rate(gyro_sample, measured, nom, out):
    """Body rate from a gyro sample: ``w = (g - b_g) / (1 + s_g)`` per axis (gyro model y = (1+s) w + b)
    where ``measured``; an axis the gyro clipped and the magnetometer's spin filled
    (``saturation.py``) is the body rate already, which the gyro's bias and scale factor do not enter
    (as in :func:`system_matrix`)."""
    for i in range(3):
        if measured[i]:
            out[i] = (gyro_sample[i] - nom[N_BG + i]) / (1.0 + nom[N_SG + i])
        else:
            out[i] = gyro_sample[i]


@njit(cache=True)
def model_rates(t, nom, omega, body, field, state13, deriv, flow, pdot, udot):
    """Model position rate (inertial) and body-velocity rate at the nominal state; returns the status.

    ``udot`` excludes the disturbance ``d``. The flow is the field's plus the estimated flow
    error ``dV`` (inertial, locally uniform): the field's sample with ``dV`` added to its
    velocity and its gradients and rates kept, so that the drag reads the velocity relative to
    ``V + dV`` and the Froude-Krylov and added-mass forces the flow acceleration
    ``(grad V)(V + dV)``, whose ``(grad V) dV`` makes the flow error visible to the
    accelerometer wherever the field has gradients (the same accelerations as the field seen
    from a frame moving at ``dV``: ``tests/dynamics/test_invariants.py``). Where the field cannot
    be sampled the body keeps its inertial velocity (``udot = -w x v``), the neutral fallback of
    a drifting probe.
    """
    Q = rotation_matrix(nom[N_E:N_E + 4])
    v = nom[N_V:N_V + 3]
    for i in range(3):
        state13[i] = nom[N_P + i]
        state13[7 + i] = v[i]
        state13[10 + i] = omega[i]
        pdot[i] = Q[0, i] * v[0] + Q[1, i] * v[1] + Q[2, i] * v[2]
    for i in range(4):
        state13[3 + i] = nom[N_E + i]
    status = sample_flow(field, state13[0:3], t, flow)
    if status == STATUS_OK:
        for i in range(3):
            flow[FLOW_VELOCITY + i] += nom[N_DV + i]
        rigid_body_rhs_sampled(state13, body, flow, deriv, np.empty(RHS_SCRATCH))
        for i in range(3):
            udot[i] = deriv[7 + i]
        return status
    udot[0] = -(omega[1] * v[2] - omega[2] * v[1])
    udot[1] = -(omega[2] * v[0] - omega[0] * v[2])
    udot[2] = -(omega[0] * v[1] - omega[1] * v[0])
    return status


@njit(cache=True)
def specific_force(nom, omega, udot, lever, gravity, out):
    """Specific force at the accelerometer, body axes, without the angular-acceleration term.

    ``f = (v' + d) + w x v + w x (w x r) - Q g + b_a`` (rigid-body kinematics, cf.
    :func:`sensorfish.sensors.instrument.specific_force_at`); the ``w' x r`` term is added
    to the epoch mean separately from the gyro's rate change.
    """
    Q = rotation_matrix(nom[N_E:N_E + 4])
    v = nom[N_V:N_V + 3]
    wxr0 = omega[1] * lever[2] - omega[2] * lever[1]
    wxr1 = omega[2] * lever[0] - omega[0] * lever[2]
    wxr2 = omega[0] * lever[1] - omega[1] * lever[0]
    cent0 = omega[1] * wxr2 - omega[2] * wxr1
    cent1 = omega[2] * wxr0 - omega[0] * wxr2
    cent2 = omega[0] * wxr1 - omega[1] * wxr0
    out[0] = udot[0] + nom[N_D] + omega[1] * v[2] - omega[2] * v[1] + cent0
    out[1] = udot[1] + nom[N_D + 1] + omega[2] * v[0] - omega[0] * v[2] + cent1
    out[2] = udot[2] + nom[N_D + 2] + omega[0] * v[1] - omega[1] * v[0] + cent2
    for i in range(3):
        out[i] += nom[N_BA + i] - (Q[i, 0] * gravity[0] + Q[i, 1] * gravity[1] + Q[i, 2] * gravity[2])


@njit(cache=True)
def _keep_inertial_velocity(e_before, nom):
    """Turn the body velocity of ``nom`` (whose attitude was just changed from ``e_before``) so
    that its inertial velocity is unchanged.

    The velocity error state is the inertial velocity error expressed in the nominal body
    axes: true ``v_t = Q(e_t) Q(e)^T (v + dv)``. With the body velocity as the error instead,
    an attitude correction would turn the inertial velocity by the correction (0.2 m/s for 2
    degrees at 6 m/s) into a slip the accelerometer hardly sees: drag is quadratic in a
    small slip, so the linearised model does not tie the velocity to the attitude.
    """
    Q0 = rotation_matrix(e_before)
    Q1 = rotation_matrix(nom[N_E:N_E + 4])
    v_inertial = Q0.T @ nom[N_V:N_V + 3]
    v = Q1 @ v_inertial
    for i in range(3):
        nom[N_V + i] = v[i]


@njit(cache=True)
def _perturbed(nom, omega, index, step, nom_out, omega_out):
    for i in range(NOM):
        nom_out[i] = nom[i]
    for i in range(3):
        omega_out[i] = omega[i]
    if index < 3:
        nom_out[N_P + index] += step
    elif index < 6:
        nom_out[N_V + index - 3] += step
    elif index < 9:
        phi = np.zeros(3)
        phi[index - 6] = step
        rotate_body(nom[N_E:N_E + 4], phi, nom_out[N_E:N_E + 4])
        _keep_inertial_velocity(nom[N_E:N_E + 4], nom_out)
    elif index < 12:
        omega_out[index - 9] += step
    else:
        nom_out[N_DV + index - 12] += step


@njit(cache=True)
def _inertial_acceleration(nom, omega, udot):
    """Inertial acceleration ``Q^T (u' + w x u)`` of the body-velocity rate ``udot`` (``d`` excluded)."""
    v = nom[N_V:N_V + 3]
    a = np.empty(3)
    a[0] = udot[0] + omega[1] * v[2] - omega[2] * v[1]
    a[1] = udot[1] + omega[2] * v[0] - omega[0] * v[2]
    a[2] = udot[2] + omega[0] * v[1] - omega[1] * v[0]
    return rotation_matrix(nom[N_E:N_E + 4]).T @ a


def model_acceleration_along(time_s, position, quaternion, velocity_body, omega_body, body, field,
                             field_time_offset=0.0):
    """(N, 3) inertial acceleration (m/s^2) that the filter's process model gives at each of the
    given states, e.g. a truth's: :func:`model_rates` (no flow error, no ``d``) through
    :func:`_inertial_acceleration`; NaN where the field cannot be sampled. ``time_s`` is on the
    recording's clock and ``field_time_offset`` is the field's clock at its zero, as
    :func:`reconstruct` takes them."""
    state13, deriv, flow = np.empty(13), np.empty(13), np.empty(FLOW_SIZE)
    pdot, udot = np.empty(3), np.empty(3)
    nom = np.zeros(NOM)
    out = np.full((len(time_s), 3), np.nan)
    for j in range(len(time_s)):
        nom[N_P:N_P + 3] = position[j]
        nom[N_E:N_E + 4] = quaternion[j]
        nom[N_V:N_V + 3] = velocity_body[j]
        omega = np.ascontiguousarray(omega_body[j], dtype=float)
        if model_rates(time_s[j] + field_time_offset, nom, omega, body, field, state13, deriv, flow, pdot,
                       udot) == STATUS_OK:
            out[j] = _inertial_acceleration(nom, omega, udot)
    return out


@njit(cache=True)
def linearise_model(t, nom, omega, body, field, lever, Jp, Ju, Jh, state13, deriv, flow):
    """Forward-difference Jacobians of position rate, inertial acceleration (in the nominal body
    axes, for the inertial velocity error) and specific force.

    Columns: position (3), body velocity (3), attitude rotation vector (3), body rate (3),
    flow error (3).
    A perturbation that leaves the field is tried in the other direction; if both fail the
    column is zero (the model gives no information there). Returns the base status.
    """
    pdot0 = np.empty(3)
    udot0 = np.empty(3)
    h0 = np.empty(3)
    pdot1 = np.empty(3)
    udot1 = np.empty(3)
    h1 = np.empty(3)
    back_p = np.empty((3, 1))
    back_u = np.empty((3, 1))
    back_h = np.empty((3, 1))
    nom1 = np.empty(NOM)
    omega1 = np.empty(3)
    status0 = model_rates(t, nom, omega, body, field, state13, deriv, flow, pdot0, udot0)
    specific_force(nom, omega, udot0, lever, body.gravity, h0)
    # the velocity error is inertial (in nominal body axes): differentiate the inertial
    # acceleration a = Q^T (u' + w x u), taken back to the nominal body axes
    Q0 = rotation_matrix(nom[N_E:N_E + 4])
    a0 = _inertial_acceleration(nom, omega, udot0)
    for col in range(_N_LIN):
        if col < 3:
            step = _STEP_P
        elif col < 6:
            step = _STEP_V
        elif col < 9:
            step = _STEP_TH
        elif col < 12:
            step = _STEP_W
        else:
            step = _STEP_V
        _perturbed(nom, omega, col, step, nom1, omega1)
        status = model_rates(t, nom1, omega1, body, field, state13, deriv, flow, pdot1, udot1)
        if status != status0:
            step = -step
            _perturbed(nom, omega, col, step, nom1, omega1)
            status = model_rates(t, nom1, omega1, body, field, state13, deriv, flow, pdot1, udot1)
        if status != status0:
            for i in range(3):
                Jp[i, col] = 0.0
                Ju[i, col] = 0.0
                Jh[i, col] = 0.0
            continue
        _difference_column(nom1, omega1, udot1, pdot1, pdot0, a0, h0, Q0, lever, body.gravity, step, col, Jp, Ju, Jh,
                           h1)
        if col < 3 and step > 0.0:
            # the field's velocity gradient jumps across a cell face (the derivative of a
            # trilinear interpolant): a step across one turns that jump into a derivative of
            # ~1e4 /s^2 that is not there. The other side's difference is taken too and the
            # smaller kept; both agree to the step's order inside a cell.
            _perturbed(nom, omega, col, -step, nom1, omega1)
            if model_rates(t, nom1, omega1, body, field, state13, deriv, flow, pdot1, udot1) == status0:
                _difference_column(nom1, omega1, udot1, pdot1, pdot0, a0, h0, Q0, lever, body.gravity, -step, 0,
                                   back_p, back_u, back_h, h1)
                if _column_size(back_u, back_h, 0) < _column_size(Ju, Jh, col):
                    for i in range(3):
                        Jp[i, col], Ju[i, col], Jh[i, col] = back_p[i, 0], back_u[i, 0], back_h[i, 0]
    return status0


@njit(cache=True)
def _difference_column(nom1, omega1, udot1, pdot1, pdot0, a0, h0, Q0, lever, gravity, step, col, Jp, Ju, Jh, h1):
    """Column ``col`` of the forward-difference Jacobians from the perturbed model rates (``h1`` scratch)."""
    specific_force(nom1, omega1, udot1, lever, gravity, h1)
    da = Q0 @ (_inertial_acceleration(nom1, omega1, udot1) - a0)
    for i in range(3):
        Jp[i, col] = (pdot1[i] - pdot0[i]) / step
        Ju[i, col] = da[i] / step
        Jh[i, col] = (h1[i] - h0[i]) / step


@njit(cache=True)
def _column_size(Ju, Jh, col):
    return (abs(Ju[0, col]) + abs(Ju[1, col]) + abs(Ju[2, col])
            + abs(Jh[0, col]) + abs(Jh[1, col]) + abs(Jh[2, col]))


@njit(cache=True)
def system_matrix(Jp, Ju, omega, nom, tau_d, tau_v, F, measured=None, contact=False):
    """Continuous error dynamics ``d(dx)/dt = F dx`` (fills ``F``, NX x NX).

    Model rows from the forward differences; attitude rows analytic for the body-axes
    error with gyro input: ``dphi' = -[w x] dphi + dw`` and ``dw = -(db_g + w ds_g) / (1 + s_g)``
    (Groves 2013 eq. 14.64, with the scale-factor term); ``d' = -d / tau_d``. On an axis not
    ``measured`` (3 flags, None: all; a rate read from the magnetometer where the gyro clipped,
    :func:`corrected_rate`) the gyro's bias and scale factor do not enter: that rate's error is
    the filter's ``rate_var``.
    The coupling of ``d`` and ``dV`` holds outside the field too, where the model keeps the
    inertial velocity: there a sustained ``d`` is high-passed (a probe drifting out of the
    field keeps its velocity; the accelerometer alone, with a wrong attitude after a strike,
    would carry it kilometres). In ``contact`` (an impact block) ``d`` is the contact force on
    the body alone and does not move the flow error: it changes the slip, which the drag then
    relaxes.
    """
    for i in range(NX):
        for j in range(NX):
            F[i, j] = 0.0
    for i in range(3):
        gain = 1.0 / (1.0 + nom[N_SG + i])
        for j in range(9):
            F[X_P + i, j] = Jp[i, j]
            F[X_V + i, j] = Ju[i, j]
        for j in range(3):
            gyro_read = measured is None or measured[j]
            dw_db = -1.0 / (1.0 + nom[N_SG + j]) if gyro_read else 0.0
            dw_ds = -omega[j] / (1.0 + nom[N_SG + j]) if gyro_read else 0.0
            F[X_P + i, X_BG + j] = Jp[i, 9 + j] * dw_db
            F[X_P + i, X_SG + j] = Jp[i, 9 + j] * dw_ds
            F[X_V + i, X_BG + j] = Ju[i, 9 + j] * dw_db
            F[X_V + i, X_SG + j] = Ju[i, 9 + j] * dw_ds
        F[X_V + i, X_D + i] = 1.0
        if measured is None or measured[i]:
            F[X_TH + i, X_BG + i] = -gain
            F[X_TH + i, X_SG + i] = -omega[i] * gain
        F[X_D + i, X_D + i] = -1.0 / tau_d
        F[X_DV + i, X_DV + i] = -1.0 / tau_v
        for j in range(3):
            F[X_P + i, X_DV + j] = Jp[i, 12 + j]
            F[X_V + i, X_DV + j] = Ju[i, 12 + j]
    # the flow error integrates the disturbance (the probe follows the unmodelled flow's
    # acceleration): dV' = Q^T d - dV / tau_v, so d(dV)' = Q^T dd - Q^T [d x] dphi; not in
    # contact, where d is a force on the body only
    Q = rotation_matrix(nom[N_E:N_E + 4])
    d = nom[N_D:N_D + 3]
    if not contact:
        for i in range(3):
            for j in range(3):
                F[X_DV + i, X_D + j] = Q[j, i]
            F[X_DV + i, X_TH + 0] = -(Q[1, i] * d[2] - Q[2, i] * d[1])
            F[X_DV + i, X_TH + 1] = -(Q[2, i] * d[0] - Q[0, i] * d[2])
            F[X_DV + i, X_TH + 2] = -(Q[0, i] * d[1] - Q[1, i] * d[0])
    # ... and the flow error's decay is an acceleration of the flow too: the body velocity
    # gets -Q dV / tau_v, so (out of contact) neither d nor the decay changes the slip v - Q dV
    for i in range(3):
        for j in range(3):
            F[X_V + i, X_DV + j] -= Q[i, j] / tau_v
    _add_minus_cross_matrix(F, X_TH, X_TH, omega)
    # inertial velocity error in the turning nominal body axes: -[w x] dv; the body-axes
    # disturbance d of the true attitude: -[d x] dphi
    _add_minus_cross_matrix(F, X_V, X_V, omega)
    _add_minus_cross_matrix(F, X_V, X_TH, d)


@njit(cache=True)
def _add_minus_cross_matrix(F, row, col, v):
    """F[row:row+3, col:col+3] += -[v x] (the error of a vector turning at rate v)."""
    F[row + 0, col + 1] += v[2]
    F[row + 0, col + 2] += -v[1]
    F[row + 1, col + 0] += -v[2]
    F[row + 1, col + 2] += v[0]
    F[row + 2, col + 0] += v[1]
    F[row + 2, col + 1] += -v[0]


@njit(cache=True)
def accel_jacobian(Jh, omega, nom, H):
    """``H`` (3 x NX) of the specific-force measurement from the forward differences."""
    for i in range(3):
        for j in range(NX):
            H[i, j] = 0.0
        for j in range(9):
            H[i, j] = Jh[i, j]
        for j in range(3):
            H[i, X_BG + j] = -Jh[i, 9 + j] / (1.0 + nom[N_SG + j])
            H[i, X_SG + j] = -Jh[i, 9 + j] * omega[j] / (1.0 + nom[N_SG + j])
        for j in range(3):
            H[i, X_DV + j] = Jh[i, 12 + j]
        H[i, X_D + i] = 1.0
        H[i, X_BA + i] = 1.0


@njit(cache=True)
def magnetometer_jacobian(nom, earth_field, H):
    """``H`` (3 x NX) of the reading without a delay, ``m = (I + diag(s_m)) Q e_m + b_m``
    (:func:`delayed_magnetometer_jacobian` with ``D = I``)."""
    delayed_magnetometer_jacobian(nom, earth_field, np.eye(3), H)


@njit(cache=True)
def _cross_matrix(v):
    """``[v x]``, the matrix of the cross product ``v x .``."""
    out = np.zeros((3, 3))
    _add_minus_cross_matrix(out, 0, 0, -v)
    return out


@njit(cache=True)
def filter_delay_turn(omega, delay, D):
    """``D`` (3 x 3): the turn that takes the Earth's field in body axes back by ``delay`` (s).

    In body axes the field turns as ``dm/dt = -w x m``; at a constant rate ``m(t - tau) =
    exp(tau [w x]) m(t)``: the rotation by ``tau |w|`` about ``w``
    (:func:`sensorfish.fields.interpolation.rotation_entries`). The magnetometer's anti-alias filter is a pure
    delay ``tau`` below about a fifth of its corner (:func:`saturation.group_delay_s`: 4.16 ms at
    100 Hz), so a reading at a measured 35 rad/s shows the field 8 degrees behind the attitude
    at the sample; faster spins are read through the whole response
    (:func:`spinning_magnetometer_model`).
    """
    rate = np.sqrt(omega[0] ** 2 + omega[1] ** 2 + omega[2] ** 2)
    angle = delay * rate
    if angle < 1e-12:
        for i in range(3):
            for j in range(3):
                D[i, j] = 1.0 if i == j else 0.0
        return
    r = rotation_entries(omega[0] / rate, omega[1] / rate, omega[2] / rate, angle)
    for m in range(9):
        D[m // 3, m % 3] = r[m]


@njit(cache=True)
def _scaled_field(Q, earth_field, nom, D, out):
    """``(I + diag(s_m)) D Q e_m``: the Earth's field on the magnetometer's axes, turned by ``D``
    and scaled by the soft iron's diagonal, before the hard iron (``Q`` the attitude's matrix)."""
    for i in range(3):
        turned = 0.0
        for j in range(3):
            turned += D[i, j] * (Q[j, 0] * earth_field[0] + Q[j, 1] * earth_field[1] + Q[j, 2] * earth_field[2])
        out[i] = (1.0 + nom[N_SM + i]) * turned


@njit(cache=True)
def delayed_magnetometer_model(Q, earth_field, nom, D, predicted):
    """The magnetometer's reading through its filter's delay, ``m = (I + diag(s_m)) D Q e_m + b_m``
    (:func:`filter_delay_turn`; ``Q`` the nominal attitude's matrix; the scale factors act on the
    sensor's axes, after the turn; ``D = I``: the reading without a delay)."""
    _scaled_field(Q, earth_field, nom, D, predicted)
    for i in range(3):
        predicted[i] += nom[N_BM + i]


@njit(cache=True)
def delayed_magnetometer_jacobian(nom, earth_field, D, H):
    """``H`` (3 x NX) of :func:`delayed_magnetometer_model`: ``Q_true e_m = Q e_m + [(Q e_m) x] dphi``
    turned by ``D`` and scaled on the attitude columns, ``D Q e_m`` on the scale factors' own, the
    hard iron whole. ``D``'s own dependence on the gyro bias (through the rate; ``tau b_g``, ~2e-5
    of the field) is left out."""
    m = rotation_matrix(nom[N_E:N_E + 4]) @ earth_field
    turned = D @ _cross_matrix(m)
    delayed = D @ m
    for i in range(3):
        for j in range(NX):
            H[i, j] = 0.0
        for j in range(3):
            H[i, X_TH + j] = (1.0 + nom[N_SM + i]) * turned[i, j]
        H[i, X_BM + i] = 1.0
        H[i, X_SM + i] = delayed[i]


@njit(cache=True)
def spinning_magnetometer_model(nom, earth_field, axis, gain, H, predicted):
    """The magnetometer's transverse pair across ``axis`` as its anti-alias filter reads it while
    the body spins about that axis: ``predicted`` (2) and its Jacobian ``H`` (2 x NX).

    The Earth's field in body axes ``m = Q e_m`` turns across the spin axis at the spin frequency
    ``f``, and the filter turns the complex pair ``m_b + i m_c`` into ``G(f) (m_b + i m_c)``
    (``gain`` = ``(Re G, Im G)``, :func:`saturation.lowpass_response`; cyclic ``(axis, b, c)``);
    the hard iron ``b_m`` is fixed in body axes and passes whole. The roll about the spin axis
    is the pair's angle, which the fill's rate (its derivative, ``saturation.py``) does not fix:
    a strike's spin-up, faster than anything measures, leaves it off by tens of degrees.
    """
    b, c = (axis + 1) % 3, (axis + 2) % 3
    gr, gi = gain[0], gain[1]
    m = np.empty(3)
    _scaled_field(rotation_matrix(nom[N_E:N_E + 4]), earth_field, nom, np.eye(3), m)
    predicted[0] = gr * m[b] - gi * m[c] + nom[N_BM + b]
    predicted[1] = gi * m[b] + gr * m[c] + nom[N_BM + c]
    # the unfiltered reading's rows b and c (magnetometer_jacobian), turned by G; the hard iron's
    # columns pass whole
    H3 = np.zeros((3, NX))
    magnetometer_jacobian(nom, earth_field, H3)
    for j in range(NX):
        H[0, j] = gr * H3[b, j] - gi * H3[c, j]
        H[1, j] = gi * H3[b, j] + gr * H3[c, j]
    H[0, X_BM + b], H[0, X_BM + c] = 1.0, 0.0
    H[1, X_BM + b], H[1, X_BM + c] = 0.0, 1.0


@njit(cache=True)
def port_depth(nom, body, par, lever_p):
    """``(port below origin, port depth below the surface)`` along gravity (m)."""
    g = body.gravity
    g_norm = np.sqrt(g[0] * g[0] + g[1] * g[1] + g[2] * g[2])
    Q = rotation_matrix(nom[N_E:N_E + 4])
    offset_down = 0.0
    depth = 0.0
    for i in range(3):
        offset_i = Q[0, i] * lever_p[0] + Q[1, i] * lever_p[1] + Q[2, i] * lever_p[2]
        offset_down += offset_i * g[i] / g_norm
        depth += nom[N_P + i] * g[i] / g_norm
    return offset_down, depth + offset_down - par[PAR_SURFACE_Z]


@njit(cache=True)
def port_pressure_model(t, nom, body, field, par, lever_p, flow, use_field, outside_offset=np.nan):
    """Absolute pressure at the port (Pa, bias included); NaN where the model cannot say.

    Field pressure (absolute, as the sample fields store it) at the origin plus the
    hydrostatic difference over the lever arm, or ``p_atm + rho g max(depth, 0)`` for a
    field without pressure (the instrument model of :func:`sensorfish.sensors.instrument.port_pressure`).
    Where a field with pressure cannot be sampled (the probe has left its domain) and
    ``outside_offset`` is finite, the pressure is hydrostatic, ``rho g depth + outside_offset``:
    continuous with the field where the probe left it (see :func:`run_filter`).
    """
    return _port_pressure(t, nom, body, field, par, lever_p, flow, use_field, outside_offset)[0]


@njit(cache=True)
def _port_pressure(t, nom, body, field, par, lever_p, flow, use_field, outside_offset):
    """:func:`port_pressure_model` and whether it came from the field (False: the hydrostatic branch)."""
    offset_down, depth = port_depth(nom, body, par, lever_p)
    if use_field:
        status = sample_flow(field, nom[N_P:N_P + 3], t, flow)
        if status != STATUS_OK or not np.isfinite(flow[FLOW_PRESSURE]):
            if np.isfinite(outside_offset):
                return par[PAR_RHO_G] * depth + outside_offset + nom[N_BP], False
            return np.nan, False
        return flow[FLOW_PRESSURE] + par[PAR_RHO_G] * offset_down + nom[N_BP], True
    return par[PAR_P_ATM] + par[PAR_RHO_G] * max(depth, 0.0) + nom[N_BP], False


@njit(cache=True)
def pressure_jacobian(t, nom, body, field, par, lever_p, flow, use_field, H, outside_offset=np.nan):
    """``H`` (1 x NX) of the port pressure by central differences in position and attitude; False if unavailable.

    A difference is taken only between values of one branch of the model: near the edge of
    the field (or of a solid) a step that lands on the other branch (hydrostatic from the
    offset of the last epoch inside) is replaced by a one-sided difference on the base
    point's side. Differencing across the branches divides their mismatch (the dynamic
    pressure's change over an epoch's path, hundreds of Pa) by the 2 cm step, a spurious
    gradient several times the hydrostatic one that made the filter's path at a domain exit
    depend on which sample crossed it.
    """
    for j in range(NX):
        H[0, j] = 0.0
    H[0, X_BP] = 1.0
    nom1 = np.empty(NOM)
    omega0 = np.zeros(3)
    omega1 = np.empty(3)
    base, base_in_field = _port_pressure(t, nom, body, field, par, lever_p, flow, use_field, outside_offset)
    if not np.isfinite(base):
        return False
    for col in range(9):
        if 3 <= col < 6:
            continue  # pressure does not depend on velocity in this model
        step = 0.01 if col < 3 else 1e-4
        _perturbed(nom, omega0, col, step, nom1, omega1)
        plus, plus_in_field = _port_pressure(t, nom1, body, field, par, lever_p, flow, use_field, outside_offset)
        _perturbed(nom, omega0, col, -step, nom1, omega1)
        minus, minus_in_field = _port_pressure(t, nom1, body, field, par, lever_p, flow, use_field, outside_offset)
        plus_ok = np.isfinite(plus) and plus_in_field == base_in_field
        minus_ok = np.isfinite(minus) and minus_in_field == base_in_field
        if plus_ok and minus_ok:
            H[0, col] = (plus - minus) / (2.0 * step)
        elif plus_ok:
            H[0, col] = (plus - base) / step
        elif minus_ok:
            H[0, col] = (base - minus) / step
    return True


@njit(cache=True)
def inject(nom, dx):
    """Fold an error-state correction into the nominal state (attitude by a body rotation, the
    velocity correction as an inertial one, :func:`_keep_inertial_velocity`)."""
    for i in range(3):
        nom[N_P + i] += dx[X_P + i]
        nom[N_V + i] += dx[X_V + i]
        nom[N_D + i] += dx[X_D + i]
        nom[N_BA + i] += dx[X_BA + i]
        nom[N_BG + i] += dx[X_BG + i]
        nom[N_SG + i] += dx[X_SG + i]
        nom[N_BM + i] += dx[X_BM + i]
        nom[N_DV + i] += dx[X_DV + i]
        nom[N_SM + i] += dx[X_SM + i]
    nom[N_BP] += dx[X_BP]
    e = nom[N_E:N_E + 4].copy()
    rotate_body(e, dx[X_TH:X_TH + 3], nom[N_E:N_E + 4])
    _keep_inertial_velocity(e, nom)


@njit(cache=True)
def transition(F, dt, omega, eye):
    """``exp(F dt)`` by ``I + A + A^2/2`` with ``A = F dt / 2^k``, squared ``k`` times.

    The attitude rows turn the error at the body rate (``-[w x]``); a probe spinning at
    500 rad/s turns 2 rad in one covariance step, where the truncated series is far from
    a rotation (its eigenvalues grow by ~2 per step and the covariance explodes). ``k``
    keeps ``|w| dt / 2^k`` below 0.02 (series error ~1e-6 per substep); ``k = 0`` for the
    rates of a drifting probe.
    """
    turn = np.sqrt(omega[0] ** 2 + omega[1] ** 2 + omega[2] ** 2) * dt
    k = 0
    while turn > 0.02 and k < 20:
        turn *= 0.5
        k += 1
    A = F * (dt / 2.0 ** k)
    Phi = eye + A + 0.5 * (A @ A)
    for _ in range(k):
        Phi = Phi @ Phi
    return Phi


@njit(cache=True)
def _process_noise(par, impact, outside, dt, nom, Qd):
    """Discrete process noise over ``dt``; ``d``'s intensity is the impact's in an ``impact``, the
    open water's ``outside`` the field (where ``d`` is the probe's whole acceleration), else the
    model error's."""
    for i in range(NX):
        for j in range(NX):
            Qd[i, j] = 0.0
    # the flow error's own noise is a change of the flow that the probe follows: the same
    # increment enters the body velocity (rotated), so it does not drive the slip
    Q = rotation_matrix(nom[N_E:N_E + 4])
    for i in range(3):
        Qd[X_V + i, X_V + i] += par[PAR_Q_V] * dt
        for j in range(3):
            Qd[X_V + i, X_DV + j] = Q[i, j] * par[PAR_Q_V] * dt
            Qd[X_DV + j, X_V + i] = Q[i, j] * par[PAR_Q_V] * dt
    q_d = par[PAR_Q_D_IMPACT] if impact else (par[PAR_Q_D_OUTSIDE] if outside else par[PAR_Q_D])
    q_g = par[PAR_Q_GYRO] * (par[PAR_IMPACT_GYRO] if impact else 1.0)
    for i in range(3):
        Qd[X_P + i, X_P + i] = par[PAR_Q_POS] * dt
        Qd[X_V + i, X_V + i] += par[PAR_Q_VEL] * dt
        Qd[X_TH + i, X_TH + i] = q_g * dt
        Qd[X_D + i, X_D + i] = q_d * dt
        Qd[X_BA + i, X_BA + i] = par[PAR_Q_BA] * dt
        Qd[X_BG + i, X_BG + i] = par[PAR_Q_BG] * dt
        Qd[X_SG + i, X_SG + i] = par[PAR_Q_SG] * dt
        Qd[X_BM + i, X_BM + i] = par[PAR_Q_BM] * dt
        Qd[X_DV + i, X_DV + i] = par[PAR_Q_V] * dt
        Qd[X_SM + i, X_SM + i] = par[PAR_Q_SM] * dt
    Qd[X_BP, X_BP] = par[PAR_Q_BP] * dt


@njit(cache=True)
def _accel_mean_variance(par, averaged, n, f_norm2):
    """Variance of an epoch's mean specific force per axis: white noise over the ``averaged``
    span, quantisation over ``n`` samples, the calibration floor, and the scale-factor and
    misalignment residuals, proportional to the specific force itself (``f_norm2`` = |f|^2)."""
    return (par[PAR_ACC_N2] / (2.0 * averaged) + par[PAR_ACC_LSB_VAR] / n + par[PAR_ACC_FLOOR_VAR]
            + par[PAR_ACC_GAIN_VAR] * f_norm2)


@njit(cache=True)
def _mag_mean_variance(par, averaged, n):
    """Variance of an epoch's mean magnetic field per axis (noise, quantisation, floor)."""
    return par[PAR_M_N2] / (2.0 * averaged) + par[PAR_M_LSB_VAR] / n + par[PAR_M_FLOOR_VAR]


@njit(cache=True)
def _tangential(omega_end, omega_start, span, lever, out):
    """The lever arm's ``w' x r`` with ``w'`` the epoch's mean rate change (the per-sample
    specific force carries ``w x (w x r)``)."""
    wdot = (omega_end - omega_start) / span
    out[0] = wdot[1] * lever[2] - wdot[2] * lever[1]
    out[1] = wdot[2] * lever[0] - wdot[0] * lever[2]
    out[2] = wdot[0] * lever[1] - wdot[1] * lever[0]


@njit(cache=True)
def run_filter(time, accel, gyro, gyro_measured, pressure, mag, valid_acc, valid_p, valid_m, spin_axis_acc, spin_axis_mag,
               mag_spin_gain, impact,
               rate_var, force_var, impulse_dv, impulse_var,
               s0, epoch_samples, n_epochs, jacobian_samples, nom0, P0, body, field, par,
               lever_a, lever_p, earth_field, fix_epoch, fix_position, fix_variance, fix_offset,
               nom_prior, nom_post, P_prior, P_post, Phi, corrections, nis, log_det_S, accepted, model_ok, omega_out):
    """Forward pass over ``n_epochs`` epochs from sample ``s0``; fills the output arrays.

    ``time`` is in the field's clock. ``rate_var[i]`` ((rad/s)^2) is the variance of the
    body rate of sample ``i`` beyond the gyro's noise (clipped or reconstructed samples,
    :mod:`sensorfish.estimation.saturation`); it enters the attitude error as a random
    walk, ``rate_var dt^2`` per sample; ``force_var[i]`` ((m/s^2)^2), the variance of the
    specific force beyond the accelerometer's full scale, enters the velocity error the same
    way. ``impulse_dv[i]`` (m/s, inertial) is a velocity change put on the nominal state at the
    start of sample ``i`` (a strike's impulse from the contact law, ``reconstruction.py``), with
    the variance ``impulse_var[i]`` ((m/s)^2 per axis) added to the velocity error's. ``spin_axis_acc[i]`` and ``spin_axis_mag[i]`` (-1: none) are the body axis of sample
    ``i`` spinning past the gyro's range, where ``valid_acc`` / ``valid_m`` are False: only
    that axis of the accelerometer / magnetometer is compared with the model, as a scalar
    update. Both readings are invariant under the spin, so the sensors' anti-alias filters
    pass them whole and the epoch's end-point Jacobian row holds for all its samples; the
    transverse axes turn several times an epoch and are filtered (``saturation.py``): the
    magnetometer's are compared at the epoch's last sample alone, through the filter's response
    ``mag_spin_gain[i]`` (Re, Im) at the spin frequency (:func:`spinning_magnetometer_model`).
    A position fix ``j`` (``fix_position[j]``, variance ``fix_variance[j]`` per axis) is applied at
    the end of epoch ``fix_epoch[j]``, ``fix_offset[j]`` seconds before its own time.
    Returns the number of epochs completed (``n_epochs`` unless the state or covariance
    became non-finite, which stops the pass).
    """
    state13 = np.empty(13)
    deriv = np.empty(13)
    flow = np.empty(FLOW_SIZE)
    Jp = np.zeros((3, _N_LIN))
    Ju = np.zeros((3, _N_LIN))
    Jh = np.zeros((3, _N_LIN))
    F = np.zeros((NX, NX))
    Qd = np.zeros((NX, NX))
    H3 = np.zeros((3, NX))
    H1 = np.zeros((1, NX))
    H2 = np.zeros((2, NX))
    R2 = np.zeros((2, 2))
    y2 = np.zeros(2)
    pair_pred = np.zeros(2)
    R3 = np.zeros((3, 3))
    R1 = np.zeros((1, 1))
    y3 = np.zeros(3)
    y1 = np.zeros(1)
    eye = np.eye(NX)
    nom = nom0.copy()
    nom_mid = np.empty(NOM)
    P = P0.copy()
    omega_a = np.empty(3)
    omega_b = np.empty(3)
    omega_m = np.empty(3)
    omega_block = np.empty(3)
    block_rates = np.empty((jacobian_samples + 1, 3))
    pdot1 = np.empty(3)
    udot1 = np.empty(3)
    pdot2 = np.empty(3)
    udot2 = np.empty(3)
    f_pred = np.empty(3)
    acc_meas = np.zeros(3)
    acc_pred = np.zeros(3)
    tangential = np.empty(3)
    axial_meas = np.zeros(3)
    axial_pred = np.zeros(3)
    axial_norm2 = np.zeros(3)
    n_axial = np.zeros(3)
    mag_axial_meas = np.zeros(3)
    mag_axial_pred = np.zeros(3)
    n_mag_axial = np.zeros(3)
    mag_meas = np.zeros(3)
    mag_pred = np.zeros(3)
    m_pred = np.zeros(3)
    D_mag = np.eye(3)
    no_delay = np.eye(3)
    e_next = np.empty(4)
    corrected = np.empty(3)
    solid = np.empty(SOLID_SIZE)
    gravity = body.gravity
    use_field_pressure = par[PAR_FIELD_PRESSURE] > 0.5
    use_mag = par[PAR_USE_MAG] > 0.5
    mag_every = max(1, int(par[PAR_MAG_EVERY]))
    nom_prior[0] = nom
    nom_post[0] = nom
    P_prior[0] = P
    P_post[0] = P
    for g in range(N_GROUPS):
        accepted[0, g] = -1
        nis[0, g] = np.nan
        log_det_S[0, g] = np.nan
    corrected_rate(gyro[s0], gyro_measured[s0], nom, omega_a)
    omega_out[0] = omega_a
    model_ok[0] = 1.0
    linearise_model(time[s0], nom, omega_a, body, field, lever_a, Jp, Ju, Jh, state13, deriv, flow)
    outside_offset = np.nan
    block_outside = False
    fix_next = 0
    while fix_next < fix_epoch.shape[0] and fix_epoch[fix_next] < 1:
        fix_next += 1
    for k in range(n_epochs):
        i_start = s0 + k * epoch_samples
        i_end = i_start + epoch_samples
        Phi_epoch = np.eye(NX)
        for i in range(3):
            acc_meas[i] = 0.0
            acc_pred[i] = 0.0
            mag_meas[i] = 0.0
            mag_pred[i] = 0.0
            axial_meas[i] = 0.0
            axial_pred[i] = 0.0
            axial_norm2[i] = 0.0
            n_axial[i] = 0.0
            mag_axial_meas[i] = 0.0
            mag_axial_pred[i] = 0.0
            n_mag_axial[i] = 0.0
        n_acc = 0
        n_p = 0
        n_m = 0
        p_meas = 0.0
        p_pred = 0.0
        n_ok = 0
        for j0 in range(i_start, i_end, jacobian_samples):
            j1 = min(j0 + jacobian_samples, i_end)
            dt_block = time[j1] - time[j0]
            hit = False
            extra = 0.0
            extra_v = 0.0
            for i in range(j0, j1):
                if impact[i]:
                    hit = True
                extra += rate_var[i] * (time[i + 1] - time[i]) ** 2
                extra_v += force_var[i] * (time[i + 1] - time[i]) ** 2 + impulse_var[i]
            # the block's body rates, read once (nothing in the block moves the gyro bias or
            # scale), and their mean, the turn the nominal makes over the block: at a filled spin
            # one sample's rate is off by ~20 rad/s (saturation.py), which over a block turns the
            # covariance's axes degrees away from the nominal's, and the magnetometer's updates
            # then leak into the turn about the field that nothing measures
            for i in range(j0, j1 + 1):
                corrected_rate(gyro[i], gyro_measured[i], nom, block_rates[i - j0])
            for c in range(3):
                omega_block[c] = 0.0
            for i in range(j0, j1):
                weight = 0.5 * (time[i + 1] - time[i]) / dt_block
                for c in range(3):
                    omega_block[c] += weight * (block_rates[i - j0, c] + block_rates[i + 1 - j0, c])
            system_matrix(Jp, Ju, omega_block, nom, par[PAR_TAU_D], par[PAR_TAU_V], F, gyro_measured[j0], hit)
            # in an impact block d is the contact force, the body's alone: the flow error does not
            # take it up (the same switch as system_matrix's contact)
            flow_share = 0.0 if hit else 1.0
            Phi_sub = transition(F, dt_block, omega_block, eye)
            # outside: the previous block found no sample inside the field (a block's lag, 4 ms)
            _process_noise(par, hit, block_outside, dt_block, nom, Qd)
            for c in range(3):
                Qd[X_TH + c, X_TH + c] += extra
                Qd[X_V + c, X_V + c] += extra_v
            P = Phi_sub @ P @ Phi_sub.T + Qd
            symmetrise(P)
            Phi_epoch = Phi_sub @ Phi_epoch
            n_ok_before_block = n_ok
            for i in range(j0, j1):
                dt = time[i + 1] - time[i]
                # the sample's attitude, which nothing before its rotation step below changes
                Q = rotation_matrix(nom[N_E:N_E + 4])
                if impulse_dv[i, 0] != 0.0 or impulse_dv[i, 1] != 0.0 or impulse_dv[i, 2] != 0.0:
                    kick = Q @ impulse_dv[i]
                    for c in range(3):
                        nom[N_V + c] += kick[c]
                for c in range(3):
                    omega_a[c] = block_rates[i - j0, c]
                    omega_b[c] = block_rates[i + 1 - j0, c]
                status = model_rates(time[i], nom, omega_a, body, field, state13, deriv, flow, pdot1, udot1)
                if status == STATUS_OK:
                    n_ok += 1
                # predictions for the measurements of sample i (Heun's first stage state)
                if valid_acc[i] or spin_axis_acc[i] >= 0:
                    specific_force(nom, omega_a, udot1, lever_a, gravity, f_pred)
                if valid_acc[i]:
                    for c in range(3):
                        acc_meas[c] += accel[i, c]
                        acc_pred[c] += f_pred[c]
                    n_acc += 1
                elif spin_axis_acc[i] >= 0:
                    a = spin_axis_acc[i]
                    axial_meas[a] += accel[i, a]
                    axial_pred[a] += f_pred[a]
                    axial_norm2[a] += accel[i, 0] ** 2 + accel[i, 1] ** 2 + accel[i, 2] ** 2
                    n_axial[a] += 1.0
                if valid_p[i]:
                    predicted = port_pressure_model(time[i], nom, body, field, par, lever_p, flow,
                                                    use_field_pressure, outside_offset)
                    if np.isfinite(predicted):
                        p_meas += pressure[i]
                        p_pred += predicted
                        n_p += 1
                if use_mag and valid_m[i]:
                    filter_delay_turn(omega_a, par[PAR_MAG_DELAY], D_mag)
                    delayed_magnetometer_model(Q, earth_field, nom, D_mag, m_pred)
                    for c in range(3):
                        mag_meas[c] += mag[i, c]
                        mag_pred[c] += m_pred[c]
                    n_m += 1
                elif use_mag and spin_axis_mag[i] >= 0:
                    a = spin_axis_mag[i]
                    mag_axial_meas[a] += mag[i, a]
                    # the spin axis's component, which the spin does not turn: no delay
                    delayed_magnetometer_model(Q, earth_field, nom, no_delay, m_pred)
                    mag_axial_pred[a] += m_pred[a]
                    n_mag_axial[a] += 1.0
                # Heun step of position and of the inertial velocity, taken to the body axes of the
                # exact rotation step: integrating the body velocity's -w x v with Heun at a
                # clipped-gyro spin (|w| dt ~ 0.5 rad) grows it by ~1 % a sample
                for c in range(3):
                    omega_m[c] = 0.5 * (omega_a[c] + omega_b[c]) * dt
                rotate_body(nom[N_E:N_E + 4], omega_m, e_next)
                for c in range(NOM):
                    nom_mid[c] = nom[c]
                for c in range(4):
                    nom_mid[N_E + c] = e_next[c]
                Q_next = rotation_matrix(e_next)
                v_inertial = Q.T @ nom[N_V:N_V + 3]
                # inertial forcing besides the model: d (body axes) and the flow error's decay
                forcing = Q.T @ nom[N_D:N_D + 3] - nom[N_DV:N_DV + 3] / par[PAR_TAU_V]
                a1 = _inertial_acceleration(nom, omega_a, udot1)
                v_mid = Q_next @ (v_inertial + dt * (a1 + forcing))
                for c in range(3):
                    nom_mid[N_P + c] = nom[N_P + c] + dt * pdot1[c]
                    nom_mid[N_V + c] = v_mid[c]
                model_rates(time[i + 1], nom_mid, omega_b, body, field, state13, deriv, flow, pdot2, udot2)
                a2 = _inertial_acceleration(nom_mid, omega_b, udot2)
                v_next = Q_next @ (v_inertial + 0.5 * dt * (a1 + a2) + dt * forcing)
                decay = np.exp(-dt / par[PAR_TAU_D])
                decay_v = np.exp(-dt / par[PAR_TAU_V])
                for c in range(3):
                    nom[N_DV + c] = decay_v * nom[N_DV + c] + flow_share * dt * (
                        Q[0, c] * nom[N_D] + Q[1, c] * nom[N_D + 1] + Q[2, c] * nom[N_D + 2])
                    nom[N_P + c] += 0.5 * dt * (pdot1[c] + pdot2[c])
                    nom[N_V + c] = v_next[c]
                    nom[N_D + c] *= decay
                for c in range(4):
                    nom[N_E + c] = e_next[c]
            for c in range(3):
                omega_a[c] = block_rates[j1 - j0, c]
            linearise_model(time[j1], nom, omega_a, body, field, lever_a, Jp, Ju, Jh, state13, deriv,
                                         flow)
            block_outside = n_ok == n_ok_before_block  # no sample of the block was in the field
        P_prior[k + 1] = P
        nom_prior[k + 1] = nom
        Phi[k] = Phi_epoch
        model_ok[k + 1] = n_ok / epoch_samples
        dx = np.zeros(NX)
        for g in range(N_GROUPS):
            accepted[k + 1, g] = -1
            nis[k + 1, g] = np.nan
            log_det_S[k + 1, g] = np.nan
        minimum = par[PAR_MIN_VALID] * epoch_samples
        # omega_a is the rate at i_end (the last block's end), which the updates below read
        # specific force
        if n_acc >= minimum and n_acc > 0:
            corrected_rate(gyro[i_start], gyro_measured[i_start], nom, omega_b)
            span = time[i_end] - time[i_start]
            _tangential(omega_a, omega_b, span, lever_a, tangential)
            accel_jacobian(Jh, omega_a, nom, H3)
            averaged = n_acc * span / epoch_samples
            f_norm2 = 0.0
            for c in range(3):
                f_norm2 += (acc_meas[c] / n_acc) ** 2
            variance = _accel_mean_variance(par, averaged, n_acc, f_norm2)
            for r in range(3):
                for c in range(3):
                    R3[r, c] = 0.0
                R3[r, r] = variance
            innovation = acc_meas / n_acc - (acc_pred / n_acc + tangential) - H3 @ dx
            for c in range(3):
                y3[c] = innovation[c]
            ok, value, log_det = joseph_update(dx, P, y3, H3, R3, par[PAR_GATE_3])
            accepted[k + 1, GROUP_ACCEL] = 1 if ok else 0
            nis[k + 1, GROUP_ACCEL] = value
            log_det_S[k + 1, GROUP_ACCEL] = log_det
        for a in range(3):
            if n_axial[a] >= minimum and n_axial[a] > 0:
                # the spin axis alone (the same measurement model, one row)
                corrected_rate(gyro[i_start], gyro_measured[i_start], nom, omega_b)
                span = time[i_end] - time[i_start]
                _tangential(omega_a, omega_b, span, lever_a, tangential)
                accel_jacobian(Jh, omega_a, nom, H3)
                for j in range(NX):
                    H1[0, j] = H3[a, j]
                averaged = n_axial[a] * span / epoch_samples
                R1[0, 0] = _accel_mean_variance(par, averaged, n_axial[a], axial_norm2[a] / n_axial[a])
                y1[0] = axial_meas[a] / n_axial[a] - (axial_pred[a] / n_axial[a] + tangential[a]) - (H1 @ dx)[0]
                ok, value, log_det = joseph_update(dx, P, y1, H1, R1, par[PAR_GATE_1])
                accepted[k + 1, GROUP_ACCEL_AXIS] = 1 if ok else 0
                nis[k + 1, GROUP_ACCEL_AXIS] = value
                log_det_S[k + 1, GROUP_ACCEL_AXIS] = log_det
        # pressure
        if n_p >= minimum and n_p > 0:
            span = time[i_end] - time[i_start]
            if pressure_jacobian(time[i_end], nom, body, field, par, lever_p, flow, use_field_pressure, H1,
                                 outside_offset):
                averaged = n_p * span / epoch_samples
                R1[0, 0] = par[PAR_P_N2] / (2.0 * averaged) + par[PAR_P_LSB_VAR] / n_p + par[PAR_P_MODEL_VAR]
                y1[0] = p_meas / n_p - p_pred / n_p
                y1[0] -= (H1 @ dx)[0]
                ok, value, log_det = joseph_update(dx, P, y1, H1, R1, par[PAR_GATE_1])
                accepted[k + 1, GROUP_PRESSURE] = 1 if ok else 0
                nis[k + 1, GROUP_PRESSURE] = value
                log_det_S[k + 1, GROUP_PRESSURE] = log_det
        # where the probe is in the field, remember its pressure over the hydrostatic so that
        # outside it the pressure continues hydrostatically from where it left
        if use_field_pressure:
            inside = port_pressure_model(time[i_end], nom, body, field, par, lever_p, flow, True)
            if np.isfinite(inside):
                outside_offset = inside - nom[N_BP] - par[PAR_RHO_G] * port_depth(nom, body, par, lever_p)[1]
        # magnetometer
        if use_mag and n_m >= minimum and n_m > 0 and (k + 1) % mag_every == 0:
            span = time[i_end] - time[i_start]
            filter_delay_turn(omega_a, par[PAR_MAG_DELAY], D_mag)
            delayed_magnetometer_jacobian(nom, earth_field, D_mag, H3)
            averaged = n_m * span / epoch_samples
            variance = _mag_mean_variance(par, averaged, n_m)
            for r in range(3):
                for c in range(3):
                    R3[r, c] = 0.0
                R3[r, r] = variance
            innovation = mag_meas / n_m - mag_pred / n_m - H3 @ dx
            for c in range(3):
                y3[c] = innovation[c]
            ok, value, log_det = joseph_update(dx, P, y3, H3, R3, par[PAR_GATE_3])
            accepted[k + 1, GROUP_MAG] = 1 if ok else 0
            nis[k + 1, GROUP_MAG] = value
            log_det_S[k + 1, GROUP_MAG] = log_det
        for a in range(3):
            if use_mag and n_mag_axial[a] >= minimum and n_mag_axial[a] > 0 and (k + 1) % mag_every == 0:
                span = time[i_end] - time[i_start]
                magnetometer_jacobian(nom, earth_field, H3)
                for j in range(NX):
                    H1[0, j] = H3[a, j]
                averaged = n_mag_axial[a] * span / epoch_samples
                R1[0, 0] = _mag_mean_variance(par, averaged, n_mag_axial[a])
                y1[0] = mag_axial_meas[a] / n_mag_axial[a] - mag_axial_pred[a] / n_mag_axial[a] - (H1 @ dx)[0]
                ok, value, log_det = joseph_update(dx, P, y1, H1, R1, par[PAR_GATE_1])
                accepted[k + 1, GROUP_MAG_AXIS] = 1 if ok else 0
                nis[k + 1, GROUP_MAG_AXIS] = value
                log_det_S[k + 1, GROUP_MAG_AXIS] = log_det
        a = spin_axis_mag[i_end]
        if use_mag and a >= 0:
            spinning_magnetometer_model(nom, earth_field, a, mag_spin_gain[i_end], H2, pair_pred)
            variance = _mag_mean_variance(par, time[i_end] - time[i_end - 1], 1)
            dHx = H2 @ dx
            for r in range(2):
                R2[r, 0] = 0.0
                R2[r, 1] = 0.0
                R2[r, r] = variance
                y2[r] = mag[i_end, (a + 1 + r) % 3] - pair_pred[r] - dHx[r]
            ok, value, log_det = joseph_update(dx, P, y2, H2, R2, par[PAR_GATE_2])
            accepted[k + 1, GROUP_MAG_SPIN] = 1 if ok else 0
            nis[k + 1, GROUP_MAG_SPIN] = value
            log_det_S[k + 1, GROUP_MAG_SPIN] = log_det
        # position fixes at this epoch, compared at their own time tau after it: p + tau p' to first
        # order, whose Jacobian is I + tau times the position rows of F (a fix half an epoch off
        # the epoch's end is ~8 mm off per m/s of the probe's speed)
        while fix_next < fix_epoch.shape[0] and fix_epoch[fix_next] == k + 1:
            tau = fix_offset[fix_next]
            system_matrix(Jp, Ju, omega_a, nom, par[PAR_TAU_D], par[PAR_TAU_V], F, gyro_measured[i_end], False)
            Q = rotation_matrix(nom[N_E:N_E + 4])
            for r in range(3):
                for c in range(NX):
                    H3[r, c] = tau * F[X_P + r, c]
                H3[r, X_P + r] += 1.0
                for c in range(3):
                    R3[r, c] = 0.0
                R3[r, r] = fix_variance[fix_next]
            dHx = H3 @ dx
            for r in range(3):
                position_rate = Q[0, r] * nom[N_V] + Q[1, r] * nom[N_V + 1] + Q[2, r] * nom[N_V + 2]
                y3[r] = fix_position[fix_next, r] - nom[N_P + r] - tau * position_rate - dHx[r]
            ok, value, log_det = joseph_update(dx, P, y3, H3, R3, par[PAR_GATE_3])
            accepted[k + 1, GROUP_FIX] = 1 if ok else 0
            nis[k + 1, GROUP_FIX] = value
            log_det_S[k + 1, GROUP_FIX] = log_det
            fix_next += 1
        # the probe cannot be inside a solid: where the corrected position is, the constraint
        # sdf(p) >= 0 is active and applied as the measurement sdf = 0 (Simon 2010, the
        # pseudo-measurement form of an inequality-constrained Kalman filter); without it an
        # estimate pushed into a blade or a wall by a strike leaves the model's field and drifts
        if par[PAR_SOLID_VAR] > 0.0:
            for c in range(3):
                corrected[c] = nom[N_P + c] + dx[X_P + c]
            if sample_solids(field, corrected, time[i_end], solid) == STATUS_OK and solid[SOLID_DISTANCE] < 0.0:
                for c in range(NX):
                    H1[0, c] = 0.0
                for c in range(3):
                    H1[0, X_P + c] = solid[SOLID_NORMAL + c]
                R1[0, 0] = par[PAR_SOLID_VAR]
                y1[0] = -solid[SOLID_DISTANCE]
                ok, value, log_det = joseph_update(dx, P, y1, H1, R1, 0.0)
                accepted[k + 1, GROUP_SOLID] = 1 if ok else 0
                nis[k + 1, GROUP_SOLID] = value
                log_det_S[k + 1, GROUP_SOLID] = log_det
        inject(nom, dx)
        corrections[k + 1] = dx
        nom_post[k + 1] = nom
        P_post[k + 1] = P
        corrected_rate(gyro[i_end], gyro_measured[i_end], nom, omega_a)
        omega_out[k + 1] = omega_a
        finite = True
        for i in range(NOM):
            if not np.isfinite(nom[i]):
                finite = False
        for i in range(NX):
            if not (np.isfinite(P[i, i]) and P[i, i] >= 0.0):
                finite = False
        if not finite:
            return k + 1
        # the update moved the state: relinearise for the next epoch's first block
        linearise_model(time[i_end], nom, omega_a, body, field, lever_a, Jp, Ju, Jh, state13, deriv, flow)
    return n_epochs


@njit(cache=True)
def smooth_nominal(nom_post, deltas, n):
    """Smoothed nominal states: each filtered nominal with its smoothed error folded in."""
    out = nom_post.copy()
    for k in range(n):
        inject(out[k], deltas[k])
    return out
