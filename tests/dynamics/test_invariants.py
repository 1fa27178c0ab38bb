"""Conservation laws, limits and analytic solutions of the equations of motion."""

import numpy as np
import pytest

from sensorfish.dynamics.integrators import integrate_dopri5, integrate_rk4
from sensorfish.dynamics.simulate import RunSettings, initial_state, simulate
from sensorfish.fields import analytic
from sensorfish.physics.body import Body, Fluid, body_model, seed001_body, sensor_fish
from sensorfish.physics.rotation import quaternion_from_euler, rotation_matrix

STILL = analytic.uniform([0.0, 0.0, 0.0])


def inviscid(model):
    """The same body with no viscous force at all (Kirchhoff's ideal-fluid problem)."""
    return model._replace(frontal_area=0.0, strip_weight=np.zeros_like(model.strip_weight), lift_slope=0.0,
                          viscosity=0.0)


def test_kinetic_energy_of_body_plus_added_mass_is_conserved():
    """Kirchhoff's equations in still ideal fluid conserve T = 1/2 nu^T (M_RB + M_A) nu."""
    body = Body("cylinder", 0.1, 0.02, 0.04, center_of_mass=(0.01, 0.002, -0.003))
    model = inviscid(body_model(body, Fluid(gravity=(0.0, 0.0, 0.0))))
    M = body.rigid_body_mass_matrix() + model.added_mass
    state0 = initial_state([0, 0, 0], quaternion_from_euler(0.3, 0.5, -0.2), [1.0, 0.4, -0.7], [3.0, -2.0, 5.0])
    times = np.linspace(0.0, 2.0, 201)
    states = np.empty((201, 13))
    status, saved, _ = integrate_dopri5(model, STILL, state0, times, 1e-12, 1e-14, 1e-4, np.inf, 10**7, states)
    assert status == 0 and saved == 201
    nu = states[:, 7:]
    energy = 0.5 * np.einsum("ni,ij,nj->n", nu, M, nu)
    assert np.max(np.abs(energy / energy[0] - 1.0)) < 1e-9
    # the motion is non-trivial: the velocity direction changes (Munk moment, Coriolis coupling)
    assert np.linalg.norm(nu[-1] - nu[0]) > 0.1 * np.linalg.norm(nu[0])


def test_neutrally_buoyant_body_is_carried_up_to_the_flow_speed():
    flow = np.array([2.0, 0.5, 0.0])
    trajectory = simulate(seed001_body(), Fluid(), analytic.uniform(flow),
                          initial_state([0, 0, 0], quaternion_from_euler(0.4, 0.3, 0.2), [0, 0, 0], [0, 0, 0]),
                          RunSettings(duration=5.0, output_rate=20))
    assert trajectory.status == "ok"
    final = trajectory.states[-1]
    velocity_inertial = rotation_matrix(final[3:7]).T @ final[7:10]
    assert np.allclose(velocity_inertial, flow, atol=0.01 * np.linalg.norm(flow))


def test_neutral_body_follows_solid_body_rotation():
    """With the fluid-acceleration (Froude-Krylov) force a neutrally buoyant body stays on its circle."""
    omega = 1.0
    body = seed001_body()
    radius = 1.0
    state0 = initial_state([radius, 0, 0], [0, 0, 0, 1], [0, omega * radius, 0], [0, 0, omega])
    trajectory = simulate(body, Fluid(gravity=(0, 0, 0)), analytic.solid_rotation([0, 0, omega]), state0,
                          RunSettings(duration=2 * np.pi, output_rate=10))
    radii = np.linalg.norm(trajectory.position[:, :2], axis=1)
    assert np.max(np.abs(radii - radius)) < 1e-6


def test_quaternion_norm_is_held():
    state0 = initial_state([0, 0, 0], quaternion_from_euler(0.1, 1.5, 2.0), [0, 0, 0], [40.0, -30.0, 25.0])
    model = body_model(sensor_fish(), Fluid())
    states = np.empty((2001, 13))
    integrate_rk4(model, analytic.simple_shear(50.0), state0, 0.0, 1e-4, 20000, 10, states)
    norms = np.linalg.norm(states[:, 3:7], axis=1)
    assert np.max(np.abs(norms - 1.0)) < 1e-12


def test_stokes_settling_velocity_seed001_4_3_1():
    """d = 0.1 mm, rho_p = 1600, rho = 1000, mu = 1.12e-3, g = 9.8: U = 2.917e-3 m/s (seed 001 eq. 4.13).

    The creeping-flow model (Appendix A, K = 6 for a sphere) is Stokes' law and reproduces it. The
    settling Reynolds number is 0.26, where the real drag is already ~6 % above Stokes: the
    high-Re model's Clift-Gauvin correlation settles correspondingly slower, as Oseen's
    correction C_D = 24/Re (1 + 3/16 Re) predicts.
    """
    fluid = Fluid(density=1000.0, viscosity=1.12e-3, gravity=(0.0, 0.0, 9.8))
    state0 = initial_state([0, 0, 0], [0, 0, 0, 1], [0, 0, 0], [0, 0, 0])
    settings = RunSettings(duration=0.05, output_rate=1000)
    creeping = simulate(Body.from_density("sphere", 1e-4, 1e-4, 1600.0, hydrodynamics="low_re"), fluid, STILL,
                        state0, settings)
    assert creeping.status == "ok"
    assert creeping.velocity_body[-1, 2] == pytest.approx(2.917e-3, rel=5e-3)
    stokes = (1600.0 - 1000.0) * 9.8 * 1e-4**2 / (18 * 1.12e-3)
    assert creeping.velocity_body[-1, 2] == pytest.approx(stokes, rel=1e-6)
    finite_re = simulate(Body.from_density("sphere", 1e-4, 1e-4, 1600.0), fluid, STILL, state0, settings)
    settling = finite_re.velocity_body[-1, 2]
    reynolds = settling * 1e-4 / (1.12e-3 / 1000.0)
    assert settling < stokes
    # Clift-Gauvin and Oseen differ by ~1 % at Re = 0.26
    assert settling == pytest.approx(stokes / (1 + 3 / 16 * reynolds), rel=0.02)


def test_low_re_spheroid_settles_at_brenner_velocity():
    """A 5:1 spheroid settling broadside and end-on in creeping flow: U = (m - rho V) g / (pi mu a k)."""
    from sensorfish.physics.low_re import brenner_translation_dyadic

    length, diameter = 5e-4, 1e-4
    spheroid = Body.from_density("spheroid", length, diameter, 1200.0, hydrodynamics="low_re")
    fluid = Fluid(density=1000.0, viscosity=1e-3)
    k_axial, k_transverse = brenner_translation_dyadic(5.0)
    weight = (spheroid.mass - 1000.0 * spheroid.volume) * 9.80665
    for euler, k in (((0.0, 0.0, 0.0), k_transverse), ((0.0, np.pi / 2, 0.0), k_axial)):
        trajectory = simulate(spheroid, fluid, STILL, initial_state([0, 0, 0], quaternion_from_euler(*euler),
                                                                  [0, 0, 0], [0, 0, 0]),
                              RunSettings(duration=0.02, output_rate=1000))
        settling = np.gradient(trajectory.position[:, 2], trajectory.time)[-1]
        assert settling == pytest.approx(weight / (np.pi * 1e-3 * diameter / 2 * k), rel=1e-3)


def test_low_re_oblique_spheroid_settles_without_turning():
    """Stokes flow: a spheroid settling at an angle keeps its orientation and drifts sideways,
    with velocity (m - rho V) g K^-1 / (pi mu a) resolved in body axes (Happel & Brenner)."""
    from sensorfish.physics.low_re import brenner_translation_dyadic

    spheroid = Body.from_density("spheroid", 5e-4, 1e-4, 1200.0, hydrodynamics="low_re")
    fluid = Fluid(density=1000.0, viscosity=1e-3)
    pitch = np.radians(35.0)
    trajectory = simulate(spheroid, fluid, STILL, initial_state([0, 0, 0], quaternion_from_euler(0.0, pitch, 0.0),
                                                              [0, 0, 0], [0, 0, 0]),
                          RunSettings(duration=0.1, output_rate=1000))  # ~30 relaxation times
    assert np.allclose(trajectory.quaternion[-1], trajectory.quaternion[0], atol=1e-9)
    k_axial, k_transverse = brenner_translation_dyadic(5.0)
    weight = (spheroid.mass - 1000.0 * spheroid.volume) * 9.80665
    Q = rotation_matrix(trajectory.quaternion[0])
    force_body = Q @ np.array([0.0, 0.0, weight])
    velocity_body = force_body / (np.pi * 1e-3 * 0.5e-4 * np.array([k_axial, k_transverse, k_transverse]))
    expected = Q.T @ velocity_body
    measured = (trajectory.position[-1] - trajectory.position[-11]) / (trajectory.time[-1] - trajectory.time[-11])
    assert np.allclose(measured, expected, rtol=1e-3, atol=1e-3 * np.linalg.norm(expected))
    assert abs(expected[0]) > 0.05 * np.linalg.norm(expected)  # it really drifts sideways


def test_low_re_spheroid_tumbles_with_jeffery_period():
    """Torque-free spheroid in simple shear: Jeffery period T = 2 pi (beta + 1/beta) / shear rate."""
    beta, rate = 4.0, 10.0
    spheroid = Body.from_density("spheroid", 4e-4, 1e-4, 1000.0, hydrodynamics="low_re")
    # in the x-y plane of the shear, starting aligned with the flow
    # a viscous fluid (0.05 Pa s) keeps the particle Stokes number ~5e-4, so inertia hardly lags the orbit
    trajectory = simulate(spheroid, Fluid(viscosity=0.05, gravity=(0, 0, 0)), analytic.simple_shear(rate),
                          # released turning at Jeffery's rate for phi = 0, so there is no spin-up
                          initial_state([0, 0, 0], [0, 0, 0, 1], [0, 0, 0], [0, 0, -rate / (beta**2 + 1)]),
                          RunSettings(duration=7.0, output_rate=2000, rtol=1e-10, atol=1e-12))
    axis = np.array([rotation_matrix(e).T[:, 0] for e in trajectory.quaternion])
    angle = np.unwrap(np.arctan2(axis[:, 1], axis[:, 0]))
    # a full revolution of the axis is two Jeffery half-periods (pi turn each)
    period = 2 * np.pi * (beta + 1 / beta) / rate
    turned = np.interp(period, trajectory.time, angle) - angle[0]
    assert turned == pytest.approx(-2 * np.pi, rel=2e-3)
    # Jeffery's orbit: tan(phi) = tan(-rate t / (beta + 1/beta)) / beta (phi from the flow direction)
    t = trajectory.time
    window = t < period
    psi = -rate * t[window] / (beta + 1 / beta)
    expected = np.unwrap(np.arctan2(np.sin(psi), beta * np.cos(psi)))
    assert np.allclose(angle[window], expected, atol=2e-3)


def test_energy_never_created_with_drag():
    """Still fluid, neutral body, drag on: total kinetic energy only decreases."""
    body = seed001_body()
    model = body_model(body, Fluid(gravity=(0, 0, 0)))
    M = body.rigid_body_mass_matrix() + model.added_mass
    state0 = initial_state([0, 0, 0], quaternion_from_euler(0.3, 0.2, 0.1), [1.0, 0.5, -0.3], [10.0, 5.0, -3.0])
    times = np.linspace(0, 1.0, 101)
    states = np.empty((101, 13))
    integrate_dopri5(model, STILL, state0, times, 1e-10, 1e-12, 1e-4, np.inf, 10**7, states)
    energy = 0.5 * np.einsum("ni,ij,nj->n", states[:, 7:], M, states[:, 7:])
    assert np.all(np.diff(energy) <= 1e-12 * energy[0])
    assert energy[-1] < 0.5 * energy[0]


@pytest.mark.parametrize("body", [sensor_fish(), Body("spheroid", 0.004, 0.001, 2.2e-6, center_of_mass=(2e-4, 0.0, 1e-4),
                                                     hydrodynamics="low_re")], ids=["sensor_fish", "low_re_spheroid"])
def test_a_uniform_flow_offset_is_a_moving_frame(body):
    """Galilean invariance: a body at velocity v in the flow V + c accelerates as one at v - c in
    the flow V seen from a frame moving at c, which is V(x' + c t): the same sample but unsteady,
    dV/dt += (grad V) c and d(omega)/dt += (grad omega) c; to rounding, and the body-axes velocity
    rate differs by the turn of the body axes, -w x (Q c). The flow is curved (velocity, gradient
    and vorticity gradient all nonzero), so without the frame's unsteady term (grad V) c the two
    differ by the flow acceleration that a neutrally buoyant body follows. The filter's model
    (``navigation.model_rates``) takes the simpler, equal form: V's sample with c added to its
    velocity, at v."""
    from sensorfish.dynamics.rhs import RHS_SCRATCH, rigid_body_rhs, rigid_body_rhs_sampled
    from sensorfish.fields.base import FLOW_DVDT, FLOW_DVORTICITY_DT, FLOW_GRADIENT, FLOW_SIZE, FLOW_VORTICITY_GRAD
    from sensorfish.fields.sampling import sample_flow

    model = body_model(body, Fluid())
    offset = np.array([0.3, -0.2, 0.15])
    curved = dict(peak=4.0, half_width=0.5, centre=0.1, flow_axis=0, shear_axis=1)
    field = analytic.parabolic(**curved, base=(1.0, 0.0, 0.5))
    shifted = analytic.parabolic(**curved, base=(1.0 + offset[0], offset[1], 0.5 + offset[2]))
    state = initial_state([0.2, 0.3, -0.1], quaternion_from_euler(0.4, -0.3, 1.1), [1.5, 0.4, -0.2], [6.0, -4.0, 9.0])
    Q = rotation_matrix(state[3:7])
    expected = np.empty(13)
    assert rigid_body_rhs(0.0, state, model, shifted, expected, np.empty(FLOW_SIZE)) == 0
    moving = state.copy()
    moving[7:10] -= Q @ offset
    flow = np.empty(FLOW_SIZE)
    sample_flow(field, moving[0:3], 0.0, flow)
    flow[FLOW_DVDT:FLOW_DVDT + 3] += flow[FLOW_GRADIENT:FLOW_GRADIENT + 9].reshape(3, 3) @ offset
    flow[FLOW_DVORTICITY_DT:FLOW_DVORTICITY_DT + 3] += flow[FLOW_VORTICITY_GRAD:FLOW_VORTICITY_GRAD + 9].reshape(3, 3) @ offset
    got = np.empty(13)
    rigid_body_rhs_sampled(moving, model, flow, got, np.empty(RHS_SCRATCH))
    turn = np.cross(state[10:13], Q @ offset)
    assert np.allclose(got[7:10] - turn, expected[7:10], rtol=0, atol=1e-10 * np.abs(expected[7:10]).max())
    assert np.allclose(got[10:13], expected[10:13], rtol=0, atol=1e-10 * np.abs(expected[10:13]).max())
    # the filter's form: the offset added to the sample's velocity, at the body's own velocity
    sample_flow(field, state[0:3], 0.0, flow)
    flow[0:3] += offset
    rigid_body_rhs_sampled(state, model, flow, got, np.empty(RHS_SCRATCH))
    assert np.allclose(got[7:13], expected[7:13], rtol=0, atol=1e-10 * np.abs(expected[7:13]).max())
    # the unsteady term is what makes it hold: without it the rate is off by ~ (grad V) c
    sample_flow(field, moving[0:3], 0.0, flow)
    rigid_body_rhs_sampled(moving, model, flow, got, np.empty(RHS_SCRATCH))
    assert np.abs(got[7:10] - turn - expected[7:10]).max() > 0.1
