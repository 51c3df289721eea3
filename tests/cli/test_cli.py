"""The command line: output contracts, and one line plus exit code 2 for every bad input."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tests._helpers import error_lines, run_cli as run


def test_design_json_contract(capsys):
    code, out, _ = run(["design", "--json"], capsys)
    assert code == 0
    d = json.loads(out)
    assert set(d) == {
        "Ad", "Bd", "B0", "B1", "C", "K", "G", "command_gain", "previous_control_gain", "states",
        "estimator_poles", "regulator_poles", "delay", "margins",
    }
    assert np.shape(d["Ad"]) == (6, 6)
    for key in ("Bd", "B0", "B1", "C", "K", "G"):
        assert np.shape(d[key]) == (6,)
    assert d["B0"] == d["Bd"] and not any(d["B1"]) and d["previous_control_gain"] == 0.0  # no delay
    assert np.shape(d["estimator_poles"]) == (6, 2) and np.shape(d["regulator_poles"]) == (3, 2)
    np.testing.assert_allclose(d["command_gain"], 47.988, rtol=1e-4)
    np.testing.assert_allclose(d["G"][0], 418.9354, rtol=1e-6)


def test_design_table_prints_gains(capsys):
    code, out, _ = run(["design"], capsys)
    assert code == 0
    assert "+4.189354e+02" in out and "command gain g1/K_G = 47.988" in out


def test_simulate_writes_signals_and_metrics(tmp_path, capsys):
    code, out, _ = run(["simulate", "--duration", "1", "--seed", "3", "--out", str(tmp_path)], capsys)
    assert code == 0
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert 0 < metrics["los_rate_rms"] < 5e-3
    assert (tmp_path / "signals.csv").exists() and "los_rate_rms" in out


def test_simulate_without_control_has_no_friction_estimate(tmp_path, capsys):
    code, _, _ = run(["simulate", "--controller", "none", "--duration", "1", "--out", str(tmp_path)], capsys)
    assert code == 0
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert metrics["control_rms"] == 0.0 and "friction_estimate_correlation" not in metrics


def toml(tmp_path: Path, text: str) -> str:
    path = tmp_path / "bad.toml"
    path.write_text(text, encoding="utf-8")
    return str(path)


BAD_CONFIGS = {
    "missing file": (None, r"config file not found"),
    "unknown key": ("[gimbal]\ninertai = 1.0\n", r"gimbal\.inertai: unknown key"),
    "NaN": ("[gyro]\nscale_factor = nan\n", r"gyro\.scale_factor: must be a finite number, found NaN"),
    "negative inertia": ("[gimbal]\ninertia = -7.34\n", r"gimbal\.inertia: must be > 0"),
    "zero R": ("[estimator]\nmeasurement_noise_psd = 0.0\n", r"estimator\.measurement_noise_psd: must be > 0"),
    "period too long": ("[sampling]\nperiod = 0.005\n", r"sampling\.period: Nyquist frequency 100 Hz is below"),
}


@pytest.mark.parametrize("command", ["design", "simulate", "reproduce"])
@pytest.mark.parametrize("case", sorted(BAD_CONFIGS))
def test_bad_config_is_one_line_and_exit_2(tmp_path, capsys, command, case):
    text, match = BAD_CONFIGS[case]
    path = str(tmp_path / "absent.toml") if text is None else toml(tmp_path, text)
    code, out, err = run([command, "--config", path, "--out", str(tmp_path / "o")] if command != "design" else [command, "--config", path], capsys)
    lines = error_lines(err)
    assert code == 2
    assert len(lines) == 1 and lines[0].startswith("gimbalstab: error: ")
    assert __import__("re").search(match, lines[0])
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize(
    ("argv", "match"),
    [
        (["simulate", "--controller", "pid"], r"--controller"),
        (["simulate", "--duration", "abc"], r"--duration"),
        (["simulate", "--duration", "-1"], r"simulation\.duration: must be > 0"),
        (["simulate", "--seed", "-4"], r"simulation\.seed: must be >= 0"),
        (["design", "--frobnicate"], r"No such option"),
        (["launch"], r"No such command"),
    ],
)
def test_bad_arguments_are_one_line_and_exit_2(capsys, argv, match):
    code, _, err = run(argv, capsys)
    lines = error_lines(err)
    assert code == 2 and len(lines) == 1
    assert __import__("re").search(match, lines[0])


def test_unwritable_output_directory(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("not a directory")
    code, _, err = run(["simulate", "--duration", "20", "--out", str(blocker / "sub")], capsys)
    lines = error_lines(err)
    assert code == 2 and len(lines) == 1 and "file" in lines[0]


def test_installed_script_prints_no_traceback(tmp_path):
    proc = subprocess.run(
        [sys.executable, "-m", "gimbalstab", "design", "--config", str(tmp_path / "none.toml")],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    assert proc.stderr.strip().splitlines()[-1].startswith("gimbalstab: error: config file not found")


def test_version(capsys):
    code, out, _ = run(["--version"], capsys)
    assert code == 0 and out.startswith("gimbalstab ")


def test_progress_draws_on_a_terminal_and_erases_itself(capsys):
    from gimbalstab.cli.app import Progress

    bar = Progress(enabled=True)
    bar("lqg", 0.5)
    bar("lqg", 1.0)
    bar.close()
    err = capsys.readouterr().err
    assert "lqg [" in err and " 50%" in err and "100%" in err
    assert err.endswith("\r")


def test_progress_is_silent_off_a_terminal(capsys):
    from gimbalstab.cli.app import Progress

    bar = Progress(enabled=False)
    bar("lqg", 0.5)
    bar.close()
    assert capsys.readouterr().err == ""


def test_simulate_is_quiet_when_not_on_a_terminal(capsys):
    code, _, err = run(["simulate", "--duration", "1"], capsys)
    assert code == 0 and "[" not in "\n".join(error_lines(err))  # no progress bar; the warning names modes[0]


def test_design_reports_the_paper_designs_fragile_margins(capsys):
    code, out, _ = run(["design", "--json"], capsys)
    m = json.loads(out)["margins"]
    assert code == 0 and m["stable"]
    np.testing.assert_allclose(m["gain_margin_upper_db"], 2.72, atol=0.01)
    np.testing.assert_allclose(m["gain_margin_lower_db"], -23.38, atol=0.01)
    np.testing.assert_allclose(m["phase_margin_deg"], 24.56, atol=0.01)
    np.testing.assert_allclose(m["delay_margin_s"], 1.137e-3, rtol=2e-3)
    assert m["max_controller_pole_radius"] > 1.0  # the paper's controller is itself unstable
    code, out, _ = run(["design"], capsys)
    assert "less than one sample of extra computation delay destabilises this design" in out


def test_design_delay_aware_at_a_full_sample(tmp_path, capsys):
    cfg = tmp_path / "d.toml"
    cfg.write_text("[sampling]\ndelay = 0.0025\n[regulator]\ncontrol_weight = 1e-5\n", encoding="utf-8")
    code, out, _ = run(["design", "--config", str(cfg), "--delay-aware", "--ltr", "100", "--json"], capsys)
    d = json.loads(out)
    assert code == 0 and d["delay"] == 0.0025
    assert np.allclose(d["B0"], 0.0) and d["previous_control_gain"] != 0.0
    assert d["margins"]["stable"] and d["margins"]["phase_margin_deg"] >= 40.0
    assert d["margins"]["gain_margin_upper_db"] >= 6.0
    code, out, _ = run(["design", "--config", str(cfg)], capsys)  # the paper's design at that delay
    assert code == 0 and "UNSTABLE" in out


def test_ltr_needs_delay_aware(capsys):
    code, _, err = run(["design", "--ltr", "10"], capsys)
    assert code == 2 and "--ltr: loop-transfer recovery needs --delay-aware" in error_lines(err)[0]


def test_a_warning_is_printed_once_per_command(capsys) -> None:
    """The tradeoff builds its scenario more than once; its near-Nyquist warning used to print twice."""
    from gimbalstab.cli.app import _show_warning

    for _ in range(3):
        _show_warning("a thing to say once", UserWarning, "f.py", 1)
    assert capsys.readouterr().err.count("a thing to say once") == 1
    code, _, err = run(["design"], capsys)
    assert code == 0 and err.count("Nyquist") == 1
    code, _, err = run(["design"], capsys)  # a new command says it again
    assert code == 0 and err.count("Nyquist") == 1
