"""How discontinuous the model's acceleration is along the field_data truths (a diagnostic, issue 6).

    python benchmarks/acceleration_jumps.py --json

The gridded fields are trilinear in velocity, so the velocity gradient, and with it the flow
acceleration ``(grad V) V`` that the Froude-Krylov and added-mass forces read, is continuous
inside a cell and jumps across its faces (each derivative is constant along its own axis). The
tracker makes the truths with that field (``kaplan_cfd_error``'s with its error added) and the
filter predicts the accelerometer with it, so both see the jumps; but where the filter's
position is off by a few centimetres it crosses a face at another time than the truth did, and
the epoch's innovation then holds a piece of the jump that no state explains
(benchmarks/RESULTS.md, round 23). This script measures the jumps: for each Kaplan deployment
of ``field_data/``, the inertial acceleration the filter's model gives at the truth's states
(``navigation.model_acceleration_along``), and its changes between consecutive truth samples
(0.5 ms) away from the truth's strikes and scrapes.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import pandas as pd

REPO = Path(__file__).resolve().parents[1]
# the field_data recordings start with a 1 s pipe hold; the field's clock starts at the release
RELEASE_S = 1.0
DEPLOYMENTS = ("kaplan_clean", "kaplan_cfd_error", "kaplan_strike", "kaplan_scrape", "kaplan_wall_scrape",
               "kaplan_strikes_saturated")


def jumps(name, field, model, threshold):
    from sensorfish.estimation import read_truth_csv
    from sensorfish.estimation.navigation import model_acceleration_along

    folder = REPO / "field_data" / name
    truth = read_truth_csv(folder / "truth.csv")
    events = pd.read_csv(folder / "truth_events.csv", comment="#")
    released = truth.time_s >= RELEASE_S  # as the filter starts
    acceleration = model_acceleration_along(truth.time_s, truth.position, truth.quaternion, truth.velocity_body,
                                            truth.omega_body, model, field, -RELEASE_S)
    step = np.linalg.norm(np.diff(acceleration, axis=0), axis=1)
    # both ends of a step after the release (the last held sample's model is not the flow's)
    keep = released[:-1] & released[1:] & np.isfinite(step)
    for _, event in events.iterrows():
        if event["kind"] in ("strike", "scrape"):
            keep &= ~((truth.time_s[1:] > event["t_start"] - 0.003) & (truth.time_s[1:] < event["t_end"] + 0.003))
    in_field_s = float(np.sum(np.diff(truth.time_s)[keep]))
    return {"deployment": name, "seconds_in_field": in_field_s,
            f"jumps_above_{threshold:g}_m_s2": int(np.sum(step[keep] > threshold)),
            "largest_jump_m_s2": float(np.max(step[keep])) if keep.any() else float("nan"),
            "median_step_m_s2": float(np.median(step[keep])) if keep.any() else float("nan")}


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--threshold", type=float, default=20.0, help="m/s^2 between consecutive truth samples")
    args = parser.parse_args(argv)
    from sensorfish.fields.native import load_field
    from sensorfish.physics.body import Fluid, body_model, sensor_fish

    field = load_field(REPO / "cfd_fields" / "kaplan.h5").to_flow_field()
    model = body_model(sensor_fish(), Fluid())
    rows = [jumps(name, field, model, args.threshold) for name in DEPLOYMENTS]
    if args.json:
        print(json.dumps(rows, indent=1))
    else:
        for row in rows:
            print(row)


if __name__ == "__main__":
    main()
