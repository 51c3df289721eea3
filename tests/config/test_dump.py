"""The scenario written as TOML reads back as the same scenario."""

from __future__ import annotations

import math
import tomllib
import warnings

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
