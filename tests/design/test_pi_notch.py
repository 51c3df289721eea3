"""PI + notch: notch geometry, the fixed-gain form against a direct difference equation, anti-windup."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from gimbalstab.controllers import FixedGainController
from gimbalstab.design.pi_notch import Notch, PINotchSpec, notch_coefficients, pi_notch_fixed_gain
from gimbalstab.errors import ConfigError

T = 0.0025


def spec(**kw) -> PINotchSpec:
    base = dict(kp=3.0, integral_corner_hz=8.0, notches=(Notch(frequency_hz=166.0, radius=0.9),), period=T, saturation=10.0)
    base.update(kw)
    return PINotchSpec(**base)


def controller_response(form, f_hz: np.ndarray) -> np.ndarray:
    z = np.exp(2j * np.pi * f_hz * form.period)
    n = form.order
    out = []
    for zi in z:
        out.append(form.C_c @ np.linalg.solve(zi * np.eye(n) - form.A_c, form.B_c[:, 0]) + form.D_c[0])
    return np.array(out)


@pytest.mark.parametrize("f_hz, r", [(166.0, 0.9), (60.0, 0.5), (190.0, 0.99)])
def test_notch_zeros_on_unit_circle_at_its_frequency_poles_at_radius_unity_dc(f_hz, r):
    b, a = notch_coefficients(Notch(frequency_hz=f_hz, radius=r), period=T)
    zeros, poles = np.roots(b), np.roots(a)
    np.testing.assert_allclose(np.abs(zeros), 1.0, rtol=0, atol=1e-12)
    np.testing.assert_allclose(np.sort(np.abs(np.angle(zeros))), 2 * np.pi * f_hz * T, rtol=1e-12)
    np.testing.assert_allclose(np.abs(poles), r, rtol=1e-12)
    np.testing.assert_allclose(np.sort(np.abs(np.angle(poles))), 2 * np.pi * f_hz * T, rtol=1e-12)
    np.testing.assert_allclose(b.sum() / a.sum(), 1.0, rtol=1e-14)


def test_form_is_pi_times_notches_in_frequency():
    s = spec(notches=(Notch(frequency_hz=166.0, radius=0.9), Notch(frequency_hz=120.0, radius=0.7)))
    f = np.array([0.5, 10.0, 50.0, 119.0, 150.0, 170.0, 199.0])
    z = np.exp(2j * np.pi * f * T)
    pi = s.kp + s.integral_gain * T / (z - 1.0)  # v = Kp e + I, I' = I + Ki T e
    notch = np.ones_like(z)
    for n in s.notches:
        b, a = notch_coefficients(n, period=T)
        notch *= np.polyval(b, z) / np.polyval(a, z)
    np.testing.assert_allclose(controller_response(pi_notch_fixed_gain(s), f), pi * notch, rtol=1e-10)
    at_notch = controller_response(pi_notch_fixed_gain(s), np.array([166.0, 120.0]))
    np.testing.assert_allclose(np.abs(at_notch), 0.0, atol=1e-9)


def direct_pi_notch(s: PINotchSpec, e: np.ndarray) -> np.ndarray:
    """The same controller written as difference equations (transposed direct form II biquads)."""
    I = 0.0
    states = [np.zeros(2) for _ in s.notches]
    coeffs = [notch_coefficients(n, period=s.period) for n in s.notches]
    aw = s.antiwindup_gain
    out = np.empty_like(e)
    for k, ek in enumerate(e):
        x = s.kp * ek + I
        for (b, a), w in zip(coeffs, states):
            y = b[0] * x + w[0]
            w[0] = b[1] * x - a[1] * y + w[1]
            w[1] = b[2] * x - a[2] * y
            x = y
        u = min(max(x, -s.saturation), s.saturation)
        I += s.integral_gain * s.period * ek + aw * (u - x)
        out[k] = u
    return out


@pytest.mark.parametrize("notches", [(), (Notch(frequency_hz=166.0, radius=0.9),),
                                     (Notch(frequency_hz=166.0, radius=0.95), Notch(frequency_hz=90.0, radius=0.6))])
def test_fixed_gain_form_equals_difference_equations_through_saturation(notches):
    s = spec(notches=notches)
    rng = np.random.default_rng(7)
    e = np.concatenate([2.0 * rng.standard_normal(300), 6.0 + rng.standard_normal(300), -5.0 + rng.standard_normal(300)])
    ctrl = FixedGainController(pi_notch_fixed_gain(s))
    u = np.array([ctrl.step(float(ek), 0.0) for ek in e])
    assert np.mean(np.abs(u) >= s.saturation) > 0.2  # the test does exercise the saturation
    np.testing.assert_allclose(u, direct_pi_notch(s, e), rtol=1e-10, atol=1e-10)


def test_command_does_not_enter_because_z_is_already_the_error():
    f = pi_notch_fixed_gain(spec())
    np.testing.assert_array_equal(f.B_c[:, 1], 0.0)
    assert f.D_c[1] == 0.0


def test_antiwindup_holds_integrator_at_back_calculation_fixed_point():
    s = spec(notches=())
    form = pi_notch_fixed_gain(s)
    ctrl = FixedGainController(form)
    e = 2.0  # constant error: Kp e = 6 V, the integrator pushes u past 10 V
    for _ in range(4000):
        u = ctrl.step(e, 0.0)
    assert u == s.saturation
    # I* from I = I + Ki T e + aw (u_max - Kp e - I)
    fixed = s.saturation - s.kp * e + s.integral_gain * T * e / s.antiwindup_gain
    np.testing.assert_allclose(ctrl.x_c[0], fixed, rtol=1e-9)


def test_antiwindup_leaves_saturation_sooner_than_without():
    s = spec()
    form = pi_notch_fixed_gain(s)
    windup = dataclasses.replace(form, E_c=np.zeros(form.order))
    e = np.concatenate([np.full(800, 3.0), np.full(800, -0.5)])

    def recovery(f) -> int:
        c = FixedGainController(f)
        u = np.array([c.step(float(x), 0.0) for x in e])
        below = np.nonzero(u[800:] < s.saturation)[0]
        return int(below[0]) if len(below) else len(e) - 800

    with_aw, without = recovery(form), recovery(windup)
    assert with_aw <= 5
    assert without > 200


def test_antiwindup_gain_defaults_to_t_over_ti():
    s = spec(integral_corner_hz=8.0)
    np.testing.assert_allclose(s.antiwindup_gain, T * 2 * math.pi * 8.0, rtol=1e-14)
    np.testing.assert_allclose(spec(tracking_time=0.05).antiwindup_gain, T / 0.05, rtol=1e-14)


@pytest.mark.parametrize(
    "kw, match",
    [
        (dict(notches=(Notch(frequency_hz=250.0, radius=0.9),)), r"notches\[0\]\.frequency_hz: .*Nyquist frequency 200 Hz"),
        (dict(notches=(Notch(frequency_hz=200.0, radius=0.9),)), r"at or above the Nyquist"),
        (dict(kp=0.0), r"kp: must be > 0"),
        (dict(integral_corner_hz=-1.0), r"integral_corner_hz"),
        (dict(tracking_time=0.0), r"tracking_time"),
        (dict(period=float("nan")), r"period: must be a finite number"),
    ],
)
def test_bad_spec_is_a_config_error(kw, match):
    with pytest.raises(ConfigError, match=match):
        spec(**kw)


@pytest.mark.parametrize("r", [0.0, 1.0, 1.2, -0.5])
def test_radius_outside_open_unit_interval_is_a_config_error(r):
    with pytest.raises(ConfigError, match=r"radius: pole radius must lie in \(0, 1\)"):
        Notch(frequency_hz=166.0, radius=r)
