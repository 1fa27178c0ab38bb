"""The batch tracker kernel: every particle advanced independently, ``prange`` over particles.

One particle's history is a pure function of its initial state, its start time and its
random-number state (two 64-bit words from ``SeedSequence([seed, i])``), so the results
are bit-identical however the particles are split into chunks, workers or threads.

Per particle, until it leaves through an outlet, times out, gets stuck or fails:

1. the derivative at the current state (``rigid_body_rhs`` of the dynamics layer, or the
   flow velocity for a passive tracer) and the flow sample there, from which the
   exposures are logged (:mod:`sensorfish.tracking.exposure`) and a trajectory row is
   written at each output time;
2. the step: RK4 with fixed ``dt`` split into equal substeps when contact step control
   asks for less (so outputs stay on the ``dt`` grid), or adaptive Dormand-Prince 5(4)
   with its step also clipped to the next output time and the contact limit;
3. contact resolution with the solids (:mod:`sensorfish.tracking.contact`), contact
   episodes and their classification.

Turbulent dispersion (eddy interaction / discrete random walk, as CFD codes offer it):
each eddy gives a velocity fluctuation ``u'`` with components ``N(0, 2k/3)`` and lives
``lifetime_factor * T_L``, ``T_L = C_L k / epsilon`` (Gosman & Ioannides 1983; ANSYS
Fluent's DRW defaults C_L = 0.15, lifetime 2 T_L). As in those codes it acts through the
drag only: the body feels ``drag(nu_r - u') - drag(nu_r)`` on top of the mean-flow
forces; a passive tracer moves with ``V + u'``. The eddy-crossing time is not modelled
(the bodies move with the flow, so eddies end by their lifetime).
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from ..dynamics.integrators import _A as _DP_A, _C as _DP_C, _E as _DP_E  # Dormand & Prince (1980)
from ..dynamics.integrators import RK4_STAGE, check_state, normalise_quaternion
from ..dynamics.rhs import RHS_SCRATCH, STATE_SIZE, high_re_drag_into, rigid_body_rhs_into
from ..fields.base import (
    FLOW_DISSIPATION,
    FLOW_DVDT,
    FLOW_GRADIENT,
    FLOW_PRESSURE,
    FLOW_SIZE,
    FLOW_TKE,
    SOLID_DISTANCE,
    SOLID_NORMAL,
    SOLID_SIZE,
    SOLID_TAG,
    SOLID_VELOCITY,
    STATUS_IN_SOLID,
    STATUS_OK,
    STATUS_OUTSIDE,
)
from ..fields.base import KIND_GRID
from ..fields.interpolation import _grid_flow_first_order, steady_grid_velocity
from ..fields.analytic import sample_analytic
from ..fields.sampling import sample_flow, sample_flow_first_order, sample_solids, sample_solids_in_frame, solids_frame
from ..physics.body import MODEL_LOW_RE
from ..physics.rotation import rotation_matrix, rotation_matrix_into
from .contact import contact_impulse
from .exposure import fallback_pressure, specific_force_body, strain_rate

# --- parameter vector -----------------------------------------------------------------
K_PASSIVE = 0
K_METHOD = 1  # 0 rk4, 1 dopri5
K_DT = 2
K_RTOL = 3
K_ATOL = 4
K_MAX_TIME = 5
K_SAVE_EVERY = 6  # rk4: output every this many dt; dopri5: output interval is SAVE_EVERY * DT
K_STUCK_SPEED = 7
K_STUCK_TIME = 8
K_CONTACT = 9
K_RESTITUTION = 10
K_FRICTION = 11
K_CLEAR_FRACTION = 12
K_CLEAR_FLOOR = 13
K_TOLERANCE = 14
K_MAX_SUBSTEPS = 15
K_BOUND_RADIUS = 16
K_SOLID_SPEED_MAX = 17
K_EPISODE_GAP = 18
K_STRIKE_SPEED = 19
K_STRIKE_DURATION = 20
K_SCRAPE_DURATION = 21
K_IMPACT_DURATION = 22
K_TURBULENCE = 23
K_TURB_CL = 24
K_TURB_LIFETIME = 25
K_SHEAR_THRESHOLD = 26
K_ATMOSPHERIC = 27
K_SURFACE_Z = 28
K_PRESSURE_OFFSET = 29
K_ACCLIMATION = 30  # NaN: the pressure at release
K_SENSOR = 31  # 3
K_OUTPUT = 34  # 1: write trajectory rows
N_PARAMS = 35

# --- final status ---------------------------------------------------------------------
TRACK_EXITED = 1
TRACK_TIMED_OUT = 2
TRACK_STUCK = 3
TRACK_DIVERGED = 4
TRACK_LEFT_DOMAIN = 5
TRACK_IN_SOLID = 6
TRACK_STATUS_NAMES = {0: "running", TRACK_EXITED: "exited", TRACK_TIMED_OUT: "timed_out", TRACK_STUCK: "stuck",
                      TRACK_DIVERGED: "diverged", TRACK_LEFT_DOMAIN: "left_domain", TRACK_IN_SOLID: "in_solid"}

# --- summary columns ------------------------------------------------------------------
S_STATUS = 0
S_OUTLET = 1
S_T_END = 2
S_STEPS = 3
S_PEAK_ACCEL = 4
S_PEAK_RATE = 5
S_PEAK_STRAIN = 6
S_PEAK_SHEAR_STRESS = 7
S_P_NADIR = 8
S_T_NADIR = 9
S_NADIR_POS = 10  # 3
S_P_ACCLIMATION = 13
S_P_RATE_MIN = 14
S_STRIKES = 15
S_SCRAPES = 16
S_TOUCHES = 17
S_SHEARS = 18
S_MAX_PENETRATION = 19
S_PEAK_IMPACT_ACCEL = 20
S_EVENTS_DROPPED = 21
S_ROWS = 22
S_SUBSTEPS = 23
S_MAX_CONTACT_DE = 24
S_IMPULSES = 25
S_FINAL = 26  # 13
S_T_START = 39
N_SUMMARY = 40

# --- event columns --------------------------------------------------------------------
EVENT_STRIKE = 1
EVENT_SCRAPE = 2
EVENT_TOUCH = 3
EVENT_SHEAR = 4
EVENT_NADIR = 5
EVENT_NAMES = {EVENT_STRIKE: "strike", EVENT_SCRAPE: "scrape", EVENT_TOUCH: "touch", EVENT_SHEAR: "shear",
               EVENT_NADIR: "pressure_nadir"}
E_KIND = 0
E_T_START = 1
E_T_END = 2
E_POSITION = 3  # 3
E_MAGNITUDE = 6
E_TAG = 7
E_NORMAL_SPEED = 8
E_TANGENTIAL_SPEED = 9
E_IMPULSE = 10
E_ENERGY_CHANGE = 11
E_IMPULSES = 12
N_EVENT = 13

# --- trajectory row columns -----------------------------------------------------------
R_TIME = 0
R_STATE = 1  # 13
R_ACCEL = 14
R_RATE = 15
R_STRAIN = 16
R_PRESSURE = 17
ROW_BASE = 18
R_DERIV = 18  # 13, only when the row buffer is this wide
ROW_FULL = 31

# Helpers that take the field or body tuple are inlined into ``track_particle``: a call
# that passes a tuple of arrays increfs and decrefs every array in it (about 20 atomic
# operations per call for a FlowField), and since every thread shares the same field those
# counters are contended cache lines that serialise the threads.
_HOT = dict(cache=True, inline="always")

# --- random numbers: xoroshiro128+ per particle ----------------------------------------

@njit(cache=True)
def _rotl(x, k):
    return (x << np.uint64(k)) | (x >> np.uint64(64 - k))


@njit(cache=True)
def next_uniform(rng):
    """A double in [0, 1) from the particle's 2-word xoroshiro128+ state (advanced in place)."""
    s0 = rng[0]
    s1 = rng[1]
    result = s0 + s1
    s1 ^= s0
    rng[0] = _rotl(s0, 24) ^ s1 ^ (s1 << np.uint64(16))
    rng[1] = _rotl(s1, 37)
    return float(result >> np.uint64(11)) * (1.0 / 9007199254740992.0)


@njit(cache=True)
def next_normal(rng):
    """A standard normal draw (Box-Muller, one of the pair)."""
    u1 = 1.0 - next_uniform(rng)
    u2 = next_uniform(rng)
    return np.sqrt(-2.0 * np.log(u1)) * np.cos(2.0 * np.pi * u2)


# --- derivative -----------------------------------------------------------------------

@njit(cache=True)
def _turbulent_drag_correction(body, state, flow, eddy, deriv):
    """Add H [drag(nu_r - u') - drag(nu_r)] to the body accelerations (eddy interaction)."""
    Q = rotation_matrix(state[3:7])
    G = flow[FLOW_GRADIENT:FLOW_GRADIENT + 9]
    Gb = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            acc = 0.0
            for k in range(3):
                for m in range(3):
                    acc += Q[i, k] * G[3 * k + m] * Q[j, m]
            Gb[i, j] = acc
    om_e = np.empty(3)
    om_e[0] = 0.5 * (G[7] - G[5])
    om_e[1] = 0.5 * (G[2] - G[6])
    om_e[2] = 0.5 * (G[3] - G[1])
    rel = np.empty(3)
    rel_turb = np.empty(3)
    om_rel = np.empty(3)
    for i in range(3):
        vb = 0.0
        ob = 0.0
        ub = 0.0
        for k in range(3):
            vb += Q[i, k] * flow[k]
            ob += Q[i, k] * om_e[k]
            ub += Q[i, k] * eddy[k]
        rel[i] = state[7 + i] - vb
        rel_turb[i] = rel[i] - ub
        om_rel[i] = state[10 + i] - ob
    dtau = np.zeros(6)
    if body.hydrodynamics == MODEL_LOW_RE:
        scale = np.pi * body.viscosity * body.semi_minor
        for i in range(3):
            dtau[i] = scale * body.translation_dyadic[i] * (rel[i] - rel_turb[i])
    else:
        d0 = np.empty(6)
        d1 = np.empty(6)
        high_re_drag_into(body, rel, om_rel, Gb, d0)
        high_re_drag_into(body, rel_turb, om_rel, Gb, d1)
        for i in range(6):
            dtau[i] = d1[i] - d0[i]
    for i in range(6):
        acc = 0.0
        for j in range(6):
            acc += body.inverse_mass[i, j] * dtau[j]
        deriv[7 + i] += acc


@njit(**_HOT)
def _passive_derivative(flow, eddy, deriv):
    """A passive tracer's derivative from a full flow sample: dx/dt = V + u'; slots 7:10 carry DV/Dt."""
    for i in range(STATE_SIZE):
        deriv[i] = 0.0
    for i in range(3):
        deriv[i] = flow[i] + eddy[i]
        # material acceleration DV/Dt = dV/dt + (grad V) V, for the specific force
        acc = flow[FLOW_DVDT + i]
        for j in range(3):
            acc += flow[FLOW_GRADIENT + 3 * i + j] * flow[j]
        deriv[7 + i] = acc


@njit(**_HOT)
def _first_order_members(kind, params, xs, ys, zs, times, vel, nodal, pressure, tke, dissipation, sdf, position, t,
                         out):
    """``sample_flow_first_order`` on the unpacked members of the field."""
    if kind < KIND_GRID:
        return sample_analytic(kind, params, position, t, out)
    return _grid_flow_first_order(params, xs, ys, zs, times, vel, nodal, pressure, tke, dissipation, sdf,
                                  position[0], position[1], position[2], t, out)


@njit(**_HOT)
def _stage_velocity(kind, params, xs, ys, zs, times, vel, nodal, pressure, tke, dissipation, sdf, position, t, frame,
                    flow, out):
    """:func:`flow_velocity` on the unpacked field members."""
    if kind < KIND_GRID or times.shape[0] > 1:
        status = _first_order_members(kind, params, xs, ys, zs, times, vel, nodal, pressure, tke, dissipation, sdf,
                                      position, t, flow)
        for i in range(3):
            out[i] = flow[i]
        return status
    return steady_grid_velocity(params, xs, ys, zs, vel, position[0], position[1], position[2], t, frame, out)


@njit(**_HOT)
def flow_velocity(field, position, t, frame, flow, out):
    """The flow velocity alone (``out[0:3]``, inertial) at a point; returns a status.

    The light sampler of a passive tracer's intermediate stages: on a steady grid
    :func:`sensorfish.fields.interpolation.steady_grid_velocity` (no solids test: the full
    sample at the end of each step does it, and the step is retried smaller if that lands
    in a solid); other fields (analytic, time-dependent) go through ``sample_flow``, with
    ``flow`` (FLOW_SIZE) as scratch. ``frame`` (10) caches the frame rotation between
    calls; the two mid-step stages of RK4 share one.
    """
    return _stage_velocity(field.kind, field.params, field.x, field.y, field.z, field.times, field.velocity,
                           field.nodal_gradient, field.pressure, field.tke, field.dissipation, field.sdf, position, t,
                           frame, flow, out)


@njit(**_HOT)
def _derivative(passive, turbulent, t, state, body, field, flow, eddy, deriv, work):
    """d(state)/dt with the full flow sample at the state (left in ``flow``); ``work``: RHS scratch."""
    if passive:
        status = sample_flow_first_order(field, state[0:3], t, flow)
        if status != STATUS_OK:
            for i in range(STATE_SIZE):
                deriv[i] = 0.0
            return status
        _passive_derivative(flow, eddy, deriv)
        return STATUS_OK
    status = rigid_body_rhs_into(t, state, body, field, deriv, flow, work)
    if status == STATUS_OK and turbulent:
        if eddy[0] != 0.0 or eddy[1] != 0.0 or eddy[2] != 0.0:
            _turbulent_drag_correction(body, state, flow, eddy, deriv)
    return status


@njit(**_HOT)
def _tracer_stage(t, state, field, flow, eddy, frame, deriv):
    """A passive tracer's derivative at an intermediate stage: the flow velocity alone (plus u').

    ``frame`` is the light sampler's rotation cache (:func:`flow_velocity`).
    """
    status = flow_velocity(field, state[0:3], t, frame, flow, deriv)
    if status == STATUS_OK:
        _tracer_stage_finish(eddy, deriv)
    else:
        for i in range(3, STATE_SIZE):
            deriv[i] = 0.0
    return status


@njit(**_HOT)
def _tracer_stage_finish(eddy, deriv):
    """A tracer stage's derivative from its flow velocity (``deriv[0:3]``): plus u', nothing else."""
    for i in range(3, STATE_SIZE):
        deriv[i] = 0.0
    for i in range(3):
        deriv[i] += eddy[i]


@njit(cache=True, _nrt=False)
def _tracer_rk4(kind, params, xs, ys, zs, times, vel, nodal, pressure, tke, dissipation, sdf, t, state, h, k1, eddy,
                frame, stages, tmp, new, flow, flow_next):
    """One RK4 step of a passive tracer from ``state`` (derivative ``k1``) into ``new``; returns a status.

    :func:`_rk4` with :func:`_tracer_stage` followed by the end-of-step sample
    (``sample_flow_first_order`` at ``new``, into ``flow_next``), the same arithmetic in the
    same order. It takes the field's members unpacked and is compiled without reference
    counting (``_nrt=False``; it allocates nothing): inlined into the particle loop, the
    slices and tuple members of these four samples cost dozens of atomic counter updates
    per step, about 40 % of a tracer's step (measured with perf).
    """
    previous = k1
    for s in range(1, 4):
        a = RK4_STAGE[s]
        for i in range(STATE_SIZE):
            tmp[i] = state[i] + a * h * previous[i]
        st = _stage_velocity(kind, params, xs, ys, zs, times, vel, nodal, pressure, tke, dissipation, sdf, tmp[0:3],
                             t + a * h, frame, flow, stages[s])
        if st != STATUS_OK:
            return st
        _tracer_stage_finish(eddy, stages[s])
        previous = stages[s]
    k2, k3, k4 = stages[1], stages[2], stages[3]
    for i in range(STATE_SIZE):
        new[i] = state[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
    return _first_order_members(kind, params, xs, ys, zs, times, vel, nodal, pressure, tke, dissipation, sdf, new[0:3],
                                t + h, flow_next)




# --- contact helpers ------------------------------------------------------------------

@njit(**_HOT)
def _probe_sample(field, state, Q, probe, solid_frame, solid, centre):
    """Sample the solids at a probe centre (inertial); returns (status, gap = sdf - radius).

    ``solid_frame`` is the solids' frame at the state's time (:func:`solids_frame`), computed once for
    all of a body's probes.
    """
    for i in range(3):
        acc = state[i]
        for k in range(3):
            acc += Q[k, i] * probe[k]
        centre[i] = acc
    status = sample_solids_in_frame(field, centre, solid_frame, solid)
    return status, solid[SOLID_DISTANCE] - probe[3]


@njit(**_HOT)
def _contact_point_velocity(state, Q, probe, solid, passive, k1, point_b, v_rel_b, normal_b):
    """Contact point (body axes), its velocity relative to the solid and the normal, body axes."""
    for i in range(3):
        acc = 0.0
        for k in range(3):
            acc += Q[i, k] * solid[SOLID_NORMAL + k]
        normal_b[i] = acc
    for i in range(3):
        point_b[i] = probe[i] - probe[3] * normal_b[i]
    w0, w1, w2 = state[10], state[11], state[12]
    for i in range(3):
        vs = 0.0
        for k in range(3):
            vs += Q[i, k] * solid[SOLID_VELOCITY + k]
        if passive:
            vb = 0.0
            for k in range(3):
                vb += Q[i, k] * k1[k]
            v_rel_b[i] = vb - vs
        else:
            v_rel_b[i] = state[7 + i] - vs
    if not passive:
        v_rel_b[0] += w1 * point_b[2] - w2 * point_b[1]
        v_rel_b[1] += w2 * point_b[0] - w0 * point_b[2]
        v_rel_b[2] += w0 * point_b[1] - w1 * point_b[0]
    return v_rel_b[0] * normal_b[0] + v_rel_b[1] * normal_b[1] + v_rel_b[2] * normal_b[2]


@njit(**_HOT)
def _step_limit(field, state, t, k1, probes, params, passive, h_nominal, d0, status, solid, centre, point_b,
                v_rel_b, normal_b):
    """Largest step that closes at most ``clearance_fraction`` of the clearance (see contact.py).

    ``d0`` and ``status`` are the solids sample at the body origin (state, t).
    """
    if status != STATUS_OK or not np.isfinite(d0):
        return h_nominal
    fraction = params[K_CLEAR_FRACTION]
    floor = params[K_CLEAR_FLOOR]
    bound = params[K_BOUND_RADIUS]
    speed = np.sqrt(k1[0] ** 2 + k1[1] ** 2 + k1[2] ** 2)
    rate = 0.0 if passive else np.sqrt(state[10] ** 2 + state[11] ** 2 + state[12] ** 2)
    s_far = speed + rate * bound + params[K_SOLID_SPEED_MAX]
    c0 = d0 - bound
    if s_far <= 0.0:
        return h_nominal
    if c0 > 0.0 and fraction * c0 >= s_far * h_nominal:
        return h_nominal
    if c0 > 4.0 * floor:
        return fraction * c0 / s_far
    Q = rotation_matrix(state[3:7])
    solid_frame = solids_frame(field, t)
    h = h_nominal
    for p in range(probes.shape[0]):
        st, gap = _probe_sample(field, state, Q, probes[p], solid_frame, solid, centre)
        if st != STATUS_OK or not np.isfinite(gap):
            continue
        vn = _contact_point_velocity(state, Q, probes[p], solid, passive, k1, point_b, v_rel_b, normal_b)
        if vn < 0.0:
            limit = fraction * max(gap, floor) / (-vn)
            if limit < h:
                h = limit
    return h


# --- one particle ---------------------------------------------------------------------

@njit(cache=True)
def _emit(events, n_events, summary, kind, t0, t1, pos, magnitude, tag, vn, vt, impulse, dE, n_imp):
    if n_events >= events.shape[0]:
        summary[S_EVENTS_DROPPED] += 1.0
        return n_events
    row = events[n_events]
    row[E_KIND] = kind
    row[E_T_START] = t0
    row[E_T_END] = t1
    for i in range(3):
        row[E_POSITION + i] = pos[i]
    row[E_MAGNITUDE] = magnitude
    row[E_TAG] = tag
    row[E_NORMAL_SPEED] = vn
    row[E_TANGENTIAL_SPEED] = vt
    row[E_IMPULSE] = impulse
    row[E_ENERGY_CHANGE] = dE
    row[E_IMPULSES] = n_imp
    return n_events + 1


@njit(cache=True)
def _close_episode(events, n_events, summary, params, ep_t0, ep_last, ep_pos, ep_tag, ep_vn, ep_vt, ep_impulse,
                   ep_dE, ep_n, s_vn, s_vt, s_end, s_impulse, s_dE, s_n):
    """Classify a finished contact episode and log it (rule in docs/tracking.md).

    A **strike** is a hard impact: closing speed >= ``strike_speed`` within the first
    ``strike_duration`` of the episode (the ``s_*`` totals cover that impact phase). A
    **scrape** is sustained contact: the episode lasts >= ``scrape_duration``. An episode can
    be both (a blade hits the body, then pushes it along): a strike row for the impact and
    a scrape row for the whole episode. Anything else is a **touch**.
    """
    strike = s_vn >= params[K_STRIKE_SPEED]
    scrape = ep_last - ep_t0 >= params[K_SCRAPE_DURATION]
    if strike:
        summary[S_STRIKES] += 1.0
        n_events = _emit(events, n_events, summary, EVENT_STRIKE, ep_t0, s_end, ep_pos, s_vn, ep_tag, s_vn, s_vt,
                         s_impulse, s_dE, s_n)
    if scrape:
        summary[S_SCRAPES] += 1.0
        n_events = _emit(events, n_events, summary, EVENT_SCRAPE, ep_t0, ep_last, ep_pos, ep_vn, ep_tag, ep_vn, ep_vt,
                         ep_impulse, ep_dE, ep_n)
    if not strike and not scrape:
        summary[S_TOUCHES] += 1.0
        n_events = _emit(events, n_events, summary, EVENT_TOUCH, ep_t0, ep_last, ep_pos, ep_vn, ep_tag, ep_vn, ep_vt,
                         ep_impulse, ep_dE, ep_n)
    return n_events


@njit(cache=True)
def track_particle(body, field, state0, t0, rng, params, outlets, probes, summary, rows, events):
    """Advance one particle; fills ``summary`` (N_SUMMARY), ``rows`` and ``events``; returns (rows, events)."""
    passive = params[K_PASSIVE] != 0.0
    dopri = params[K_METHOD] != 0.0
    turbulent = params[K_TURBULENCE] != 0.0
    contact_on = params[K_CONTACT] != 0.0
    dt = params[K_DT]
    max_time = params[K_MAX_TIME]
    save_every = int(params[K_SAVE_EVERY])
    output = params[K_OUTPUT] != 0.0 and rows.shape[0] > 0
    full_rows = rows.shape[1] >= ROW_FULL
    h_min = dt / params[K_MAX_SUBSTEPS]
    density = body.fluid_density
    gravity = body.gravity
    sensor = params[K_SENSOR:K_SENSOR + 3]
    # the field's members, unpacked once for the reference-count-free tracer step
    f_kind, f_params, f_x, f_y, f_z, f_times = field.kind, field.params, field.x, field.y, field.z, field.times
    f_velocity, f_nodal, f_pressure, f_tke, f_dissipation, f_sdf = (field.velocity, field.nodal_gradient,
                                                                    field.pressure, field.tke, field.dissipation,
                                                                    field.sdf)

    state = state0.copy()
    new = np.empty(STATE_SIZE)
    tmp = np.empty(STATE_SIZE)
    k1 = np.empty(STATE_SIZE)
    stages = np.empty((7, STATE_SIZE))
    err = np.empty(STATE_SIZE)
    flow = np.empty(FLOW_SIZE)
    rhs_work = np.empty(RHS_SCRATCH)
    flow_stage = np.empty(FLOW_SIZE)
    flow_next = np.empty(FLOW_SIZE)  # passive: the full sample at the end of the last step
    frame = np.full(10, np.nan)  # the stage sampler's frame rotation cache
    solid = np.empty(SOLID_SIZE)
    centre = np.empty(3)
    point_b = np.empty(3)
    v_rel_b = np.empty(3)
    normal_b = np.empty(3)
    dnu = np.empty(6)
    J = np.empty(3)
    force = np.empty(3)
    gravity_b = np.empty(3)
    Q_step = np.empty((3, 3))
    eddy = np.zeros(3)
    for i in range(N_SUMMARY):
        summary[i] = 0.0
    summary[S_OUTLET] = -1.0
    summary[S_P_NADIR] = np.inf
    summary[S_P_RATE_MIN] = 0.0
    summary[S_MAX_CONTACT_DE] = -np.inf

    t = t0
    boundary = 0  # rk4: number of dt boundaries reached
    h_adapt = dt
    n_rows = 0
    n_events = 0
    status = 0
    on_output = True
    fresh = True
    eddy_end = -np.inf
    stuck_since = -1.0
    release_speed_sq = np.nan
    acclimation = params[K_ACCLIMATION]
    p_prev = np.nan
    t_prev = np.nan
    in_shear = False
    shear_t0 = 0.0
    shear_peak = 0.0
    shear_pos = np.zeros(3)
    episode = False
    ep_t0 = 0.0
    ep_last = 0.0
    ep_tag = -1.0
    ep_vn = 0.0
    ep_vt = 0.0
    ep_impulse = 0.0
    ep_dE = 0.0
    ep_n = 0
    ep_pos = np.zeros(3)
    s_vn = 0.0  # the impact phase (first strike_duration) of the episode
    s_vt = 0.0
    s_end = 0.0
    s_impulse = 0.0
    s_dE = 0.0
    s_n = 0
    flow_ready = False
    centre_valid = False  # the solids sample at the body origin is that of (state, t)
    centre_status = STATUS_OK
    centre_d0 = np.inf
    steps = 0
    out_interval = dt * save_every
    out_index = 1
    next_out = t0 + out_interval

    while True:
        if fresh:
            if flow_ready:
                for i in range(FLOW_SIZE):
                    flow[i] = flow_next[i]
            if turbulent and t >= eddy_end:
                # a new eddy from the local k and epsilon (flow sampled at this state)
                if not flow_ready:
                    sample_flow(field, state[0:3], t, flow)
                k = flow[FLOW_TKE]
                eps = flow[FLOW_DISSIPATION]
                if np.isfinite(k) and np.isfinite(eps) and k > 0.0 and eps > 0.0:
                    sigma = np.sqrt(2.0 * k / 3.0)
                    for i in range(3):
                        eddy[i] = sigma * next_normal(rng)
                    eddy_end = t + params[K_TURB_LIFETIME] * params[K_TURB_CL] * k / eps
                else:
                    for i in range(3):
                        eddy[i] = 0.0
                    eddy_end = t
            if flow_ready:
                _passive_derivative(flow, eddy, k1)
                st = STATUS_OK
            else:
                st = _derivative(passive, turbulent, t, state, body, field, flow, eddy, k1, rhs_work)
            if st != STATUS_OK:
                status = TRACK_IN_SOLID if st == STATUS_IN_SOLID else TRACK_LEFT_DOMAIN
                break
            if passive:
                for i in range(3):
                    state[7 + i] = flow[i]
                state[10] = 0.5 * (flow[FLOW_GRADIENT + 7] - flow[FLOW_GRADIENT + 5])
                state[11] = 0.5 * (flow[FLOW_GRADIENT + 2] - flow[FLOW_GRADIENT + 6])
                state[12] = 0.5 * (flow[FLOW_GRADIENT + 3] - flow[FLOW_GRADIENT + 1])
                for i in range(3):
                    force[i] = k1[7 + i] - gravity[i]
            else:
                # into scratch: an allocation per step updates the runtime's global atomic
                # counters, a cache line every thread of the batch writes
                rotation_matrix_into(state[3:7], Q_step)
                for i in range(3):
                    acc = 0.0
                    for k in range(3):
                        acc += Q_step[i, k] * gravity[k]
                    gravity_b[i] = acc
                specific_force_body(state[7:10], state[10:13], k1[7:10], k1[10:13], sensor, gravity_b, force)
            accel = np.sqrt(force[0] ** 2 + force[1] ** 2 + force[2] ** 2)
            rate = np.sqrt(state[10] ** 2 + state[11] ** 2 + state[12] ** 2)
            strain = strain_rate(flow[FLOW_GRADIENT:FLOW_GRADIENT + 9])
            speed_sq = flow[0] ** 2 + flow[1] ** 2 + flow[2] ** 2
            if not np.isfinite(release_speed_sq):
                release_speed_sq = speed_sq
            pressure = flow[FLOW_PRESSURE]
            if np.isfinite(pressure):
                pressure += params[K_PRESSURE_OFFSET]
            else:
                pressure = fallback_pressure(state[0:3], speed_sq, release_speed_sq, density, gravity,
                                             params[K_ATMOSPHERIC], params[K_SURFACE_Z])
            if not np.isfinite(acclimation):
                acclimation = pressure
            summary[S_PEAK_ACCEL] = max(summary[S_PEAK_ACCEL], accel)
            summary[S_PEAK_RATE] = max(summary[S_PEAK_RATE], rate)
            summary[S_PEAK_STRAIN] = max(summary[S_PEAK_STRAIN], strain)
            if pressure < summary[S_P_NADIR]:
                summary[S_P_NADIR] = pressure
                summary[S_T_NADIR] = t
                for i in range(3):
                    summary[S_NADIR_POS + i] = state[i]
            if np.isfinite(p_prev) and t > t_prev:
                summary[S_P_RATE_MIN] = min(summary[S_P_RATE_MIN], (pressure - p_prev) / (t - t_prev))
            p_prev = pressure
            t_prev = t
            if strain >= params[K_SHEAR_THRESHOLD]:
                if not in_shear:
                    in_shear = True
                    shear_t0 = t
                    shear_peak = -1.0
                if strain > shear_peak:
                    shear_peak = strain
                    for i in range(3):
                        shear_pos[i] = state[i]
            elif in_shear:
                in_shear = False
                summary[S_SHEARS] += 1.0
                n_events = _emit(events, n_events, summary, EVENT_SHEAR, shear_t0, t, shear_pos, shear_peak, -1.0,
                                 0.0, 0.0, 0.0, 0.0, 0.0)
            if output and on_output:
                if n_rows < rows.shape[0]:
                    row = rows[n_rows]
                    row[R_TIME] = t
                    for i in range(STATE_SIZE):
                        row[R_STATE + i] = state[i]
                    row[R_ACCEL] = accel
                    row[R_RATE] = rate
                    row[R_STRAIN] = strain
                    row[R_PRESSURE] = pressure
                    if full_rows:
                        for i in range(STATE_SIZE):
                            row[R_DERIV + i] = k1[i]
                    n_rows += 1
            # termination
            exited = -1
            for o in range(outlets.shape[0]):
                side = 0.0
                for i in range(3):
                    side += (state[i] - outlets[o, i]) * outlets[o, 3 + i]
                if side > 0.0:
                    exited = o
                    break
            if exited >= 0:
                summary[S_OUTLET] = exited
                status = TRACK_EXITED
                break
            if t >= max_time - 1e-12 * max(1.0, max_time):
                status = TRACK_TIMED_OUT
                break
            speed = np.sqrt(k1[0] ** 2 + k1[1] ** 2 + k1[2] ** 2)
            if speed < params[K_STUCK_SPEED]:
                if stuck_since < 0.0:
                    stuck_since = t
                elif t - stuck_since >= params[K_STUCK_TIME]:
                    status = TRACK_STUCK
                    break
            else:
                stuck_since = -1.0
            # contact episodes end after a gap
            if episode and t - ep_last > params[K_EPISODE_GAP]:
                episode = False
                n_events = _close_episode(events, n_events, summary, params, ep_t0, ep_last, ep_pos, ep_tag, ep_vn,
                                          ep_vt, ep_impulse, ep_dE, ep_n, s_vn, s_vt, s_end, s_impulse, s_dE, s_n)
            fresh = False

        # --- the step
        landing = False
        if dopri:
            h_nom = min(h_adapt, max_time - t)
            if output and next_out - t <= h_nom:
                h_nom = next_out - t
                landing = True
        else:
            h_nom = (t0 + (boundary + 1) * dt) - t
        h = h_nom
        if contact_on:
            if not centre_valid:
                centre_status = sample_solids(field, state[0:3], t, solid)
                centre_d0 = solid[SOLID_DISTANCE]
            limit = _step_limit(field, state, t, k1, probes, params, passive, h_nom, centre_d0, centre_status, solid,
                                centre, point_b, v_rel_b, normal_b)
            if limit < h_nom:
                limit = max(limit, h_min)
                if dopri:
                    h = limit
                else:
                    h = h_nom / np.ceil(h_nom / limit)
        accepted = False
        retries = 0
        flow_ready = False
        centre_valid = False
        while not accepted:
            if dopri:
                for i in range(STATE_SIZE):
                    stages[0, i] = k1[i]
                st = STATUS_OK
                for s in range(1, 7):
                    for i in range(STATE_SIZE):
                        acc = state[i]
                        for j in range(s):
                            acc += h * _DP_A[s, j] * stages[j, i]
                        tmp[i] = acc
                    if s == 6:
                        for i in range(STATE_SIZE):
                            new[i] = tmp[i]
                    if passive:
                        st = _tracer_stage(t + _DP_C[s] * h, tmp, field, flow_stage, eddy, frame, stages[s])
                    else:
                        st = _derivative(False, turbulent, t + _DP_C[s] * h, tmp, body, field, flow_stage, eddy,
                                         stages[s], rhs_work)
                    if st != STATUS_OK:
                        break
                if st == STATUS_OK:
                    # a tracer's state is its position alone
                    n_err = 3 if passive else STATE_SIZE
                    err_sq = 0.0
                    for i in range(n_err):
                        e_i = 0.0
                        for s in range(7):
                            e_i += _DP_E[s] * stages[s, i]
                        scale = params[K_ATOL] + params[K_RTOL] * max(abs(state[i]), abs(new[i]))
                        err_sq += (h * e_i / scale) ** 2
                    error = np.sqrt(err_sq / n_err)
                    if error > 1.0:
                        h *= max(0.2, 0.9 * error ** -0.25)
                        if h < 1e-14 * max(1.0, abs(t)):
                            st = STATUS_OUTSIDE
                            retries = 99
                        else:
                            continue
                    else:
                        factor = 5.0 if error == 0.0 else min(5.0, max(0.2, 0.9 * error ** -0.2))
                        if h >= h_adapt * (1.0 - 1e-12):
                            h_adapt = h * factor
                        elif factor < 1.0:
                            h_adapt = min(h_adapt, h * factor)
            elif passive:
                st = _tracer_rk4(f_kind, f_params, f_x, f_y, f_z, f_times, f_velocity, f_nodal, f_pressure, f_tke,
                                 f_dissipation, f_sdf, t, state, h, k1, eddy, frame, stages, tmp, new, flow_stage,
                                 flow_next)
            else:
                st = _rk4(passive, turbulent, t, state, h, body, field, flow_stage, eddy, frame, k1, stages, tmp,
                          new, rhs_work)
            if st == STATUS_OK and passive and dopri:
                # the full sample at the end of the step (less the vorticity gradient, which a
                # tracer does not use): the next step's exposures and k1, and the in-solid
                # test the light stage sampler leaves out
                st = sample_flow_first_order(field, new[0:3], t + h, flow_next)
            if st == STATUS_OK:
                accepted = True
                break
            # a stage left the domain or entered a solid: through an outlet, or retry smaller
            exited = -1
            for o in range(outlets.shape[0]):
                side = 0.0
                for i in range(3):
                    side += (state[i] + h * k1[i] - outlets[o, i]) * outlets[o, 3 + i]
                if side > 0.0:
                    exited = o
                    break
            if exited >= 0:
                summary[S_OUTLET] = exited
                status = TRACK_EXITED
                break
            retries += 1
            if retries > 12:
                status = TRACK_IN_SOLID if st == STATUS_IN_SOLID else TRACK_LEFT_DOMAIN
                break
            h *= 0.5
        if not accepted:
            break
        flow_ready = passive
        steps += 1
        if h < h_nom * (1.0 - 1e-12):
            summary[S_SUBSTEPS] += 1.0
            t = t + h
            on_output = False
        elif dopri:
            if landing:
                t = next_out
                out_index += 1
                next_out = t0 + out_index * out_interval
                on_output = True
            else:
                t = t + h_nom
                on_output = False
        else:
            boundary += 1
            t = t0 + boundary * dt
            on_output = boundary % save_every == 0
        for i in range(STATE_SIZE):
            state[i] = new[i]
        if passive:
            for i in range(3, 7):
                state[i] = state0[i]
        else:
            normalise_quaternion(state)
            if check_state(state) != STATUS_OK:
                status = TRACK_DIVERGED
                break
        fresh = True

        # --- contact
        if contact_on:
            centre_status = sample_solids(field, state[0:3], t, solid)
            centre_d0 = solid[SOLID_DISTANCE]
            # kept for the next step's limit unless a contact moves the body
            centre_valid = True
            if centre_status == STATUS_OK and np.isfinite(centre_d0) and \
                    centre_d0 - params[K_BOUND_RADIUS] <= params[K_TOLERANCE]:
                Q = rotation_matrix(state[3:7])
                solid_frame = solids_frame(field, t)
                touching = False
                if passive:
                    # the tracer's velocity for the approach speed is the flow's (sampled at the step's end)
                    for i in range(3):
                        k1[i] = flow_next[i] + eddy[i]
                for iteration in range(4):
                    best = -1
                    best_gap = np.inf
                    min_gap = np.inf
                    for p in range(probes.shape[0]):
                        st, gap = _probe_sample(field, state, Q, probes[p], solid_frame, solid, centre)
                        if st != STATUS_OK or not np.isfinite(gap):
                            continue
                        if gap < min_gap:
                            min_gap = gap
                        if gap < params[K_TOLERANCE] and gap < best_gap:
                            vn = _contact_point_velocity(state, Q, probes[p], solid, passive, k1, point_b,
                                                         v_rel_b, normal_b)
                            if vn < 0.0 or passive:
                                best = p
                                best_gap = gap
                    if min_gap < params[K_TOLERANCE]:
                        touching = True
                        if -min_gap > summary[S_MAX_PENETRATION]:
                            summary[S_MAX_PENETRATION] = -min_gap
                    if best < 0:
                        break
                    st, gap = _probe_sample(field, state, Q, probes[best], solid_frame, solid, centre)
                    vn = _contact_point_velocity(state, Q, probes[best], solid, passive, k1, point_b, v_rel_b,
                                                 normal_b)
                    vt = 0.0
                    for i in range(3):
                        vt += (v_rel_b[i] - vn * normal_b[i]) ** 2
                    vt = np.sqrt(vt)
                    if not episode:
                        episode = True
                        ep_t0 = t
                        ep_tag = solid[SOLID_TAG]
                        ep_vn = 0.0
                        ep_vt = 0.0
                        ep_impulse = 0.0
                        ep_dE = 0.0
                        ep_n = 0
                        s_vn = 0.0
                        s_vt = 0.0
                        s_end = t
                        s_impulse = 0.0
                        s_dE = 0.0
                        s_n = 0
                        for i in range(3):
                            ep_pos[i] = centre[i] - probes[best, 3] * solid[SOLID_NORMAL + i]
                    if -vn > ep_vn:
                        ep_vn = -vn
                        ep_vt = vt
                    impact_phase = t - ep_t0 <= params[K_STRIKE_DURATION]
                    if impact_phase:
                        s_end = t
                        if -vn > s_vn:
                            s_vn = -vn
                            s_vt = vt
                    if passive:
                        break
                    kind, dE = contact_impulse(body.inverse_mass, point_b, normal_b, v_rel_b,
                                               params[K_RESTITUTION], params[K_FRICTION], dnu, J)
                    for i in range(6):
                        state[7 + i] += dnu[i]
                    if gap < 0.0:
                        # project out of the solid along its normal
                        for i in range(3):
                            state[i] -= gap * solid[SOLID_NORMAL + i]
                        centre_valid = False
                    impulse = np.sqrt(J[0] ** 2 + J[1] ** 2 + J[2] ** 2)
                    ep_impulse += impulse
                    ep_dE += dE
                    ep_n += 1
                    if impact_phase:
                        s_impulse += impulse
                        s_dE += dE
                        s_n += 1
                    summary[S_IMPULSES] += 1.0
                    if dE > summary[S_MAX_CONTACT_DE]:
                        summary[S_MAX_CONTACT_DE] = dE
                    dv = np.sqrt(dnu[0] ** 2 + dnu[1] ** 2 + dnu[2] ** 2)
                    impact = dv / params[K_IMPACT_DURATION]
                    if impact > summary[S_PEAK_IMPACT_ACCEL]:
                        summary[S_PEAK_IMPACT_ACCEL] = impact
                if touching:
                    if not episode:
                        # touching without closing speed: a resting or grazing contact
                        episode = True
                        ep_t0 = t
                        ep_tag = solid[SOLID_TAG]
                        ep_vn = 0.0
                        ep_vt = 0.0
                        ep_impulse = 0.0
                        ep_dE = 0.0
                        ep_n = 0
                        s_vn = 0.0
                        s_vt = 0.0
                        s_end = t
                        s_impulse = 0.0
                        s_dE = 0.0
                        s_n = 0
                        for i in range(3):
                            ep_pos[i] = state[i]
                    ep_last = t

    # close open spans
    if in_shear:
        summary[S_SHEARS] += 1.0
        n_events = _emit(events, n_events, summary, EVENT_SHEAR, shear_t0, t, shear_pos, shear_peak, -1.0,
                         0.0, 0.0, 0.0, 0.0, 0.0)
    if episode:
        n_events = _close_episode(events, n_events, summary, params, ep_t0, ep_last, ep_pos, ep_tag, ep_vn, ep_vt,
                                  ep_impulse, ep_dE, ep_n, s_vn, s_vt, s_end, s_impulse, s_dE, s_n)
    if np.isfinite(summary[S_P_NADIR]):
        n_events = _emit(events, n_events, summary, EVENT_NADIR, summary[S_T_NADIR], summary[S_T_NADIR],
                         summary[S_NADIR_POS:S_NADIR_POS + 3], summary[S_P_NADIR], -1.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    else:
        summary[S_P_NADIR] = np.nan
    summary[S_STATUS] = status
    summary[S_T_END] = t
    summary[S_T_START] = t0
    summary[S_STEPS] = steps
    summary[S_P_ACCLIMATION] = acclimation
    summary[S_PEAK_SHEAR_STRESS] = body.viscosity * summary[S_PEAK_STRAIN]
    summary[S_ROWS] = n_rows
    if summary[S_IMPULSES] == 0.0:
        summary[S_MAX_CONTACT_DE] = 0.0
    for i in range(STATE_SIZE):
        summary[S_FINAL + i] = state[i]
    return n_rows, n_events


@njit(**_HOT)
def _rk4(passive, turbulent, t, state, h, body, field, flow, eddy, frame, k1, stages, tmp, out, work):
    """One classical RK4 step from ``state`` (whose derivative ``k1`` is known) into ``out``."""
    previous = k1
    for s in range(1, 4):
        a = RK4_STAGE[s]
        for i in range(STATE_SIZE):
            tmp[i] = state[i] + a * h * previous[i]
        if passive:
            st = _tracer_stage(t + a * h, tmp, field, flow, eddy, frame, stages[s])
        else:
            st = _derivative(False, turbulent, t + a * h, tmp, body, field, flow, eddy, stages[s], work)
        if st != STATUS_OK:
            return st
        previous = stages[s]
    k2, k3, k4 = stages[1], stages[2], stages[3]
    for i in range(STATE_SIZE):
        out[i] = state[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
    return STATUS_OK


def _batch(body, field, states0, t0, rng, params, outlets, probes, summary, rows, n_rows, events, n_events):
    for p in prange(states0.shape[0]):
        r, e = track_particle(body, field, states0[p], t0[p], rng[p], params, outlets, probes, summary[p],
                              rows[p], events[p])
        n_rows[p] = r
        n_events[p] = e


track_batch_parallel = njit(cache=True, parallel=True)(_batch)
track_batch_serial = njit(cache=True, nogil=True)(_batch)


@njit(cache=True)
def contact_impulses(body, field, probes, state0, t0, t1, dt, restitution, friction, times, dv_out):
    """The contacts of a body moving from ``state0`` (13) at ``t0`` to ``t1``, and their impulses.

    The state is advanced by explicit Euler steps of ``dt`` through the model's right-hand side;
    wherever a probe touches a solid (``sdf <= radius``) with a closing speed the tracker's own
    impulse is applied (:func:`contact.contact_impulse` at the contact point and normal the
    tracker uses) and a probe inside the solid is moved out along its normal, as in
    :func:`track_particle`. Which probe is resolved differs from the tracker on purpose: here the
    deepest one, if it closes, once a step (steps of ~25 us), where the tracker takes the deepest
    closing probe within a touch band, up to four a step (steps of up to a millisecond). The
    tracker's selection, shared, was measured in the reconstruction (benchmarks/RESULTS.md round
    10): neutral over 90 strike passages but ``kaplan_scrape`` 0.26 -> 0.70 m. Over the tens of
    milliseconds of a detected impact Euler's error is far below the centimetres to which a
    filter's state is known. Each contact's velocity change of the body's origin (inertial axes)
    is added to ``dv_out[i]`` (n x 3), ``i`` the first of the increasing ``times`` at or after it
    (the last row if none), so that a sliding contact's many small impulses fall where they act.
    Returns the first contact's time, or NaN if none.
    """
    state = state0.copy()
    deriv = np.empty(STATE_SIZE)
    flow = np.empty(FLOW_SIZE)
    work = np.empty(RHS_SCRATCH)
    solid = np.empty(SOLID_SIZE)
    centre = np.empty(3)
    Q = np.empty((3, 3))
    point_b = np.empty(3)
    v_rel_b = np.empty(3)
    normal_b = np.empty(3)
    J = np.empty(3)
    dnu = np.empty(6)
    unused = np.zeros(3)
    first = np.nan
    row = 0
    t = t0
    while t < t1:
        rotation_matrix_into(state[3:7], Q)
        solid_frame = solids_frame(field, t)
        best = -1
        best_gap = np.inf
        for j in range(probes.shape[0]):
            status, gap = _probe_sample(field, state, Q, probes[j], solid_frame, solid, centre)
            if status == STATUS_OK and gap < best_gap:
                best_gap = gap
                best = j
        if best >= 0 and best_gap <= 0.0:
            _probe_sample(field, state, Q, probes[best], solid_frame, solid, centre)
            vn = _contact_point_velocity(state, Q, probes[best], solid, False, unused, point_b, v_rel_b, normal_b)
            if vn < 0.0:
                contact_impulse(body.inverse_mass, point_b, normal_b, v_rel_b, restitution, friction, dnu, J)
                if not np.isfinite(first):
                    first = t
                while row < times.shape[0] - 1 and times[row] < t:
                    row += 1
                for i in range(3):
                    dv_out[row, i] += Q[0, i] * dnu[0] + Q[1, i] * dnu[1] + Q[2, i] * dnu[2]
                for i in range(6):
                    state[7 + i] += dnu[i]
            for i in range(3):
                state[i] -= best_gap * solid[SOLID_NORMAL + i]
        if rigid_body_rhs_into(t, state, body, field, deriv, flow, work) != STATUS_OK:
            return first
        for i in range(STATE_SIZE):
            state[i] += dt * deriv[i]
        normalise_quaternion(state)
        t += dt
    return first
