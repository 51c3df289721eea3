"""Loop margins: analytic loops, python-control's stability_margins as an oracle, the paper's LQG."""

from __future__ import annotations

import math

import control
import numpy as np
import pytest

from gimbalstab.analysis.margins import Loop, exact_delay_margin, fixed_gain_loop, loop_margins
from gimbalstab.design import design_scenario, lqg_fixed_gain
from gimbalstab.design.pi_notch import Notch, PINotchSpec, pi_notch_fixed_gain
from gimbalstab.errors import GimbalstabError
from gimbalstab.model.lti import ContinuousSS, DiscreteSS

T = 0.0025


def static(k: float) -> DiscreteSS:
    return DiscreteSS(A=np.zeros((0, 0)), B=np.zeros((0, 1)), C=np.zeros((1, 0)), D=[[k]], dt=T)


@pytest.mark.parametrize("kb", [0.1, 0.5, 1.2])
def test_integrator_with_static_gain_matches_closed_forms(kb):
    # P = -1/(z - 1) (u raises the state, z is the error), K = kb: L = kb/(z - 1), pole 1 - kb.
    P = DiscreteSS(A=[[1.0]], B=[[1.0]], C=[[-1.0]], D=[[0.0]], dt=T)
    m = loop_margins(Loop(plant=P, controller=static(kb)))
    assert m.stable
    np.testing.assert_allclose(m.gain_margin_upper_db, 20 * math.log10(2 / kb), rtol=1e-9)
    assert m.gain_margin_lower_db == -math.inf
    w = 2 * math.asin(kb / 2)  # |e^{jw} - 1| = kb
    (gc,) = m.gain_crossovers
    np.testing.assert_allclose(gc.frequency_hz, w / (2 * math.pi * T), rtol=1e-9)
    np.testing.assert_allclose(gc.value, 90 - math.degrees(w) / 2, rtol=1e-9)
    np.testing.assert_allclose(m.delay_margin_s, math.radians(gc.value) / (w / T), rtol=1e-9)
    np.testing.assert_allclose(m.closed_loop_poles, [1 - kb], atol=1e-12)
    # the phase crossover is at Nyquist, where L = -kb/2
    np.testing.assert_allclose(m.phase_crossovers[-1].value, 20 * math.log10(2 / kb), rtol=1e-9)


def test_unstable_nominal_loop_has_no_gain_interval():
    P = DiscreteSS(A=[[1.0]], B=[[1.0]], C=[[-1.0]], D=[[0.0]], dt=T)
    m = loop_margins(Loop(plant=P, controller=static(2.5)))
    assert not m.stable
    assert math.isnan(m.gain_margin_upper_db) and math.isnan(m.gain_margin_lower_db)


def genuine(L: Loop, freqs_rad_s: np.ndarray, values: np.ndarray, *, phase: bool) -> tuple[np.ndarray, np.ndarray]:
    """python-control's crossings at which L really is real-negative (phase) or of unit modulus (gain)."""
    f = np.asarray(freqs_rad_s) / (2 * np.pi)
    r = L.response(f)
    if phase:
        # A crossing of the negative real axis: Im L changes sign across it. Near DC the LQG's loop is a
        # double integrator (the rigid body, the friction estimate), whose phase tends to -180 deg from
        # above without crossing (-179.994 deg at 3 mHz); python-control's root finding there can report
        # a crossing that is not one.
        below, above = L.response(f * (1 - 1e-3)), L.response(f * (1 + 1e-3))
        ok = (np.abs(r.imag) < 1e-4 * np.abs(r)) & (r.real < 0) & (np.sign(below.imag) != np.sign(above.imag))
    else:
        ok = np.abs(np.abs(r) - 1) < 1e-4
    ok &= f > 1e-3  # our grid starts at 1 mHz
    return f[ok], np.asarray(values)[ok]


def margins_vs_python_control(L: Loop) -> int:
    P = control.ss(L.plant.A, L.plant.B, L.plant.C, L.plant.D, L.period)
    K = control.ss(L.controller.A, L.controller.B, L.controller.C, L.controller.D, L.period)
    gm, pm, sm, wpc, wgc, wms = control.stability_margins(-K * P, returnall=True)
    m = loop_margins(L)
    # every crossing we report is genuine ...
    for c in m.gain_crossovers:
        np.testing.assert_allclose(abs(L.response(np.array([c.frequency_hz]))[0]), 1.0, rtol=1e-9)
    for c in m.phase_crossovers:
        r = L.response(np.array([c.frequency_hz]))[0]
        assert r.real < 0 and abs(r.imag) <= 1e-8 * abs(r)
    # ... and every genuine one python-control reports is among ours, with the same margin
    fg, pmg = genuine(L, wgc, pm, phase=False)
    assert len(fg) >= 1
    for f, p in zip(fg, pmg):
        ours = min(m.gain_crossovers, key=lambda c: abs(c.frequency_hz - f))
        np.testing.assert_allclose(ours.frequency_hz, f, rtol=1e-4)
        np.testing.assert_allclose(ours.value, p, rtol=1e-4, atol=1e-4)
    fp, gmp = genuine(L, wpc, gm, phase=True)
    for f, g in zip(fp, gmp):
        ours = min(m.phase_crossovers, key=lambda c: abs(c.frequency_hz - f))
        np.testing.assert_allclose(ours.frequency_hz, f, rtol=1e-4)
        np.testing.assert_allclose(ours.value, 20 * np.log10(g), rtol=1e-4, atol=1e-4)
    np.testing.assert_allclose(m.min_return_difference, np.min(sm), rtol=1e-4)
    return len(fp)


@pytest.fixture(scope="module")
def lqg_loop(brassboard):
    return fixed_gain_loop(brassboard, lqg_fixed_gain(design_scenario(brassboard)))


@pytest.fixture(scope="module")
def lqg_margins(lqg_loop):
    return loop_margins(lqg_loop)


def test_lqg_margins_agree_with_python_control(lqg_loop):
    assert margins_vs_python_control(lqg_loop) >= 1  # at least the +2.7 dB crossing at 98.5 Hz


@pytest.mark.parametrize("kp, fi, r", [(2.0, 5.0, 0.9), (4.0, 12.0, 0.99), (3.0, 8.0, 0.6)])
def test_pi_notch_margins_agree_with_python_control(brassboard, kp, fi, r):
    s = PINotchSpec(kp=kp, integral_corner_hz=fi, notches=(Notch(frequency_hz=166.0, radius=r),), period=T, saturation=10.0)
    margins_vs_python_control(fixed_gain_loop(brassboard, pi_notch_fixed_gain(s)))


def test_python_control_reports_spurious_phase_crossovers_near_the_mode(lqg_loop):
    """docs/robustness.md: why python-control is only a cross-check. Some of its 'phase crossovers' are not."""
    P = control.ss(lqg_loop.plant.A, lqg_loop.plant.B, lqg_loop.plant.C, lqg_loop.plant.D, T)
    K = control.ss(lqg_loop.controller.A, lqg_loop.controller.B, lqg_loop.controller.C, lqg_loop.controller.D, T)
    _, _, _, wpc, _, _ = control.stability_margins(-K * P, returnall=True)
    r = lqg_loop.response(np.asarray(wpc) / (2 * np.pi))
    assert np.any(np.abs(r.imag) > 0.1 * np.abs(r))


def test_lqg_stable_gain_interval_is_about_minus23_to_plus2p7_db(lqg_margins):
    m = lqg_margins
    assert m.stable
    np.testing.assert_allclose(m.gain_margin_upper_db, 2.7214, atol=1e-3)
    np.testing.assert_allclose(m.gain_margin_lower_db, -23.377, atol=1e-3)
    # the eigenvalue interval ends where the Nyquist plot crosses the negative real axis
    gms = [c.value for c in m.phase_crossovers]
    np.testing.assert_allclose(min(g for g in gms if g > 0), m.gain_margin_upper_db, rtol=1e-8)
    np.testing.assert_allclose(max(g for g in gms if g < 0), m.gain_margin_lower_db, rtol=1e-8)


def test_lqg_phase_margin_near_25_deg_and_unstable_controller(lqg_margins):
    m = lqg_margins
    np.testing.assert_allclose(m.phase_margin_deg, 24.56, atol=0.01)
    np.testing.assert_allclose(m.crossovers_hz, [55.62, 137.02, 185.66], atol=0.01)
    assert max(abs(m.controller_poles)) > 1.02  # docs/robustness.md: controller poles outside the unit circle


def test_lqg_delay_margin_is_under_one_sample(lqg_margins, lqg_loop):
    m = lqg_margins
    np.testing.assert_allclose(m.delay_margin_s, 1.137e-3, rtol=2e-3)
    assert m.delay_margin_s < T  # one sample of computation delay destabilises it
    for tau, stable in [(0.95 * m.delay_margin_s, True), (1.05 * m.delay_margin_s, False)]:
        rho = max(abs(np.linalg.eigvals(lqg_loop.delayed_closed_loop_matrix(tau))))
        assert bool(rho < 1.0) is stable


def test_delay_of_one_sample_equals_a_z_inverse_in_the_plant(lqg_loop):
    p = lqg_loop.plant
    n = p.A.shape[0]
    A = np.zeros((n + 1, n + 1))
    A[:n, :n], A[:n, n] = p.A, p.B[:, 0]
    B = np.zeros((n + 1, 1))
    B[n, 0] = 1.0
    delayed = DiscreteSS(A=A, B=B, C=np.hstack([p.C, [[0.0]]]), D=[[0.0]], dt=T)
    ref = np.sort_complex(np.linalg.eigvals(Loop(plant=delayed, controller=lqg_loop.controller).closed_loop_matrix()))
    ours = np.linalg.eigvals(lqg_loop.delayed_closed_loop_matrix(T))
    big = lambda e: np.sort(np.abs(e[np.abs(e) > 1e-9]))  # noqa: E731 (the unused buffer adds a 0)
    np.testing.assert_allclose(big(ours), big(ref), rtol=1e-8)


def test_exact_delay_margin_needs_the_continuous_plant():
    P = DiscreteSS(A=[[1.0]], B=[[1.0]], C=[[-1.0]], D=[[0.0]], dt=T)
    loop = Loop(plant=P, controller=static(0.9))
    with pytest.raises(GimbalstabError, match="continuous plant"):
        exact_delay_margin(loop)


def test_exact_delay_margin_of_a_continuous_integrator_matches_its_closed_form():
    # P(s) = -b/s sampled with a ZOH, K = k, a = k b T. With u delayed by d (0 <= d < T) the loop is
    # x' = x - a (1 - d/T) x - a (d/T) x_prev: z^2 - (1 - a + c) z + c with c = a d / T. For a = 1.5
    # the roots are a complex pair of modulus sqrt(c), so stability ends at c = 1, d = T / a.
    b, k = 400.0, 1.5
    cp = ContinuousSS(A=[[0.0]], B=[[b]], C=[[-1.0]], D=[[0.0]])
    a = k * b * T
    loop = Loop(plant=DiscreteSS(A=[[1.0]], B=[[b * T]], C=[[-1.0]], D=[[0.0]], dt=T), controller=static(k),
                continuous_plant=cp)
    assert (2 - a) ** 2 < 4  # complex pair at c = 1
    np.testing.assert_allclose(exact_delay_margin(loop), T / a, rtol=1e-6)
