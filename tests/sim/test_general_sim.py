"""The simulator on plants other than the brassboard: kernel against reference, batch against single run."""

from __future__ import annotations

import numpy as np
import pytest

from gimbalstab.controllers import NoControl, PaperLQG
from gimbalstab.design import design_scenario, lqg_fixed_gain
from gimbalstab.sim import sampled_plant, simulate
from gimbalstab.sim.batch import BATCH_SIGNALS, simulate_batch, simulate_compiled
from tests._plants import rigid, three_mode, two_mode
from tests.sim.test_kernel import SIGNALS, SLOPE, assert_close, both


def test_two_mode_kernel_equals_the_reference_and_beats_no_control() -> None:
    s = two_mode()
    plant, d = sampled_plant(s), design_scenario(s)
    assert plant.Phi.shape == (7, 7) and plant.gyro_rate == 5
    fast, ref = both(plant, PaperLQG(d), duration=1.0)
    assert_close(fast, ref, friction_slope=SLOPE)
    assert ref.diverged_at is None
    free = simulate(plant, NoControl(period=plant.period), duration=1.0, rng=np.random.default_rng(5))
    late = ref.time >= 0.5
    assert np.std(ref.los_rate[late]) < 0.1 * np.std(free.los_rate[late])


def test_two_mode_batch_equals_its_single_runs() -> None:
    s = two_mode()
    plant, form = sampled_plant(s), lqg_fixed_gain(design_scenario(s), friction_estimate=True)
    b = simulate_batch([plant], [form], duration=0.5, rngs=np.random.default_rng(4).spawn(2), discard=0.1,
                       signals=BATCH_SIGNALS, workers=2)
    for r, g in enumerate(np.random.default_rng(4).spawn(2)):
        one = simulate_compiled(plant, form, duration=0.5, rng=g)
        for name in BATCH_SIGNALS:
            np.testing.assert_array_equal(b.signals[name][r], getattr(one, name), err_msg=name)


@pytest.mark.parametrize("make", [rigid, three_mode])
def test_rigid_and_three_mode_gimbals_simulate(make) -> None:
    s = make()
    plant, d = sampled_plant(s), design_scenario(s)
    fast, ref = both(plant, PaperLQG(d), duration=0.6)
    assert_close(fast, ref, names=SIGNALS, friction_slope=SLOPE)
    assert ref.diverged_at is None and np.all(np.abs(ref.los_rate[ref.time > 0.3]) < 0.05)


def test_ideal_gyro_and_bearing_friction_on_two_modes() -> None:
    s = two_mode(gyro={"model": "ideal"}, friction={"relative_rate": "bearing", "law": "lugre"})
    plant, d = sampled_plant(s), design_scenario(s)
    assert plant.gyro_rate == 0 and plant.Phi.shape == (5, 5)  # five states, not the brassboard's five
    fast, ref = both(plant, PaperLQG(d), duration=0.5)
    assert_close(fast, ref, names=SIGNALS, friction_slope=SLOPE)
