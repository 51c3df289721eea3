"""Friction laws against analytic properties: the Stribeck curve, Dahl's rate-independent
hysteresis, Karnopp sticking, and the one per-substep interface every law shares."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gimbalstab.model.friction import (
    CoulombViscous,
    Dahl,
    Karnopp,
    LuGre,
    SmoothedCoulomb,
    Stribeck,
    friction_law,
    stick_torque,
)
from gimbalstab.params import FRICTION_LAWS, FrictionParams

To, EPS = 4.47, 1e-3
H = 0.0025 / 64  # the brassboard substep, s


def lugre(**kw: float) -> LuGre:
    p = dict(coulomb_torque=To, breakaway_torque=1.5 * To, stribeck_rate=0.01, exponent=2.0,
             stiffness=4.47e4, damping=50.0, viscous_coefficient=5.0)
    p.update(kw)
    return LuGre(**p)


def test_every_law_has_a_distinct_code_and_a_state_of_its_declared_size():
    laws = [friction_law(FrictionParams(coulomb_torque=To, smoothing_rate=EPS, law=name)) for name in FRICTION_LAWS]
    assert sorted(law.code for law in laws) == list(range(len(FRICTION_LAWS)))
    for law in laws:
        s0 = law.initial_state()
        assert s0.shape == (law.state_size,) and s0.dtype == np.float64
        assert law.params.dtype == np.float64 and law.params.ndim == 1
        torque, s1 = law.step(s0, 0.03, H, 0.0)
        assert isinstance(torque, float) and s1.shape == s0.shape
        assert np.all(s0 == 0.0)  # step is pure: the input state is untouched


def test_default_law_is_the_smoothed_coulomb_of_the_core_bit_for_bit():
    law = friction_law(FrictionParams(coulomb_torque=To, smoothing_rate=EPS))
    assert isinstance(law, SmoothedCoulomb)
    rates = np.linspace(-3e-3, 3e-3, 61)
    stepped = [law.step(law.initial_state(), float(v), H, 123.0)[0] for v in rates]
    np.testing.assert_array_equal(stepped, law.torque_array(rates))
    np.testing.assert_array_equal(stepped, To * np.clip(rates / EPS, -1.0, 1.0))


def test_coulomb_viscous_and_stribeck_closed_forms():
    cv = CoulombViscous(coulomb_torque=To, smoothing_rate=EPS, viscous_coefficient=5.0)
    assert cv.torque(0.2) == pytest.approx(To + 1.0, rel=1e-15)
    assert cv.torque(-0.5e-3) == pytest.approx(-0.5 * To - 2.5e-3, rel=1e-15)
    st = Stribeck(coulomb_torque=To, breakaway_torque=6.0, stribeck_rate=0.01, exponent=2.0,
                  viscous_coefficient=5.0, smoothing_rate=EPS)
    for v in (0.002, 0.01, 0.05, -0.02):
        expected = math.copysign(To + (6.0 - To) * math.exp(-((v / 0.01) ** 2)), v) + 5.0 * v
        assert st.torque(v) == pytest.approx(expected, rel=1e-14)
    assert st.torque(0.0) == 0.0 and st.torque(0.5e-3) == pytest.approx(0.5 * (To + (6.0 - To) * math.exp(-0.0025)) + 2.5e-3)


@pytest.mark.parametrize("exponent", [1.0, 2.0])
def test_lugre_steady_state_reproduces_the_stribeck_curve(exponent):
    law = lugre(exponent=exponent)
    curve = Stribeck(coulomb_torque=To, breakaway_torque=1.5 * To, stribeck_rate=0.01, exponent=exponent,
                     viscous_coefficient=5.0, smoothing_rate=EPS)
    rates = np.concatenate([-np.geomspace(2e-3, 1.0, 12), np.geomspace(2e-3, 1.0, 12)])
    for v in rates:
        # One 10 s step and 3000 steps of 1 ms (over 40 relaxation times at the smallest rate)
        # both reach steady sliding: the exact exponential update composes.
        t_big, z_big = law.step(law.initial_state(), float(v), 10.0, 0.0)
        z = law.initial_state()
        for _ in range(3000):
            t_small, z = law.step(z, float(v), 1e-3, 0.0)
        assert z_big[0] == pytest.approx(law.level(v) * np.sign(v) / law.stiffness, rel=1e-12)
        assert t_small == pytest.approx(curve.torque(float(v)), rel=1e-9)
        assert law.steady_torque(float(v)) == pytest.approx(curve.torque(float(v)), rel=1e-12)


def test_lugre_update_is_stable_for_any_substep():
    law = lugre(stiffness=1e9)  # a stiffness that an explicit Euler step of 1 ms would blow up
    z = np.array([0.0])
    bound = law.breakaway_torque / law.stiffness
    for v in (0.3, -1e-4, 2.0, -0.7, 1e-6):
        for h in (1e-6, 1e-3, 1.0):
            _, z = law.step(z, v, h, 0.0)
            assert abs(z[0]) <= bound * (1 + 1e-12)


def _dahl_loop(law: Dahl, *, amplitude: float, frequency: float, h: float, cycles: int = 3):
    """Drive the law with x = A sin(w t) held per substep; return (x, T) over the last cycle."""
    n = int(round(cycles / (frequency * h)))
    t = np.arange(n) * h
    v = amplitude * 2 * np.pi * frequency * np.cos(2 * np.pi * frequency * t)
    x = np.concatenate([[0.0], np.cumsum(v * h)])[:-1]
    state, T = law.initial_state(), np.empty(n)
    for j in range(n):
        T[j], state = law.step(state, float(v[j]), h, 0.0)
    last = t >= (cycles - 1) / frequency
    x = x[last] - 0.5 * (x[last].max() + x[last].min())  # the held-rate drive adds a DC offset of order A w h
    return x, T[last], v[last]


def _branch(x, T, v, rising: bool, grid):
    sel = v > 0 if rising else v < 0
    order = np.argsort(x[sel])
    return np.interp(grid, x[sel][order], T[sel][order])


def test_dahl_traces_a_rate_independent_hysteresis_loop():
    law = Dahl(coulomb_torque=To, stiffness=4.47e4, exponent=1.0)
    A = 2e-4  # rad: twice the presliding angle T_o / sigma
    slow = _dahl_loop(law, amplitude=A, frequency=0.5, h=1e-4)
    fast = _dahl_loop(law, amplitude=A, frequency=20.0, h=1e-5)  # 40x the rate, a different substep
    grid = np.linspace(-0.9 * A, 0.9 * A, 41)
    for rising in (True, False):
        np.testing.assert_allclose(_branch(*fast, rising, grid), _branch(*slow, rising, grid), rtol=0, atol=2e-3 * To)
    # The loop is a loop (the branches differ) with the analytic reversal torque T_c tanh(sigma A / T_c).
    gap = _branch(*slow, True, grid) - _branch(*slow, False, grid)  # T_f follows sgn(v)
    assert gap[len(grid) // 2] > 0.5 * To
    x, T, _ = slow
    reversal = T[np.argmax(x)]
    assert reversal == pytest.approx(To * math.tanh(law.stiffness * A / To), rel=2e-3)


@pytest.mark.parametrize("alpha", [0.5, 2.0])
def test_dahl_exponents_other_than_one_follow_their_closed_form(alpha):
    # From T = 0 with u = 1 - T/T_c: du/dx = -k u^alpha, k = sigma/T_c. alpha = 2: u = 1/(1 + k x);
    # alpha = 1/2: sqrt(u) = 1 - k x / 2, reaching T = T_c at x = 2/k.
    law = Dahl(coulomb_torque=To, stiffness=4.47e4, exponent=alpha)
    k, s, x = law.stiffness / To, law.initial_state(), 0.0
    for _ in range(2000):
        t, s = law.step(s, 0.05, H, 0.0)
        x += 0.05 * H
        u = 1 / (1 + k * x) if alpha == 2.0 else max(1 - k * x / 2, 0.0) ** 2
        assert s[0] == pytest.approx(To * (1 - u), rel=1e-9, abs=1e-12)


@pytest.mark.parametrize(("alpha", "kx", "rel"), [
    (1.0, 2.0, 1e-12),   # the exact exponential mean (Simpson's rule would be 1.4e-3 off here)
    # Simpson's rule on u = 1/(1 + k x): its error bound (k X / 2)^5 / 90 max|d4u/dx4| = 8.3e-8
    # (of k X mean u) is 1.8e-5 of the mean torque, which is only 1 - mean u = 0.047 of T_c.
    (2.0, 0.1, 3e-5),
    (0.5, 1.0, 1e-12),   # u = (1 - k x / 2)^2 is quadratic: Simpson's rule is exact
])
def test_dahls_mean_torque_over_a_substep_is_the_mean_of_its_closed_form(alpha, kx, rel):
    # From T = 0, moving forward by X = kx / k in one substep: the mean of T_c (1 - u(x)) over [0, X].
    law = Dahl(coulomb_torque=To, stiffness=4.47e4, exponent=alpha)
    k = law.stiffness / To
    X, v = kx / k, 0.05
    mean_u = {1.0: -math.expm1(-kx) / kx, 2.0: math.log1p(kx) / kx, 0.5: 1.0 - kx / 2.0 + kx * kx / 12.0}[alpha]
    t, s = law.step(law.initial_state(), v, X / v, 0.0)
    assert t == pytest.approx(To * (1.0 - mean_u), rel=rel)
    t_back, _ = law.step(law.initial_state(), -v, X / v, 0.0)  # the same backward, with the sign of v
    assert t_back == -t


@pytest.mark.parametrize("alpha", [0.25, 0.75, 3.0])
def test_dahl_end_state_follows_the_general_closed_form(alpha):
    # u^(1 - alpha) = 1 - (1 - alpha) k x from u = 1 (T = 0), until u reaches 0 (alpha < 1).
    law = Dahl(coulomb_torque=To, stiffness=4.47e4, exponent=alpha)
    k = law.stiffness / To
    for kx in (0.1, 1.0, 2.5):
        w = 1.0 - (1.0 - alpha) * kx
        u = w ** (1.0 / (1.0 - alpha)) if w > 0.0 else 0.0
        _, s = law.step(law.initial_state(), 0.05, kx / k / 0.05, 0.0)
        assert s[0] == pytest.approx(To * (1.0 - u), rel=1e-12, abs=1e-12), kx


def test_dahl_at_its_limit_moving_on_stays_there():
    # T = T_c and moving forward: u = 0, and du/dx = -k u^alpha keeps it 0 (for alpha > 1 the
    # general closed form would raise 0 to a negative power). A torque a rounding past T_c
    # (u = -1e-16) is held at the limit too, not raised to a fractional power.
    for alpha in (0.5, 2.0):
        law = Dahl(coulomb_torque=To, stiffness=4.47e4, exponent=alpha)
        for start in (To, math.nextafter(To, math.inf)):
            t, s = law.step(np.array([start]), 0.05, H, 0.0)
            assert t == To and s[0] == To, (alpha, start)


@pytest.mark.parametrize("alpha", [1.0, 2.0])
@pytest.mark.parametrize("rate", [1.0, -1.0])
def test_dahl_moves_at_a_rate_of_exactly_one(alpha, rate):
    # Only a zero rate holds the torque; one rad/s over a substep moves it towards sgn(v) T_c.
    law = Dahl(coulomb_torque=To, stiffness=4.47e4, exponent=alpha)
    t, s = law.step(np.array([0.5 * To]), rate, 1e-5, 0.0)
    assert (s[0] - 0.5 * To) * rate > 1e-3 and (t - 0.5 * To) * rate > 0.0


def test_lugre_at_zero_rate_holds_its_bristles_and_their_torque():
    law = lugre()
    z = 3e-5
    t, s = law.step(np.array([z]), 0.0, H, 0.0)
    assert t == law.stiffness * z and s[0] == z
    # At a rate so small that sigma0 |v| h / g underflows to 0, the same, and no 0 / 0.
    t, s = law.step(np.array([z]), 5e-324, H, 0.0)
    assert t == pytest.approx(law.stiffness * z, rel=1e-12) and s[0] == z


@pytest.mark.parametrize(("z0", "v", "h"), [(0.0, 0.02, 1e-4), (5e-5, -0.3, 2e-5), (-1e-4, 0.004, 1e-3)])
def test_lugre_substep_matches_its_ode_integrated_numerically(z0, v, h):
    # dz/dt = v - sigma0 |v| z / g(v), T = sigma0 z + sigma1 dz/dt + sigma2 v, at a constant v over
    # the substep: the end state and the mean torque, by an ODE solver at a tight tolerance.
    from scipy.integrate import solve_ivp

    law = lugre()
    g = law.coulomb_torque + (law.breakaway_torque - law.coulomb_torque) * math.exp(-abs(v / law.stribeck_rate) ** 2)

    def rhs(_t, y):  # y = [z, integral of z]
        return [v - law.stiffness * abs(v) * y[0] / g, y[0]]

    sol = solve_ivp(rhs, (0.0, h), [z0, 0.0], method="DOP853", rtol=1e-12, atol=1e-18)
    z1, z_int = sol.y[0, -1], sol.y[1, -1]
    mean = law.stiffness * z_int / h + law.damping * (z1 - z0) / h + law.viscous_coefficient * v
    t, s = law.step(np.array([z0]), v, h, 0.0)
    assert s[0] == pytest.approx(z1, rel=1e-8, abs=1e-16)
    assert t == pytest.approx(mean, rel=1e-8)


def rigid_body_run(law: Karnopp, drive: np.ndarray, *, h: float = H, inertia: float = 7.34, v0: float = 0.0):
    """Relative rate of a rigid body J dv/dt = drive - T_f on a still base, one exact step per substep."""
    c, Phi, Gamma = np.array([1.0]), np.array([[1.0]]), np.array([h / inertia])
    x, rates, torques = np.array([v0]), np.empty(len(drive)), np.empty(len(drive))
    for j, d in enumerate(drive):
        ts = stick_torque(c=c, Phi=Phi, Gamma=Gamma, x=x, drive_torque=float(d), next_base_rate=0.0)
        torques[j], _ = law.step(law.initial_state(), float(x[0]), h, ts)
        x = Phi @ x + Gamma * (d - torques[j])
        rates[j] = x[0]
    return rates, torques


def test_karnopp_sticks_below_breakaway_and_slips_above():
    law = Karnopp(coulomb_torque=To, breakaway_torque=1.5 * To, viscous_coefficient=5.0, zero_rate_band=1e-3)
    below = np.full(20000, 0.95 * law.breakaway_torque)
    rates, torques = rigid_body_run(law, below)
    assert np.all(rates == 0.0)  # truly stuck, not creeping
    np.testing.assert_array_equal(torques, below)
    above = np.full(2000, 1.05 * law.breakaway_torque)
    rates, _ = rigid_body_run(law, above)
    assert rates[0] == pytest.approx(0.05 * law.breakaway_torque * H / 7.34, rel=1e-12)
    assert rates[-1] > law.zero_rate_band  # broke away and slides


def test_karnopp_captures_a_slowing_body_and_holds_it():
    law = Karnopp(coulomb_torque=To, breakaway_torque=1.5 * To, viscous_coefficient=0.0, zero_rate_band=1e-3)
    rates, torques = rigid_body_run(law, np.zeros(40000), v0=0.01)  # coasting against Coulomb friction
    stuck = np.nonzero(rates == 0.0)[0]
    assert stuck.size and np.all(rates[stuck[0]:] == 0.0)
    # Decelerated by T_c down to the band, then by T_s across it: t_stop = J (v0 - dv)/T_c + J dv/T_s.
    t_stop = 7.34 * (0.01 - 1e-3) / To + 7.34 * 1e-3 / law.breakaway_torque
    assert stuck[0] * H == pytest.approx(t_stop, abs=2 * H)
    assert np.all(torques[stuck[0] + 1:] == 0.0)


def test_relative_rate_rows_and_the_bearing_rate_gain(model):
    w = 2 * np.pi * 166.0
    np.testing.assert_array_equal(model.states.relative_rate("los"), [1, 0, 0, 0, 0])
    np.testing.assert_allclose(model.states.relative_rate("bearing"), [1, 0, w**-2, 0, 0], rtol=1e-15)
    with pytest.raises(Exception, match="c.Gamma = -1 <= 0"):
        stick_torque(c=np.array([1.0]), Phi=np.eye(1), Gamma=np.array([-1.0]), x=np.zeros(1),
                     drive_torque=0.0, next_base_rate=0.0)


def test_bearing_rate_responds_to_torque_as_one_over_j(model):
    from gimbalstab.model.lti import zoh

    h = 0.0025 / 64
    Gamma = zoh(model.truth, h).B[:, 0]
    c_b = model.states.relative_rate("bearing")
    c_l = model.states.relative_rate("los")
    assert c_b @ Gamma == pytest.approx(h / 7.34, rel=1e-3)
    assert c_l @ Gamma < 0  # 1/J + alpha < 0: why Karnopp needs the bearing rate


@pytest.mark.parametrize("rate, sticks", [(0.999999, True), (1.0, False), (1.000001, False)])
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_karnopps_stick_band_ends_at_its_edge(rate: float, sticks: bool, sign: float) -> None:
    # |v| < dv sticks (strictly); at and past the edge the law slips at T_c sgn(v) + b v.
    from gimbalstab.model.friction.karnopp import Karnopp

    law = Karnopp(coulomb_torque=4.0, breakaway_torque=6.0, viscous_coefficient=10.0, zero_rate_band=1e-3)
    v = sign * rate * 1e-3
    torque = law.step(law.initial_state(), v, 1e-4, 5.0)[0]
    assert law.sticks(v, 5.0) is sticks
    assert torque == (5.0 if sticks else sign * 4.0 + 10.0 * v)


@pytest.mark.parametrize("demand, held", [(6.0 * (1 - 1e-9), True), (6.0, True), (6.0 * (1 + 1e-9), False)])
def test_karnopp_breaks_away_just_past_its_breakaway_torque(demand: float, held: bool) -> None:
    from gimbalstab.model.friction.karnopp import Karnopp

    law = Karnopp(coulomb_torque=4.0, breakaway_torque=6.0, viscous_coefficient=0.0, zero_rate_band=1e-3)
    for sign in (1.0, -1.0):
        assert law.sticks(0.0, sign * demand) is held
        assert law.step(law.initial_state(), 0.0, 1e-4, sign * demand)[0] == sign * min(demand, 6.0)
