"""The model library in the simulator (issue 4 phase 2): friction laws, base-motion and gyro models."""

from __future__ import annotations

import dataclasses
import warnings
from typing import Any

import numpy as np
import pytest

from gimbalstab.controllers import NoControl, PaperLQG
from gimbalstab.design import LQGDesign, lqg_fixed_gain
from gimbalstab.model.basemotion import PsdTableBaseMotion, RecordedBaseMotion, SinusoidalBaseMotion
from gimbalstab.model.friction import Karnopp
from gimbalstab.model.gyro import InertialGyro
from gimbalstab.params import Scenario
from gimbalstab.params_library import FRICTION_LAWS, PsdTableParams, RecordedParams, SinusoidsParams
from gimbalstab.sim import SampledPlant, SimResult, sampled_plant, simulate
from gimbalstab.sim import kernel
from gimbalstab.sim.batch import simulate_batch
from tests.sim.test_kernel import SIGNALS, assert_close, friction_slope

SUBSTEP_SIGNALS = ("substep_los_rate", "substep_relative_rate", "substep_friction")


def replace(scenario: Scenario, **tables: dict[str, Any]) -> Scenario:
    """The scenario with fields of its tables replaced, e.g. ``friction={"law": "dahl"}``."""
    changes = {name: dataclasses.replace(getattr(scenario, name), **fields) for name, fields in tables.items()}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the brassboard's near-Nyquist ConfigWarning, asserted elsewhere
        return dataclasses.replace(scenario, **changes)


def law_scenario(scenario: Scenario, law: str, *, relative_rate: str | None = None, delay: float = 0.0) -> Scenario:
    kind = relative_rate or ("bearing" if law == "karnopp" else "los")
    return replace(scenario, friction={"law": law, "relative_rate": kind}, sampling={"delay": delay})


def both(plant: SampledPlant, design: LQGDesign, **kw: Any) -> tuple[SimResult, SimResult]:
    fast = simulate(plant, PaperLQG(design), engine="compiled", rng=np.random.default_rng(5), **kw)
    ref = simulate(plant, PaperLQG(design), engine="reference", rng=np.random.default_rng(5), **kw)
    return fast, ref


@pytest.mark.parametrize("law", FRICTION_LAWS)
def test_each_law_kernel_equals_reference(scenario: Scenario, design: LQGDesign, law: str) -> None:
    plant = sampled_plant(law_scenario(scenario, law))
    assert plant.friction is not None and plant.friction.code == FRICTION_LAWS.index(law)
    assert kernel.FRICTION_CODES[FRICTION_LAWS.index(law)] == plant.friction.code
    fast, ref = both(plant, design, duration=1.0, record_substeps=True)
    assert_close(fast, ref, names=SIGNALS + SUBSTEP_SIGNALS, friction_slope=friction_slope(plant))
    assert ref.diverged_at is None and np.std(ref.los_rate) > 1e-4


@pytest.mark.parametrize("law", ["lugre", "karnopp"])
def test_laws_on_the_bearing_rate_with_a_split_delay(scenario: Scenario, design: LQGDesign, law: str) -> None:
    plant = sampled_plant(law_scenario(scenario, law, relative_rate="bearing", delay=0.3 * scenario.sampling.period))
    assert plant.split is not None and not plant.relative_rate_is_los
    w = scenario.gimbal.modes[0].frequency
    np.testing.assert_array_equal(plant.relative_rate, [1.0, 0.0, 1.0 / w**2, 0.0, 0.0])
    fast, ref = both(plant, design, duration=1.0, record_substeps=True)
    assert_close(fast, ref, friction_slope=friction_slope(plant))


@pytest.mark.parametrize("law", FRICTION_LAWS)
def test_the_loop_torque_is_the_laws_own_step(scenario: Scenario, design: LQGDesign, law: str) -> None:
    # Replay the recorded relative rates through law.step from its initial state: the same torques.
    plant = sampled_plant(law_scenario(scenario, law))
    h = plant.period / plant.substeps
    f = plant.friction
    assert f is not None
    for engine in ("reference", "compiled"):
        r = simulate(plant, PaperLQG(design), duration=0.3, rng=np.random.default_rng(3), engine=engine,  # type: ignore[arg-type]
                     record_substeps=True)
        rel, torque = r.substep_relative_rate, r.substep_friction
        state = f.initial_state()
        stuck = 0
        for j in range(len(rel)):
            if isinstance(f, Karnopp) and abs(rel[j]) < f.zero_rate_band:  # the stick band: its own checks
                assert abs(torque[j]) <= f.breakaway_torque * (1 + 1e-15)
                if abs(torque[j]) < f.breakaway_torque and j + 1 < len(rel):
                    assert abs(rel[j + 1]) < 1e-12  # it stuck: no relative motion at the end of the substep
                    stuck += 1
                continue
            tf, state = f.step(state, float(rel[j]), h, 0.0)
            assert tf == pytest.approx(torque[j], rel=1e-12, abs=1e-12), f"{engine} substep {j}"
        if isinstance(f, Karnopp):
            assert stuck > 0  # the run did stick
        np.testing.assert_array_equal(r.friction, torque[:: plant.substeps])


def test_dynamic_law_states_carry_over_chunks_and_batches(scenario: Scenario, design: LQGDesign) -> None:
    plant = sampled_plant(law_scenario(scenario, "lugre"))
    chunked = simulate(plant, PaperLQG(design), duration=0.5, rng=np.random.default_rng(2), progress=lambda f: None)
    whole = simulate(plant, PaperLQG(design), duration=0.5, rng=np.random.default_rng(2))
    np.testing.assert_array_equal(chunked.friction, whole.friction)
    b = simulate_batch([plant], [lqg_fixed_gain(design, friction_estimate=True)], duration=0.5,
                       rngs=[np.random.default_rng(2)], discard=0.0, signals=("friction", "los_rate"), workers=1)
    np.testing.assert_array_equal(b.signals["friction"][0], whole.friction)


def base_scenarios(scenario: Scenario) -> dict[str, Scenario]:
    t = np.arange(0.0, 1.3, 1e-3)
    return {
        "psd_table": replace(scenario, base_motion={"model": "psd_table", "psd_table": PsdTableParams(
            frequency_hz=(0.5, 5.0, 50.0), psd=(1e-2, 1e-3, 1e-5))}),
        "sinusoids": replace(scenario, base_motion={"model": "sinusoids", "sinusoids": SinusoidsParams(
            amplitudes=(0.1, 0.02), frequencies_hz=(1.0, 13.0), phases_deg=(0.0, 30.0), random_phases=True)}),
        "recorded": replace(scenario, simulation={"duration": 1.0, "discard": 0.1}, base_motion={
            "model": "recorded", "recorded": RecordedParams(time=tuple(t), rate=tuple(0.05 * np.sin(2 * np.pi * 3.0 * t)))}),
    }


@pytest.mark.parametrize("model", ["psd_table", "sinusoids", "recorded"])
def test_base_motion_models_in_the_loop(scenario: Scenario, design: LQGDesign, model: str) -> None:
    plant = sampled_plant(base_scenarios(scenario)[model])
    kind = {"psd_table": PsdTableBaseMotion, "sinusoids": SinusoidalBaseMotion, "recorded": RecordedBaseMotion}[model]
    assert isinstance(plant.base_motion, kind)
    fast, ref = both(plant, design, duration=1.0)
    assert_close(fast, ref, friction_slope=friction_slope(plant))
    # the base rate is the model's record on the base stream, at the sample instants
    N, m = 400, plant.substeps
    expected = plant.base_motion.generate(N * m + 1, np.random.default_rng(5).spawn(2)[0])[: N * m : m]
    np.testing.assert_array_equal(ref.base_rate, expected)
    assert np.std(expected) > 0.01


def test_inertial_gyro_reading(scenario: Scenario, design: LQGDesign) -> None:
    # At rest (no friction, base motion or control) z_k = 10 (0 - K_G Q(rate_error_k)) + v_k exactly.
    s = replace(scenario, gyro_noise={"model": "inertial"})
    quiet = sampled_plant(s, friction=False, base_motion=False)
    gyro = quiet.gyro_noise
    assert isinstance(gyro, InertialGyro) and gyro.rate_quantum > 0
    r = simulate(quiet, NoControl(period=quiet.period), duration=1.0, rng=np.random.default_rng(7), engine="reference")
    g = gyro.sample(400, quiet.period, np.random.default_rng(7).spawn(2)[1])
    expected = quiet.error_gain * (0.0 - quiet.scale_factor * gyro.measure(np.zeros(400), g.rate_error)) + g.voltage
    np.testing.assert_array_equal(r.measurement, expected)
    assert len(np.unique(np.round(gyro.measure(np.zeros(400), g.rate_error) / gyro.rate_quantum, 9) % 1.0)) == 1
    # Under the LQG: with the quantiser the readings agree exactly, and the states to rounding that
    # feedback below one quantum cannot correct (measured 1.6e-11); without it, to 1e-12.
    plant = sampled_plant(s)
    fast, ref = both(plant, design, duration=1.0)
    np.testing.assert_array_equal(fast.measurement, ref.measurement)
    np.testing.assert_allclose(fast.los_rate, ref.los_rate, rtol=0.0, atol=1e-9 * np.max(np.abs(ref.los_rate)))
    unquantised = replace(s, gyro_noise={"inertial": dataclasses.replace(s.gyro_noise.inertial, rate_quantum=0.0)})
    fast, ref = both(sampled_plant(unquantised), design, duration=1.0)
    assert_close(fast, ref, friction_slope=friction_slope(plant))


def test_default_plant_carries_the_papers_models(scenario: Scenario) -> None:
    from gimbalstab.model.basemotion import ShapedBaseMotion
    from gimbalstab.model.friction import SmoothedCoulomb
    from gimbalstab.model.noise import WhiteGyroNoise

    p = sampled_plant(scenario)
    assert type(p.friction) is SmoothedCoulomb and type(p.base_motion) is ShapedBaseMotion
    assert type(p.gyro_noise) is WhiteGyroNoise and p.relative_rate_is_los
    np.testing.assert_array_equal(p.relative_rate, [1.0, 0.0, 0.0, 0.0, 0.0])
