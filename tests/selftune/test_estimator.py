"""The mode-frequency estimator: its filters against the paper-form LQG, its likelihoods, its peak."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gimbalstab.controllers import PaperLQG
from gimbalstab.errors import ConfigError
from gimbalstab.selftune import ModeFrequencyEstimator, design_schedule, with_mode_frequency
from gimbalstab.selftune.schedule import design_at_frequency
from gimbalstab.selftune.spec import SelfTuneSpec
from gimbalstab.sim import sampled_plant, simulate


@pytest.fixture(scope="module")
def run_at_160(brassboard):
    """A closed-loop run on a truth with the mode at 160 Hz, under the LQG designed there."""
    s = with_mode_frequency(brassboard, mode=0, frequency_hz=160.0)
    r = simulate(sampled_plant(s), PaperLQG(design_at_frequency(brassboard, mode=0, frequency_hz=160.0)),
                 duration=1.5, rng=np.random.default_rng(7))
    return r


def test_each_filter_is_the_paper_form_filter_of_its_design(narrow_schedule, run_at_160):
    """Two implementations of eqs. (10)-(11): the bank's stacked one and PaperLQG's, fed the same signals."""
    r = run_at_160
    est = ModeFrequencyEstimator(narrow_schedule, forgetting_factor=0.999)
    refs = [PaperLQG(d) for d in narrow_schedule.designs]
    u_prev = 0.0
    for k in range(200):
        est.step(r.measurement[k], r.command[k], u_prev)
        for ref in refs:
            ref.u = u_prev  # the applied control, not its own
            ref.step(r.measurement[k], r.command[k])
        u_prev = r.control[k]
    for i, ref in enumerate(refs):
        np.testing.assert_allclose(est.x_hat[i], ref.x_hat, rtol=1e-10, atol=1e-12 * np.max(np.abs(ref.x_hat)))
        assert est.innovations[i] == pytest.approx(ref.innovation, rel=1e-9, abs=1e-15)


def test_likelihood_is_the_forgotten_gaussian_log_likelihood(narrow_schedule, run_at_160):
    r, lam = run_at_160, 0.99
    est = ModeFrequencyEstimator(narrow_schedule, forgetting_factor=lam)
    S = narrow_schedule.innovation_variances
    nus, u_prev = [], 0.0
    for k in range(300):
        est.step(r.measurement[k], r.command[k], u_prev)
        nus.append(est.innovations.copy())
        u_prev = r.control[k]
    nu = np.array(nus)
    weights = lam ** np.arange(len(nu))[::-1]
    expected = -0.5 * np.sum(weights[:, None] * (nu ** 2 / S + np.log(S)), axis=0)
    np.testing.assert_allclose(est.L, expected, rtol=1e-10)
    applied = np.concatenate([[0.0], r.control[:299]])  # u_{k-1} at each step
    du = np.diff(np.concatenate([[0.0], applied]))  # u_{k-1} - u_{k-2}
    assert est.excitation == pytest.approx((1 - lam) * np.sum(weights * du ** 2), rel=1e-10)


@pytest.mark.parametrize(("peak", "sigma"), [(161.3, 1.7), (150.6, 3.0), (177.9, 0.8)])
def test_a_quadratic_likelihood_gives_its_peak_and_spread(narrow_schedule, peak, sigma):
    est = ModeFrequencyEstimator(narrow_schedule, forgetting_factor=1.0)
    est.L = -0.5 * (narrow_schedule.grid_hz - peak) ** 2 / sigma ** 2
    est._refine()
    assert est.estimate_hz == pytest.approx(peak, abs=1e-9)
    assert est.spread_hz == pytest.approx(sigma, rel=1e-9)


def test_flat_likelihoods_give_no_spread_and_the_nominal_before_data(narrow_schedule):
    est = ModeFrequencyEstimator(narrow_schedule, forgetting_factor=0.999)
    assert est.estimate_hz == 166.0 and math.isinf(est.spread_hz)


@pytest.mark.parametrize("truth_hz", [154.0, 176.0])
def test_the_estimate_finds_the_truth_from_closed_loop_data(brassboard, narrow_schedule, truth_hz):
    """Under the nominal LQG, on a truth off the grid: within 3 % (the largest bias seen on 2 s runs is 2.6 %)."""
    s = with_mode_frequency(brassboard, mode=0, frequency_hz=truth_hz)
    r = simulate(sampled_plant(s), PaperLQG(design_at_frequency(brassboard, mode=0, frequency_hz=166.0)),
                 duration=2.0, rng=np.random.default_rng(3))
    est = ModeFrequencyEstimator(narrow_schedule, forgetting_factor=0.999)
    u_prev = 0.0
    for z, cmd, u in zip(r.measurement, r.command, r.control):
        est.step(z, cmd, u_prev)
        u_prev = u
    assert est.estimate_hz == pytest.approx(truth_hz, rel=0.03)
    assert est.spread_hz < 2.0


def test_a_bad_forgetting_factor_is_refused(narrow_schedule):
    with pytest.raises(ConfigError, match=r"forgetting_factor: must lie in \(0, 1\], found 1\.5"):
        ModeFrequencyEstimator(narrow_schedule, forgetting_factor=1.5)


def test_a_delayed_schedule_is_refused(brassboard):
    import dataclasses

    sch = design_schedule(brassboard, SelfTuneSpec(frequency_range_hz=(160.0, 170.0), grid_points=3))
    d = sch.designs[0]
    delayed = dataclasses.replace(d, plant=dataclasses.replace(d.plant, B1=np.ones_like(d.plant.B0)))
    with pytest.raises(ConfigError, match=r"sampling\.delay"):
        ModeFrequencyEstimator(dataclasses.replace(sch, designs=(delayed, *sch.designs[1:])), forgetting_factor=0.9)
