"""CPU time of the compiled loop with the base gyro off (and on, where the code has it).

Not a test: it prints figures and never fails on a time. To compare a branch with main, run it
alternately under each source tree and compare the "off" lines (CPU time, ``time.thread_time``):

    PYTHONPATH=/path/to/main/src python benchmarks/bench_base_gyro.py
    PYTHONPATH=src python benchmarks/bench_base_gyro.py
"""

from __future__ import annotations

import dataclasses
import time
import warnings

import numpy as np

import gimbalstab
from gimbalstab.config import load_scenario
from gimbalstab.controllers import FixedGainController
from gimbalstab.design import design_scenario, lqg_fixed_gain
from gimbalstab.design.fixed_gain import FixedGainForm
from gimbalstab.params import Scenario
from gimbalstab.sim import sampled_plant, simulate

ROUNDS, SEEDS, DURATION = 5, 4, 20.0


def ms_per_simulated_second(scenario: Scenario, form: FixedGainForm) -> tuple[float, float]:
    """(min, median) over rounds of CPU ms per simulated second, 4 seeds x 20 s per round."""
    plant = sampled_plant(scenario)
    simulate(plant, FixedGainController(form, faults=None), duration=1.0, rng=np.random.default_rng(0))
    times = []
    for _ in range(ROUNDS):
        t0 = time.thread_time()
        for seed in range(SEEDS):
            simulate(plant, FixedGainController(form, faults=None), duration=DURATION,
                     rng=np.random.default_rng(seed))
        times.append((time.thread_time() - t0) / (SEEDS * DURATION) * 1e3)
    return min(times), float(np.median(times))


def main() -> None:
    warnings.simplefilter("ignore")  # the brassboard's near-Nyquist ConfigWarning
    s = load_scenario()
    form = lqg_fixed_gain(design_scenario(s), friction_estimate=True)
    print(gimbalstab.__file__)
    print("off: ms CPU per simulated s, min %.3f median %.3f" % ms_per_simulated_second(s, form))
    if hasattr(s, "base_gyro"):
        on = dataclasses.replace(s, base_gyro=dataclasses.replace(s.base_gyro, enabled=True))
        print("on:  ms CPU per simulated s, min %.3f median %.3f" % ms_per_simulated_second(on, form))


if __name__ == "__main__":
    main()
