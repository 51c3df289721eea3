"""A plant of any structure: N >= 0 modes, a second-order or ideal gyro, and the state map."""

from __future__ import annotations

import numpy as np
import pytest

from gimbalstab.model.lti import zoh
from gimbalstab.model.plant import rigid_body_with_modes
from gimbalstab.params import GimbalParams, ModeParams
from tests._helpers import load, model_of
from tests._plants import modes, rigid, three_mode, two_mode


def _freq_resp(A, B, C, s):
    return np.array([(C @ np.linalg.solve(si * np.eye(A.shape[0]) - A, B))[0, 0] for si in s])


@pytest.mark.parametrize("n_modes", [0, 1, 2, 3])
def test_body_is_the_rigid_body_plus_each_mode(n_modes: int) -> None:
    spec = [(150.0, 0.02, -0.16), (420.0, 0.03, -0.08), (80.0, 0.05, 0.02)][:n_modes]
    ms = tuple(ModeParams(frequency_hz=f, damping=z, modal_gain=a) for f, z, a in spec)
    g = GimbalParams(inertia=7.34, modes=ms)
    body = rigid_body_with_modes(g)
    s = 2j * np.pi * np.array([1.0, 37.0, 149.0, 151.0, 419.0, 1000.0])
    expected = 1.0 / (7.34 * s)
    for m in ms:
        w = m.frequency
        expected = expected + m.modal_gain * s / (s**2 + 2 * m.damping * w * s + w * w)
    assert body.A.shape == (1 + 2 * n_modes,) * 2
    np.testing.assert_allclose(_freq_resp(body.A, body.B, body.C, s), expected, rtol=1e-10)


def test_state_map_of_the_two_mode_gimbal() -> None:
    m = model_of(two_mode())
    sm = m.states
    assert sm.names == ("los_rate", "mode_1_p", "mode_1_q", "mode_2_p", "mode_2_q", "gyro_rate",
                        "gyro_rate_dot", "friction")
    assert (sm.los_rate, sm.gyro_rate, sm.friction, sm.regulated) == (0, 5, 7, (0, 1, 2, 3, 4))
    assert m.design.A.shape == (8, 8) and m.truth.A.shape == (7, 7)
    assert m.C[sm.gyro_rate] == pytest.approx(-10 * 8.73) and np.count_nonzero(m.C) == 1


@pytest.mark.parametrize("make", [rigid, two_mode, three_mode])
def test_bearing_rate_responds_to_torque_as_one_over_j(make) -> None:
    m = model_of(make())
    c_b, c_l = m.states.relative_rate("bearing"), m.states.relative_rate("los")
    assert float(c_b @ m.truth.B[:, 0]) == pytest.approx(1.0 / 7.34, rel=1e-12)  # the modes excluded
    alphas = sum(mode.modal_gain for mode in make().gimbal.modes)
    assert float(c_l @ m.truth.B[:, 0]) == pytest.approx(1.0 / 7.34 + alphas, rel=1e-12)
    # and it stays the rigid body's rate over a substep, whatever the modes do
    h = 1e-3 / 64
    assert float(c_b @ zoh(m.truth, h).B[:, 0]) == pytest.approx(h / 7.34, rel=1e-3)


def test_ideal_gyro_reads_the_los_rate() -> None:
    m = model_of(load({"gyro": {"model": "ideal"}}))
    assert m.states.gyro_rate == m.states.los_rate == 0
    assert m.truth.A.shape == (3, 3) and "gyro_rate" not in m.states.names
    s = 2j * np.pi * np.array([5.0, 50.0, 500.0])
    P = _freq_resp(m.truth.A, m.truth.B, m.truth.C[1:2], s)  # torque to gyro reading
    np.testing.assert_allclose(P, _freq_resp(m.truth.A, m.truth.B, m.truth.C[0:1], s), rtol=1e-14)


def test_one_mode_is_the_paper_model_bit_for_bit() -> None:
    # The general builder, given the brassboard's one mode, is the 6-state model of eqs. (2)-(7).
    g = load().gimbal
    (mode,) = g.modes
    w, a, J = mode.frequency, mode.modal_gain, g.inertia
    a1, a2 = 2 * mode.damping * w, w * w
    body = rigid_body_with_modes(g)
    np.testing.assert_array_equal(body.A, [[0, 1, 0], [0, -a1, 1], [0, -a2, 0]])
    np.testing.assert_array_equal(body.B[:, 0], [a + 1.0 / J, -a1 * a, -a2 * a])


def test_modes_table_round_trips_through_the_config() -> None:
    s = load({"gimbal": {"modes": modes((166.0, 0.01, -0.16), (190.0, 0.02, -0.05))}})
    assert [m.frequency_hz for m in s.gimbal.modes] == [166.0, 190.0]
    from gimbalstab.config.loader import scenario_to_dict

    again = load({"gimbal": scenario_to_dict(s)["gimbal"]})
    assert again.gimbal == s.gimbal
