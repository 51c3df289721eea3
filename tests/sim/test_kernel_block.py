"""Blocks of default-configuration runs (sim.kernel_block) against the per-run kernel, bit for bit."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from gimbalstab.controllers import NoControl, fixed_gain_form_of
from gimbalstab.design import LQGDesign, lqg_fixed_gain
from gimbalstab.errors import ConfigWarning
from gimbalstab.params import Scenario
from gimbalstab.sim import batch, kernel, kernel_block, sampled_plant
from gimbalstab.sim.batch import BATCH_SIGNALS, simulate_batch

METRICS = ("los_rate_rms", "los_rate_peak", "gyro_output_rms", "control_rms", "saturation_fraction",
           "friction_estimate_rms_error", "friction_estimate_correlation", "diverged_at")


def test_blocks_equal_the_per_run_kernel_with_mixed_plants_and_divergence(
    scenario: Scenario, design: LQGDesign, monkeypatch: pytest.MonkeyPatch
) -> None:
    weak = dataclasses.replace(scenario.friction, coulomb_torque=1.0)
    with pytest.warns(ConfigWarning, match="Nyquist"):
        weak_scenario = dataclasses.replace(scenario, friction=weak)
    plants = [sampled_plant(scenario), sampled_plant(weak_scenario)]
    form = lqg_fixed_gain(design, friction_estimate=True)
    wild = dataclasses.replace(form, C_c=-50.0 * np.asarray(form.C_c))  # diverges near 0.92 s
    runs = 2 * kernel_block.LANES + 3  # two blocks and three single runs
    forms = [wild if r in (1, 20) else form for r in range(runs)]
    kw = dict(plants=[plants[r % 3 == 1] for r in range(runs)], forms=forms, duration=1.2, discard=0.3,
              signals=BATCH_SIGNALS, workers=2)
    blocked = simulate_batch(rngs=np.random.default_rng(4).spawn(runs), **kw)  # type: ignore[arg-type]
    monkeypatch.setattr(batch.KB, "advance_batch", kernel.advance_batch)
    per_run = simulate_batch(rngs=np.random.default_rng(4).spawn(runs), **kw)  # type: ignore[arg-type]
    assert list(np.flatnonzero(per_run.diverged)) == [1, 20]
    for name in BATCH_SIGNALS:
        np.testing.assert_array_equal(blocked.signals[name], per_run.signals[name], err_msg=name)
    for name in METRICS:
        np.testing.assert_array_equal(getattr(blocked, name), getattr(per_run, name), err_msg=name)


def test_only_the_default_configuration_is_blocked(scenario: Scenario) -> None:
    p = sampled_plant(scenario)
    form = fixed_gain_form_of(NoControl(period=p.period))
    assert form is not None
    run = batch.pack(p, form, N=4, rng=np.random.default_rng(0), command=(0.0, 0.0), discard=0.0,
                     record=False, record_substeps=False)
    assert kernel_block.in_default_case(run.ints, run.Phi, run.fric_p, run.q.shape[1])
    ints = run.ints.copy()
    ints[kernel.I_REC_SUB] = 1
    assert not kernel_block.in_default_case(ints, run.Phi, run.fric_p, run.q.shape[1])
    ints = run.ints.copy()
    ints[kernel.I_FCODE] = 1
    assert not kernel_block.in_default_case(ints, run.Phi, run.fric_p, run.q.shape[1])
