"""An engineer's own gimbal, end to end from the command line, one design file through every command.

J = 4.2 in-oz-s^2, a mode at 230 Hz, a 499 Hz gyro, T = 1 ms, T_o = 3 in-oz and one sample of
computation delay: design with delay awareness, survey the trade-off, pick the GM 6 dB LQG,
and run simulate, compare, codegen and sweep with it. Each must have used that design: the
same order, the same rms to 1e-12 as the design rebuilt in process, C tables equal to the file's.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

from gimbalstab.config import load_scenario
from gimbalstab.config.design_file import load_design
from gimbalstab.controllers import PaperLQG
from gimbalstab.report.pipeline import metrics_only_summary
from gimbalstab.sim import sampled_plant
from gimbalstab.tuning.lqg import design_with_weights
from tests._helpers import run_cli as run
from tests.cli.test_design_file_cli import c_table

GIMBAL = """
[gimbal]
inertia = 4.2
[[gimbal.modes]]
frequency_hz = 230.0
damping = 0.01
modal_gain = -0.16
[gyro]
frequency_hz = 499.0
[friction]
coulomb_torque = 3.0
[sampling]
period = 0.001
delay = 0.001
[simulation]
duration = 1.0
"""


@pytest.mark.slow
def test_one_design_file_through_every_command(tmp_path: Path, capsys) -> None:
    config = tmp_path / "gimbal.toml"
    config.write_text(GIMBAL, encoding="utf-8")
    c = ["--config", str(config)]
    outputs = []

    def ok(argv: list[str]) -> str:
        code, out, err = run(argv, capsys)
        assert code == 0, err
        outputs.append(out + err)
        return out

    ok(["design", *c, "--delay-aware", "--out", str(tmp_path / "delay_aware.toml")])
    assert load_design(tmp_path / "delay_aware.toml").form.order == 7
    ok(["tradeoff", *c, "--gm", "6", "--delays", "0.001", "--test-seeds", "1", "--test-duration", "0.6", "--no-refine",
        "--starts", "4", "--restarts", "1", "--no-html", "--out", str(tmp_path / "to")])
    chosen_path = tmp_path / "chosen.toml"
    ok(["design", *c, "--from-tradeoff", str(tmp_path / "to"), "--gm", "6", "--delay", "0.001", "--out", str(chosen_path)])
    chosen = load_design(chosen_path)
    assert chosen.family == "lqg" and chosen.made["gain_margin_db"] == 6.0 and chosen.form.order == 7

    # simulate: the design rebuilt in process from the weights the file records gives the same run.
    ok(["simulate", *c, "--design", str(chosen_path), "--out", str(tmp_path / "sim")])
    simulated = json.loads((tmp_path / "sim" / "metrics.json").read_text())
    s = load_scenario(config)
    w = chosen.made
    lqg = design_with_weights(s, control_weight=w["control_weight"], process_noise=w["process_noise_psd"],
                              input_noise=w["input_noise_psd"], mode_weight=w["mode_weight"],
                              friction_rate=w["friction_rate"])
    expected = metrics_only_summary(sampled_plant(s), PaperLQG(lqg), s)
    np.testing.assert_allclose(simulated["los_rate_rms"], expected["los_rate_rms"], rtol=1e-12, atol=0)

    # compare: its LQG run is the simulate run.
    pi = tmp_path / "to" / "designs" / "pi-notch_delay1ms_gm6dB.toml"
    ok(["compare", *c, "--design", str(chosen_path), "--design", str(pi), "--no-html", "--out", str(tmp_path / "cmp")])
    compared = json.loads((tmp_path / "cmp" / "compare.json").read_text())
    np.testing.assert_allclose(compared["lqg"]["metrics"]["los_rate_rms"], simulated["los_rate_rms"], rtol=1e-12, atol=0)
    assert compared["pi_design"]["kp"] == load_design(pi).made["kp"]

    # codegen: the C tables are the file's.
    out = ok(["codegen", *c, "--design", str(chosen_path), "--out", str(tmp_path / "c")])
    assert "lqg (double, order 7)" in out
    source = (tmp_path / "c" / "gs_lqg.c").read_text()
    for name in ("A_c", "B_c", "C_c", "D_c", "E_c"):
        np.testing.assert_array_equal(c_table(source, name), getattr(chosen.form, name).ravel())

    # sweep: the spec's design key runs the file's controller on every sampled plant.
    spec = tmp_path / "spec.toml"
    spec.write_text('samples = 2\nseed = 3\nduration = 0.6\ndesign = "chosen.toml"\n[scenario]\nconfig = "gimbal.toml"\n'
                    '[parameters."gimbal.inertia"]\ndistribution = "tolerance"\npercent = 5.0\n', encoding="utf-8")
    ok(["sweep", str(spec), "--serial", "--no-html", "--out", str(tmp_path / "sw")])
    manifest = json.loads((tmp_path / "sw" / "manifest.json").read_text())
    assert manifest["spec"]["lqg_form"]["A_c"] == chosen.form.A_c.tolist()

    # Nothing said about this gimbal is the brassboard's: its 166 Hz mode, its 200 Hz Nyquist.
    for text in outputs:
        assert not re.search(r"\b(166|200)(\.0)? Hz", text), text
