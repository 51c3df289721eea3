"""The self-tuning LQG in the closed loop: bumpless start on the fallback, and stable where the paper's is not."""

from __future__ import annotations

import numpy as np
import pytest

from gimbalstab.analysis.metrics import run_metrics
from gimbalstab.controllers import Controller, PaperLQG
from gimbalstab.errors import ConfigError
from gimbalstab.selftune import FallbackSpec, SelfTuneSpec, design_selftune, fallback_design, with_mode_frequency
from gimbalstab.selftune.schedule import design_at_frequency
from gimbalstab.sim import sampled_plant, simulate


@pytest.fixture(scope="module")
def wide(brassboard):
    """Eight designs from 108 to 180 Hz, checked, with the default fallback."""
    return design_selftune(brassboard, SelfTuneSpec(frequency_range_hz=(108.0, 180.0), grid_points=8,
                                                    max_rms_loss=0.05))


def test_it_is_a_controller(wide):
    c = wide.controller()
    assert isinstance(c, Controller) and c.period == 0.0025
    assert np.isnan(c.friction_estimate) or c.friction_estimate == 0.0


def test_until_the_first_switch_it_is_the_fallback_lqg(brassboard, wide):
    plant = sampled_plant(brassboard)
    c = wide.controller()
    r = simulate(plant, c, duration=1.5, rng=np.random.default_rng(11))
    alone = simulate(plant, PaperLQG(wide.fallback), duration=1.5, rng=np.random.default_rng(11))
    first = c.switches[0]
    assert first.to == "scheduled"
    before = r.time < first.time
    assert before.sum() > 10
    peak = np.max(np.abs(alone.control[before]))
    np.testing.assert_allclose(r.control[before], alone.control[before], rtol=0, atol=1e-12 * peak)
    np.testing.assert_allclose(r.friction_estimate[before], alone.friction_estimate[before], rtol=1e-9, atol=1e-12)


def test_the_trace_agrees_with_the_switch_log(brassboard, wide):
    c = wide.controller()
    simulate(sampled_plant(brassboard), c, duration=1.5, rng=np.random.default_rng(12))
    tr = c.trace()
    assert len(tr.time) == 600
    flips = tr.time[1:][np.diff(tr.scheduled.astype(int)) != 0]
    np.testing.assert_allclose(flips, [s.time for s in tr.switches], atol=1e-12)
    lo, hi = wide.schedule.range_hz
    assert np.all((tr.scheduled_hz >= lo) & (tr.scheduled_hz <= hi))
    assert np.max(np.abs(np.diff(tr.scheduled_hz))) <= wide.spec.supervisor.rate_limit * 0.0025 * (1 + 1e-9)


def test_stable_where_the_papers_lqg_is_not(brassboard, wide):
    """Mode at 0.7 of nominal (116 Hz): the paper's LQG limit-cycles; the self-tuning LQG is near the oracle."""
    truth = with_mode_frequency(brassboard, mode=0, frequency_hz=0.7 * 166.0)
    plant, seed, T = sampled_plant(truth), 21, 3.0
    paper = simulate(plant, PaperLQG(design_at_frequency(brassboard, mode=0, frequency_hz=166.0)), duration=T,
                     rng=np.random.default_rng(seed))
    m = run_metrics(paper, discard=0.5, saturation=10.0)
    assert m.diverged or m.saturated or m.los_rate_rms > 10 * 1.5e-3
    c = wide.controller()
    r = simulate(plant, c, duration=T, rng=np.random.default_rng(seed))
    oracle = simulate(plant, PaperLQG(design_at_frequency(brassboard, mode=0, frequency_hz=0.7 * 166.0)),
                      duration=T, rng=np.random.default_rng(seed))
    assert r.diverged_at is None
    late = r.time >= 1.5  # after the hand-over (about 0.8 s)
    assert c.trace().scheduled[late].all()
    ratio = np.sqrt(np.mean(r.los_rate[late] ** 2) / np.mean(oracle.los_rate[late] ** 2))
    assert ratio < 1.15
    assert np.mean(c.trace().scheduled_hz[late]) == pytest.approx(0.7 * 166.0, rel=0.03)


def test_a_fallback_that_is_not_robust_is_refused(brassboard):
    spec = SelfTuneSpec(frequency_range_hz=(108.0, 180.0), grid_points=4,
                        fallback=FallbackSpec(control_weight=1e-7, input_noise_psd=0.0))  # the paper's weights
    with pytest.raises(ConfigError, match=r"selftune\.fallback: the fallback LQG .* not robust over the range"):
        fallback_design(brassboard, spec)


@pytest.mark.parametrize(("fallback", "key"), [
    (FallbackSpec(control_weight=1e20, input_noise_psd=0.0), "selftune.fallback.control_weight"),
    (FallbackSpec(control_weight=1e-5, input_noise_psd=1e30), "selftune.fallback.input_noise_psd"),
])
def test_a_fallback_weight_out_of_its_range_names_the_fallbacks_key(brassboard, fallback, key):
    spec = SelfTuneSpec(frequency_range_hz=(108.0, 180.0), grid_points=4, fallback=fallback)
    with pytest.raises(ConfigError, match=rf"^{key.replace('.', '[.]')}: must lie in \["):
        fallback_design(brassboard, spec)
