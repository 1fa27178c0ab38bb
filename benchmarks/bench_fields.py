"""Benchmark the gridded-field kernels and the scattered-CSV import.

    python benchmarks/bench_fields.py --json
    python benchmarks/bench_fields.py --json --points 200000 --n 64 --csv-points 200000   # quick
    python benchmarks/bench_fields.py --json --only-sampler     # part 2 only

1. Velocity + gradient at random points in an n^3 float64 field: the Numba kernel
   (``velocity_and_gradient``, parallel over points) against
   ``scipy.interpolate.RegularGridInterpolator`` with central finite-difference gradients
   (7 interpolator calls, what a user would write); values compared, and gradients with
   NumPy's second-order nodal gradients interpolated by SciPy (the kernel's definition, an
   independent reference) and with the SciPy path's own differences (the trilinear
   velocity's derivative, first order, so they differ by O(h)).
   The full ``sample_flow`` (Hessian, vorticity gradient, solids check) is timed too.
2. The full ``sample_flow`` as the dynamics calls it (one point per call, one thread, points
   in the fluid in random order) on the Kaplan sample field ``cfd_fields/kaplan.h5``
   (rotating frame, solids, float32) and on a steady n^3 float64 field, and the cost of one
   ``rigid_body_rhs`` call (Sensor Fish in water) on the Kaplan field.
3. Import + resampling of a scattered CFD-Post CSV (``import_field``) in a child process,
   reporting seconds and the child's peak resident memory.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import os
import resource
import sys
import tempfile
import time
from pathlib import Path

import numpy as np


def best_of(fn, repeats):
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def velocity(X, Y, Z):
    return (np.sin(1.3 * X) * np.cos(0.7 * Y) + Z, np.cos(X + 0.5 * Z) * Y, np.sin(Y * Z) + 0.3 * X)


def interpolation_benchmark(n, n_points, repeats):
    import numba
    from scipy.interpolate import RegularGridInterpolator

    from sensorfish.fields.grid import from_function
    from sensorfish.fields.interpolation import velocity_and_gradient
    from sensorfish.fields.sampling import sample_flow_points

    axis = np.linspace(0.0, 4.0, n)
    field = from_function(axis, axis, axis, lambda X, Y, Z, t: velocity(X, Y, Z))
    ff = field.to_flow_field()
    rng = np.random.default_rng(7)
    h = axis[1] - axis[0]
    pts = rng.uniform(2 * h, 4.0 - 2 * h, (n_points, 3))
    v = np.empty((n_points, 3))
    g = np.empty((n_points, 3, 3))
    velocity_and_gradient(ff, pts[:10], v[:10], g[:10])  # compile
    t_numba = best_of(lambda: velocity_and_gradient(ff, pts, v, g), repeats)
    sample_flow_points(ff, pts[:10])
    n_full = min(n_points, 200_000)
    t_full = best_of(lambda: sample_flow_points(ff, pts[:n_full]), repeats)

    rgi = RegularGridInterpolator((axis, axis, axis), field.velocity[0], method="linear")
    step = 1e-4 * h
    out = {}

    def scipy_run():
        out["v"] = rgi(pts)
        grad = np.empty((n_points, 3, 3))
        for j in range(3):
            e = np.zeros(3)
            e[j] = step
            grad[:, :, j] = (rgi(pts + e) - rgi(pts - e)) / (2 * step)
        out["g"] = grad

    t_scipy = best_of(scipy_run, max(1, repeats - 1))
    # the gradient's independent reference (not timed): NumPy's second-order nodal gradients
    # interpolated by SciPy; the timed SciPy path differences the velocity instead, as a user would
    nodal = np.stack([np.stack(np.gradient(field.velocity[0][..., c], axis, axis, axis, edge_order=2), axis=-1)
                      for c in range(3)], axis=-2)
    reference_gradient = RegularGridInterpolator((axis, axis, axis), nodal, method="linear")(pts)
    return {
        "grid": [n, n, n],
        "points": n_points,
        "numba_threads": numba.get_num_threads(),
        "numba_velocity_gradient_s": t_numba,
        "numba_points_per_s": n_points / t_numba,
        "scipy_rgi_fd_s": t_scipy,
        "speedup": t_scipy / t_numba,
        "max_abs_velocity_diff": float(np.max(np.abs(out["v"] - v))),
        "max_abs_gradient_diff_nodal_reference": float(np.max(np.abs(reference_gradient - g))),
        "max_abs_gradient_diff_scipy_fd": float(np.max(np.abs(out["g"] - g))),
        "full_sample_flow_points": n_full,
        "full_sample_flow_s": t_full,
        "full_sample_flow_points_per_s": n_full / t_full,
    }


KAPLAN = Path(__file__).resolve().parent.parent / "cfd_fields" / "kaplan.h5"


def _serial_kernels():
    from numba import njit

    from sensorfish.dynamics.rhs import rigid_body_rhs
    from sensorfish.fields.sampling import sample_flow

    @njit
    def flow_loop(field, points, times, out):
        status_sum = 0
        for p in range(points.shape[0]):
            status_sum += sample_flow(field, points[p], times[p], out)
        return status_sum

    @njit
    def rhs_loop(field, body, states, times, deriv, flow):
        status_sum = 0
        for p in range(states.shape[0]):
            status_sum += rigid_body_rhs(times[p], states[p], body, field, deriv, flow)
        return status_sum

    return flow_loop, rhs_loop


def _fluid_points(ff, lo, hi, n, rng, times=(0.0, 1.0)):
    """``n`` random points (and times) where ``sample_flow`` reports STATUS_OK."""
    from sensorfish.fields.base import STATUS_OK
    from sensorfish.fields.sampling import sample_flow_points

    keep_pts, keep_t = [], []
    count = 0
    while count < n:
        pts = rng.uniform(lo, hi, (4 * n, 3))
        t = rng.uniform(times[0], times[1], 4 * n)
        _, status = sample_flow_points(ff, pts, t)
        ok = status == STATUS_OK
        keep_pts.append(pts[ok])
        keep_t.append(t[ok])
        count += int(ok.sum())
    return np.concatenate(keep_pts)[:n], np.concatenate(keep_t)[:n]


def sampler_benchmark(n, n_calls, repeats):
    """Per-call cost of ``sample_flow`` (serial, as the dynamics calls it) and of the RHS."""
    import numba

    from sensorfish.fields.grid import from_function
    from sensorfish.fields.native import load_field
    from sensorfish.fields.sampling import sample_flow_points
    from sensorfish.physics.body import Fluid, body_model, sensor_fish
    from sensorfish.physics.rotation import random_quaternions

    flow_loop, rhs_loop = _serial_kernels()
    rng = np.random.default_rng(3)
    result = {"calls": n_calls, "numba_threads": numba.get_num_threads()}
    kaplan = load_field(KAPLAN)
    fields = {"kaplan": kaplan}
    axis = np.linspace(0.0, 4.0, n)
    fields[f"steady_{n}^3"] = from_function(axis, axis, axis, lambda X, Y, Z, t: velocity(X, Y, Z))
    out = np.empty(30)
    for name, field in fields.items():
        ff = field.to_flow_field()
        pts, t = _fluid_points(ff, field.bounds[:, 0], field.bounds[:, 1], n_calls, rng)
        flow_loop(ff, pts[:10], t[:10], out)
        elapsed = best_of(lambda: flow_loop(ff, pts, t, out), repeats)
        n_parallel = min(n_calls, 200_000)
        sample_flow_points(ff, pts[:10], t[:10])
        elapsed_parallel = best_of(lambda: sample_flow_points(ff, pts[:n_parallel], t[:n_parallel]), repeats)
        result[name] = {
            "grid": list(field.shape),
            "dtype": str(field.dtype),
            "rotating": field.frame is not None,
            "sample_flow_ns_per_call_serial": 1e9 * elapsed / n_calls,
            "sample_flow_points_per_s_serial": n_calls / elapsed,
            "sample_flow_points_points_per_s_parallel": n_parallel / elapsed_parallel,
        }

    ff = kaplan.to_flow_field()
    model = body_model(sensor_fish(), Fluid())
    pts, t = _fluid_points(ff, kaplan.bounds[:, 0], kaplan.bounds[:, 1], n_calls, rng)
    flow = np.empty(30)
    sample_flow_points(ff, pts, t)
    u, _ = sample_flow_points(ff, pts, t)
    states = np.concatenate([pts, random_quaternions(rng, n_calls),
                             u[:, :3] + rng.normal(scale=0.5, size=(n_calls, 3)),  # body axes ~ flow speed
                             rng.normal(scale=5.0, size=(n_calls, 3))], axis=1)
    deriv = np.empty(13)
    rhs_loop(ff, model, states[:10], t[:10], deriv, flow)
    elapsed = best_of(lambda: rhs_loop(ff, model, states, t, deriv, flow), repeats)
    result["kaplan_rigid_body_rhs_ns_per_call"] = 1e9 * elapsed / n_calls
    return result


def write_scattered_csv(path, n_points, seed=11):
    import pandas as pd

    rng = np.random.default_rng(seed)
    pts = rng.uniform([0, 0, 0], [4.0, 2.0, 2.0], (n_points, 3))
    u, v, w = velocity(*pts.T)
    frame = pd.DataFrame({"X [ m ]": pts[:, 0], "Y [ m ]": pts[:, 1], "Z [ m ]": pts[:, 2],
                          "Velocity u [ m s^-1 ]": u, "Velocity v [ m s^-1 ]": v, "Velocity w [ m s^-1 ]": w,
                          "Pressure [ Pa ]": 1e5 + 1e3 * pts[:, 2]})
    with open(path, "w") as f:
        f.write("\n[Name]\nbenchmark cloud\n\n[Data]\n")
        frame.to_csv(f, index=False, float_format="%.7e", header=True, lineterminator="\n")


def _import_child(path, spacing, queue):
    from sensorfish.fields.importers import import_field

    t0 = time.perf_counter()
    field = import_field(path, spacing=spacing)
    elapsed = time.perf_counter() - t0
    peak_kib = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    queue.put({"seconds": elapsed, "peak_rss_mib": peak_kib / 1024.0, "grid": list(field.shape),
               "method": field.provenance.get("resampling"),
               "nodes_with_data": int(np.isfinite(field.velocity[..., 0]).sum())})


def csv_benchmark(n_points, spacing):
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "cloud.csv"
        t0 = time.perf_counter()
        write_scattered_csv(path, n_points)
        t_write = time.perf_counter() - t0
        ctx = mp.get_context("spawn")
        # warm the Numba cache once so the timed child measures the import, not compilation
        for timed in (False, True):
            queue = ctx.Queue()
            proc = ctx.Process(target=_import_child, args=(str(path) if timed else str(_tiny(tmp)), spacing, queue))
            proc.start()
            result = queue.get()
            proc.join()
        result.update(points=n_points, spacing_m=spacing, csv_mib=path.stat().st_size / 2**20,
                      write_csv_s=t_write)
        return result


def _tiny(tmp):
    path = Path(tmp) / "tiny.csv"
    write_scattered_csv(path, 300_000, seed=1)
    return path


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--n", type=int, default=128)
    parser.add_argument("--points", type=int, default=1_000_000)
    parser.add_argument("--csv-points", type=int, default=2_000_000)
    parser.add_argument("--spacing", type=float, default=0.04)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--skip-csv", action="store_true")
    parser.add_argument("--calls", type=int, default=200_000, help="calls timed in the serial sampler/RHS part")
    parser.add_argument("--only-sampler", action="store_true", help="run only the serial sampler/RHS part")
    args = parser.parse_args(argv)
    result = {"cpu_count": os.cpu_count(), "python": sys.version.split()[0]}
    if not args.only_sampler:
        result["interpolation"] = interpolation_benchmark(args.n, args.points, args.repeats)
    result["sampler"] = sampler_benchmark(args.n, args.calls, args.repeats)
    if not (args.skip_csv or args.only_sampler):
        result["csv_import"] = csv_benchmark(args.csv_points, args.spacing)
    if args.json:
        print(json.dumps(result))
    else:
        print(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
