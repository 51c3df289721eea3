"""Computation delay in the simulator (issue 6 part 1): u_k computed at t_k reaches the plant at t_k + delta."""

from __future__ import annotations

import dataclasses
import warnings

import numpy as np
import pytest

from gimbalstab.analysis import run_metrics
from gimbalstab.controllers import FixedGainController, NoControl, PaperLQG
from gimbalstab.design import LQGDesign, lqg_fixed_gain
from gimbalstab.design import design_lqg, lqg_fixed_gain
from gimbalstab.errors import SimulationError
from gimbalstab.model import GimbalModel
from gimbalstab.model.lti import zoh
from gimbalstab.params import RegulatorParams, Scenario
from gimbalstab.sim import Command, SampledPlant, SimResult, sampled_plant, simulate
from gimbalstab.sim.batch import BATCH_SIGNALS, simulate_batch, simulate_compiled
from gimbalstab.sim.plant import delay_switch
from tests.sim.test_kernel import SIGNALS, assert_close, both


def delayed(scenario: Scenario, delay: float, **on: bool) -> SampledPlant:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the brassboard's near-Nyquist ConfigWarning, asserted elsewhere
        s = dataclasses.replace(scenario, sampling=dataclasses.replace(scenario.sampling, delay=delay))
    return sampled_plant(s, **on)


class OneSampleLate:
    """Wraps a controller so that step k returns the u it computed at step k - 1 (0 at k = 0)."""

    def __init__(self, inner: PaperLQG) -> None:
        self.inner, self.period = inner, inner.period
        self.previous = 0.0

    def reset(self) -> None:
        self.inner.reset()
        self.previous = 0.0

    @property
    def friction_estimate(self) -> float:
        return self.inner.friction_estimate

    def step(self, z: float, cmd: float) -> float:
        u, self.previous = self.previous, self.inner.step(z, cmd)
        return u


def delay_aware_form(scenario: Scenario, model: GimbalModel, delay: float,  # type: ignore[no-untyped-def]
                     *, friction_estimate: bool = False):
    d = design_lqg(
        model, estimator=scenario.estimator, regulator=RegulatorParams(control_weight=1e-5),
        period=scenario.sampling.period, delay=delay, saturation=scenario.actuator.saturation, input_noise_psd=100.0,
    )
    return lqg_fixed_gain(d, friction_estimate=friction_estimate)


# `simulate` at delta = 0 on the brassboard, 0.5 s, seed 21, a 0.05 rad/s step at 0.1 s:
# samples 1, 57, 199 and the sum of each signal, as float.hex, recorded with commit 1e6fbaa
# (before the simulator knew delays). Both engines must reproduce them to rounding: 1e-12 of
# each signal's peak (of its peak times the sample count for the sum). Bit for bit would pin how
# the CPU's BLAS orders and fuses its sums, which is not the simulator's to decide.
GOLDEN = {
    "compiled": {
        "los_rate": ["0x1.58c6301f6843bp-10", "0x1.9a16f2f4b134fp-5", "0x1.97a2e5f70fbe2p-5", "0x1.f6f3f2c7e2c8ep+2"],
        "control": ["0x1.c4abf7ee50066p-6", "0x1.2252054bbc2d0p+0", "0x1.5bea3b91c8790p+0", "0x1.9dc4ed89236e9p+7"],
        "friction_estimate": [
            "0x1.7dd43c50fdff8p-5", "0x1.1513d067bb9f0p+2", "0x1.3859cd2142910p+2", "0x1.3aefcbb5af37cp+9"],
        "measurement": [
            "0x1.00aae1a58c774p-8", "-0x1.8ab6e05733760p-8", "0x1.17b4be1a31d0cp-6", "0x1.c5c451d32aeedp+3"],
    },
    "reference": {
        "los_rate": ["0x1.58c6301f6843bp-10", "0x1.9a16f2f4b136fp-5", "0x1.97a2e5f70fbd1p-5", "0x1.f6f3f2c7e2c8cp+2"],
        "control": ["0x1.c4abf7ee5006cp-6", "0x1.2252054bbc0f0p+0", "0x1.5bea3b91c8830p+0", "0x1.9dc4ed89236cfp+7"],
        "friction_estimate": [
            "0x1.7dd43c50fe000p-5", "0x1.1513d067bb982p+2", "0x1.3859cd2142951p+2", "0x1.3aefcbb5af374p+9"],
        "measurement": [
            "0x1.00aae1a58c778p-8", "-0x1.8ab6e05738260p-8", "0x1.17b4be1a3234cp-6", "0x1.c5c451d32af14p+3"],
    },
}


@pytest.mark.parametrize("engine", ["compiled", "stepped", "reference"])
def test_zero_delay_is_the_previous_simulator_to_rounding(scenario: Scenario, design: LQGDesign, engine: str) -> None:
    plant = delayed(scenario, 0.0)
    assert plant.delay == 0.0 and plant.switch_substep == 0 and plant.split is None
    cmd = Command.rate_step(0.05, scale_factor=scenario.gyro.scale_factor, start=0.1)
    if engine == "stepped":  # the compiled engine stepping every substep, as it did then
        r = simulate_compiled(plant, lqg_fixed_gain(design, friction_estimate=True), duration=0.5,
                              rng=np.random.default_rng(21), command=(cmd.amplitude, cmd.start), closed_form=False)
    else:  # `simulate` takes saturated samples in closed form since
        r = simulate(plant, PaperLQG(design), duration=0.5, rng=np.random.default_rng(21), engine=engine,  # type: ignore[arg-type]
                     command=cmd)
    assert_matches_golden(r, GOLDEN["reference" if engine == "reference" else "compiled"])


def assert_matches_golden(r: SimResult, golden: dict[str, list[str]]) -> None:
    """Samples 1, 57, 199 and the sum of each pinned signal, to 1e-12 of its peak."""
    for name, expected in golden.items():
        x = getattr(r, name)
        peak = float(np.max(np.abs(x)))
        got = [float(x[i]) for i in (1, 57, 199)]
        np.testing.assert_allclose(got, [float.fromhex(v) for v in expected[:3]], rtol=0.0, atol=1e-12 * peak,
                                   err_msg=name)
        assert float(np.sum(x)) == pytest.approx(float.fromhex(expected[3]), rel=0.0, abs=1e-12 * peak * x.size)


def test_delay_of_one_sample_is_the_one_sample_late_controller(scenario: Scenario, design: LQGDesign) -> None:
    T = scenario.sampling.period
    late = simulate(delayed(scenario, 0.0), OneSampleLate(PaperLQG(design)), duration=1.0,
                    rng=np.random.default_rng(8), engine="reference")
    plant = delayed(scenario, T)
    assert plant.switch_substep == plant.substeps and plant.split is None
    for engine in ("reference", "compiled"):
        r = simulate(plant, PaperLQG(design), duration=1.0, rng=np.random.default_rng(8), engine=engine)  # type: ignore[arg-type]
        assert r.diverged_at is None and late.diverged_at is None
        assert r.meta["delay"] == T and late.meta["delay"] == 0.0
        assert_close(r, dataclasses.replace(late, meta=r.meta), names=("los_rate", "measurement", "friction", "base_rate", "friction_estimate"),
                     friction_slope=scenario.friction.coulomb_torque / scenario.friction.smoothing_rate)
        # the result records u_k as computed; the late controller returns u_{k-1}
        np.testing.assert_allclose(r.control[:-1], late.control[1:], rtol=0.0, atol=1e-12 * np.max(np.abs(r.control)))
        assert late.control[0] == 0.0


def test_split_substep_is_the_exact_sampled_delay_model(scenario: Scenario, design: LQGDesign,
                                                        model: GimbalModel) -> None:
    # Linear plant (no friction, base motion or noise): x_{k+1} = Phi(T) x_k + Gamma(T - delta) b u_k
    # + Phi(T - delta) Gamma(delta) b u_{k-1}, with b = K_c K_T, from zoh over the whole pieces.
    T = scenario.sampling.period
    delay = 0.3 * T
    plant = delayed(scenario, delay, friction=False, base_motion=False, gyro_noise=False)
    assert plant.split is not None and plant.switch_substep == 19
    assert plant.split.before == pytest.approx(0.2 * T / plant.substeps, rel=1e-9)
    cmd = Command.rate_step(0.05, scale_factor=scenario.gyro.scale_factor, start=0.01)
    r = simulate(plant, PaperLQG(design), duration=0.2, rng=np.random.default_rng(1), command=cmd, engine="reference")
    full, before, after = zoh(model.truth, T), zoh(model.truth, delay), zoh(model.truth, T - delay)
    B0, B1 = after.B[:, 0], after.A @ before.B[:, 0]
    x, u_prev = np.zeros(5), 0.0
    x1 = np.empty(len(r.time))
    for k, u in enumerate(r.control):
        x1[k] = x[0]
        x = full.A @ x + plant.torque_gain * (B0 * u + B1 * u_prev)
        u_prev = u
    assert np.max(np.abs(r.los_rate)) > 0.04
    np.testing.assert_allclose(r.los_rate, x1, rtol=0.0, atol=1e-10 * np.max(np.abs(x1)))


@pytest.mark.parametrize("fraction", [0.3, 0.25, 0.999])
def test_kernel_equals_reference_with_delay(scenario: Scenario, design: LQGDesign, model: GimbalModel,
                                            fraction: float) -> None:
    # 0.3 T splits substep 19; 0.25 T = 16 h is on a boundary; 0.999 T splits the last substep
    T = scenario.sampling.period
    plant = delayed(scenario, fraction * T)
    assert (plant.split is None) == (fraction == 0.25)
    slope = scenario.friction.coulomb_torque / scenario.friction.smoothing_rate
    fast, ref = both(plant, PaperLQG(design), duration=1.0)
    assert_close(fast, ref, friction_slope=slope)
    fast, ref = both(plant, FixedGainController(delay_aware_form(scenario, model, fraction * T)), duration=1.0)
    assert_close(fast, ref, names=tuple(s for s in SIGNALS if s != "friction_estimate"), friction_slope=slope)
    assert np.all(np.isnan(ref.friction_estimate))  # this form has no diagnostic row
    assert ref.diverged_at is None and ref.meta["delay"] == fraction * T


def test_batch_runs_mixed_delays_as_their_single_runs(scenario: Scenario, design: LQGDesign) -> None:
    T = scenario.sampling.period
    plants = [delayed(scenario, d) for d in (0.0, 0.3 * T, T)]
    form = lqg_fixed_gain(design, friction_estimate=True)
    b = simulate_batch(plants, [form], duration=0.5, rngs=np.random.default_rng(4).spawn(3), discard=0.1,
                       signals=BATCH_SIGNALS, workers=2)
    for r, g in enumerate(np.random.default_rng(4).spawn(3)):  # a batch runs the single run's function
        one = simulate_compiled(plants[r], form, duration=0.5, rng=g)
        for name in BATCH_SIGNALS:
            np.testing.assert_array_equal(b.signals[name][r], getattr(one, name), err_msg=name)


def test_a_switch_just_past_a_boundary_is_continuous(scenario: Scenario, design: LQGDesign) -> None:
    # delta = 16 h + 1e-6 h splits substep 16 into 1e-6 h of u_{k-1} and the rest of u_k:
    # the run moves from the boundary run by about 1e-6 of the control's effect, no more.
    T, m = scenario.sampling.period, scenario.sampling.substeps
    on = delayed(scenario, 16 * T / m)
    past = delayed(scenario, (16 + 1e-6) * T / m)
    assert on.split is None and past.split is not None and past.split.index == 16
    a = simulate(on, PaperLQG(design), duration=0.3, rng=np.random.default_rng(2))
    b = simulate(past, PaperLQG(design), duration=0.3, rng=np.random.default_rng(2))
    scale = np.max(np.abs(a.los_rate))
    np.testing.assert_allclose(b.los_rate, a.los_rate, rtol=0.0, atol=1e-4 * scale)
    assert np.max(np.abs(b.los_rate - a.los_rate)) > 0.0


def test_paper_lqg_breaks_down_at_one_sample_of_delay(scenario: Scenario, design: LQGDesign) -> None:
    # docs/robustness.md: one sample of delay destabilises the paper's LQG (closed-loop spectral radius
    # 1.22 at delta = T). Saturation bounds the runaway into a limit cycle: measured over 20 s,
    # seed 1, the LOS-rate rms goes from 0.91 mrad/s to 177 mrad/s with u saturated 94 % of the time.
    T = scenario.sampling.period
    rms = {}
    for delay in (0.0, T):
        r = simulate(delayed(scenario, delay), PaperLQG(design), duration=2.0, rng=np.random.default_rng(1))
        m = run_metrics(r, discard=scenario.simulation.discard, saturation=design.saturation)
        rms[delay] = m.los_rate_rms
    assert r.diverged_at is not None or rms[T] > 50.0 * rms[0.0]
    assert m.saturation_fraction > 0.5


def test_delay_aware_lqg_is_stable_at_one_sample_of_delay(scenario: Scenario, model: GimbalModel) -> None:
    # design_lqg at delta = T, R_u = 1e-5, LTR input noise 100 (in-oz)^2/Hz: stable in the
    # delayed simulation. Measured over 20 s, seed 1: LOS-rate rms 7.24 mrad/s, never saturated.
    T = scenario.sampling.period
    form = delay_aware_form(scenario, model, T)
    plant = delayed(scenario, T)
    r = simulate(plant, FixedGainController(form), duration=3.0, rng=np.random.default_rng(1))
    none = simulate(plant, NoControl(period=T), duration=3.0, rng=np.random.default_rng(1))
    m = run_metrics(r, discard=scenario.simulation.discard, saturation=form.saturation)
    m0 = run_metrics(none, discard=scenario.simulation.discard, saturation=form.saturation)
    assert r.diverged_at is None and m.saturation_fraction == 0.0
    assert 1e-3 < m.los_rate_rms < 0.012
    assert m.los_rate_rms < 0.2 * m0.los_rate_rms


def test_delay_errors(scenario: Scenario) -> None:
    T = scenario.sampling.period
    plant = delayed(scenario, 0.0)
    with pytest.raises(SimulationError, match="needs switch_substep = 25 and a split substep"):
        dataclasses.replace(plant, delay=0.001)
    with pytest.raises(SimulationError, match=r"must lie in \[0, T\]"):
        delay_switch(1.5 * T, period=T, substeps=64)
    assert delay_switch(T * (1 - 1e-13), period=T, substeps=64) == (64, 0.0)  # on the boundary to rounding


def test_results_record_the_delay(scenario: Scenario, design: LQGDesign) -> None:
    T = scenario.sampling.period
    r: SimResult = simulate(delayed(scenario, 0.5 * T), PaperLQG(design), duration=0.05, rng=np.random.default_rng(1))
    assert r.meta["delay"] == 0.5 * T
    assert set(SIGNALS) <= {f for f in r.__dataclass_fields__}
