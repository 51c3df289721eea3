"""A trade-off's base-gyro designs on the command line: recorded, picked, and refused without the sensor."""

from __future__ import annotations

import tomllib
from pathlib import Path

import pytest

from gimbalstab.cli.tradeoff import point_design, provenance_configs
from gimbalstab.config.design_file import load_design, save_design
from gimbalstab.tuning.tradeoff import TradeoffPoint, TradeoffSpec
from tests._helpers import error_lines, load, run_cli as run

BASE_ON = "[base_gyro]\nenabled = true\n[simulation]\nduration = 1.0\n"


def _one_error(code: int, err: str) -> str:
    lines = error_lines(err)
    assert code == 2 and len(lines) == 1, err
    return lines[0]


QUIET = pytest.mark.filterwarnings("ignore::gimbalstab.errors.ConfigWarning")  # the preset's near-Nyquist mode


@QUIET
def test_a_base_gyro_design_records_its_sensors_and_is_refused_without_them(tmp_path: Path, capsys) -> None:
    s = load()
    weights = {"control_weight": s.regulator.control_weight, "process_noise_psd": s.estimator.process_noise_psd,
               "input_noise_psd": 0.0, "mode_weight": 0.0}
    files = {}
    for sensors in ("gyro", "gyro+base"):
        point = TradeoffPoint("lqg", 0.0, 6.0, True, 1e-3, 1e-3, 0.0, weights, {}, sensors=sensors)
        files[sensors] = save_design(tmp_path / str(point.design_file), point_design(point, TradeoffSpec(delays=(0.0,)), s))
    assert {k: load_design(p).made["sensors"] for k, p in files.items()} == {"gyro": "gyro", "gyro+base": "gyro+base"}
    off, on = tmp_path / "off.toml", tmp_path / "on.toml"
    off.write_text("[simulation]\nduration = 1.0\n", encoding="utf-8")
    on.write_text(BASE_ON, encoding="utf-8")
    code, _, err = run(["simulate", "--config", str(off), "--design", str(files["gyro+base"])], capsys)
    line = _one_error(code, err)
    assert "--design: the design was made with the base gyro's friction feed-forward" in line
    assert "base_gyro.enabled = false here" in line
    for config, design in ((on, files["gyro+base"]), (off, files["gyro"])):
        code, out, err = run(["simulate", "--config", str(config), "--design", str(design)], capsys)
        assert code == 0 and error_lines(err) == [] and "los_rate_rms" in out, err


@QUIET
@pytest.mark.parametrize("sensors", [("gyro",), ("gyro+base",), ("gyro", "gyro+base")])
def test_the_provenance_configs_are_the_ones_the_runs_used(sensors: tuple[str, ...]) -> None:
    first, others = provenance_configs(load(), sensors)
    texts = {sensors[0]: first} | dict(zip(sensors[1:], others.values()))
    assert list(others) == (["config_base.toml"] if len(sensors) == 2 else [])
    for name, text in texts.items():
        assert text.startswith(f"# the config of the --sensors {name} runs")
        assert tomllib.loads(text)["base_gyro"]["enabled"] is (name == "gyro+base")
    if len(sensors) == 2:
        assert "the gyro+base runs': config_base.toml" in first.splitlines()[0]


def test_a_gyro_design_under_the_base_gyro_runs_with_a_warning(tmp_path: Path, capsys) -> None:
    design = tmp_path / "design.toml"
    assert run(["design", "--out", str(design)], capsys)[0] == 0
    assert "sensors" not in load_design(design).made  # as an older file: a gyro design
    cfg = tmp_path / "base.toml"
    cfg.write_text(BASE_ON, encoding="utf-8")
    code, out, err = run(["simulate", "--config", str(cfg), "--design", str(design)], capsys)
    assert code == 0 and "los_rate_rms" in out, err
    warned = [w for w in err.splitlines() if "design.made.sensors" in w]
    assert len(warned) == 1 and warned[0].startswith("gimbalstab: warning: --design: the design was made without the base gyro")


def test_a_design_file_with_an_unknown_sensor_set_names_its_key(tmp_path: Path, capsys) -> None:
    design = tmp_path / "design.toml"
    assert run(["design", "--out", str(design)], capsys)[0] == 0
    text = design.read_text(encoding="utf-8").replace("[design.made]\n", '[design.made]\nsensors = "lidar"\n')
    assert 'sensors = "lidar"' in text
    design.write_text(text, encoding="utf-8")
    code, _, err = run(["simulate", "--design", str(design), "--duration", "1"], capsys)
    assert "design.made.sensors: must be gyro or gyro+base, found 'lidar'" in _one_error(code, err)
