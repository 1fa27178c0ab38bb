"""Tracker throughput on the Kaplan sample field: 6-DOF and passive particle-steps per second.

Usage: python benchmarks/bench_tracker.py [--json] [--quick]
JIT compilation is excluded (a warm-up call runs first). Compared against the SciPy
reference engine (solve_ivp per particle, a few particles, per step) and a vectorised
NumPy RK4 passive tracer on the same field.

``breakdown_*`` keys: where a step's time goes, as CPU time of this thread (ns, best of
5), which other processes on a shared machine disturb far less than wall time: one call
of each piece at release states of the Kaplan run (each point sampled 8 times in a row,
as the stages of a step do), and the serial kernel's CPU time per step.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import resource
import time

import numpy as np

from sensorfish.dynamics.integrators import integrate_rk4
from sensorfish.dynamics.reference import integrate_reference
from sensorfish.fields import synthetic
from sensorfish.scenario import parse_scenario
from sensorfish.tracking.tracker import prepare, run_chunk, run_kernel
from sensorfish.tracking.releases import release_states
from sensorfish.tracking import kernel as K


def scenario(field, mode="6dof", max_time=0.2, contact=True):
    raw = {"body": {"preset": "sensor_fish"}, "field": {"kind": "uniform", "velocity": [0.0, 0.0, 0.0]},
           "run": {"duration": max_time, "method": "rk4", "dt": 1e-3},
           "release": {"region": "annulus", "position": [0, 0, -5.0], "normal": [0, 0, 1], "radius": 3.4,
                       "inner_radius": 2.2, "orientation": "random", "velocity": "flow"},
           "contact": {"enabled": contact},
           "track": {"mode": mode, "output_rate": 0, "outlets": [{"name": "draft_tube", "face": "z_max"}]}}
    return dataclasses.replace(parse_scenario(raw), field=field)


def steps_per_second(setup, n, parallel=True):
    ids = np.arange(n)
    states0, t0, rng = release_states(setup.config.release, setup.field, setup.seed, ids)
    start = time.perf_counter()
    summary, _, _ = run_kernel(setup, states0, t0, rng, parallel=parallel)
    wall = time.perf_counter() - start
    steps = summary[:, K.S_STEPS].sum()
    return steps / wall, int(steps), wall


def dynamics_rk4_steps_per_second(setup, n, n_steps=200):
    """The dynamics layer's own RK4 loop (integrate_rk4, no contact or exposures), serial."""
    states0, _, _ = release_states(setup.config.release, setup.field, setup.seed, np.arange(n))
    out = np.empty((2, 13))
    integrate_rk4(setup.body, setup.field, states0[0], 0.0, 1e-3, 2, 1000, out)
    start = time.perf_counter()
    for s0 in states0:
        integrate_rk4(setup.body, setup.field, s0, 0.0, 1e-3, n_steps, 10 * n_steps, out)
    return n * n_steps / (time.perf_counter() - start)


def breakdown(setup, passive_setup, n=1000, repeat=8):
    """CPU ns per call of the pieces of a step, and per step of the serial kernel (see module docstring)."""
    from numba import njit

    from sensorfish.dynamics.rhs import RHS_SCRATCH, high_re_drag_into, rigid_body_rhs_into
    from sensorfish.fields.base import FLOW_SIZE, SOLID_SIZE
    from sensorfish.fields.sampling import sample_flow, sample_flow_first_order, sample_solids

    def sampler_loop(sampler, width):
        """A loop calling ``sampler`` ``r`` times at each state's position, as a step's stages do."""
        @njit
        def loop(field, states, r):
            out = np.empty(width)
            acc = 0.0
            for p in range(states.shape[0]):
                for q in range(r):
                    sampler(field, states[p, 0:3], 1e-3 * q, out)
                    acc += out[0]
            return acc
        return loop

    flow_loop = sampler_loop(sample_flow, FLOW_SIZE)
    first_order_loop = sampler_loop(sample_flow_first_order, FLOW_SIZE)
    solids_loop = sampler_loop(sample_solids, SOLID_SIZE)

    @njit
    def stage_loop(field, states, r):
        out = np.empty(FLOW_SIZE)
        v = np.empty(3)
        frame = np.full(10, np.nan)
        acc = 0.0
        for p in range(states.shape[0]):
            for q in range(r):
                K.flow_velocity(field, states[p, 0:3], 1e-3 * (q // 2), frame, out, v)
                acc += v[0]
        return acc

    @njit
    def rhs_loop(body, field, states, r):
        out = np.empty(FLOW_SIZE)
        d = np.empty(13)
        work = np.empty(RHS_SCRATCH)  # as the tracker calls it: one scratch per particle
        acc = 0.0
        for p in range(states.shape[0]):
            for q in range(r):
                rigid_body_rhs_into(1e-3 * q, states[p], body, field, d, out, work)
                acc += d[7]
        return acc

    @njit
    def drag_loop(body, states, r):
        G = np.zeros((3, 3))
        out = np.empty(6)
        rel = np.empty(3)
        acc = 0.0
        for p in range(states.shape[0]):
            for q in range(r):
                for i in range(3):
                    rel[i] = states[p, 7 + i] - 0.3  # 0.3 m/s slip: Re ~ 1e4 on the diameter
                high_re_drag_into(body, rel, states[p, 10:13], G, out)
                acc += out[1]
        return acc

    def cpu_ns(f, *args):
        f(*args[:-1], 1)
        best = np.inf
        for _ in range(5):
            start = time.thread_time()
            f(*args)
            best = min(best, time.thread_time() - start)
        return best / (n * args[-1]) * 1e9

    states = np.ascontiguousarray(release_states(setup.config.release, setup.field, setup.seed, np.arange(n))[0])
    field, body = setup.field, setup.body
    out = {"breakdown_sample_flow_ns": cpu_ns(flow_loop, field, states, repeat),
           "breakdown_sample_flow_first_order_ns": cpu_ns(first_order_loop, field, states, repeat),
           "breakdown_stage_velocity_ns": cpu_ns(stage_loop, field, states, repeat),
           "breakdown_sample_solids_ns": cpu_ns(solids_loop, field, states, repeat),
           "breakdown_rigid_body_rhs_ns": cpu_ns(rhs_loop, body, field, states, repeat),
           "breakdown_strip_drag_ns": cpu_ns(drag_loop, body, states, repeat)}
    for name, s in (("6dof", setup), ("passive", passive_setup)):
        m = 300 if name == "6dof" else 3000
        states0, t0, rng = release_states(s.config.release, s.field, s.seed, np.arange(m))
        best = np.inf
        for _ in range(3):
            start = time.thread_time()
            summary, _, _ = run_kernel(s, states0, t0, rng, parallel=False)
            best = min(best, time.thread_time() - start)
        out[f"breakdown_{name}_serial_cpu_ns_per_step"] = best / summary[:, K.S_STEPS].sum() * 1e9
    return out


def numpy_passive_rk4(gf, points, dt, n_steps):
    """Vectorised NumPy RK4 of dx/dt = V(x) through the rotating-frame grid (trilinear)."""
    frame = gf.frame
    w = frame.omega
    axes = (gf.x, gf.y, gf.z)
    vel = gf.velocity[0].astype(np.float64)

    def velocity(x, t):
        c, s = np.cos(w * t), np.sin(w * t)
        xi = np.column_stack([c * x[:, 0] + s * x[:, 1], -s * x[:, 0] + c * x[:, 1], x[:, 2]])
        idx, frac = [], []
        for d in range(3):
            a = axes[d]
            i = np.clip(np.searchsorted(a, xi[:, d]) - 1, 0, a.size - 2)
            idx.append(i)
            frac.append((xi[:, d] - a[i]) / (a[i + 1] - a[i]))
        u = np.zeros_like(xi)
        for dx in (0, 1):
            wx = frac[0] if dx else 1 - frac[0]
            for dy in (0, 1):
                wy = frac[1] if dy else 1 - frac[1]
                for dz in (0, 1):
                    wz = frac[2] if dz else 1 - frac[2]
                    u += (wx * wy * wz)[:, None] * vel[idx[0] + dx, idx[1] + dy, idx[2] + dz]
        u[:, 0] += -w * xi[:, 1]
        u[:, 1] += w * xi[:, 0]
        return np.column_stack([c * u[:, 0] - s * u[:, 1], s * u[:, 0] + c * u[:, 1], u[:, 2]])

    x = points.copy()
    t = 0.0
    start = time.perf_counter()
    for _ in range(n_steps):
        k1 = velocity(x, t)
        k2 = velocity(x + 0.5 * dt * k1, t + 0.5 * dt)
        k3 = velocity(x + 0.5 * dt * k2, t + 0.5 * dt)
        k4 = velocity(x + dt * k3, t + dt)
        x += dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        t += dt
    wall = time.perf_counter() - start
    return points.shape[0] * n_steps / wall


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--quick", action="store_true")
    args = parser.parse_args()
    gf = synthetic.kaplan()
    field = gf.to_flow_field()
    results = {"field": "synthetic.kaplan() %s %s" % (gf.shape, gf.dtype), "method": "rk4 dt=1e-3 s"}
    sizes = (200, 1000) if args.quick else (1000, 10000)
    setup = prepare(scenario(gf), seed=0)
    run_chunk(setup, np.arange(2))  # JIT warm-up
    for n in sizes:
        rate, steps, wall = steps_per_second(setup, n)
        results[f"6dof_steps_per_s_{n}"] = rate
        results[f"6dof_steps_{n}"] = steps
    # where the time goes: contact off, one thread, and the dynamics layer's bare RK4 loop
    results["6dof_no_contact_steps_per_s"] = steps_per_second(prepare(scenario(gf, contact=False), seed=0),
                                                              sizes[0])[0]
    steps_per_second(setup, 2, parallel=False)  # JIT warm-up of the serial kernel
    results["6dof_serial_steps_per_s"] = steps_per_second(setup, sizes[0] // 5, parallel=False)[0]
    results["dynamics_rk4_serial_steps_per_s"] = dynamics_rk4_steps_per_second(setup, sizes[0] // 5)
    passive = prepare(scenario(gf, mode="passive"), seed=0)
    run_chunk(passive, np.arange(2))
    results["passive_steps_per_s"] = max(steps_per_second(passive, sizes[-1])[0] for _ in range(3))
    results["passive_serial_steps_per_s"] = steps_per_second(passive, sizes[-1] // 5, parallel=False)[0]
    results.update(breakdown(setup, passive))
    # reference engine: solve_ivp per particle (RK45), time per step
    states0, _, _ = release_states(setup.config.release, field, 0, np.arange(3))
    ref_wall, ref_cpu, ref_steps, ref_nfev = 0.0, 0.0, 0, 0
    for s0 in states0:
        start, start_cpu = time.perf_counter(), time.thread_time()
        _, sol = integrate_reference(setup.body, field, s0, np.linspace(0, 0.05, 6), rtol=1e-6, atol=1e-8,
                                     method="RK45")
        ref_wall += time.perf_counter() - start
        ref_cpu += time.thread_time() - start_cpu
        ref_nfev += sol.nfev
        ref_steps += max(1, (sol.nfev - 2) // 6)
    results["reference_steps_per_s"] = ref_steps / ref_wall
    results["reference_rhs_per_s"] = ref_nfev / ref_wall
    results["speedup_vs_reference_per_step"] = results[f"6dof_steps_per_s_{sizes[0]}"] / results["reference_steps_per_s"]
    results["speedup_vs_reference_per_rhs"] = (4 * results[f"6dof_steps_per_s_{sizes[0]}"]) / results["reference_rhs_per_s"]
    # per core and in CPU time, which other jobs on a shared machine disturb far less than wall time
    results["reference_cpu_ns_per_step"] = ref_cpu / ref_steps * 1e9
    results["speedup_vs_reference_serial_cpu_per_step"] = (results["reference_cpu_ns_per_step"]
                                                           / results["breakdown_6dof_serial_cpu_ns_per_step"])
    pts = release_states(passive.config.release, field, 0, np.arange(sizes[-1]))[0][:, :3]
    results["numpy_passive_rk4_steps_per_s"] = numpy_passive_rk4(gf, pts, 1e-3, 20 if args.quick else 50)
    results["6dof_vs_numpy_passive"] = results[f"6dof_steps_per_s_{sizes[0]}"] / results["numpy_passive_rk4_steps_per_s"]
    # scaling over Dask workers (processes), chunks of 250
    from sensorfish.tracking.run import track_run
    import tempfile

    n = 1000 if args.quick else 2000
    sc = scenario(gf)
    raw = dict(sc.raw)
    for workers in (1, 2):
        with tempfile.TemporaryDirectory() as tmp:
            from sensorfish.fields.native import save_field

            save_field(gf, f"{tmp}/kaplan.h5", compression=False)
            raw2 = dict(raw, field={"kind": "file", "path": f"{tmp}/kaplan.h5"},
                        track=dict(raw["track"], chunk_size=250))
            sc2 = parse_scenario(raw2)
            start = time.perf_counter()
            out = track_run(sc2, n, f"{tmp}/run", workers=workers, progress=False)
            wall = time.perf_counter() - start
            results[f"dask_{workers}_workers_steps_per_s"] = float(out["summary"]["steps"].sum() / wall)
    results["peak_rss_mib"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    results["field_mib"] = gf.nbytes / 2**20
    # the lowered field also holds the precomputed nodal gradients (float64, 9 per node)
    results["lowered_field_mib"] = sum(a.nbytes for a in field if isinstance(a, np.ndarray)) / 2**20
    print(json.dumps(results, indent=None if args.json else 2))


if __name__ == "__main__":
    main()
