"""The base gyro on the command line: `tradeoff --sensors`, the refusals of `codegen` and `selftune`, and identification without it."""

from __future__ import annotations

import json
import re

import pytest

from tests._helpers import error_lines, run_cli as run


@pytest.mark.parametrize("value", ["gyro,lidar", "gyro+base,gyro+base", ""])
def test_an_unknown_sensor_set_is_refused_before_any_work(tmp_path, capsys, value):
    code, _, err = run(["tradeoff", "--sensors", value, "--out", str(tmp_path / "o")], capsys)
    lines = error_lines(err)
    assert code == 2 and len(lines) == 1, lines
    assert re.search(r"--sensors: must be some of gyro, gyro\+base", lines[0]), lines[0]
    assert not (tmp_path / "o").exists()


def test_a_bad_base_gyro_value_names_its_key(tmp_path, capsys):
    cfg = tmp_path / "c.toml"
    cfg.write_text("[base_gyro]\nenabled = true\npsd = -1.0\n", encoding="utf-8")
    code, _, err = run(["tradeoff", "--config", str(cfg), "--sensors", "gyro+base", "--out", str(tmp_path / "o")], capsys)
    lines = error_lines(err)
    assert code == 2 and len(lines) == 1, lines
    assert re.search(r"base_gyro\.psd: must be a finite number >= 0, found -1\.0", lines[0]), lines[0]


CODEGEN = ("base_gyro.enabled: the base gyro's friction feed-forward is not emitted as C yet; set it to false to "
           "generate the controller without it")
SELFTUNE = ("base_gyro.enabled: the self-tuning LQG does not run the base gyro's friction feed-forward yet; set it to "
            "false to compare the controllers without it")


@pytest.mark.parametrize(("argv", "message"), [
    (["codegen"], CODEGEN),
    (["selftune", "--sweep", "2", "--duration", "1"], SELFTUNE),
    (["selftune", "--drift"], SELFTUNE),
    (["selftune", "--duration", "1"], SELFTUNE),
])
def test_a_command_without_the_feedforward_refuses_it_naming_its_key(tmp_path, capsys, argv, message):
    cfg = tmp_path / "c.toml"
    cfg.write_text("[base_gyro]\nenabled = true\n", encoding="utf-8")
    code, _, err = run([*argv, "--config", str(cfg), "--out", str(tmp_path / "o")], capsys)
    lines = error_lines(err)
    assert code == 2 and len(lines) == 1, lines
    assert lines[0].endswith(message), lines[0]
    assert not (tmp_path / "o").exists()


def test_identification_runs_with_the_feedforward_left_off(tmp_path, capsys):
    """The experiment's log, and the validation of a log, are those of the same config with the base gyro off."""
    configs = {"on": tmp_path / "on.toml", "off": tmp_path / "off.toml"}
    configs["on"].write_text("[base_gyro]\nenabled = true\n", encoding="utf-8")
    configs["off"].write_text("[base_gyro]\nenabled = false\n", encoding="utf-8")
    logs, reports = {}, {}
    for name, cfg in configs.items():
        out = tmp_path / f"ex_{name}"
        code, _, err = run(["experiment", "--config", str(cfg), "--duration", "3", "--period", "0.25", "--out", str(out)],
                           capsys)
        assert code == 0 and error_lines(err) == [], err
        logs[name] = (out / "experiment.csv").read_text(encoding="utf-8")
        code, _, err = run(["validate", str(cfg), str(tmp_path / "ex_on" / "experiment.csv"), "--out",
                            str(tmp_path / f"val_{name}.json")], capsys)
        assert code == 0 and error_lines(err) == [], err
        reports[name] = json.loads((tmp_path / f"val_{name}.json").read_text(encoding="utf-8"))
    assert logs["on"] == logs["off"]
    assert reports["on"] == reports["off"]
