"""The linear-loop check that flags a run of an unstable design, against python-control."""

from __future__ import annotations

import control
import numpy as np
import pytest

from gimbalstab.analysis import fixed_gain_loop, linear_loop_check
from gimbalstab.design import design_scenario
from tests._helpers import load


def _python_control_radius(delay_samples: int) -> float:
    """Largest closed-loop |pole| of -K P z^-d, the loop broken at the plant input, from python-control."""
    s = load()
    loop = fixed_gain_loop(s, design_scenario(s).controller(), delay=0.0)
    T = loop.period
    P = control.ss(loop.plant.A, loop.plant.B, loop.plant.C, loop.plant.D, T)
    K = control.ss(loop.controller.A, loop.controller.B, loop.controller.C, loop.controller.D, T)
    L = -K * P
    for _ in range(delay_samples):
        L = L * control.tf([1.0], [1.0, 0.0], T)
    return float(np.max(np.abs(control.poles(control.feedback(L, 1)))))


@pytest.mark.parametrize("delay_samples", [0, 1])
def test_the_radius_is_python_controls_closed_loop(delay_samples: int) -> None:
    # The paper's design, run with no delay and with a delay of one sample (the z^-1 in the loop).
    s = load({"sampling": {"delay": delay_samples * 0.0025}})
    check = linear_loop_check(s, design_scenario(s).controller())
    assert check.linear_loop_spectral_radius == pytest.approx(_python_control_radius(delay_samples), rel=1e-6)
    assert check.linear_loop_stable is (delay_samples == 0)


def test_the_warning_names_the_controller_the_radius_and_the_delay() -> None:
    s = load({"sampling": {"delay": 0.00125}})
    check = linear_loop_check(s, design_scenario(s).controller())
    assert check.linear_loop_spectral_radius > 1.0
    text = check.warning("LQG", delay=0.00125)
    assert text.startswith("the LQG design's linear loop is unstable on this plant (closed-loop spectral radius 1.02")
    assert "at a loop delay of 0.00125 s" in text
