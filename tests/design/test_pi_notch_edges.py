"""PI + notch at its edges: each field's check from both sides with its key and message, the
anti-windup gain's clip, the fixed-gain form's entries, and the design-period check's threshold.

The threshold test uses a period whose 1e-12 fraction is a power of two, so a difference of exactly
that fraction is representable and the comparison at the boundary is exact, not rounded.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from gimbalstab.design.pi_notch import Notch, PINotchSpec, check_design_period, notch_coefficients, pi_notch_fixed_gain
from gimbalstab.errors import ConfigError

T = 0.0025
NYQUIST = 0.5 / T  # 200 Hz


def spec(**kw) -> PINotchSpec:
    base = dict(kp=3.0, integral_corner_hz=8.0, notches=(Notch(frequency_hz=166.0, radius=0.9),), period=T, saturation=10.0)
    base.update(kw)
    return PINotchSpec(**base)


# --- Notch --------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["frequency_hz", "radius"])
@pytest.mark.parametrize("bad", [True, "0.5", math.nan, math.inf, None])
def test_a_notch_field_that_is_not_a_finite_number_is_refused_by_name(name, bad):
    kw = {"frequency_hz": 100.0, "radius": 0.5, name: bad}
    with pytest.raises(ConfigError) as e:
        Notch(**kw)
    assert e.value.key == name
    assert str(e.value) == f"{name}: must be a finite number, found {bad!r}"


def test_a_notch_frequency_must_be_positive_and_any_positive_one_is_taken():
    for f in (0.0, -1e-300, -50.0):
        with pytest.raises(ConfigError) as e:
            Notch(frequency_hz=f, radius=0.5)
        assert str(e.value) == f"frequency_hz: must be > 0 Hz, found {f!r}"
    assert Notch(frequency_hz=5e-324, radius=0.5).frequency_hz == 5e-324
    # An int is a number: the check is on the value, not the type's name.
    assert Notch(frequency_hz=100, radius=0.5).frequency_hz == 100


def test_a_notch_radius_just_inside_the_open_unit_interval_is_taken():
    for r in (5e-324, np.nextafter(1.0, 0.0)):
        assert Notch(frequency_hz=100.0, radius=float(r)).radius == r
    with pytest.raises(ConfigError) as e:
        Notch(frequency_hz=100.0, radius=1.0)
    assert str(e.value) == "radius: pole radius must lie in (0, 1), found 1.0"


# --- PINotchSpec --------------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["kp", "integral_corner_hz", "period", "saturation"])
@pytest.mark.parametrize("bad", [True, "1", math.nan, -math.inf, None])
def test_a_spec_field_that_is_not_a_finite_number_is_refused_by_name(name, bad):
    with pytest.raises(ConfigError) as e:
        spec(**{name: bad})
    assert e.value.key == name
    assert str(e.value) == f"{name}: must be a finite number, found {bad!r}"


@pytest.mark.parametrize(
    ("name", "refused", "message", "taken"),
    [
        ("kp", 0.0, "must be > 0", 5e-324),
        ("integral_corner_hz", -5e-324, "must be >= 0 Hz", 0.0),
        ("period", 0.0, "must be > 0 s", 1e-6),
        ("saturation", 0.0, "must be > 0 V", 5e-324),
    ],
)
def test_a_spec_field_at_its_bound_from_both_sides(name, refused, message, taken):
    with pytest.raises(ConfigError) as e:
        spec(**{name: refused, "notches": ()})
    assert str(e.value) == f"{name}: {message}, found {refused!r}"
    assert getattr(spec(**{name: taken, "notches": ()}), name) == taken


@pytest.mark.parametrize("bad", [0.0, -0.01, math.nan, math.inf])
def test_a_tracking_time_that_is_not_positive_and_finite_is_refused(bad):
    with pytest.raises(ConfigError) as e:
        spec(tracking_time=bad)
    assert str(e.value) == f"tracking_time: must be > 0 s, found {bad!r}"


def test_notches_given_as_a_list_are_kept_as_a_tuple():
    n = (Notch(frequency_hz=166.0, radius=0.9), Notch(frequency_hz=90.0, radius=0.6))
    s = spec(notches=list(n))
    assert type(s.notches) is tuple and s.notches == n


def test_an_entry_of_notches_that_is_not_a_notch_is_refused_by_its_index():
    with pytest.raises(ConfigError) as e:
        spec(notches=(Notch(frequency_hz=166.0, radius=0.9), 100.0))
    assert str(e.value) == "notches[1]: must be a Notch, found float"


def test_a_notch_at_nyquist_is_refused_by_its_index_and_one_just_below_is_taken():
    ok = Notch(frequency_hz=166.0, radius=0.9)
    with pytest.raises(ConfigError) as e:
        spec(notches=(ok, Notch(frequency_hz=NYQUIST, radius=0.9)))
    assert str(e.value) == ("notches[1].frequency_hz: notch frequency 200 Hz is at or above the Nyquist frequency "
                            "200 Hz (period 0.0025 s)")
    below = float(np.nextafter(NYQUIST, 0.0))
    assert spec(notches=(ok, Notch(frequency_hz=below, radius=0.9))).notches[1].frequency_hz == below


# --- the anti-windup gain -----------------------------------------------------------------------


def test_antiwindup_gain_is_clipped_at_one_and_zero_without_an_integrator():
    # T / T_t with T_t below one period would feed back more than the whole excess: clipped to 1.
    assert spec(tracking_time=T / 2).antiwindup_gain == 1.0
    assert spec(tracking_time=T).antiwindup_gain == 1.0
    assert spec(tracking_time=4 * T).antiwindup_gain == 0.25  # exact: a power-of-two ratio
    # The default T_t = 1 / w_i: w_i T = 2 pi 100 Hz 2.5 ms = 1.57 > 1, clipped; 2 pi 40 Hz T = 0.628 kept.
    assert spec(integral_corner_hz=100.0).antiwindup_gain == 1.0
    assert spec(integral_corner_hz=40.0).antiwindup_gain == pytest.approx(2 * math.pi * 40.0 * T, rel=1e-15, abs=0.0)
    # w_i = 0: a P controller with no integrator to wind up.
    p = spec(integral_corner_hz=0.0)
    assert p.antiwindup_gain == 0.0 and p.integral_gain == 0.0


# --- the fixed-gain form ------------------------------------------------------------------------


def test_fixed_gain_form_entries_without_notches_are_the_pi_itself():
    s = spec(notches=(), integral_corner_hz=8.0, tracking_time=0.05, saturation=7.5)
    f = pi_notch_fixed_gain(s)
    Ki_T = s.kp * 2 * math.pi * 8.0 * T  # I' = I + Kp w_i T e
    np.testing.assert_array_equal(f.A_c, [[1.0]])
    np.testing.assert_allclose(f.B_c, [[Ki_T, 0.0]], rtol=1e-15, atol=0.0)
    np.testing.assert_array_equal(f.C_c, [1.0])
    np.testing.assert_array_equal(f.D_c, [s.kp, 0.0])
    np.testing.assert_array_equal(f.E_c, [T / 0.05])
    assert f.saturation == 7.5 and f.period == T
    np.testing.assert_array_equal(s.controller().B_c, f.B_c)


def test_fixed_gain_form_feeds_the_excess_back_into_the_integrator_only():
    s = spec(notches=(Notch(frequency_hz=166.0, radius=0.9), Notch(frequency_hz=90.0, radius=0.6)), tracking_time=0.05)
    f = pi_notch_fixed_gain(s)
    assert f.order == 5
    np.testing.assert_array_equal(f.E_c, [T / 0.05, 0.0, 0.0, 0.0, 0.0])
    assert f.saturation == 10.0 and f.period == T


def test_notch_state_space_gain_at_dc_and_at_its_frequency():
    # N(1) = 1 and N(e^{j th}) = 0. With w_i = 0 the PI is Kp: its integrator state is never
    # driven (B_c[0] = 0), so the notch states alone give the transfer function Kp N_1 N_2, whose
    # DC gain is Kp and which is zero at each notch frequency.
    notches = (Notch(frequency_hz=166.0, radius=0.9), Notch(frequency_hz=90.0, radius=0.6))
    f = pi_notch_fixed_gain(spec(notches=notches, integral_corner_hz=0.0, kp=2.0))
    assert f.B_c[0, 0] == 0.0
    A, B, C = f.A_c[1:, 1:], f.B_c[1:, 0], f.C_c[1:]
    for freq, want in ((0.0, 2.0), (166.0, 0.0), (90.0, 0.0)):
        z = np.exp(2j * np.pi * freq * T)
        g = C @ np.linalg.solve(z * np.eye(len(B)) - A, B) + f.D_c[0]
        # The sums and products of O(1) coefficients: a few eps, times the notch poles' 1 / (1 - r)^2 <= 100.
        assert abs(g - want) <= 1e-12, (freq, g)


def test_notch_coefficients_closed_form():
    # th = 2 pi f T = pi / 2 at f = 100 Hz: cos th = 0, so b = g [1, 0, 1], a = [1, 0, r^2], g = (1 + r^2) / 2.
    b, a = notch_coefficients(Notch(frequency_hz=100.0, radius=0.5), period=T)
    c = math.cos(math.pi / 2)  # 6e-17, not 0: the coefficients carry it
    np.testing.assert_allclose(a, [1.0, -2 * 0.5 * c, 0.25], rtol=1e-15, atol=1e-16)
    g = (1.0 - c + 0.25) / (2.0 - 2.0 * c)
    np.testing.assert_allclose(b, [g, -2 * c * g, g], rtol=1e-15, atol=1e-16)
    assert g == pytest.approx(0.625, rel=1e-15, abs=0.0)


# --- the design period --------------------------------------------------------------------------

# 1e-12 of this period is 2^-50 exactly, and so is the difference of the periods below.
P = 1e12 * 2.0**-50  # 0.888 ms
STEP = 2.0**-50
assert 1e-12 * P == STEP


def test_a_design_period_within_1e_12_of_the_sampling_period_is_taken_at_the_threshold_itself():
    for off in (STEP, -STEP, 0.0):
        check_design_period(spec(period=P + off, notches=()), P)


@pytest.mark.parametrize("off", [2 * STEP, -2 * STEP])
def test_a_design_period_just_beyond_1e_12_is_refused_naming_the_key_and_the_way_out(off):
    s = spec(period=P + off, notches=())
    with pytest.raises(ConfigError) as e:
        check_design_period(s, P)
    assert e.value.key == "pi_notch.period"
    assert str(e.value) == (f"pi_notch.period: the PI design's period {P + off} s differs from sampling.period = {P} s; "
                            "tune one for this gimbal with 'gimbalstab tune --config ...' and pass its file with --design")


def test_a_design_period_check_names_the_key_it_is_given():
    with pytest.raises(ConfigError) as e:
        check_design_period(spec(period=0.001, notches=()), T, key="pi_notch_design")
    assert e.value.key == "pi_notch_design"
    assert "period 0.001 s differs from sampling.period = 0.0025 s" in e.value.message
