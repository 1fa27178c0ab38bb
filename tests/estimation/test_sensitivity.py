"""The reconstruction's sensitivity to its tuning (sensorfish.estimation.sensitivity).

A passage without strikes must barely move when the tuning moves by 1 %; the bundled scrape,
whose strike hypothesis test sits on a near tie (benchmarks/RESULTS.md, round 24; the wall
scrape's did before, round 15), must be seen to move by more than its own 1-sigma.
"""

import json
from dataclasses import fields
from pathlib import Path

import numpy as np
import pytest

from sensorfish.cli.main import main
from sensorfish.estimation import FilterSettings, read_truth_csv, reconstruct
from sensorfish.estimation.sensitivity import PERTURBED, perturbed_settings, sensitivity
from sensorfish.events.detect import detect_events
from sensorfish.fields.native import load_field
from sensorfish.sensors.recording import read_recording

REPO = Path(__file__).resolve().parents[2]
KAPLAN = REPO / "cfd_fields" / "kaplan.h5"


def test_perturbed_settings_move_the_tuning_only_and_repeat_for_a_seed():
    base = FilterSettings()
    a = perturbed_settings(base, 0.05, np.random.default_rng(7))
    b = perturbed_settings(base, 0.05, np.random.default_rng(7))
    assert a == b
    assert perturbed_settings(base, 0.0, np.random.default_rng(7)) == base
    for f in fields(FilterSettings):
        before, after = getattr(base, f.name), getattr(a, f.name)
        if f.name in PERTURBED:
            assert after != before and 0.7 < after / before < 1.3  # 5 % sd: within 7 sigma
        else:
            assert after == before
    with pytest.raises(ValueError, match="relative_sd"):
        perturbed_settings(base, -0.1, np.random.default_rng(0))


def _spread(name):
    recording = read_recording(REPO / "field_data" / name / "recording.h5")
    truth = read_truth_csv(REPO / "field_data" / name / "truth.csv")
    field = load_field(KAPLAN).to_flow_field()
    release = truth.position[np.searchsorted(truth.time_s, 1.0)]
    impacts = [(e.t_start, e.t_end) for e in detect_events(recording) if e.kind in ("strike", "scrape")]

    def run(settings, baselines=True):
        return reconstruct(recording, field, release, release_time=1.0, field_time_offset=-1.0, impacts=impacts,
                           settings=settings, baselines=baselines)

    # one branch's own covariance, as reconstruct reports it where it folds no spread
    return sensitivity(run(FilterSettings(branch_runs=0)), lambda s: run(s, False), runs=3, relative_sd=0.01, seed=0)


def test_a_passage_without_strikes_stays_inside_its_own_sigma():
    spread = _spread("kaplan_clean")
    summary = spread.summary()
    assert summary["position_spread_beyond_sigma_fraction"] == 0.0
    assert summary["attitude_spread_max_deg"] < 0.5
    assert not summary["flagged"]
    assert spread.position_spread_m.shape == spread.time_s.shape


def test_a_near_tie_in_the_strike_test_is_shown_as_spread():
    """Measured: 71 % of epochs moved beyond the position's sigma, the attitude by up to 0.59 deg
    (round 30; 73 % and 0.73 deg on the recording of round 24; at the quarter model error, before
    the sixteenth was a candidate, 81 % and 6.0)."""
    summary = _spread("kaplan_scrape").summary()
    assert summary["attitude_spread_max_deg"] > 0.4
    assert summary["position_spread_beyond_sigma_fraction"] > 0.5
    assert summary["flagged"]


def test_cli_writes_the_sensitivity_reproducibly(tmp_path, capsys):
    recording = REPO / "field_data" / "kaplan_clean" / "recording.h5"
    truth = read_truth_csv(REPO / "field_data" / "kaplan_clean" / "truth.csv")
    release = truth.position[np.searchsorted(truth.time_s, 1.0)]
    written = []
    for out in (tmp_path / "a", tmp_path / "b"):
        code = main(["reconstruct", str(recording), "--field", str(KAPLAN), "--release", *map(str, release),
                     "--release-time", "1.0", "--field-time-offset", "-1.0", "--sensitivity", "2", "--seed", "3",
                     "--out", str(out)])
        assert code == 0
        written.append(((out / "sensitivity.json").read_text(), (out / "sensitivity.csv").read_text()))
    assert written[0] == written[1]
    summary = json.loads(written[0][0])
    assert summary["runs"] == 2 and summary["seed"] == 3
    assert "sensitivity (2 runs" in capsys.readouterr().out


def test_cli_rejects_a_negative_run_count(tmp_path, capsys):
    recording = REPO / "field_data" / "kaplan_clean" / "recording.h5"
    out = tmp_path / "o"
    code = main(["reconstruct", str(recording), "--field", str(KAPLAN), "--release", "0", "0", "0",
                 "--sensitivity", "-1", "--out", str(out)])
    assert code == 2
    assert "--sensitivity" in capsys.readouterr().err
    assert not out.exists()
