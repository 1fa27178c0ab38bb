"""Validation evidence: each check's reference value, its source and the value the package gives.

    python benchmarks/validation.py                          # print the markdown tables
    python benchmarks/validation.py --out docs/validation.md # and write the page (atomically)
    python benchmarks/validation.py --group integrators      # one group only (see --list)

Every measured value is computed here by calling the package's API, the same calls the unit
tests make (tests/ is not run and not imported). Reference values are published numbers
(shared/reference/data/*.csv, the seeds, papers), closed-form solutions, or independent
implementations (statsmodels, SciPy, filterpy). Where a test's case is heavy the script runs
a reduced version and says so in the check's name. Exit status 1 if any check fails.

Run time on a warm Numba cache: about 20 s on the 2-core development machine (the first
run after a source change compiles the kernels: several minutes).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
import time
from pathlib import Path
from typing import Callable

import numpy as np
import pandas as pd

REPO = Path(__file__).resolve().parents[1]
REFERENCE_DATA = REPO.parent / "shared" / "reference" / "data"
G0 = 9.80665


# --------------------------------------------------------------------------- rows


@dataclasses.dataclass(frozen=True)
class Check:
    name: str
    reference: str
    source: str
    measured: str
    tolerance: str
    passed: bool


def fmt(value) -> str:
    if isinstance(value, (bool, np.bool_)):
        return "yes" if value else "no"
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, (float, np.floating)):
        value = float(value)
        if value == 0.0:
            return "0"
        if math.isinf(value) or math.isnan(value):
            return str(value)
        return f"{value:.7g}" if 1e-3 <= abs(value) < 1e5 else f"{value:.4g}"
    if isinstance(value, (tuple, list, np.ndarray)):
        return ", ".join(fmt(v) for v in value)
    return str(value)


def relative(name, reference, measured, tolerance, source) -> Check:
    """|measured / reference - 1| <= tolerance."""
    error = abs(measured / reference - 1.0)
    return Check(name, fmt(reference), source, f"{fmt(measured)} (rel. err. {error:.1e})",
                 f"rel. {tolerance:g}", bool(error <= tolerance))


def absolute(name, reference, measured, tolerance, source) -> Check:
    """|measured - reference| <= tolerance."""
    error = abs(measured - reference)
    return Check(name, fmt(reference), source, f"{fmt(measured)} (err. {error:.1e})", f"abs. {tolerance:g}",
                 bool(error <= tolerance))


def difference(name, measured_difference, tolerance, source, reference="0") -> Check:
    """A largest difference against an independent implementation, <= tolerance."""
    return Check(name, reference, source, f"{measured_difference:.2e}", f"<= {tolerance:g}",
                 bool(measured_difference <= tolerance))


def condition(name, reference, measured, passed, tolerance, source) -> Check:
    return Check(name, reference, source, measured, tolerance, bool(passed))


def reference_csv(name: str) -> pd.DataFrame:
    path = REFERENCE_DATA / name
    if not path.exists():
        raise SystemExit(f"validation: reference table {path} is missing (shared/ must sit beside the repository)")
    return pd.read_csv(path, comment="#")


# --------------------------------------------------------------------------- seed 000


def mass_and_added_mass() -> list[Check]:
    from sensorfish.dynamics.integrators import integrate_rk4
    from sensorfish.dynamics.rhs import rigid_body_rhs
    from sensorfish.fields.analytic import uniform
    from sensorfish.physics.added_mass import lamb_factors
    from sensorfish.physics.body import Body, Fluid, body_model

    table = reference_csv("drdc_ellipsoid_checks.csv")
    drdc = dict(zip(table["quantity"], table["value"]))
    src = "seed 000 (drdc_ellipsoid_checks.csv)"
    rho = 997.0
    ellipsoid = Body.from_density("spheroid", 1.0, 1.0 / 6.0, rho)
    rows = [
        relative("6:1 ellipsoid mass (kg)", drdc["mass"], ellipsoid.mass, 1e-7, src),
        relative("6:1 ellipsoid I_xx (kg m^2)", drdc["Ixx"], ellipsoid.inertia[0, 0], 1e-7, src),
        relative("6:1 ellipsoid I_yy = I_zz (kg m^2)", drdc["Iyy"], ellipsoid.inertia[1, 1], 1e-7, src),
    ]
    k1, k2, kp = lamb_factors(1.0, 1.0 / 6.0)
    lamb_src = "Lamb (1932) art. 373, quoted by seed 000"
    rows += [relative("Lamb k1 (6:1)", 0.0451829, k1, 1e-6, lamb_src),
             relative("Lamb k2 (6:1)", 0.9171234, k2, 1e-6, lamb_src),
             relative("Lamb k' (6:1)", 0.7623149, kp, 1e-6, lamb_src)]
    k1, k2, kp = lamb_factors(1.0, 0.999)
    rows.append(difference("Lamb factors, near-sphere (L/d = 1/0.999): largest |k1 - 1/2|, |k2 - 1/2|, |k'|",
                           max(abs(k1 - 0.5), abs(k2 - 0.5), abs(kp)), 2e-3,
                           "potential flow, sphere: k1 = k2 = 1/2, k' = 0"))
    M_A = ellipsoid.added_mass(Fluid(density=rho))
    linear, angular = 0.5 * rho, 0.5 * rho
    rows += [relative("X_udot' = -m11 / (rho L^3 / 2)", drdc["Xudot_prime"], -M_A[0, 0] / linear, 1e-7, src),
             relative("Y_vdot' = Z_wdot'", drdc["Yvdot_prime"], -M_A[1, 1] / linear, 1e-7, src),
             relative("M_qdot' = N_rdot' (/ rho L^5 / 2)", drdc["Mqdot_prime"], -M_A[4, 4] / angular, 1e-7, src),
             absolute("K_pdot' (no potential-flow roll added mass)", 0.0, M_A[3, 3], 0.0, src)]
    model = body_model(ellipsoid, Fluid(density=rho, gravity=(0, 0, 0)))
    for axis, key, label in ((0, "udot_X100N", "case 1a: u' under X = 100 N (m/s^2)"),
                             (1, "vdot_Y100N", "case 1b: v' under Y = 100 N"),
                             (2, "vdot_Y100N", "case 1c: w' under Z = 100 N"),
                             (3, "pdot_K100Nm", "case 1d: p' under K = 100 N m (rad/s^2)"),
                             (4, "qdot_M100Nm", "case 1e: q' under M = 100 N m"),
                             (5, "qdot_M100Nm", "case 1f: r' under N = 100 N m")):
        load = np.zeros(6)
        load[axis] = 100.0
        rows.append(relative(label, drdc[key], (model.inverse_mass @ load)[axis], 1e-7, src))
    sphere = Body.from_density("sphere", 1.0, 1.0, rho)
    sphere_model = body_model(sphere, Fluid(density=rho, viscosity=1e-300))
    # seed 000 imposes B = 2 W by hand on an inviscid body
    sphere_model = sphere_model._replace(displaced_mass=2.0 * sphere.mass, frontal_area=0.0)
    state0 = np.zeros(13)
    state0[6] = 1.0
    still = uniform([0.0, 0.0, 0.0])
    derivative = np.empty(13)
    rigid_body_rhs(0.0, state0, sphere_model, still, derivative, np.empty(30))
    states = np.empty((101, 13))
    integrate_rk4(sphere_model, still, state0, 0.0, 1e-3, 100, 1, states)
    rows += [relative("case 1g: buoyant sphere w' (B = 2W) = -2g/3", drdc["sphere_wdot"], derivative[9], 2e-6, src),
             relative("case 1g: sphere z after 0.1 s (RK4, dt = 1 ms)", drdc["sphere_z_0.1s"], states[-1, 2], 2e-6,
                      src)]
    return rows


# --------------------------------------------------------------------------- correlations


def drag_correlations() -> list[Check]:
    from sensorfish.physics.drag import (axial_drag_coefficient_table, cylinder_cross_flow_drag_coefficient,
                                         sphere_drag_coefficient)
    from sensorfish.physics.low_re import brenner_translation_dyadic, jeffery_integrals

    rows = []
    for ld, cd in ((0.5, 1.1), (1.0, 0.93), (2.0, 0.83), (4.0, 0.85)):
        rows.append(absolute(f"axial C_D, cylinder L/d = {ld:g}", cd, axial_drag_coefficient_table(ld), 1e-15,
                             "seed 001 Table 3.1 (Hoerner)"))
    ld_fish = 0.090 / 0.0245
    rows.append(absolute(f"axial C_D, Sensor Fish L/d = {ld_fish:.3f} (linear in L/d)",
                         0.83 + (0.85 - 0.83) * (ld_fish - 2.0) / 2.0, axial_drag_coefficient_table(ld_fish), 1e-12,
                         "seed 001 Table 3.1, interpolated by hand"))
    rows.append(relative("sphere C_D Re / 24 at Re = 1e-4", 1.0, sphere_drag_coefficient(1e-4) * 1e-4 / 24.0, 0.02,
                         "Stokes (1851): C_D = 24/Re"))
    cd = sphere_drag_coefficient(1e4)
    rows.append(condition("sphere C_D at Re = 1e4", "0.38 to 0.50", fmt(cd), 0.38 < cd < 0.5, "range",
                          "standard sphere curve (Schlichting)"))
    re = 1e-3
    rows.append(relative("cylinder cross-flow C_D at Re = 1e-3", 8 * np.pi / (re * (2.002 - np.log(re))),
                         cylinder_cross_flow_drag_coefficient(re), 1e-12, "Lamb (1911) Oseen solution"))
    rows.append(absolute("cylinder cross-flow C_D at Re = 1e5", 1.1, cylinder_cross_flow_drag_coefficient(1e5), 0.01,
                         "seed 001 eq. 3.38 (Hoerner c_dc)"))
    for label, correlation in (("sphere", sphere_drag_coefficient), ("cylinder", cylinder_cross_flow_drag_coefficient)):
        grid = np.logspace(-4, 5, 20000)
        values = np.array([correlation(r) for r in grid])
        jump = float(np.max(np.abs(np.diff(np.log(values)))))
        monotone = bool(np.all(np.diff(values[grid < 1e3]) < 0))
        rows.append(condition(f"{label} C_D continuous on Re 1e-4..1e5 (max step of ln C_D, 20000 points)",
                              "no jump; decreasing below Re = 1e3", f"{jump:.2e}; decreasing: {fmt(monotone)}",
                              jump < 5e-3 and monotone, "< 5e-3", "seed 001 Fig. 3.1 (smooth bridge asked for)"))
    k_axial, k_transverse = brenner_translation_dyadic(1.0 + 1e-3)
    rows.append(relative("Brenner K, near-sphere (beta = 1.001), axial", 6.0, k_axial, 1e-3, "Stokes: K = 6 for a sphere"))
    rows.append(relative("Brenner K, near-sphere (beta = 1.001), transverse", 6.0, k_transverse, 1e-3,
                         "Stokes: K = 6 for a sphere"))
    ka, kt = brenner_translation_dyadic(1e30)
    rows.append(relative("Brenner K_transverse / K_axial, beta = 1e30", 2.0, kt / ka, 0.05,
                         "slender-body theory (Batchelor 1970): ratio -> 2"))
    worst = max(abs(sum(jeffery_integrals(b)) - 2.0) for b in (1.5, 2.0, 5.0, 20.0))
    rows.append(difference("Jeffery integrals alpha0 + beta0 + gamma0 - 2 (beta 1.5..20)", worst, 1e-12,
                           "Jeffery (1922) identity", reference="0"))
    return rows


def force_models() -> list[Check]:
    from sensorfish.physics.added_mass import added_mass_coriolis_into
    from sensorfish.physics.body import Body, Fluid, body_model, seed001_body, sensor_fish
    from sensorfish.physics.hydrostatics import hydrostatic_into
    from sensorfish.physics.lift import hoerner_lift_into
    from sensorfish.physics.rigid_body import rigid_body_mass_matrix

    rows = []
    M_A = sensor_fish().added_mass(Fluid())
    out = np.empty(6)
    u, w = 2.0, 0.5
    added_mass_coriolis_into(M_A, np.array([u, 0.0, w, 0.0, 0.0, 0.0]), out)
    rows.append(relative("Munk moment of the Sensor Fish at u = 2, w = 0.5 m/s (N m)", (M_A[2, 2] - M_A[0, 0]) * u * w,
                         -out[4], 1e-12, "seed 001 eq. 3.31: (Z_w' - X_u') u w"))
    model = body_model(seed001_body(), Fluid())
    hoerner_lift_into(model.fluid_density, model.diameter, model.length, model.lift_slope, np.array([2.0, 0.3, 0.0]),
                      out)
    expected = -0.5 * 1000.0 * 0.02**2 * model.lift_slope * 2.0 * 0.3
    rows.append(relative("Hoerner lift Y_L, seed body at u = 2, v = 0.3 m/s (N)", expected, out[1], 1e-12,
                         "seed 001 eq. 3.42: -1/2 rho d^2 C_yd_beta |u| v"))
    rows.append(relative("Hoerner lift yaw moment, x_cp = -0.15 L (N m)", -0.15 * 0.1 * expected, out[5], 1e-12,
                         "seed 001 eq. 3.44 in the centre-of-buoyancy frame"))
    mass = 0.0314
    hydrostatic_into(mass, mass, np.array([0.02, 0.0, 0.0]), np.array([0.0, 0.0, 9.81]), out)
    rows.append(relative("hydrostatic pitch moment, x_g = 2 cm, level (N m)", -0.02 * mass * 9.81, out[4], 1e-12,
                         "seed 001 eq. 3.19: M = z_g W Q13 - x_g W Q33"))
    rng = np.random.default_rng(4)
    worst = 0.0
    for _ in range(20):
        r_g = rng.normal(scale=0.01, size=3)
        body = Body("cylinder", 0.1, 0.02, 0.03, center_of_mass=tuple(r_g))
        M = rigid_body_mass_matrix(body.mass, body.center_of_mass, body.inertia_origin)
        force = rng.normal(size=3)
        acceleration = np.linalg.solve(M, np.concatenate([force, np.cross(r_g, force)]))
        worst = max(worst, float(np.max(np.abs(acceleration[3:]))))
    rows.append(difference("force through the centre of mass: largest angular acceleration (rad/s^2, 20 bodies)",
                           worst, 1e-10, "Newton-Euler (seed 001 eqs. 2.19-2.20)"))
    return rows


# --------------------------------------------------------------------------- seed 001 runs


def low_reynolds() -> list[Check]:
    from sensorfish.dynamics.simulate import RunSettings, initial_state, simulate
    from sensorfish.fields import analytic
    from sensorfish.physics.body import Body, Fluid
    from sensorfish.physics.low_re import brenner_translation_dyadic
    from sensorfish.physics.rotation import quaternion_from_euler, rotation_matrix

    still = analytic.uniform([0.0, 0.0, 0.0])
    rows = []
    fluid = Fluid(density=1000.0, viscosity=1.12e-3, gravity=(0.0, 0.0, 9.8))
    state0 = initial_state([0, 0, 0], [0, 0, 0, 1], [0, 0, 0], [0, 0, 0])
    settings = RunSettings(duration=0.05, output_rate=1000)
    creeping = simulate(Body.from_density("sphere", 1e-4, 1e-4, 1600.0, hydrodynamics="low_re"), fluid, still,
                        state0, settings)
    settling = creeping.velocity_body[-1, 2]
    rows.append(relative("Stokes settling, 0.1 mm sphere, low-Re model (m/s)", 2.917e-3, settling, 5e-3,
                         "seed 001 section 4.3.1 / eq. 4.13"))
    stokes = (1600.0 - 1000.0) * 9.8 * 1e-4**2 / (18 * 1.12e-3)
    rows.append(relative("same, against Stokes' law (rho_p - rho) g d^2 / (18 mu)", stokes, settling, 1e-6,
                         "Stokes (1851)"))
    finite = simulate(Body.from_density("sphere", 1e-4, 1e-4, 1600.0), fluid, still, state0, settings)
    u_finite = finite.velocity_body[-1, 2]
    reynolds = u_finite * 1e-4 / (1.12e-3 / 1000.0)
    rows.append(relative(f"same sphere, high-Re model (Clift-Gauvin) at Re = {reynolds:.2f}",
                         stokes / (1 + 3 / 16 * reynolds), u_finite, 0.02, "Oseen: C_D = 24/Re (1 + 3 Re/16)"))

    length, diameter = 5e-4, 1e-4
    spheroid = Body.from_density("spheroid", length, diameter, 1200.0, hydrodynamics="low_re")
    fluid = Fluid(density=1000.0, viscosity=1e-3)
    k_axial, k_transverse = brenner_translation_dyadic(5.0)
    weight = (spheroid.mass - 1000.0 * spheroid.volume) * G0
    for label, euler, k in (("broadside", (0.0, 0.0, 0.0), k_transverse), ("end-on", (0.0, np.pi / 2, 0.0), k_axial)):
        run = simulate(spheroid, fluid, still, initial_state([0, 0, 0], quaternion_from_euler(*euler), [0, 0, 0],
                                                             [0, 0, 0]), RunSettings(duration=0.02, output_rate=1000))
        measured = np.gradient(run.position[:, 2], run.time)[-1]
        rows.append(relative(f"5:1 spheroid settling {label} (m/s)", weight / (np.pi * 1e-3 * diameter / 2 * k),
                             measured, 1e-3, "Brenner (1964), seed 001 eqs. A.1-A.4"))
    pitch = np.radians(35.0)
    run = simulate(spheroid, fluid, still, initial_state([0, 0, 0], quaternion_from_euler(0.0, pitch, 0.0), [0, 0, 0],
                                                         [0, 0, 0]), RunSettings(duration=0.1, output_rate=1000))
    Q = rotation_matrix(run.quaternion[0])
    velocity_body = (Q @ np.array([0.0, 0.0, weight])) / (np.pi * 1e-3 * 0.5e-4 * np.array([k_axial, k_transverse,
                                                                                           k_transverse]))
    expected = Q.T @ velocity_body
    measured = (run.position[-1] - run.position[-11]) / (run.time[-1] - run.time[-11])
    rows.append(difference("5:1 spheroid settling at 35 deg: |v - K^-1 F / (pi mu a)| / |v|",
                           float(np.linalg.norm(measured - expected) / np.linalg.norm(expected)), 1e-3,
                           "Happel & Brenner (1965): no turning, sideways drift"))
    rows.append(difference("same: change of the quaternion over 0.1 s", float(np.max(np.abs(run.quaternion[-1]
                                                                                        - run.quaternion[0]))),
                           1e-9, "Stokes flow: torque-free settling keeps the orientation"))

    beta, rate = 4.0, 10.0
    jeffery_body = Body.from_density("spheroid", 4e-4, 1e-4, 1000.0, hydrodynamics="low_re")
    run = simulate(jeffery_body, Fluid(viscosity=0.05, gravity=(0, 0, 0)), analytic.simple_shear(rate),
                   initial_state([0, 0, 0], [0, 0, 0, 1], [0, 0, 0], [0, 0, -rate / (beta**2 + 1)]),
                   RunSettings(duration=7.0, output_rate=2000, rtol=1e-10, atol=1e-12))
    axis = np.array([rotation_matrix(e).T[:, 0] for e in run.quaternion])
    angle = np.unwrap(np.arctan2(axis[:, 1], axis[:, 0]))
    period = 2 * np.pi * (beta + 1 / beta) / rate
    turned = np.interp(period, run.time, angle) - angle[0]
    rows.append(relative("Jeffery orbit, 4:1 spheroid, shear 10/s: axis turn after one period T (rad)", -2 * np.pi,
                         turned, 2e-3, "Jeffery (1922): T = 2 pi (beta + 1/beta) / G"))
    window = run.time < period
    psi = -rate * run.time[window] / (beta + 1 / beta)
    exact = np.unwrap(np.arctan2(np.sin(psi), beta * np.cos(psi)))
    rows.append(difference("same: largest |phi(t) - Jeffery's phi(t)| over one period (rad)",
                           float(np.max(np.abs(angle[window] - exact))), 2e-3,
                           "Jeffery (1922): tan phi = tan(-G t / (beta + 1/beta)) / beta"))
    return rows


SEED_QUATERNION = (0.2831, 0.2969, 0.07044, 0.9093)


def seed001_cases() -> list[Check]:
    from sensorfish.dynamics.simulate import RunSettings, initial_state, simulate
    from sensorfish.fields import analytic
    from sensorfish.physics.body import Body, Fluid, seed001_body
    from sensorfish.physics.rotation import quaternion_from_euler, rotation_matrix

    rows = []
    expected = quaternion_from_euler(*np.radians([40.0, 30.0, 20.0]))
    seed = np.asarray(SEED_QUATERNION) / np.linalg.norm(SEED_QUATERNION)
    rows.append(difference("eq. 4.17 quaternion vs roll 40, pitch 30, yaw 20 deg (largest component diff.)",
                           float(np.max(np.abs(seed - expected))), 5e-5, "seed 001 eq. 4.17 (printed to 4 digits)"))
    src = "seed 001 section 4.3.3, Table 4.1 (qualitative)"
    table = reference_csv("seed001_cases.csv")
    runs = {}
    for _, row in table.iterrows():
        r_g = (row["xg_cm"] / 100, row["yg_cm"] / 100, row["zg_cm"] / 100)
        if isinstance(row["vx_m_s"], str) and "y^2" in row["vx_m_s"]:
            field = analytic.parabolic(4.0, 2.0, base=(0.0, 0.0, float(row["vz_m_s"])))
        else:
            field = analytic.uniform([float(row["vx_m_s"]), float(row["vy_m_s"]), float(row["vz_m_s"])])
        start = [0.0, 1.0, 0.0] if int(row["case"]) >= 6 else [0.0, 0.0, 0.0]
        runs[int(row["case"])] = (row, simulate(seed001_body(r_g), Fluid(), field,
                                                initial_state(start, SEED_QUATERNION, [0, 0, 0], [0, 0, 0]),
                                                RunSettings(duration=10.0, output_rate=100)))
    rows.append(condition("cases 1-7 run 10 s", "status ok", ", ".join(t.status for _, t in runs.values()),
                          all(t.status == "ok" for _, t in runs.values()), "all ok", src))
    final = runs[1][1].states[-1]
    rows.append(condition("case 1 (still water): final speed (m/s)", "'slight motion' (< 0.05)",
                          fmt(float(np.linalg.norm(final[7:10]))), np.linalg.norm(final[7:10]) < 0.05, "< 0.05", src))
    for number in (2, 3, 4, 5):
        row, trajectory = runs[number]
        flow = np.array([float(row["vx_m_s"]), float(row["vy_m_s"]), float(row["vz_m_s"])])
        state = trajectory.states[-1]
        velocity = rotation_matrix(state[3:7]).T @ state[7:10]
        error = float(np.linalg.norm(velocity - flow) / np.linalg.norm(flow))
        rows.append(condition(f"case {number}: carried with the uniform flow, |v - V| / |V| at 10 s",
                              "carried with the flow", f"{error:.2e}", error < 0.02, "< 0.02", src))
    for number in (1, 2, 4, 6):
        rate = np.linalg.norm(runs[number][1].omega_body, axis=1)
        late = float(np.sqrt(np.mean(rate[-200:] ** 2)))
        ratio = late / rate.max()
        rows.append(condition(f"case {number} (x_g = 2 cm): rms rate over the last 2 s / peak rate",
                              "rotation damps out", f"{ratio:.2e}",
                              ratio < 0.05 and late < np.sqrt(np.mean(rate[200:400] ** 2)), "< 0.05 and decaying", src))
    for number in (1, 2, 4):
        axis = rotation_matrix(runs[number][1].quaternion[-1]).T[:, 0]
        rows.append(condition(f"case {number}: settles nose (centre of mass) down, axis z-component",
                              "hydrostatic equilibrium", fmt(float(axis[2])), axis[2] > np.cos(np.radians(15.0)),
                              "> cos 15 deg", "physics of seed 001 eq. 3.19"))
    for number in (3, 5):
        def turned(trajectory):
            a = rotation_matrix(trajectory.quaternion[-200]).T[:, 0]
            b = rotation_matrix(trajectory.quaternion[-1]).T[:, 0]
            return float(np.degrees(np.arccos(np.clip(a @ b, -1, 1))))
        t_centred, t_offset = turned(runs[number][1]), turned(runs[number - 1][1])
        rows.append(condition(f"case {number} (x_g = 0): axis turn over the last 2 s (deg)",
                              "keeps a slow rotation", f"{t_centred:.1f} (offset case {number - 1}: {t_offset:.2f})",
                              t_centred > 5.0 and t_centred > t_offset, "> 5 and > offset case", src))
    for number in (6, 7):
        position = runs[number][1].position
        rows.append(relative(f"case {number}: mean downstream speed x(10 s) / 10 s (m/s)", 3.0, position[-1, 0] / 10.0,
                             0.05, "local speed 4 - y^2 at y = 1 (Table 4.1)"))
        rows.append(relative(f"case {number}: z(10 s) (m)", 5.0, position[-1, 2], 0.1, "V_z = 0.5 m/s (Table 4.1)"))
    drift6 = abs(runs[6][1].position[-1, 1] - 1.0)
    drift7 = abs(runs[7][1].position[-1, 1] - 1.0)
    rows.append(condition("cases 6, 7: drift across the shear |y(10 s) - 1| (m)", "drift; larger without x_g",
                          f"{drift6:.3g} (case 6), {drift7:.3g} (case 7)", 1e-3 < drift6 < drift7, "1e-3 < case 6 < case 7",
                          src))

    # seed 001 section 4.3.2, reduced: the 10 m field run for 30 s as in the tests
    def ellipsoid_run(width, duration):
        body = Body.from_density("spheroid", 0.05, 0.01, 1200.0, hydrodynamics="low_re")
        field = analytic.parabolic(-1.0, width / 2, centre=width / 2, flow_axis=1, shear_axis=0, base=(0.0, 0.0, -1.0))
        start = 0.25 if width == 1.0 else 4.0
        return simulate(body, Fluid(gravity=(0.0, G0, 0.0)), field,
                        initial_state([start, 0, 0], quaternion_from_euler(0, 0, np.radians(-45)), [0, 0, 0], [0, 0, 0]),
                        RunSettings(duration=duration, output_rate=20))

    crossings = {}
    for width, duration in ((1.0, 15.0), (10.0, 30.0)):
        run = ellipsoid_run(width, duration)
        crossings[width] = np.count_nonzero(np.diff(np.sign(run.position[:, 0] - width / 2))) / run.time[-1]
        axes = np.array([rotation_matrix(e).T[:, 0] for e in run.quaternion])
        rows.append(condition(f"5:1 ellipsoid, parabolic field {width:g} m wide: centre-line crossings; out-of-plane axis",
                              ">= 3 crossings, stays in the x-y plane",
                              f"{round(crossings[width] * run.time[-1])} crossings; |axis_z| <= "
                              f"{np.max(np.abs(axes[:, 2])):.1e}",
                              crossings[width] * run.time[-1] >= 3 and np.max(np.abs(axes[:, 2])) < 1e-6,
                              ">= 3; < 1e-6", "seed 001 section 4.3.2 (qualitative)"))
    rows.append(condition("5:1 ellipsoid: crossing rate, 10 m / 1 m field", "'reduced substantially'",
                          f"{crossings[10.0] / crossings[1.0]:.3f}", crossings[10.0] < 0.5 * crossings[1.0], "< 0.5",
                          "seed 001 section 4.3.2"))
    return rows


# --------------------------------------------------------------------------- invariants


def _inviscid(model):
    return model._replace(frontal_area=0.0, strip_weight=np.zeros_like(model.strip_weight), lift_slope=0.0,
                          viscosity=0.0)


def conservation() -> list[Check]:
    from sensorfish.dynamics.integrators import integrate_dopri5, integrate_rk4
    from sensorfish.dynamics.reference import reference_rhs
    from sensorfish.dynamics.rhs import rigid_body_rhs
    from sensorfish.dynamics.simulate import RunSettings, initial_state, simulate
    from sensorfish.fields import analytic
    from sensorfish.physics.body import Body, Fluid, body_model, seed001_body, sensor_fish
    from sensorfish.physics.rotation import quaternion_from_euler, random_quaternions, rotation_matrix

    still = analytic.uniform([0.0, 0.0, 0.0])
    rows = []
    body = Body("cylinder", 0.1, 0.02, 0.04, center_of_mass=(0.01, 0.002, -0.003))
    model = _inviscid(body_model(body, Fluid(gravity=(0.0, 0.0, 0.0))))
    M = body.rigid_body_mass_matrix() + model.added_mass
    state0 = initial_state([0, 0, 0], quaternion_from_euler(0.3, 0.5, -0.2), [1.0, 0.4, -0.7], [3.0, -2.0, 5.0])
    times = np.linspace(0.0, 2.0, 201)
    states = np.empty((201, 13))
    integrate_dopri5(model, still, state0, times, 1e-12, 1e-14, 1e-4, np.inf, 10**7, states)
    energy = 0.5 * np.einsum("ni,ij,nj->n", states[:, 7:], M, states[:, 7:])
    rows.append(difference("ideal fluid: kinetic energy 1/2 nu^T (M_RB + M_A) nu, largest relative change over 2 s",
                           float(np.max(np.abs(energy / energy[0] - 1.0))), 1e-9,
                           "Kirchhoff's equations conserve T (Lamb 1932 ch. VI)"))
    body = seed001_body()
    model = body_model(body, Fluid(gravity=(0, 0, 0)))
    M = body.rigid_body_mass_matrix() + model.added_mass
    state0 = initial_state([0, 0, 0], quaternion_from_euler(0.3, 0.2, 0.1), [1.0, 0.5, -0.3], [10.0, 5.0, -3.0])
    times = np.linspace(0, 1.0, 101)
    states = np.empty((101, 13))
    integrate_dopri5(model, still, state0, times, 1e-10, 1e-12, 1e-4, np.inf, 10**7, states)
    energy = 0.5 * np.einsum("ni,ij,nj->n", states[:, 7:], M, states[:, 7:])
    rise = float(np.max(np.diff(energy)) / energy[0])
    rows.append(condition("with drag, still water: largest energy increase per output / E0; E(1 s) / E0",
                          "never increases", f"{rise:.1e}; {energy[-1] / energy[0]:.3f}",
                          rise <= 1e-12 and energy[-1] < 0.5 * energy[0], "<= 1e-12; < 0.5", "dissipation"))
    state0 = initial_state([0, 0, 0], quaternion_from_euler(0.1, 1.5, 2.0), [0, 0, 0], [40.0, -30.0, 25.0])
    states = np.empty((2001, 13))
    integrate_rk4(body_model(sensor_fish(), Fluid()), analytic.simple_shear(50.0), state0, 0.0, 1e-4, 20000, 10, states)
    rows.append(difference("quaternion norm |e| - 1 over 20000 RK4 steps, tumbling in shear",
                           float(np.max(np.abs(np.linalg.norm(states[:, 3:7], axis=1) - 1.0))), 1e-12,
                           "constraint seed 001 eq. 2.7"))
    state0 = initial_state([1.0, 0, 0], [0, 0, 0, 1], [0, 1.0, 0], [0, 0, 1.0])
    run = simulate(seed001_body(), Fluid(gravity=(0, 0, 0)), analytic.solid_rotation([0, 0, 1.0]), state0,
                   RunSettings(duration=2 * np.pi, output_rate=10))
    rows.append(difference("neutral body in solid-body rotation: largest radius error over one turn (m)",
                           float(np.max(np.abs(np.linalg.norm(run.position[:, :2], axis=1) - 1.0))), 1e-6,
                           "exact: it stays on its circle (needs the Froude-Krylov force)"))
    flow = np.array([2.0, 0.5, 0.0])
    run = simulate(seed001_body(), Fluid(), analytic.uniform(flow),
                   initial_state([0, 0, 0], quaternion_from_euler(0.4, 0.3, 0.2), [0, 0, 0], [0, 0, 0]),
                   RunSettings(duration=5.0, output_rate=20))
    velocity = rotation_matrix(run.states[-1, 3:7]).T @ run.states[-1, 7:10]
    rows.append(difference("neutral body released at rest in uniform flow: |v(5 s) - V| / |V|",
                           float(np.linalg.norm(velocity - flow) / np.linalg.norm(flow)), 0.01,
                           "it is carried up to the flow speed"))

    fields = [analytic.uniform([2.0, -0.5, 0.3]), analytic.parabolic(4.0, 2.0, base=(0.0, 0.0, 0.5)),
              analytic.simple_shear(12.0), analytic.solid_rotation([0.3, -1.0, 2.0], centre=(0.1, 0.2, -0.3))]
    bodies = [sensor_fish(), seed001_body((0.02, 0.0, 0.0)), Body.from_density("spheroid", 0.05, 0.01, 1200.0),
              Body.from_density("spheroid", 0.05, 0.01, 1200.0, hydrodynamics="low_re", center_of_mass=(0, 0, 0.001)),
              Body.from_density("sphere", 1e-3, 1e-3, 1600.0)]
    rng = np.random.default_rng(7)
    worst = 0.0
    derivative, flow_scratch = np.empty(13), np.empty(30)
    count = 0
    for body in bodies:
        model = body_model(body, Fluid())
        speed = 2.0 * min(1.0, body.length / 0.05)
        for field in fields:
            for quaternion in random_quaternions(rng, 4):
                state = np.concatenate([rng.normal(size=3), quaternion, rng.normal(scale=speed, size=3),
                                        rng.normal(scale=5.0, size=3)])
                rigid_body_rhs(0.3, state, model, field, derivative, flow_scratch)
                expected = reference_rhs(0.3, state, model, field)
                for block in (slice(0, 3), slice(3, 7), slice(7, 10), slice(10, 13)):
                    scale = np.max(np.abs(expected[block]))
                    worst = max(worst, float(np.max(np.abs(derivative[block] - expected[block])) / scale))
                count += 1
    rows.append(difference(f"Numba right-hand side vs NumPy matrix-form reference ({count} states, 5 bodies x 4 fields;"
                           " largest error / block size)", worst, 1e-10,
                           "dynamics.reference (Fossen-form C(nu) matrices, independent assembly)"))
    return rows


def integrators() -> list[Check]:
    from sensorfish.dynamics.integrators import integrate_dopri5, integrate_rk4
    from sensorfish.dynamics.simulate import RunSettings, initial_state, simulate
    from sensorfish.fields import analytic
    from sensorfish.physics.body import Body, Fluid, body_model, seed001_body
    from sensorfish.physics.rotation import quaternion_from_euler

    body = Body("cylinder", 0.1, 0.02, 0.04, center_of_mass=(0.01, 0.002, -0.003))
    model = _inviscid(body_model(body, Fluid()))
    field = analytic.solid_rotation([0.0, 0.0, 1.5])
    state0 = initial_state([0.3, 0.1, 0.0], quaternion_from_euler(0.3, 0.5, -0.2), [0.5, 0.2, -0.3], [4.0, -3.0, 6.0])
    exact = np.empty((2, 13))
    integrate_dopri5(model, field, state0, np.array([0.0, 1.0]), 1e-13, 1e-15, 1e-5, np.inf, 10**7, exact)
    exact = exact[-1]
    rows = []
    errors = []
    for n in (200, 400, 800, 1600):
        states = np.empty((2, 13))
        integrate_rk4(model, field, state0, 0.0, 1.0 / n, n, n, states)
        errors.append(np.max(np.abs(states[-1] - exact)))
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    rows.append(condition("RK4 observed order, 200..1600 steps (tumbling body, solid-rotation flow)", "4",
                          fmt(np.round(orders, 2)), np.all(np.abs(orders - 4.0) < 0.3), "+- 0.3",
                          "classical RK4 is 4th order"))
    errors = []
    for n in (50, 100, 200, 400):
        states = np.empty((2, 13))
        integrate_dopri5(model, field, state0, np.array([0.0, 1.0]), 1e6, 1e6, 1.0 / n, 1.0 / n, 10**6, states)
        errors.append(np.max(np.abs(states[-1] - exact)))
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    rows.append(condition("Dormand-Prince 5(4) observed order at fixed steps, 50..400 steps", ">= 5",
                          fmt(np.round(orders, 2)), np.all(orders > 4.7) and np.all(orders < 6.5), "4.7 to 6.5",
                          "Dormand & Prince (1980); pre-asymptotic here"))
    errors = []
    for tolerance in (1e-6, 1e-8, 1e-10):
        states = np.empty((2, 13))
        integrate_dopri5(model, field, state0, np.array([0.0, 1.0]), tolerance, tolerance, 1e-4, np.inf, 10**7, states)
        errors.append(float(np.max(np.abs(states[-1] - exact))))
    rows.append(condition("adaptive Dormand-Prince: global error at rtol = atol = 1e-6, 1e-8, 1e-10",
                          "error falls with the tolerance", fmt(errors),
                          errors[0] > 10 * errors[1] > 100 * errors[2] and errors[2] < 1e-6,
                          ">= 10x per 100x; last < 1e-6", "error control"))
    body = seed001_body((0.02, 0.0, 0.0))
    field = analytic.parabolic(4.0, 2.0, base=(0.0, 0.0, 0.5))
    state0 = initial_state([0.0, 1.0, 0.0], SEED_QUATERNION, [0, 0, 0], [0, 0, 0])
    runs = [simulate(body, Fluid(), field, state0, RunSettings(duration=2.0, rtol=1e-10, atol=1e-12, output_rate=2000,
                                                               engine=engine)) for engine in ("numba", "reference")]
    rows.append(difference("dense output (Shampine 4th order) vs SciPy solve_ivp reference engine, case 6, 2 s",
                           float(np.max(np.abs(runs[0].states - runs[1].states))), 1e-6,
                           "dynamics.reference + scipy.integrate.solve_ivp"))
    return rows


# --------------------------------------------------------------------------- fields


def fields_checks() -> list[Check]:
    from sensorfish.fields import analytic
    from sensorfish.fields.base import FLOW_GRADIENT, FLOW_VELOCITY, FLOW_VORTICITY_GRAD
    from sensorfish.fields.grid import from_function
    from sensorfish.fields.sampling import sample_flow_points

    rng = np.random.default_rng(20240611)
    x_axis = np.array([-1.0, -0.7, -0.1, 0.4, 0.45, 1.2, 2.0])
    y_axis = np.array([0.0, 0.2, 0.9, 1.0, 1.6])
    z_axis = np.array([-2.0, -1.0, -0.2, 0.3, 1.1, 1.5])
    A = np.array([[0.3, -1.2, 2.0], [0.7, 0.1, -0.4], [-1.5, 0.8, 0.25]])
    B = np.array([1.0, -2.0, 0.5])

    def linear(X, Y, Z, t):
        V = np.stack([X, Y, Z], axis=-1) @ A.T + B
        return V[..., 0], V[..., 1], V[..., 2]

    def points(field, n):
        lo, hi = field.bounds[:, 0], field.bounds[:, 1]
        return lo + (hi - lo) * rng.random((n, 3))

    rows = []
    field = from_function(x_axis, y_axis, z_axis, linear)
    pts = points(field, 1000)
    out, status = sample_flow_points(field.to_flow_field(), pts)
    value_error = float(np.max(np.abs(out[:, FLOW_VELOCITY:FLOW_VELOCITY + 3] - (pts @ A.T + B))))
    gradient_error = float(np.max(np.abs(out[:, FLOW_GRADIENT:FLOW_GRADIENT + 9] - A.ravel())))
    src = "exact: trilinear interpolation reproduces linear fields"
    rows.append(difference("linear field on a non-uniform grid: velocity error (m/s, 1000 points)", value_error, 1e-12,
                           src))
    rows.append(difference("same: gradient error (1/s)", gradient_error, 1e-11, src))
    ref = analytic.parabolic(peak=4.0, half_width=2.0, base=(0.0, 0.0, 0.5))
    field = from_function(x_axis, np.array([-2.0, -1.3, -0.2, 0.5, 0.6, 1.4, 2.0]), z_axis,
                          lambda X, Y, Z, t: (4.0 - Y**2, 0 * X, 0.5 + 0 * X))
    pts = points(field, 500)
    out, _ = sample_flow_points(field.to_flow_field(), pts)
    expected, _ = sample_flow_points(ref, pts)
    sl = slice(FLOW_VORTICITY_GRAD, FLOW_VORTICITY_GRAD + 9)
    rows.append(difference("parabolic (quadratic) field, non-uniform grid: vorticity-gradient error (1/(m s))",
                           float(np.max(np.abs(out[:, sl] - expected[:, sl]))), 1e-10,
                           "exact: nodal 3-point differences are exact for quadratics; analytic field eq. 4.14"))

    def smooth(X, Y, Z, t):
        return np.sin(X) * np.cos(Y), np.cos(X + Z), np.sin(Y * Z) + X * Y

    pts = rng.uniform(0.05, 1.95, (400, 3))
    X, Y, Z = pts.T
    u_exact = np.stack(smooth(X, Y, Z, 0), axis=-1)
    grad_exact = np.stack([np.cos(X) * np.cos(Y), -np.sin(X) * np.sin(Y), 0 * X, -np.sin(X + Z), 0 * X,
                           -np.sin(X + Z), Y + 0 * X, Z * np.cos(Y * Z) + X, Y * np.cos(Y * Z)], axis=-1)
    value_errors, gradient_errors = [], []
    for n in (9, 17, 33, 65):
        axis = np.linspace(0.0, 2.0, n)
        field = from_function(2.0 * (axis / 2.0) ** 1.3, axis, axis, smooth)
        out, _ = sample_flow_points(field.to_flow_field(), pts)
        value_errors.append(np.max(np.abs(out[:, :3] - u_exact)))
        gradient_errors.append(np.max(np.abs(out[:, 3:12] - grad_exact)))
    value_orders = np.log2(np.array(value_errors[:-1]) / np.array(value_errors[1:]))
    gradient_orders = np.log2(np.array(gradient_errors[:-1]) / np.array(gradient_errors[1:]))
    rows.append(condition("smooth field, grids 9..65 per axis: observed order of values", "2",
                          fmt(np.round(value_orders, 2)), 1.8 < value_orders[-1] < 2.3, "last in 1.8..2.3",
                          "trilinear interpolation is 2nd order"))
    rows.append(condition("same: observed order of gradients", "2", fmt(np.round(gradient_orders, 2)),
                          1.8 < gradient_orders[-1] < 2.3, "last in 1.8..2.3",
                          "trilinear interpolant of second-order nodal gradients"))
    from sensorfish.fields import synthetic

    spec = synthetic.KaplanSpec()
    kaplan = synthetic.kaplan().to_flow_field()
    s_axis = np.linspace(-3.95, 3.95, 161)
    SX, SY = np.meshgrid(s_axis, s_axis, indexing="ij")
    for z in (-5.0, 5.0):
        disc = np.column_stack([SX.ravel(), SY.ravel(), np.full(SX.size, z)])
        out, status = sample_flow_points(kaplan, disc, 0.2)
        uz = np.where(status == 0, out[:, 2], 0.0).reshape(SX.shape)
        flux = float(np.trapezoid(np.trapezoid(uz, s_axis, axis=1), s_axis))
        rows.append(relative(f"synthetic Kaplan field: discharge through the section z = {z:g} m (m^3/s)", spec.discharge,
                             flux, 0.04, "KaplanSpec design discharge (mass conservation)"))
    ring = np.linspace(0, 2 * np.pi, 73)[:-1]

    def swirl(z, r=2.2):
        pts_ring = np.column_stack([r * np.cos(ring), r * np.sin(ring), np.full(ring.size, z)])
        out, _ = sample_flow_points(kaplan, pts_ring, 0.37)
        return r * float(np.mean(-out[:, 0] * np.sin(ring) + out[:, 1] * np.cos(ring)))

    head = spec.omega * (swirl(-1.9) - swirl(1.9)) / G0
    rows.append(relative("synthetic Kaplan field: Euler turbine head omega (r u_theta in - out) / g (m)",
                         spec.head * spec.efficiency, head, 0.05,
                         "Euler's turbine equation (angular momentum), design head x efficiency"))
    omega, centre = np.array([0.2, -0.5, 1.3]), np.array([0.1, 0.2, -0.3])
    field = from_function(x_axis, y_axis, z_axis, lambda X, Y, Z, t: tuple(
        np.cross(omega, np.stack([X, Y, Z], -1) - centre).transpose(3, 0, 1, 2)))
    pts = points(field, 200)
    out, _ = sample_flow_points(field.to_flow_field(), pts)
    expected, _ = sample_flow_points(analytic.solid_rotation(omega, centre), pts)
    rows.append(difference("gridded solid-body rotation vs analytic: velocity, gradient, dV/dt, vorticity gradient",
                           float(np.max(np.abs(out[:, :27] - expected[:, :27]))), 1e-12,
                           "exact (linear field, omega = 1/2 curl V, seed 001 eq. 3.3)"))
    return rows


# --------------------------------------------------------------------------- tracking


def tracking_checks() -> list[Check]:
    from sensorfish.events.blade_strike import von_raben_probability
    from sensorfish.fields.synthetic import RotorSpec, rotor
    from sensorfish.physics.body import Fluid, body_model, sensor_fish
    from sensorfish.scenario import parse_scenario
    from sensorfish.tracking import kernel as K
    from sensorfish.tracking.contact import contact_impulse
    from sensorfish.tracking.tracker import prepare, run_chunk

    rows = []
    spec = RotorSpec(n_blades=3, rev_per_s=4.0, axial_velocity=4.0, duct_radius=0.22, hub_radius=0.05,
                     blade_thickness=0.004, blade_axial_chord=0.004, length=0.25, shape=(177, 177, 101))
    length, diameter, radius, z_release, releases = 0.1, 0.004, 0.2, -0.065, 400
    raw = {"body": {"shape": "cylinder", "length": length, "diameter": diameter, "density": 1000.0},
           "fluid": {"gravity": 0.0},
           "field": {"kind": "uniform", "velocity": [0.0, 0.0, 0.0]},
           "run": {"duration": 0.1, "method": "rk4", "dt": 2e-4},
           "release": {"region": "annulus", "position": [0.0, 0.0, z_release], "normal": [0, 0, 1],
                       "radius": radius, "inner_radius": radius, "orientation": "flow", "velocity": "flow"},
           "track": {"output_rate": 0,
                     "outlets": [{"name": "downstream", "point": [0, 0, -z_release], "normal": [0, 0, 1]}]}}
    scenario = dataclasses.replace(parse_scenario(raw), field=rotor(spec))
    result = run_chunk(prepare(scenario, seed=11), np.arange(releases))
    blade_tag = 2
    struck = [any(int(e[K.E_TAG]) == blade_tag and int(e[K.E_KIND]) in (K.EVENT_STRIKE, K.EVENT_SCRAPE, K.EVENT_TOUCH)
                  for e in events) for events in result.events]
    fraction = float(np.mean(struck))
    p_vr = von_raben_probability(spec.n_blades, 60.0 * spec.rev_per_s, length, spec.axial_velocity)
    sigma = math.sqrt(p_vr * (1 - p_vr) / releases)
    rows.append(absolute(f"6-DOF tracker through a 3-blade rotor: struck fraction of {releases} releases",
                         p_vr, fraction, 3 * sigma, "von Raben (1957): N n L / V_a (tolerance 3 binomial sigma)"))
    # eddy interaction: piecewise-constant eddy velocities give a lateral variance (2k/3) T_e t
    from sensorfish.fields.grid import from_function

    k, eps, duration = 0.06, 0.5, 6.0
    x = np.linspace(-5, 25, 7)
    y = z = np.linspace(-5, 5, 5)
    field = from_function(x, y, z, lambda X, Y, Z, t: (1.0 + 0 * X, 0 * X, 0 * X))
    field = dataclasses.replace(field, tke=np.full((1, *field.shape), k), dissipation=np.full((1, *field.shape), eps))
    raw_turbulent = {"body": {"preset": "sensor_fish"}, "run": {"duration": duration, "method": "rk4", "dt": 0.01},
                     "field": {"kind": "uniform", "velocity": [0.0, 0.0, 0.0]},
                     "track": {"mode": "passive", "output_rate": 0}, "turbulence": {"enabled": True}}
    summary = run_chunk(prepare(dataclasses.replace(parse_scenario(raw_turbulent), field=field), seed=3),
                        np.arange(600)).summary
    final = summary[:, K.S_FINAL:K.S_FINAL + 3]  # final position
    expected = 2.0 * k / 3.0 * (2.0 * 0.15 * k / eps) * duration
    for axis, label in ((1, "y"), (2, "z")):
        rows.append(relative(f"eddy interaction, 600 passive tracers, k = 0.06, eps = 0.5, 6 s: variance of {label} (m^2)",
                             expected, float(final[:, axis].var()), 0.2,
                             "random walk: (2k/3) T_e t, T_e = 2 x 0.15 k / eps (Gosman & Ioannides 1983)"))
    # contact impulse on the Sensor Fish with added mass
    H = body_model(sensor_fish(), Fluid()).inverse_mass
    nose = np.array([0.045, 0.0, 0.0])
    worst = 0.0
    for e in (0.0, 0.3, 1.0):
        nu = np.array([2.0, 0, 0, 0, 0, 0])
        dnu, J = np.empty(6), np.empty(3)
        contact_impulse(H, nose, np.array([-1.0, 0.0, 0.0]), nu[:3].copy(), e, 0.4, dnu, J)
        after = nu + dnu
        worst = max(worst, abs(after[0] + e * 2.0), float(np.max(np.abs(after[1:]))))
    rows.append(difference("head-on wall impact at 2 m/s, e = 0, 0.3, 1: error of u' = -e u and of the other components",
                           worst, 1e-12, "Newton's restitution law"))
    H = body_model(sensor_fish().replace(center_of_mass=(0.004, 0.0, 0.001)), Fluid()).inverse_mass
    rng = np.random.default_rng(20261212)
    gain, restitution_error, cone = -np.inf, 0.0, -np.inf
    n_impacts = 3000
    for _ in range(n_impacts):
        nu = rng.normal(size=6) * np.array([2, 2, 2, 30, 30, 30])
        p = rng.normal(size=3) * np.array([0.045, 0.012, 0.012])
        n = rng.normal(size=3)
        n /= np.linalg.norm(n)
        vc = nu[:3] + np.cross(nu[3:], p)
        if vc @ n >= 0:
            n = -n
        e, mu = rng.uniform(0, 1), rng.uniform(0, 1.5)
        dnu, J = np.empty(6), np.empty(3)
        contact_impulse(H, p, n, vc, e, mu, dnu, J)
        after = nu + dnu
        E0, E1 = 0.5 * nu @ np.linalg.solve(H, nu), 0.5 * after @ np.linalg.solve(H, after)
        gain = max(gain, (E1 - E0) / E0)
        vn_after = (after[:3] + np.cross(after[3:], p)) @ n
        restitution_error = max(restitution_error, abs(vn_after + e * (vc @ n)) / abs(vc @ n))
        jn = J @ n
        cone = max(cone, np.linalg.norm(J - jn * n) - mu * jn)
    rows.append(condition(f"{n_impacts} random eccentric impacts (e, mu random): largest relative energy gain",
                          "<= 0 (never creates energy)", f"{gain:.1e}", gain <= 1e-12, "<= 1e-12",
                          "Stronge (2000) energy check, tracking.contact"))
    rows.append(difference("same: largest relative error of v_n' = -e v_n", restitution_error, 1e-9,
                           "Newton's restitution law"))
    rows.append(condition("same: largest |J_t| - mu J_n (N s)", "<= 0 (inside the Coulomb cone)", f"{cone:.1e}",
                          cone <= 1e-12, "<= 1e-12", "Coulomb friction"))
    return rows


# --------------------------------------------------------------------------- sensors


def sensor_checks() -> list[Check]:
    from sensorfish.sensors.allan import allan_deviation
    from sensorfish.sensors.instrument import Kinematics, load_profile, simulate_recording, specific_force_at, white_noise_sd

    fs = 2048.0
    rows = []
    rng = np.random.default_rng(5)
    rate, sd = 100.0, 0.3
    taus = np.array([0.1, 1.0, 10.0])
    _, adev = allan_deviation(rng.standard_normal(400_000) * sd, rate, taus)
    expected = sd * np.sqrt(1.0 / rate / taus)
    error = float(np.max(np.abs(adev / expected - 1)))
    rows.append(condition("Allan deviation of white noise at tau = 0.1, 1, 10 s", fmt(expected),
                          f"{fmt(adev)} (rel. err. {error:.1e})", error < 0.05, "rel. 0.05",
                          "IEEE Std 952: sigma = N / sqrt(2 tau)"))
    walk = np.cumsum(rng.standard_normal(400_000) * 0.02 * math.sqrt(1.0 / rate))
    _, adev = allan_deviation(walk, rate, [50.0])
    rows.append(relative("Allan deviation of a random walk K = 0.02 at tau = 50 s", 0.02 * math.sqrt(50.0 / 3.0), adev[0],
                         0.15, "IEEE Std 952: sigma = K sqrt(tau / 3)"))

    def still(duration):
        n = int(round(duration * fs)) + 1
        zeros = np.zeros((n, 3))
        position = zeros.copy()
        position[:, 2] = 2.0
        return Kinematics(np.arange(n) / fs, position, np.tile([0.0, 0.0, 0.0, 1.0], (n, 1)), zeros, zeros, zeros,
                          zeros)

    def white_only(spec, bandwidth=None):
        clean = spec.without_errors()
        return dataclasses.replace(clean, noise_density=spec.noise_density,
                                   bandwidth_hz=spec.bandwidth_hz if bandwidth is None else bandwidth)

    noisy = load_profile()
    base = noisy.noise_free()
    profile = dataclasses.replace(base, accelerometer=white_only(noisy.accelerometer, 0.0),
                                  gyroscope=white_only(noisy.gyroscope, 0.0))
    rec = simulate_recording(still(60.0), profile, seed=3)
    for label, samples, spec in (("accelerometer", rec.accel, noisy.accelerometer), ("gyroscope", rec.gyro,
                                                                                    noisy.gyroscope)):
        expected = np.asarray(white_noise_sd(spec.noise_density, fs))
        error = float(np.max(np.abs(samples.std(axis=0) / expected - 1)))
        rows.append(condition(f"{label} white noise, no filter: per-sample s.d. (3 axes, 60 s)",
                              f"N sqrt(fs/2) = {fmt(expected[0])}", f"{fmt(samples.std(axis=0))} (rel. err. {error:.1e})",
                              error < 0.01, "rel. 0.01", "one-sided density N, device.md profile"))
    profile = dataclasses.replace(base, accelerometer=white_only(noisy.accelerometer),
                                  gyroscope=white_only(noisy.gyroscope), pressure=white_only(noisy.pressure))
    rec = simulate_recording(still(300.0), profile, seed=4)
    for label, samples, densities in (("accelerometer", rec.accel.T, noisy.accelerometer.noise_density),
                                      ("gyroscope", rec.gyro.T, noisy.gyroscope.noise_density),
                                      ("pressure", [rec.pressure], noisy.pressure.noise_density)):
        measured = np.array([allan_deviation(s, fs, [1.0])[1][0] for s in samples])
        expected = np.asarray(densities) / math.sqrt(2.0)
        error = float(np.max(np.abs(measured / expected - 1)))
        rows.append(condition(f"{label}: Allan deviation at 1 s through the anti-alias filter (300 s still)",
                              f"N / sqrt(2) = {fmt(expected[0])}", f"{fmt(measured)} (rel. err. {error:.1e})",
                              error < 0.10, "rel. 0.10", "IEEE Std 952, profile noise density"))
    profile = load_profile()
    rec = simulate_recording(still(300.0), profile, seed=8)
    for label, samples, spec in (("accelerometer", rec.accel, profile.accelerometer), ("gyroscope", rec.gyro,
                                                                                      profile.gyroscope)):
        quantisation = spec.lsb / math.sqrt(12.0) / math.sqrt(fs / 2.0)
        expected = np.sqrt((np.asarray(spec.noise_density) ** 2 + quantisation**2) / 2.0 + spec.bias_random_walk**2 / 3.0)
        measured = np.array([allan_deviation(samples[:, axis], fs, [1.0])[1][0] for axis in range(3)])
        error = float(np.max(np.abs(measured / expected - 1)))
        rows.append(condition(f"{label}, full default profile: Allan deviation at 1 s", fmt(expected[0]),
                              f"{fmt(measured)} (rel. err. {error:.1e})", error < 0.10, "rel. 0.10",
                              "white + ADC step (q^2/12) + bias random walk budget"))

    def constant(n, omega=(0.0, 0.0, 0.0), omega_dot=(0.0, 0.0, 0.0), velocity=(0.0, 0.0, 0.0)):
        tile = lambda v: np.tile(np.asarray(v, float), (n, 1))  # noqa: E731
        return Kinematics(np.arange(n) / fs, np.zeros((n, 3)), tile((0.0, 0.0, 0.0, 1.0)), tile(velocity), tile(omega),
                          tile((0.0, 0.0, 0.0)), tile(omega_dot))

    omega, radius = 30.0, 0.04
    force = specific_force_at(constant(2, omega=(0.0, 0.0, omega)), (radius, 0.0, 0.0), (0.0, 0.0, G0))[0]
    rows.append(difference("specific force at a 4 cm lever arm, steady spin 30 rad/s: error vs (-w^2 r, 0, -g)",
                           float(np.max(np.abs(force - [-omega**2 * radius, 0.0, -G0]))), 1e-12,
                           "rigid-body kinematics (device.md)"))
    force = specific_force_at(constant(2, omega_dot=(0.0, 0.0, 500.0)), (0.02, 0.0, 0.0), (0.0, 0.0, 0.0))[0]
    rows.append(difference("same, spin-up 500 rad/s^2 at 2 cm: error vs w' x r", float(np.max(np.abs(force - [0, 10.0, 0]))),
                           1e-12, "rigid-body kinematics"))
    force = specific_force_at(constant(2, omega=(0.0, 0.0, 2.0), velocity=(3.0, 0.0, 0.0)), (0, 0, 0), (0, 0, 0))[0]
    rows.append(difference("turning at 3 m/s, 2 rad/s: error vs centripetal v^2 / R", float(np.max(np.abs(force - [0, 6.0, 0]))),
                           1e-12, "rigid-body kinematics"))
    rows.extend(_hold_checks())
    return rows


def _hold_checks() -> list[Check]:
    """The end of the pipe hold read from the recording against the truth's first motion."""
    from sensorfish.sensors.recording import read_recording
    from sensorfish.sensors.summary import hold_before_release

    rows = []
    for name in ("kaplan_clean", "strong_shear"):
        truth = pd.read_csv(REPO / "field_data" / name / "truth.csv", comment="#")
        moving = (truth[["u", "v", "w", "p", "q", "r"]].abs().to_numpy() > 0).any(axis=1)
        first_motion = float(truth["time_s"].to_numpy()[np.argmax(moving)])
        hold = hold_before_release(read_recording(REPO / "field_data" / name / "recording.h5"))
        rows.append(absolute(f"{name}: end of the hold before release from the IMU (recording info), s", first_motion,
                             hold.t_end if hold is not None else float("nan"), 0.016,
                             "the deployment's truth.csv: its first moving row"))
    return rows


# --------------------------------------------------------------------------- estimation


def estimation_checks() -> list[Check]:
    from filterpy.kalman import ExtendedKalmanFilter, KalmanFilter, rts_smoother

    from sensorfish.estimation.kalman import (error_state_rts, joseph_update, linear_error_state_filter,
                                              predict_covariance, rts_smooth)

    rng = np.random.default_rng(0)
    dt = 0.1
    F = np.array([[1.0, dt, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, dt], [0.0, 0.0, 0.0, 1.0]])
    block = 0.3 * np.array([[dt**3 / 3, dt**2 / 2], [dt**2 / 2, dt]])
    Q = np.zeros((4, 4))
    Q[:2, :2] = block
    Q[2:, 2:] = block
    H = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0]])
    R = np.diag([0.5**2, 0.8**2])
    x = np.array([0.0, 1.0, 2.0, -0.5])
    zs = []
    for _ in range(60):
        x = F @ x + rng.multivariate_normal(np.zeros(4), Q)
        zs.append(H @ x + rng.multivariate_normal(np.zeros(2), R))
    zs = np.array(zs)
    x0, P0 = np.array([0.5, 0.0, 1.0, 0.0]), np.diag([4.0, 1.0, 4.0, 1.0])
    kf = KalmanFilter(dim_x=4, dim_z=2)
    kf.x, kf.P = x0.copy(), P0.copy()
    kf.F, kf.Q, kf.H, kf.R = F, Q, H, R
    ref_x, ref_P = [x0.copy()], [P0.copy()]
    for z in zs:
        kf.predict()
        kf.update(z)
        ref_x.append(kf.x.copy())
        ref_P.append(kf.P.copy())
    ref_x, ref_P = np.array(ref_x), np.array(ref_P)
    x_post, P_post, x_prior, P_prior, corrections = linear_error_state_filter(x0, P0, F, Q, H, R, zs)
    src = "filterpy 1.4 (independent implementation)"
    rows = [difference("linear Kalman filter, 60 steps: largest |x - x_filterpy|, |P - P_filterpy|",
                       float(max(np.max(np.abs(x_post - ref_x)), np.max(np.abs(P_post - ref_P)))), 1e-9,
                       src + ": KalmanFilter")]
    Fs = np.repeat(F[None], len(ref_x), axis=0)
    Qs = np.repeat(Q[None], len(ref_x), axis=0)
    ref_xs, ref_Ps, _, _ = rts_smoother(ref_x, ref_P, Fs, Qs)
    xs, Ps, _ = rts_smooth(x_post, P_post, x_prior, P_prior, Fs[:-1])
    rows.append(difference("Rauch-Tung-Striebel smoother: largest state / covariance difference",
                           float(max(np.max(np.abs(xs - ref_xs)), np.max(np.abs(Ps - ref_Ps)))), 1e-9,
                           src + ": rts_smoother"))
    deltas, Ps_error = error_state_rts(P_post, P_prior, Fs[:-1], corrections)
    rows.append(difference("error-state RTS (the navigation filter's form) vs rts_smoother",
                           float(max(np.max(np.abs(x_post + deltas - ref_xs)), np.max(np.abs(Ps_error - ref_Ps)))), 1e-9,
                           src + ": rts_smoother"))
    rows.append(condition("smoothed variance <= filtered variance (every state, every step)", "yes",
                          fmt(bool(np.all(np.einsum("nii->ni", Ps) <= np.einsum("nii->ni", P_post) + 1e-12))),
                          np.all(np.einsum("nii->ni", Ps) <= np.einsum("nii->ni", P_post) + 1e-12), "all",
                          "RTS theory"))
    rng = np.random.default_rng(3)
    n = 6
    A = rng.standard_normal((n, n))
    P = A @ A.T + n * np.eye(n)
    F = np.eye(n) + 0.05 * rng.standard_normal((n, n))
    Q = 0.01 * np.eye(n)
    x = rng.standard_normal(n)
    beacon = np.array([3.0, -2.0, 1.0])

    def h(state):
        d = state[:3] - beacon
        return np.array([np.sqrt(d @ d), state[3] * state[4]])

    def jac(state):
        d = state[:3] - beacon
        J = np.zeros((2, n))
        J[0, :3] = d / np.sqrt(d @ d)
        J[1, 3], J[1, 4] = state[4], state[3]
        return J

    R = np.diag([0.2, 0.05])
    z = h(x) + np.array([0.3, -0.1])
    ekf = ExtendedKalmanFilter(dim_x=n, dim_z=2)
    ekf.x, ekf.P, ekf.F, ekf.Q, ekf.R = x.copy(), P.copy(), F, Q, R
    ekf.predict()
    ekf.update(z, jac, h)
    P_ours = predict_covariance(P, F, Q)
    x_ours = F @ x
    innovation = z - h(x_ours)
    _, nis, _ = joseph_update(x_ours, P_ours, innovation, jac(x_ours), R, 0.0)
    rows.append(difference("Joseph-form EKF update, nonlinear range measurement: largest state / covariance difference",
                           float(max(np.max(np.abs(x_ours - ekf.x)), np.max(np.abs(P_ours - ekf.P)))), 1e-9,
                           src + ": ExtendedKalmanFilter"))
    rows.append(difference("normalised innovation squared vs y^T S^-1 y from filterpy's S",
                           float(abs(nis - innovation @ np.linalg.solve(ekf.S, innovation))), 1e-9,
                           src + ": ExtendedKalmanFilter.S"))
    return rows


# --------------------------------------------------------------------------- events


FT = 0.3048
CFS = FT**3
# USFWS Turbine Blade Strike Analysis (TBSA) worked examples (US units, lambda = 0.2), three decimals
KAPLAN_EXAMPLES = [(1800, 47, 10, 100, 0.9, 5, 1.75, 0.132), (1800, 47, 10, 100, 0.9, 5, 1.13, 0.085),
                   (1800, 52, 11, 95, 0.9, 5, 1.94, 0.141), (1600, 47, 9.5, 95, 0.91, 5, 2.17, 0.160)]
PROPELLER_EXAMPLES = [(1850, 48, 10, 92, 0.8, 0.9, 5, 1.81, 0.133), (1725, 47, 10, 92, 0.9, 0.85, 5, 1.84, 0.138),
                      (1700, 47, 10, 92, 0.9, 0.85, 5, 1.06, 0.080)]
FRANCIS_EXAMPLES = [(2300, 50, 11.5, 11, 8, 100, 0.85, 0.9, 1.1, 1.7, 13, 1.25, 0.176),
                    (2300, 50, 12, 11, 8, 100, 0.85, 0.9, 1.1, 1.6, 12, 2.18, 0.285),
                    (2350, 50, 12, 11.2, 8.1, 100, 0.87, 0.88, 1.1, 2.1, 13, 1.80, 0.298),
                    (600, 50, 6, 5.7, 3.2, 180, 0.78, 0.86, 1.1, 1.4, 12, 2.00, 0.651)]


def events_checks() -> list[Check]:
    from scipy.stats import fisher_exact
    from statsmodels.stats.proportion import confint_proportions_2indep, proportion_confint

    from sensorfish.events.blade_strike import (discharge_coefficient, energy_coefficient, franke_francis_probability,
                                                franke_kaplan_probability, franke_propeller_probability,
                                                von_raben_probability)
    from sensorfish.events.statistics import (bootstrap_interval, clopper_pearson_interval, fisher_exact_p,
                                              newcombe_difference_interval, wilson_interval)

    rows = [relative("von Raben, 5 blades, 90 rpm, L = 0.15 m, V_a = 6 m/s", 5 * 1.5 * 0.15 / 6.0,
                     von_raben_probability(5, 90.0, 0.15, 6.0), 1e-12, "von Raben (1957): N n L / V_a"),
            relative("von Raben, fish at 60 deg to the axis (projected length)", 4 * 2.0 * 0.1 / 5.0,
                     von_raben_probability(4, 120.0, 0.2, 5.0, fish_angle_rad=math.pi / 3), 1e-12,
                     "von Raben: L cos(theta)")]
    rng = np.random.default_rng(0)
    blades, rpm, length, velocity, n = 4, 100.0, 0.12, 5.0, 200_000
    phase = rng.uniform(0.0, 2 * math.pi / blades, size=n)
    struck = float(np.mean(phase <= 2 * math.pi * rpm / 60.0 * length / velocity))
    p = von_raben_probability(blades, rpm, length, velocity)
    rows.append(absolute("Monte Carlo blade passage (random phase, 200 000 fish) vs von Raben", p, struck,
                         4 * math.sqrt(p * (1 - p) / n), "kinematics of a blade sweep (tolerance 4 sigma)"))
    rows.append(absolute("Franke Q_wd, 1800 cfs, D = 10 ft, 100 rpm", 0.17189, discharge_coefficient(1800 * CFS, 10 * FT,
                                                                                                     100), 1e-5,
                         "Franke et al. (1997), TBSA example"))
    rows.append(absolute("Franke E_wd, H = 47 ft, D = 10 ft, 100 rpm", 0.13788, energy_coefficient(47 * FT, 10 * FT, 100),
                         1e-4, "Franke et al. (1997), TBSA example"))
    for q, h, d, rpm, eta, nb, length, expected in KAPLAN_EXAMPLES:
        rows.append(absolute(f"Franke Kaplan, Q = {q} cfs, H = {h} ft, D = {d} ft, {rpm} rpm, L = {length} ft",
                             expected, franke_kaplan_probability(q * CFS, h * FT, d * FT, rpm, eta, nb, length * FT,
                                                                 mortality_factor=0.2), 6e-4,
                             "USFWS TBSA worked example (lambda = 0.2)"))
    for q, h, d, rpm, eta, opt, nb, length, expected in PROPELLER_EXAMPLES:
        rows.append(absolute(f"Franke propeller, Q = {q} cfs, H = {h} ft, D = {d} ft, L = {length} ft", expected,
                             franke_propeller_probability(q * CFS, h * FT, d * FT, rpm, eta, opt, nb, length * FT,
                                                          mortality_factor=0.2), 6e-4,
                             "USFWS TBSA worked example (lambda = 0.2)"))
    for q, h, d, d1, d2, rpm, eta, opt, xi, b, nb, length, expected in FRANCIS_EXAMPLES:
        rows.append(absolute(f"Franke Francis, Q = {q} cfs, H = {h} ft, D = {d} ft, {rpm} rpm, L = {length} ft",
                             expected, franke_francis_probability(q * CFS, h * FT, d * FT, d1 * FT, d2 * FT, b * FT, rpm,
                                                                  eta, opt, nb, length * FT, no_swirl_flow_ratio=xi,
                                                                  mortality_factor=0.2), 6e-4,
                             "USFWS TBSA worked example (lambda = 0.2)"))
    cases = [(0, 10), (1, 10), (5, 10), (10, 10), (3, 47), (17, 200), (199, 200), (1, 1)]
    wilson = max(np.max(np.abs(np.subtract(wilson_interval(k, n, c), proportion_confint(k, n, alpha=1 - c,
                                                                                        method="wilson"))))
                 for k, n in cases for c in (0.9, 0.95, 0.99))
    rows.append(difference("Wilson score interval, 8 counts x 3 levels: largest limit difference", float(wilson), 1e-12,
                           "statsmodels proportion_confint(method='wilson')"))
    clopper = max(np.max(np.abs(np.subtract(clopper_pearson_interval(k, n, c), proportion_confint(k, n, alpha=1 - c,
                                                                                                  method="beta"))))
                  for k, n in cases for c in (0.9, 0.95, 0.99))
    rows.append(difference("Clopper-Pearson interval, 8 counts x 3 levels: largest limit difference", float(clopper), 1e-10,
                           "statsmodels proportion_confint(method='beta')"))
    newcombe = 0.0
    for a, b in (((5, 20), (12, 25)), ((0, 15), (3, 15)), ((30, 30), (25, 31)), ((7, 100), (7, 100))):
        lower, upper = confint_proportions_2indep(a[0], a[1], b[0], b[1], method="newcomb", compare="diff")
        _, lo, hi = newcombe_difference_interval(a[0], a[1], b[0], b[1])
        newcombe = max(newcombe, abs(lo - lower), abs(hi - upper))
    rows.append(difference("Newcombe difference interval, 4 pairs: largest limit difference", float(newcombe), 1e-10,
                           "statsmodels confint_proportions_2indep(method='newcomb')"))
    rows.append(relative("Fisher exact test, tea-tasting table [[3, 1], [1, 3]]: two-sided p", 34 / 70,
                         fisher_exact_p(3, 4, 1, 4), 1e-12, "Fisher (1935); scipy gives "
                         f"{fisher_exact([[3, 1], [1, 3]])[1]:.6f}"))
    data = np.random.default_rng(0).normal(10.0, 2.0, size=2000)
    result = bootstrap_interval(data, confidence=0.95, n_resamples=4000, seed=1)
    half = 1.959964 * data.std(ddof=1) / np.sqrt(data.size)
    rows.append(relative("percentile bootstrap of a mean (n = 2000): lower limit", data.mean() - half, result.lower, 2e-3,
                         "normal theory: mean - 1.96 s / sqrt(n)"))
    rows.append(relative("same: upper limit", data.mean() + half, result.upper, 2e-3, "normal theory"))
    return rows


# --------------------------------------------------------------------------- vehicles


VISOR3_SYNTHETIC_MISSING = {  # test values for the 13 coefficients the OCR of Table 2 lacks, never shipped
    "X_vr": 12.0, "X_u|r|": -3.0, "Y_u|r|": 4.0, "Y_v|r|": -9.0, "Z_|v|w": -20.0, "K_p|p|": -0.8, "K_v|w|": -1.2,
    "M_q|q|": -1.5, "N_r": -1.1, "N_r|r|": -2.0, "N_|u|v": -6.0, "N_v|v|": 3.0, "N_v|w|": -0.9}


def vehicles_checks(coverage_repeats: int) -> list[Check]:
    from sensorfish.vehicles.captive import drift_yaw_sweep, forced_rotation, inflow_sweep, synthetic_table
    from sensorfish.vehicles.gci import grid_convergence_index
    from sensorfish.vehicles.identification import fit_captive
    from sensorfish.vehicles.io import load_model, shipped_model_path
    from sensorfish.vehicles.resistance import fit_resistance
    from sensorfish.vehicles.sname import nondimensional_load

    mesh = reference_csv("autosub_mesh_study.csv")
    drift = reference_csv("autosub_static_drift.csv")
    resistance = reference_csv("autosub_resistance.csv")
    rho, speed, length = 998.2, 2.69, 5.2
    rows = []
    for label, column, axis, printed in (("Y'", "y_n", 1, "y_prime"), ("N'", "n_nm", 5, "n_prime")):
        error = float(np.max(np.abs(nondimensional_load(mesh[column], axis, rho, speed, length) - mesh[printed])))
        rows.append(difference(f"SNAME {label} of the 6 rows of Table 2 (rho = 998.2, V = 2.69 m/s, L = 5.2 m): "
                               "largest difference", error, 5e-7, "seed 003 Table 2 (printed to 6 decimals)",
                               reference="printed values"))
    rows.append(difference("Table 5 v' = sin(drift angle): largest difference",
                           float(np.max(np.abs(drift.v_prime - np.sin(np.radians(drift.drift_deg))))), 5e-8,
                           "seed 003 Table 5", reference="printed values"))
    fine, medium, coarse = mesh.iloc[5], mesh.iloc[4], mesh.iloc[3]
    sway = grid_convergence_index(fine.y_n, medium.y_n, coarse.y_n, 1.2433, 1.1605, order=5.5636)
    yaw = grid_convergence_index(fine.n_nm, medium.n_nm, coarse.n_nm, 1.2433, 1.1605, order=1.7453)
    src = "seed 003 Table 3 (given its r and p)"
    rows += [absolute("GCI sway: convergence ratio R", 0.3631, sway.convergence_ratio, 5e-5, src),
             absolute("GCI yaw: convergence ratio R", 0.9817, yaw.convergence_ratio, 5e-5, src),
             absolute("GCI sway: extrapolated Y (N)", 299.8925, sway.extrapolated, 5e-4, src),
             absolute("GCI yaw: extrapolated N (N m)", 296.4963, yaw.extrapolated, 1e-3, src + "; r21 printed to 4 d.p."),
             absolute("GCI sway: e_a (%)", 0.44, 100 * sway.approximate_error, 5e-3, src),
             absolute("GCI yaw: e_a (%)", 0.59, 100 * yaw.approximate_error, 5e-3, src),
             absolute("GCI sway: e_ext (%)", 0.19, 100 * sway.extrapolated_error, 5e-3, src),
             absolute("GCI yaw: e_ext (%)", 1.3, 100 * yaw.extrapolated_error, 5e-2, src),
             absolute("GCI sway: GCI_fine (%)", 0.24, 100 * sway.gci_fine, 5e-3, src),
             absolute("GCI yaw: GCI_fine (%)", 1.6, 100 * yaw.gci_fine, 5e-2, src)]
    celik = grid_convergence_index(6.063, 5.972, 5.863, 1.5, 1.333)
    rows += [absolute("Celik et al. (2008) Table 1 example: apparent order p", 1.53, celik.order, 0.015,
                      "Celik et al. (2008), printed to 2 d.p."),
             absolute("same: phi_ext", 6.1685, celik.extrapolated, 5e-4, "Celik et al. (2008)"),
             absolute("same: GCI_fine (%)", 2.2, 100 * celik.gci_fine, 0.05, "Celik et al. (2008)")]
    phi = lambda h: 2.0 + 0.3 * h**1.7  # noqa: E731
    manufactured = grid_convergence_index(phi(0.01), phi(0.014), phi(0.0175), 1.4, 1.25)
    rows.append(relative("manufactured phi = 2 + 0.3 h^1.7, non-uniform refinement: apparent order", 1.7,
                         manufactured.order, 1e-9, "exact"))
    rows.append(absolute("same: Richardson extrapolation", 2.0, manufactured.extrapolated, 1e-12, "exact"))
    rows_cfd = resistance.cfd_n.notna()
    u, x = resistance.speed_m_s[rows_cfd].to_numpy(), -resistance.cfd_n[rows_cfd].to_numpy()
    quadratic = fit_resistance(u, x, "quadratic")
    ittc = fit_resistance(u, x, "ittc57", length=7.0, viscosity=1.19e-6)
    rows.append(condition("Table 4 resistance (CFD), ITTC-57 law: largest relative residual", "< 2.6 % (CFD vs CFX spread)",
                          f"{100 * ittc.max_relative_residual:.2f} % (pure X_u|u|: "
                          f"{100 * quadratic.max_relative_residual:.1f} %)", ittc.max_relative_residual < 0.026,
                          "< 2.6 %", "seed 003 Table 4 and section 5"))
    truth = load_model(shipped_model_path("visor3")).with_values(VISOR3_SYNTHETIC_MISSING)
    speeds = [0.5, 1.0, 1.5]
    angles = np.arange(-180, 181, 15)
    rotation = [forced_rotation(axis, 20.0, f, periods=1, samples=40) for axis in "pqr" for f in (0.5, 1.5)]
    design = [("beta", inflow_sweep(speeds, 0.0, angles)), ("alpha", inflow_sweep(speeds, angles, 0.0)),
              ("beta90", inflow_sweep(speeds, 90.0, np.arange(0, 181, 15))),
              ("rotation", np.concatenate([nu for nu, _ in rotation])),
              ("yaw", drift_yaw_sweep(1.5, np.arange(-90, 91, 15), [-0.3, -0.1, -0.03, 0.03, 0.1, 0.3], 0.660))]
    table = synthetic_table(truth, design)
    fit = fit_captive(truth.with_values({n: 0.0 for n in truth.names}), table, stages=truth.stages)
    worst = max(abs(fit.model.coefficient(name).value / value - 1.0) for name, value in truth.values().items())
    rows.append(difference(f"Visor3 eq. 7, noise-free synthetic captive tests: {len(truth.names)} coefficients recovered,"
                           " largest relative error", float(worst), 1e-6,
                           "seed 002 Table 2 (+13 synthetic values for the coefficients missing from the OCR)"))
    noise = {"X": 2.0, "Y": 2.0, "Z": 2.0, "K": 0.05, "M": 0.05, "N": 0.05}
    covered = total = 0
    for seed in range(coverage_repeats):
        noisy = synthetic_table(truth, design, noise_std=noise, seed=seed)
        result = fit_captive(load_model(shipped_model_path("visor3")), noisy, stages=truth.stages, confidence=0.95)
        for estimate in result.estimates:
            covered += estimate.ci_low <= truth.coefficient(estimate.name).value <= estimate.ci_high
            total += 1
    # the test's band at 60 repeats (+-0.025, the 33 intervals of one fit are correlated), widened as 1/sqrt(repeats)
    half_band = 0.025 * math.sqrt(60 / coverage_repeats)
    low, high = 0.95 - half_band, 0.95 + half_band
    rows.append(condition(f"Visor3 95 % confidence intervals with noise: pooled coverage ({coverage_repeats} repeats x "
                          f"{len(truth.names)} coefficients)", "0.95",
                          f"{covered / total:.3f}", low <= covered / total <= high,
                          f"{low:.3f} to {high:.3f}", "nominal level of Student-t intervals"))
    return rows


# --------------------------------------------------------------------------- page


GROUPS: list[tuple[str, str, str, Callable[[argparse.Namespace], list[Check]]]] = [
    ("mass", "Mass properties and added mass (seed 000)",
     "The 6:1 ellipsoid of seed 000 (a = 0.5 m, density 997 kg/m^3): mass and inertia of a uniform spheroid, Lamb's "
     "exact added-mass factors, the non-dimensional added-mass coefficients and the accelerations from rest under "
     "100 N / 100 N m, which test the total mass matrix H = (M_RB + M_A)^-1 that every kernel uses. Case 1g (a sphere "
     "with buoyancy imposed as 2W, integrated for 0.1 s with RK4) checks added mass in the equations of motion "
     "against the analytic -2g/3.",
     lambda args: mass_and_added_mass()),
    ("correlations", "Drag correlations and creeping-flow coefficients",
     "The high-Reynolds tables and the bridges to creeping flow (physics/drag.py, physics/low_re.py): Table 3.1 "
     "axial drag, the Stokes and Lamb limits, the high-Re cylinder coefficient, smoothness across regimes, Brenner's "
     "resistance of a near-sphere and of a slender body, and Jeffery's integral identity.",
     lambda args: drag_correlations()),
    ("forces", "Individual force models",
     "Each force term against a hand calculation of its source equation: the Munk moment from the Kirchhoff terms, "
     "Hoerner lift and its centre of pressure converted to the centre-of-buoyancy frame, the hydrostatic moment of an "
     "offset centre of mass, and the Newton-Euler mass matrix (a force through the centre of mass turns nothing).",
     lambda args: force_models()),
    ("low_re", "Creeping-flow motion (seed 001 section 4.3.1 and Appendix A)",
     "Full 6-DOF runs of the low-Re model: the seed's Stokes settling case and its finite-Re counterpart, a 5:1 "
     "spheroid settling broadside, end-on and obliquely (Brenner's dyadic, no turning in Stokes flow), and a "
     "torque-free spheroid in simple shear following Jeffery's orbit.",
     lambda args: low_reynolds()),
    ("seed001", "Seed 001 test cases 1-7 and the 5:1 ellipsoid (section 4.3)",
     "The seed publishes these results as figures and prose, so the checks are the behaviours it describes "
     "(and that its physics implies): bodies carried with a uniform flow, rotation of an offset centre of mass "
     "damping out to hydrostatic equilibrium, a centred neutral body keeping a slow rotation, drift across the "
     "parabolic shear, and the ellipsoid oscillating across the centre line more slowly in the wider field. The "
     "unspecified inputs of section 4.3.2 (peak speed, z-velocity: 1 m/s each) are those of the tests.",
     lambda args: seed001_cases()),
    ("conservation", "Conservation laws and the independent reference engine",
     "Kirchhoff's ideal-fluid equations conserve the kinetic energy of body plus added mass; drag only removes "
     "energy; the quaternion stays on the unit sphere; a neutral body rides a solid-body rotation exactly (which "
     "needs the Froude-Krylov force); and the Numba right-hand side equals an independent NumPy matrix-form "
     "assembly (dynamics/reference.py).",
     lambda args: conservation()),
    ("integrators", "Integrators",
     "Measured convergence orders of the fixed-step RK4 and of Dormand-Prince 5(4), the adaptive error control, "
     "and the dense output against SciPy's solve_ivp on the reference right-hand side.",
     lambda args: integrators()),
    ("fields", "Gridded fields",
     "Trilinear interpolation is exact for linear fields on non-uniform grids (values and gradients); the nodal-"
     "gradient second derivatives are exact for quadratics (the parabolic field of eq. 4.14); convergence orders on "
     "a smooth field; a gridded solid-body rotation equals the analytic field in every slot the dynamics reads; the "
     "synthetic Kaplan sample field carries its design discharge through intake and draft tube and, by Euler's "
     "turbine equation (the swirl's angular momentum), extracts its design head.",
     lambda args: fields_checks()),
    ("tracking", "Tracking: blade strike and contact",
     "The batch tracker (6-DOF, contact on) through the synthetic 3-blade rotor, counting releases that touch a "
     "blade, against the kinematic von Raben probability (thin blades, so its finite-size correction is inside the "
     "binomial error); the eddy-interaction random walk against its variance law; and the contact impulse "
     "(restitution, energy, Coulomb cone) over random eccentric impacts of the Sensor Fish with its added mass.",
     lambda args: tracking_checks()),
    ("sensors", "Instrument model",
     "The Allan deviation estimator against its white-noise and random-walk laws; the simulated recording's white "
     "noise against the profile's noise density, before and through the anti-alias filter; the full default "
     "profile against its noise budget; and the lever-arm specific force in three motions with closed-form answers.",
     lambda args: sensor_checks()),
    ("estimation", "Filter and smoother kernels",
     "The Kalman building blocks of the navigation filter (covariance prediction, Joseph-form update, RTS and "
     "error-state RTS smoothing) against filterpy on a linear constant-velocity problem and a nonlinear EKF "
     "update. The end-to-end reconstruction is not a pass/fail check here: its measured accuracy is in "
     "benchmarks/RESULTS.md, section Reconstruction (see the last section).",
     lambda args: estimation_checks()),
    ("events", "Blade-strike models and study statistics",
     "The kinematic strike model (closed form and a Monte Carlo of the blade sweep), Franke et al.'s Kaplan, "
     "propeller and Francis models against the USFWS TBSA spreadsheet's worked examples, and the proportion "
     "intervals, difference interval, Fisher test and bootstrap against statsmodels, SciPy and normal theory.",
     lambda args: events_checks()),
    ("vehicles", "Coefficient vehicle models (seeds 002, 003)",
     "SNAME non-dimensionalisation reproducing the Autosub Table 2 primes; the grid-convergence index reproducing "
     "Table 3 (given its refinement ratios and orders), Celik's example and a manufactured sequence; the ITTC-57 "
     "resistance law on Table 4; identification of every Visor3 coefficient of eq. 7 from synthetic captive tests, "
     "and the coverage of its confidence intervals.",
     lambda args: vehicles_checks(args.coverage_repeats)),
]


NOT_MET = """\
## Targets that are not met

Validation above is about correctness. The issues also set speed and accuracy targets; these
are measured by the benchmark scripts and recorded in `benchmarks/RESULTS*.md`. The ones **not
met** at the time this page was generated (see those files for the figures, commands and
diagnosis):

* **Tracker throughput** (`RESULTS.md`, "Tracking"): 6-DOF RK4 1.5e5-3.4e5 particle-steps/s
  depending on the shared machine's state (target >= 1e6): a 6-DOF step is 2.9-6.4 us of CPU,
  four full flow samples (~0.4 us each) and four 16-station strip-drag integrals with a
  Reynolds-dependent coefficient per station; two threads, and even two independent
  processes, give this machine ~1.1-1.3x one core's throughput on the tracker. The step is
  0.17-0.35x as fast as the NumPy passive tracer's (target: faster); session 4's cheaper drag and
  roll-friction laws gave 1.1-1.17x. The speed-up per step
  against the reference engine is 540-1740x (target 300x met), passive tracers 2.3-4.6e6
  steps/s (target 2.5e6: met in some windows since the nodal gradients, 2.3-2.7e6).
* **Reconstruction accuracy** (`RESULTS.md`, "Reconstruction"): position < 0.25 m is met on every
  bundled passage (0.013-0.224 m); attitude < 3 deg on all but `spillway_plunge` (4.4 deg: 0.26 s
  in the field, its heading resting on the magnetometer's hard iron, whose 4 uT prior is about 10
  deg of heading; 1.3 deg with the device's hard iron known, but its probe is held still before
  release, so the fit from the turning before release that brings `strong_shear` from 4.2 to
  2.6 deg has nothing to fit; recorded with two turns by hand before the hold, 0.8 deg; round 26) and `kaplan_strikes_saturated` (4.9 deg, from the
  saturating strikes). "One third of the better baseline" is not met: on `kaplan_cfd_error` the
  smoother is 0.14 m against the model-only baseline's 0.14 m (0.09 m on the baseline's own span;
  the IMU sees the flow error only through its change along the path), and over twelve Kaplan
  passages with fresh CFD errors the median smoother is 0.6-0.9 of the model-only baseline
  (`bench_reconstruct.py --ensemble 12`). The 90-98 % band (inside 2 sigma) is met on
  `kaplan_clean`, `kaplan_strike` and `kaplan_wall_scrape`; above it on `kaplan_cfd_error`,
  `kaplan_scrape`, `kaplan_strikes_saturated` and `spillway_plunge` (98.2-100 %: the truths have
  no model error outside the impacts that the filter's must cover), below it on `strong_shear`
  (78.7 %: the thrown probe still slips 0.3 m/s at release, against a prior of 0.05 m/s that so
  short a passage does not correct; `--release-velocity` is the remedy). Over the held-out strike
  passages (round 24, two sets of 54 and 44) the position quartiles are 0.06 / 0.17 / 0.37 and
  0.06 / 0.15 / 0.35 m (35 and 27 below 0.25 m) and the attitude's 1.9 / 3.1 / 5.3 and 2.2 / 3.3 /
  5.4 deg (27 and 20 below 3 deg), 16 and 14 inside the band: through saturating strikes the
  outcome turns on discrete choices (which impulse, which re-alignment) that a small change of
  tuning flips.
* **Event detection on the synthetic deployments** (`RESULTS.md`, `score_field_data.py`): the
  precision/recall and timing targets are met (strike, scrape, shear, nadir 1.00/1.00; strike peak
  time <= 1.95 ms), with two caveats: the truth's "resolvable" rule applies the detector's own
  prominence tests to the noise-free band-limited reading, so strike recall is close to true by
  construction; and every matched strike is clipped, so the peak-acceleration target is met by
  the saturation flag (the flank-fit estimates are lower bounds, 43 % low on average).
* **Qualitative seed results**: seed 001's cases 1-7 and its ellipsoid runs are published only
  as figures and prose, so the checks above assert behaviours, not numbers; section 4.3.2's peak
  speed and z-velocity are illegible in the transcript and were chosen (1 m/s). Where the prose
  and the physics disagree the physics is asserted: in uniform flow an offset centre of mass
  settles nose-down (hydrostatic equilibrium), not "aligned with the flow" as the seed's text says
  (README, "Limits and assumptions").
* **GCI apparent order**: solved from seed 003 eqs 24-26 with Table 3's refinement ratios, the
  apparent orders of Table 2 come out 7.95 (sway) and 2.20 (yaw), not the printed 5.5636 and
  1.7453; the Table 3 rows above reproduce the table only when given its printed orders
  (`docs/vehicles.md`).
* **Checks run reduced or not at all here**: the thick-blade rotor case (von Raben departing as
  the finite-size formula predicts) is a slow test (`tests/tracking/test_von_raben_strike.py`,
  `@pytest.mark.slow`) and is not in this page; the rotor check above uses 400 releases, so it
  resolves the strike probability to about +-0.07 (3 sigma). The end-to-end reconstruction and
  event detection have no pass/fail row here; their figures are in the RESULTS files.
* **Missing source data**: 13 Visor3 coefficients of eq. 7 are absent from the OCR of Table 2;
  the recovery check uses synthetic values for them. The Sensor Fish's centre-of-mass offset is not
  published (zero by default).
"""


def render(results: list[tuple[str, str, list[Check], float]], command: str, total_seconds: float) -> str:
    checks = [c for _, _, rows, _ in results for c in rows]
    failed = [c for c in checks if not c.passed]
    lines = [
        "# Validation evidence",
        "",
        "Generated by `benchmarks/validation.py`; do not edit by hand. Regenerate with",
        "",
        f"    {command}",
        "",
        "Each row calls the package (not the test suite) and compares the value it gives with a reference: "
        "a published number, a closed-form solution or an independent implementation. The unit tests in "
        "`tests/` assert the same checks (often with more cases); the model equations are in "
        "[equations.md](equations.md).",
        "",
        f"**{len(checks) - len(failed)} of {len(checks)} checks pass** "
        f"({total_seconds:.0f} s on the machine that generated this page, warm Numba cache).",
        "",
    ]
    if failed:
        lines += ["Failing checks: " + "; ".join(c.name for c in failed), ""]
    for title, intro, rows, seconds in results:
        lines += [f"## {title}", "", intro, "",
                  "| check | reference | source of reference | measured | tolerance | pass |",
                  "| --- | --- | --- | --- | --- | --- |"]
        for c in rows:
            cells = [c.name, c.reference, c.source, c.measured, c.tolerance, "pass" if c.passed else "**FAIL**"]
            lines.append("| " + " | ".join(str(cell).replace("|", "\\|") for cell in cells) + " |")
        lines += ["", f"<sub>{seconds:.1f} s</sub>", ""]
    lines.append(NOT_MET)
    return "\n".join(lines)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, help="write the markdown page here (e.g. docs/validation.md)")
    parser.add_argument("--group", action="append", help="run only this group (repeatable); see --list")
    parser.add_argument("--list", action="store_true", help="list the groups and exit")
    parser.add_argument("--coverage-repeats", type=int, default=60,
                        help="noisy Visor3 fits for the interval-coverage check (the test uses 60)")
    args = parser.parse_args(argv)
    if args.list:
        for key, title, _, _ in GROUPS:
            print(f"{key:14s} {title}")
        return 0
    chosen = [g for g in GROUPS if not args.group or g[0] in args.group]
    unknown = set(args.group or ()) - {g[0] for g in GROUPS}
    if unknown:
        parser.error(f"unknown group(s): {', '.join(sorted(unknown))}")
    results = []
    start = time.perf_counter()
    for key, title, intro, function in chosen:
        t0 = time.perf_counter()
        rows = function(args)
        seconds = time.perf_counter() - t0
        failed = sum(not r.passed for r in rows)
        print(f"[{key}] {len(rows)} checks, {failed} failed, {seconds:.1f} s", file=sys.stderr)
        results.append((title, intro, rows, seconds))
    command = "python benchmarks/validation.py --out docs/validation.md"
    if args.group:
        command += "".join(f" --group {g}" for g in args.group)
    page = render(results, command, time.perf_counter() - start)
    print(page)
    if args.out is not None:
        from sensorfish.io_utils import atomic_path

        with atomic_path(args.out) as tmp:
            Path(tmp).write_text(page + "\n", encoding="utf-8")
    return 1 if any(not c.passed for _, _, rows, _ in results for c in rows) else 0


if __name__ == "__main__":
    sys.exit(main())
