"""The generated header answers, on its own: the units and signs of z, cmd and u, the call rate,
when to apply u, what to do on each fault, and how the design was made; it cites no file."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from gimbalstab.analysis.margins import fixed_gain_loop, loop_margins
from gimbalstab.cli import main
from gimbalstab.design import design_scenario
from tests._helpers import load

CONFIG = "[gimbal]\ninertia = 4.2\n[sampling]\nperiod = 0.002\ndelay = 0.002\n[gyro]\nscale_factor = 5.0\n"


def _header(tmp_path: Path, capsys, *argv: str) -> str:
    try:
        main(["codegen", *argv, "--out", str(tmp_path / "c")])
    except SystemExit as exc:
        assert not exc.code, capsys.readouterr().err
    capsys.readouterr()
    return (tmp_path / "c" / "gs_lqg.h").read_text()


def _comment(header: str) -> str:
    """The header's comments as one string, with the leading `` * `` of each line and line breaks removed."""
    text = " ".join(m for m in re.findall(r"/\*(.*?)\*/", header, flags=re.S))
    return " ".join(line.strip().lstrip("*").strip() for line in text.splitlines())


def test_the_header_says_what_the_signals_are_and_when_to_call(tmp_path: Path, capsys) -> None:
    config = tmp_path / "g.toml"
    config.write_text(CONFIG, encoding="utf-8")
    design = tmp_path / "design.toml"
    main_ok = ["design", "--config", str(config), "--delay-aware", "--out", str(design)]
    try:
        main(main_ok)
    except SystemExit as exc:
        assert not exc.code
    text = _comment(_header(tmp_path, capsys, "--config", str(config), "--design", str(design)))
    s = load({"gimbal": {"inertia": 4.2}, "sampling": {"period": 0.002, "delay": 0.002}, "gyro": {"scale_factor": 5.0}})
    assert f"z = {s.gyro.error_gain:g} * (cmd - K_G * w_gyro) + v" in text
    assert f"K_G = {s.gyro.scale_factor:g} V/(rad/s)" in text
    assert f"so 0.005 rad/s is cmd = {0.005 * s.gyro.scale_factor:g} V" in text  # cmd in gyro volts
    torque = s.actuator.amplifier_gain * s.actuator.torque_constant
    assert f"torque is {torque:g} in-oz per volt of u" in text and "u > 0 accelerates the gimbal towards positive LOS rate" in text
    assert "every T = 2 ms (a timer interrupt at 500 Hz)" in text
    assert "apply u to the amplifier 2 ms after sampling z" in text
    for fault in ("INPUT", "OUTAGE", "STATE", "INNOVATION"):
        what = re.search(rf"GS_LQG_FAULT_{fault} (.*?)(GS_LQG_FAULT_|Design:)", text)
        assert what is not None and len(what.group(1)) > 80, fault  # a meaning and an action, not only a name
    assert "Design: lqg, source = gimbalstab design, delay_aware = True" in text
    d = design_scenario(s, delay_aware=True)
    m = loop_margins(fixed_gain_loop(s, d.controller(), delay=s.sampling.delay))
    assert f"GM [{m.gain_margin_lower_db:+.2f}, {m.gain_margin_upper_db:+.2f}] dB" in text


@pytest.mark.parametrize("argv", [[], ["--controller", "pi-notch"]])
def test_the_header_cites_no_file_outside_the_package(tmp_path: Path, capsys, argv: list[str]) -> None:
    try:
        main(["codegen", *argv, "--out", str(tmp_path / "c")])
    except SystemExit as exc:
        assert not exc.code
    capsys.readouterr()
    for path in (tmp_path / "c").iterdir():
        text = path.read_text()
        assert not re.search(r"[A-Za-z_]+\.md\b|docs/|DESIGN", text), path.name
    header = next((tmp_path / "c").glob("*.h")).read_text()
    assert "Design: " + ("lqg, the paper's zero-delay design" if not argv else "pi-notch, designed for this config") in _comment(header)


@pytest.mark.parametrize(("controller", "real"), [("lqg", "double"), ("lqg", "float"), ("pi-notch", "double")])
def test_the_example_tracks_a_command_without_saturating(tmp_path: Path, capsys, controller: str, real: str) -> None:
    import subprocess

    from tests.codegen._sil import STRICT, compile_c

    try:
        main(["codegen", "--controller", controller, "--real", real, "--out", str(tmp_path)])
    except SystemExit as exc:
        assert not exc.code
    capsys.readouterr()
    c_file = next(p.name for p in tmp_path.glob("gs_*.c"))
    compile_c([*STRICT, "-O2", "main_example.c", c_file, "-o", "main_example"], cwd=tmp_path)
    out = subprocess.run([str(tmp_path / "main_example")], capture_output=True, text=True, timeout=60, check=True).stdout
    rows = re.findall(r"t = ([0-9.]+) s .*LOS rate = ([-+0-9.]+) rad/s\s+u = ([-+0-9.]+) V", out)
    t, rate, u = (np.array([float(r[i]) for r in rows]) for i in range(3))
    saturation = load().actuator.saturation
    assert np.all(np.abs(u) < 0.5 * saturation)  # a command well inside the saturation, also at its step
    assert np.all(np.abs(rate[t >= 0.15] - 0.005) < 0.05 * 0.005)  # it settled on the commanded rate
    assert np.all(rate[t < 0.05] == 0.0)
    assert len(re.findall(r"fault 0x1 at t = 0\.200 s \(1 so far\)", out)) == 1
