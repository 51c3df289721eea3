"""``gimbalstab tune`` and ``gimbalstab compare`` from the command line: outputs and exit code 2."""

from __future__ import annotations

import json
import re

import pytest

from tests._helpers import error_lines as errors, run_cli as run


SMALL = ["--kp-grid", "3,4", "--corner-grid", "6,12", "--radius-grid", "0.99", "--train-duration", "1"]


def test_tune_writes_a_design_that_compare_reads(tmp_path, capsys):
    design = tmp_path / "pi.toml"
    code, out, err = run(["tune", *SMALL, "--test-seeds", "2", "--test-duration", "1", "--out", str(design)], capsys)
    assert code == 0, err
    assert "test LOS-rate rms over 2 seeds" in out and design.exists()
    code, out, err = run(["compare", "--design", str(design), "--duration", "2", "--out", str(tmp_path / "cmp")], capsys)
    assert code == 0, err
    d = json.loads((tmp_path / "cmp" / "compare.json").read_text())
    assert d["pi_design"]["kp"] in (3.0, 4.0) or 2.0 < d["pi_design"]["kp"] < 6.0
    assert "PI / LQG" in out


@pytest.mark.parametrize(
    "argv, match",
    [
        (["tune", *SMALL, "--min-gm", "40", "--test-seeds", "0"], r"no PI \+ notch on the coarse grid meets GM >= 40 dB"),
        (["tune", *SMALL, "--notch", "250", "--test-seeds", "0"], r"Nyquist"),
        (["tune", *SMALL[:4], "--radius-grid", "1.2", "--test-seeds", "0"], r"--radius-grid: pole radius must lie in \(0, 1\)"),
        (["tune", *SMALL, "--min-pm", "200", "--test-seeds", "0"], r"--min-pm: must lie in \[0, 180\) deg"),
        (["tune", *SMALL, "--train-seed", "101"], r"--train-seed: the training seed 101 is among the test seeds"),
    ],
)
def test_bad_tuner_input_is_one_line_and_exit_2(argv, match, tmp_path, capsys):
    code, _, err = run([*argv, "--out", str(tmp_path / "x.toml")], capsys)
    assert code == 2
    lines = errors(err)
    assert len(lines) == 1 and lines[0].startswith("gimbalstab: error: ")
    assert re.search(match, lines[0]), lines[0]


@pytest.mark.parametrize(
    "body, match",
    [
        ("[pi_notch]\nkp = 1.0\nintegral_corner_hz = 1.0\nperiod = 0.0025\nsaturation = 10.0\n"
         "[[pi_notch.notches]]\nfrequency_hz = 250.0\nradius = 0.9\n", r"notches\[0\]\.frequency_hz: .*Nyquist"),
        ("[pi_notch]\nkp = 1.0\nintegral_corner_hz = 1.0\nperiod = 0.0025\nsaturation = 10.0\n"
         "[[pi_notch.notches]]\nfrequency_hz = 166.0\nradius = 1.0\n", r"radius: pole radius must lie in \(0, 1\)"),
        ("[pi_notch\n", r"not valid TOML"),
    ],
)
def test_bad_compare_design_is_one_line_and_exit_2(body, match, tmp_path, capsys):
    path = tmp_path / "bad.toml"
    path.write_text(body)
    code, _, err = run(["compare", "--design", str(path), "--duration", "1", "--out", str(tmp_path / "o")], capsys)
    assert code == 2
    lines = errors(err)
    assert len(lines) == 1 and re.search(match, lines[0]), lines


def test_compare_missing_design_file_exit_2(tmp_path, capsys):
    code, _, err = run(["compare", "--design", str(tmp_path / "none.toml"), "--out", str(tmp_path / "o")], capsys)
    assert code == 2 and "design file not found" in err
