"""The base gyro's feed-forward off its nominal: a wrong T_o and a noisier base gyro (docs/base-sensor.md).

The designs are the 6 dB, no-delay LQGs that ``gimbalstab tradeoff --sensors gyro,gyro+base``
found (their weights, rounded, are this test's inputs; measured with the margin-tight search of
docs/tradeoff.md). Only the orderings that the measurement shows by more than 5 standard errors of
the paired (same-seed) difference are asserted; T_o off by 30 % is not asserted better than no
sensor: at 0.7x it is by 3.4 standard errors, at 1.3x not at all (docs/base-sensor.md gives the
figures).
"""

from __future__ import annotations

import dataclasses
import math
import warnings

import numpy as np
import pytest

from gimbalstab.config import load_scenario
from gimbalstab.design.fixed_gain import lqg_fixed_gain
from gimbalstab.params import Scenario
from gimbalstab.tuning.evaluate import evaluate_seeds
from gimbalstab.tuning.lqg import design_with_weights

SEEDS = tuple(range(201, 207))  # neither the training seed (1) nor the trade-off's test seeds (101-108)
WITH_BASE = {"control_weight": 1.75e-7, "process_noise": 1.35, "input_noise": 5.47e4, "mode_weight": 0.0,
             "friction_rate": 53.6}
WITHOUT = {"control_weight": 2.03e-5, "process_noise": 75.1, "input_noise": 0.0, "mode_weight": 1.99,
           "friction_rate": 4.94}


@pytest.fixture(scope="module")
def rms() -> dict[str, np.ndarray]:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the brassboard's near-Nyquist mode, at each scenario built
        return _measure()


def _measure() -> dict[str, np.ndarray]:
    base = load_scenario()
    t_o, psd = base.friction.coulomb_torque, base.base_gyro.psd

    def sensor(**keys: object) -> Scenario:
        return dataclasses.replace(base, base_gyro=dataclasses.replace(base.base_gyro, enabled=True, **keys))

    def run(weights: dict[str, float], s: Scenario) -> np.ndarray:
        form = lqg_fixed_gain(design_with_weights(base, **weights), friction_estimate=True)
        return evaluate_seeds(form, scenario=s, seeds=SEEDS, duration=10.0).rms

    return {
        "no sensor": run(WITHOUT, base),
        "nominal": run(WITH_BASE, sensor()),
        "T_o 0.7x": run(WITH_BASE, sensor(coulomb_torque=0.7 * t_o)),
        "T_o 1.3x": run(WITH_BASE, sensor(coulomb_torque=1.3 * t_o)),
        "noise 3x": run(WITH_BASE, sensor(psd=9.0 * psd)),
        "noise 10x": run(WITH_BASE, sensor(psd=100.0 * psd)),
    }


@pytest.mark.parametrize(("better", "worse"), [
    ("nominal", "no sensor"),
    ("nominal", "noise 3x"),
    ("noise 3x", "noise 10x"),
    ("noise 3x", "no sensor"),
    ("nominal", "T_o 0.7x"),
    ("nominal", "T_o 1.3x"),
])
def test_the_ordering_holds_by_five_standard_errors(rms: dict[str, np.ndarray], better: str, worse: str) -> None:
    d = rms[worse] - rms[better]  # paired: the same seeds, so the base motion's luck cancels
    se = float(np.std(d, ddof=1)) / math.sqrt(len(d))
    assert np.all(np.isfinite(d)) and float(np.mean(d)) > 5.0 * se, (better, worse, rms[better], rms[worse])
