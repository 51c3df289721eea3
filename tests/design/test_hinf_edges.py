"""H-infinity synthesis at its edges: a closed form of the optimal gamma, the weights' checks from both
sides, the fixed-gain form's entries, and which weight a failed synthesis names, after how many steps.

The closed form: on a stable plant, a prohibitive control weight rho forces K -> 0 (|K S| <= gamma / rho),
and with K = 0 the closed loop from [n, d] to [z_1, z_2] is [W_S, w_d W_S P; 0, 0], whose norm is
max_w |W_S| sqrt(1 + w_d^2 |P|^2). For P(z) = -0.1 / (z - 0.9) (|P| falls from 1 at DC) and W_S with
1/A >= 1/M (|W_S| falls from 1/A at DC to 1/M), both peak at DC: gamma* = sqrt(1 + w_d^2) / A. K = 0 is
stabilising, so gamma* is at most that; any K has |K(1)| <= gamma / rho, so gamma* is below it by at
most the relative 2 gamma / rho |P(1)|, 7e-5 at most here. The synthesis returns the least admissible
gamma to GAMMA_TOLERANCE above it.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from gimbalstab.design import hinf
from gimbalstab.design.hinf import (GAMMA_LEAST, GAMMA_START, GAMMA_TOLERANCE, HinfWeights, design_hinf,
                                     design_hinf_or_explain, generalized_plant, inverse_tustin)
from gimbalstab.errors import ConfigError, DesignError
from gimbalstab.model.lti import DiscreteSS

T = 0.01
STABLE = DiscreteSS(A=[[0.9]], B=[[0.1]], C=[[-1.0]], D=[[0.0]], dt=T)  # -0.1 / (z - 0.9), P(1) = -1
RHO = 1e8  # prohibitive: K S is weighted 1e8 times


def weights(**kw) -> HinfWeights:
    base = dict(sensitivity_bandwidth_hz=2.0, sensitivity_low_gain=1e-3, sensitivity_peak=2.0, control_weight=RHO,
                disturbance_weight=0.0)
    base.update(kw)
    return HinfWeights(**base)


# --- the closed form ----------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("low_gain", "peak", "wd"),
    [(50.0, 1e3, 0.0), (1.0, 2.0, 0.0), (0.1, 2.0, 3.0), (1e-3, 2.0, 0.0), (1e-3, 2.0, 3.0), (0.3, 2.0, 1e3)],
)
def test_with_a_prohibitive_control_weight_gamma_is_the_norm_of_the_open_loop_weights(low_gain, peak, wd):
    d = design_hinf(STABLE, weights(sensitivity_low_gain=low_gain, sensitivity_peak=peak, disturbance_weight=wd),
                    saturation=10.0)
    g0 = math.sqrt(1.0 + wd * wd) / low_gain  # 0.02 (below the scan's first 4 steps) to 3300
    assert g0 * (1.0 - 2.0 * g0 / RHO) <= d.gamma <= g0 * (1.0 + GAMMA_TOLERANCE)
    # The controller is K ~ 0: |K| <= gamma / rho |1 + P K| everywhere, and |P| <= 1.
    f = np.linspace(0.0, 0.49 / T, 50)
    assert np.max(np.abs(d.controller.frequency_response(f)[:, 0, 0])) <= 2.0 * d.gamma / RHO
    assert d.controller.dt == T and d.saturation == 10.0 and d.weights.disturbance_weight == wd


# --- the weights' checks ------------------------------------------------------------------------

NAMES = ["sensitivity_bandwidth_hz", "sensitivity_low_gain", "sensitivity_peak", "control_weight", "disturbance_weight"]


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("bad", [True, "1", math.nan, math.inf, None])
def test_a_weight_that_is_not_a_finite_number_is_refused_by_name(name, bad):
    with pytest.raises(ConfigError) as e:
        HinfWeights(**{name: bad})
    assert str(e.value) == f"{name}: must be a finite number, found {bad!r}"


@pytest.mark.parametrize(
    ("name", "refused", "bound", "taken"),
    [
        ("sensitivity_bandwidth_hz", 0.0, "> 0", 5e-324),
        ("sensitivity_low_gain", 0.0, "> 0", 5e-324),
        ("control_weight", -1.0, "> 0", 5e-324),
        ("sensitivity_peak", float(np.nextafter(1.0, 0.0)), ">= 1", 1.0),
        ("disturbance_weight", -5e-324, ">= 0", 0.0),
    ],
)
def test_a_weight_at_its_bound_from_both_sides(name, refused, bound, taken):
    with pytest.raises(ConfigError) as e:
        HinfWeights(**{name: refused})
    assert str(e.value) == f"{name}: must be {bound}, found {refused!r}"
    assert getattr(HinfWeights(**{name: taken}), name) == taken


def test_an_int_weight_is_a_number():
    assert HinfWeights(sensitivity_peak=3).sensitivity_peak == 3


def test_the_sensitivity_bandwidth_must_lie_below_nyquist_and_just_below_is_taken():
    nyquist = 0.5 / T  # 50 Hz
    with pytest.raises(ConfigError) as e:
        HinfWeights(sensitivity_bandwidth_hz=nyquist).check_period(T)
    assert str(e.value) == "sensitivity_bandwidth_hz: must lie below the Nyquist frequency 50 Hz, found 50.0"
    HinfWeights(sensitivity_bandwidth_hz=float(np.nextafter(nyquist, 0.0))).check_period(T)


# --- design_hinf's refusals ---------------------------------------------------------------------


def test_a_plant_that_is_not_siso_is_refused_by_name():
    two_out = DiscreteSS(A=[[0.9]], B=[[0.1]], C=[[-1.0], [1.0]], D=[[0.0], [0.0]], dt=T)
    with pytest.raises(ConfigError) as e:
        design_hinf(two_out, weights(), saturation=10.0)
    assert str(e.value) == "plant: the plant must be SISO, found 2 outputs and 1 inputs"
    two_in = DiscreteSS(A=[[0.9]], B=[[0.1, 0.2]], C=[[-1.0]], D=[[0.0, 0.0]], dt=T)
    with pytest.raises(ConfigError, match="found 1 outputs and 2 inputs"):
        design_hinf(two_in, weights(), saturation=10.0)


def test_a_pole_at_minus_one_is_refused_and_one_a_micro_away_is_not():
    at = DiscreteSS(A=[[0.5, 0.0], [0.0, -1.0]], B=[[0.1], [0.1]], C=[[-1.0, 1.0]], D=[[0.0]], dt=T)
    with pytest.raises(DesignError, match=r"^the plant has a pole at z = -1, which the bilinear map cannot take$"):
        design_hinf(at, weights(), saturation=10.0)
    near = DiscreteSS(A=[[0.5, 0.0], [0.0, -1.0 + 1e-6]], B=[[0.1], [0.1]], C=[[-1.0, 1.0]], D=[[0.0]], dt=T)
    try:
        design_hinf(near, weights(), saturation=10.0)
    except DesignError as e:  # it may fail, but not for the pole at -1
        assert "pole at z = -1" not in str(e)


# --- the fixed-gain form ------------------------------------------------------------------------


def test_the_fixed_gain_form_is_the_controller_on_z_with_no_command_and_no_antiwindup():
    d = design_hinf(STABLE, weights(control_weight=0.3, disturbance_weight=3.0), saturation=7.0)
    K, f = d.controller, d.form()
    n = K.A.shape[0]
    assert f.order == n and n >= 2  # the plant's state and W_S's
    np.testing.assert_array_equal(f.A_c, K.A)
    np.testing.assert_array_equal(f.B_c, np.column_stack([K.B[:, 0], np.zeros(n)]))
    np.testing.assert_array_equal(f.C_c, K.C[0])
    np.testing.assert_array_equal(f.D_c, [K.D[0, 0], 0.0])
    np.testing.assert_array_equal(f.E_c, np.zeros(n))
    assert f.saturation == 7.0 and f.period == T
    assert not np.shares_memory(f.A_c, K.A) and not np.shares_memory(f.C_c, K.C)


# --- which weight a failure names ---------------------------------------------------------------


def test_a_design_that_succeeds_keeps_its_saturation():
    assert design_hinf_or_explain(STABLE, weights(), saturation=7.0).saturation == 7.0


@pytest.mark.parametrize("steps", [1, 2, 3])
def test_the_weight_is_relaxed_by_the_fewest_steps_that_work(steps):
    # gamma* = sqrt(1 + w_d^2) / 0.3: 3300 at w_d = 1e3, above GAMMA_START = 1e4 from 1e4. Lowering the
    # bandwidth leaves the DC value alone, so the first weight that helps is w_d, after exactly `steps`
    # steps of 0.1; at step 3 sensitivity_low_gain would help too, but comes after w_d.
    wd = 1e3 * 10.0**steps
    with pytest.raises(ConfigError) as e:
        design_hinf_or_explain(STABLE, weights(sensitivity_low_gain=0.3, disturbance_weight=wd), saturation=10.0)
    assert e.value.key == "disturbance_weight"
    assert e.value.message.endswith(f"; relax this weight: {wd:g} fails, 1000 succeeds")
    assert e.value.message.startswith("the H-infinity synthesis failed at every gamma up to 10000")


def test_a_weight_at_one_is_relaxed_like_any_other():
    # w_d = 1: gamma* = sqrt(2) / 1.2e-4 = 1.18e4 fails; w_d = 0.1 gives sqrt(1.01) / 1.2e-4 = 8400.
    with pytest.raises(ConfigError) as e:
        design_hinf_or_explain(STABLE, weights(sensitivity_low_gain=1.2e-4, disturbance_weight=1.0), saturation=10.0)
    assert e.value.key == "disturbance_weight"
    assert e.value.message.endswith("; relax this weight: 1 fails, 0.1 succeeds")


def test_a_zero_disturbance_weight_is_skipped_and_the_next_weights_are_still_tried():
    # w_d = 0 cannot be relaxed by a factor; gamma* = 1 / A = 3.3e4 fails, A x 10 gives 3300.
    with pytest.raises(ConfigError) as e:
        design_hinf_or_explain(STABLE, weights(sensitivity_low_gain=3e-5, disturbance_weight=0.0), saturation=10.0)
    assert e.value.key == "sensitivity_low_gain"
    assert e.value.message.endswith("; relax this weight: 3e-05 fails, 0.0003 succeeds")


def test_a_failure_no_weight_fixes_names_the_bandwidth_with_the_reason():
    at = DiscreteSS(A=[[-1.0]], B=[[0.1]], C=[[-1.0]], D=[[0.0]], dt=T)  # no weight moves a pole at z = -1
    with pytest.raises(ConfigError) as e:
        design_hinf_or_explain(at, weights(disturbance_weight=3.0), saturation=10.0)
    assert e.value.key == "sensitivity_bandwidth_hz"
    assert str(e.value) == ("sensitivity_bandwidth_hz: the plant has a pole at z = -1, which the bilinear map cannot "
                            "take; no single weight relaxed fixes it: lower this first")


def test_a_failed_synthesis_gives_sb10ads_reason_on_one_line():
    # A rate loop (an integrator, a pole at z = 1) with no input disturbance: [A - j w I, B_1; C_2, D_21]
    # loses rank at w = 0 whatever gamma, and sb10ad's reason spans lines with reST markup.
    rate_loop = DiscreteSS(A=[[1.0]], B=[[0.01]], C=[[-1.0]], D=[[0.0]], dt=T)
    with pytest.raises(DesignError) as e:
        design_hinf(rate_loop, weights(control_weight=0.3), saturation=10.0)
    assert str(e.value) == ("the H-infinity synthesis failed at every gamma up to 10000: The matrix | A-j*omega*I B1 | "
                            "| C2 D21 | had not full row rank")
    # gamma* = 1 / A = 3.3e4 > 1e4: sb10ad's "A stabilizing controller cannot be found.", its full stop dropped.
    with pytest.raises(DesignError) as e:
        design_hinf(STABLE, weights(sensitivity_low_gain=3e-5), saturation=10.0)
    assert str(e.value) == "the H-infinity synthesis failed at every gamma up to 10000: A stabilizing controller cannot be found"


# --- the generalized plant against its closed form, on the warped axis ----------------------------


@pytest.mark.parametrize("fb", [0.5, 2.0, 20.0, 45.0])
def test_the_generalized_plant_is_the_problem_of_the_module_docstring_at_the_prewarped_bandwidth(fb):
    # At s = j w_b, w_b = (2/T) tan(pi f_b T), the bilinear map puts z at e^{j 2 pi f_b T}: there
    # W_S = (j / M + 1) / (j + A) exactly, and the plant is P(e^{j 2 pi f_b T}).
    from gimbalstab.design.hinf import generalized_plant, inverse_tustin

    w = weights(sensitivity_bandwidth_hz=fb, sensitivity_low_gain=1e-2, sensitivity_peak=2.5, control_weight=0.3,
                disturbance_weight=3.0)
    G, D22 = generalized_plant(inverse_tustin(STABLE), w, period=T)
    assert G.B.shape == (2, 3) and G.C.shape == (3, 2)
    wb = (2.0 / T) * math.tan(math.pi * fb * T)
    s = 1j * wb
    H = G.C @ np.linalg.solve(s * np.eye(2) - G.A, G.B) + G.D  # [z_1, z_2, y_0] from [n, d, u]
    WS = (1j / 2.5 + 1.0) / (1j + 1e-2)
    z = np.exp(2j * np.pi * fb * T)
    P = -0.1 / (z - 0.9)
    want = np.array([[WS, WS * 3.0 * P, WS * P],
                     [0.0, 0.0, 0.3],
                     [1.0, 3.0 * P, P - D22]])
    # A 2 x 2 solve with entries up to w_b T / (1 - 0.9) ~ 1e2 and |s I - A| >= 1: a few eps times 1e2.
    np.testing.assert_allclose(H, want, rtol=1e-12, atol=1e-12)
    assert D22 == pytest.approx(-0.1 / (-1.0 - 0.9), rel=1e-12)  # the feedthrough is P at s = inf, z = -1


def test_riccati_rcond_is_the_smaller_of_sb10ads_two_estimates_at_gamma():
    # sb10ad's rcond[2] and rcond[3] estimate the X and Y Riccati equations' reciprocal conditions. With a
    # prohibitive rho the X equation is the worse one (4e-4 against 6e-2 here), with the defaults Y is.
    import slycot

    from gimbalstab.design.hinf import generalized_plant, inverse_tustin

    for w in (weights(sensitivity_low_gain=0.1, disturbance_weight=3.0), weights(control_weight=0.3, disturbance_weight=3.0)):
        d = design_hinf(STABLE, w, saturation=10.0)
        G, _ = generalized_plant(inverse_tustin(STABLE), w, period=T)
        n, m = G.B.shape
        rcond = slycot.sb10ad(n, m, G.C.shape[0], 1, 1, d.gamma, G.A, G.B, G.C, G.D, job=4)[9]
        assert d.riccati_rcond == min(rcond[2], rcond[3])


def test_a_controller_whose_feedthrough_cancels_the_plants_is_a_named_design_error():
    # At a vanishing control weight sb10ad's K_0 has D_k = -1 / D_22 exactly on this plant, so the loop
    # K = K_0 (1 + D_22 K_0)^-1 is not well posed: a DesignError (which design_hinf_or_explain explains), not a
    # ZeroDivisionError's traceback.
    with pytest.raises(DesignError, match=r"not well posed"):
        design_hinf(STABLE, weights(control_weight=1e-10), saturation=10.0)


# --- the synthesis's gamma floor, and the checks on the controller it returns ------------------


def test_an_optimal_gamma_below_the_scans_end_is_reported_at_the_last_bisection_step():
    # gamma* = 1 / A = 1e-3 here, below GAMMA_LEAST. The scan ends at GAMMA_START / 4^9 (its
    # last step above GAMMA_LEAST) and the bisection below it reaches down to a quarter of
    # that, so the gamma reported is that quarter, to GAMMA_TOLERANCE: the synthesis does not
    # resolve a gamma smaller than GAMMA_START / 4^10 (about 0.0095).
    d = design_hinf(STABLE, weights(sensitivity_low_gain=1e3, sensitivity_peak=1e4), saturation=10.0)
    floor = GAMMA_START * 0.25**10
    assert GAMMA_START * 0.25**9 > GAMMA_LEAST > floor
    assert floor <= d.gamma <= floor * (1.0 + GAMMA_TOLERANCE)


def _with_controller(monkeypatch, Ak, Bk, Ck, Dk):  # type: ignore[no-untyped-def]
    """design_hinf's synthesis replaced by one that returns this continuous-time controller K_0."""
    result = (1.0, 0.5, np.atleast_2d(Ak), np.atleast_2d(Bk), np.atleast_2d(Ck), np.atleast_2d(Dk))
    monkeypatch.setattr(hinf, "_synthesise", lambda P: result)


def _d22() -> float:
    return generalized_plant(inverse_tustin(STABLE), weights(), period=T)[1]


@pytest.mark.parametrize(("residual", "refused"), [(1.5e-12, True), (2.5e-12, False)])
def test_the_feedthrough_check_refuses_1_plus_d22_k0_within_rounding_of_zero(monkeypatch, residual, refused):
    # The threshold is 1e-12 (1 + |D_22 K_0|), which is 2e-12 with D_22 K_0 = -1 + residual.
    d22 = _d22()
    assert d22 != 0.0
    dk = -(1.0 - residual) / d22
    _with_controller(monkeypatch, [[-1.0]], [[0.0]], [[0.0]], [[dk]])
    message = ("the H-infinity controller's feedthrough cancels the plant's (1 + D_22 K_0 = 0): the loop is not well "
               "posed at these weights")
    try:
        design_hinf(STABLE, weights(), saturation=10.0)
    except DesignError as e:
        assert (str(e) == message) is refused, str(e)
    else:
        assert not refused


def test_a_controller_pole_at_s_2_over_t_is_a_named_design_error(monkeypatch):
    # I - A T / 2 is singular: the bilinear map's inverse does not exist.
    _with_controller(monkeypatch, [[2.0 / T]], [[0.0]], [[0.0]], [[0.0]])
    with pytest.raises(DesignError) as e:
        design_hinf(STABLE, weights(), saturation=10.0)
    assert str(e.value) == "the H-infinity controller has a pole at s = 2/T, which the bilinear map cannot take back"


@pytest.mark.parametrize(("pole", "radius"), [(0.0, "1"), (0.4 / T, "1.5")])
def test_a_controller_that_does_not_stabilise_the_sampled_plant_is_refused_with_its_radius(monkeypatch, pole, radius):
    # A controller mode that the loop cannot see (B_k = 0, C_k = 0) at s = a maps to
    # z = (1 + a T / 2) / (1 - a T / 2): exactly 1 at a = 0, 1.5 at a = 0.4 / T.
    _with_controller(monkeypatch, [[pole]], [[0.0]], [[0.0]], [[0.0]])
    with pytest.raises(DesignError) as e:
        design_hinf(STABLE, weights(), saturation=10.0)
    assert str(e.value) == (f"the H-infinity controller does not stabilise the sampled plant (closed-loop pole radius "
                            f"{radius}): the synthesis is numerically unreliable at these weights")


def test_a_stable_controller_from_the_synthesis_is_kept(monkeypatch):
    _with_controller(monkeypatch, [[-1.0]], [[0.0]], [[0.0]], [[0.0]])
    d = design_hinf(STABLE, weights(), saturation=10.0)
    assert d.gamma == 1.0 and d.riccati_rcond == 0.5
