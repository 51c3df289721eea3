"""False-alarm rate of the innovation monitor on the nominal brassboard run.

Runs the brassboard LQG as a :class:`~gimbalstab.controllers.FixedGainController` with its
innovation monitor (the preset's ``[monitor]`` keys), in closed loop on the reference
simulator, for several seeds, and counts the samples that pass the gate and the
re-initialisations. Writes ``docs/innovation_monitor.json``; docs/testing.md quotes it.

    python docs/innovation_monitor.py [SEEDS] [DURATION]
"""

from __future__ import annotations

import json
import sys
import time
import warnings
from pathlib import Path

import numpy as np

from gimbalstab.config import load_scenario
from gimbalstab.controllers import FixedGainController, lqg_innovation_monitor
from gimbalstab.design import design_scenario, lqg_fixed_gain
from gimbalstab.sim import sampled_plant, simulate

HERE = Path(__file__).resolve().parent


def main(seeds: int, duration: float) -> dict:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        scenario = load_scenario()
    design = design_scenario(scenario)
    form, monitor = lqg_fixed_gain(design), lqg_innovation_monitor(design, scenario.monitor)
    plant = sampled_plant(scenario)
    runs = []
    for seed in range(seeds):
        ctrl = FixedGainController(form, monitor=monitor)
        peak = [0.0]

        class Watched:  # the controller, recording the largest gate statistic
            period = ctrl.period

            def reset(self) -> None:
                ctrl.reset()

            def step(self, z: float, cmd: float) -> float:
                u = ctrl.step(z, cmd)
                peak[0] = max(peak[0], ctrl.monitor_state.statistic)
                return u

        start = time.perf_counter()
        result = simulate(plant, Watched(), duration=duration, rng=np.random.default_rng(seed), engine="reference")
        watch = ctrl.monitor_state
        runs.append({
            "seed": seed, "samples": len(result.time), "violations": watch.n_violations, "reinits": watch.n_reinits,
            "peak_statistic_over_threshold": peak[0] / monitor.threshold, "wall_s": time.perf_counter() - start,
        })
        print(runs[-1], flush=True)
    samples = sum(r["samples"] for r in runs)
    violations = sum(r["violations"] for r in runs)
    return {
        "monitor": vars(scenario.monitor), "threshold": monitor.threshold, "seeds": seeds, "duration_s": duration,
        "samples": samples, "violations": violations, "false_alarm_rate": violations / samples,
        "reinits": sum(r["reinits"] for r in runs), "runs": runs,
    }


if __name__ == "__main__":
    out = main(int(sys.argv[1]) if len(sys.argv) > 1 else 8, float(sys.argv[2]) if len(sys.argv) > 2 else 20.0)
    (HERE / "innovation_monitor.json").write_text(json.dumps(out, indent=2) + "\n", encoding="utf-8")
    print({k: v for k, v in out.items() if k != "runs"})
