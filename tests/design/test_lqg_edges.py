"""The LQG at its edges: the design model with past controls appended (for the cost's low-pass and
for a delay beyond one sample), the mode weight on that model against python-control's dlqr, and
a plant without a bearing-rate output.

The past controls are states the filter knows exactly (docs/model.md): no process noise drives them,
the gyro does not see them, and the bearing row gives them no rate.
"""

from __future__ import annotations

import control
import numpy as np
import pytest

from gimbalstab.design import design_scenario
from gimbalstab.design.lqg import design_lqg, discretize_model
from gimbalstab.model import GimbalModel
from gimbalstab.model.plant import rigid_body_with_modes
from gimbalstab.params import Scenario
from tests._helpers import load, model_of

T = 0.0025


def assert_past_controls_are_known_exactly(p, n: int, M: int) -> None:
    """States n .. n+M-1 of ``p`` are past controls: no noise in, no measurement of them, no bearing rate."""
    assert p.Ad.shape == (n + M, n + M) and p.states.past_controls == tuple(range(n, n + M))
    assert len(p.states.names) == n + M
    for name in ("B0", "B1", "Dd", "C"):
        assert getattr(p, name).shape == (n + M,), name
    np.testing.assert_array_equal(p.Dd[n:], 0.0)
    np.testing.assert_array_equal(p.C[n:], 0.0)
    np.testing.assert_array_equal(p.Qd[n:, :], 0.0)
    np.testing.assert_array_equal(p.Qd[:, n:], 0.0)
    np.testing.assert_array_equal(p.B1, 0.0)  # the model is undelayed: u_{k-1} is a state now


@pytest.mark.parametrize(
    ("delay", "f_u", "M"),
    [(0.0, 50.0, 1), (1.5 * T, 0.0, 2), (2.0 * T, 0.0, 2)],
)
def test_past_controls_appended_to_the_model_carry_no_noise_measurement_or_bearing_rate(
    model: GimbalModel, scenario: Scenario, delay: float, f_u: float, M: int
) -> None:
    reg = load({"regulator": {"control_lowpass_hz": f_u}}).regulator
    d = design_lqg(model, estimator=scenario.estimator, regulator=reg, period=T, saturation=10.0, delay=delay)
    p, base = d.plant, discretize_model(model, scenario.estimator, period=T)
    n = base.Ad.shape[0]
    assert_past_controls_are_known_exactly(p, n, M)
    # The plant's own noise input and measurement are the undelayed model's.
    np.testing.assert_array_equal(p.Dd[:n], base.Dd)
    np.testing.assert_array_equal(p.C[:n], base.C)
    np.testing.assert_array_equal(p.Qd[:n, :n], base.Qd)
    assert p.delay == delay and p.period == T and p.Rd == base.Rd
    # The bearing row is a row over the design model's states, zero on the past controls.
    bearing = p.states.bearing
    assert bearing is not None and bearing.shape == (n + M,)
    np.testing.assert_array_equal(bearing[: len(model.states.bearing)], model.states.bearing)
    np.testing.assert_array_equal(bearing[len(model.states.bearing):], 0.0)


def test_mode_weight_with_the_lowpass_cost_matches_python_control_dlqr(scenario: Scenario) -> None:
    # Cost x1^2 + w_m x_m^2 + R_u (u_k - a u_{k-1})^2 / (1 - a)^2 on the rigid body, mode and u_{k-1},
    # with x_m = -q / w^2 the mode's rate (docs/model.md's realisation), built here by hand.
    w_m, f_u = 30.0, 50.0
    d = design_scenario(load({"regulator": {"mode_weight": w_m, "control_lowpass_hz": f_u}}))
    p0 = design_scenario(scenario).plant
    a = np.exp(-2 * np.pi * f_u * T)
    A = np.zeros((4, 4))
    A[:3, :3] = p0.Ad[:3, :3]
    B = np.append(p0.Bd[:3], 1.0)[:, None]
    r = scenario.regulator.control_weight / (1 - a) ** 2
    w = 2 * np.pi * scenario.gimbal.modes[0].frequency_hz
    c_m = np.array([0.0, 0.0, -1.0 / w**2, 0.0])
    e = np.array([0.0, 0.0, 0.0, 1.0])
    Q = np.diag([1.0, 0.0, 0.0, 0.0]) + w_m * np.outer(c_m, c_m) + r * a**2 * np.outer(e, e)
    L, S, _ = control.dlqr(A, B, Q, np.array([[r]]), -r * a * e[:, None])
    u_prev = d.plant.states.names.index("u_k-1")
    # rtol as test_control_lowpass.py's: two DARE solutions of condition ~1e7 agree to about 1e-9.
    np.testing.assert_allclose(d.G[[0, 1, 2, u_prev]], np.asarray(L)[0], rtol=1e-7, atol=0.0)
    np.testing.assert_allclose(d.S, S, rtol=1e-7, atol=1e-12 * np.max(np.abs(S)))


def test_a_plant_without_a_bearing_output_still_takes_the_lowpass_cost(scenario: Scenario) -> None:
    body = rigid_body_with_modes(scenario.gimbal).to_control(inputs=["torque"], outputs=["los_rate"])
    m = GimbalModel.from_lti(body, gyro=scenario.gyro, actuator=scenario.actuator, estimator=scenario.estimator)
    assert m.states.bearing is None
    reg = load({"regulator": {"control_lowpass_hz": 50.0}}).regulator
    d = design_lqg(m, estimator=scenario.estimator, regulator=reg, period=T, saturation=10.0)
    assert d.plant.states.bearing is None and d.plant.states.names[-1] == "u_k-1"
    # The same cost on the same plant as the preset's model (which has a bearing row), in another basis of
    # the mode's states: the same regulator poles, and the same gains on the rigid body, friction and u_{k-1}.
    ref = design_lqg(model_of(scenario), estimator=scenario.estimator, regulator=reg, period=T, saturation=10.0)
    np.testing.assert_allclose(np.sort_complex(d.regulator_poles), np.sort_complex(ref.regulator_poles), rtol=1e-9)
    np.testing.assert_allclose(d.G[[0, 5, 6]], ref.G[[0, 5, 6]], rtol=1e-9, atol=0.0)
