"""The LQG on a plant with an amplifier/motor electrical pole, against python-control and closed forms."""

from __future__ import annotations

import control
import numpy as np
import pytest

from gimbalstab.analysis.loop import fixed_gain_loop
from gimbalstab.design import design_scenario
from gimbalstab.errors import ConfigError
from gimbalstab.model.plant import scenario_model
from tests._helpers import error_lines, load, run_cli

POLE_HZ = 300.0


def test_the_design_model_puts_the_lag_between_u_and_the_torque_sum() -> None:
    """u to z is w_e/(s + w_e) times the model without the pole; the friction's path w to z is unchanged."""
    m, m0 = scenario_model(load({"actuator": {"electrical_pole_hz": POLE_HZ}})), scenario_model(load({}))
    assert m.states.names[m.states.motor_torque] == "motor_torque" and m.states.motor_torque in m.states.regulated
    w_e = 2.0 * np.pi * POLE_HZ
    w = 2.0 * np.pi * np.array([0.3, 10.0, 166.0, 1000.0])
    lag = w_e / (1j * w + w_e)

    def response(model, column: int) -> np.ndarray:
        d = model.design
        return control.frequency_response(control.ss(d.A, d.B[:, column:column + 1], d.C, 0.0), w).complex.ravel()

    np.testing.assert_allclose(response(m, 0), lag * response(m0, 0), rtol=1e-10)
    np.testing.assert_allclose(response(m, 1), response(m0, 1), rtol=1e-10)


@pytest.mark.parametrize("delay", [0.0, 0.001])
def test_lqg_with_an_electrical_pole_equals_python_control(delay: float) -> None:
    s = load({"actuator": {"electrical_pole_hz": POLE_HZ}, "sampling": {"delay": delay}})
    d = design_scenario(s, delay_aware=True)
    p, sm = d.plant, d.plant.states
    # Kalman filter: dlqe returns the predictor gain L = A_d K and the prior covariance.
    q = s.estimator.process_noise_psd / p.period
    L, P, _ = control.dlqe(p.Ad, (p.Dd * np.sqrt(q))[:, None], p.C[None, :], np.eye(1), np.array([[p.Rd]]))
    L = np.asarray(L)[:, 0]  # the motor torque's gain is zero but for rounding: no noise drives it
    np.testing.assert_allclose(p.Ad @ d.K, L, rtol=1e-8, atol=1e-14 * np.max(np.abs(L)))
    np.testing.assert_allclose(d.P, P, rtol=1e-8, atol=1e-12 * np.max(np.abs(P)))
    # Regulator: dlqr on the rigid body, the mode and the motor torque (and u_{k-1}), x1^2 + R_u u^2.
    r = list(sm.regulated)
    assert [sm.names[i] for i in r] == ["los_rate", "mode_1_p", "mode_1_q", "motor_torque"]
    n = len(r)
    A, B = p.Ad[np.ix_(r, r)], p.B0[r, None]
    if delay:
        A = np.block([[A, p.B1[r, None]], [np.zeros((1, n + 1))]])
        B = np.vstack([B, [[1.0]]])
    Q = np.zeros(A.shape)
    Q[0, 0] = 1.0
    # method="scipy": slycot's DARE leaves a relative residual of ~2e-8 here, ours and scipy's ~4e-16
    G, S, _ = control.dlqr(A, B, Q, np.array([[s.regulator.control_weight]]), method="scipy")
    np.testing.assert_allclose(d.regulator_gain, np.asarray(G)[0], rtol=1e-8, atol=0.0)
    np.testing.assert_allclose(d.S, S, rtol=1e-8, atol=1e-12 * np.max(np.abs(S)))
    assert np.max(np.abs(d.estimator_poles)) < 1.0 and np.max(np.abs(d.regulator_poles)) < 1.0
    assert fixed_gain_loop(s, d.controller(), delay=delay).spectral_radius() < 1.0


@pytest.mark.parametrize("delay", [0.0, 0.001])
def test_the_friction_gain_cancels_a_constant_friction(delay: float) -> None:
    """Under u = -G x (true state) a constant T_f leaves no LOS rate: eq. (16) with the motor-torque term.

    Without that term (the paper's -(1 + g_u)/(K_c K_T) alone) a steady LOS rate remains.
    """
    s = load({"actuator": {"electrical_pole_hz": POLE_HZ}, "sampling": {"delay": delay}})
    d = design_scenario(s, delay_aware=True)
    p, sm = d.plant, d.plant.states

    def settle(G: np.ndarray) -> np.ndarray:
        x, u_prev = np.zeros(len(G)), 0.0
        x[sm.friction] = 4.47  # T_o, in-oz
        for _ in range(4000):
            u = float(-G @ x - d.previous_control_gain * u_prev)
            x, u_prev = p.Ad @ x + p.B0 * u + p.B1 * u_prev, u
        return x

    x = settle(d.G)
    assert abs(x[sm.los_rate]) < 1e-12 and x[sm.motor_torque] == pytest.approx(4.47, rel=1e-10)
    paper = d.G.copy()
    paper[sm.friction] = -(1.0 + d.previous_control_gain) / s.actuator.torque_gain
    assert abs(settle(paper)[sm.los_rate]) > 1e-4


def test_a_negative_electrical_pole_is_refused_naming_its_key(tmp_path, capsys) -> None:
    with pytest.raises(ConfigError, match=r"^actuator\.electrical_pole_hz: must be >= 0, found -5\.0$"):
        load({"actuator": {"electrical_pole_hz": -5.0}})
    path = tmp_path / "bad.toml"
    path.write_text("[actuator]\nelectrical_pole_hz = -5.0\n")
    code, _, err = run_cli(["design", "--config", str(path)], capsys)
    lines = error_lines(err)
    assert code == 2 and len(lines) == 1 and "actuator.electrical_pole_hz" in lines[0], err
