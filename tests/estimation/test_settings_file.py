"""Filter settings from a TOML file: every field settable, mistakes named."""

import json
from pathlib import Path

import numpy as np
import pytest

from sensorfish.cli.main import main
from sensorfish.errors import InputError
from sensorfish.estimation import FilterSettings, read_truth_csv
from sensorfish.estimation.settings_file import read_filter_settings, write_filter_settings

REPO = Path(__file__).resolve().parents[2]


def test_a_filter_table_sets_each_kind_of_field(tmp_path):
    path = tmp_path / "filter.toml"
    path.write_text("# tuned to our CFD's validation\n[filter]\nflow_error_sd = 0.3\nflow_error_time_s = 1\n"
                    "model_error_scales = [1.0, 0.5]\nstrike_impulse_errors = [\"episode\"]\n"
                    "use_magnetometer = false\nepoch_samples = 64\nearth_field = [2.0e-5, 0, 4.9e-5]\n")
    settings = read_filter_settings(path, epoch_samples=16)
    assert settings == FilterSettings(flow_error_sd=0.3, flow_error_time_s=1.0, model_error_scales=(1.0, 0.5),
                                      strike_impulse_errors=("episode",), use_magnetometer=False, epoch_samples=16,
                                      earth_field=(2.0e-5, 0, 4.9e-5))
    assert isinstance(settings.flow_error_time_s, float)


@pytest.mark.parametrize("text, message", [
    ("[filter]\nflow_error_sigma = 0.3\n", r"no setting 'flow_error_sigma' \(did you mean 'flow_error_sd'\?\)"),
    ("[filter]\nepoch_samples = 32.5\n", "epoch_samples must be an integer"),
    ("[filter]\nuse_magnetometer = 1\n", "use_magnetometer must be true or false"),
    ("[filter]\nflow_error_sd = \"0.3\"\n", "flow_error_sd must be a number"),
    ("[filter]\nmodel_error_scales = 1.0\n", "model_error_scales must be a list"),
    ("[filter]\nflow_error_sd = -0.3\n", "flow_error_sd must be a positive number"),
    ("[filter]\nearth_field = [1, 2]\n", "earth_field must be None or 3 finite numbers"),
    ("flow_error_sd = 0.3\n", r"expected a \[filter\] table"),
    ("[filter]\nflow_error_sd = 0.3\n[events]\n", "unexpected table or key events"),
    ("[filter]\nflow_error_sd = \n", "not valid TOML.*line 2"),
], ids=["unknown-key", "float-for-int", "int-for-bool", "string-for-float", "scalar-for-list", "out-of-range",
        "short-vector", "no-table", "other-table", "syntax"])
def test_mistakes_are_input_errors_naming_the_file_and_key(tmp_path, text, message):
    path = tmp_path / "filter.toml"
    path.write_text(text)
    with pytest.raises(InputError, match=message) as raised:
        read_filter_settings(path)
    assert str(path) in str(raised.value)


def test_missing_file_is_named(tmp_path):
    with pytest.raises(InputError, match="not found"):
        read_filter_settings(tmp_path / "nowhere.toml")


def test_the_cli_runs_with_the_file_records_what_it_ran_and_refuses_a_bad_one(tmp_path, capsys):
    truth = read_truth_csv(REPO / "field_data" / "strong_shear" / "truth.csv")
    release = truth.position[np.searchsorted(truth.time_s, 1.0)]
    settings = tmp_path / "filter.toml"
    settings.write_text("[filter]\nmodel_error_scales = [0.5]\nflow_error_sd = 0.1\nhard_iron_period_s = 0\n")
    out = tmp_path / "o"
    arguments = ["reconstruct", str(REPO / "field_data" / "strong_shear" / "recording.h5"), "--field",
                 str(REPO / "field_data" / "scenarios" / "shear_layer.h5"), "--release", *map(str, release),
                 "--release-time", "1.0", "--field-time-offset", "-1.0", "--settings", str(settings),
                 "--out", str(out)]
    assert main(arguments) == 0
    diagnostics = json.loads((out / "diagnostics.json").read_text())
    ran = read_filter_settings(out / "settings.toml")
    # one scale: no choice, and the run's sigmas are the file's times that scale
    assert diagnostics["model_error_selection"] is None
    assert ran.flow_error_sd == pytest.approx(0.05)
    assert ran.model_error_accel_sd == pytest.approx(0.5 * FilterSettings.model_error_accel_sd)
    assert ran.hard_iron_period_s == 0 and diagnostics["hard_iron"] is None
    # an option given on the command line wins over the file
    assert main(arguments + ["--hard-iron-period", "30"]) == 0
    assert json.loads((out / "diagnostics.json").read_text())["hard_iron"] is not None
    capsys.readouterr()
    settings.write_text("[filter]\nflow_eror_sd = 0.1\n")
    bad_out = tmp_path / "bad"
    assert main(arguments[:-1] + [str(bad_out)]) != 0
    assert "did you mean 'flow_error_sd'" in capsys.readouterr().err
    assert not bad_out.exists()


def test_written_settings_read_back_equal(tmp_path):
    settings = FilterSettings(flow_error_sd=0.1 / 3.0, model_error_scales=(1.0, 1.0 / 3.0), use_magnetometer=False,
                              earth_field=(1.9e-5, -2e-6, 4.92e-5), strike_impulse_errors=("episode",))
    write_filter_settings(settings, tmp_path / "s.toml")
    assert read_filter_settings(tmp_path / "s.toml") == settings
    write_filter_settings(FilterSettings(), tmp_path / "d.toml")
    assert read_filter_settings(tmp_path / "d.toml") == FilterSettings()


def test_a_run_is_repeated_to_the_bit_from_its_settings_file(tmp_path):
    """``kaplan_clean`` (no strike, so no branch re-runs): the model error the data chose is written
    to settings.toml, and a run given that file alone repeats the reported track exactly."""
    name = REPO / "field_data" / "kaplan_clean"
    truth = read_truth_csv(name / "truth.csv")
    release = truth.position[np.searchsorted(truth.time_s, 1.0)]
    common = ["reconstruct", str(name / "recording.h5"), "--field", str(REPO / "cfd_fields" / "kaplan.h5"),
              "--release", *map(str, release), "--release-time", "1.0", "--field-time-offset", "-1.0"]
    assert main(common + ["--out", str(tmp_path / "a")]) == 0
    chosen = json.loads((tmp_path / "a" / "diagnostics.json").read_text())["model_error_selection"]["chosen_scale"]
    written = read_filter_settings(tmp_path / "a" / "settings.toml")
    assert written.model_error_scales == (1.0,)
    assert written.flow_error_sd == pytest.approx(chosen * FilterSettings.flow_error_sd)
    assert main(common + ["--settings", str(tmp_path / "a" / "settings.toml"), "--out", str(tmp_path / "b")]) == 0
    assert (tmp_path / "a" / "trajectory.csv").read_bytes() == (tmp_path / "b" / "trajectory.csv").read_bytes()
