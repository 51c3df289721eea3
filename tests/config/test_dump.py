"""The scenario written as TOML reads back as the same scenario."""

from __future__ import annotations

import dataclasses
import math
import tomllib
import warnings
from pathlib import Path

from gimbalstab.config import load_scenario
from gimbalstab.config.dump import scenario_to_toml
from gimbalstab.errors import ConfigWarning
from tests._helpers import load


def _reload(tmp_path, text):
    path = tmp_path / "config.toml"
    path.write_text(text, encoding="utf-8")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConfigWarning)
        return load_scenario(path)


def test_preset_round_trips_with_its_infinite_time_constant(tmp_path):
    s = load()
    text = scenario_to_toml(s)
    assert math.isinf(tomllib.loads(text)["estimator"]["friction_time_constant"])
    assert _reload(tmp_path, text) == s


def test_changed_values_round_trip(tmp_path):
    s = load({"gimbal": {"mode_frequency_hz": 150.0}, "friction": {"law": "lugre"}, "simulation": {"seed": 7},
              "base_motion": {"sinusoids": {"amplitudes": [0.1, 0.02], "frequencies_hz": [1.0, 3.5],
                                            "phases_deg": [0.0, 90.0]}}})
    back = _reload(tmp_path, scenario_to_toml(s))
    assert back == s and back != load()
    assert back.base_motion.sinusoids.frequencies_hz == (1.0, 3.5)


def test_a_data_file_reads_back_from_another_directory(tmp_path, monkeypatch):
    (tmp_path / "cfg").mkdir()
    (tmp_path / "cfg" / "base.csv").write_text("frequency_hz,psd\n0.5,1e-4\n2,1e-3\n10,1e-4\n50,1e-6\n", encoding="utf-8")
    user = tmp_path / "cfg" / "user.toml"
    user.write_text('[base_motion]\nmodel = "psd_table"\n[base_motion.psd_table]\nfile = "base.csv"\n', encoding="utf-8")
    monkeypatch.chdir(tmp_path)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConfigWarning)
        s = load_scenario(Path("cfg/user.toml"))  # relative, as a user types it
    elsewhere = tmp_path / "results"
    elsewhere.mkdir()
    back = _reload(elsewhere, scenario_to_toml(s))
    assert Path(back.base_motion.psd_table.file) == tmp_path / "cfg" / "base.csv"  # absolute now
    assert back.base_motion.psd_table.psd == s.base_motion.psd_table.psd == (1e-4, 1e-3, 1e-4, 1e-6)
    assert back.base_motion.psd_table.frequency_hz == s.base_motion.psd_table.frequency_hz
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConfigWarning)  # replace() validates again
        assert dataclasses.replace(back, base_motion=s.base_motion) == s


def test_toml_writer_round_trips_tables_arrays_of_tables_and_special_values():
    from gimbalstab.config.dump import dumps_toml

    doc = {
        "gimbal": {"inertia": 7.34, "modes": [{"frequency_hz": 166.0, "damping": 0.01},
                                              {"frequency_hz": 410.0, "damping": 0.02, "sub": {"k": 1}}]},
        "estimator": {"friction_time_constant": math.inf, "flag": True, "note": 'say "hi" \\ bye'},
        "empty": {},
        "rigid": {"modes": []},
        "nested": {"only": {"deeper": {"x": [1, 2, 3]}}},
    }
    assert tomllib.loads(dumps_toml(doc)) == doc


def test_a_value_toml_cannot_hold_is_named():
    import pytest

    from gimbalstab.config.dump import dumps_toml
    from gimbalstab.errors import ConfigError

    with pytest.raises(ConfigError, match=r"gimbal\.when: cannot be written as TOML: NoneType"):
        dumps_toml({"gimbal": {"when": None}})
