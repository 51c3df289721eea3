"""The general plant from the command line: the two-mode example through the commands, and bad modes."""

from __future__ import annotations

import json

import pytest

from tests._helpers import error_lines, run_cli as run
from tests._plants import TWO_MODE


@pytest.mark.parametrize(
    "toml, message",
    [
        ("[sampling]\nperiod = 0.0025\n[[gimbal.modes]]\nfrequency_hz = 166.0\ndamping = 0.01\nmodal_gain = -0.16\n"
         "[[gimbal.modes]]\nfrequency_hz = 420.0\ndamping = 0.03\nmodal_gain = -0.08\n",
         "sampling.period: Nyquist frequency 200 Hz is below the mode gimbal.modes[1].frequency_hz = 420 Hz"),
        ("[[gimbal.modes]]\nfrequency_hz = 166.0\ndamping = 0.01\nmodal_gain = -0.16\n"
         "[[gimbal.modes]]\nfrequency_hz = 180.0\ndamping = -0.03\nmodal_gain = -0.08\n",
         "gimbal.modes[1].damping: must be >= 0, found -0.03"),
        ("[[gimbal.modes]]\n", "gimbal.modes[0].frequency_hz: required key is missing"),
        ("[gimbal]\nmode_damping = 0.02\n[[gimbal.modes]]\nfrequency_hz = 166.0\ndamping = 0.01\nmodal_gain = -0.16\n",
         "gimbal.modes: give the modes as [[gimbal.modes]] or the single-mode key gimbal.mode_damping, not both"),
        ("[gimbal]\nmodes = []\nmode_gain = -0.1\n", "gimbal.modes: give the modes as [[gimbal.modes]] or the single-mode"),
        ("[[gimbal.modes]]\nfrequency_hz = 166.0\ndamping = 0.01\nmodal_gain = -0.16\nstiffness = 3.0\n",
         "gimbal.modes[0].stiffness: unknown key"),
        ("[gyro]\nmodel = \"perfect\"\n", "gyro.model: Input should be 'second_order' or 'ideal'"),
    ],
)
def test_bad_modes_give_one_line_and_exit_2(tmp_path, capsys, toml: str, message: str) -> None:
    cfg = tmp_path / "bad.toml"
    cfg.write_text(toml, encoding="utf-8")
    code, out, err = run(["design", "--config", str(cfg)], capsys)
    lines = error_lines(err)
    assert code == 2 and out == "" and len(lines) == 1, err
    assert lines[0].startswith("gimbalstab: error: ") and message in lines[0], lines[0]


def test_single_mode_keys_need_one_mode() -> None:
    from gimbalstab.config import load_scenario
    from gimbalstab.errors import ConfigError

    with pytest.raises(ConfigError, match=r"^gimbal\.mode_gain: a single-mode key needs exactly one .*found 2$"):
        load_scenario(TWO_MODE, overrides={"gimbal": {"mode_gain": -0.1}})


def test_two_mode_design_json_names_its_states(capsys) -> None:
    code, out, _ = run(["design", "--config", str(TWO_MODE), "--json"], capsys)
    assert code == 0
    d = json.loads(out)
    assert d["states"][5] == "gyro_rate" and len(d["K"]) == len(d["G"]) == 8
    assert d["margins"]["stable"] is True
