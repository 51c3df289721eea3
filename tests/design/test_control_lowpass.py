"""The LQR cost's low-pass on u against python-control's dlqr with a cross weight, and its fixed-gain form."""

from __future__ import annotations

import control
import numpy as np
import pytest

from gimbalstab.design import design_scenario
from gimbalstab.errors import ConfigError
from gimbalstab.params import Scenario
from tests._helpers import load


@pytest.mark.parametrize("f_u", [0.5, 20.0, 100.0])  # 0.5 Hz: a corner below 1 Hz is a low-pass too
def test_lowpass_cost_matches_python_control_dlqr(scenario: Scenario, f_u: float) -> None:
    # Cost x1^2 + R_u (u_k - a u_{k-1})^2 / (1 - a)^2 on the rigid body, mode and u_{k-1}, built
    # here as dlqr's Q, R and cross weight N on a model that appends u_{k-1} by hand.
    d = design_scenario(load({"regulator": {"control_lowpass_hz": f_u}}))
    p0 = design_scenario(scenario).plant
    a = np.exp(-2 * np.pi * f_u * scenario.sampling.period)
    A = np.zeros((4, 4))
    A[:3, :3] = p0.Ad[:3, :3]
    B = np.append(p0.Bd[:3], 1.0)[:, None]
    r = scenario.regulator.control_weight / (1 - a) ** 2
    e = np.array([0.0, 0.0, 0.0, 1.0])
    Q = np.diag([1.0, 0.0, 0.0, 0.0]) + r * a**2 * np.outer(e, e)
    L, S, _ = control.dlqr(A, B, Q, np.array([[r]]), -r * a * e[:, None])
    u_prev = d.plant.states.names.index("u_k-1")
    np.testing.assert_allclose(d.G[[0, 1, 2, u_prev]], np.asarray(L)[0], rtol=1e-7, atol=0.0)
    np.testing.assert_allclose(d.S, S, rtol=1e-7, atol=1e-12 * np.max(np.abs(S)))
    assert np.all(np.abs(d.regulator_poles) < 1.0) and np.all(np.abs(d.estimator_poles) < 1.0 + 1e-12)


def test_lowpass_rolls_off_the_controller(scenario: Scenario) -> None:
    # The cost weighs u more at high frequency, so the controller's gain from z to u near Nyquist drops.
    def gain_at(s: Scenario, hz: float) -> float:
        k = design_scenario(s).controller().to_control()
        return float(abs(k(np.exp(2j * np.pi * hz * s.sampling.period))[0, 0]))

    lp = load({"regulator": {"control_lowpass_hz": 20.0}})
    assert gain_at(lp, 180.0) < 0.9 * gain_at(scenario, 180.0)


def test_zero_lowpass_is_the_papers_design(scenario: Scenario) -> None:
    d, d0 = design_scenario(load({"regulator": {"control_lowpass_hz": 0.0}})), design_scenario(scenario)
    np.testing.assert_array_equal(d.G, d0.G)
    assert d.plant.Ad.shape == d0.plant.Ad.shape


def test_negative_lowpass_names_its_key() -> None:
    with pytest.raises(ConfigError, match=r"regulator\.control_lowpass_hz"):
        load({"regulator": {"control_lowpass_hz": -1.0}})


def test_lowpass_with_delay_weighs_the_delayed_models_previous_control(scenario: Scenario) -> None:
    # With a delay u_{k-1} is already a regulator state (acting through B_1): the cost's filter uses it.
    f_u, T = 50.0, scenario.sampling.period
    d = design_scenario(load({"sampling": {"delay": T / 2}, "regulator": {"control_lowpass_hz": f_u}}), delay_aware=True)
    p = d.plant
    a = np.exp(-2 * np.pi * f_u * T)
    A = np.zeros((4, 4))
    A[:3, :3], A[:3, 3] = p.Ad[:3, :3], p.B1[:3]
    B = np.append(p.B0[:3], 1.0)[:, None]
    r = scenario.regulator.control_weight / (1 - a) ** 2
    e = np.array([0.0, 0.0, 0.0, 1.0])
    L, _, _ = control.dlqr(A, B, np.diag([1.0, 0.0, 0.0, 0.0]) + r * a**2 * np.outer(e, e), np.array([[r]]),
                           -r * a * e[:, None])
    np.testing.assert_allclose(d.regulator_gain, np.asarray(L)[0], rtol=1e-7, atol=0.0)
    assert d.previous_control_gain == pytest.approx(float(np.asarray(L)[0, 3]), rel=1e-7)
    assert p.Ad.shape == (6, 6)  # no extra state: the delayed model has u_{k-1} already
