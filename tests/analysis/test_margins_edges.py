"""Loop margins at their edges: the JSON summary, the demand's range, the scan ranges and steps, the grid's ends.

Every loop here has a closed form (an integrator, a delayed integrator, a first-order pole) or an
independent oracle (the characteristic polynomial's roots), so each figure is checked against
what it must be, not against what the code printed.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from gimbalstab.analysis.margins import (
    Loop,
    MarginDemand,
    delayed_plant_model,
    exact_delay_margin,
    frequency_grid,
    loop_margins,
    stable_gain_interval,
)
from gimbalstab.analysis.margins import _refine
from gimbalstab.errors import ConfigError
from gimbalstab.model.lti import ContinuousSS, DiscreteSS

T = 0.0025
NYQUIST = 0.5 / T  # Hz
EPS = np.finfo(float).eps


def static(k: float) -> DiscreteSS:
    return DiscreteSS(A=np.zeros((0, 0)), B=np.zeros((0, 1)), C=np.zeros((1, 0)), D=[[k]], dt=T)


def integrator(kb: float) -> Loop:
    """P = -1/(z - 1), K = kb: L = kb / (z - 1), pole 1 - g kb; the gain interval ends at g = 2 / kb."""
    return Loop(plant=DiscreteSS(A=[[1.0]], B=[[1.0]], C=[[-1.0]], D=[[0.0]], dt=T), controller=static(kb))


def delayed_integrator(kb: float) -> Loop:
    """P = -1/(z (z - 1)), K = kb: L = kb / (z (z - 1)), closed loop z^2 - z + g kb.

    On the unit circle L = kb e^{-j 3w/2} / (2 j sin(w/2)): angle -90 - 3w/2 deg, real negative only at
    w = pi/3 (f = 1 / (6 T)), where |L| = kb; real positive (+kb/2) at Nyquist. The poles leave the unit
    circle as a complex pair of modulus sqrt(g kb): the gain interval ends at g = 1 / kb.
    """
    P = DiscreteSS(A=[[1.0, 1.0], [0.0, 0.0]], B=[[0.0], [1.0]], C=[[-1.0, 0.0]], D=[[0.0]], dt=T)
    return Loop(plant=P, controller=static(kb))


def first_order(a: float, k: float) -> Loop:
    """P = -1/(z - a), K = k: the closed loop's one pole is a - g k."""
    return Loop(plant=DiscreteSS(A=[[a]], B=[[1.0]], C=[[-1.0]], D=[[0.0]], dt=T), controller=static(k))


# --- the JSON summary ----------------------------------------------------------------------------

# What the reports read (report/tables.py::margins_rows, report/compare.py, report/interactive.py,
# report/design_html.py): every key, spelled exactly so.
SUMMARY_KEYS = {
    "stable", "gain_margin_upper_db", "gain_margin_lower_db", "phase_margin_deg", "delay_margin_s",
    "delay_margin_freq_s", "crossovers_hz", "phase_margins_deg", "phase_crossovers_hz",
    "phase_crossover_gain_margins_db", "min_return_difference", "min_return_difference_hz",
    "closed_loop_poles", "controller_poles", "max_controller_pole_radius",
}


def encoded(x: float) -> float | str | None:
    """How the summary must write a margin: NaN as None, infinities as "inf" / "-inf", numbers as they are."""
    if math.isnan(x):
        return None
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return x


SUMMARY_LOOPS = {
    # finite upper margin 12.04 dB, no lower end (-inf), one crossover
    "integrator": integrator(0.5),
    # unstable: no gain interval (NaN -> None)
    "unstable": integrator(2.5),
    # |L| <= 2e-7: stable for every gain within +-120 dB (+-inf), no gain crossover (PM and delay margin inf)
    "tiny gain": first_order(0.5, 1e-7),
    # a controller with a state, pole 0.5
    "dynamic controller": Loop(
        plant=DiscreteSS(A=[[1.0]], B=[[1.0]], C=[[-1.0]], D=[[0.0]], dt=T),
        controller=DiscreteSS(A=[[0.5]], B=[[1.0]], C=[[0.1]], D=[[0.2]], dt=T),
    ),
}


@pytest.mark.parametrize("name", list(SUMMARY_LOOPS))
def test_the_summary_writes_every_margin_under_its_key_and_as_json(name):
    m = loop_margins(SUMMARY_LOOPS[name], points=2000)
    d = m.to_dict()
    assert set(d) == SUMMARY_KEYS
    assert d["stable"] is m.stable
    for key in ("gain_margin_upper_db", "gain_margin_lower_db", "phase_margin_deg", "delay_margin_s",
                "delay_margin_freq_s"):
        assert d[key] == encoded(getattr(m, key)), key
    assert d["crossovers_hz"] == [c.frequency_hz for c in m.gain_crossovers]
    assert d["phase_margins_deg"] == [c.value for c in m.gain_crossovers]
    assert d["phase_crossovers_hz"] == [c.frequency_hz for c in m.phase_crossovers]
    assert d["phase_crossover_gain_margins_db"] == [c.value for c in m.phase_crossovers]
    assert d["min_return_difference"] == m.min_return_difference
    assert d["min_return_difference_hz"] == m.min_return_difference_hz
    assert d["closed_loop_poles"] == [[p.real, p.imag] for p in m.closed_loop_poles]
    assert d["controller_poles"] == [[p.real, p.imag] for p in m.controller_poles]
    assert d["max_controller_pole_radius"] == max((abs(p) for p in m.controller_poles), default=0.0)
    json.dumps(d, allow_nan=False)  # strict JSON: no NaN, no Infinity


def test_the_summary_spells_infinities_and_missing_margins():
    tiny = loop_margins(SUMMARY_LOOPS["tiny gain"], points=2000).to_dict()
    assert tiny["gain_margin_upper_db"] == "inf" and tiny["gain_margin_lower_db"] == "-inf"
    assert tiny["phase_margin_deg"] == "inf" and tiny["delay_margin_freq_s"] == "inf"
    unstable = loop_margins(SUMMARY_LOOPS["unstable"], points=2000).to_dict()
    assert unstable["gain_margin_upper_db"] is None and unstable["gain_margin_lower_db"] is None
    finite = loop_margins(SUMMARY_LOOPS["integrator"], points=2000).to_dict()
    assert finite["gain_margin_upper_db"] == pytest.approx(20 * math.log10(2 / 0.5), abs=1e-9)


def test_a_static_controller_has_no_poles():
    m = loop_margins(integrator(0.5), points=2000)
    assert m.controller_poles.shape == (0,)
    assert m.to_dict()["max_controller_pole_radius"] == 0.0
    d = loop_margins(SUMMARY_LOOPS["dynamic controller"], points=2000)
    np.testing.assert_allclose(d.controller_poles, [0.5], atol=0)
    assert d.to_dict()["max_controller_pole_radius"] == 0.5


# --- the demand ----------------------------------------------------------------------------------


@pytest.mark.parametrize("gm", [0.0, 1e-9, 0.5, 6.0, 1e6])
@pytest.mark.parametrize("pm", [0.0, 1e-9, 0.5, 40.0, 179.999])
def test_a_demand_accepts_every_margin_in_its_range(gm, pm):
    d = MarginDemand(gain_margin_db=gm, phase_margin_deg=pm)
    assert (d.gain_margin_db, d.phase_margin_deg) == (gm, pm)


@pytest.mark.parametrize("gm", [-1e-9, -6.0, math.inf, -math.inf, math.nan])
def test_a_demand_refuses_a_gain_margin_out_of_range_naming_its_key(gm):
    with pytest.raises(ConfigError, match=r"^min_gain_margin_db: must be a finite number >= 0 dB, found ") as e:
        MarginDemand(gain_margin_db=gm, phase_margin_deg=40.0)
    assert e.value.key == "min_gain_margin_db"


@pytest.mark.parametrize("pm", [-1e-9, 180.0, 180.5, 360.0, math.inf, math.nan])
def test_a_demand_refuses_a_phase_margin_out_of_range_naming_its_key(pm):
    with pytest.raises(ConfigError, match=r"^min_phase_margin_deg: must lie in \[0, 180\) deg") as e:
        MarginDemand(gain_margin_db=6.0, phase_margin_deg=pm)
    assert e.value.key == "min_phase_margin_deg"


def test_a_loops_margins_meet_a_demand_exactly_up_to_them():
    # Integrator, kb = 0.5: GM 20 log10(4) = 12.04 dB up, none down; PM = 90 - w/2 deg, w = 2 asin(kb/2).
    m = loop_margins(integrator(0.5), points=2000)
    gm, pm = 20 * math.log10(4.0), 90 - math.degrees(math.asin(0.25))
    assert m.gain_margin_upper_db == pytest.approx(gm, abs=1e-9) and m.phase_margin_deg == pytest.approx(pm, rel=1e-9)
    below = 1 - 1e-6  # far outside the 1e-9 to which both margins are found
    assert MarginDemand(gain_margin_db=gm * below, phase_margin_deg=pm * below).met_by_margins(m) is True
    assert MarginDemand(gain_margin_db=gm / below, phase_margin_deg=pm * below).met_by_margins(m) is False
    assert MarginDemand(gain_margin_db=gm * below, phase_margin_deg=pm / below).met_by_margins(m) is False
    # an unstable loop meets no demand
    assert MarginDemand(gain_margin_db=0.0, phase_margin_deg=0.0).met_by_margins(loop_margins(integrator(2.5),
                                                                                            points=2000)) is False


def test_a_demand_on_the_lower_gain_margin_is_met_only_below_it():
    # P = -1/(z - 1.5), K = k: the pole 1.5 - g k lies inside for g k in (0.5, 2.5); with k = 0.5 * 10^(3/20)
    # the loop has GM -3 dB down and 20 log10(5) - 3 = 10.98 dB up.
    m = loop_margins(first_order(1.5, 0.5 * 10 ** (3 / 20)), points=2000)
    assert m.gain_margin_lower_db == pytest.approx(-3.0, abs=1e-9)
    assert MarginDemand(gain_margin_db=3.0 * (1 - 1e-6), phase_margin_deg=0.0).met_by_margins(m) is True
    assert MarginDemand(gain_margin_db=3.0 * (1 + 1e-6), phase_margin_deg=0.0).met_by_margins(m) is False


# --- the frequency grid and its crossings --------------------------------------------------------


def test_the_grid_runs_from_1_mhz_to_just_below_nyquist():
    f = frequency_grid(T, points=500)
    assert f.shape == (500,)
    assert f[0] == pytest.approx(1e-3, rel=1e-12)
    assert f[-1] < NYQUIST  # never past Nyquist, where the response folds back
    assert f[-1] == pytest.approx(NYQUIST * (1 - 1e-9), rel=1e-12)
    assert np.all(np.diff(np.log(f)) == pytest.approx(math.log(f[-1] / f[0]) / 499, rel=1e-9))


@pytest.mark.parametrize("kb", [2e-5, 3e-5, 5e-5, 7e-5, 1e-4])
def test_a_crossover_at_a_few_millihertz_is_found_to_the_root_finders_tolerance(kb):
    # Integrator: |L| = kb / (2 sin(w/2)) = 1 at w = 2 asin(kb/2), f = 1.3 to 6.4 mHz here, just above the
    # grid's 1 mHz. brentq stops within xtol + rtol f = (1e-12 + 1e-12) f of the root (scipy's criterion);
    # log|L| and the closed form carry a few eps more.
    m = loop_margins(integrator(kb), exact_delay=False)
    (gc,) = m.gain_crossovers
    f = 2 * math.asin(kb / 2) / (2 * math.pi * T)
    np.testing.assert_allclose(gc.frequency_hz, f, rtol=2e-12 + 50 * EPS)


@pytest.mark.parametrize("kb", [1e-4, 0.5, 1.0, 2e4])
def test_the_nyquist_crossing_of_an_integrator_is_reported_once_whatever_the_gain(kb):
    # L = kb / (z - 1): angle -90 - w/2 deg, real negative only at Nyquist, where L = -kb/2 exactly. The
    # test of "real" there is relative to |L|, so it holds from 1e-4 to 2e4 alike.
    m = loop_margins(integrator(kb), points=2000, exact_delay=False)
    (pc,) = m.phase_crossovers
    assert pc.frequency_hz == NYQUIST
    np.testing.assert_allclose(pc.value, 20 * math.log10(2 / kb), rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("kb", [0.5, 1.5])
def test_a_delayed_integrator_crosses_the_negative_real_axis_once_and_not_at_nyquist(kb):
    # L = kb / (z (z - 1)): real negative at f = 1 / (6 T) with |L| = kb, real positive (kb / 2) at Nyquist.
    m = loop_margins(delayed_integrator(kb), points=4000, exact_delay=False)
    (pc,) = m.phase_crossovers
    np.testing.assert_allclose(pc.frequency_hz, 1 / (6 * T), rtol=1e-10)
    np.testing.assert_allclose(pc.value, -20 * math.log10(kb), atol=1e-9)
    if kb < 1:  # the eigenvalue interval ends there too (g kb = 1)
        np.testing.assert_allclose(m.gain_margin_upper_db, -20 * math.log10(kb), atol=1e-9)


def test_the_frequency_delay_margin_takes_a_negative_phase_margin_mod_360():
    # Delayed integrator, kb = 1.5: |L| = kb / (2 sin(w/2)) = 1 at w = 2 asin(0.75), angle L = -90 - 3w/2 deg,
    # so PM = 90 - 3w/2 deg (-55.8 deg): a delay must add 360 + PM deg of lag, at w / T rad/s.
    m = loop_margins(delayed_integrator(1.5), points=4000, exact_delay=False)
    w = 2 * math.asin(0.75)
    pm = 90 - math.degrees(1.5 * w)
    (gc,) = m.gain_crossovers
    np.testing.assert_allclose(gc.value, pm, rtol=1e-9)
    assert m.delay_margin_exact is False  # no continuous plant: the estimate is all there is
    np.testing.assert_allclose(m.delay_margin_s, math.radians(360 + pm) / (w / T), rtol=1e-9)
    np.testing.assert_allclose(m.delay_margin_freq_s, m.delay_margin_s, rtol=0)


def resonant_loop() -> Loop:
    """L = c / ((z - 1)(z^2 - 2 r cos(th) z + r^2)), r = 0.95, th = 0.5 rad, c = 0.01: an integrator and a mode.

    Approaching the mode |L| rises, so Re L falls (towards -inf) as the Nyquist plot crosses the
    negative real axis at 29.4 Hz.
    """
    r, th, c = 0.95, 0.5, 0.01
    p = np.polymul([1.0, -1.0], [1.0, -2 * r * math.cos(th), r * r])
    A = np.zeros((3, 3))
    A[0, :], A[1, 0], A[2, 1] = -p[1:], 1.0, 1.0
    return Loop(plant=DiscreteSS(A=A, B=[[1.0], [0.0], [0.0]], C=[[0.0, 0.0, -c]], D=[[0.0]], dt=T),
                controller=static(1.0))


def test_a_crossing_where_the_real_part_falls_ends_the_gain_interval():
    # Nyquist: the eigenvalue interval ends where g L reaches -1, i.e. at the nearest phase crossover's
    # GM; here that crossing has Re L falling through it, unlike the integrators' (tolerance: both are
    # located to 1e-12 relative, in gain and in frequency).
    L = resonant_loop()
    m = loop_margins(L)
    assert m.stable
    f = frequency_grid(T)
    r = L.response(f)
    i = int(np.argmin(np.abs(f - 29.38)))
    assert r.real[i + 1] < r.real[i - 1] < 0  # Re L falls through the crossing
    near = min(c.value for c in m.phase_crossovers if c.value > 0)
    np.testing.assert_allclose(near, m.gain_margin_upper_db, rtol=1e-8)
    assert near < 10.0 < m.phase_crossovers[-1].value  # the crossing near the mode, not the one at Nyquist


def test_min_return_difference_is_over_the_grid_asked_for():
    L = resonant_loop()
    for points, asked in ((300, 300), (4000, 4000), (20000, None)):  # None: the default, 20,000 points
        m = loop_margins(L, exact_delay=False, **({} if asked is None else {"points": asked}))
        f = frequency_grid(T, points=points)
        rd = np.abs(1 + L.response(f))
        assert m.min_return_difference == rd.min()
        assert m.min_return_difference_hz == f[int(np.argmin(rd))]
        assert 0 < np.argmin(rd) < points - 1  # an interior minimum: the grid decides where


def test_a_crossing_the_root_finder_cannot_bracket_stays_at_its_grid_midpoint():
    # A sign change in the vectorised grid that a scalar re-evaluation does not reproduce (a rounding
    # tie): brentq refuses the bracket and the crossing is placed at the middle of its grid cell.
    f = np.array([1.0, 2.0, 4.0, 8.0])
    assert _refine(lambda x: 1.0, f, np.array([0, 2])) == [1.5, 6.0]
    assert _refine(lambda x: x - 3.0, f, np.array([1])) == [pytest.approx(3.0, rel=1e-12)]


# --- the gain scan -------------------------------------------------------------------------------


@pytest.mark.parametrize("upper_db", [0.5, 12.0, 119.5, 120.5])
def test_the_gain_scan_covers_plus_minus_120_db_by_default(upper_db):
    # Integrator: the interval ends at g = 2 / kb; beyond the scan's +-120 dB it is reported inf.
    L = integrator(2 / 10 ** (upper_db / 20))
    expected = upper_db if upper_db < 120 else math.inf
    lower, upper = stable_gain_interval(L)
    assert lower == -math.inf
    assert upper == pytest.approx(expected, abs=1e-9)
    assert loop_margins(L, points=2000, exact_delay=False).gain_margin_upper_db == pytest.approx(expected, abs=1e-9)


@pytest.mark.parametrize("lower_db", [-0.5, -12.0, -119.5, -120.5])
def test_the_gain_scan_finds_a_lower_end_within_its_span(lower_db):
    # P = -1/(z - a), K = 1, a = 1 + 10^(lower/20): the pole a - g leaves through +1 at g = a - 1.
    L = first_order(1 + 10 ** (lower_db / 20), 1.0)
    expected = lower_db if lower_db > -120 else -math.inf
    lower, _ = stable_gain_interval(L)
    assert lower == pytest.approx(expected, abs=1e-9)
    assert loop_margins(L, points=2000, exact_delay=False).gain_margin_lower_db == pytest.approx(expected, abs=1e-9)


def test_a_narrow_gain_span_reports_margins_beyond_it_as_infinite():
    # Integrator kb = 0.5: the interval ends at +12.04 dB; a tuner asking only for 6 dB scans +-7 dB.
    L = integrator(0.5)
    assert loop_margins(L, points=2000, gain_span_db=7.0).gain_margin_upper_db == math.inf
    assert loop_margins(L, points=2000, gain_span_db=13.0).gain_margin_upper_db == pytest.approx(
        20 * math.log10(4.0), abs=1e-9)


# --- the delay scan ------------------------------------------------------------------------------


def integrator_plant(b: float) -> ContinuousSS:
    """x' = b u, z = -x."""
    return ContinuousSS(A=[[0.0]], B=[[b]], C=[[-1.0]], D=[[0.0]])


def integrator_loop_with_delay(a: float, delay: float) -> Loop:
    """x' = b u, K = 1, a = b T, with ``delay`` s already in the loop."""
    cp = integrator_plant(a / T)
    return Loop(plant=delayed_plant_model(cp, period=T, delay=delay), controller=static(1.0), continuous_plant=cp,
                delay=delay)


def oracle_stable(a: float, tau: float) -> bool:
    """The sampled integrator with total input delay tau = (m + delta) T, from its characteristic polynomial:
    x_{k+1} = x_k - a ((1 - delta) x_{k-m} + delta x_{k-m-1}), i.e. z^{m+2} - z^{m+1} + a (1 - delta) z + a delta.
    """
    m = int(math.floor(tau / T + 1e-12))
    delta = max(0.0, tau / T - m)
    p = np.zeros(m + 3)
    p[0], p[1] = 1.0, -1.0
    p[-2], p[-1] = a * (1 - delta), a * delta
    return bool(np.max(np.abs(np.roots(p))) < 1.0)


def oracle_delay_margin(a: float) -> float:
    """The first unstable total delay, s, by a scan in T/100 steps and bisection to 1e-13 T."""
    lo, hi = 0.0, T / 100
    while oracle_stable(a, hi):
        lo, hi = hi, hi + T / 100
    while hi - lo > 1e-13 * T:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if oracle_stable(a, mid) else (lo, mid)
    return 0.5 * (lo + hi)


A_SLOW = 0.06  # margin about pi / (2 a) - 1/2 = 25.7 samples


@pytest.fixture(scope="module")
def slow_margin() -> float:
    return oracle_delay_margin(A_SLOW)


@pytest.mark.parametrize("extra_samples", [0.01, 19.95, 20.03])
def test_the_delay_scan_covers_20_samples_on_top_of_the_loops_own_delay(slow_margin, extra_samples):
    # The loop already carries M - extra of delay, M the oracle's margin: what is left is `extra`, found by
    # the default scan up to 20 T (the first step, T / 20, is already past 0.01 T) and reported inf beyond
    # it. Tolerance: our bisection stops within 1e-9 T, the oracle's within 1e-13 T; a root's modulus
    # crosses 1 with slope d|z|/d tau ~ 1 / (20 T) here, so 1e-15 of rounding in |z| moves it by 2e-14 T.
    own = slow_margin - extra_samples * T
    assert own > 0 and oracle_stable(A_SLOW, own) and not oracle_stable(A_SLOW, slow_margin + 1e-6 * T)
    d = exact_delay_margin(integrator_loop_with_delay(A_SLOW, own))
    if extra_samples <= 20:
        np.testing.assert_allclose(d, extra_samples * T, rtol=0, atol=1e-9 * T)
    else:
        assert d == math.inf


def test_a_loop_on_the_edge_of_stability_has_no_delay_margin():
    # b = 0: the plant's pole at z = 1 is out of the input's reach, so the loop is marginal whatever the delay.
    cp = integrator_plant(0.0)
    L = Loop(plant=delayed_plant_model(cp, period=T, delay=0.0), controller=static(1.0), continuous_plant=cp)
    assert max(abs(np.linalg.eigvals(L.delayed_closed_loop_matrix(0.0)))) == 1.0
    assert math.isnan(exact_delay_margin(L))


def test_the_margins_say_whether_the_delay_margin_is_exact():
    # Integrator x' = b u, K = 1, a = b T = 1.5: the exact margin is T / a (test_margins.py); without the
    # continuous plant only the frequency-domain estimate is there, and exact_delay=False keeps it.
    cp = integrator_plant(1.5 / T)
    P = delayed_plant_model(cp, period=T, delay=0.0)
    with_cp = loop_margins(Loop(plant=P, controller=static(1.0), continuous_plant=cp), points=2000)
    assert with_cp.delay_margin_exact is True
    np.testing.assert_allclose(with_cp.delay_margin_s, T / 1.5, rtol=1e-6)
    assert with_cp.delay_margin_s != with_cp.delay_margin_freq_s
    for m in (loop_margins(Loop(plant=P, controller=static(1.0)), points=2000),
              loop_margins(Loop(plant=P, controller=static(1.0), continuous_plant=cp), points=2000, exact_delay=False)):
        assert m.delay_margin_exact is False
        assert m.delay_margin_s == m.delay_margin_freq_s == with_cp.delay_margin_freq_s



# --- a conditionally stable loop: the gain scan's 1 dB steps -------------------------------------


def band_polynomials(rho: float) -> tuple[np.ndarray, np.ndarray]:
    """L = num / den = 0.1 / (z - 0.5) + rho (1 / (z - p) + 1 / (z - conj p)), p = 0.99 e^{2.5 j}.

    The mode's circle on the Nyquist plot straddles the negative real axis: the loop is stable at low
    gain, unstable while -1/g is inside the circle (a band about 17.9 to 19 dB for rho near 1.46e-3,
    its width set by rho), stable again for some 4 dB, then unstable for good.
    """
    c = 2 * 0.99 * math.cos(2.5)
    d1, d2 = np.array([1.0, -0.5]), np.array([1.0, -c, 0.99**2])
    return np.polyadd(0.1 * d2, rho * np.polymul([2.0, -c], d1)), np.polymul(d1, d2)


def band_edges(rho: float) -> list[float]:
    """Oracle: the gains (dB) where den + g num gains or loses a root outside the unit circle, from np.roots,
    scanned in 0.01 dB steps over [10, 30] dB and bisected to 1e-12 dB."""
    num, den = band_polynomials(rho)

    def stable(g_db: float) -> bool:
        return bool(np.max(np.abs(np.roots(np.polyadd(den, 10 ** (g_db / 20) * num)))) < 1.0)

    grid = np.arange(10.0, 30.0, 0.01)
    s = [stable(g) for g in grid]
    out = []
    for i in np.nonzero(np.diff(np.array(s, dtype=int)))[0]:
        lo, hi = float(grid[i]), float(grid[i + 1])
        while hi - lo > 1e-12:
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if stable(mid) == s[i] else (lo, mid)
        out.append(0.5 * (lo + hi))
    return out


@pytest.fixture(scope="module")
def bands() -> dict[float, list[float]]:
    return {rho: band_edges(rho) for rho in (1.454e-3, 1.461e-3)}


def band_loop(rho: float, k: float) -> Loop:
    """P = -num / den in controllable canonical form, K = k: L = k num / den."""
    num, den = band_polynomials(rho)
    A = np.zeros((3, 3))
    A[0, :], A[1, 0], A[2, 1] = -den[1:], 1.0, 1.0
    return Loop(plant=DiscreteSS(A=A, B=[[1.0], [0.0], [0.0]], C=[-num], D=[[0.0]], dt=T), controller=static(k))


@pytest.mark.parametrize(
    "rho, start_db, span_db",
    [
        (1.461e-3, 0.6, 120.0),  # a band 1.2 dB wide from +0.6 dB: between 0 dB and a first step past 1.8 dB
        (1.461e-3, 1.6, 120.0),  # between 1.5 dB steps
        (1.461e-3, 2.6, 120.0),  # between 2.45 dB steps
        (1.461e-3, 29.95, 120.0),  # ending below the 31.24 dB of an unstable gain taken one step too far
        (1.454e-3, 29.498, 120.0),  # just over 1 dB wide, centred on 30 dB: between steps of 120/118 dB
        (1.454e-3, 59.498, 120.0),  # the same centred on 60 dB: between steps of 120/119 dB
        (1.461e-3, 1.75, 200.0),  # a +-200 dB scan keeps 1 dB steps (not 200/120 dB)
    ],
)
def test_an_unstable_gain_band_over_1_db_wide_is_never_stepped_over(bands, rho, start_db, span_db):
    # The scan keeps the connected stable interval containing 0 dB and steps in 1 dB: a band of instability
    # wider than a step holds a step, wherever it lies, and its lower edge is the upper margin (not the edge
    # of instability for good, 4 dB beyond it). Tolerance: both bisections stop within 1e-11 dB; a root's
    # modulus crosses 1 at a slope of ~0.01 per dB, so 1e-15 of rounding in it moves an edge by 1e-13 dB.
    e0, e1, e2 = bands[rho]
    width = e1 - e0
    assert width > 1.0 and e2 - e1 > 4.0  # wider than a step; a stable stretch beyond it
    assert start_db < math.ceil(start_db) < start_db + width  # it holds a 1 dB step
    L = band_loop(rho, 10 ** ((e0 - start_db) / 20))
    if span_db == 120.0:
        lower, upper = stable_gain_interval(L)
        assert lower == -math.inf
        assert upper == pytest.approx(start_db, abs=1e-9)
    m = loop_margins(L, points=2000, exact_delay=False, gain_span_db=span_db)
    assert m.gain_margin_upper_db == pytest.approx(start_db, abs=1e-9)
