"""The accelerometer bias's prior mean (``FilterSettings.accel_bias_prior``): a device's
calibrated offset, given with its turn-on repeatability as ``accel_bias_sd``, starts the filter
where the bias is; nothing else in the passage resolves it well (benchmarks/RESULTS.md, round 28:
``kaplan_strikes_saturated`` ended 0.55 m/s^2 off along body z at the zero prior; 0.29 on the
recording of round 30)."""

from pathlib import Path

import numpy as np
import pytest

from sensorfish.errors import InputError
from sensorfish.estimation import FilterSettings
from sensorfish.estimation import navigation as nav
from sensorfish.estimation.settings_file import filter_settings_from_mapping, read_filter_settings, write_filter_settings
from sensorfish.physics.body import Fluid
from sensorfish.physics.rotation import rotation_matrix
from sensorfish.sensors.instrument import load_profile
from sensorfish.sensors.recording import read_recording

REPO = Path(__file__).resolve().parents[2]


def _realised_bias(name):
    """The bias the recording holds: the still hold's mean specific force less the truth's
    through the device's gains (the recording's model, docs/recording_format.md)."""
    from sensorfish.estimation import read_truth_csv

    accelerometer = load_profile().accelerometer
    recording = read_recording(REPO / "field_data" / name / "recording.h5")
    truth = read_truth_csv(REPO / "field_data" / name / "truth.csv")
    hold = (recording.time_s > 0.1) & (recording.time_s < 0.95)
    attitude = truth.quaternion[np.searchsorted(truth.time_s, 0.5)]
    gravity = np.asarray(Fluid().gravity)
    return recording.accel[hold].mean(axis=0) - accelerometer.gain_matrix() @ rotation_matrix(attitude) @ -gravity


def _bias_estimate(rec):
    """The smoothed bias over the passage: its mean and mean sigma per axis."""
    track = rec.smoothed
    column = nav.N_BA - nav.N_D  # Track.biases are the nominal state from d on
    return (track.biases[:, column:column + 3].mean(axis=0),
            np.sqrt(track.variance[:, nav.X_BA:nav.X_BA + 3]).mean(axis=0))


def test_the_calibrated_offset_is_where_the_bias_estimate_starts_and_stays(field_data_passage):
    accelerometer = load_profile().accelerometer
    run, _ = field_data_passage("kaplan_strikes_saturated")
    realised = _realised_bias("kaplan_strikes_saturated")
    zero_prior = run(FilterSettings())
    calibrated = run(FilterSettings(accel_bias_prior=tuple(accelerometer.bias),
                                    accel_bias_sd=accelerometer.bias_turn_on_sd))
    estimate_zero, sigma_zero = _bias_estimate(zero_prior)
    estimate, sigma = _bias_estimate(calibrated)
    # measured: 0.342 -> 0.130 m/s^2 from the bias the recording holds, sigma 0.36 -> 0.20-0.21
    # (round 30; on the recording of round 28 0.648 -> 0.151, sigma 0.64-0.72 -> 0.27-0.31, and
    # 0.382 when the initial alignment did not take the prior off the specific force); the
    # calibrated start is nearer it, and its sigma is honest there
    assert np.linalg.norm(estimate - realised) < 0.5 * np.linalg.norm(estimate_zero - realised)
    assert np.all(np.abs(estimate - realised) < 3.0 * sigma)
    assert np.all(sigma < sigma_zero)


def test_the_prior_is_validated_and_kept_by_the_settings_file(tmp_path):
    with pytest.raises(InputError, match="accel_bias_prior must be None or 3 finite numbers"):
        FilterSettings(accel_bias_prior=(0.1, 0.2))
    with pytest.raises(InputError, match="accel_bias_prior"):
        FilterSettings(accel_bias_prior=(0.1, float("nan"), 0.0))
    settings = FilterSettings(accel_bias_prior=(0.5, -0.4, 0.9), accel_bias_sd=0.3)
    path = tmp_path / "filter.toml"
    write_filter_settings(settings, path)
    assert read_filter_settings(path) == settings
    assert filter_settings_from_mapping({"accel_bias_prior": [0.5, -0.4, 0.9]}, "x.toml").accel_bias_prior == (0.5, -0.4, 0.9)
