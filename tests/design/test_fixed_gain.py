"""The LQG's fixed-gain form: which entries are zero is the design's structure, not the CPU's rounding."""

from __future__ import annotations

import dataclasses
import re
import warnings
from collections.abc import Callable

import numpy as np
import pytest

from gimbalstab.codegen import step_cost
from gimbalstab.config import load_scenario
from gimbalstab.design import FixedGainForm, LQGDesign, design_scenario, lqg_fixed_gain
from gimbalstab.design.fixed_gain import ROUNDOFF_ZERO, without_roundoff
from gimbalstab.errors import ConfigError, ConfigWarning
from gimbalstab.params import Scenario
from tests._helpers import load
from tests._plants import TWO_MODE, two_mode

LTI_EXAMPLE = TWO_MODE.parent / "lti_plant.toml"

#: How far another CPU's BLAS moves the design's gains, relative: measured between OpenBLAS's Haswell,
#: SkylakeX, Sandybridge and Prescott kernels on the brassboard, K and G differed by up to 1.7e-14.
ANOTHER_CPU = 1e-14
MATRICES = ("A_c", "B_c", "C_c", "D_c", "E_c", "F_c", "F_d")


def designs() -> dict[str, LQGDesign]:
    """Designs whose forms hold cancellations: the friction column of each (eq. 16)."""
    return {
        "brassboard": design_scenario(load()),
        "two modes at 1 kHz": design_scenario(two_mode()),
        "LTI plant": design_scenario(_lti_example()),
    }


def _lti_example() -> Scenario:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConfigWarning)  # its mode near Nyquist, as the brassboard's
        return load_scenario(config=LTI_EXAMPLE)


def raw_A_c(d: LQGDesign) -> np.ndarray:
    """A_c of an undelayed design as computed, before the rounding is told from the zeros."""
    p, I_KC = d.plant, np.eye(len(d.K)) - np.outer(d.K, d.plant.C)
    return p.Ad @ I_KC + np.outer(p.B0, -d.G @ I_KC)


def jittered(d: LQGDesign, rng: np.random.Generator) -> LQGDesign:
    """``d`` as another CPU might compute it: every gain and plant matrix off by rounding."""
    def j(a: np.ndarray) -> np.ndarray:
        return a * (1.0 + ANOTHER_CPU * rng.standard_normal(np.shape(a)))
    p = dataclasses.replace(d.plant, Ad=j(d.plant.Ad), B0=j(d.plant.B0), B1=j(d.plant.B1))
    return dataclasses.replace(d, plant=p, K=j(d.K), G=j(d.G), previous_control_gain=float(j(np.array(d.previous_control_gain))),
                               command_gain=float(j(np.array(d.command_gain))))


@pytest.mark.parametrize("name", list(designs()))
def test_the_zero_pattern_is_the_same_on_another_cpu(name: str) -> None:
    d = designs()[name]
    form = lqg_fixed_gain(d, friction_estimate=True)
    rng = np.random.default_rng(7)
    for _ in range(5):
        jd = jittered(d, rng)
        other = lqg_fixed_gain(jd, friction_estimate=True)
        # The jitter breaks the cancellations as another CPU's rounding does: some entries computed
        # nonzero are zeros of the form.
        assert np.any((raw_A_c(jd) != 0) & (other.A_c == 0)), name
        for m in MATRICES:
            np.testing.assert_array_equal(getattr(other, m) == 0, getattr(form, m) == 0, err_msg=f"{name}: {m}")
        assert step_cost(other) == step_cost(form)


def test_the_friction_cancellation_is_exact_in_the_form() -> None:
    # Eq. (16): u cancels T_f where both enter, so the prior's friction column is e_f: x_bar's
    # friction is the estimate's, whatever the other states are. Computed, the column holds
    # rounding (up to 1.4e-14 here, 0 on some CPUs); the form holds it as exactly zero.
    d = designs()["brassboard"]
    A = lqg_fixed_gain(d).A_c
    f = d.plant.states.friction
    assert np.flatnonzero(A[:, f]).tolist() == [f] and A[f, f] == 1.0
    raw = raw_A_c(d)[:, f]
    assert np.max(np.abs(np.delete(raw, f))) < 1e3 * np.finfo(float).eps * np.max(np.abs(d.plant.Ad))  # rounding


def test_an_entry_is_zero_below_the_threshold_and_kept_above_it() -> None:
    magnitude = np.full(4, 82.8)
    value = np.array([0.99, 1.01, -0.99, -1.01]) * ROUNDOFF_ZERO * magnitude
    assert (without_roundoff(value, magnitude) != 0).tolist() == [False, True, False, True]
    assert without_roundoff(np.array([0.0, 1e-300]), np.array([0.0, 0.0])).tolist() == [0.0, 1e-300]


def test_an_entry_exactly_at_the_threshold_is_zero() -> None:
    # "At most ROUNDOFF_ZERO times the magnitude": 1e-12 * 1.0 is the float 1e-12 itself, so equality is exact.
    assert without_roundoff(np.array([ROUNDOFF_ZERO, -ROUNDOFF_ZERO]), np.array([1.0, 1.0])).tolist() == [0.0, 0.0]
    assert without_roundoff(np.array([np.nextafter(ROUNDOFF_ZERO, 1.0)]), np.array([1.0])).tolist() != [0.0]


# --- the threshold in each matrix of the form, with the magnitudes summed term by term ---------------
#
# One gain of a real design is set so that one entry's terms cancel to s ROUNDOFF_ZERO times the sum of
# their magnitudes, s = 1 -+ 1e-2; the sum is written out here from the equations of lqg_fixed_gain's
# docstring. The nudged gain is rounded to eps of itself and the entry's other terms to a few eps of
# their magnitudes: at most 8 roundings of eps M (an entry has at most n + 2 = 8 terms), 8 eps / 1e-12 =
# 1.8e-3 of the entry, so it sits within 2e-3 of s ROUNDOFF_ZERO M, and the 1e-2 margin is five times that.

MARGIN = 1e-2
HALF_SAMPLE = 0.00125  # a delay of T / 2: B_0 and B_1 both nonzero, so u_{k-1}'s column holds a sum


def _brassboard() -> LQGDesign:
    return design_scenario(load())


def _half_sample_delay() -> LQGDesign:
    return design_scenario(load({"sampling": {"delay": HALF_SAMPLE}}), delay_aware=True)


def _command_feedthrough(s: float) -> tuple[LQGDesign, str, tuple[int, ...], float]:
    # D_c[cmd] = -G Hc + g_c, Hc = -10 K: a command gain that cancels the filter's command path.
    d = _brassboard()
    Hc = -d.error_gain * d.K
    x = float(d.G @ Hc)
    M = float(np.abs(d.G) @ np.abs(Hc)) + abs(x)
    return dataclasses.replace(d, command_gain=x + s * ROUNDOFF_ZERO * M), "D_c", (1,), M


def _command_into_the_rate(s: float) -> tuple[LQGDesign, str, tuple[int, ...], float]:
    # B_c[los_rate, cmd] = A_d[0] Hc + B_0[0] D_c[cmd]: the command's path into the prior's LOS rate.
    d, i = _brassboard(), 0
    Hc = -d.error_gain * d.K
    direct = float(d.plant.Ad[i] @ Hc)
    D1 = -direct / d.plant.B0[i]  # the feedthrough that cancels it
    g_c = float(d.G @ Hc) + D1
    M_D1 = float(np.abs(d.G) @ np.abs(Hc)) + abs(g_c)
    M = float(np.abs(d.plant.Ad[i]) @ np.abs(Hc)) + abs(d.plant.B0[i]) * M_D1
    g_c += s * ROUNDOFF_ZERO * M / d.plant.B0[i]
    return dataclasses.replace(d, command_gain=g_c), "B_c", (i, 1), M


def _previous_control_into_the_rate(s: float) -> tuple[LQGDesign, str, tuple[int, ...], float]:
    # A_c[los_rate, u_{k-1}] = B_1[0] + B_0[0] C_c[u_{k-1}], C_c[u_{k-1}] = -g_u: a g_u that cancels B_1.
    d, i = _half_sample_delay(), 0
    n, b0, b1 = len(d.K), d.plant.B0[i], d.plant.B1[i]
    M = 2 * abs(b1)  # |B_1[0]| + |B_0[0]| |g_u| with B_0[0] g_u = B_1[0]
    g_u = (b1 - s * ROUNDOFF_ZERO * M) / b0
    return dataclasses.replace(d, previous_control_gain=g_u), "A_c", (i, n), M


def _no_feedthrough_from_z(s: float) -> tuple[LQGDesign, str, tuple[int, ...], float]:
    # C_c[gyro_rate] = -G_gyro + (G K) C_gyro with G_gyro = 0 (eq. 13): a G with G K = 0 leaves the control
    # independent of the prior's gyro rate. Its terms: G_k K_k C_gyro, so M = |C_gyro| sum |G_k K_k|.
    d = _brassboard()
    j = d.plant.states.gyro_rate
    rest = float(np.delete(d.G, 0) @ np.delete(d.K, 0))
    G = d.G.copy()
    G[0] = -rest / d.K[0]  # the LOS rate's gain that cancels the others' (M moves by 1e-12 of itself below)
    M_GK = float(np.abs(G) @ np.abs(d.K))
    G[0] = (s * ROUNDOFF_ZERO * M_GK - rest) / d.K[0]
    return dataclasses.replace(d, G=G), "C_c", (j,), abs(d.plant.C[j]) * M_GK


@pytest.mark.parametrize("nudged", [_command_feedthrough, _command_into_the_rate, _previous_control_into_the_rate,
                                    _no_feedthrough_from_z])
def test_an_entry_is_zero_just_below_the_threshold_of_its_terms_and_kept_just_above(
    nudged: Callable[[float], tuple[LQGDesign, str, tuple[int, ...], float]],
) -> None:
    for s, kept in ((1 - MARGIN, False), (1 + MARGIN, True)):
        d, name, index, M = nudged(s)
        entry = getattr(lqg_fixed_gain(d), name)[index]
        assert (entry != 0.0) == kept, (name, index, s)
        if kept:
            assert abs(entry) == pytest.approx(s * ROUNDOFF_ZERO * M, rel=2e-3)  # the cancellation's remainder


def test_the_friction_estimate_is_eq_10s_friction_state() -> None:
    # T_f hat = x_hat[friction], x_hat = x_bar + K (z - C x_bar - 10 cmd) (eq. 10), from the prior x_bar
    # and, with a delay, u_{k-1}, on which it does not depend. The two sides differ by rounding: a few eps
    # of the sum of the |terms|.
    d = _half_sample_delay()
    n, f = len(d.K), d.plant.states.friction
    form = lqg_fixed_gain(d, friction_estimate=True)
    assert form.F_c is not None and form.F_d is not None
    assert form.F_c.shape == (n + 1,) and form.F_d.shape == (2,) and form.F_c[n] == 0.0
    rng = np.random.default_rng(3)
    for _ in range(5):
        x_bar, u_prev, z, cmd = rng.standard_normal(n), rng.standard_normal(), rng.standard_normal(), rng.standard_normal()
        innovation = z - d.plant.C @ x_bar - d.error_gain * cmd
        expected = x_bar[f] + d.K[f] * innovation
        terms = abs(x_bar[f]) + abs(d.K[f]) * (abs(z) + np.abs(d.plant.C) @ np.abs(x_bar) + d.error_gain * abs(cmd))
        got = form.F_c @ np.append(x_bar, u_prev) + form.F_d @ np.array([z, cmd])
        assert abs(got - expected) <= 8 * np.finfo(float).eps * terms


def test_the_friction_estimate_only_when_asked() -> None:
    d = _brassboard()
    plain, asked = lqg_fixed_gain(d), lqg_fixed_gain(d, friction_estimate=True)
    assert plain.F_c is None and plain.F_d is None
    assert asked.F_c is not None and asked.F_c.shape == (len(d.K),) and asked.F_d is not None


# --- the form's own check: what no controller can run ----------------------------------------------------------

def _good(**change) -> FixedGainForm:
    base = dict(A_c=np.eye(2), B_c=np.ones((2, 2)), C_c=np.ones(2), D_c=np.ones(2), E_c=np.ones(2),
                saturation=1.0, period=0.0025)
    return FixedGainForm(**{**base, **change})


def _check(form: FixedGainForm) -> None:
    form.check()


@pytest.mark.parametrize(("name", "value", "expected"), [
    ("A_c", np.ones(2), r"\(n, n\), found \(2,\)"),
    ("A_c", np.ones((2, 3)), r"\(2, 2\), found \(2, 3\)"),
    ("B_c", np.ones((2, 1)), r"\(2, 2\), found \(2, 1\)"),
    ("C_c", np.ones(3), r"\(2,\), found \(3,\)"),
    ("D_c", np.ones(3), r"\(2,\), found \(3,\)"),
    ("E_c", np.ones((2, 1)), r"\(2,\), found \(2, 1\)"),
])
def test_a_matrix_of_the_wrong_shape_is_refused(name, value, expected):
    with pytest.raises(ConfigError, match=rf"^form\.{name}: {name} must have shape {expected}$"):
        _check(_good(**{name: value}))


def test_a_static_gains_matrices_must_have_no_rows():
    # order 0 (a static gain): the shapes are still (n, 2) and (n,) with n = 0
    static = FixedGainForm(A_c=np.zeros((0, 0)), B_c=np.zeros((0, 2)), C_c=np.zeros(0), D_c=np.array([4.0, -1.0]),
                           E_c=np.zeros(0), saturation=1.0, period=0.0025)
    _check(static)
    with pytest.raises(ConfigError, match=r"^form\.B_c: B_c must have shape \(0, 2\), found \(1, 2\)$"):
        _check(dataclasses.replace(static, B_c=np.ones((1, 2))))


@pytest.mark.parametrize("name", ["A_c", "B_c", "C_c", "D_c", "E_c"])
@pytest.mark.parametrize("bad", [np.inf, np.nan, 1j])
def test_a_matrix_with_a_non_finite_or_complex_entry_is_refused(name, bad):
    value = np.array(getattr(_good(), name), dtype=complex if bad == 1j else float)
    value.flat[-1] = bad
    with pytest.raises(ConfigError, match=rf"^form\.{name}: {name} must hold finite real numbers$"):
        _check(_good(**{name: value}))


def test_integer_gains_are_real_numbers():
    _check(_good(A_c=np.eye(2, dtype=int), D_c=np.array([1, 0])))


@pytest.mark.parametrize("name", ["saturation", "period"])
@pytest.mark.parametrize("bad", [0.0, -1.0, np.inf, np.nan, "1.0"])
def test_u_max_and_the_period_must_be_finite_positive_numbers(name, bad):
    with pytest.raises(ConfigError, match=rf"^form\.{name}: must be a finite number > 0, found {re.escape(repr(bad))}$"):
        _check(_good(**{name: bad}))


@pytest.mark.parametrize("name", ["saturation", "period"])
def test_u_max_and_the_period_may_be_small_or_integer(name):
    _check(_good(**{name: 1e-300}))
    _check(_good(**{name: 3}))


@pytest.mark.parametrize(("name", "value", "expected"), [
    ("F_c", np.ones(3), r"\(2,\), found \(3,\)"),
    ("F_d", np.ones(1), r"\(2,\), found \(1,\)"),
])
def test_a_diagnostic_row_of_the_wrong_shape_is_refused(name, value, expected):
    rows = {"F_c": np.ones(2), "F_d": np.ones(2), name: value}
    with pytest.raises(ConfigError, match=rf"^form\.{name}: {name} must have shape {expected}$"):
        _check(_good(**rows))
    with pytest.raises(ConfigError, match=rf"^form\.F_c: F_c must hold finite real numbers$"):
        _check(_good(F_c=np.array([1.0, np.nan]), F_d=np.ones(2)))
    _check(_good(F_c=np.ones(2), F_d=np.ones(2)))


def test_the_key_names_where_the_form_came_from():
    with pytest.raises(ConfigError, match=r"^controller\.period: must be a finite number > 0, found -1\.0$"):
        _good(period=-1.0).check(where="controller")


def test_a_friction_row_given_by_half_is_refused(design: LQGDesign) -> None:
    """F_c and F_d (the T_f hat row) come as a pair: one without the other is a malformed form."""
    form = design.controller(friction_estimate=True)
    with pytest.raises(ConfigError, match=r"^form\.F_d: F_d must have shape \(2,\), found \(\)$"):
        dataclasses.replace(form, F_d=None).check()


def test_with_a_friction_row_the_core_matrices_are_still_checked(design: LQGDesign) -> None:
    form = design.controller(friction_estimate=True)
    assert form.F_c is not None and form.F_d is not None
    with pytest.raises(ConfigError, match=r"^form\.B_c: B_c must have shape"):
        dataclasses.replace(form, B_c=np.zeros((form.order, 3))).check()
    with pytest.raises(ConfigError, match=r"^form\.A_c: A_c must hold finite real numbers$"):
        dataclasses.replace(form, A_c=np.full_like(form.A_c, np.nan)).check()
