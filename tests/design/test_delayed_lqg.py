"""The delay-aware LQG: the paper's design as delta -> 0, the split ZOH, its fixed-gain form and its paper form."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg

from gimbalstab.controllers import FixedGainController, PaperLQG
from gimbalstab.design import LQGDesign, lqg_fixed_gain
from gimbalstab.design.lqg import discretize_model, design_lqg
from gimbalstab.errors import ConfigError
from gimbalstab.model import GimbalModel
from gimbalstab.params import Scenario

T = 0.0025


def delayed(model: GimbalModel, scenario: Scenario, delay: float, ltr: float = 0.0) -> LQGDesign:
    return design_lqg(
        model,
        estimator=scenario.estimator,
        regulator=scenario.regulator,
        period=T,
        delay=delay,
        saturation=scenario.actuator.saturation,
        input_noise_psd=ltr,
    )


def test_a_vanishing_delay_tends_to_the_paper_design(model, scenario, design: LQGDesign) -> None:
    # The delayed regulator (augmented with u_{k-1}) is a different computation from the paper's LQR
    # on the regulated states; as delta -> 0 it must give the paper's gains.
    d = delayed(model, scenario, 1e-9 * T)
    assert d.plant.delayed and d.regulator_gain.shape == (4,)
    np.testing.assert_allclose(d.K, design.K, rtol=1e-8, atol=0)
    np.testing.assert_allclose(d.G, design.G, rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(d.command_gain, design.command_gain, rtol=1e-6)
    assert abs(d.previous_control_gain) < 1e-6
    zero = delayed(model, scenario, 0.0)
    assert not zero.plant.delayed and zero.previous_control_gain == 0.0
    np.testing.assert_array_equal(zero.plant.B1, np.zeros(6))


@pytest.mark.parametrize("delay", [0.0, 0.3 * T, 0.5 * T, T])
def test_split_zoh_adds_up_to_the_full_sample(model, scenario, design, delay) -> None:
    p = discretize_model(model, scenario.estimator, period=T, delay=delay)
    np.testing.assert_allclose(p.B0 + p.B1, design.plant.Bd, rtol=1e-10, atol=1e-16)
    np.testing.assert_allclose(p.Ad, design.plant.Ad, rtol=1e-13, atol=1e-15)


def test_split_zoh_against_quadrature(model, scenario) -> None:
    """B_1 = int_{T - delta}^{T} e^{A s} ds B, checked by Gauss-Legendre quadrature."""
    delay = 0.4 * T
    p = discretize_model(model, scenario.estimator, period=T, delay=delay)
    A, B = model.design.A, model.design.B[:, 0]
    nodes, weights = np.polynomial.legendre.leggauss(40)
    s = (T - delay) + delay * (nodes + 1) / 2
    B1 = sum(w * delay / 2 * scipy.linalg.expm(A * si) @ B for si, w in zip(s, weights))
    np.testing.assert_allclose(p.B1, B1, rtol=1e-9, atol=1e-14)


def test_full_sample_delay_puts_all_control_on_the_previous_sample(model, scenario, design) -> None:
    d = delayed(model, scenario, T)
    np.testing.assert_array_equal(d.plant.B0, np.zeros(6))
    assert d.previous_control_gain != 0.0
    assert max(abs(d.regulator_poles)) < 1.0 and max(abs(d.estimator_poles)) < 1.0
    np.testing.assert_allclose(d.G[5], -(1 + d.previous_control_gain) / 3.8, rtol=1e-12)


@pytest.mark.parametrize("delay", [-1e-6, float("nan"), float("inf")])
def test_a_negative_or_unbounded_delay_is_rejected(model, scenario, delay) -> None:
    with pytest.raises(ConfigError, match=r"delay: must be >= 0 and finite"):
        delayed(model, scenario, delay)


def test_a_delay_beyond_the_sample_holds_past_controls_as_states(model, scenario) -> None:
    """1.01 T: one whole sample and 0.01 T, so u_{k-1} and u_{k-2} become states and the model is undelayed."""
    d = delayed(model, scenario, 1.01 * T)
    p = d.plant
    assert p.states.names[-2:] == ("u_k-1", "u_k-2") and not p.delayed and d.previous_control_gain == 0.0
    short = discretize_model(model, scenario.estimator, period=T, delay=0.01 * T)
    n = short.Ad.shape[0]
    np.testing.assert_array_equal(p.Ad[:n, :n], short.Ad)
    np.testing.assert_allclose(p.Ad[:n, n], short.B0, rtol=1e-10)  # u_{k-1} acts as u_k does at delay 0.01 T
    np.testing.assert_allclose(p.Ad[:n, n + 1], short.B1, rtol=1e-10)  # u_{k-2} as u_{k-1} does there
    assert p.B0[n] == 1.0 and p.Ad[n + 1, n] == 1.0 and not np.any(p.B0[:n])


def test_negative_ltr_weight_is_rejected(model, scenario) -> None:
    with pytest.raises(ConfigError, match="input_noise_psd: must be >= 0"):
        delayed(model, scenario, 0.0, ltr=-1.0)


def test_ltr_changes_the_filter_only(model, scenario) -> None:
    plain, ltr = delayed(model, scenario, T), delayed(model, scenario, T, ltr=100.0)
    assert np.max(np.abs(ltr.K - plain.K) / np.abs(plain.K)) > 1e-3
    np.testing.assert_array_equal(ltr.regulator_gain, plain.regulator_gain)


def drive(controller, z, cmd) -> np.ndarray:
    controller.reset()
    return np.array([controller.step(float(a), float(b)) for a, b in zip(z, cmd)])


def test_zero_delay_form_has_no_previous_control_state(design) -> None:
    assert lqg_fixed_gain(design).order == 6
    assert lqg_fixed_gain(design, friction_estimate=True).F_c.shape == (6,)


def test_fixed_gain_form_equals_the_delayed_equations(model, scenario) -> None:
    d = delayed(model, scenario, 0.6 * T)
    p = d.plant
    rng = np.random.default_rng(11)
    z, cmd = 0.3 * rng.standard_normal(300), 0.1 * rng.standard_normal(300)
    x_hat, u_prev, u_prev2 = np.zeros(6), 0.0, 0.0
    expected = []
    for zk, ck in zip(z, cmd):
        x_bar = p.Ad @ x_hat + p.B0 * u_prev + p.B1 * u_prev2  # predict with both applied controls
        x_hat = x_bar + d.K * (zk - p.C @ x_bar - 10.0 * ck)
        u = float(np.clip(-d.G @ x_hat - d.previous_control_gain * u_prev + d.command_gain * ck, -10, 10))
        expected.append(u)
        u_prev2, u_prev = u_prev, u
    got = drive(FixedGainController(lqg_fixed_gain(d)), z, cmd)
    assert lqg_fixed_gain(d).order == 7 and np.mean(np.abs(got) == 10.0) > 0.05
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-11 * np.max(np.abs(expected)))
    # the readable paper-form runtime runs the delayed design too, with the same equations
    paper = drive(PaperLQG(d), z, cmd)
    np.testing.assert_allclose(paper, expected, rtol=0, atol=1e-11 * np.max(np.abs(expected)))
