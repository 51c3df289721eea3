"""The LQG designs on plants other than the brassboard, against python-control's dlqr and dlqe."""

from __future__ import annotations

import control
import numpy as np
import pytest

from gimbalstab.design import design_scenario
from gimbalstab.design.fixed_gain import lqg_fixed_gain
from gimbalstab.analysis.loop import fixed_gain_loop
from tests._plants import rigid, three_mode, two_mode


def test_two_mode_lqg_equals_python_control() -> None:
    s = two_mode()
    d = design_scenario(s)
    p, sm = d.plant, d.plant.states
    # Kalman filter: dlqe returns the predictor gain L = A_d K and the prior covariance.
    q = s.estimator.process_noise_psd / p.period
    L, P, _ = control.dlqe(p.Ad, (p.Dd * np.sqrt(q))[:, None], p.C[None, :], np.eye(1), np.array([[p.Rd]]))
    np.testing.assert_allclose(p.Ad @ d.K, np.asarray(L)[:, 0], rtol=1e-8, atol=0.0)
    np.testing.assert_allclose(d.P, P, rtol=1e-8, atol=1e-12 * np.max(np.abs(P)))
    # Regulator: dlqr on the rigid body and both modes, x1^2 + R_u u^2.
    r = list(sm.regulated)
    assert r == [0, 1, 2, 3, 4]
    Q = np.zeros((5, 5))
    Q[0, 0] = 1.0
    # method="scipy": slycot's DARE (python-control's default when installed) leaves a relative residual of
    # ~3e-8 on this plant, against ~2e-14 for ours and scipy's, more than the rtol tested here
    G, S, _ = control.dlqr(p.Ad[np.ix_(r, r)], p.Bd[r, None], Q, np.array([[s.regulator.control_weight]]),
                           method="scipy")
    np.testing.assert_allclose(d.G[r], np.asarray(G)[0], rtol=1e-8, atol=0.0)
    np.testing.assert_allclose(d.S, S, rtol=1e-8, atol=1e-12 * np.max(np.abs(S)))
    # eq. (16): nothing on the gyro states, the friction cancelled, the command through g1 / K_G.
    assert d.G[sm.gyro_rate] == 0.0 and d.G[sm.gyro_rate + 1] == 0.0
    assert d.G[sm.friction] == pytest.approx(-1.0 / s.actuator.torque_gain, rel=1e-15)
    assert d.command_gain == pytest.approx(d.G[0] / s.gyro.scale_factor, rel=1e-15)
    assert np.max(np.abs(d.estimator_poles)) < 1.0 and np.max(np.abs(d.regulator_poles)) < 1.0


@pytest.mark.parametrize("make, n_states", [(rigid, 4), (three_mode, 10)])
def test_rigid_and_three_mode_designs_are_stable_loops(make, n_states: int) -> None:
    s = make()
    d = design_scenario(s)
    assert d.K.shape == d.G.shape == (n_states,) and d.regulator_poles.shape == (n_states - 3,)
    assert np.max(np.abs(d.estimator_poles)) < 1.0 and np.max(np.abs(d.regulator_poles)) < 1.0
    loop = fixed_gain_loop(s, lqg_fixed_gain(d))
    assert loop.spectral_radius() < 1.0


def test_delay_aware_design_on_the_two_mode_gimbal() -> None:
    s = two_mode(sampling={"delay": 0.001})
    d = design_scenario(s, delay_aware=True, input_noise_psd=1.0)
    assert d.regulator_gain.shape == (6,)  # five regulated states and u_{k-1}
    assert d.G[d.plant.states.friction] == pytest.approx(-(1.0 + d.previous_control_gain) / s.actuator.torque_gain)
    loop = fixed_gain_loop(s, d.controller(), delay=0.001)
    assert loop.spectral_radius() < 1.0
    # a vanishing delay tends to the paper's design
    core, tiny = design_scenario(s), design_scenario(two_mode(sampling={"delay": 1e-12}), delay_aware=True)
    assert tiny.plant.delayed
    np.testing.assert_allclose(tiny.G, core.G, rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(tiny.K, core.K, rtol=1e-8)
