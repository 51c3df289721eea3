"""``gimbalstab tradeoff``: bad input is one line and exit 2."""

from __future__ import annotations

import re

import pytest

from tests._helpers import error_lines, run_cli as run


@pytest.mark.parametrize(
    ("argv", "match"),
    [
        (["--delays", "0,0.003"], r"--delays: each must lie in \[0, T\] = \[0, 0\.0025\] s"),
        (["--delays", "-0.001"], r"--delays: each must lie in \[0, T\]"),
        (["--gm", "6,x"], r"--gm: must be comma-separated numbers"),
        (["--gm", "-3"], r"--gm: must be a non-empty list of numbers >= 0 dB"),
        (["--test-seeds", "0"], r"--test-seeds: must lie in \[1, 8\]"),
        (["--pm", "500"], r"--pm: must lie in \[0, 180\) deg"),
        (["--starts", "100"], r"--starts: must be a power of two"),
        (["--restarts", "0"], r"--restarts: must be >= 1"),
        (["--families", "lqg,mpc"], r"--families: must be some of lqg, pi-notch, hinf, found lqg, mpc"),
        (["--hinf-weights", "gain=3"], r"--hinf-weights: must be name=value with a name among"),
        (["--hinf-weights", "control_weight=x"], r"--hinf-weights control_weight: must be a number"),
        (["--hinf-weights", "sensitivity_peak=0.5"], r"--hinf-weights sensitivity_peak: must be >= 1"),
        (["--hinf-weights", "sensitivity_bandwidth_hz=300"],
         r"--hinf-weights sensitivity_bandwidth_hz: at delay 0 s: must lie below the Nyquist frequency 200 Hz"),
    ],
)
def test_bad_tradeoff_arguments(tmp_path, capsys, argv, match):
    code, _, err = run(["tradeoff", *argv, "--out", str(tmp_path / "o")], capsys)
    lines = error_lines(err)
    assert code == 2 and len(lines) == 1, lines
    assert re.search(match, lines[0]), lines[0]
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize(
    ("toml", "match"),
    [
        ("[regulator]\ncontrol_weight = 1e20\n",
         r"^regulator\.control_weight: must lie in \[1\.15e-17, 2\.33e\+06\] \(rad/s\)\^2/V\^2 for this plant, found 1e\+20: "),
        ("[estimator]\nprocess_noise_psd = 1e-50\n",
         r"^estimator\.process_noise_psd, estimator\.measurement_noise_psd: Q / R must lie in \[1\.56e-05, 3\.17e\+18\] "),
    ],
)
def test_weights_outside_their_valid_range_are_refused(tmp_path, capsys, toml, match):
    cfg = tmp_path / "weights.toml"
    cfg.write_text(toml, encoding="utf-8")
    code, _, err = run(["tradeoff", "--config", str(cfg), "--out", str(tmp_path / "o")], capsys)
    lines = error_lines(err)
    assert code == 2 and len(lines) == 1, lines
    assert re.search(match, lines[0].removeprefix("gimbalstab: error: ")), lines[0]
    assert not (tmp_path / "o").exists()


def test_hinf_weights_whose_synthesis_fails_name_the_weight_to_relax(tmp_path, capsys):
    code, _, err = run(["tradeoff", "--hinf-weights", "disturbance_weight=1e6", "--out", str(tmp_path / "o")], capsys)
    lines = error_lines(err)
    assert code == 2 and len(lines) == 1, lines
    assert re.search(r"^--hinf-weights disturbance_weight: at delay 0 s: the H-infinity synthesis failed .*"
                     r"relax this weight: 1e\+06 fails, [0-9.e+]+ succeeds$", lines[0].removeprefix("gimbalstab: error: ")), lines[0]
    assert not (tmp_path / "o").exists()
