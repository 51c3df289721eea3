"""The plant blocks against their analytic transfer functions (docs/model.md)."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg

from gimbalstab.model import ContinuousSS, GimbalModel
from gimbalstab.model.plant import rate_gyro, rigid_body_with_modes
from gimbalstab.params import Scenario

FREQS_HZ = np.logspace(-1, 3, 61)  # 0.1 Hz .. 1 kHz, through the 159 Hz gyro and 166 Hz mode
S = 2j * np.pi * FREQS_HZ


def frequency_response(A: np.ndarray, b: np.ndarray, c: np.ndarray, s: np.ndarray) -> np.ndarray:
    """c (sI - A)^-1 b at each complex frequency in ``s``."""
    n = A.shape[0]
    return np.array([c @ np.linalg.solve(sk * np.eye(n) - A, b) for sk in s])


def invariant_zeros(A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray) -> np.ndarray:
    """Finite generalized eigenvalues of the Rosenbrock pencil [[A, B], [C, D]] - s [[I, 0], [0, 0]]."""
    n, m = B.shape
    M = np.block([[A, B], [C, D]])
    N = np.zeros_like(M)
    N[:n, :n] = np.eye(n)
    vals = scipy.linalg.eigvals(M, N)
    return vals[np.isfinite(vals)]


def body_tf(scenario: Scenario, s: np.ndarray) -> np.ndarray:
    """G(s) = 1/(J s) + alpha s / (s^2 + 2 zeta_r w_r s + w_r^2), rad/s per in-oz."""
    g = scenario.gimbal
    J, alpha, w, zeta = g.inertia, g.modes[0].modal_gain, 2 * np.pi * g.modes[0].frequency_hz, g.modes[0].damping
    return 1.0 / (J * s) + alpha * s / (s**2 + 2 * zeta * w * s + w**2)


def gyro_tf(scenario: Scenario, s: np.ndarray) -> np.ndarray:
    """w_g^2 / (s^2 + 2 zeta_g w_g s + w_g^2)."""
    w, zeta = 2 * np.pi * scenario.gyro.frequency_hz, scenario.gyro.damping
    return w**2 / (s**2 + 2 * zeta * w * s + w**2)


def test_truth_torque_to_los_rate_is_rigid_body_plus_mode(scenario: Scenario, model: GimbalModel) -> None:
    t = model.truth
    got = frequency_response(t.A, t.B[:, 0], t.C[0], S)
    np.testing.assert_allclose(got, body_tf(scenario, S), rtol=1e-9, atol=0.0)


def test_truth_torque_to_gyro_rate_is_body_times_gyro(scenario: Scenario, model: GimbalModel) -> None:
    t = model.truth
    got = frequency_response(t.A, t.B[:, 0], t.C[1], S)
    np.testing.assert_allclose(got, body_tf(scenario, S) * gyro_tf(scenario, S), rtol=1e-9, atol=0.0)


def test_design_friction_column_is_minus_torque(scenario: Scenario, model: GimbalModel) -> None:
    # T_f enters as a torque -T_f: the x1 response to the input vector -A[:, 5] is G(s).
    A = model.design.A
    e1 = np.eye(6)[0]
    got = frequency_response(A, -A[:, 5], e1, S)
    np.testing.assert_allclose(got, body_tf(scenario, S), rtol=1e-9, atol=0.0)


def test_design_control_column_and_measurement(scenario: Scenario, model: GimbalModel) -> None:
    d, kckt = model.design, scenario.actuator.torque_gain
    e1 = np.eye(6)[0]
    np.testing.assert_allclose(
        frequency_response(d.A, d.B[:, 0], e1, S), kckt * body_tf(scenario, S), rtol=1e-9, atol=0.0
    )
    # z = 10 (cmd - K_G x4) + v: the u-to-z map is -10 K_G K_c K_T G(s) H_g(s).
    expected = -10.0 * scenario.gyro.scale_factor * kckt * body_tf(scenario, S) * gyro_tf(scenario, S)
    np.testing.assert_allclose(frequency_response(d.A, d.B[:, 0], d.C[0], S), expected, rtol=1e-9, atol=0.0)


def test_rigid_body_block_matches_formula(scenario: Scenario) -> None:
    body = rigid_body_with_modes(scenario.gimbal)
    got = frequency_response(body.A, body.B[:, 0], body.C[0], S)
    np.testing.assert_allclose(got, body_tf(scenario, S), rtol=1e-9, atol=0.0)


def test_rate_gyro_block_matches_formula(scenario: Scenario) -> None:
    gyro = rate_gyro(scenario.gyro)
    got = frequency_response(gyro.A, gyro.B[:, 0], gyro.C[0], S)
    np.testing.assert_allclose(got, gyro_tf(scenario, S), rtol=1e-9, atol=0.0)
    assert gyro.D[0, 0] == 0.0


def test_truth_x1_to_x4_is_the_gyro(scenario: Scenario, model: GimbalModel) -> None:
    # Within the truth plant, the gyro sub-block (x4, x5) is driven by x1 alone.
    A = model.truth.A
    b = A[3:, 0]  # input from x1
    np.testing.assert_array_equal(A[3:, 1:3], np.zeros((2, 2)))
    got = frequency_response(A[3:, 3:], b, np.array([1.0, 0.0]), S)
    np.testing.assert_allclose(got, gyro_tf(scenario, S), rtol=1e-9, atol=0.0)


def test_right_half_plane_zero_near_407_hz(scenario: Scenario, model: GimbalModel) -> None:
    # Non-collocated mode: 1/J + alpha < 0, so G has a real RHP zero (docs/model.md).
    g = scenario.gimbal
    assert 1.0 / g.inertia + g.modes[0].modal_gain < 0.0
    zeros = invariant_zeros(model.truth.A, model.truth.B, model.truth.C[:1], model.truth.D[:1])
    rhp = zeros[(zeros.real > 0) & (np.abs(zeros.imag) < 1e-9 * np.abs(zeros))].real
    assert rhp.size == 1
    assert 400.0 <= rhp[0] / (2 * np.pi) <= 415.0
    # It is the root of (1 + alpha J) s^2 + 2 zeta w s + w^2, and the truth plant's G vanishes there.
    w, zeta = g.modes[0].frequency, g.modes[0].damping
    roots = np.roots([1.0 + g.modes[0].modal_gain * g.inertia, 2 * zeta * w, w**2])
    np.testing.assert_allclose(rhp[0], roots.real.max(), rtol=1e-9, atol=0.0)
    t = model.truth
    at_zero = frequency_response(t.A, t.B[:, 0], t.C[0], np.array([rhp[0]]))[0]
    assert abs(at_zero) < 1e-9 * abs(1.0 / (g.inertia * rhp[0]))
    # The same zero from the 3-state body alone, whose poles are the integrator and the mode.
    body = rigid_body_with_modes(g)
    body_zeros = invariant_zeros(body.A, body.B, body.C, body.D)
    np.testing.assert_allclose(np.sort(body_zeros.real), np.sort(roots.real), rtol=1e-9, atol=0.0)
    poles = np.linalg.eigvals(body.A)
    np.testing.assert_allclose(np.sort(np.abs(poles)), [0.0, w, w], rtol=1e-9, atol=1e-9)


def test_design_B_and_friction_column(scenario: Scenario, model: GimbalModel) -> None:
    g, kckt = scenario.gimbal, scenario.actuator.torque_gain
    J, alpha, w, zeta = g.inertia, g.modes[0].modal_gain, g.modes[0].frequency, g.modes[0].damping
    B = model.design.B
    expected_u = kckt * np.array([alpha + 1 / J, -2 * zeta * w * alpha, -(w**2) * alpha, 0.0, 0.0, 0.0])
    np.testing.assert_allclose(B[:, 0], expected_u, rtol=1e-12, atol=0.0)
    np.testing.assert_array_equal(B[:, 1], np.eye(6)[5])  # D = e6
    A = model.design.A
    np.testing.assert_allclose(A[:3, 5], -B[:3, 0] / kckt, rtol=1e-12, atol=0.0)
    np.testing.assert_array_equal(A[3:, 5], np.zeros(3))  # no friction into the gyro or itself (tau = inf)
    assert model.torque_gain == pytest.approx(0.1 * 38.0, rel=1e-12)


def test_design_measurement_row(scenario: Scenario, model: GimbalModel) -> None:
    expected = np.zeros(6)
    expected[3] = -scenario.gyro.error_gain * scenario.gyro.scale_factor
    np.testing.assert_allclose(model.C, expected, rtol=1e-12, atol=0.0)


def test_blocks_are_continuous_types(model: GimbalModel) -> None:
    assert isinstance(model.design, ContinuousSS) and isinstance(model.truth, ContinuousSS)
    assert model.design.B.shape == (6, 2) and model.truth.A.shape == (5, 5)
