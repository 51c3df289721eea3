"""The LQG family's search space: its box, coordinates, and why R is not a coordinate."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from gimbalstab.analysis.margins import MarginDemand
from gimbalstab.design import design_lqg
from gimbalstab.errors import ConfigError
from gimbalstab.model import build_model
from gimbalstab.tuning.lqg_space import LQGObjective, LQGSearchBox
from tests.conftest import quiet_scenario


def _design(s, *, Q, R, q):
    est = dataclasses.replace(s.estimator, process_noise_psd=Q, measurement_noise_psd=R)
    m = build_model(gimbal=s.gimbal, gyro=s.gyro, actuator=s.actuator, estimator=est)
    return design_lqg(m, estimator=est, regulator=s.regulator, period=s.sampling.period, saturation=10.0,
                      input_noise_psd=q)


@pytest.mark.parametrize("c", [1e-3, 7.0, 1e4])
def test_scaling_every_noise_together_leaves_the_controller(c):
    # The Kalman gain depends on Q, q and R only through Q/R and q/R: a free R adds nothing.
    s = quiet_scenario()
    a = _design(s, Q=250.0, R=5e-7, q=100.0)
    b = _design(s, Q=250.0 * c, R=5e-7 * c, q=100.0 * c)
    np.testing.assert_allclose(b.K, a.K, rtol=1e-7, atol=1e-12 * np.max(np.abs(a.K)))
    np.testing.assert_allclose(b.P, c * a.P, rtol=1e-7, atol=1e-12 * c * np.max(np.abs(a.P)))
    # ... while changing R alone does change it
    d = _design(s, Q=250.0, R=5e-7 * 1e4, q=100.0)
    assert np.max(np.abs(d.K - a.K) / np.abs(a.K)) > 1e-3


def test_coordinates_round_trip_and_zero_is_reachable():
    box = LQGSearchBox()
    w = {"control_weight": 1e-5, "process_noise_psd": 250.0, "input_noise_psd": 0.0, "mode_weight": 3.0,
         "friction_rate": 5.0}
    back = box.weights(box.coordinates(w))
    assert all(math.isclose(back[k], v, rel_tol=1e-12, abs_tol=1e-15) for k, v in w.items())
    assert box.weights((0.0, 0.0, -0.3, -1.0, -2.0))["input_noise_psd"] == 0.0  # below log(1 + 0): off
    assert box.lower == (math.log(1e-8), math.log(10.0), 0.0, 0.0, 0.0)


@pytest.mark.parametrize(("field", "value", "match"), [
    ("control_weight", (0.0, 1.0), "control_weight: must be \\(low, high\\) with a positive number"),
    ("mode_weight", (-1.0, 1.0), "mode_weight: must be \\(low, high\\) with 0"),
    ("process_noise_psd", (10.0, 1.0), "process_noise_psd: must be"),
])
def test_bad_box(field, value, match):
    with pytest.raises(ConfigError, match=match):
        LQGSearchBox(**{field: value})


def test_objective_is_the_rms_where_the_margins_hold_and_inf_where_not():
    s = quiet_scenario()
    box = LQGSearchBox()
    obj = LQGObjective(s, box, training_seed=1, duration=1.0, gain_span_db=16.0)
    x = box.coordinates({"control_weight": 1e-5, "process_noise_psd": 250.0, "input_noise_psd": 100.0,
                         "mode_weight": 0.0, "friction_rate": 0.0})
    m = obj.screen(x).margins
    assert m is not None and m.stable
    loose = MarginDemand(gain_margin_db=1.0, phase_margin_deg=10.0)
    strict = MarginDemand(gain_margin_db=min(m.gain_margin_upper_db, -m.gain_margin_lower_db) + 1.0,
                          phase_margin_deg=10.0)
    v = obj.value(x, loose)
    assert math.isfinite(v) and v > 0 and obj.value(x, strict) == math.inf
    assert len(obj.rms) == 1 and obj.value(x, loose) == v  # simulated once


def test_grid_starts_are_the_tuners_grid_inside_the_box():
    from gimbalstab.tuning.lqg import LQGTuningSpec

    t = LQGTuningSpec(control_weight_grid=(1e-9, 1e-6), process_noise_grid=(10.0, 250.0), input_noise_grid=(0.0, 10.0))
    box = LQGSearchBox(control_weight=(1e-8, 1e-4), mode_weight=(2.0, 50.0))
    starts = [box.weights(x) for x in box.grid_starts(t)]
    assert len(starts) == 4  # R_u = 1e-9 lies outside the box
    assert all(w["control_weight"] == pytest.approx(1e-6, rel=1e-12) and w["mode_weight"] == pytest.approx(2.0, rel=1e-12)
               for w in starts)
    assert {round(w["input_noise_psd"], 9) for w in starts} == {0.0, 10.0}


@pytest.mark.parametrize("rate", [0.0, 5.0])
def test_the_friction_rate_is_the_estimators_friction_time_constant(rate):
    # r_f = 1 / tau through the config's own key; r_f = 0 is the paper's random walk (tau = inf).
    from gimbalstab.tuning.lqg_space import lqg_design

    w = {"control_weight": 2e-5, "process_noise_psd": 80.0, "input_noise_psd": 0.0, "mode_weight": 2.0,
         "friction_rate": rate}
    tau = math.inf if rate == 0 else 1.0 / rate
    s = quiet_scenario(estimator={"friction_time_constant": tau}, regulator={"control_weight": 2e-5, "mode_weight": 2.0})
    est = dataclasses.replace(s.estimator, process_noise_psd=80.0)
    m = build_model(gimbal=s.gimbal, gyro=s.gyro, actuator=s.actuator, estimator=est)
    ref = design_lqg(m, estimator=est, regulator=s.regulator, period=s.sampling.period,
                     saturation=s.actuator.saturation, input_noise_psd=0.0)
    got = lqg_design(quiet_scenario(), w)
    np.testing.assert_allclose(got.K, ref.K, rtol=1e-12, atol=0)
    np.testing.assert_allclose(got.controller().A_c, ref.controller().A_c, rtol=1e-12, atol=1e-15)
    if rate > 0:  # and it is a different filter from the random walk's
        walk = lqg_design(quiet_scenario(), {**w, "friction_rate": 0.0})
        assert np.max(np.abs(walk.K - got.K)) > 1e-6 * np.max(np.abs(got.K))
