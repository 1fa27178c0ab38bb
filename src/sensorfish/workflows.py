"""End-to-end workflows composed from the layers below (the CLI is a thin layer over these).

``run_demo`` is the main job on bundled data, what ``sensorfish demo`` runs:

1. the sample Kaplan field (``cfd_fields/kaplan.h5`` in a source checkout; generated with
   :func:`sensorfish.fields.synthetic.kaplan` when the package was installed without it);
2. a tracker study: a few hundred Sensor Fish released in the intake and tracked in 6 DOF
   through the rotating runner into the draft tube, with blade and wall contact;
3. one synthetic deployment (tracked device + instrument model, with the time in the release
   pipe and the tailrace) with its ground truth;
4. event detection on the recording, scored against the true contacts;
5. its reconstruction by the model-aided EKF and RTS smoother (scored against the truth),
   and the detected events located in the CFD geometry (position, 1-sigma ellipsoid,
   nearest solid);
6. the HTML report: the study (event proportions with intervals beside the analytic
   blade-strike models, exposure distributions), the deployment's time series, events and
   reconstructed path over the geometry.

Every step writes its files under the output directory with the scenario files that
reproduce it through the CLI (``study.toml``, ``deployment.toml``).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Callable

from .io_utils import atomic_path

DEMO_RELEASES = 200
KAPLAN_FIELD = "kaplan.h5"


@dataclass(frozen=True)
class DemoResult:
    out_dir: Path
    field_path: Path
    study_dir: Path
    deployment_dir: Path
    reconstruction_dir: Path
    events_json: Path
    report_html: Path
    n_releases: int
    n_events: int
    reconstruction_metrics: dict


def bundled_field_path(name: str = KAPLAN_FIELD) -> Path | None:
    """A sample field shipped in ``cfd_fields/`` of a source checkout, or None."""
    path = Path(__file__).resolve().parents[2] / "cfd_fields" / name
    return path if path.is_file() else None


def _scenario_from_template(template: str, field_path: Path, out: Path) -> Path:
    text = (resources.files("sensorfish") / "data" / "demo" / template).read_text()
    with atomic_path(out, suffix=".toml") as tmp:
        tmp.write_text(text.replace("@FIELD@", field_path.resolve().as_posix()))
    return out


def tracker_run_study(run_dir, *, confidence: float = 0.95):
    """(study, summary, events) of a finished tracker run, with the analytic strike models
    where the run's field records its turbine geometry (the sample fields do)."""
    from .events.study import TurbineOperatingPoint, tracker_study
    from .fields.native import load_field
    from .tracking.output import read_run

    manifest, summary, events = read_run(run_dir)
    turbine, body_length = None, None
    scenario_path = Path(manifest.get("scenario", ""))
    if scenario_path.is_file():
        from .scenario import load_scenario

        scenario = load_scenario(scenario_path)
        body_length = scenario.body.length
        if scenario.field_description.get("kind") == "file":
            field_path = (scenario_path.parent / scenario.field_description["path"]).resolve()
            turbine = TurbineOperatingPoint.from_provenance(load_field(field_path).provenance)
    study = tracker_study(Path(run_dir).name, summary, events, turbine=turbine, body_length_m=body_length,
                          confidence=confidence)
    return study, summary, events


def run_demo(out_dir, seed: int = 0, releases: int = DEMO_RELEASES,
             progress: Callable[[str], None] = print) -> DemoResult:
    """The main job on bundled data (see the module docstring); returns the output paths."""
    from .estimation.output import evaluate, write_trajectory_csv
    from .estimation import read_truth_csv as read_truth_trajectory
    from .estimation import reconstruct
    from .estimation.metrics import to_json
    from .events import detect_events
    from .events.scoring import read_truth_csv as read_truth_events
    from .events.locate import Trajectory, locate_events
    from .events.scoring import score_events
    from .fields.native import load_field, save_field
    from .report import ReportPassage, write_report
    from .scenario import load_scenario
    from .sensors.deployment import deployment_spec, synthesise_deployment, write_deployment
    from .tracking import track_run

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)

    field_path = bundled_field_path()
    if field_path is None:
        from .fields import synthetic

        field_path = out / KAPLAN_FIELD
        progress(f"[1/6] sample Kaplan field not bundled with this install: generating {field_path} ...")
        save_field(synthetic.kaplan(), field_path)
    else:
        progress(f"[1/6] sample Kaplan field: {field_path} (synthetic; 5 blades, 107 rpm, 200 m^3/s, 20 m head)")
    study_toml = _scenario_from_template("study.toml", field_path, out / "study.toml")
    deployment_toml = _scenario_from_template("deployment.toml", field_path, out / "deployment.toml")

    progress(f"[2/6] tracker study: {releases} Sensor Fish through the runner (6-DOF, RK4, blade and wall "
             "contact; the first run compiles the Numba kernels, about 3 minutes on 2 cores) ...")
    study_dir = out / "study"
    if (study_dir / "run.json").exists():
        progress(f"      {study_dir} holds a run: resuming it")
    track_run(study_toml, releases, study_dir, seed=seed, resume=True, progress=True)
    study, summary, events = tracker_run_study(study_dir)
    strike = study.proportions["strike"]
    progress(f"      {study.releases} releases: {strike.successes} with a strike "
             f"({strike.proportion:.0%}, 95% CI {strike.lower:.0%}-{strike.upper:.0%}) -> {study_dir}")

    progress("[3/6] synthetic deployment: one device tracked and recorded at 2048 Hz by the instrument model ...")
    scenario = load_scenario(deployment_toml)
    spec = deployment_spec(scenario)
    deployment = synthesise_deployment(scenario, seed=seed)
    deployment_dir = out / "deployment"
    paths = write_deployment(deployment, deployment_dir)
    recording = deployment.recording
    progress(f"      {deployment.status}: {len(recording.time_s)} samples ({recording.time_s[-1]:.2f} s), true events "
             f"{deployment.truth_events['kind'].value_counts().to_dict()} -> {deployment_dir}")

    progress("[4/6] event detection on the recording, scored against the true contacts ...")
    detected = detect_events(recording)
    score = score_events(detected, read_truth_events(paths["truth_events"]))
    with atomic_path(out / "score.json") as tmp:
        tmp.write_text(json.dumps(score.to_json_dict(), indent=2, allow_nan=False))
    progress(f"      {len(detected)} event(s); "
             + ", ".join(f"{c.kind} {c.true_positives}/{c.n_true}" for c in score.classes if c.n_true) + " true found")

    progress("[5/6] reconstruction: model-aided EKF + RTS smoother in the CFD field ...")
    truth = read_truth_trajectory(paths["truth"])
    release = tuple(float(v) for v in deployment.truth[["x", "y", "z"]].iloc[0])
    impacts = [(e.t_start, e.t_end) for e in detected if e.kind in ("strike", "scrape")]
    field = load_field(field_path)
    result = reconstruct(recording, field.to_flow_field(), release, release_time=spec.pipe_duration,
                         impacts=impacts, field_time_offset=-spec.pipe_duration)
    reconstruction_dir = out / "reconstruction"
    reconstruction_dir.mkdir(exist_ok=True)
    write_trajectory_csv(result.smoothed, reconstruction_dir / "trajectory.csv")
    metrics = evaluate(result, truth)
    to_json(metrics, reconstruction_dir / "metrics.json")
    smoothed = metrics["smoothed"]
    model = metrics["model_only"]
    # the model-only baseline stops where it meets a solid or leaves the grid: say over how much
    stopped = ("" if result.model_only_status == "ok"
               else f" over its first {model['coverage']:.0%}, then {result.model_only_status}")
    progress(f"      smoothed position RMSE {smoothed['position_rmse_m']:.2f} m (model only "
             f"{model['position_rmse_m']:.2f} m{stopped}), attitude RMSE {smoothed['attitude_rmse_deg']:.1f} deg, "
             f"truth within 2 sigma {smoothed['within_2sigma_all']:.0%} -> {reconstruction_dir}")
    trajectory = Trajectory.from_track(result.smoothed)
    detected = locate_events(detected, trajectory, field, field_time_offset=-spec.pipe_duration, seed=seed)
    events_json = out / "events.json"
    with atomic_path(events_json) as tmp:
        tmp.write_text(json.dumps([event.to_json_dict() for event in detected], indent=2))
    for event in detected:
        if event.kind in ("strike", "scrape") and event.nearest_solid is not None:
            progress(f"      {event.kind} at t = {event.t_peak:.3f} s located at ({event.x_m:.2f}, {event.y_m:.2f}, "
                     f"{event.z_m:.2f}) m, nearest solid {event.nearest_solid} (signed distance of the "
                     f"body origin {100 * event.distance_to_solid_m:.1f} cm) -> {events_json}")

    progress("[6/6] report ...")
    report_html = out / "report.html"
    write_report(report_html, [ReportPassage(name="demo deployment (synthetic)", time_s=recording.time_s,
                                             accel=recording.accel, gyro=recording.gyro,
                                             pressure=recording.pressure, events=detected,
                                             trajectory=trajectory, field=field,
                                             field_time_offset_s=-spec.pipe_duration)],
                 studies=[(study, summary, events)],
                 title="sensorfish demo: Sensor Fish through a sample Kaplan unit (synthetic data)")
    progress(f"      -> {report_html}")
    return DemoResult(out, field_path, study_dir, deployment_dir, reconstruction_dir, events_json, report_html,
                      study.releases, len(detected), metrics)
