"""`sensorfish record`: a synthetic deployment through the sample Kaplan field, and its truth."""

import numpy as np
import pandas as pd
import pytest

from sensorfish.cli.main import main
from sensorfish.sensors.deployment import _spread_impulses
from sensorfish.sensors.recording import read_recording
from tests.conftest import REPO

SCENARIO = f"""
[body]
preset = "sensor_fish"
[field]
kind = "file"
path = "{REPO / 'cfd_fields' / 'kaplan.h5'}"
[run]
duration = 6.0
method = "rk4"
dt = 0.001
output_rate = 100
[release]
region = "annulus"
position = [0.0, 0.0, -5.0]
normal = [0.0, 0.0, 1.0]
inner_radius = 2.2
radius = 3.4
orientation = "random"
velocity = "flow"
[contact]
restitution = 0.5
friction = 0.3
[track]
outlets = [{{ name = "draft_tube", face = "z_max" }}]
[deployment]
pipe_duration = 0.5
tailrace_duration = 0.5
release = {{release}}
"""


def test_impulse_is_spread_into_a_pulse_that_integrates_to_the_jump():
    time = np.arange(0.0, 0.02, 1e-4)
    states = np.zeros((len(time), 13))
    states[:, 6] = 1.0
    states[100:, 7] = 2.0  # a 2 m/s jump in u between rows 99 and 100
    derivatives = np.zeros_like(states)
    contacts = pd.DataFrame({"t_start_s": [time[99]], "t_end_s": [time[100]]})
    spread = _spread_impulses(time, states, derivatives, contacts, contact_duration=1e-3)
    assert np.trapezoid(spread[:, 7], time) == pytest.approx(2.0, rel=1e-12)
    peak_time = time[np.argmax(spread[:, 7])]
    assert abs(peak_time - 0.5 * (time[99] + time[100])) <= 1e-4
    assert np.count_nonzero(spread[:, 7]) <= 11  # about contact_duration wide
    assert np.all(spread[:, 8:] == 0.0)


@pytest.fixture(scope="module")
def deployment(tmp_path_factory):
    out = tmp_path_factory.mktemp("deployment")
    scenario = out / "deployment.toml"
    scenario.write_text(SCENARIO.replace("{release}", "2"))
    assert main(["record", str(scenario), "--out", str(out / "run"), "--seed", "3"]) == 0
    return out / "run"


def test_record_writes_recording_and_truth(deployment):
    recording = read_recording(deployment / "recording.csv")
    assert recording.metadata["synthetic"] == "true"
    assert recording.sample_rate_hz == 2048.0
    truth = pd.read_csv(deployment / "truth.csv", comment="#")
    for column in ("time_s", "x", "y", "z", "e1", "e2", "e3", "e4", "u", "v", "w", "p", "q", "r",
                   "accel_x_g", "pressure_pa", "event"):
        assert column in truth.columns
    # the recording spans pipe hold + passage + tailrace drift
    assert recording.time_s[-1] == pytest.approx(truth["time_s"].iloc[-1], abs=1e-3)
    assert truth["time_s"].iloc[-1] > 1.0 + 1.5
    # the HDF5 copy holds the same samples
    h5 = read_recording(deployment / "recording.h5")
    assert np.allclose(h5.accel, recording.accel, atol=1e-9)


def test_recorded_channels_follow_the_truth(deployment):
    recording = read_recording(deployment / "recording.csv")
    truth = pd.read_csv(deployment / "truth.csv", comment="#")
    # in the release pipe the device is at rest: the accelerometer reads 1 g in total
    still = recording.time_s < 0.4
    magnitude = np.linalg.norm(recording.accel[still], axis=1) / 9.80665
    assert np.median(magnitude) == pytest.approx(1.0, abs=0.05)
    # pressure follows the true absolute pressure (hydrostatic + field) within the sensor's error budget
    true_pressure = np.interp(recording.time_s, truth["time_s"], truth["pressure_pa"])
    assert np.median(np.abs(recording.pressure - true_pressure)) < 5e3


def test_truth_events_show_in_the_recording(deployment):
    events = pd.read_csv(deployment / "truth_events.csv", comment="#")
    recording = read_recording(deployment / "recording.csv")
    assert "pressure_nadir" in set(events["kind"])
    strikes = events[events["kind"] == "strike"]
    assert len(strikes) >= 1, "release 2 of seed 3 strikes a runner blade"
    for _, strike in strikes.iterrows():
        near = np.abs(recording.time_s - strike["t_peak"]) < 3e-3
        peak_g = np.max(np.linalg.norm(recording.accel[near], axis=1)) / 9.80665
        assert peak_g > 20.0


def test_a_scrape_shorter_than_the_detectors_minimum_is_not_expected():
    """The truth rule uses the detector's minimum duration: a 12 ms sliding contact behind the
    strike that opens it is ``too_short`` however rough; from 30 ms on the roughness decides."""
    from types import SimpleNamespace

    from sensorfish.sensors.deployment import SCRAPE_MIN_DURATION_S, _scrape_resolution

    time_s = np.arange(0.0, 0.2, 1.0 / 2048)
    rough = SimpleNamespace(time_s=time_s, highpassed_g=lambda: np.full(time_s.size, 50.0))
    smooth = SimpleNamespace(time_s=time_s, highpassed_g=lambda: np.full(time_s.size, 0.5))
    for duration, reading, expected in ((0.012, rough, "too_short"), (SCRAPE_MIN_DURATION_S + 1e-3, rough, ""),
                                        (0.05, smooth, "too_smooth")):
        row = {"t_start": 0.05, "t_end": 0.05 + duration}
        _scrape_resolution(row, reading)
        assert row["resolution"] == expected and row["resolvable"] == (expected == "")


def test_handling_turns_the_body_in_place_about_x_then_y():
    """``[deployment] handling_turns``: whole turns about body x, then body y, ending at the
    release attitude; the rates are those of the attitudes (their finite differences), start and
    end at zero, and their derivatives are the rates' own."""
    from scipy.spatial.transform import Rotation

    from sensorfish.sensors.deployment import _handling

    rate = 2000.0
    state0 = np.zeros(13)
    state0[0:3] = (1.0, 2.0, -3.0)
    state0[3:7] = Rotation.from_euler("xyz", [10.0, -20.0, 30.0], degrees=True).as_quat()
    state0[7:10] = (5.0, 0.0, 0.0)
    states, derivatives = _handling(state0, 2, rate)
    assert states.shape == (2 * 2 * int(rate), 13)
    assert np.all(states[:, 0:3] == state0[0:3]) and np.all(states[:, 7:10] == 0.0)
    attitudes = Rotation.from_quat(states[:, 3:7])
    # the step from the last row to the release attitude is one sample's turn at rest
    assert (attitudes[-1].inv() * Rotation.from_quat(state0[3:7])).magnitude() < 1e-6
    assert np.allclose(states[[0, -1], 10:13], 0.0, atol=1e-3)
    per_axis = states.shape[0] // 2
    for k in range(2):
        rows = slice(k * per_axis, (k + 1) * per_axis)
        turned = np.sum(states[rows, 10 + k]) / rate
        assert turned == pytest.approx(2 * 2 * np.pi, rel=1e-9)
        assert np.all(states[rows, 10 + (1 - k)] == 0.0) and np.all(states[rows, 12] == 0.0)
    # body rates from the attitudes: the turn between rows over the step, at the midpoint
    steps = (attitudes[:-1].inv() * attitudes[1:]).as_rotvec() * rate
    midpoint = 0.5 * (states[:-1, 10:13] + states[1:, 10:13])
    assert np.max(np.abs(steps - midpoint)) < 1e-6 * np.max(np.abs(midpoint)) + 1e-9
    rate_change = np.diff(states[:, 10:13], axis=0) * rate
    assert np.max(np.abs(rate_change - 0.5 * (derivatives[:-1, 10:13] + derivatives[1:, 10:13]))) < 1e-3


def test_the_tailrace_spins_down_in_a_current_at_the_exit_velocity():
    """``tailrace_duration``: the body leaves the field spinning (30 rad/s about its long axis,
    as after a strike) with no slip. In a uniform current at its exit velocity the water damps the
    spin, which goes on decaying rather than stopping between two samples (the drift before round
    30); the current, having no shear, keeps the body at the exit velocity but for the near
    neutral body's slow rise; and the derivatives are the states' own (the recording's specific
    force is computed from them)."""
    from sensorfish.estimation.metrics import inertial_velocity
    from sensorfish.physics.body import Fluid, sensor_fish
    from sensorfish.physics.rotation import rotation_matrix
    from sensorfish.sensors.deployment import _tailrace

    rate, duration = 2048.0, 2.0
    attitude = np.array([0.9, 0.1, 0.3, 0.2]) / np.linalg.norm([0.9, 0.1, 0.3, 0.2])
    exit_velocity = np.array([3.0, -1.0, 0.5])
    spin = np.array([30.0, 0.5, -0.4])
    exit_state = np.concatenate([[1.0, 2.0, -3.0], attitude, rotation_matrix(attitude) @ exit_velocity, spin])
    time, states, derivatives = _tailrace(exit_state, 5.0, duration, rate, sensor_fish(), Fluid())
    assert time.shape == (int(duration * rate),) and time[0] == pytest.approx(5.0 + 1.0 / rate, abs=1e-12)
    assert np.allclose(np.diff(time), 1.0 / rate, rtol=1e-9)
    long_axis = states[:, 10]
    assert abs(long_axis[0] - spin[0]) < 1e-3 * spin[0]  # one sample's decay, not a stop
    assert np.all(np.diff(long_axis) < 0.0) and 0.1 * spin[0] < long_axis[-1] < 0.8 * spin[0]
    inertial = inertial_velocity(states[:, 3:7], states[:, 7:10])
    assert np.max(np.abs(inertial - exit_velocity)) < 0.1
    travelled = states[-1, 0:3] - exit_state[0:3] - exit_velocity * duration
    assert np.all(np.abs(travelled) < 0.1) and travelled[2] < 0.0  # z down: the body (42.1 g in 42.4 g of water) rises
    rate_change = np.diff(states[:, 7:13], axis=0) * rate
    trapezoid = 0.5 * (derivatives[:-1, 7:13] + derivatives[1:, 7:13])
    assert np.max(np.abs(rate_change - trapezoid)) < 1e-3 * np.max(np.abs(trapezoid))


@pytest.mark.parametrize("value", [1.5, -1, "2"])
def test_handling_turns_must_be_a_whole_number(value):
    from dataclasses import replace

    from sensorfish.errors import InputError
    from sensorfish.scenario import load_scenario
    from sensorfish.sensors.deployment import deployment_spec

    scenario = load_scenario(REPO / "field_data" / "scenarios" / "spillway_plunge.toml")
    raw = {**scenario.raw, "deployment": {**scenario.raw["deployment"], "handling_turns": value}}
    with pytest.raises(InputError, match="handling_turns"):
        deployment_spec(replace(scenario, raw=raw))
