"""The self-tuning LQG's C, called by the compiled loop each sample, runs as the Python controller does.

Oracle: the reference loop (NumPy) with the Python SelfTuningLQG, on the same truth and seed.
The two controllers agree to about 1e-14 (test_c_sil); the closed loop keeps the difference
small, so the LOS rate must agree to 1e-12 of its peak at every sample.
"""

from __future__ import annotations

import numpy as np
import pytest

from gimbalstab.config.selftune import load_selftune_config
from gimbalstab.errors import SimulationError
from gimbalstab.selftune import design_selftune
from gimbalstab.selftune.c_sil import compiled_selftune
from gimbalstab.selftune.schedule import with_mode_frequency
from gimbalstab.sim import sampled_plant, simulate
from gimbalstab.sim.batch import simulate_batch, simulate_compiled

DURATION = 2.0  # s
U_MAX = 10.0


@pytest.fixture(scope="module")
def design(brassboard):
    return design_selftune(brassboard, load_selftune_config(None)[1])


@pytest.fixture(scope="module")
def compiled(design):
    return compiled_selftune(design, name="gs_selftune_kernel")


def _truth(brassboard, design, scale):
    return sampled_plant(with_mode_frequency(brassboard, mode=design.schedule.mode,
                                             frequency_hz=scale * design.schedule.nominal_hz))


@pytest.mark.parametrize(("scale", "seed"), [(1.0, 3), (0.7, 4), (1.15, 5)])
def test_the_compiled_loop_with_the_c_step_equals_the_reference_with_python(brassboard, design, compiled, scale, seed):
    plant = _truth(brassboard, design, scale)
    py = design.controller()
    ref = simulate(plant, py, duration=DURATION, rng=np.random.default_rng(seed), engine="reference")
    run = simulate_compiled(plant, compiled.external_step(saturation=U_MAX), duration=DURATION,
                            rng=np.random.default_rng(seed))
    peak = np.max(np.abs(ref.los_rate))
    assert ref.diverged_at is None and run.diverged_at is None and peak > 1e-3
    assert np.max(np.abs(run.los_rate - ref.los_rate)) <= 1e-12 * peak
    np.testing.assert_allclose(run.control, ref.control, rtol=0, atol=1e-12 * (np.max(np.abs(ref.control)) + U_MAX))
    assert py.switches  # the supervisor acted: the run is not the fallback's alone
    assert np.all(np.isnan(run.friction_estimate))


def test_a_batch_of_c_steps_equals_single_runs_and_refuses_a_shared_state(brassboard, design, compiled):
    plants = [_truth(brassboard, design, s) for s in (0.8, 1.1)]
    steps = [compiled.external_step(saturation=U_MAX) for _ in plants]
    b = simulate_batch(plants, steps, duration=1.0, rngs=[np.random.default_rng(s) for s in (7, 8)], discard=0.5,
                       workers=2, signals=("los_rate",))
    for r, (p, s) in enumerate(zip(plants, (7, 8))):
        one = simulate_compiled(p, compiled.external_step(saturation=U_MAX), duration=1.0,
                                rng=np.random.default_rng(s))
        np.testing.assert_array_equal(b.signals["los_rate"][r], one.los_rate)
    assert b.los_rate_rms[0] != b.los_rate_rms[1]
    with pytest.raises(SimulationError, match="state of its own"):
        simulate_batch(plants, [steps[0]], duration=1.0, rngs=[np.random.default_rng(s) for s in (7, 8)],
                       discard=0.5)
