"""Position fixes (waypoints): compared at their own time, validated, read from CSV, on the CLI."""

import json
from pathlib import Path

import numpy as np
import pytest

from sensorfish.cli.main import main
from sensorfish.errors import InputError
from sensorfish.estimation import PositionFix, reconstruct
from sensorfish.estimation.fixes import read_position_fixes
from sensorfish.estimation.synthetic import perturbed_field, synthetic_deployment
from sensorfish.fields.native import load_field
from sensorfish.sensors.recording import write_recording_hdf5

REPO = Path(__file__).resolve().parents[2]
KAPLAN = REPO / "cfd_fields" / "kaplan.h5"
RELEASE = (2.5 * np.cos(2.0), 2.5 * np.sin(2.0), -6.8)  # a path between the runner blades
SAMPLES_AFTER_EPOCH = 14  # of the 32 in an epoch: the fix 6.8 ms after the epoch's end


@pytest.fixture(scope="module")
def passage():
    """One second of a Kaplan passage through a field 0.2 m/s RMS off the model's (8 m scale)."""
    kaplan = load_field(KAPLAN)
    truth_field = perturbed_field(kaplan, 0.2, 8.0, 2).to_flow_field()
    return synthetic_deployment(truth_field, kaplan.to_flow_field(), RELEASE, 1.0, seed=5, field_pressure=True)


def _waypoint(dep, epoch, sigma_m):
    """A fix at the truth's position ``SAMPLES_AFTER_EPOCH`` samples after epoch ``epoch``'s end."""
    i = 32 * epoch + SAMPLES_AFTER_EPOCH
    time_s = float(dep.recording.time_s[i])
    j = int(np.argmin(np.abs(dep.truth.time_s - time_s)))
    assert abs(dep.truth.time_s[j] - time_s) < 1e-9
    return PositionFix(time_s=time_s, position=tuple(dep.truth.position[j]), sigma_m=sigma_m)


def test_a_waypoint_between_epochs_is_compared_at_its_own_time(passage):
    """A tight fix 6.8 ms after an epoch, where the probe moves ~6 cm in that time: the smoothed
    track carried from the epoch to the fix's time by its own velocity meets the fix to the fix's
    sigma and the second-order term (a tau^2 / 2, ~2 mm at 100 m/s^2); the epoch's position itself
    stays the probe's there, not the fix's (which a fix applied at the nearest epoch would give)."""
    dep = passage
    epoch = 30
    fix = _waypoint(dep, epoch, 0.003)
    rec = reconstruct(dep.recording, dep.model_field, dep.release, waypoints=[fix])
    s = rec.smoothed
    k = int(np.argmin(np.abs(s.time_s - fix.time_s)))
    tau = fix.time_s - s.time_s[k]
    assert 0.006 < tau < 0.007
    velocity = s.velocity_inertial()[k]
    travel = np.linalg.norm(velocity) * tau
    assert travel > 0.03  # the test is only as sharp as the probe is fast
    carried = s.position[k] + tau * velocity
    assert np.linalg.norm(carried - np.asarray(fix.position)) < 0.008
    truth_k = dep.truth.position[int(np.argmin(np.abs(dep.truth.time_s - s.time_s[k])))]
    assert np.linalg.norm(s.position[k] - truth_k) < 0.01
    assert np.linalg.norm(s.position[k] - np.asarray(fix.position)) > 0.6 * travel
    # the fix is a measurement: the position's sigma there is held to about the fix's own
    sigma_k = np.sqrt(np.diag(s.covariance9[k][:3, :3]))
    assert np.all(sigma_k < 0.006)
    assert rec.diagnostics.accepted["position_fix"] == 1


def test_a_waypoint_reduces_the_error_the_flow_error_leaves(passage):
    """The CFD error (0.2 m/s) leaves the model-aided track centimetres off; a 2 cm fix halfway
    through is information the smoother carries both ways, so the whole track improves."""
    dep = passage
    without = reconstruct(dep.recording, dep.model_field, dep.release, baselines=False)
    with_fix = reconstruct(dep.recording, dep.model_field, dep.release, waypoints=[_waypoint(dep, 30, 0.02)],
                           baselines=False)

    def rmse(track):
        truth = np.array([dep.truth.position[int(np.argmin(np.abs(dep.truth.time_s - t)))] for t in track.time_s])
        return float(np.sqrt(np.mean(np.sum((track.position - truth) ** 2, axis=1))))

    assert rmse(with_fix.smoothed) < rmse(without.smoothed)


@pytest.mark.parametrize("fix, message", [
    (PositionFix(time_s=-0.1, position=(0.0, 0.0, 0.0), sigma_m=0.1), "outside the reconstructed span"),
    (PositionFix(time_s=5.0, position=(0.0, 0.0, 0.0), sigma_m=0.1), "outside the reconstructed span"),
    (PositionFix(time_s=0.5, position=(0.0, 0.0, 0.0), sigma_m=0.0), "sigma must be a positive"),
    (PositionFix(time_s=0.5, position=(0.0, np.nan, 0.0), sigma_m=0.1), "3 finite numbers"),
], ids=["before-release", "after-end", "zero-sigma", "nan-position"])
def test_bad_waypoints_are_input_errors_naming_the_fix(passage, fix, message):
    dep = passage
    good = _waypoint(dep, 10, 0.05)
    with pytest.raises(InputError, match=f"waypoint 2: .*{message}"):
        reconstruct(dep.recording, dep.model_field, dep.release, waypoints=[good, fix], baselines=False)


def test_fixes_csv_round_trip_and_errors(tmp_path):
    path = tmp_path / "fixes.csv"
    path.write_text("# surveyed waypoints\nsigma_m,time_s,x_m,y_m,z_m,note\n0.05,1.25,1.0,-2.0,3.5,gate\n"
                    "\n0.1,2.5,1.5,-2.5,4.0,\n")
    fixes = read_position_fixes(path)
    assert fixes == (PositionFix(1.25, (1.0, -2.0, 3.5), 0.05), PositionFix(2.5, (1.5, -2.5, 4.0), 0.1))
    cases = {
        "time_s,x_m,y_m,z_m\n1,2,3,4\n": "line 1: missing column.*sigma_m",
        "time_s,x_m,y_m,z_m,sigma_m\n1,2,3,4,0.1\n# a comment\n2,2,three,4,0.1\n": "line 4, column y_m: 'three'",
        "time_s,x_m,y_m,z_m,sigma_m\n1,2,3,4\n": "line 2, column sigma_m",
        "time_s,x_m,y_m,z_m,sigma_m\n1,2,3,4,-0.1\n": "line 2, column sigma_m: must be > 0",
        "time_s,x_m,y_m,z_m,sigma_m\n1,2,inf,4,0.1\n": "line 2, column y_m",
        "time_s,x_m,y_m,z_m,sigma_m\n": "no fixes",
        "": "empty",
    }
    for text, message in cases.items():
        bad = tmp_path / "bad.csv"
        bad.write_text(text)
        with pytest.raises(InputError, match=message):
            read_position_fixes(bad)
    with pytest.raises(InputError, match="not found"):
        read_position_fixes(tmp_path / "missing.csv")


def test_cli_takes_waypoints_from_a_file_and_refuses_a_bad_one(tmp_path, passage, capsys):
    dep = passage
    recording = tmp_path / "rec.h5"
    write_recording_hdf5(dep.recording, recording)
    fix = _waypoint(dep, 30, 0.01)
    fixes = tmp_path / "fixes.csv"
    fixes.write_text("time_s,x_m,y_m,z_m,sigma_m\n" + ",".join(repr(float(v)) for v in (fix.time_s, *fix.position, 0.01))
                     + "\n")
    out = tmp_path / "out"
    args = ["reconstruct", str(recording), "--field", str(KAPLAN), "--release", *map(str, dep.release),
            "--fixes", str(fixes), "--out", str(out)]
    assert main(args) == 0
    diagnostics = json.loads((out / "diagnostics.json").read_text())
    assert diagnostics["accepted"]["position_fix"] == 1
    fixes.write_text("time_s,x_m,y_m,z_m,sigma_m\n0.5,1,2,3,0.1\n9.0,1,2,3,0.1\n")
    out_bad = tmp_path / "out_bad"
    assert main(args[:-1] + [str(out_bad)]) != 0
    assert "waypoint 2" in capsys.readouterr().err
    assert not out_bad.exists()
