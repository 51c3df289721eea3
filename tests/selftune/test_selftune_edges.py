"""The self-tuner's edges: the supervisor's return and log, the estimator's checks, change detector and peak, the schedule's interpolation and range checks."""

from __future__ import annotations

import dataclasses
import math
import re

import numpy as np
import pytest

from gimbalstab.errors import ConfigError
from gimbalstab.selftune import ModeFrequencyEstimator, SelfTuneSpec, Supervisor, SupervisorSpec
from gimbalstab.selftune.schedule import _lerp, check_range
from gimbalstab.selftune.supervisor import Switch

T = 0.0025
GOOD = {"spread_hz": 0.5, "excitation": 1.0, "innovation": 1.0, "reference_innovation": 1.0}


def _sup(schedule, **spec) -> Supervisor:
    return Supervisor(SupervisorSpec(**spec), schedule=schedule, period=T)


# --- supervisor ---------------------------------------------------------------------------------------------


def test_after_a_fallback_the_return_waits_the_whole_return_time_again(narrow_schedule):
    # return_time = 0.05 s = 20 samples of T: the scheduled LQG acts at the 20th trusted sample, the first
    # time from the start and again after a fallback (the trust counted before the fallback is forgotten)
    sup = _sup(narrow_schedule, return_time=0.05)
    first = [sup.update(estimate_hz=166.0, **GOOD) for _ in range(20)]
    assert first == ["fallback"] * 19 + ["scheduled"]
    assert sup.update(estimate_hz=166.0, **{**GOOD, "spread_hz": 5.0}) == "fallback"  # sample 20
    again = [sup.update(estimate_hz=166.0, **GOOD) for _ in range(20)]  # samples 21 to 40
    assert again == ["fallback"] * 19 + ["scheduled"]
    assert [(w.to, w.time) for w in sup.switches] == [("scheduled", pytest.approx(19 * T, rel=1e-12)),
                                                      ("fallback", pytest.approx(20 * T, rel=1e-12)),
                                                      ("scheduled", pytest.approx(40 * T, rel=1e-12))]


def test_a_switch_logs_the_scheduled_frequency(narrow_schedule):
    # with a rate limit no step reaches, the scheduled frequency is the (clamped) estimate at once
    sup = _sup(narrow_schedule, rate_limit=1e6, return_time=T)
    assert sup.update(estimate_hz=158.0, **GOOD) == "scheduled"
    assert sup.update(estimate_hz=170.0, **{**GOOD, "excitation": 0.0}) == "fallback"
    assert [(w.to, w.frequency_hz) for w in sup.switches] == [("scheduled", 158.0), ("fallback", 170.0)]


def test_a_switch_writes_its_four_fields_by_their_names():
    # the report's JSON of a self-tuning run lists its switches by these names (docs/selftune.md)
    w = Switch(time=0.25, to="fallback", reason="spread 5 Hz", frequency_hz=158.0)
    assert w.to_dict() == {"time": 0.25, "to": "fallback", "reason": "spread 5 Hz", "frequency_hz": 158.0}
    assert Switch(**w.to_dict()) == w


@pytest.mark.parametrize("innovation", [0.0, 1.0])
def test_no_reference_innovation_yet_leaves_the_ratio_at_one(narrow_schedule, innovation):
    # until the bank's best filter has had any innovation there is nothing to compare with: the ratio is 1
    # (as good as the best model), not 0 / 0 or x / 0
    sup = _sup(narrow_schedule, return_time=T)
    mode = sup.update(estimate_hz=166.0, **{**GOOD, "innovation": innovation, "reference_innovation": 0.0})
    assert sup.innovation_ratio == 1.0 and mode == "scheduled"


def test_the_watchdog_forgets_over_the_return_time(narrow_schedule):
    # lambda = exp(-T / return_time): 40 samples of an innovation twice the reference's (1 V against 0.5 V),
    # then 40 equal ones; from zero power, P = lam^40 (1 - lam^40) 1 + (1 - lam^40) 0.25 and
    # R = (1 - lam^80) 0.25, in V^2
    sup = _sup(narrow_schedule, return_time=0.05)
    lam = math.exp(-T / 0.05)
    for innovation in [1.0] * 40 + [0.5] * 40:
        sup.update(estimate_hz=166.0, **{**GOOD, "innovation": innovation, "reference_innovation": 0.5})
    a = lam ** 40
    assert sup.innovation_ratio == pytest.approx((a * (1 - a) * 1.0 + (1 - a) * 0.25) / ((1 - a * a) * 0.25), rel=1e-12)


@pytest.mark.parametrize(("ratio", "trusted"), [(2.0, True), (float(np.nextafter(2.0, 3.0)), False)])
def test_the_innovation_check_at_its_limit(narrow_schedule, ratio, trusted):
    sup = _sup(narrow_schedule, innovation_limit=2.0)
    sup.innovation_ratio = ratio
    reason = sup.distrust(estimate_hz=166.0, spread_hz=0.5, excitation=1.0)
    assert reason == ("" if trusted else "innovation 2 x the best model's")


def test_a_new_or_reset_supervisor_rates_the_scheduled_lqg_as_good_as_the_best_model(narrow_schedule):
    # innovation ratio 1 before any sample: trusted even by a limit just above 1
    sup = _sup(narrow_schedule, innovation_limit=1.01)
    assert sup.innovation_ratio == 1.0 and sup.distrust(estimate_hz=166.0, spread_hz=0.5, excitation=1.0) == ""
    sup.update(estimate_hz=166.0, **{**GOOD, "innovation": 5.0})
    sup.reset()
    assert sup.innovation_ratio == 1.0 and sup.distrust(estimate_hz=166.0, spread_hz=0.5, excitation=1.0) == ""


@pytest.mark.parametrize("inside", [True, False])
def test_settled_means_within_the_tolerance_inclusive(narrow_schedule, inside):
    # one rate-limited step from 166 Hz towards 160 Hz leaves d = |160 - f| Hz; the tolerance is d (settled:
    # with return_time = T the scheduled LQG acts at once) or one ulp below it (not settled)
    sup = _sup(narrow_schedule, rate_limit=2000.0, return_time=T)
    d = abs(160.0 - (166.0 - sup.step_limit))
    assert 0.5 < d < 1.5
    sup = _sup(narrow_schedule, rate_limit=2000.0, return_time=T, settle_tolerance=d if inside else np.nextafter(d, 0.0))
    assert sup.update(estimate_hz=160.0, **GOOD) == ("scheduled" if inside else "fallback")


def test_the_return_threshold_is_reached_inclusive(narrow_schedule):
    # a return time whose threshold (return_time - 1e-12 s, for rounding) is one sample T exactly: the
    # scheduled LQG acts at the first trusted sample, when trusted_for = T equals the threshold
    r = T + 1e-12
    while r - 1e-12 != T:
        r = np.nextafter(r, math.inf if r - 1e-12 < T else 0.0)
    sup = _sup(narrow_schedule, return_time=float(r))
    assert sup.return_threshold == T
    assert sup.update(estimate_hz=166.0, **GOOD) == "scheduled"


# --- estimator ----------------------------------------------------------------------------------------------


@pytest.mark.parametrize("key", ["forgetting_factor", "change_forgetting_factor"])
@pytest.mark.parametrize("bad", [0.0, -0.5, 1.0 + 1e-12, math.nan, "0.9", None])
def test_a_forgetting_factor_outside_0_1_is_refused_naming_its_key(narrow_schedule, key, bad):
    args = {"forgetting_factor": 0.999, key: bad}
    with pytest.raises(ConfigError, match=rf"^{key}: must lie in \(0, 1\], found {re.escape(repr(bad))}$"):
        ModeFrequencyEstimator(narrow_schedule, **args)


@pytest.mark.parametrize("lam", [1.0, 1e-9, 1])
def test_forgetting_factors_at_the_ends_of_0_1_are_taken(narrow_schedule, lam):
    est = ModeFrequencyEstimator(narrow_schedule, forgetting_factor=lam, change_forgetting_factor=lam)
    assert est.lam == lam and est.lam_fast == lam and isinstance(est.lam, float)


def test_a_delayed_schedule_is_refused_naming_the_delay(narrow_schedule):
    d = narrow_schedule.designs[-1]
    delayed = dataclasses.replace(d, plant=dataclasses.replace(d.plant, B1=np.ones_like(d.plant.B0)))
    with pytest.raises(ConfigError, match=r"^sampling\.delay: the bank's filters model no computation delay"):
        ModeFrequencyEstimator(dataclasses.replace(narrow_schedule, designs=(*narrow_schedule.designs[:-1], delayed)),
                               forgetting_factor=0.9)


def _run(est: ModeFrequencyEstimator, n: int, seed: int) -> list[tuple[float, float]]:
    rng = np.random.default_rng(seed)
    out = []
    for z, cmd, u in rng.normal(0.0, 1e-2, (n, 3)):
        out.append((est.step(z, cmd, u), est.spread_hz))
    return out


def test_a_reset_estimator_gives_the_numbers_of_a_new_one(narrow_schedule):
    # same data after reset(): the same estimates, spreads, states, likelihoods and excitation, bit for bit
    kw = dict(forgetting_factor=0.99, change_forgetting_factor=0.9, change_threshold=0.5)
    used = ModeFrequencyEstimator(narrow_schedule, **kw)
    _run(used, 50, seed=1)
    used.reset()
    assert (used.estimate_hz, used.spread_hz, used.k, used.changes) == (166.0, math.inf, 0, [])
    assert used.excitation == 0.0 and used.u_prev == 0.0 and not used.innovations.any()
    fresh = ModeFrequencyEstimator(narrow_schedule, **kw)
    assert _run(used, 50, seed=2) == _run(fresh, 50, seed=2)
    for name in ("x_hat", "L", "F"):
        np.testing.assert_array_equal(getattr(used, name), getattr(fresh, name))
    assert used.excitation == fresh.excitation and used.changes == fresh.changes and used.k == fresh.k == 50


def test_the_best_innovation_is_the_most_likely_filters(narrow_schedule):
    est = ModeFrequencyEstimator(narrow_schedule, forgetting_factor=0.99)
    est.innovations = np.array([1.0, 2.0, 3.0, 4.0, 5.0])
    est.L = np.array([-3.0, -2.0, -4.0, -1.0, -5.0])
    assert est.best_innovation == 4.0


def _one_quiet_step(est: ModeFrequencyEstimator) -> tuple[np.ndarray, np.ndarray]:
    """(L, F) after one step with zero states and signals: nu = 0 and each score is -log(S_i) / 2."""
    score = -0.5 * (0.0 / est.S + est.log_S)
    return est.lam * est.L + score, est.lam_fast * est.F + score


@pytest.mark.parametrize("above", [False, True])
def test_the_change_detector_restarts_the_likelihoods_only_above_its_threshold(narrow_schedule, above):
    # the slow memory prefers the second design, the fast one the highest by about 0.9 x 10 nats (the scores
    # of the designs differ by a fraction of a nat): the threshold is put at that lead exactly (no restart:
    # the test is strict) or one ulp below it (restart). The lead is over F at the slow memory's choice,
    # not over F's least (at the first design: 0.9 x 20 nats).
    L0, F0 = np.array([-2.0, 0.0, -1.0, -3.0, -4.0]), np.array([-20.0, -10.0, -5.0, -1.0, 0.0])
    L1, F1 = _one_quiet_step(_with(narrow_schedule, L0, F0, threshold=0.0))
    assert int(np.argmax(L1)) == 1
    lead = float(F1.max() - F1[1])
    assert 8.0 < lead < 10.0
    est = _with(narrow_schedule, L0, F0, threshold=np.nextafter(lead, -math.inf) if above else lead)
    est.k = 7
    est.step(0.0, 0.0, 0.0)
    assert est.changes == ([7] if above else []) and est.k == 8
    np.testing.assert_array_equal(est.L, F1 if above else L1)
    np.testing.assert_array_equal(est.F, F1)
    g = narrow_schedule.grid_hz  # restarted, L prefers the highest design; else still the second
    assert est.estimate_hz >= (g[-2] + g[-1]) / 2 if above else abs(est.estimate_hz - g[1]) <= g[1] - g[0]


def _with(schedule, L: np.ndarray, F: np.ndarray, *, threshold: float) -> ModeFrequencyEstimator:
    est = ModeFrequencyEstimator(schedule, forgetting_factor=0.99, change_forgetting_factor=0.9,
                                 change_threshold=threshold)
    est.L, est.F = L.copy(), F.copy()
    return est


# The parabola on a grid of unequal steps: a quadratic likelihood -(f - peak)^2 / (2 sigma^2) is its own
# parabola, so its peak and sigma come back exactly (to roundoff: 1e-9 of a 150-180 Hz grid, the
# divided differences cancel about 5 digits of L ~ 10), whichever neighbours are taken.
UNEVEN = np.array([150.0, 155.0, 163.0, 170.0, 182.0])


@pytest.mark.parametrize(("peak", "sigma"), [(158.2, 2.5), (153.0, 4.0), (166.5, 3.0), (171.0, 6.0), (176.0, 1.5)])
def test_the_peak_and_spread_on_an_uneven_grid(narrow_schedule, peak, sigma):
    est = ModeFrequencyEstimator(narrow_schedule, forgetting_factor=1.0)
    est.grid = UNEVEN
    est.L = -0.5 * (UNEVEN - peak) ** 2 / sigma ** 2
    est._refine()
    assert est.estimate_hz == pytest.approx(peak, abs=1e-9) and est.spread_hz == pytest.approx(sigma, rel=1e-9)


@pytest.mark.parametrize(("peak", "end"), [(147.0, 150.0), (185.0, 182.0)])
def test_a_peak_beyond_the_grid_stops_at_its_end(narrow_schedule, peak, end):
    # the best design is an end one: the estimate is that end, its spread still the curvature's
    est = ModeFrequencyEstimator(narrow_schedule, forgetting_factor=1.0)
    est.grid = UNEVEN
    est.L = -0.5 * (UNEVEN - peak) ** 2 / 3.0 ** 2
    est._refine()
    assert est.estimate_hz == end and est.spread_hz == pytest.approx(3.0, rel=1e-9)


@pytest.mark.parametrize(("L", "peak"), [
    ([-1.0, 0.0, -1.0, -10.0, -20.0], 158.0),  # the best and its two neighbours, not the next three
    ([-20.0, -10.0, -1.0, 0.0, -1.0], 174.0),
])
def test_the_parabola_is_through_the_best_and_its_two_neighbours(narrow_schedule, L, peak):
    # on the even 8 Hz grid: slopes +-1/8 per Hz, so L'' = 2 (-1/8 - 1/8) / 16 = -1/32 and the spread is sqrt(32)
    est = ModeFrequencyEstimator(narrow_schedule, forgetting_factor=1.0)
    est.L = np.array(L)
    est._refine()
    assert est.estimate_hz == peak and est.spread_hz == pytest.approx(math.sqrt(32.0), rel=1e-12)


def test_the_first_innovation_is_the_error_of_eq_3(narrow_schedule):
    # from x_hat = 0 and u = 0, x_bar = 0: nu = z - 10 cmd for every filter, then x_hat = K nu (eq. 10)
    est = ModeFrequencyEstimator(narrow_schedule, forgetting_factor=0.99)
    est.step(0.3, 0.02, 0.0)
    nu = 0.3 - 10.0 * 0.02
    np.testing.assert_allclose(est.innovations, np.full(5, nu), rtol=1e-15)
    np.testing.assert_allclose(est.x_hat, est.K * nu, rtol=1e-15)


def test_the_excitation_is_the_forgotten_mean_square_of_the_controls_change(narrow_schedule):
    # u_{k-1} = 1, 1, 3 after u = 0 before the first sample: changes 1, 0, 2
    lam = 0.9
    est = ModeFrequencyEstimator(narrow_schedule, forgetting_factor=lam)
    for u in (1.0, 1.0, 3.0):
        est.step(0.0, 0.0, u)
    assert est.excitation == pytest.approx((1 - lam) * (lam ** 2 * 1.0 + lam * 0.0 + 4.0), rel=1e-14)


@pytest.mark.parametrize(("L", "expected"), [
    ([0.0, 0.0, 0.0, 0.0, 0.0], 150.0),  # flat: the first design (no data yet)
    ([0.0, 1.0, 2.0, 3.0, 4.0], 182.0),  # a straight line on the even grid: its highest end
    ([1e-3, 0.0, 0.0, 0.0, 0.0], 150.0),  # convex at an end
])
def test_a_likelihood_without_curvature_gives_its_best_design_and_no_spread(narrow_schedule, L, expected):
    est = ModeFrequencyEstimator(narrow_schedule, forgetting_factor=1.0)  # 150 to 182 Hz in steps of 8
    est.L = np.array(L)
    est._refine()
    assert est.estimate_hz == expected and est.spread_hz == math.inf


# --- schedule -----------------------------------------------------------------------------------------------


def test_the_innovation_variance_is_the_one_the_kalman_gain_divides_by(narrow_schedule):
    # current-form filter, eq. (10): K = P C' / S with S = C P C' + R_d, so S = C P C' / (C K) as well
    S = narrow_schedule.innovation_variances
    assert S.shape == (5,)
    for d, s in zip(narrow_schedule.designs, S):
        np.testing.assert_allclose(d.K, d.P @ d.plant.C / s, rtol=1e-9)  # the Riccati solution's own residual
        assert s == pytest.approx(d.plant.C @ d.P @ d.plant.C / (d.plant.C @ d.K), rel=1e-9)


@pytest.mark.parametrize("t", [0.0, 0.25, 1.0])
def test_an_interpolated_design_is_the_weighted_mean_of_every_matrix(narrow_schedule, t):
    a, b = narrow_schedule.designs[0], narrow_schedule.designs[1]
    f = float((1 - t) * narrow_schedule.grid_hz[0] + t * narrow_schedule.grid_hz[1])
    d = narrow_schedule.design_at(f)
    for name in ("K", "P", "G", "S", "regulator_gain"):
        np.testing.assert_allclose(getattr(d, name), (1 - t) * getattr(a, name) + t * getattr(b, name),
                                   rtol=1e-12, atol=1e-12 * np.max(np.abs(getattr(a, name))))
    for name in ("Ad", "B0", "C"):
        np.testing.assert_allclose(getattr(d.plant, name), (1 - t) * getattr(a.plant, name) + t * getattr(b.plant, name),
                                   rtol=1e-12, atol=1e-15)
    assert d.command_gain == pytest.approx((1 - t) * a.command_gain + t * b.command_gain, rel=1e-12)
    # what is the same at both designs stays what it is
    assert (d.error_gain, d.saturation, d.plant.delayed) == (a.error_gain, a.saturation, a.plant.delayed)
    if t in (0.0, 1.0):  # at a grid point the design is that design's
        np.testing.assert_array_equal(d.K, (a if t == 0.0 else b).K)


def test_the_last_grid_point_is_the_last_design(narrow_schedule):
    np.testing.assert_array_equal(narrow_schedule.design_at(182.0).K, narrow_schedule.designs[-1].K)
    np.testing.assert_array_equal(narrow_schedule.design_at(158.0).G, narrow_schedule.designs[1].G)


def test_a_mode_the_gimbal_lacks_is_refused(brassboard):
    n = len(brassboard.gimbal.modes)
    spec = SelfTuneSpec(frequency_range_hz=(150.0, 182.0), grid_points=5, mode=n)
    with pytest.raises(ConfigError, match=rf"^selftune\.mode: the gimbal has {n} modes \(indices 0\.\.{n - 1}\), found {n}$"):
        check_range(brassboard, spec)


@pytest.mark.parametrize("lo_hi", [(166.0, 180.0), (150.0, 166.0), (150.0, 199.9)])
def test_a_range_with_the_nominal_at_an_end_or_just_below_nyquist_is_taken(brassboard, lo_hi):
    assert check_range(brassboard, SelfTuneSpec(frequency_range_hz=lo_hi, grid_points=3)) == 166.0


@pytest.mark.parametrize("lo_hi", [(166.0 + 1e-9, 180.0), (150.0, 166.0 - 1e-9)])
def test_a_range_just_missing_the_nominal_is_refused(brassboard, lo_hi):
    with pytest.raises(ConfigError, match=r"^selftune\.frequency_range_hz: must contain the nominal "
                                          r"gimbal\.modes\[0\]\.frequency_hz = 166 Hz, found \[1"):
        check_range(brassboard, SelfTuneSpec(frequency_range_hz=lo_hi, grid_points=3))


def test_a_range_ending_at_nyquist_is_refused(brassboard):
    with pytest.raises(ConfigError, match=r"^selftune\.frequency_range_hz: must stay below the Nyquist frequency "
                                          r"200 Hz, found \[150, 200\]$"):
        check_range(brassboard, SelfTuneSpec(frequency_range_hz=(150.0, 200.0), grid_points=3))


def test_lerp_interpolates_only_numbers_that_differ():
    assert _lerp(1.0, 3.0, 0.25) == 1.5 and _lerp(2.0, 2.0, 0.3) == 2.0
    assert _lerp("a", "b", 0.5) == "a" and _lerp(True, False, 0.5) is True and _lerp(4, 8, 0.5) == 4
    np.testing.assert_array_equal(_lerp(np.array([0.0, 4.0]), np.array([4.0, 0.0]), 0.25), [1.0, 3.0])
