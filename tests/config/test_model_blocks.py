"""The model-library config blocks: defaults unchanged, selection by name, CSV files resolved
against the config file, and every bad value named by its key path in one line."""

from __future__ import annotations

import dataclasses
import json
import warnings
from pathlib import Path

import numpy as np
import pytest

from gimbalstab import params
from gimbalstab.config import load_scenario, scenario_to_dict
from gimbalstab.errors import ConfigError, ConfigWarning
from gimbalstab.model.basemotion import PsdTableBaseMotion, RecordedBaseMotion, base_motion_model
from gimbalstab.model.friction import Karnopp, LuGre, Stribeck, friction_law
from gimbalstab.params_library import InertialGyroParams


def load(path: Path | None = None, **overrides: dict) -> params.Scenario:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConfigWarning)
        return load_scenario(path, overrides=overrides or None)


def write(directory: Path, name: str, text: str) -> Path:
    path = directory / name
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text, encoding="utf-8")
    return path


PSD_CSV = "frequency_hz,psd\n# a comment\n0.5,1e-4\n2,1e-3\n10,1e-4\n50,1e-6\n"


def test_defaults_select_the_core_models_with_the_core_values(brassboard):
    f, b, g = brassboard.friction, brassboard.base_motion, brassboard.gyro_noise
    assert (f.law, f.relative_rate, f.coulomb_torque, f.smoothing_rate) == ("coulomb", "los", 4.47, 1e-3)
    assert (b.model, b.gain, b.drive_psd) == ("shaped", 0.766e-2, 0.5)
    assert (g.model, g.psd) == ("white", 5e-7)


def test_preset_sub_tables_equal_the_dataclass_defaults(brassboard):
    # The Python API (FrictionParams(coulomb_torque=..., smoothing_rate=...)) and the preset agree.
    assert brassboard.friction == params.FrictionParams(coulomb_torque=4.47, smoothing_rate=1e-3)
    b = brassboard.base_motion
    assert (b.psd_table, b.sinusoids, b.recorded) == (params.PsdTableParams(), params.SinusoidsParams(), params.RecordedParams())
    assert brassboard.gyro_noise.inertial == InertialGyroParams()


def test_core_keys_alone_still_load(tmp_path):
    path = write(tmp_path, "old.toml", "[friction]\ncoulomb_torque = 9.0\nsmoothing_rate = 2e-3\n[gyro_noise]\npsd = 1e-6\n")
    s = load(path)
    assert (s.friction.law, s.friction.coulomb_torque, s.gyro_noise.psd) == ("coulomb", 9.0, 1e-6)


@pytest.mark.parametrize(
    ("text", "kind"),
    [
        ('[friction]\nlaw = "stribeck"\n[friction.stribeck]\nstribeck_rate = 0.02\n', Stribeck),
        ('[friction]\nlaw = "lugre"\nrelative_rate = "bearing"\n', LuGre),
        ('[friction]\nlaw = "karnopp"\nrelative_rate = "bearing"\n', Karnopp),
    ],
)
def test_friction_law_is_selected_by_name(tmp_path, text, kind):
    s = load(write(tmp_path, "u.toml", text))
    law = friction_law(s.friction)
    assert isinstance(law, kind) and law.params[0] == 4.47
    if kind is Stribeck:
        assert law.stribeck_rate == 0.02


def test_psd_table_path_resolves_against_the_config_files_directory(tmp_path, monkeypatch):
    write(tmp_path, "cfg/data/base.csv", PSD_CSV)
    path = write(tmp_path, "cfg/user.toml", '[base_motion]\nmodel = "psd_table"\n[base_motion.psd_table]\nfile = "data/base.csv"\n')
    monkeypatch.chdir(tmp_path)  # not the config's directory
    s = load(path)
    assert Path(s.base_motion.psd_table.file) == tmp_path / "cfg" / "data" / "base.csv"
    assert s.base_motion.psd_table.frequency_hz == (0.5, 2.0, 10.0, 50.0)
    assert s.base_motion.psd_table.psd == (1e-4, 1e-3, 1e-4, 1e-6)
    assert isinstance(base_motion_model(s.base_motion, substep=1e-3), PsdTableBaseMotion)
    d = scenario_to_dict(s)  # the file stands for its data
    assert "frequency_hz" not in d["base_motion"]["psd_table"]
    json.dumps(d)


def test_recorded_series_and_sinusoids_load(tmp_path):
    rows = "\n".join(f"{t:.3f},{0.1 * np.sin(t):.6f}" for t in np.arange(0.0, 25.0, 0.001))
    write(tmp_path, "rec.csv", "time_s,rate\n" + rows + "\n")
    s = load(write(tmp_path, "u.toml", '[base_motion]\nmodel = "recorded"\n[base_motion.recorded]\nfile = "rec.csv"\n'))
    assert s.base_motion.recorded.span == pytest.approx(24.999, rel=1e-12)
    assert isinstance(base_motion_model(s.base_motion, substep=1e-4), RecordedBaseMotion)
    s = load(base_motion={"model": "sinusoids", "sinusoids": {"amplitudes": [0.1, 0.2], "frequencies_hz": [1, 3], "phases_deg": [0, 0]}})
    assert s.base_motion.sinusoids.frequencies_hz == (1.0, 3.0)


def test_inertial_gyro_is_selected_by_name():
    s = load(gyro_noise={"model": "inertial", "inertial": {"bias_sigmas": [1e-6], "bias_time_constants": [50.0]}})
    assert s.gyro_noise.model == "inertial" and s.gyro_noise.inertial.bias_time_constants == (50.0,)


@pytest.mark.parametrize(
    ("overrides", "match"),
    [
        ({"friction": {"coulomb_viscous": {"viscous_coefficient": -1.0}}},
         r"^friction\.coulomb_viscous\.viscous_coefficient: must be >= 0, found -1\.0$"),
        ({"friction": {"lugre": {"viscous_coefficient": -0.5}}}, r"^friction\.lugre\.viscous_coefficient: must be >= 0"),
        ({"friction": {"stribeck": {"stribeck_rate": 0.0}}}, r"^friction\.stribeck\.stribeck_rate: must be > 0, found 0\.0$"),
        ({"friction": {"lugre": {"stribeck_rate": 0}}}, r"^friction\.lugre\.stribeck_rate: must be > 0, found 0\.0$"),
        ({"friction": {"law": "stribek"}}, r"^friction\.law: Input should be 'coulomb', .*found 'stribek'$"),
        ({"friction": {"law": "stribeck", "stribeck": {"breakaway_torque": 3.0}}},
         r"^friction\.stribeck\.breakaway_torque: must be >= friction\.coulomb_torque = 4\.47, found 3\.0$"),
        ({"friction": {"law": "karnopp"}}, r"^friction\.relative_rate: law = 'karnopp' needs relative_rate = 'bearing'"),
        ({"friction": {"relative_rate": "gimbal"}}, r"^friction\.relative_rate: Input should be 'los' or 'bearing'"),
        ({"friction": {"dahl": {"stiffnes": 1.0}}}, r"^friction\.dahl\.stiffnes: unknown key$"),
        ({"base_motion": {"model": "psd_table"}}, r"^base_motion\.psd_table\.file: no file given$"),
        ({"base_motion": {"sinusoids": {"phases_deg": [0.0, 1.0]}}},
         r"^base_motion\.sinusoids\.phases_deg: must have as many entries as amplitudes \(1\), found 2$"),
        ({"base_motion": {"model": "sinusoids", "sinusoids": {"frequencies_hz": [20000.0]}}},
         r"^base_motion\.sinusoids\.frequencies_hz: must be below the substep Nyquist frequency 1\.28e\+04 Hz"),
        ({"gyro_noise": {"inertial": {"bias_time_constants": [1.0]}}},
         r"^gyro_noise\.inertial\.bias_time_constants: must have as many entries as bias_sigmas \(2\), found 1$"),
        ({"gyro_noise": {"inertial": {"angle_random_walk": -1e-5}}}, r"^gyro_noise\.inertial\.angle_random_walk: must be >= 0"),
        ({"gyro_noise": {"model": "mems"}}, r"^gyro_noise\.model: Input should be 'white' or 'inertial'"),
    ],
)
def test_bad_model_parameters_name_their_key(overrides, match):
    with pytest.raises(ConfigError, match=match) as info:
        load(**overrides)
    assert "\n" not in str(info.value)


@pytest.mark.parametrize(
    ("csv", "match"),
    [
        ("0.5,1e-4\n2,1e-3\n1,1e-4\n", r"line 3: the first column \(frequency \(Hz\)\) must be strictly increasing, found 1 after 2$"),
        ("0.5,1e-4\n2,1e-3\n2,1e-4\n", r"line 3: .*strictly increasing, found 2 after 2$"),
        ("0.5,1e-4\n2;1e-3\n", r"line 2: expected two finite numbers \(frequency \(Hz\), one-sided PSD .*\), found '2;1e-3'$"),
        ("0.5,1e-4\n2,abc\n", r"line 2: expected two finite numbers .*found '2,abc'$"),
        ("0.5,1e-4,7\n2,1e-3,7\n", r"line 1: expected two finite numbers"),
        ("0.5,1e-4\n2,nan\n", r"line 2: expected two finite numbers"),
        ("f,psd\n0.5,1e-4\n", r"must hold at least 2 data rows .*found 1$"),
        ("0.5,-1e-4\n2,1e-3\n", r"psd must be >= 0 and not all zero$"),
        ("0,1e-4\n2,1e-3\n", r"frequency_hz must be > 0, found 0\.0$"),
    ],
)
def test_malformed_psd_table_names_the_file_key(tmp_path, csv, match):
    write(tmp_path, "bad.csv", csv)
    path = write(tmp_path, "u.toml", '[base_motion]\nmodel = "psd_table"\n[base_motion.psd_table]\nfile = "bad.csv"\n')
    with pytest.raises(ConfigError, match=r"^base_motion\.psd_table\.file: .*" + match) as info:
        load(path)
    assert "\n" not in str(info.value) and "bad.csv" in str(info.value)


def test_missing_csv_names_the_file_key(tmp_path):
    path = write(tmp_path, "u.toml", '[base_motion]\nmodel = "recorded"\n[base_motion.recorded]\nfile = "nope.csv"\n')
    with pytest.raises(ConfigError, match=r"^base_motion\.recorded\.file: file not found: .*nope\.csv$"):
        load(path)


def test_a_record_shorter_than_the_run_is_refused(tmp_path):
    write(tmp_path, "short.csv", "0,0\n1,0.1\n2,0\n")
    path = write(tmp_path, "u.toml", '[base_motion]\nmodel = "recorded"\n[base_motion.recorded]\nfile = "short.csv"\n')
    with pytest.raises(ConfigError, match=r"^base_motion\.recorded\.file: the record is 2 s long, shorter than simulation\.duration = 20\.0 s$"):
        load(path)


def test_unselected_files_are_not_read(tmp_path):
    s = load(base_motion={"psd_table": {"file": str(tmp_path / "absent.csv")}})
    assert s.base_motion.model == "shaped" and s.base_motion.psd_table.frequency_hz == ()


def test_python_api_errors_name_the_field():
    with pytest.raises(ConfigError, match=r"^stribeck_rate: must be > 0, found 0\.0$"):
        params.StribeckParams(stribeck_rate=0.0)
    with pytest.raises(ConfigError, match=r"^frequency_hz: must be strictly increasing; entry 2 is 1\.0 after 2\.0$"):
        params.PsdTableParams(frequency_hz=(0.5, 2.0, 1.0), psd=(1.0, 1.0, 1.0))
    assert dataclasses.replace(params.FrictionParams(coulomb_torque=10.0, smoothing_rate=1e-3)).law == "coulomb"
