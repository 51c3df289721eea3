"""The simulator with an amplifier/motor electrical pole: kernel against reference, batch against single run."""

from __future__ import annotations

import control
import numpy as np
import pytest

from gimbalstab.controllers import PaperLQG
from gimbalstab.design import design_scenario, lqg_fixed_gain
from gimbalstab.model.friction import stick_torque
from gimbalstab.model.plant import scenario_model
from gimbalstab.sim import sampled_plant
from gimbalstab.sim.batch import BATCH_SIGNALS, simulate_batch, simulate_compiled
from gimbalstab.sim.plant import split_drive_weights, stick_drive_weight
from tests._helpers import load
from tests._plants import two_mode
from tests.sim.test_kernel import SIGNALS, SLOPE, assert_close, both, friction_slope

POLE = {"electrical_pole_hz": 300.0}  # Hz: 0.53 ms, a fifth of the brassboard's sample period


def test_the_substep_map_is_the_zoh_of_the_lag_in_series_with_the_plant() -> None:
    """Gamma + Gamma_amp (the path of u) against python-control's sample_system of w_e/(s + w_e) G_0(s)."""
    s, s0 = load({"actuator": POLE}), load({})
    plant, m0 = sampled_plant(s), scenario_model(s0)
    assert plant.has_electrical_pole and not sampled_plant(s0).has_electrical_pole
    h = s.sampling.period / s.sampling.substeps
    w_e = 2.0 * np.pi * POLE["electrical_pole_hz"]
    g0 = control.ss(m0.truth.A, m0.truth.B, m0.truth.C[1:2], 0.0)  # torque to gyro rate, no lag
    lagged = control.sample_system(control.series(control.tf([w_e], [1.0, w_e]), g0), h, method="zoh")
    bare = control.sample_system(g0, h, method="zoh")
    C = np.eye(plant.Phi.shape[0])[plant.gyro_rate]

    def markov(A: np.ndarray, B: np.ndarray, C: np.ndarray, n: int = 400) -> np.ndarray:
        """The pulse response C A^k B, k < n: the same for every realisation."""
        out, v = np.zeros(n), np.asarray(B, dtype=float).ravel()
        for k in range(n):
            out[k], v = float(np.ravel(C) @ v), np.asarray(A) @ v
        return out

    want = markov(lagged.A, lagged.B, lagged.C)
    got = markov(plant.Phi, plant.Gamma + plant.Gamma_amp, C)
    np.testing.assert_allclose(got, want, rtol=0.0, atol=1e-11 * np.max(np.abs(want)))
    # the friction still enters at the torque sum, where the lag does not act
    want = markov(bare.A, bare.B, bare.C)
    np.testing.assert_allclose(markov(plant.Phi, plant.Gamma, C), want, rtol=0.0, atol=1e-11 * np.max(np.abs(want)))
    assert np.max(np.abs(got - want)) > 1e-3 * np.max(np.abs(want))  # the lag shows


@pytest.mark.parametrize(
    "overrides",
    [
        {},
        {"sampling": {"delay": 0.001}},  # a split substep
        {"friction": {"law": "karnopp", "relative_rate": "bearing"}, "sampling": {"delay": 0.001}},  # stick torque
        {"friction": {"law": "lugre"}},
        {"actuator": {"electrical_pole_hz": 5000.0}},  # above the 200 Hz Nyquist frequency: exact all the same
    ],
    ids=["coulomb", "delay", "karnopp", "lugre", "fast_pole"],
)
def test_kernel_equals_the_reference_behind_an_electrical_pole(overrides: dict) -> None:
    overrides = dict(overrides)
    actuator = {**POLE, **overrides.pop("actuator", {})}
    s = load({"actuator": actuator, **overrides})
    plant, d = sampled_plant(s), design_scenario(s, delay_aware=True)
    fast, ref = both(plant, PaperLQG(d), duration=0.6, record_substeps=bool(overrides))
    assert_close(fast, ref, friction_slope=friction_slope(plant))
    assert ref.diverged_at is None and np.std(ref.los_rate[ref.time > 0.5]) < 5e-3


def test_the_closed_form_serves_an_electrical_pole() -> None:
    s = load({"actuator": POLE})
    plant, form = sampled_plant(s), lqg_fixed_gain(design_scenario(s), friction_estimate=True)
    closed = simulate_compiled(plant, form, duration=2.0, rng=np.random.default_rng(3))
    stepped = simulate_compiled(plant, form, duration=2.0, rng=np.random.default_rng(3), closed_form=False)
    assert_close(closed, stepped, names=SIGNALS, friction_slope=SLOPE)
    assert not np.array_equal(closed.los_rate, stepped.los_rate)  # the closed form was taken


def test_two_mode_batch_with_an_electrical_pole_equals_its_single_runs() -> None:
    s = two_mode(actuator={"electrical_pole_hz": 400.0})
    plant, form = sampled_plant(s), lqg_fixed_gain(design_scenario(s), friction_estimate=True)
    assert plant.Phi.shape == (8, 8)  # two modes, the gyro and the motor torque
    fast, ref = both(plant, PaperLQG(design_scenario(s)), duration=0.4)
    assert_close(fast, ref, friction_slope=SLOPE)
    rngs = np.random.default_rng(4).spawn(2)
    b = simulate_batch([plant], [form], duration=0.4, rngs=rngs, discard=0.1, signals=BATCH_SIGNALS, workers=2)
    ones = [simulate_compiled(plant, form, duration=0.4, rng=g) for g in np.random.default_rng(4).spawn(2)]
    for name in BATCH_SIGNALS:
        np.testing.assert_array_equal(b.signals[name], [getattr(one, name) for one in ones], err_msg=name)


def test_the_stick_torque_holds_the_bearing_behind_an_electrical_pole() -> None:
    """With the drive b w u of stick_drive_weight, the stick torque ends a substep at the next base rate."""
    s = load({"actuator": POLE, "friction": {"law": "karnopp", "relative_rate": "bearing"}, "sampling": {"delay": 0.001}})
    plant, rng = sampled_plant(s), np.random.default_rng(2)
    c, b, sp = plant.relative_rate, plant.torque_gain, plant.split
    assert sp is not None and stick_drive_weight(plant) != 1.0
    wb, wa = split_drive_weights(plant)
    for _ in range(5):
        x, u, u_prev, base = rng.normal(size=c.shape[0]), rng.normal(), rng.normal(), rng.normal()
        tf = stick_torque(c=c, Phi=plant.Phi, Gamma=plant.Gamma, x=x, drive_torque=b * stick_drive_weight(plant) * u,
                          next_base_rate=base)
        x1 = plant.Phi @ x + plant.Gamma * (b * u - tf) + plant.Gamma_amp * (b * u)
        assert float(c @ x1) == pytest.approx(base, abs=1e-12 * (1 + np.abs(x).max()))
        tf = stick_torque(c=c, Phi=plant.Phi, Gamma=plant.Gamma, x=x, drive_torque=b * (wb * u_prev + wa * u),
                          next_base_rate=base)
        mid = sp.Phi_before @ x + sp.Gamma_before * (b * u_prev - tf) + sp.Gamma_amp_before * (b * u_prev)
        x1 = sp.Phi_after @ mid + sp.Gamma_after * (b * u - tf) + sp.Gamma_amp_after * (b * u)
        assert float(c @ x1) == pytest.approx(base, abs=1e-12 * (1 + np.abs(x).max()))
