"""A truth plant that drifts during a run: the loop's schedule hook, the profiles, and the estimate following them."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from gimbalstab.controllers import PaperLQG
from gimbalstab.design.lqg import design_scenario
from gimbalstab.errors import ConfigError, SimulationError
from gimbalstab.selftune import SelfTuneSpec, design_selftune
from gimbalstab.selftune.drift import DriftProfile, OracleLQG, truth_schedule, with_parameter
from gimbalstab.selftune.drift_runs import settle_time
from gimbalstab.sim import sampled_plant, simulate

T = 0.0025
MODE = "gimbal.modes[0].frequency_hz"


@pytest.fixture(scope="module")
def wide(brassboard):
    """Eight designs from 108 to 180 Hz, checked, with the default fallback and change detector."""
    return design_selftune(brassboard, SelfTuneSpec(frequency_range_hz=(108.0, 180.0), grid_points=8,
                                                    max_rms_loss=0.05))


def _step(to: float, *, start: float = 0.1, run_time: float = 0.3, parameter: str = MODE) -> DriftProfile:
    return DriftProfile(name="s", kind="step", parameter=parameter, start=start, end_value=to, run_time=run_time)


@pytest.mark.filterwarnings("ignore::gimbalstab.errors.ConfigWarning")
@pytest.mark.parametrize("delay", [0.0, 0.001])
def test_a_constant_schedule_is_the_loop_without_one_bit_for_bit(brassboard, delay):
    """An equal plant built anew (another object, so the loop does switch to it) changes no bit."""
    s = dataclasses.replace(brassboard, sampling=dataclasses.replace(brassboard.sampling, delay=delay))
    plant, again = sampled_plant(s), sampled_plant(s)
    assert again.Phi is not plant.Phi and (delay == 0.0) == (plant.split is None)
    design = design_scenario(brassboard)
    a = simulate(plant, PaperLQG(design), duration=0.5, rng=np.random.default_rng(3), engine="reference")
    b = simulate(plant, PaperLQG(design), duration=0.5, rng=np.random.default_rng(3), engine="reference",
                 truth_at=lambda k: again)
    for name in ("los_rate", "control", "friction", "measurement"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name


def test_the_compiled_engine_refuses_a_schedule(brassboard):
    plant = sampled_plant(brassboard)
    with pytest.raises(SimulationError, match="no truth schedule"):
        simulate(plant, PaperLQG(design_scenario(brassboard)), duration=0.1, rng=np.random.default_rng(1),
                 engine="compiled", truth_at=lambda k: plant)


def test_a_step_switches_the_truth_at_its_sample(brassboard):
    """Start 0.1 s = sample 40: the loop's first LOS rate that differs is that of sample 41, the first after it."""
    schedule = truth_schedule(brassboard, _step(120.0), duration=0.3)
    assert list(schedule.switch_samples()) == [40]
    assert schedule(500) is schedule.plants[1]  # past its end it holds the last plant
    assert schedule.truth[39] == 166.0 and schedule.truth[40] == 120.0 and len(schedule.index) == 120
    plant, design = sampled_plant(brassboard), design_scenario(brassboard)
    plain = simulate(plant, PaperLQG(design), duration=0.3, rng=np.random.default_rng(5), engine="reference")
    drift = simulate(plant, PaperLQG(design), duration=0.3, rng=np.random.default_rng(5), engine="reference",
                     truth_at=schedule)
    differs = np.flatnonzero(plain.los_rate != drift.los_rate)
    assert differs[0] == 41


def test_a_ramp_takes_the_nearest_of_its_levels(brassboard):
    p = DriftProfile(name="r", kind="ramp", parameter=MODE, start=0.05, end=0.2, end_value=150.0, run_time=0.25,
                     levels=9)
    schedule = truth_schedule(brassboard, p, duration=0.25)
    exact = p.at(np.arange(100) * T, brassboard)
    assert len(schedule.plants) == 9
    assert np.max(np.abs(schedule.truth - exact)) <= 0.5 * 2.0 + 1e-12  # levels 2 Hz apart
    assert np.all(np.diff(schedule.truth) <= 0) and schedule.truth[0] == 166.0 and schedule.truth[-1] == 150.0
    # each level's plant is the scenario's plant at that level
    np.testing.assert_array_equal(schedule.plants[4].Phi,
                                  sampled_plant(with_parameter(brassboard, MODE, schedule.values[4])).Phi)


def test_an_inertia_step_changes_the_inertia_only(brassboard):
    s = with_parameter(brassboard, "gimbal.inertia", 1.2 * brassboard.gimbal.inertia)
    assert s.gimbal.inertia == pytest.approx(1.2 * 7.34) and s.gimbal.modes == brassboard.gimbal.modes
    schedule = truth_schedule(brassboard, _step(1.2 * 7.34, parameter="gimbal.inertia"), duration=0.3)
    a, b = schedule.plants
    assert not np.allclose(a.Gamma, b.Gamma, rtol=0.05)  # J scales the torque's path, not the dynamics
    np.testing.assert_allclose(b.Phi, a.Phi, rtol=0, atol=1e-6 * np.abs(a.Phi).max())


def test_the_oracle_swaps_to_the_design_at_the_truth(brassboard):
    p = _step(140.0)
    schedule = truth_schedule(brassboard, p, duration=0.3)
    oracle = OracleLQG.at_truth(brassboard, p, schedule)
    oracle.reset()
    used = []
    for _ in range(60):
        oracle.step(0.0, 0.0)
        used.append(oracle.design)
    assert used[39] is oracle.designs[0] and used[40] is oracle.designs[1]
    np.testing.assert_allclose(oracle.designs[1].G, design_scenario(with_parameter(brassboard, MODE, 140.0)).G)


@pytest.mark.parametrize("seed", [31, 32, 34])
def test_after_a_step_of_minus_20_percent_the_estimate_settles_fast(brassboard, wide, seed):
    """Step to 132.8 Hz at 1.5 s: the scheduled frequency within 8 % of it in under 0.5 s, for good.

    The band is wider than the 5 % of docs/selftune.md because this schedule's grid is 10 Hz,
    not 5.8 Hz: its estimate sits up to 5 % high at 133 Hz.
    """
    p = _step(0.8 * 166.0, start=1.5, run_time=3.5)
    c = wide.controller()
    simulate(sampled_plant(brassboard), c, duration=p.run_time, rng=np.random.default_rng(seed),
             engine="reference", truth_at=truth_schedule(brassboard, p, duration=p.run_time))
    tr = c.trace()
    assert settle_time(tr.time, tr.scheduled_hz, after=1.5, target=132.8, band=0.08) < 0.5
    restarts = np.array(c.estimator.changes) * T
    assert len(restarts) and np.all(restarts >= 1.5)  # the change detector fired, and only after the step


def test_without_the_change_detector_the_estimate_lags_the_step(brassboard, wide):
    """The slow likelihoods alone still weigh the data from before the step 0.5 s after it."""
    slow = dataclasses.replace(wide, spec=dataclasses.replace(wide.spec, change_threshold=float("inf")))
    p = _step(0.8 * 166.0, start=1.5, run_time=2.0)
    c = slow.controller()
    simulate(sampled_plant(brassboard), c, duration=p.run_time, rng=np.random.default_rng(31),
             engine="reference", truth_at=truth_schedule(brassboard, p, duration=p.run_time))
    tr = c.trace()
    assert not c.estimator.changes
    assert tr.scheduled_hz[-1] / 132.8 - 1.0 > 0.05


def test_the_estimate_follows_a_ramp(brassboard, wide):
    """166 to 140 Hz over 1.5-4.5 s (8.7 Hz/s, twice the issue's ramp): it lags, but follows.

    An estimate that stayed at 166 Hz would end 18.6 % high; this one lags by at most 15 % and
    ends within 8 %.
    """
    p = DriftProfile(name="r", kind="ramp", parameter=MODE, start=1.5, end=4.5, end_value=140.0, run_time=5.5)
    schedule = truth_schedule(brassboard, p, duration=p.run_time)
    c = wide.controller()
    simulate(sampled_plant(brassboard), c, duration=p.run_time, rng=np.random.default_rng(33),
             engine="reference", truth_at=schedule)
    tr = c.trace()
    err = tr.scheduled_hz / schedule.truth - 1.0
    late = tr.time >= 1.5
    assert np.max(np.abs(err[late])) < 0.15
    assert abs(err[-1]) < 0.08


@pytest.mark.parametrize(("keys", "key"), [
    ({"kind": "step", "end": 1.0}, "end"),
    ({"kind": "ramp"}, "end"),
    ({"kind": "ramp", "end": 0.05}, "end"),
    ({"kind": "jump"}, "kind"),
    ({"kind": "step", "end_value": -1.0}, "to"),
    ({"kind": "step", "run_time": 0.1}, "run_time"),
    ({"kind": "ramp", "end": 0.2, "levels": 1}, "levels"),
    ({"kind": "ramp", "end": 0.2, "levels": 100_000}, "levels"),
])
def test_bad_profiles_name_their_key(keys, key):
    args = {"name": "x", "parameter": MODE, "start": 0.1, "end_value": 120.0, "run_time": 1.0} | keys
    with pytest.raises(ConfigError) as info:
        DriftProfile(**args)
    assert info.value.key == key


def test_an_unknown_parameter_is_refused(brassboard):
    with pytest.raises(ConfigError, match="gimbal.inertia"):
        with_parameter(brassboard, "gimbal.modes[0].damping", 0.02)
    with pytest.raises(ConfigError, match="the gimbal has 1 modes"):
        with_parameter(brassboard, "gimbal.modes[3].frequency_hz", 100.0)
