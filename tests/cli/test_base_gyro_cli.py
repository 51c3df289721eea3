"""The base gyro on the command line: ``tradeoff --sensors`` and ``codegen``'s refusal, one line and exit 2."""

from __future__ import annotations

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


def test_codegen_refuses_the_feedforward_naming_its_key(tmp_path, capsys):
    cfg = tmp_path / "c.toml"
    cfg.write_text("[base_gyro]\nenabled = true\n", encoding="utf-8")
    code, _, err = run(["codegen", "--config", str(cfg), "--out", str(tmp_path / "c")], capsys)
    lines = error_lines(err)
    assert code == 2 and len(lines) == 1, lines
    assert lines[0].endswith("base_gyro.enabled: the base gyro's friction feed-forward is not emitted as C yet; "
                             "set it to false to generate the controller without it"), lines[0]
    assert not (tmp_path / "c").exists()


def test_a_bad_base_gyro_value_names_its_key(tmp_path, capsys):
    cfg = tmp_path / "c.toml"
    cfg.write_text("[base_gyro]\nenabled = true\npsd = -1.0\n", encoding="utf-8")
    code, _, err = run(["tradeoff", "--config", str(cfg), "--sensors", "gyro+base", "--out", str(tmp_path / "o")], capsys)
    lines = error_lines(err)
    assert code == 2 and len(lines) == 1, lines
    assert re.search(r"base_gyro\.psd: must be a finite number >= 0, found -1\.0", lines[0]), lines[0]
