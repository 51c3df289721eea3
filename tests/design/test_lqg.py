"""The paper's LQG against docs/model.md's reference gains and python-control's dlqe/dlqr."""

from __future__ import annotations

import control
import numpy as np
import pytest

from gimbalstab.design import LQGDesign, design_lqg, design_scenario, solve_dare
from gimbalstab.errors import DesignError
from gimbalstab.model import GimbalModel

from gimbalstab.params import Scenario
from tests._helpers import load, model_of

# docs/model.md: Table I, T = 2.5 ms, tau = inf, Q = 250, R = 5e-7, R_u = 1e-7.
K_REF = np.array([-1.180253e-2, -1.057647, 625.2196, -1.044376e-2, -13.49281, 16.60754])
G_REF = np.array([418.9354, -0.3672469, 4.480303e-4, 0.0, 0.0, -0.2631579])
COMMAND_GAIN_REF = 47.988


def test_current_form_kalman_gain_matches_reference(design: LQGDesign) -> None:
    np.testing.assert_allclose(design.K, K_REF, rtol=1e-6, atol=0.0)


def test_regulator_gain_matches_reference(design: LQGDesign) -> None:
    np.testing.assert_allclose(design.G, G_REF, rtol=1e-6, atol=0.0)
    assert design.command_gain == pytest.approx(COMMAND_GAIN_REF, rel=1e-6, abs=0.0)


def _dlqe(design: LQGDesign, scenario: Scenario) -> tuple[np.ndarray, np.ndarray]:
    p = design.plant
    q = scenario.estimator.process_noise_psd / p.period  # w_k ~ (0, Q/T)
    # The noise gain D_d sqrt(Q/T) with unit QN: dlqe forms G QN G^T, and with a scalar QN
    # its rounding leaves G QN G^T asymmetric in the last bit, which dlqe rejects.
    L, P, _ = control.dlqe(p.Ad, (p.Dd * np.sqrt(q))[:, None], p.C[None, :], np.eye(1), np.array([[p.Rd]]))
    return np.asarray(L)[:, 0], np.asarray(P)


def test_kalman_gain_matches_python_control_dlqe(design: LQGDesign, scenario: Scenario) -> None:
    # python-control's dlqe returns the predictor gain L = A_d K (docs/model.md).
    L, P = _dlqe(design, scenario)
    np.testing.assert_allclose(design.plant.Ad @ design.K, L, rtol=1e-8, atol=0.0)
    np.testing.assert_allclose(design.P, P, rtol=1e-8, atol=1e-12 * np.max(np.abs(P)))


def test_dlqe_covariance_gives_current_gain(design: LQGDesign, scenario: Scenario) -> None:
    # K = P C^T (C P C^T + R/T)^-1 from the oracle's prior covariance.
    _, P = _dlqe(design, scenario)
    C, Rd = design.plant.C, design.plant.Rd
    np.testing.assert_allclose(design.K, P @ C / (C @ P @ C + Rd), rtol=1e-8, atol=0.0)


def test_regulator_matches_python_control_dlqr(design: LQGDesign, scenario: Scenario) -> None:
    p = design.plant
    Ru = scenario.regulator.control_weight
    G3, S3, _ = control.dlqr(p.Ad[:3, :3], p.Bd[:3, None], np.diag([1.0, 0.0, 0.0]), np.array([[Ru]]))
    np.testing.assert_allclose(design.G[:3], np.asarray(G3)[0], rtol=1e-8, atol=0.0)
    np.testing.assert_allclose(design.S, S3, rtol=1e-8, atol=1e-12 * np.max(np.abs(S3)))


def test_friction_cancellation_and_command_gain(design: LQGDesign, scenario: Scenario) -> None:
    # Eq. (16): g4 = g5 = 0, g6 = -1/(K_c K_T); command gain g1 / K_G.
    assert design.G[3] == 0.0 and design.G[4] == 0.0
    assert design.G[5] == pytest.approx(-1.0 / scenario.actuator.torque_gain, rel=1e-15, abs=0.0)
    assert design.command_gain == pytest.approx(design.G[0] / scenario.gyro.scale_factor, rel=1e-15, abs=0.0)
    assert design.error_gain == 10.0 and design.saturation == 10.0


def test_poles_inside_unit_circle(design: LQGDesign) -> None:
    assert design.estimator_poles.shape == (6,) and design.regulator_poles.shape == (3,)
    assert np.max(np.abs(design.estimator_poles)) < 1.0 - 1e-3
    assert np.max(np.abs(design.regulator_poles)) < 1.0 - 1e-3


def test_poles_match_independent_eigenvalues(design: LQGDesign) -> None:
    p = design.plant
    est = np.linalg.eigvals(p.Ad - np.outer(p.Ad @ design.K, p.C))  # predictor form A_d - L C
    np.testing.assert_allclose(np.sort_complex(design.estimator_poles), np.sort_complex(est), rtol=1e-8, atol=1e-10)
    # With the full row G, the friction eigenvalue 1 stays: eq. (16) cancels T_f, it cannot move it.
    closed = np.linalg.eigvals(p.Ad - np.outer(p.Bd, design.G))
    assert np.min(np.abs(closed - 1.0)) < 1e-9


def test_full_state_lqr_with_random_walk_friction_raises(design: LQGDesign, scenario: Scenario) -> None:
    p = design.plant
    Q6 = np.diag([1.0, 0, 0, 0, 0, 0])
    Ru = np.array([[scenario.regulator.control_weight]])
    with pytest.raises(DesignError, match=r"random-walk|eq\. \(16\)") as info:
        solve_dare(p.Ad, p.Bd[:, None], Q6, Ru, what="full 6-state LQR", state_names=p.states.names)
    assert str(info.value).startswith("full 6-state LQR: ")
    assert "eq. (16)" in str(info.value) and "random-walk" in str(info.value)


def test_full_state_lqr_error_names_the_friction_state(design: LQGDesign, scenario: Scenario) -> None:
    p = design.plant
    Ru = np.array([[scenario.regulator.control_weight]])
    with pytest.raises(DesignError, match="'friction'"):
        solve_dare(p.Ad, p.Bd[:, None], np.diag([1.0, 0, 0, 0, 0, 0]), Ru, what="LQR", state_names=p.states.names)


def test_solve_dare_scalar_closed_form() -> None:
    # S = A^2 S - A^2 S^2 / (S + 1) + 1 with A = B = Q = R = 1: S = golden ratio.
    S = solve_dare(np.eye(1), np.eye(1), np.eye(1), np.eye(1), what="demo")
    np.testing.assert_allclose(S, [[(1 + np.sqrt(5)) / 2]], rtol=1e-12, atol=0.0)


def test_solve_dare_unreachable_unstable_mode_raises() -> None:
    A = np.diag([1.5, 0.5])
    B = np.array([[0.0], [1.0]])
    with pytest.raises(DesignError, match=r"eigenvalue 1\.5\+0j, mostly in state 'x1'"):
        solve_dare(A, B, np.eye(2), np.eye(1), what="demo")


def test_changed_mode_frequency_changes_gains(design: LQGDesign) -> None:
    other = design_scenario(load({"gimbal": {"mode_frequency_hz": 150.0}}))
    assert other.plant.Ad.shape == (6, 6)
    for name in ("G", "K"):
        a, b = getattr(design, name), getattr(other, name)
        rel = np.max(np.abs(a - b) / np.maximum(np.abs(a), 1e-30))
        assert rel > 1e-3, f"{name} did not change with the mode frequency"
    # The friction cancellation does not depend on the mode.
    assert other.G[5] == design.G[5]
    assert np.max(np.abs(other.estimator_poles)) < 1.0 and np.max(np.abs(other.regulator_poles)) < 1.0


def test_finite_friction_time_constant(design: LQGDesign) -> None:
    s = load({"estimator": {"friction_time_constant": 1.0}})
    m: GimbalModel = model_of(s)
    assert m.design.A[5, 5] == -1.0
    d = design_lqg(m, estimator=s.estimator, regulator=s.regulator, period=s.sampling.period, saturation=10.0)
    T = s.sampling.period
    assert d.plant.Ad[5, 5] == pytest.approx(np.exp(-T), rel=1e-12, abs=0.0)
    assert np.all(np.isfinite(d.K)) and np.all(np.isfinite(d.G))
    assert np.max(np.abs(d.estimator_poles)) < 1.0 and np.max(np.abs(d.regulator_poles)) < 1.0
    # tau only enters the friction model: the regulator on x1..x3 is unchanged, the filter is not.
    np.testing.assert_allclose(d.G, design.G, rtol=1e-12, atol=0.0)
    assert np.max(np.abs(d.K - design.K) / np.abs(design.K)) > 1e-6
    # With tau finite, the 6-state DARE has a stabilising solution for any Q that sees x6.
    Ru = np.array([[s.regulator.control_weight]])
    p = d.plant
    S6 = solve_dare(p.Ad, p.Bd[:, None], np.diag([1.0, 0, 0, 0, 0, 0]), Ru, what="full LQR", state_names=p.states.names)
    assert S6.shape == (6, 6) and np.all(np.isfinite(S6))


def test_zero_mode_weight_is_the_papers_design(design: LQGDesign) -> None:
    d = design_scenario(load({"regulator": {"mode_weight": 0.0}}))
    np.testing.assert_array_equal(d.G, design.G)
    np.testing.assert_array_equal(d.K, design.K)


def test_mode_weight_matches_python_control_dlqr(scenario: Scenario) -> None:
    # The cost x1^2 + w_m x_m^2 + R_u u^2, with x_m the mode's rate -q / w^2 (docs/model.md's
    # realisation), built here from the mode's frequency, not from the design's state map.
    w_m = 30.0
    d = design_scenario(load({"regulator": {"mode_weight": w_m}}))
    p = d.plant
    w = 2 * np.pi * scenario.gimbal.modes[0].frequency_hz
    c_m = np.array([0.0, 0.0, -1.0 / w**2])
    Q = np.diag([1.0, 0.0, 0.0]) + w_m * np.outer(c_m, c_m)
    Ru = scenario.regulator.control_weight
    G3, S3, _ = control.dlqr(p.Ad[:3, :3], p.Bd[:3, None], Q, np.array([[Ru]]))
    np.testing.assert_allclose(d.G[:3], np.asarray(G3)[0], rtol=1e-8, atol=0.0)
    np.testing.assert_allclose(d.S, S3, rtol=1e-8, atol=1e-12 * np.max(np.abs(S3)))
    assert np.max(np.abs(d.G[:3] - design_scenario(scenario).G[:3]) / np.abs(design_scenario(scenario).G[:3])) > 1e-3


def test_mode_weight_needs_a_bearing_rate(scenario: Scenario) -> None:
    from gimbalstab.errors import ConfigError
    from gimbalstab.model.plant import rigid_body_with_modes

    body = rigid_body_with_modes(scenario.gimbal).to_control(inputs=["torque"], outputs=["los_rate"])
    m = GimbalModel.from_lti(body, gyro=scenario.gyro, actuator=scenario.actuator, estimator=scenario.estimator)
    reg = load({"regulator": {"mode_weight": 1.0}}).regulator
    with pytest.raises(ConfigError, match=r"regulator\.mode_weight: needs the plant's bearing-rate output"):
        design_lqg(m, estimator=scenario.estimator, regulator=reg, period=scenario.sampling.period, saturation=10.0)
