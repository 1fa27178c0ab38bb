"""``sensorfish recording info FILE``: duration, rate, channel ranges, saturation and gaps."""

from __future__ import annotations

import json
import math

from ..sensors import units as u
from ..sensors.recording import read_recording
from ..sensors.summary import RecordingSummary, hold_before_release, summarise_recording

# Display units of the summary (the CSV layout's units), by channel prefix.
_DISPLAY = {
    "accel": u.ACCELERATION,
    "gyro": u.ANGULAR_RATE,
    "pressure": u.PRESSURE,
    "temperature": u.TEMPERATURE,
    "mag": u.MAGNETIC_FIELD,
}
_DISPLAY_NAMES = {u.ACCELERATION: "g", u.ANGULAR_RATE: "dps", u.PRESSURE: "kpa", u.TEMPERATURE: "c",
                  u.MAGNETIC_FIELD: "ut"}


def register(subparsers) -> None:
    parser = subparsers.add_parser("recording", help="inspect Sensor Fish recording files")
    actions = parser.add_subparsers(dest="recording_command", metavar="ACTION")
    info = actions.add_parser("info", help="summarise a recording (CSV or HDF5)")
    info.add_argument("file", help="recording file (.csv or .h5)")
    info.add_argument("--calibration", help="calibration TOML for raw ADC-count columns")
    info.add_argument("--json", action="store_true", help="print one JSON object instead of text")
    info.set_defaults(func=run_info)
    parser.set_defaults(func=lambda args: _missing_action(parser))


def _missing_action(parser) -> int:
    parser.print_help()
    return 2


def _finite_or_none(value: float):
    return value if math.isfinite(value) else None


def summary_document(summary: RecordingSummary, path: str) -> dict:
    """The summary in the file layout's display units (g, deg/s, kPa, degC, uT), JSON-ready."""
    channels = {}
    for name, channel_range in summary.ranges.items():
        quantity = _DISPLAY[name.split("_")[0]]
        unit = u.file_unit(quantity)
        label = f"{name}_{_DISPLAY_NAMES[quantity]}"
        channels[label] = {
            "min": _finite_or_none(float(unit.from_si(channel_range.minimum))),
            "max": _finite_or_none(float(unit.from_si(channel_range.maximum))),
            "mean": _finite_or_none(float(unit.from_si(channel_range.mean))),
        }
    return {
        "file": path,
        "device_id": summary.metadata.get("device_id"),
        "synthetic": summary.metadata.get("synthetic", "false") == "true",
        "n_samples": summary.n_samples,
        "duration_s": summary.duration_s,
        "sample_rate_hz": summary.sample_rate_hz,
        "measured_rate_hz": _finite_or_none(summary.measured_rate_hz),
        "channels": channels,
        "saturated_samples": dict(summary.saturated_samples),
        "gaps": {
            "count": summary.gap_count,
            "largest_s": summary.largest_gap_s,
            "missing_time_s": summary.missing_time_s,
            "first": [{"after_time_s": gap.after_time_s, "duration_s": gap.duration_s} for gap in summary.gaps],
        },
        "duplicate_time_samples": summary.duplicate_time_samples,
        "non_monotonic_samples": summary.non_monotonic_samples,
        "nan_samples": summary.nan_samples,
        "steady_spans": [{"t_start_s": span.t_start, "t_end_s": span.t_end} for span in summary.steady_spans],
    }


def run_info(args) -> int:
    rec = read_recording(args.file, calibration=args.calibration)
    summary = summarise_recording(rec)
    document = summary_document(summary, str(args.file))
    if args.json:
        print(json.dumps(document, indent=2))
        return 0
    lines = [
        f"file: {document['file']}",
        f"device: {document['device_id'] or 'unknown'}" + (" (synthetic)" if document["synthetic"] else ""),
        f"samples: {document['n_samples']}  duration: {document['duration_s']:.6g} s  "
        f"rate: {document['sample_rate_hz']:.6g} Hz (measured {_text(document['measured_rate_hz'])} Hz)",
        f"{'channel':<16}{'min':>14}{'max':>14}{'mean':>14}",
    ]
    for name, values in document["channels"].items():
        lines.append(f"{name:<16}" + "".join(f"{_text(values[key]):>14}" for key in ("min", "max", "mean")))
    saturated = document["saturated_samples"]
    lines.append(f"saturated samples: accel {saturated['accel']}, gyro {saturated['gyro']}, "
                 f"pressure {saturated['pressure']}")
    gaps = document["gaps"]
    lines.append(f"gaps: {gaps['count']} (largest {gaps['largest_s']:.6g} s, missing {gaps['missing_time_s']:.6g} s)")
    for gap in gaps["first"]:
        lines.append(f"  after t = {gap['after_time_s']:.6f} s: {gap['duration_s']:.6g} s")
    lines.append(f"duplicate timestamps: {document['duplicate_time_samples']}  "
                 f"non-monotonic: {document['non_monotonic_samples']}  NaN samples: {document['nan_samples']}")
    spans = document["steady_spans"]
    lines.append("steady (no turning, no change of specific force; at rest or drifting uniformly): "
                 + (", ".join(f"{span['t_start_s']:.3f}-{span['t_end_s']:.3f} s" for span in spans) or "none"))
    hold = hold_before_release(rec, summary.steady_spans)
    if hold is not None:
        lines.append(f"  a hold before release ends at {hold.t_end:.3f} s "
                     "(sensorfish reconstruct's default --release-time)")
    print("\n".join(lines))
    return 0


def _text(value) -> str:
    return "n/a" if value is None else f"{value:.6g}"
