import os
from pathlib import Path

import pytest

REFERENCE_DATA = Path(__file__).resolve().parents[2] / "shared" / "reference" / "data"
REPO = Path(__file__).resolve().parents[1]
FULL = os.environ.get("SENSORFISH_FULL") == "1"


def reference_csv(name):
    """A reference table from shared/reference/data (CI has shared/ beside the clone)."""
    import pandas as pd

    path = REFERENCE_DATA / name
    if not path.exists():
        pytest.fail(f"reference table {path} is missing: shared/ must sit beside the repository")
    return pd.read_csv(path, comment="#")


@pytest.fixture(scope="session")
def field_data_passage():
    """``field_data_passage(name)`` -> ``(run, truth)``: ``run(settings)`` reconstructs the bundled
    Kaplan deployment ``name`` as the CLI does (released 1.0 s in, after the pipe hold, at the
    truth's position there; impacts from event detection; no baselines). A reconstruction is
    deterministic, so each (deployment, settings) is run once for the whole session: several test
    modules read the strike deployments at the same settings."""
    from functools import lru_cache

    import numpy as np

    from sensorfish.estimation import read_truth_csv, reconstruct
    from sensorfish.events.detect import detect_events
    from sensorfish.fields.native import load_field
    from sensorfish.sensors.recording import read_recording

    field = load_field(REPO / "cfd_fields" / "kaplan.h5").to_flow_field()

    @lru_cache(maxsize=None)
    def make(name):
        recording = read_recording(REPO / "field_data" / name / "recording.h5")
        truth = read_truth_csv(REPO / "field_data" / name / "truth.csv")
        release = truth.position[np.searchsorted(truth.time_s, 1.0)]
        impacts = [(e.t_start, e.t_end) for e in detect_events(recording) if e.kind in ("strike", "scrape")]

        @lru_cache(maxsize=None)
        def run(settings):
            return reconstruct(recording, field, release, release_time=1.0, field_time_offset=-1.0, impacts=impacts,
                               settings=settings, baselines=False)

        return run, truth

    return make
