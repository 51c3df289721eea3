"""``simulate`` runs the [[faults]] of its config, as ``faults`` runs them; never ignores them."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from gimbalstab.config import load_faults, load_scenario
from gimbalstab.controllers import lqg_innovation_monitor
from gimbalstab.controllers.fixed_gain import FaultPolicy, FixedGainController
from gimbalstab.design import design_scenario
from gimbalstab.report.pipeline import run_summary
from gimbalstab.sim import sampled_plant, simulate
from tests._helpers import error_lines, run_cli as run

FAULTS = """
[simulation]
duration = 2.0
[[faults]]
kind = "stuck"
value = 0.5
start = 1.0
end = 1.1
[[faults]]
kind = "nan"
start = 1.3
end = 1.35
"""


def _metrics(out: Path) -> dict:
    return json.loads((out / "metrics.json").read_text(encoding="utf-8"))


def test_simulate_injects_the_configs_faults_into_the_fail_safe_controller(tmp_path: Path, capsys) -> None:
    config = tmp_path / "faults.toml"
    config.write_text(FAULTS, encoding="utf-8")
    code, stdout, err = run(["simulate", "--config", str(config), "--out", str(tmp_path / "f")], capsys)
    assert code == 0 and error_lines(err) == [], err
    faulted = _metrics(tmp_path / "f")
    assert faulted["faults"] == "stuck at 0.5 V, 1-1.1 s; nan, 1.3-1.35 s"
    assert "stuck at 0.5 V, 1-1.1 s; nan, 1.3-1.35 s" in stdout

    # The same run, built by hand: the config's LQG with the fail-safe checks and its monitor, as `faults` runs it.
    s = load_scenario(config)
    lqg = design_scenario(s)
    ctl = FixedGainController(lqg.controller(), faults=FaultPolicy(), monitor=lqg_innovation_monitor(lqg, s.monitor))
    result = simulate(sampled_plant(s), ctl, duration=s.simulation.duration, rng=np.random.default_rng(s.simulation.seed),
                      faults=load_faults(config))
    expected = run_summary(result, s)
    np.testing.assert_allclose(faulted["los_rate_rms"], expected["los_rate_rms"], rtol=1e-12, atol=0)

    # Without the faults the run differs: a stuck gyro for 0.1 s moves the LOS.
    config.write_text(FAULTS.split("[[faults]]")[0], encoding="utf-8")
    assert run(["simulate", "--config", str(config), "--out", str(tmp_path / "clean")], capsys)[0] == 0
    clean = _metrics(tmp_path / "clean")
    assert "faults" not in clean and faulted["los_rate_rms"] > 2 * clean["los_rate_rms"]


def test_a_fault_after_the_runs_end_is_refused_naming_it(tmp_path: Path, capsys) -> None:
    config = tmp_path / "late.toml"
    config.write_text(FAULTS.replace("start = 1.3", "start = 30.0").replace("end = 1.35", "end = 31.0"), encoding="utf-8")
    code, _, err = run(["simulate", "--config", str(config)], capsys)
    lines = error_lines(err)
    assert code == 2 and len(lines) == 1, err
    assert lines[0].startswith("gimbalstab: error: faults[1].start: the fault starts at 30 s, after the run's end")


def test_a_fault_that_never_ends_runs_to_the_end_without_a_traceback(tmp_path: Path, capsys) -> None:
    config = tmp_path / "forever.toml"
    config.write_text(FAULTS.replace("end = 1.35", "end = 1e300"), encoding="utf-8")
    code, stdout, err = run(["simulate", "--config", str(config)], capsys)
    assert code == 0 and "Traceback" not in err and error_lines(err) == [], err
    assert "nan, 1.3-1e+300 s" in stdout
