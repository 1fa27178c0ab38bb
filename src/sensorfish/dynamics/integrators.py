"""Numba integrators for the 13-state equations: fixed-step RK4 and adaptive Dormand-Prince 5(4).

Seed 001 section 4.2 integrates with an explicit Dormand-Prince RK(4,5) pair. After every
accepted step the quaternion is renormalised (projection onto the constraint eq. 2.7), which
holds |e| = 1 to rounding over any run length.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..fields.base import FLOW_SIZE, STATUS_OK
from .rhs import RHS_SCRATCH, STATE_SIZE, rigid_body_rhs_into

STATUS_DIVERGED = 3
STATUS_STEP_TOO_SMALL = 4
STATUS_MAX_STEPS = 5
STATUS_NAMES = {0: "ok", 1: "outside_domain", 2: "in_solid", 3: "diverged", 4: "step_too_small", 5: "max_steps"}

# a body moving faster than this (m/s or rad/s) is numerically lost, not physical
RUNAWAY_SPEED = 1.0e4

# classical RK4: stage s starts from the step's start plus RK4_STAGE[s] h times stage s-1's derivative
RK4_STAGE = (0.0, 0.5, 0.5, 1.0)

# Dormand & Prince (1980) coefficients
_C = np.array([0.0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1.0, 1.0])
_A = np.array([
    [0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [1 / 5, 0.0, 0.0, 0.0, 0.0, 0.0],
    [3 / 40, 9 / 40, 0.0, 0.0, 0.0, 0.0],
    [44 / 45, -56 / 15, 32 / 9, 0.0, 0.0, 0.0],
    [19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729, 0.0, 0.0],
    [9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656, 0.0],
    [35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84],
])
_B5 = np.array([35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84, 0.0])
_B4 = np.array([5179 / 57600, 0.0, 7571 / 16695, 393 / 640, -92097 / 339200, 187 / 2100, 1 / 40])
_E = _B5 - _B4
# Shampine's 4th-order continuous extension of the Dormand-Prince pair (as in Hairer's DOPRI5 and
# SciPy's RK45): y(t + theta h) = y + h sum_j K_j sum_k P[j, k] theta^(k+1)
_P = np.array([
    [1.0, -8048581381 / 2820520608, 8663915743 / 2820520608, -12715105075 / 11282082432],
    [0.0, 0.0, 0.0, 0.0],
    [0.0, 131558114200 / 32700410799, -68118460800 / 10900136933, 87487479700 / 32700410799],
    [0.0, -1754552775 / 470086768, 14199869525 / 1410260304, -10690763975 / 1880347072],
    [0.0, 127303824393 / 49829197408, -318862633887 / 49829197408, 701980252875 / 199316789632],
    [0.0, -282668133 / 205662961, 2019193451 / 616988883, -1453857185 / 822651844],
    [0.0, 40617522 / 29380423, -110615467 / 29380423, 69997945 / 29380423],
])


@njit(cache=True)
def normalise_quaternion(state):
    norm = np.sqrt(state[3] ** 2 + state[4] ** 2 + state[5] ** 2 + state[6] ** 2)
    for i in range(3, 7):
        state[i] /= norm


@njit(cache=True)
def check_state(state):
    """STATUS_OK, or STATUS_DIVERGED for NaN/Inf or a runaway speed."""
    for i in range(STATE_SIZE):
        if not np.isfinite(state[i]):
            return STATUS_DIVERGED
    for i in range(7, 13):
        if abs(state[i]) > RUNAWAY_SPEED:
            return STATUS_DIVERGED
    return STATUS_OK


@njit(cache=True)
def rk4_step(t, state, dt, body, field, out, k1, k2, k3, k4, tmp, flow, work):
    """One classical RK4 step from ``state`` into ``out``; returns a status. ``work``: RHS scratch."""
    status = rigid_body_rhs_into(t, state, body, field, k1, flow, work)
    if status != STATUS_OK:
        return status
    previous = k1
    for s in range(1, 4):
        a = RK4_STAGE[s]
        stage = k2 if s == 1 else (k3 if s == 2 else k4)
        for i in range(STATE_SIZE):
            tmp[i] = state[i] + a * dt * previous[i]
        status = rigid_body_rhs_into(t + a * dt, tmp, body, field, stage, flow, work)
        if status != STATUS_OK:
            return status
        previous = stage
    for i in range(STATE_SIZE):
        out[i] = state[i] + dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
    normalise_quaternion(out)
    return check_state(out)


@njit(cache=True)
def integrate_rk4(body, field, state0, t0, dt, n_steps, save_every, out_states):
    """Fixed-step RK4 for ``n_steps``; saves the state every ``save_every`` steps (row 0 = initial).

    Returns (status, rows_saved, t_reached).
    """
    state = state0.copy()
    new = np.empty(STATE_SIZE)
    k1 = np.empty(STATE_SIZE)
    k2 = np.empty(STATE_SIZE)
    k3 = np.empty(STATE_SIZE)
    k4 = np.empty(STATE_SIZE)
    tmp = np.empty(STATE_SIZE)
    flow = np.empty(FLOW_SIZE)
    work = np.empty(RHS_SCRATCH)
    out_states[0, :] = state
    saved = 1
    t = t0
    for step in range(n_steps):
        status = rk4_step(t, state, dt, body, field, new, k1, k2, k3, k4, tmp, flow, work)
        if status != STATUS_OK:
            return status, saved, t
        state[:] = new
        t = t0 + (step + 1) * dt
        if (step + 1) % save_every == 0 and saved < out_states.shape[0]:
            out_states[saved, :] = state
            saved += 1
    return STATUS_OK, saved, t


@njit(cache=True)
def dopri5_step(t, state, h, k_first, body, field, stages, y_new, y_err, tmp, flow, work):
    """One Dormand-Prince step (FSAL: ``k_first`` is f(t, state)); fills stages[6] = f(t+h, y_new)."""
    for i in range(STATE_SIZE):
        stages[0, i] = k_first[i]
    for s in range(1, 7):
        for i in range(STATE_SIZE):
            acc = state[i]
            for j in range(s):
                acc += h * _A[s, j] * stages[j, i]
            tmp[i] = acc
        if s == 6:
            for i in range(STATE_SIZE):
                y_new[i] = tmp[i]
        status = rigid_body_rhs_into(t + _C[s] * h, tmp, body, field, stages[s], flow, work)
        if status != STATUS_OK:
            return status
    for i in range(STATE_SIZE):
        err = 0.0
        for s in range(7):
            err += _E[s] * stages[s, i]
        y_err[i] = h * err
    return STATUS_OK


@njit(cache=True)
def dense_output_into(state, h, theta, stages, out):
    """The continuous extension at t + theta h of the last accepted step (quaternion renormalised)."""
    weights = np.zeros(7)
    power = theta
    for k in range(4):
        for j in range(7):
            weights[j] += _P[j, k] * power
        power *= theta
    for i in range(STATE_SIZE):
        acc = state[i]
        for j in range(7):
            acc += h * weights[j] * stages[j, i]
        out[i] = acc
    normalise_quaternion(out)


@njit(cache=True)
def integrate_dopri5(body, field, state0, output_times, rtol, atol, h_initial, h_max, max_steps, out_states):
    """Adaptive Dormand-Prince 5(4); outputs from the 4th-order continuous extension.

    Error control: RMS of err_i / (atol + rtol max(|y_i|, |y_new_i|)) <= 1 with the standard
    safety factor 0.9 and step-ratio limits [0.2, 5]. Steps are chosen by accuracy alone (the
    output times are interpolated, not landed on), except the last, which ends on the final
    output time. A step that fails to sample the field (e.g. leaves the domain) is retried
    smaller, so the body stops at the boundary within the step-size floor.
    Returns (status, rows_saved, steps_taken).
    """
    state = state0.copy()
    stages = np.empty((7, STATE_SIZE))
    y_new = np.empty(STATE_SIZE)
    y_err = np.empty(STATE_SIZE)
    tmp = np.empty(STATE_SIZE)
    k_first = np.empty(STATE_SIZE)
    flow = np.empty(FLOW_SIZE)
    work = np.empty(RHS_SCRATCH)
    t = output_times[0]
    out_states[0, :] = state
    saved = 1
    status = rigid_body_rhs_into(t, state, body, field, k_first, flow, work)
    if status != STATUS_OK:
        return status, saved, 0
    h = h_initial
    steps = 0
    t_end = output_times[output_times.shape[0] - 1]
    h_min = 1e-14 * max(1.0, abs(t_end))
    while saved < output_times.shape[0]:
        if h > h_max:
            h = h_max
        final = False
        if t + h >= t_end - 1e-12 * max(1.0, abs(t_end)):
            h = t_end - t
            final = True
        if steps >= max_steps:
            return STATUS_MAX_STEPS, saved, steps
        status = dopri5_step(t, state, h, k_first, body, field, stages, y_new, y_err, tmp, flow, work)
        steps += 1
        if status != STATUS_OK:
            if h > h_min * 1e3:
                h *= 0.25
                continue
            return status, saved, steps
        err_sq = 0.0
        for i in range(STATE_SIZE):
            scale = atol + rtol * max(abs(state[i]), abs(y_new[i]))
            err_sq += (y_err[i] / scale) ** 2
        err = np.sqrt(err_sq / STATE_SIZE)
        if err <= 1.0:
            t_new = t_end if final else t + h
            while saved < output_times.shape[0] and output_times[saved] <= t_new:
                if final and saved == output_times.shape[0] - 1:
                    out_states[saved, :] = y_new
                    normalise_quaternion(out_states[saved])
                else:
                    dense_output_into(state, h, (output_times[saved] - t) / h, stages, out_states[saved])
                saved += 1
            t = t_new
            for i in range(STATE_SIZE):
                state[i] = y_new[i]
                k_first[i] = stages[6, i]
            normalise_quaternion(state)
            status = check_state(state)
            if status != STATUS_OK:
                return status, saved, steps
            h *= 5.0 if err == 0.0 else min(5.0, max(0.2, 0.9 * err ** -0.2))
        else:
            h *= max(0.2, 0.9 * err ** -0.25)
        if h < h_min:
            return STATUS_STEP_TOO_SMALL, saved, steps
    return STATUS_OK, saved, steps
