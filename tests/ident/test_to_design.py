"""From data to design: the LQG designed on the identified brassboard, run on the true one."""

from __future__ import annotations

import dataclasses
import warnings

import numpy as np
import pytest

from gimbalstab.analysis.margins import fixed_gain_loop, loop_margins
from gimbalstab.design import design_scenario, lqg_fixed_gain
from gimbalstab.errors import ConfigWarning
from gimbalstab.ident import identify
from gimbalstab.sim import sampled_plant
from gimbalstab.sim.batch import simulate_batch
from tests._helpers import load
from tests.ident._data import SUBSTEPS, experiment


@pytest.mark.slow
def test_the_lqg_of_the_identified_plant_performs_as_the_lqg_of_the_true_plant() -> None:
    truth = load()
    measured = load({"sampling": {"substeps": SUBSTEPS}})
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConfigWarning)
        result = identify(experiment(measured, seconds=30, seed=11), scenario=measured, modes=1)
        identified = dataclasses.replace(result.scenario, sampling=truth.sampling)
    on_truth = lqg_fixed_gain(design_scenario(truth))
    on_identified = lqg_fixed_gain(design_scenario(identified))
    plant = sampled_plant(truth)
    rms = [simulate_batch([plant], [form], duration=20.0, rngs=np.random.default_rng(2).spawn(4),
                          discard=0.5).los_rate_rms for form in (on_truth, on_identified)]
    assert np.all(np.isfinite(rms[1]))
    assert rms[1].mean() == pytest.approx(rms[0].mean(), rel=0.05)
    margins = loop_margins(fixed_gain_loop(truth, on_identified, delay=0.0))
    reference = loop_margins(fixed_gain_loop(truth, on_truth, delay=0.0))
    assert margins.stable
    assert margins.phase_margin_deg == pytest.approx(reference.phase_margin_deg, abs=3.0)
    assert margins.gain_margin_upper_db == pytest.approx(reference.gain_margin_upper_db, abs=1.0)
