"""Strike passages as an ensemble: the strike impulses from the contact law against none.

One strike passage is one draw (single passages move 2-10x with any change, RESULTS.md round 8),
so the strike impulses (reconstruction._StrikeImpulses) are judged on several. Reduced form: the
first six strike passages of `kaplan_strike` among releases 0-14 (1, 2, 10, 11, 12, 14; the others
miss the blades or leave the domain otherwise), recorded as field_data is (seed 3). The impulses
are judged alone, without the perturbed re-runs of a discrete choice (``branch_runs=0``: they
choose among the branches the impulses open, a separate mechanism with its own tests, and cost
four times the run): measured medians 0.209 m with the impulses and 0.704 m without, better on
five of six (round 30; before the tailrace spun down 0.262 against 0.781 m, also five).
SENSORFISH_FULL=1 runs releases 0-59 (the strike bench's `kaplan_strike` part: 23 passages,
measured 0.317 against 0.717 m, better on 18, round 9).
"""

import copy
import dataclasses
import os

import numpy as np
import pytest

from pathlib import Path

from sensorfish.estimation import FilterSettings, read_truth_csv, reconstruct
from sensorfish.estimation.metrics import accuracy
from sensorfish.events.detect import detect_events
from sensorfish.fields.native import load_field
from sensorfish.scenario import load_scenario
from sensorfish.sensors.deployment import synthesise_deployment, write_deployment
from sensorfish.sensors.recording import read_recording

REPO = Path(__file__).resolve().parents[2]
FULL = os.environ.get("SENSORFISH_FULL") == "1"
RELEASES = range(60) if FULL else (1, 2, 10, 11, 12, 14)


def _passages():
    scenario = load_scenario(REPO / "field_data" / "scenarios" / "kaplan_strike.toml")
    for release in RELEASES:
        raw = copy.deepcopy(scenario.raw)
        raw["deployment"]["release"] = release
        deployment = synthesise_deployment(dataclasses.replace(scenario, raw=raw), seed=3)
        kinds = set(deployment.truth_events["kind"]) if len(deployment.truth_events) else set()
        if deployment.status == "exited" and kinds & {"strike", "scrape"}:
            yield release, deployment


@pytest.mark.slow
def test_strike_impulses_halve_the_position_error_over_strike_passages(tmp_path):
    field = load_field(REPO / "cfd_fields" / "kaplan.h5").to_flow_field()
    errors = {True: [], False: []}
    released = []
    for release, deployment in _passages():
        released.append(release)
        folder = tmp_path / f"release_{release}"
        write_deployment(deployment, folder)
        recording = read_recording(folder / "recording.h5")
        truth = read_truth_csv(folder / "truth.csv")
        start = int(np.searchsorted(truth.time_s, 1.0))
        impacts = [(e.t_start, e.t_end) for e in detect_events(recording) if e.kind in ("strike", "scrape")]
        for on in (True, False):
            rec = reconstruct(recording, field, truth.position[start], release_time=1.0, field_time_offset=-1.0,
                              impacts=impacts, baselines=False,
                              settings=FilterSettings(strike_impulses=on, branch_runs=0))
            s = rec.smoothed
            errors[on].append(accuracy(s.time_s, s.position, s.quaternion, s.velocity_inertial(),
                                       truth)["position_rmse_m"])
    if not FULL:
        assert released == [1, 2, 10, 11, 12, 14]
    with_impulses, without = np.array(errors[True]), np.array(errors[False])
    assert np.median(with_impulses) < 0.5 * np.median(without)
    assert np.mean(with_impulses < without) >= 0.75
