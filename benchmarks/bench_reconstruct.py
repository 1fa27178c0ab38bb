"""Benchmark of ``sensorfish.estimation.reconstruct``: speed on a 5-minute 2048 Hz recording, accuracy on passages.

    python benchmarks/bench_reconstruct.py --json            # 5-minute channel drift + Kaplan passages
    python benchmarks/bench_reconstruct.py --minutes 1 --json
    python benchmarks/bench_reconstruct.py --field-data-only --json   # the field_data deployments only
    python benchmarks/bench_reconstruct.py --ensemble 12 --json       # 12 passages with fresh CFD errors
    python benchmarks/bench_reconstruct.py --strikes 60 --json        # the strike passages among 90 releases
    python benchmarks/bench_reconstruct.py --strikes 60 --sensitivity 3 --json  # ... and their spread
    python benchmarks/bench_reconstruct.py --field-data-only --model-error-scales 1 --json  # any run above at
        # the full model error, no choice by the likelihood (round 16's default)

Speed: a Sensor Fish drifting for ``--minutes`` in a gridded parabolic channel (float32 grid,
hydrostatic pressure) is simulated, recorded with the full instrument model, then
reconstructed (filter + smoother, baselines excluded); JIT compilation is excluded by a
short warm-up run first. One core: NUMBA_NUM_THREADS=1. Accuracy: the field_data deployments
(tracker truth through the sample fields, release at 1.0 s after the pipe hold, impacts from
event detection as the CLI does) and Kaplan passages with a CFD error (divergence-free
perturbation of the truth field) as in the tests.
"""

from __future__ import annotations

import argparse
import json
import os
import time
from dataclasses import replace
from pathlib import Path

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from sensorfish.estimation import accuracy, consistency, reconstruct  # noqa: E402
from sensorfish.estimation.output import evaluate  # noqa: E402
from sensorfish.estimation.synthetic import gridded_analytic, perturbed_field, synthetic_deployment  # noqa: E402
from sensorfish.fields.native import load_field  # noqa: E402

REPO = Path(__file__).resolve().parents[1]


def channel(minutes):
    length = 2.2 * 60.0 * minutes + 20.0

    def velocity(X, Y, Z, t):
        return 2.0 * (1.0 - (Y / 8.0) ** 2), 0.0 * X, 0.0 * X

    grid = gridded_analytic(velocity, [[-10.0, length], [-6.0, 6.0], [2.0, 30.0]], 1.0)
    return replace(grid, velocity=grid.velocity.astype(np.float32))


def speed(minutes, settings=None):
    grid = channel(minutes)
    model = grid.to_flow_field()
    truth = perturbed_field(grid, 0.05, 20.0, 4).to_flow_field()
    release = (0.0, 1.0, 20.0)
    warm = synthetic_deployment(truth, model, release, 1.0, seed=1)
    reconstruct(warm.recording, model, warm.release, recovery=warm.recovery, baselines=False, settings=settings)
    t0 = time.perf_counter()
    dep = synthetic_deployment(truth, model, release, 60.0 * minutes, seed=2)
    simulate_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    rec = reconstruct(dep.recording, model, dep.release, recovery=dep.recovery, baselines=False, settings=settings)
    wall = time.perf_counter() - t0
    s = rec.smoothed
    a = accuracy(s.time_s, s.position, s.quaternion, s.velocity_inertial(), dep.truth)
    return {
        "recording_minutes": minutes, "samples": int(dep.recording.time_s.shape[0]),
        "epochs": rec.diagnostics.epochs, "reconstruct_wall_s": wall, "timings_s": rec.diagnostics.timings_s,
        "synthesis_wall_s": simulate_s, "smoothed_position_rmse_m": a["position_rmse_m"],
        "smoothed_attitude_rmse_deg": a["attitude_rmse_deg"], "diverged": rec.diagnostics.diverged,
    }


def passages(amplitudes, settings=None):
    g = load_field(REPO / "cfd_fields" / "kaplan.h5")
    model = g.to_flow_field()
    release = (2.5 * np.cos(2.0), 2.5 * np.sin(2.0), -6.8)
    out = []
    for amplitude, wavelength in amplitudes:
        truth = perturbed_field(g, amplitude, wavelength, 1).to_flow_field()
        dep = synthetic_deployment(truth, model, release, 3.0, seed=3, field_pressure=True)
        for with_recovery in (False, True):
            rec = reconstruct(dep.recording, model, dep.release, recovery=dep.recovery if with_recovery else None,
                              settings=settings)
            row = {"cfd_error_rms_m_s": amplitude, "cfd_error_scale_m": wavelength, "recovery_fix": with_recovery,
                   "duration_s": float(dep.truth.time_s[-1])}
            for name in ("smoothed", "filtered", "strapdown", "model_only"):
                tr = getattr(rec, name)
                entry = accuracy(tr.time_s, tr.position, tr.quaternion, tr.velocity_inertial(), dep.truth)
                if tr.covariance9 is not None:
                    entry.update(consistency(tr.time_s, tr.position, tr.quaternion, tr.velocity_body,
                                             tr.covariance9, dep.truth))
                row[name] = {k: round(v, 4) for k, v in entry.items()}
            row["rejected"] = rec.diagnostics.rejected
            row["diverged"] = rec.diagnostics.diverged
            out.append(row)
    return out


def ensemble(count, amplitude=0.2, wavelength=8.0, settings=None):
    """``count`` Kaplan passages with the CFD error drawn afresh (perturbation seed i) and the
    release turned about the axis, each reconstructed with and without a recovery fix: the
    spread of the issue-6 figures over passages that one bench passage is a single draw of."""
    g = load_field(REPO / "cfd_fields" / "kaplan.h5")
    model = g.to_flow_field()
    rows = []
    for i in range(count):
        angle = 2.0 + 2.0 * np.pi * i / count
        release = (2.5 * np.cos(angle), 2.5 * np.sin(angle), -6.8)
        truth = perturbed_field(g, amplitude, wavelength, 100 + i).to_flow_field()
        dep = synthetic_deployment(truth, model, release, 3.0, seed=200 + i, field_pressure=True)
        for with_recovery in (False, True):
            rec = reconstruct(dep.recording, model, dep.release, recovery=dep.recovery if with_recovery else None,
                              settings=settings)
            metrics = evaluate(rec, dep.truth)  # what `sensorfish reconstruct --truth` writes
            a, base = metrics["smoothed"], metrics["model_only"]
            rows.append({"passage": i, "recovery_fix": with_recovery, "truth_status": dep.status,
                         "position_rmse_m": a["position_rmse_m"], "attitude_rmse_deg": a["attitude_rmse_deg"],
                         "within_2sigma_all": a["within_2sigma_all"], "nees_mean": a["nees_mean"],
                         "model_only_rmse_m": base["position_rmse_m"], "model_only_coverage": base["coverage"],
                         "diverged": rec.diagnostics.diverged})
    summary = {}
    for with_recovery in (False, True):
        group = [r for r in rows if r["recovery_fix"] == with_recovery]
        meets = [r["position_rmse_m"] < min(0.25, r["model_only_rmse_m"] / 3.0) and r["attitude_rmse_deg"] < 3.0
                 and 0.90 <= r["within_2sigma_all"] <= 0.98 for r in group]
        summary["with_recovery" if with_recovery else "without_recovery"] = {
            "passages": len(group), "all_targets_met": int(sum(meets)),
            **{f"{key}_median": float(np.median([r[key] for r in group])) for key in (
                "position_rmse_m", "model_only_rmse_m", "attitude_rmse_deg", "within_2sigma_all", "nees_mean")},
            "within_2sigma_all_range": [float(min(r["within_2sigma_all"] for r in group)),
                                        float(max(r["within_2sigma_all"] for r in group))],
            "position_over_model_only_median": float(np.median([r["position_rmse_m"] / r["model_only_rmse_m"]
                                                                for r in group])),
        }
    return {"cfd_error_rms_m_s": amplitude, "cfd_error_scale_m": wavelength, "summary": summary, "passages": rows}


# each part of the consistency, so that a median near 0.954 is not read as consistency where
# over- and under-confident parts average out
CONSISTENCY_PARTS = ("within_2sigma_position", "within_2sigma_velocity", "within_2sigma_attitude", "nees_mean")


def strike_ensemble(count, settings=None, profile=None, sensitivity_runs=0, first=0):
    """The passages that strike or scrape among releases first .. first + count - 1 of the field_data
    ``kaplan_strike`` scenario (annulus 2.2-3.4 m) and first / 2 .. (first + count) / 2 - 1 of
    ``kaplan_wall_scrape`` (3.45-3.7 m), recorded as field_data is (seed 3) and reconstructed as
    the CLI does: the spread that the four field_data strike passages (releases 1, 55, 12 and
    wall 7) are draws of. The held-out sets of RESULTS.md are ``first`` 60 and 140 with
    ``count`` 80 (set b, 54 passages before round 30; set c, 44).
    ``profile`` (a ``DeviceProfile``) records the same truths with another device.
    ``sensitivity_runs`` > 0 adds each passage's spread over that many re-runs with the tuning
    perturbed by 1 % (seed 0, :mod:`sensorfish.estimation.sensitivity`) and the summary of the
    passages it flags (more than 10 % of epochs beyond sigma, the CLI's warning) and does not."""
    import copy
    import tempfile
    from dataclasses import replace as replace_dataclass

    from sensorfish.errors import InputError
    from sensorfish.estimation import read_truth_csv
    from sensorfish.scenario import load_scenario
    from sensorfish.sensors.deployment import synthesise_deployment, write_deployment
    from sensorfish.sensors.recording import read_recording

    field = load_field(REPO / "cfd_fields" / "kaplan.h5").to_flow_field()
    rows = []
    for name, releases in (("kaplan_strike", range(first, first + count)),
                           ("kaplan_wall_scrape", range(first // 2, (first + count) // 2))):
        scenario = load_scenario(REPO / "field_data" / "scenarios" / f"{name}.toml")
        for index in releases:
            raw = copy.deepcopy(scenario.raw)
            raw["deployment"]["release"] = index
            try:
                dep = synthesise_deployment(replace_dataclass(scenario, raw=raw), seed=3, profile=profile)
            except InputError:  # the release point is inside a solid
                continue
            kinds = set(dep.truth_events["kind"]) if len(dep.truth_events) else set()
            if dep.status != "exited" or not kinds & {"strike", "scrape"}:
                continue
            with tempfile.TemporaryDirectory() as folder:  # read back as field_data is
                write_deployment(dep, Path(folder))
                recording = read_recording(Path(folder) / "recording.h5")
                truth = read_truth_csv(Path(folder) / "truth.csv")
            rec = reconstruct_as_field_data(recording, truth, field, baselines=False, settings=settings)
            a = evaluate(rec, truth)["smoothed"]
            rows.append({"scenario": name, "release": index, "position_rmse_m": a["position_rmse_m"],
                         "attitude_rmse_deg": a["attitude_rmse_deg"], "within_2sigma_all": a["within_2sigma_all"],
                         **{key: a[key] for key in CONSISTENCY_PARTS}, "diverged": rec.diagnostics.diverged})
            if sensitivity_runs:
                from sensorfish.estimation.sensitivity import sensitivity

                spread = sensitivity(rec, lambda s: reconstruct_as_field_data(recording, truth, field, baselines=False,
                                                                              settings=s), sensitivity_runs).summary()
                rows[-1]["sensitivity"] = spread
                rows[-1]["flagged"] = spread["flagged"]
    summary = {"passages": len(rows)}
    for key in ("position_rmse_m", "attitude_rmse_deg", "within_2sigma_all", *CONSISTENCY_PARTS):
        values = [r[key] for r in rows]
        summary[f"{key}_quartiles"] = [float(q) for q in np.percentile(values, [25, 50, 75])]
    summary["position_below_0.25_m"] = sum(r["position_rmse_m"] < 0.25 for r in rows)
    summary["attitude_below_3_deg"] = sum(r["attitude_rmse_deg"] < 3.0 for r in rows)
    summary["attitude_below_10_deg"] = sum(r["attitude_rmse_deg"] < 10.0 for r in rows)
    summary["within_2sigma_in_band"] = sum(0.90 <= r["within_2sigma_all"] <= 0.98 for r in rows)
    if sensitivity_runs:
        for label, flagged in (("flagged", True), ("not_flagged", False)):
            group = [r for r in rows if r["flagged"] == flagged]
            summary[label] = {"passages": len(group)} if not group else {
                "passages": len(group),
                "position_rmse_median_m": float(np.median([r["position_rmse_m"] for r in group])),
                "attitude_rmse_median_deg": float(np.median([r["attitude_rmse_deg"] for r in group])),
                "position_below_0.25_m": sum(r["position_rmse_m"] < 0.25 for r in group),
                "within_2sigma_below_0.9": sum(r["within_2sigma_all"] < 0.9 for r in group)}
    return {"summary": summary, "passages": rows}


FIELD_DATA = {
    "kaplan_clean": "cfd_fields/kaplan.h5", "kaplan_cfd_error": "cfd_fields/kaplan.h5", "kaplan_strike": "cfd_fields/kaplan.h5",
    "kaplan_scrape": "cfd_fields/kaplan.h5", "kaplan_wall_scrape": "cfd_fields/kaplan.h5",
    "kaplan_strikes_saturated": "cfd_fields/kaplan.h5", "spillway_plunge": "cfd_fields/spillway.h5",
    "strong_shear": "field_data/scenarios/shear_layer.h5",
}


def reconstruct_as_field_data(recording, truth, field, **options):
    """A field_data-style deployment reconstructed as the CLI does: released 1.0 s into the
    recording (after the pipe hold) at the truth's position there, impacts from event detection."""
    from sensorfish.events.detect import detect_events

    release = truth.position[np.searchsorted(truth.time_s, 1.0)]
    impacts = [(e.t_start, e.t_end) for e in detect_events(recording) if e.kind in ("strike", "scrape")]
    return reconstruct(recording, field, release, release_time=1.0, field_time_offset=-1.0, impacts=impacts,
                       **options)


def field_deployments(settings=None):
    from sensorfish.estimation import read_truth_csv
    from sensorfish.sensors.recording import read_recording

    out = []
    for name, field_path in FIELD_DATA.items():
        recording = read_recording(REPO / "field_data" / name / "recording.h5")
        truth = read_truth_csv(REPO / "field_data" / name / "truth.csv")
        rec = reconstruct_as_field_data(recording, truth, load_field(REPO / field_path).to_flow_field(),
                                        settings=settings)
        row = {"deployment": name}
        metrics = evaluate(rec, truth)  # what `sensorfish reconstruct --truth` writes to metrics.json
        for track_name in ("smoothed", "filtered", "strapdown", "model_only"):
            row[track_name] = {k: round(v, 4) for k, v in metrics[track_name].items()}
        row["model_only_status"] = rec.model_only_status
        row["rejected"] = rec.diagnostics.rejected
        row["diverged"] = rec.diagnostics.diverged
        out.append(row)
    return out


def _changed_profile(filters_off, gyro_range):
    """The default device with the named sensors' anti-alias filters off and another gyro range
    (None: the default device itself)."""
    if not filters_off and gyro_range is None:
        return None
    from dataclasses import replace as replace_dataclass

    from sensorfish.sensors.instrument import load_profile

    profile = load_profile()
    for sensor in filters_off:
        profile = replace_dataclass(profile, **{sensor: replace_dataclass(getattr(profile, sensor), bandwidth_hz=0.0)})
    if gyro_range is not None:
        profile = replace_dataclass(profile, gyroscope=replace_dataclass(profile.gyroscope, range_min=-gyro_range,
                                                                          range_max=gyro_range))
    return profile


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, default=5.0)
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--skip-passages", action="store_true")
    parser.add_argument("--field-data-only", action="store_true")
    parser.add_argument("--ensemble", type=int, default=0, metavar="N",
                        help="only N Kaplan passages with fresh CFD errors and releases (spread of the figures)")
    parser.add_argument("--strikes", type=int, default=0, metavar="N",
                        help="only the strike passages among N (+ N/2 wall) releases of the field_data scenarios")
    parser.add_argument("--strikes-first", type=int, default=0, metavar="K",
                        help="with --strikes: start at release K (K/2 for the wall); 60 and 140 give the held-out sets")
    parser.add_argument("--filter-off", action="append", default=[], metavar="SENSOR",
                        choices=("accelerometer", "gyroscope", "magnetometer", "pressure"),
                        help="with --strikes: record without this sensor's anti-alias filter (repeatable)")
    parser.add_argument("--sensitivity", type=int, default=0, metavar="N",
                        help="with --strikes: each passage's spread over N re-runs with its tuning perturbed by 1 %%")
    parser.add_argument("--gyro-range-rad-s", type=float, default=None,
                        help="with --strikes: record with a gyro of this full scale (rad/s)")
    parser.add_argument("--model-error-scales", type=float, nargs="+", default=None, metavar="S",
                        help="FilterSettings.model_error_scales for every reconstruction (default: the default's)")
    args = parser.parse_args()
    from sensorfish.estimation import FilterSettings

    settings = (None if args.model_error_scales is None
                else FilterSettings(model_error_scales=tuple(args.model_error_scales)))
    if args.strikes:
        profile = _changed_profile(args.filter_off, args.gyro_range_rad_s)
        print(json.dumps({"strikes": strike_ensemble(args.strikes, settings=settings, profile=profile,
                                                     sensitivity_runs=args.sensitivity, first=args.strikes_first)}, indent=None if args.json else 2))
        return
    if args.ensemble:
        print(json.dumps({"ensemble": ensemble(args.ensemble, settings=settings)}, indent=None if args.json else 2))
        return
    if args.field_data_only:
        print(json.dumps({"field_data": field_deployments(settings)}, indent=None if args.json else 2))
        return
    result = {"speed": speed(args.minutes, settings), "field_data": field_deployments(settings)}
    if not args.skip_passages:
        result["kaplan_passages"] = passages([(0.2, 8.0), (0.5, 4.0)], settings)
    print(json.dumps(result, indent=None if args.json else 2))


if __name__ == "__main__":
    main()
