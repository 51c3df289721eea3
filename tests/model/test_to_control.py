"""Our systems crossing into python-control: the same frequency response, the same sample period."""

from __future__ import annotations

import sys
from unittest import mock

import control
import numpy as np
import pytest

from gimbalstab.analysis.loop import plant_loop_model
from gimbalstab.design import design_scenario
from gimbalstab.errors import GimbalstabError
from gimbalstab.model.lti import ContinuousSS, DiscreteSS
from tests._helpers import load, model_of
from tests._plants import two_mode

FREQ = np.array([0.3, 3.0, 30.0, 100.0, 159.0, 166.0, 170.0, 199.0])  # Hz, below the 200 Hz Nyquist


def _refuse_laub(self, x):  # noqa: ANN001, ANN202
    raise ImportError("evaluated with python-control's own code, not slycot's")


def _theirs(sys, freq_hz: np.ndarray) -> np.ndarray:
    """python-control's response, (len(freq), outputs, inputs), from its own solver.

    With slycot installed, python-control evaluates a state space by Laub's method (slycot's
    TB05AD), whose error on the sampled brassboard grows with frequency to 4.3e-10 relative at
    199 Hz against a 40-digit evaluation, where ours is 4.4e-12: too coarse an oracle for 1e-10.
    Its own fall-back (a linear solve per frequency) is the oracle here, slycot or not.
    """
    with mock.patch.object(control.StateSpace, "slycot_laub", _refuse_laub):
        r = control.frequency_response(sys, 2 * np.pi * freq_hz)
    return np.moveaxis(np.asarray(r.complex).reshape(sys.noutputs, sys.ninputs, len(freq_hz)), -1, 0)


def test_discrete_plant_to_control() -> None:
    ours = plant_loop_model(load())
    theirs = ours.to_control()
    assert theirs.dt == 0.0025
    np.testing.assert_allclose(_theirs(theirs, FREQ), ours.frequency_response(FREQ), rtol=1e-10, atol=0.0)


@pytest.mark.parametrize("make", [load, two_mode])
def test_gimbal_model_to_control(make) -> None:
    m = model_of(make())
    theirs = m.to_control()
    assert theirs.dt == 0 and theirs.output_labels == ["los_rate", "gyro_rate"]
    assert theirs.state_labels == list(m.states.names[:-1])
    np.testing.assert_allclose(_theirs(theirs, FREQ), m.plant().frequency_response(FREQ), rtol=1e-10, atol=0.0)
    # and ours is the physics: 1/(J s) + sum alpha s / (s^2 + 2 zeta w s + w^2), times K_c K_T
    s_ = 2j * np.pi * FREQ
    body = 1.0 / (7.34 * s_)
    for mode in make().gimbal.modes:
        w = mode.frequency
        body = body + mode.modal_gain * s_ / (s_**2 + 2 * mode.damping * w * s_ + w * w)
    np.testing.assert_allclose(m.plant().frequency_response(FREQ)[:, 0, 0], 3.8 * body, rtol=1e-10)


@pytest.mark.parametrize("make", [load, two_mode])
def test_design_controller_to_control(make) -> None:
    d = design_scenario(make())
    form = d.controller()
    theirs = form.to_control()
    assert theirs.dt == d.plant.period and theirs.input_labels == ["z", "cmd"]
    freq = FREQ[FREQ < 0.5 / d.plant.period]
    np.testing.assert_allclose(_theirs(theirs, freq), form.linear().frequency_response(freq), rtol=1e-10, atol=0.0)
    # the linear form is eqs. (10), (11), (16) run open loop: check one frequency against them directly
    p, K, G = d.plant, d.K, d.G
    z = np.exp(2j * np.pi * 30.0 * p.period)
    n = len(K)
    # x_bar' = A_d x_hat + B_d u, x_hat = x_bar + K (e - C x_bar), u = -G x_hat (cmd = 0)
    I_KC = np.eye(n) - np.outer(K, p.C)
    A = p.Ad @ I_KC - np.outer(p.Bd, G @ I_KC)
    B = p.Ad @ K - p.Bd * (G @ K)
    u_over_z = -G @ I_KC @ np.linalg.solve(z * np.eye(n) - A, B) - G @ K
    assert form.linear().response_at(np.array([z]))[0, 0, 0] == pytest.approx(u_over_z, rel=1e-10)


def test_delayed_and_pi_controllers_to_control() -> None:
    from gimbalstab.config.designs import load_pi_design

    d = design_scenario(load({"sampling": {"delay": 0.0025}}), delay_aware=True, input_noise_psd=1.0)
    for form in (d.controller(), load_pi_design().controller()):
        theirs = form.to_control()
        np.testing.assert_allclose(_theirs(theirs, FREQ), form.linear().frequency_response(FREQ), rtol=1e-10)


def test_continuous_and_discrete_types_keep_their_time_base() -> None:
    c = ContinuousSS(A=[[-2.0]], B=[[1.0]], C=[[3.0]], D=[[0.0]])
    assert c.to_control().dt == 0 and c.frequency_response(np.array([0.0]))[0, 0, 0] == pytest.approx(1.5)
    d = DiscreteSS(A=[[0.5]], B=[[1.0]], C=[[1.0]], D=[[0.0]], dt=0.01)
    assert d.to_control().dt == 0.01 and d.frequency_response(np.array([0.0]))[0, 0, 0] == pytest.approx(2.0)
    with pytest.raises(Exception, match="inputs needs 1 names, found 2"):
        d.to_control(inputs=["a", "b"])


def test_without_python_control_a_clear_error(monkeypatch) -> None:
    monkeypatch.setitem(sys.modules, "control", None)  # import control now raises ImportError
    with pytest.raises(GimbalstabError, match=r"needs python-control; install it with: pip install 'gimbalstab\[control\]'"):
        DiscreteSS(A=[[0.5]], B=[[1.0]], C=[[1.0]], D=[[0.0]], dt=0.01).to_control()
