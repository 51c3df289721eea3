"""The compiled kernel against the NumPy reference loop, and the pinned results of ``reproduce``."""

from __future__ import annotations

import dataclasses
from typing import ClassVar

import numpy as np
import pytest

from gimbalstab.controllers import FixedGainController, NoControl, PaperLQG
from gimbalstab.design import LQGDesign, lqg_fixed_gain
from gimbalstab.errors import SimulationError
from gimbalstab.params import Scenario
from gimbalstab.sim import Command, SimResult, sampled_plant, simulate
from gimbalstab.sim import kernel
from tests._helpers import load

REL = 1e-12  # the kernel equals the reference to this, relative to each signal's peak
SLOPE = 4.47 / 1e-3  # T_o / eps of the brassboard, in-oz per rad/s (see assert_close)
SIGNALS = ("los_rate", "control", "friction", "friction_estimate", "measurement", "base_rate", "gyro_output")


def assert_close(
    fast: SimResult, ref: SimResult, *, names: tuple[str, ...] = SIGNALS, friction_slope: float = 0.0
) -> None:
    """Each signal equal to :data:`REL` of its peak.

    ``friction_slope`` (in-oz per rad/s) is how much the friction moves per rad/s of its relative
    rate: T_o / eps inside a smoothing band (:data:`SLOPE`), and 1 / (c . Gamma) inside Karnopp's stick
    band (:func:`friction_slope`), where the friction is the torque that stops the bearing,
    T_stick = T_m + (c . Phi x - base') / (c . Gamma): the two engines' rounding of the predicted
    rate c . Phi x (their sums run in other orders) reaches it times 1 / (c . Gamma). The LOS rate is
    held to REL of its peak, so the friction, per sample and per substep, to REL times the slope
    times that peak.
    """
    for name in names:
        a, b = getattr(fast, name), getattr(ref, name)
        np.testing.assert_array_equal(np.isnan(a), np.isnan(b), err_msg=name)
        scale = max(float(np.nanmax(np.abs(b))), 1e-300)
        if name in ("friction", "substep_friction"):
            scale = max(scale, friction_slope * float(np.nanmax(np.abs(ref.los_rate))))
        np.testing.assert_allclose(a, b, rtol=0.0, atol=REL * scale, equal_nan=True, err_msg=name)
    assert fast.diverged_at == ref.diverged_at
    assert fast.meta == ref.meta


def friction_slope(plant) -> float:
    """The slope :func:`assert_close` takes for ``plant``: 1 / (c . Gamma) for Karnopp's stick band, else :data:`SLOPE`."""
    from gimbalstab.model.friction.karnopp import Karnopp

    if isinstance(plant.friction, Karnopp):
        return 1.0 / float(plant.relative_rate @ plant.Gamma)
    return SLOPE


def both(plant, controller, **kw) -> tuple[SimResult, SimResult]:
    fast = simulate(plant, controller, engine="compiled", rng=np.random.default_rng(5), **kw)
    ref = simulate(plant, controller, engine="reference", rng=np.random.default_rng(5), **kw)
    return fast, ref


@pytest.mark.parametrize("bit_generator", [np.random.MT19937, np.random.Philox])
def test_other_bit_generators_run_on_the_models_records(
    scenario: Scenario, design: LQGDesign, bit_generator: type
) -> None:
    """The kernel draws only from a PCG64; any other stream is drawn by the models' NumPy code."""
    plant = sampled_plant(scenario)
    ctl = FixedGainController(lqg_fixed_gain(design, friction_estimate=True))
    kw: dict = dict(duration=0.5, record_substeps=True)
    fast = simulate(plant, ctl, engine="compiled", rng=np.random.Generator(bit_generator(7)), **kw)
    ref = simulate(plant, ctl, engine="reference", rng=np.random.Generator(bit_generator(7)), **kw)
    assert_close(fast, ref, friction_slope=SLOPE)
    assert np.std(fast.base_rate) > 0 and np.std(fast.measurement) > 0


@pytest.mark.parametrize("kind", ["paper", "fixed_gain", "none"])
def test_kernel_equals_reference_under_full_disturbances(scenario: Scenario, design: LQGDesign, kind: str) -> None:
    plant = sampled_plant(scenario)
    ctrl = {
        "paper": PaperLQG(design),
        "fixed_gain": FixedGainController(lqg_fixed_gain(design, friction_estimate=True)),
        "none": NoControl(period=plant.period),
    }[kind]
    fast, ref = both(plant, ctrl, duration=1.5)
    names = SIGNALS if kind != "none" else tuple(s for s in SIGNALS if s != "friction_estimate")
    assert_close(fast, ref, names=names, friction_slope=SLOPE)
    if kind == "none":
        assert np.all(np.isnan(fast.friction_estimate))
    else:
        assert np.all(np.isfinite(fast.friction_estimate))
    assert np.std(fast.los_rate) > 1e-4 and np.std(fast.base_rate) > 1e-2  # not a trivial run


def test_friction_estimate_row_is_x_hat_6(scenario: Scenario, design: LQGDesign) -> None:
    ctrl = PaperLQG(design)
    ctrl.reset()
    fixed = FixedGainController(lqg_fixed_gain(design, friction_estimate=True))
    rng = np.random.default_rng(0)
    for z, cmd in rng.normal(size=(50, 2)) * [0.05, 0.4]:
        ctrl.step(float(z), float(cmd))
        fixed.step(float(z), float(cmd))
        assert fixed.friction_estimate == pytest.approx(ctrl.friction_estimate, rel=1e-12, abs=1e-12)


def test_step_command_and_substeps(scenario: Scenario, design: LQGDesign) -> None:
    quiet = sampled_plant(scenario, base_motion=False, gyro_noise=False)
    command = Command.rate_step(0.05, scale_factor=scenario.gyro.scale_factor, start=0.01)
    fast, ref = both(quiet, PaperLQG(design), duration=0.1, command=command, record_substeps=True)
    assert_close(fast, ref, names=SIGNALS + ("substep_los_rate", "command"))
    np.testing.assert_array_equal(fast.substep_time, ref.substep_time)
    assert fast.los_rate[-1] > 0.04


def test_divergence_is_detected_at_the_same_sample(scenario: Scenario, design: LQGDesign) -> None:
    plant = sampled_plant(scenario)
    f = lqg_fixed_gain(design, friction_estimate=True)
    unstable = dataclasses.replace(f, C_c=8.0 * f.C_c, D_c=8.0 * f.D_c, saturation=1e6)
    # Without a fault policy: with one, the reference loop's controller would reject the
    # huge gyro errors of the runaway (the compiled kernel runs the bare form).
    fast, ref = both(plant, FixedGainController(unstable, faults=None), duration=0.5)
    assert ref.diverged_at is not None and ref.diverged_at < 0.5
    assert_close(fast, ref)  # NaN after divergence in both; the base rate goes on in both


def test_progress_in_chunks_changes_nothing(scenario: Scenario, design: LQGDesign) -> None:
    plant = sampled_plant(scenario)
    seen: list[float] = []
    chunked = simulate(plant, PaperLQG(design), duration=0.5, rng=np.random.default_rng(2), progress=seen.append)
    whole = simulate(plant, PaperLQG(design), duration=0.5, rng=np.random.default_rng(2))
    for name in SIGNALS:
        np.testing.assert_array_equal(getattr(chunked, name), getattr(whole, name), err_msg=name)
    assert len(seen) == 100 and seen[-1] == pytest.approx(1.0, abs=1e-12)


def test_engine_errors(scenario: Scenario) -> None:
    class Custom:
        period = scenario.sampling.period

        def reset(self) -> None: ...

        def step(self, z: float, cmd: float) -> float:
            return 0.0

    plant = sampled_plant(scenario)
    with pytest.raises(SimulationError, match="compiled engine runs fixed-gain controllers"):
        simulate(plant, Custom(), duration=0.1, rng=np.random.default_rng(1), engine="compiled")
    with pytest.raises(SimulationError, match="engine must be"):
        simulate(plant, Custom(), duration=0.1, rng=np.random.default_rng(1), engine="fast")  # type: ignore[arg-type]
    # auto falls back to the reference loop for an unknown controller
    r = simulate(plant, Custom(), duration=0.1, rng=np.random.default_rng(1))
    assert np.all(r.control == 0.0)


# Summary of `reproduce` at duration = 2 s, seed 1, computed by the reference loop before
# the compiled engine existed (commit 04f3744). The fast path must reproduce it.
PINNED = {
    "lqg": {
        "los_rate_rms": 0.0010310839400225781,
        "los_rate_peak": 0.0073319996651464575,
        "gyro_output_rms": 0.010196251494624805,
        "control_rms": 1.303678621140626,
    },
    "no_control": {
        "los_rate_rms": 0.0706864090726413,
        "los_rate_peak": 0.1790502916484414,
        "gyro_output_rms": 0.6163946970354501,
    },
    "friction_estimate": {"rms_error": 1.7515498738601591, "correlation": 0.9175444645556208},
    "improvement_rms": 68.55543601144001,
    "step": {"rise_time": 0.007352944212312048, "overshoot": 0.07792219725232297, "settling_time": 0.0145703125},
}


def test_reproduce_is_unchanged_by_the_fast_path() -> None:
    from gimbalstab.report import reproduce

    rep = reproduce(load({"simulation": {"duration": 2.0}}))
    got = rep.summary
    for key, value in PINNED.items():
        if isinstance(value, dict):
            for sub, expected in value.items():
                assert got[key][sub] == pytest.approx(expected, rel=1e-9, abs=0.0), f"{key}.{sub}"
        else:
            assert got[key] == pytest.approx(value, rel=1e-9, abs=0.0), key
    assert got["lqg"]["saturation_fraction"] == 0.0 and got["lqg"]["diverged"] is False
    assert got["los_rate_within_bound_fraction"] == pytest.approx(0.9883333333333333, abs=1e-12)


def test_friction_codes_are_the_model_librarys() -> None:
    from gimbalstab.model.friction import SmoothedCoulomb

    assert kernel.FRICTION_SMOOTHED_COULOMB == SmoothedCoulomb.code
    assert kernel.FRICTION_NONE < 0


@dataclasses.dataclass(frozen=True)
class CubicFriction:
    """A law the kernel does not know (code 99): T_f = a v^3, in-oz."""

    a: float
    code: ClassVar[int] = 99
    state_size: ClassVar[int] = 0
    needs_external_torque: ClassVar[bool] = False

    @property
    def params(self) -> np.ndarray:
        return np.array([self.a])

    def initial_state(self) -> np.ndarray:
        return np.zeros(0)

    def step(self, state: np.ndarray, rel_rate: float, h: float, external_torque: float) -> tuple[float, np.ndarray]:
        return self.a * rel_rate**3, state


def test_a_law_the_kernel_lacks_falls_back_to_the_reference(scenario: Scenario, design: LQGDesign) -> None:
    plant = dataclasses.replace(sampled_plant(scenario), friction=CubicFriction(a=1e4))
    auto = simulate(plant, PaperLQG(design), duration=0.2, rng=np.random.default_rng(4))
    ref = simulate(plant, PaperLQG(design), duration=0.2, rng=np.random.default_rng(4), engine="reference")
    for name in SIGNALS:
        np.testing.assert_array_equal(getattr(auto, name), getattr(ref, name), err_msg=name)
    assert np.max(np.abs(ref.friction)) > 0.0
    with pytest.raises(SimulationError, match="CubicFriction"):
        simulate(plant, PaperLQG(design), duration=0.2, rng=np.random.default_rng(4), engine="compiled")
