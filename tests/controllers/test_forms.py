"""The paper-form LQG (eqs. 10, 11, 16) and its fixed-gain form are the same controller."""

from __future__ import annotations

import numpy as np
import pytest

from gimbalstab.controllers import FixedGainController, NoControl, PaperLQG
from gimbalstab.design import LQGDesign, lqg_fixed_gain
from gimbalstab.params import Scenario
from gimbalstab.sim import Command, sampled_plant, simulate

N = 400  # samples: 1 s at T = 2.5 ms


def drive(seed: int) -> tuple[np.ndarray, np.ndarray]:
    """A random z (V) and a command (V) with a step, enough to saturate +-10 V often."""
    rng = np.random.default_rng(seed)
    z = 1e-2 * rng.standard_normal(N)
    cmd = np.where(np.arange(N) >= N // 2, 0.4365, 0.0) + 0.05 * rng.standard_normal(N)
    return z, cmd


def run_open_loop(controller: PaperLQG | FixedGainController, z: np.ndarray, cmd: np.ndarray) -> np.ndarray:
    controller.reset()
    return np.array([controller.step(float(zk), float(ck)) for zk, ck in zip(z, cmd)])


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_forms_agree_open_loop_through_saturation(design: LQGDesign, seed: int) -> None:
    z, cmd = drive(seed)
    u_paper = run_open_loop(PaperLQG(design), z, cmd)
    u_fixed = run_open_loop(FixedGainController(lqg_fixed_gain(design)), z, cmd)
    saturated = np.abs(u_paper) == design.saturation
    assert 0.05 < saturated.mean() < 0.95  # both the linear and the saturated regime are exercised
    np.testing.assert_allclose(u_fixed, u_paper, rtol=0.0, atol=1e-12 * np.max(np.abs(u_paper)))


def test_fixed_gain_state_is_the_prior(design: LQGDesign) -> None:
    # x_c after step k is x_bar_{k+1} = A_d x_hat_k + B_d u_k, the paper form's next prior.
    z, cmd = drive(3)
    paper, fixed = PaperLQG(design), FixedGainController(lqg_fixed_gain(design))
    scale = 0.0
    worst = 0.0
    previous = np.zeros(6)
    for zk, ck in zip(z, cmd):
        paper.step(float(zk), float(ck))
        worst = max(worst, float(np.max(np.abs(paper.x_bar - previous))))
        scale = max(scale, float(np.max(np.abs(paper.x_bar))))
        fixed.step(float(zk), float(ck))
        previous = fixed.x_c.copy()
    assert scale > 0.0
    assert worst <= 1e-12 * scale


def test_forms_agree_in_closed_loop(design: LQGDesign, scenario: Scenario) -> None:
    plant = sampled_plant(scenario)
    cmd = Command.rate_step(0.05, scale_factor=scenario.gyro.scale_factor, start=0.25)
    runs = [
        simulate(plant, ctrl, duration=1.0, rng=np.random.default_rng(5), command=cmd)
        for ctrl in (PaperLQG(design), FixedGainController(lqg_fixed_gain(design)))
    ]
    paper, fixed = runs
    assert paper.diverged_at is None and fixed.diverged_at is None
    assert np.any(np.abs(paper.control) == design.saturation)  # the step saturates the amplifier
    u_max = np.max(np.abs(paper.control))
    np.testing.assert_allclose(fixed.control, paper.control, rtol=0.0, atol=1e-12 * u_max)
    np.testing.assert_allclose(fixed.los_rate, paper.los_rate, rtol=0.0, atol=1e-12 * np.max(np.abs(paper.los_rate)))
    assert np.all(np.abs(paper.control) <= design.saturation)
    assert np.all(np.abs(fixed.control) <= design.saturation)
    assert np.all(np.isnan(fixed.friction_estimate)) and np.all(np.isfinite(paper.friction_estimate))


def test_saturation_bounds_u_and_prediction_uses_applied_u(design: LQGDesign) -> None:
    # docs/model.md, reading 4: X_bar_k = A_d X_hat_{k-1} + B_d u_{k-1}, with u_{k-1} the saturated control.
    p = design.plant
    z, cmd = drive(4)
    ctrl = PaperLQG(design)
    x_hat_prev, u_prev = np.zeros(6), 0.0
    clipped = 0
    for zk, ck in zip(z, cmd):
        u = ctrl.step(float(zk), float(ck))
        assert abs(u) <= design.saturation
        expected_prior = p.Ad @ x_hat_prev + p.Bd * u_prev
        np.testing.assert_allclose(
            ctrl.x_bar, expected_prior, rtol=1e-13, atol=1e-13 * max(1.0, float(np.max(np.abs(expected_prior))))
        )
        # The control law of eq. (16) on this x_hat, before the clip.
        u_lin = -design.G @ ctrl.x_hat + design.command_gain * ck
        assert u == pytest.approx(float(np.clip(u_lin, -10.0, 10.0)), rel=1e-12, abs=1e-12)
        clipped += abs(u_lin) > design.saturation
        x_hat_prev, u_prev = ctrl.x_hat.copy(), u
    assert clipped > N // 10  # the check above really covered saturated samples


def test_innovation_uses_measurement_of_same_instant(design: LQGDesign) -> None:
    # X_hat_k = X_bar_k + K (z_k - C X_bar_k - 10 cmd_k): a unit z from rest gives x_hat = K.
    ctrl = PaperLQG(design)
    ctrl.step(1.0, 0.0)
    np.testing.assert_allclose(ctrl.x_hat, design.K, rtol=1e-15, atol=0.0)
    assert ctrl.innovation == 1.0
    ctrl.reset()
    ctrl.step(0.0, 0.1)  # a command alone: innovation -10 cmd, u adds command_gain cmd
    np.testing.assert_allclose(ctrl.x_hat, -1.0 * design.K, rtol=1e-15, atol=0.0)
    assert ctrl.friction_estimate == pytest.approx(-design.K[5], rel=1e-15)


def test_fixed_gain_form_shapes_and_period(design: LQGDesign) -> None:
    form = lqg_fixed_gain(design)
    assert form.order == 6
    assert form.A_c.shape == (6, 6) and form.B_c.shape == (6, 2)
    assert form.C_c.shape == (6,) and form.D_c.shape == (2,) and form.E_c.shape == (6,)
    assert form.saturation == 10.0 and form.period == design.plant.period
    np.testing.assert_array_equal(form.E_c, design.plant.Bd)


def test_no_control_is_zero() -> None:
    ctrl = NoControl(period=0.0025)
    ctrl.reset()
    assert ctrl.step(1.0, 1.0) == 0.0 and ctrl.period == 0.0025
