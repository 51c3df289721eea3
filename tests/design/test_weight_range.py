"""The design weights' valid ranges (docs/model.md, valid weights): refused from both sides of each
edge before any Riccati solve, the same on every machine."""

from __future__ import annotations

import numpy as np
import pytest

from gimbalstab.design import design_scenario, discretize_model
from gimbalstab.model.lti import zoh
from gimbalstab.design.riccati import WEIGHT_RATIO_RANGE, response_horizon, weight_ratio
from gimbalstab.errors import ConfigError, DesignError, WeightRangeError
from tests._helpers import load, model_of

LO, HI = WEIGHT_RATIO_RANGE
EDGE = 1e-6  # relative step across an edge: far above the ratio's rounding, far below its size


def test_the_range_is_four_digits_short_of_double_precision_either_way() -> None:
    eps = np.finfo(float).eps
    assert LO == pytest.approx(1e4 * eps, rel=1e-15) and HI == pytest.approx(1 / (1e4 * eps), rel=1e-15)


def test_the_horizon_covers_one_period_of_the_slowest_pole() -> None:
    lag = np.array([[0.0, 1.0], [0.0, -2 * np.pi * 100.0]])  # an integrator and a 100 Hz lag
    assert response_horizon(lag, 1e-4) == 100 and response_horizon(lag, 1e-2) == 2  # at least the order
    assert response_horizon(np.zeros((3, 3)), 1e-3) == 3  # integrators only
    s = load()
    assert response_horizon(model_of(s).design.A, s.sampling.period) == 6  # 159 Hz gyro at 400 Hz: the order


def test_faster_sampling_of_the_same_gimbal_is_not_refused() -> None:
    # Per sample, the friction's noise shows at the gyro as a high power of T; over one period of the
    # gyro's lag it does not, so the preset's weights stay valid from 400 Hz to 100 kHz.
    for period, substeps in ((1e-3, 16), (1e-4, 4), (1e-5, 2)):
        design_scenario(load({"sampling": {"period": period, "substeps": substeps}}))


def test_weight_ratio_of_an_integrator_and_of_a_delayed_output() -> None:
    assert weight_ratio(np.array([[1.0]]), np.array([0.5]), np.eye(1)) == 0.25
    # Seen only through a second state: zero at k = 1, b^2 at k = 2.
    A, b, M = np.array([[0.0, 0.0], [1.0, 0.0]]), np.array([3.0, 0.0]), np.diag([0.0, 1.0])
    assert weight_ratio(A, b, M) == 9.0


def test_an_integrators_pole_moves_by_the_square_root_of_the_ratio() -> None:
    # The range's lower edge rests on this: x' = x + b u with cost x^2 + r u^2 has its closed-loop pole at
    # 1 - sqrt(b^2 / r) to first order, so at the edge the rigid body moves by sqrt(sqrt(eps)) = 1.2e-4.
    from gimbalstab.design import solve_dare
    b = 1e-3
    for ratio in (1e-4, 1e-6, LO):
        r = b**2 / ratio
        S = solve_dare(np.eye(1), np.array([[b]]), np.eye(1), np.array([[r]]), what="integrator")
        pole = 1.0 - b * float(S[0, 0]) * b / (b * b * float(S[0, 0]) + r)
        assert 1.0 - pole == pytest.approx(np.sqrt(ratio), rel=2 * np.sqrt(ratio))


def _control_edges() -> tuple[float, float]:
    s = load()
    p = discretize_model(model_of(s), s.estimator, period=s.sampling.period)
    r = list(p.states.regulated)
    e1 = np.zeros(len(r))
    e1[r.index(p.states.los_rate)] = 1.0
    H = response_horizon(model_of(s).design.A, s.sampling.period)
    ratio = weight_ratio(p.Ad[np.ix_(r, r)], p.B0[r], np.outer(e1, e1), horizon=H)  # the LQR's at R_u = 1
    return ratio / HI, ratio / LO


@pytest.mark.parametrize("edge", [0, 1])
def test_the_control_weight_at_each_edge(edge: int) -> None:
    value = _control_edges()[edge]
    inside, outside = (value * (1 + EDGE), value * (1 - EDGE)) if edge == 0 else (value * (1 - EDGE), value * (1 + EDGE))
    design_scenario(load({"regulator": {"control_weight": inside}}))
    with pytest.raises(WeightRangeError, match=r"^regulator\.control_weight: must lie in \[1\.15e-17, 2\.33e\+06\] "):
        design_scenario(load({"regulator": {"control_weight": outside}}))


def _noise_edges(q: float = 250.0) -> tuple[float, float, float]:
    """Q / R at each edge, and the largest LTR weight at Q = ``q``, for the brassboard."""
    s = load()
    m = model_of(s)
    d = zoh(m.design, s.sampling.period)
    H, CC, R = response_horizon(m.design.A, s.sampling.period), np.outer(m.C, m.C), s.estimator.measurement_noise_psd
    per_ratio = weight_ratio(d.A, d.B[:, 1], CC, horizon=H)
    per_ltr = weight_ratio(d.A, d.B[:, 0] / m.torque_gain, CC, horizon=H) / R
    top = min(HI, per_ratio * q / R / LO) / per_ltr  # its own ratio, and no more than 1 / (1e4 eps) of Q's
    return LO / per_ratio, HI / per_ratio, top


@pytest.mark.parametrize("edge", [0, 1])
def test_q_over_r_at_each_edge(edge: int) -> None:
    R = 5e-7
    q_over_r = _noise_edges()[edge]
    inside, outside = (q_over_r * (1 + EDGE), q_over_r * (1 - EDGE)) if edge == 0 else (q_over_r * (1 - EDGE), q_over_r * (1 + EDGE))
    design_scenario(load({"estimator": {"process_noise_psd": inside * R}}))
    with pytest.raises(WeightRangeError, match=r"^estimator\.process_noise_psd, estimator\.measurement_noise_psd: Q / R must"):
        design_scenario(load({"estimator": {"process_noise_psd": outside * R}}))
    # Only the ratio counts: both scaled by 1e6 give the same verdict.
    big = {"estimator": {"process_noise_psd": inside * R * 1e6, "measurement_noise_psd": R * 1e6}}
    design_scenario(load(big))


def test_only_q_over_r_sets_the_filter() -> None:
    big = design_scenario(load({"estimator": {"process_noise_psd": 250.0 * 1e6, "measurement_noise_psd": 5e-7 * 1e6}}))
    np.testing.assert_allclose(big.K, design_scenario(load()).K, rtol=1e-9)


@pytest.mark.parametrize(("q", "match"), [(250.0, r"\[0, 9\.13e\+07\]"), (1e-3, r"\[0, 2\.6e\+04\]")])
def test_the_ltr_weight_at_its_top_and_any_weight_below(q: float, match: str) -> None:
    # The top is the LTR weight's own ratio's, or where it would bury the friction's noise Q by more
    # than 1 / (1e4 eps), whichever is lower: at the preset's Q its own, at Q = 1e-3 Q's.
    top = _noise_edges(q)[2]
    s = load({"sampling": {"delay": 0.0025}, "estimator": {"process_noise_psd": q}})
    for w in (0.0, 1e-30, top * (1 - EDGE)):
        design_scenario(s, delay_aware=True, input_noise_psd=w)
    with pytest.raises(WeightRangeError, match=rf"^input_noise_psd: must lie in {match} \(in-oz\)\^2/Hz"):
        design_scenario(s, delay_aware=True, input_noise_psd=top * (1 + EDGE))


def test_a_weight_out_of_range_is_a_config_error_and_a_failed_design() -> None:
    # A ConfigError for the user (one line, its key); a DesignError for a search, which skips the point.
    with pytest.raises(WeightRangeError) as info:
        design_scenario(load({"regulator": {"control_weight": 1e20}}))
    assert isinstance(info.value, ConfigError) and isinstance(info.value, DesignError)
