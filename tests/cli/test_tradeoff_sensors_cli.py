"""A trade-off's base-gyro designs on the command line: recorded, picked, and refused without the sensor."""

from __future__ import annotations

import dataclasses
import json
import tomllib
from pathlib import Path

import numpy as np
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


SMALL = ["--families", "lqg", "--gm", "6", "--delays", "0", "--starts", "4", "--no-refine", "--restarts", "1",
         "--test-seeds", "1", "--test-duration", "1"]


@pytest.mark.slow
def test_design_from_tradeoff_picks_the_base_gyro_design_of_a_real_run(tmp_path: Path, capsys) -> None:
    to = tmp_path / "to"
    code, _, err = run(["tradeoff", *SMALL, "--sensors", "gyro,gyro+base", "--out", str(to)], capsys)
    assert code == 0, err
    assert "--sensors gyro+base" in (to / "report.html").read_text(encoding="utf-8")  # the page's note names it
    settings = json.loads((to / "tradeoff.json").read_text(encoding="utf-8"))["settings"]
    spec = TradeoffSpec(delays=(0.0,), starts=4, restarts=1)  # as SMALL sets them
    budgets = [f.name for f in dataclasses.fields(TradeoffSpec) if type(getattr(spec, f.name)) is int]
    assert {"starts", "lqg_refine_budget", "polish_budget", "hinf_refine_budget"} <= set(budgets)
    assert {k: settings[k] for k in budgets} == {k: getattr(spec, k) for k in budgets}  # reproducible from the json
    assert settings["hinf_start"] is None
    written = {x: load_design(to / "designs" / f"lqg{tag}_delay0ms_gm6dB.toml") for x, tag in (("gyro", ""), ("gyro+base", "_base"))}
    picked = {}
    for sensors in ("gyro", "gyro+base"):
        path = tmp_path / f"{sensors}.toml"
        code, out, err = run(["design", "--from-tradeoff", str(to), "--gm", "6", "--delay", "0", "--sensors", sensors,
                              "--out", str(path)], capsys)
        assert code == 0, err
        assert ("[base_gyro] enabled = true" in out) is (sensors == "gyro+base")
        picked[sensors] = load_design(path)
    for sensors, d in picked.items():  # each is the file the trade-off wrote for its sensor set, number for number
        assert d.made == written[sensors].made and d.made["sensors"] == sensors
        np.testing.assert_array_equal(d.form.A_c, written[sensors].form.A_c)
        np.testing.assert_array_equal(d.form.B_c, written[sensors].form.B_c)
    config = to / "config.toml"  # the gyro runs'
    code, _, err = run(["simulate", "--config", str(config), "--design", str(tmp_path / "gyro+base.toml"), "--duration", "1"],
                       capsys)
    assert "--design: the design was made with the base gyro's friction feed-forward" in _one_error(code, err)
    code, out, err = run(["simulate", "--config", str(to / "config_base.toml"), "--design", str(tmp_path / "gyro+base.toml"),
                          "--duration", "1"], capsys)
    assert code == 0 and error_lines(err) == [] and "los_rate_rms" in out, err


def test_design_refuses_a_bad_sensor_set_naming_the_option(tmp_path: Path, capsys) -> None:
    (tmp_path / "to" / "designs").mkdir(parents=True)
    code, _, err = run(["design", "--from-tradeoff", str(tmp_path / "to"), "--gm", "6", "--sensors", "lidar"], capsys)
    assert _one_error(code, err).endswith("--sensors: must be one of gyro, gyro+base, found 'lidar'")
    code, _, err = run(["design", "--sensors", "gyro+base"], capsys)
    assert "--sensors: picks a trade-off point: use it with --from-tradeoff DIR" in _one_error(code, err)
    code, _, err = run(["design", "--from-tradeoff", str(tmp_path / "to"), "--gm", "6", "--sensors", "gyro+base"], capsys)
    assert "--gm, --delay: no lqg gyro+base design at delay 0 ms and GM 6 dB" in _one_error(code, err)
