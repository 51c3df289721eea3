"""Property: any plant within the schema's bounds designs to a stable loop, or says in one line why not."""

from __future__ import annotations

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from gimbalstab.analysis.loop import fixed_gain_loop
from gimbalstab.design import design_scenario
from gimbalstab.errors import DesignError
from tests._helpers import load


@st.composite
def plants(draw: st.DrawFn) -> dict:
    """A config overlay: 0-3 modes below 0.75 Nyquist, an inertia, a gyro, a sample period and weights."""
    period = draw(st.sampled_from([0.001, 0.0025]))
    top = 0.75 * 0.5 / period
    inertia = draw(st.floats(0.5, 20.0))
    n = draw(st.integers(0, 3))
    modes = [
        {
            "frequency_hz": draw(st.floats(5.0, top)),
            "damping": draw(st.floats(0.002, 0.3)),
            "modal_gain": draw(st.floats(-1.0, 1.0)) / inertia,
        }
        for _ in range(n)
    ]
    gyro = draw(st.sampled_from(["second_order", "ideal"]))
    return {
        "gimbal": {"inertia": inertia, "modes": modes},
        "gyro": {"model": gyro, "frequency_hz": draw(st.floats(50.0, top))},
        "sampling": {"period": period},
        "regulator": {"control_weight": draw(st.floats(1e-9, 1e-4))},
        "estimator": {"process_noise_psd": draw(st.floats(1.0, 1e4))},
    }


def _dare_residual(A, B, Q, R, S) -> float:
    """|A'SA - A'SB (B'SB + R)^-1 B'SA + Q - S| relative to |S|."""
    G = np.linalg.solve(B.T @ S @ B + R, B.T @ S @ A)
    return float(np.linalg.norm(A.T @ S @ A - A.T @ S @ B @ G + Q - S) / np.linalg.norm(S))


@given(overlay=plants())
def test_random_plants_design_to_a_stable_loop_or_one_line_why_not(overlay: dict) -> None:
    s = load(overlay)
    try:
        d = design_scenario(s)
    except DesignError as exc:
        assert str(exc) and "\n" not in str(exc)
        return
    p, sm = d.plant, d.plant.states
    r = list(sm.regulated)
    Q = np.zeros((len(r), len(r)))
    Q[0, 0] = 1.0
    Ru = np.array([[s.regulator.control_weight]])
    assert _dare_residual(p.Ad[np.ix_(r, r)], p.B0[r, None], Q, Ru, d.S) < 1e-8
    assert _dare_residual(p.Ad.T, p.C[:, None], p.Qd, np.array([[p.Rd]]), d.P) < 1e-8
    assert d.G[sm.friction] == -1.0 / s.actuator.torque_gain
    assert np.max(np.abs(d.estimator_poles)) < 1.0 and np.max(np.abs(d.regulator_poles)) < 1.0
    assert fixed_gain_loop(s, d.controller()).spectral_radius() < 1.0
