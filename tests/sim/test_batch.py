"""Batched compiled runs: each run equals its single run; metrics equal the analysis layer's."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from gimbalstab.analysis import friction_estimate_metrics, run_metrics
from gimbalstab.controllers import NoControl, PaperLQG, fixed_gain_form_of
from gimbalstab.design import LQGDesign, lqg_fixed_gain
from gimbalstab.errors import ConfigWarning, SimulationError
from gimbalstab.params import Scenario
from gimbalstab.sim import sampled_plant, simulate
from gimbalstab.sim.batch import BATCH_SIGNALS, simulate_batch, simulate_compiled
from tests.sim.test_kernel import SIGNALS, SLOPE, assert_close

DISCARD = 0.2


def test_each_run_is_its_single_run_and_metrics_match(scenario: Scenario, design: LQGDesign) -> None:
    plant = sampled_plant(scenario)
    form = lqg_fixed_gain(design, friction_estimate=True)
    b = simulate_batch(
        [plant], [form], duration=1.5, rngs=np.random.default_rng(11).spawn(3), discard=DISCARD,
        signals=BATCH_SIGNALS, workers=2,
    )
    assert b.runs == 3 and b.time.shape == (600,)
    for r, (g, h) in enumerate(zip(np.random.default_rng(11).spawn(3), np.random.default_rng(11).spawn(3))):
        # a batch runs the single run's function: bit for bit the single run as `simulate` makes it,
        # and to rounding the single run stepped substep by substep (no closed-form samples)
        one = simulate(plant, PaperLQG(design), duration=1.5, rng=h, engine="compiled")
        stepped = simulate_compiled(plant, form, duration=1.5, rng=g, closed_form=False)
        for name in BATCH_SIGNALS:
            np.testing.assert_array_equal(b.signals[name][r], getattr(one, name), err_msg=name)
        assert_close(one, stepped, names=SIGNALS, friction_slope=SLOPE)
        m = run_metrics(one, discard=DISCARD, saturation=design.saturation)
        fe = friction_estimate_metrics(one, discard=DISCARD)
        for name, expected in [
            ("los_rate_rms", m.los_rate_rms), ("los_rate_peak", m.los_rate_peak),
            ("gyro_output_rms", m.gyro_output_rms), ("control_rms", m.control_rms),
            ("friction_estimate_rms_error", fe.rms_error),
        ]:
            assert getattr(b, name)[r] == pytest.approx(expected, rel=1e-12, abs=0.0), name
        assert np.isfinite(fe.correlation)
        assert b.friction_estimate_correlation[r] == pytest.approx(fe.correlation, rel=0.0, abs=1e-9)
        assert b.saturation_fraction[r] == m.saturation_fraction and not b.diverged[r]
    assert len(set(np.round(b.los_rate_rms, 12))) == 3  # the seeds differ


def test_parameter_sets_and_worker_count(scenario: Scenario, design: LQGDesign) -> None:
    weak = dataclasses.replace(scenario.friction, coulomb_torque=1.0)
    with pytest.warns(ConfigWarning, match="Nyquist"):
        weak_scenario = dataclasses.replace(scenario, friction=weak)
    plants = [sampled_plant(scenario), sampled_plant(weak_scenario)]
    form = lqg_fixed_gain(design, friction_estimate=True)
    kw = dict(duration=0.4, discard=DISCARD, signals=("los_rate", "friction"))
    two = simulate_batch(plants, [form], rngs=np.random.default_rng(3).spawn(2), workers=2, **kw)
    one = simulate_batch(plants, [form], rngs=np.random.default_rng(3).spawn(2), workers=1, **kw)
    for name in ("los_rate", "friction"):
        np.testing.assert_array_equal(two.signals[name], one.signals[name])
    assert np.nanmax(np.abs(two.signals["friction"][1])) <= 1.0 + 1e-12
    assert np.nanmax(np.abs(two.signals["friction"][0])) > 1.0
    for r, g in enumerate(np.random.default_rng(3).spawn(2)):
        ref = simulate(plants[r], PaperLQG(design), duration=0.4, rng=g, engine="reference")
        np.testing.assert_allclose(two.signals["los_rate"][r], ref.los_rate, rtol=0.0,
                                   atol=1e-12 * np.max(np.abs(ref.los_rate)))


def test_metrics_only_by_default_and_substeps_on_request(scenario: Scenario) -> None:
    plant = sampled_plant(scenario)
    form = fixed_gain_form_of(NoControl(period=plant.period))
    assert form is not None
    b = simulate_batch([plant], [form], duration=0.1, rngs=np.random.default_rng(1).spawn(3), discard=0.0)
    assert b.signals == {} and b.substep_los_rate.shape == (3, 0)
    assert np.all(np.isnan(b.friction_estimate_correlation)) and np.all(b.control_rms == 0.0)
    s = simulate_batch([plant], [form], duration=0.1, rngs=np.random.default_rng(1).spawn(3), discard=0.0,
                       record_substeps=True)
    assert s.substep_los_rate.shape == (3, 40 * plant.substeps)
    # a substep record steps every substep, so to rounding of the closed-form samples
    np.testing.assert_allclose(s.los_rate_rms, b.los_rate_rms, rtol=1e-12, atol=0.0)


def test_diverged_runs_are_flagged(scenario: Scenario, design: LQGDesign) -> None:
    f = lqg_fixed_gain(design, friction_estimate=True)
    bad = dataclasses.replace(f, C_c=8.0 * f.C_c, D_c=8.0 * f.D_c, saturation=1e6)
    b = simulate_batch([sampled_plant(scenario)], [f, bad], duration=0.5, rngs=np.random.default_rng(2).spawn(2),
                       discard=0.0)
    assert list(b.diverged) == [False, True]
    assert np.isnan(b.diverged_at[0]) and 0.0 < b.diverged_at[1] < 0.5


def test_batch_errors(scenario: Scenario, design: LQGDesign) -> None:
    plant = sampled_plant(scenario)
    form = lqg_fixed_gain(design, friction_estimate=True)
    g = np.random.default_rng(1)
    with pytest.raises(SimulationError, match="one distinct generator per run"):
        simulate_batch([plant], [form], duration=0.1, rngs=[g, g], discard=0.0)
    with pytest.raises(SimulationError, match="unknown signals"):
        simulate_batch([plant], [form], duration=0.1, rngs=[g], discard=0.0, signals=("speed",))
    with pytest.raises(SimulationError, match="forms must have 1 or 3 entries"):
        simulate_batch([plant], [form, form], duration=0.1, rngs=g.spawn(3), discard=0.0)
    fine = dataclasses.replace(plant, substeps=2 * plant.substeps)
    with pytest.raises(SimulationError, match="share its period and substeps"):
        simulate_batch([plant, fine], [form], duration=0.1, rngs=g.spawn(2), discard=0.0)


def test_a_batch_may_mix_controller_orders_and_plant_sizes(scenario: Scenario, design: LQGDesign) -> None:
    from tests._plants import rigid

    plants = [sampled_plant(scenario), sampled_plant(rigid())]
    none = fixed_gain_form_of(NoControl(period=plants[0].period))
    assert none is not None
    forms = [lqg_fixed_gain(design, friction_estimate=True), none]
    b = simulate_batch(plants, forms, duration=0.3, rngs=np.random.default_rng(6).spawn(2), discard=0.0,
                       signals=("los_rate",))
    for r, g in enumerate(np.random.default_rng(6).spawn(2)):
        one = simulate_compiled(plants[r], forms[r], duration=0.3, rng=g)
        np.testing.assert_array_equal(b.signals["los_rate"][r], one.los_rate)
    assert plants[1].Phi.shape[0] < plants[0].Phi.shape[0] and forms[1].order != forms[0].order
