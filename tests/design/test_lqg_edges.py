"""The LQG at its edges: the design model with past controls appended (for the cost's low-pass and
for a delay beyond one sample), the mode weight on that model against python-control's dlqr, a plant
without a bearing-rate output, and the weight-range messages in full (key, range, found, why).

The past controls are states the filter knows exactly (docs/model.md): no process noise drives them,
the gyro does not see them, and the bearing row gives them no rate.
"""

from __future__ import annotations

import control
import numpy as np
import pytest

from gimbalstab.design import design_scenario
from gimbalstab.design.lqg import design_lqg, discretize_model
from gimbalstab.design.riccati import WEIGHT_RATIO_RANGE, response_horizon, weight_ratio
from gimbalstab.errors import ConfigError, WeightRangeError
from gimbalstab.model import GimbalModel
from gimbalstab.model.lti import zoh
from gimbalstab.model.plant import rigid_body_with_modes
from gimbalstab.params import Scenario
from tests._helpers import load, model_of

T = 0.0025
LO, HI = WEIGHT_RATIO_RANGE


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
    [(0.0, 50.0, 1), (0.0, 0.5, 1), (1.5 * T, 0.0, 2), (2.0 * T, 0.0, 2)],  # any corner > 0 Hz appends u_{k-1}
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


# --- the weights' messages: the key, the range, what was found and why ---------------------------

WHY = (f"outside it the weights' ratio in the plant's own units leaves [{LO:.2g}, {HI:.2g}], four digits short of "
       "double precision, where the design is decided by rounding (docs/model.md, valid weights)")


def _ratios(s: Scenario) -> tuple[float, float, float]:
    """What R_u = 1, Q / R = 1 and an LTR weight of 1 (in-oz)^2/Hz (at s's R) show over the response horizon."""
    m, period = model_of(s), s.sampling.period
    d = zoh(m.design, period)
    H, CC = response_horizon(m.design.A, period), np.outer(m.C, m.C)
    r = list(m.states.regulated)
    e1 = np.zeros(len(r))
    e1[r.index(m.states.los_rate)] = 1.0
    control_ratio = weight_ratio(d.A[np.ix_(r, r)], d.B[r, 0], np.outer(e1, e1), horizon=H)
    per_ratio = weight_ratio(d.A, d.B[:, 1], CC, horizon=H)
    per_ltr = weight_ratio(d.A, d.B[:, 0] / m.torque_gain, CC, horizon=H) / s.estimator.measurement_noise_psd
    return control_ratio, per_ratio, per_ltr


def test_a_control_weight_out_of_range_says_the_range_what_was_found_and_why() -> None:
    s = load({"regulator": {"control_weight": 1e20}})
    ratio = _ratios(s)[0]
    with pytest.raises(WeightRangeError) as e:
        design_scenario(s)
    assert str(e.value) == (f"regulator.control_weight: must lie in [{ratio / HI:.3g}, {ratio / LO:.3g}] (rad/s)^2/V^2 "
                            f"for this plant, found 1e+20: {WHY}")


@pytest.mark.parametrize("q", [1e-30, 1e30])
def test_a_noise_ratio_out_of_range_says_the_range_what_was_found_and_why(q: float) -> None:
    s = load({"estimator": {"process_noise_psd": q}})
    per_ratio = _ratios(s)[1]
    with pytest.raises(WeightRangeError) as e:
        design_scenario(s)
    assert e.value.key == "estimator.process_noise_psd, estimator.measurement_noise_psd"
    assert e.value.message == (f"Q / R must lie in [{LO / per_ratio:.3g}, {HI / per_ratio:.3g}] (in-oz)^2/s per V^2/Hz "
                               f"for this plant, found {q:g} / 5e-07 = {q / 5e-7:.3g}: {WHY}")


def test_an_ltr_weight_above_its_top_says_the_range_what_was_found_and_why(scenario: Scenario) -> None:
    _, per_ratio, per_ltr = _ratios(scenario)
    Q, R = 250.0, 5e-7
    top = min(HI, per_ratio * Q / R / LO) / per_ltr
    with pytest.raises(WeightRangeError) as e:
        design_scenario(scenario, input_noise_psd=1e30)
    assert str(e.value) == (f"input_noise_psd: must lie in [0, {top:.3g}] (in-oz)^2/Hz for this plant with "
                            f"estimator.process_noise_psd = 250 (in-oz)^2/s and measurement_noise_psd = 5e-07 V^2/Hz, "
                            f"found 1e+30: {WHY}")


@pytest.mark.parametrize("bad", [-1e-300, float("nan"), float("inf")])
def test_an_ltr_weight_that_is_negative_or_not_finite_is_refused_by_name(model, scenario, bad) -> None:
    with pytest.raises(ConfigError) as e:
        discretize_model(model, scenario.estimator, period=T, input_noise_psd=bad)
    assert str(e.value) == f"input_noise_psd: must be >= 0 and finite, found {bad!r}"


# --- eq. (16) with past controls among the regulated states -------------------------------------


@pytest.mark.parametrize(("delay", "f_u"), [(0.0, 50.0), (1.5 * T, 0.0), (1.5 * T, 50.0)])
def test_the_friction_gain_cancels_a_constant_friction_with_past_controls_as_states(model, scenario, delay, f_u) -> None:
    """Under u = -G x (true state) a constant T_f leaves no LOS rate when the LQR also feeds back u_{k-1} ...

    The friction gain carries the past controls' share of the regulator, -(1 + g_u + sum L_past) / (K_c K_T):
    at the fixed point every past control is T_f / (K_c K_T), so the row must cancel all of them. The
    paper's -1 / (K_c K_T) alone leaves a steady LOS rate.
    """
    reg = load({"regulator": {"control_lowpass_hz": f_u}}).regulator
    d = design_lqg(model, estimator=scenario.estimator, regulator=reg, period=T, saturation=10.0, delay=delay)
    p, sm = d.plant, d.plant.states
    assert sm.past_controls and not p.delayed and d.previous_control_gain == 0.0

    def settle(G: np.ndarray) -> np.ndarray:
        x = np.zeros(len(G))
        x[sm.friction] = 4.47  # T_o, in-oz
        for _ in range(4000):
            x = p.Ad @ x + p.B0 * float(-G @ x)
        return x

    x = settle(d.G)
    # The fixed point: rest, and every past control at T_f / (K_c K_T), to the rounding of 4000 steps.
    assert abs(x[sm.los_rate]) < 1e-12
    np.testing.assert_allclose(x[list(sm.past_controls)], 4.47 / scenario.actuator.torque_gain, rtol=1e-10)
    paper = d.G.copy()
    paper[sm.friction] = -1.0 / scenario.actuator.torque_gain
    assert abs(settle(paper)[sm.los_rate]) > 1e4 * 1e-12  # 7e-5 rad/s or more here: far outside the bound above


@pytest.mark.parametrize("q", [1e-6, 0.5, 100.0])
def test_the_ltr_noise_adds_its_torque_column_to_the_process_noise(model, scenario, q) -> None:
    # Q_d = D_d (Q/T) D_d' + D_t (q/T) D_t', D_t the ZOH of a unit torque where the motor torque enters:
    # the control's column per (K_c K_T). Any q > 0 counts, however small.
    base = discretize_model(model, scenario.estimator, period=T)
    ltr = discretize_model(model, scenario.estimator, period=T, input_noise_psd=q)
    Dt = zoh(model.design, T).B[:, 0] / scenario.actuator.torque_gain
    added = np.outer(Dt, Dt) * (q / T)
    # One addition per entry: each entry of the sum is right to an eps of the larger of its two terms.
    np.testing.assert_allclose(ltr.Qd - base.Qd, added, rtol=0.0,
                               atol=4 * np.finfo(float).eps * np.max(np.abs(ltr.Qd)))
    assert np.max(np.abs(added)) > 1e3 * 4 * np.finfo(float).eps * np.max(np.abs(ltr.Qd))  # the check can see it
    np.testing.assert_array_equal(ltr.Ad, base.Ad)
    assert ltr.Rd == base.Rd


def _last_inside(inside, start: float, out: float) -> tuple[float, float]:
    """The last double inside a range, from ``start`` towards ``out`` (+-inf), and the next one, outside it."""
    x = start
    while not inside(x):
        x = float(np.nextafter(x, -out))
    while inside(float(np.nextafter(x, out))):
        x = float(np.nextafter(x, out))
    return x, float(np.nextafter(x, out))


def test_q_over_r_at_each_edge_to_the_last_ulp(scenario: Scenario) -> None:
    # The check computes per_ratio * Q / R; stepping Q one ulp at a time from edge * R / per_ratio finds the
    # last Q whose ratio is inside. (Where this was written, that ratio is the edge itself, so an edge that
    # were not inclusive would refuse it.)
    R = scenario.estimator.measurement_noise_psd
    per_ratio = _ratios(scenario)[1]

    def inside(Q: float) -> bool:
        return LO <= per_ratio * Q / R <= HI

    for edge, out in ((LO, -np.inf), (HI, np.inf)):
        Q_in, Q_out = _last_inside(inside, edge * R / per_ratio, out)
        design_scenario(load({"estimator": {"process_noise_psd": Q_in}}))
        with pytest.raises(WeightRangeError, match=r"^estimator\.process_noise_psd, estimator\.measurement_noise_psd: "):
            design_scenario(load({"estimator": {"process_noise_psd": Q_out}}))


def test_the_control_weight_at_each_edge_to_the_last_ulp(model, scenario: Scenario) -> None:
    # As above for R_u: the check computes (ratio * R_u / R_u) / R_u, the ratio the LQR's own model gives.
    p = discretize_model(model, scenario.estimator, period=T)
    r = list(p.states.regulated)
    e1 = np.zeros(len(r))
    e1[r.index(p.states.los_rate)] = 1.0
    ratio = weight_ratio(p.Ad[np.ix_(r, r)], p.B0[r], np.outer(e1, e1), horizon=response_horizon(model.design.A, T))

    def inside(Ru: float) -> bool:
        return LO <= ratio * Ru / Ru / Ru <= HI

    for edge, out in ((LO, np.inf), (HI, -np.inf)):  # a larger R_u gives a smaller ratio
        Ru_in, Ru_out = _last_inside(inside, ratio / edge, out)
        design_scenario(load({"regulator": {"control_weight": Ru_in}}))
        with pytest.raises(WeightRangeError, match=r"^regulator\.control_weight: must lie in "):
            design_scenario(load({"regulator": {"control_weight": Ru_out}}))


@pytest.mark.parametrize(
    ("overrides", "horizon"),
    [({}, 6), ({"sampling": {"period": 1e-4, "substeps": 4}}, 63), ({"estimator": {"process_noise_psd": 1e-8}}, 6)],
)
def test_an_ltr_weight_exactly_at_its_top_is_taken_and_the_next_double_is_not(overrides, horizon) -> None:
    # The top as the check computes it, from the ratios over the response horizon: the plant's order at
    # 400 Hz, one period of its 159 Hz gyro lag at 10 kHz (63 > 6). At Q = 1e-8 the top is
    # where q would bury Q's noise, 0.26 (in-oz)^2/Hz: below 1, so a weight of 1 is refused there.
    s = load(overrides)
    m = model_of(s)
    assert response_horizon(m.design.A, s.sampling.period) == horizon
    _, per_ratio, per_ltr = _ratios(s)
    Q, R = s.estimator.process_noise_psd, s.estimator.measurement_noise_psd
    top = min(HI, per_ratio * Q / R / LO) / per_ltr
    design_scenario(s, input_noise_psd=top)
    for refused in (float(np.nextafter(top, np.inf)), 1.0 if top < 1.0 else 2 * top):
        with pytest.raises(WeightRangeError) as e:
            design_scenario(s, input_noise_psd=refused)
        assert e.value.key == "input_noise_psd"
        assert e.value.message.startswith(f"must lie in [0, {top:.3g}] (in-oz)^2/Hz for this plant")


def test_a_mode_weight_without_a_bearing_row_names_the_option_that_gives_one(scenario: Scenario) -> None:
    body = rigid_body_with_modes(scenario.gimbal).to_control(inputs=["torque"], outputs=["los_rate"])
    m = GimbalModel.from_lti(body, gyro=scenario.gyro, actuator=scenario.actuator, estimator=scenario.estimator)
    reg = load({"regulator": {"mode_weight": 1e-3}}).regulator
    with pytest.raises(ConfigError) as e:
        design_lqg(m, estimator=scenario.estimator, regulator=reg, period=T, saturation=10.0)
    assert str(e.value) == ("regulator.mode_weight: needs the plant's bearing-rate output, to tell the modes' rate from "
                            "the LOS rate: name one (bearing_output) when building the plant from an LTI model, or set "
                            "it to 0")


def test_a_scenario_with_a_delay_gets_the_papers_design_unless_delay_aware() -> None:
    # The paper's LQG ignores the loop delay: by default the design is the undelayed one, bit for bit.
    s = load({"sampling": {"delay": T / 2}})
    paper, aware = design_scenario(s), design_scenario(s, delay_aware=True)
    assert paper.plant.delay == 0.0 and not paper.plant.delayed and paper.previous_control_gain == 0.0
    np.testing.assert_array_equal(paper.G, design_scenario(load()).G)
    assert aware.plant.delay == T / 2 and aware.plant.delayed and aware.previous_control_gain != 0.0


def test_a_kalman_filter_that_cannot_see_an_unstable_state_says_so_naming_it() -> None:
    # A_d = diag(1.5, 0.5) measured only through the second state: the filter's DARE (the LQR's dual) has no
    # stabilising solution, and the error says which equation and which state.
    from gimbalstab.design.lqg import steady_state_kalman
    from gimbalstab.errors import DesignError

    with pytest.raises(DesignError, match=r"^Kalman filter: the Riccati equation has no stabilising solution: the "
                                          r"eigenvalue 1\.5\+0j, mostly in state 'drift', "):
        steady_state_kalman(np.diag([1.5, 0.5]), np.array([0.0, 1.0]), np.eye(2), 1.0, state_names=("drift", "gyro"))


def test_the_design_s_controller_is_its_fixed_gain_form_with_the_friction_estimate_only_when_asked(design) -> None:
    from gimbalstab.design import lqg_fixed_gain

    plain, with_estimate = design.controller(), design.controller(friction_estimate=True)
    assert plain.F_c is None and plain.F_d is None
    ref = lqg_fixed_gain(design, friction_estimate=True)
    np.testing.assert_array_equal(with_estimate.F_c, ref.F_c)
    np.testing.assert_array_equal(with_estimate.A_c, ref.A_c)
