"""``sensorfish reconstruct``: model-aided EKF + RTS smoother over one recording.

Writes ``OUT/trajectory.csv`` (smoothed, with 1-sigma columns and the off-diagonal
position covariances, so the full 3x3 position covariance can be rebuilt), ``OUT/settings.toml``
(the filter settings of the reported run, which ``--settings`` reads), ``OUT/diagnostics.json``
and, with ``--truth``, ``OUT/metrics.json`` (smoother, filter and both baselines); with
``--sensitivity N``, ``OUT/sensitivity.json`` and ``OUT/sensitivity.csv``: how far the smoothed
track moves over N re-runs with the tuning perturbed (:mod:`sensorfish.estimation.sensitivity`).
Layouts: ``docs/reconstruction.md``.
"""

from __future__ import annotations

import math
from pathlib import Path

from ..estimation.output import evaluate, write_sensitivity_csv, write_trajectory_csv
from ..estimation.reconstruction import FilterSettings
from ..estimation.settings_file import read_filter_settings, write_filter_settings


def register(subparsers) -> None:
    p = subparsers.add_parser("reconstruct", help="reconstruct a deployment (EKF + RTS smoother)",
                              description=__doc__.splitlines()[0])
    p.add_argument("recording", help="recording file (CSV or HDF5, docs/recording_format.md)")
    p.add_argument("--field", required=True, help="flow field file (native HDF5, docs/field_format.md)")
    p.add_argument("--release", required=True, nargs=3, type=float, metavar=("X", "Y", "Z"),
                   help="release point, m (inertial, z down)")
    p.add_argument("--release-time", type=float, default=None, help="release time on the recording clock, s "
                   "(default: the end of the first hold, a steady span the recording goes on after, as "
                   "'sensorfish recording info' lists them; without one the first sample)")
    p.add_argument("--release-sigma", type=float, default=0.05, help="1-sigma of the release point, m")
    p.add_argument("--release-velocity", nargs=3, type=float, metavar=("VX", "VY", "VZ"), default=None,
                   help="the probe's velocity at release where it is known (an injection pipe's exit), m/s, "
                        "inertial (default: the model's flow there, with the settings' small slip)")
    p.add_argument("--release-velocity-sigma", type=float, default=0.1,
                   help="1-sigma per axis of --release-velocity, m/s (default 0.1)")
    p.add_argument("--recovery", nargs=3, type=float, metavar=("X", "Y", "Z"), default=None,
                   help="recovery point, m, at --recovery-time")
    p.add_argument("--recovery-time", type=float, default=None, help="s (default: the last sample)")
    p.add_argument("--recovery-sigma", type=float, default=0.1, help="1-sigma of the recovery point, m")
    p.add_argument("--fixes", default=None, metavar="FIXES.csv",
                   help="waypoints where the probe is known to have been: a CSV with columns time_s, x_m, y_m, z_m, "
                        "sigma_m (recording clock; docs/reconstruction.md)")
    p.add_argument("--field-time-offset", type=float, default=None,
                   help="the field's clock at recording time 0, s (runner phase of a rotating field); "
                        "default: the recording's truth_start_time_s metadata, else 0")
    p.add_argument("--settings", default=None, metavar="FILTER.toml",
                   help="filter settings: a [filter] table of FilterSettings fields (SI; docs/reconstruction.md, "
                        "Settings); the options below override it")
    p.add_argument("--epoch-samples", type=int, default=None, help="IMU samples per filter epoch")
    p.add_argument("--no-magnetometer", action="store_true", help="do not use the magnetometer")
    p.add_argument("--hard-iron-period", type=float, default=None, metavar="S",
                   help="seconds before the release searched for the probe turning, which gives the magnetometer's "
                        f"hard iron (default {FilterSettings.hard_iron_period_s:g}; 0: not used)")
    p.add_argument("--no-impacts", action="store_true", help="do not inflate process noise at detected events")
    p.add_argument("--no-strike-impulses", action="store_true",
                   help="do not predict strikes' velocity changes from the contact law (the field's solids are not "
                        "the real ones)")
    p.add_argument("--restitution", type=float, default=None,
                   help="coefficient of restitution of the probe on the field's solids (default 0.5, the tracker's)")
    p.add_argument("--friction", type=float, default=None,
                   help="Coulomb friction coefficient of the probe on the field's solids (default 0.3)")
    p.add_argument("--model-error-scales", type=float, nargs="+", default=None, metavar="S",
                   help="candidate multipliers of the model-error and flow-error sigmas; the likeliest over the "
                        "first 30 s whose smoothed disturbance stays within its sigma is used (default: "
                        f"{' '.join(f'{s:g}' for s in FilterSettings.model_error_scales)}; 1 alone: no choice; "
                        "docs/reconstruction.md)")
    p.add_argument("--truth", default=None, help="truth.csv (docs/reconstruction.md) for metrics.json")
    p.add_argument("--sensitivity", type=int, default=0, metavar="N",
                   help="re-run N times with the tuning settings perturbed by --sensitivity-sd and report how far "
                        "the smoothed track moves (default 0: not run)")
    p.add_argument("--sensitivity-sd", type=float, default=0.01,
                   help="relative 1-sigma of each perturbed setting (default 0.01)")
    p.add_argument("--seed", type=int, default=0, help="seed of the perturbations (default 0)")
    p.add_argument("--out", required=True, help="output directory")
    p.set_defaults(func=run_reconstruct)


def _impacts(recording):
    from ..events.detect import detect_events

    return [(e.t_start, e.t_end) for e in detect_events(recording) if e.kind in ("strike", "scrape")]


def run_reconstruct(args) -> int:
    from ..errors import InputError
    from ..estimation import PositionFix, read_truth_csv, reconstruct
    from ..estimation.fixes import read_position_fixes
    from ..estimation.metrics import to_json
    from ..fields.native import field_from_file
    from ..sensors.recording import read_recording
    from ..sensors.summary import hold_before_release

    if args.sensitivity < 0:
        raise InputError(f"--sensitivity must be >= 0, got {args.sensitivity}")
    if not args.sensitivity_sd > 0:
        raise InputError(f"--sensitivity-sd must be > 0, got {args.sensitivity_sd}")
    if args.release_velocity is not None and not all(math.isfinite(v) for v in args.release_velocity):
        raise InputError(f"--release-velocity must be 3 finite numbers (m/s), got {args.release_velocity}")
    if not (math.isfinite(args.release_velocity_sigma) and args.release_velocity_sigma > 0):
        raise InputError(f"--release-velocity-sigma must be > 0 (m/s), got {args.release_velocity_sigma}")
    recording = read_recording(args.recording)
    release_time = args.release_time
    if release_time is None:
        hold = hold_before_release(recording)
        if hold is not None:
            release_time = hold.t_end
            print(f"released at {release_time:.4f} s, the end of the hold {hold.t_start:.3f}-{hold.t_end:.3f} s; "
                  "if the probe was carried from there to --release (an injection pipe), give --release-time")
    field = field_from_file(args.field)
    options = {}
    if args.no_strike_impulses:
        options["strike_impulses"] = False
    if args.restitution is not None:
        options["contact_restitution"] = args.restitution
    if args.friction is not None:
        options["contact_friction"] = args.friction
    if args.epoch_samples is not None:
        options["epoch_samples"] = args.epoch_samples
        options["jacobian_samples"] = math.gcd(args.epoch_samples, 8)
    if args.no_magnetometer:
        options["use_magnetometer"] = False
    if args.hard_iron_period is not None:
        options["hard_iron_period_s"] = args.hard_iron_period
    if args.model_error_scales is not None:
        options["model_error_scales"] = tuple(args.model_error_scales)
    if args.settings:
        settings = read_filter_settings(args.settings, **options)
    else:
        settings = FilterSettings(**options)
    offset = args.field_time_offset
    if offset is None:
        offset = float(recording.metadata.get("truth_start_time_s", 0.0))
    recovery = None
    if args.recovery is not None:
        t = float(recording.time_s[-1]) if args.recovery_time is None else args.recovery_time
        recovery = PositionFix(time_s=t, position=tuple(args.recovery), sigma_m=args.recovery_sigma)
    waypoints = read_position_fixes(args.fixes) if args.fixes else ()
    truth = read_truth_csv(args.truth) if args.truth else None
    impacts = [] if args.no_impacts else _impacts(recording)

    def run(settings, baselines=True):
        return reconstruct(recording, field, tuple(args.release), settings=settings, release_time=release_time,
                           recovery=recovery, waypoints=waypoints, release_sigma_m=args.release_sigma,
                           release_velocity=args.release_velocity,
                           release_velocity_sigma_m_s=args.release_velocity_sigma, impacts=impacts,
                           field_time_offset=offset, baselines=baselines)

    result = run(settings)
    spread = None
    if args.sensitivity:
        from ..estimation.sensitivity import sensitivity

        spread = sensitivity(result, lambda s: run(s, baselines=False), args.sensitivity, args.sensitivity_sd,
                             args.seed)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    write_trajectory_csv(result.smoothed, out / "trajectory.csv")
    to_json(result.diagnostics.as_dict(), out / "diagnostics.json")
    # the reported run's settings (the chosen model error's, or a branch re-run's perturbed ones),
    # as a file --settings reads back
    write_filter_settings(result.settings, out / "settings.toml")
    d = result.diagnostics
    print(f"{args.recording}: {d.epochs_completed}/{d.epochs} epochs, "
          f"rejected {sum(d.rejected.values())} measurement groups; wrote {out / 'trajectory.csv'}")
    if d.model_error_selection is not None:
        tried = ", ".join(f"{c['scale']:g}" + ("" if c["consistent"] else " (its own disturbance above its sigma)")
                          for c in d.model_error_selection["candidates"])
        print(f"model error x {d.model_error_selection['chosen_scale']:g} (model_error_accel_sd, flow_error_sd): "
              f"the likeliest of {tried}")
    if d.hard_iron is not None:
        h = d.hard_iron
        print("magnetometer hard iron from the turning before release "
              f"({h['t_start']:.2f}-{h['t_end']:.2f} s, {h['blocks']} directions): "
              f"({', '.join(f'{v:.2f}' for v in h['bias_ut'])}) +- ({', '.join(f'{v:.2f}' for v in h['bias_sd_ut'])}) uT")
    if d.branch_spread is not None:
        b = d.branch_spread
        print(f"{b['discrete_choices']} discrete choice(s) (strike hypotheses, re-alignments): re-run {b['runs']} times "
              f"with the tuning perturbed by {100 * b['relative_sd']:g} %, "
              + (("the nominal run is the likeliest" if b["chosen_run"] == 0 else
                  f"re-run {b['chosen_run']} is the likeliest (log-likelihood +{b['log_likelihood_gain']:.1f}) and reported")
                 + f"; the others move it by {b['position_spread_median_m']:.3f} m and "
                 f"{b['attitude_spread_median_deg']:.2f} deg (medians), included in trajectory.csv's sigmas"
                 if b["folded"] else f"not folded: {b['reason']}"))
    if d.strike_impulse_error is not None:
        tried = ", ".join(f"{c['error']} {c['log_likelihood']:.1f}" + (" (diverged)" if c["diverged"] else "")
                          for c in d.strike_impulse_error["candidates"])
        print(f"strike impulses: the contact law's error taken as {d.strike_impulse_error['chosen']}, "
              f"the likelier (log-likelihoods: {tried})")
    for item in d.divergence:
        print(f"warning: divergence {item['t_start']:.2f}-{item['t_end']:.2f} s: {item['reason']}")
    if spread is not None:
        summary = spread.summary()
        to_json(summary, out / "sensitivity.json")
        write_sensitivity_csv(spread, out / "sensitivity.csv")
        print(f"sensitivity ({spread.runs} runs, settings perturbed by {100 * spread.relative_sd:g} %): the track "
              f"moves by {summary['position_spread_median_m']:.3f} m and {summary['attitude_spread_median_deg']:.2f} "
              f"deg (medians)")
        if summary["flagged"]:
            folded = (d.branch_spread or {}).get("folded", False)
            print(f"warning: at {100 * summary['position_spread_beyond_sigma_fraction']:.0f} % of epochs the "
                  "perturbed runs move the position by more than its own 1-sigma: "
                  + ("the passage's result turns on its tuning (trajectory.csv's sigmas include the spread of "
                     f"{d.branch_spread['runs']} such runs, diagnostics.json branch_spread)" if folded else
                     "the covariance understates this passage's uncertainty"))
    if truth is not None:
        metrics = evaluate(result, truth)
        to_json(metrics, out / "metrics.json")
        s = metrics["smoothed"]
        print(f"smoothed: position RMSE {s['position_rmse_m']:.3f} m, attitude RMSE {s['attitude_rmse_deg']:.2f} deg, "
              f"within 2 sigma {100 * s['within_2sigma_all']:.1f} %, NEES {s['nees_mean']:.1f} (9 expected)")
    return 0
