"""The tuner's verdicts at their edges: seed runs, the weight box, the margin slack, margin-tight coordinates."""

from __future__ import annotations

import json
import math
from types import SimpleNamespace

import numpy as np
import pytest

from gimbalstab.analysis.margins import MarginDemand
from gimbalstab.errors import ConfigError, DesignError
from gimbalstab.tuning.evaluate import SeedEvaluation
from gimbalstab.tuning.lqg_space import LQGSearchBox
from gimbalstab.tuning.pattern import pattern_search
from gimbalstab.tuning.tight import SLACK_TOLERANCE, TightObjective, least_feasible, margin_slack, tight_multistart
from tests._helpers import load

# ---------------------------------------------------------------- the test seeds' summary


def test_the_seed_summary_is_the_design_files_test_table() -> None:
    # `gimbalstab tune` writes this dict as the design file's made.test: every key, plain floats
    # and ints. rms = 1, 2, 3 mrad/s: mean 2, sample std exactly 1 (ddof = 1), range [1, 3].
    ev = SeedEvaluation(seeds=(101, 102, 103), rms=np.array([2e-3, 1e-3, 3e-3]), duration=4.0)
    d = ev.to_dict()
    assert d == {
        "seeds": [101, 102, 103],
        "los_rate_rms": [2e-3, 1e-3, 3e-3],
        "mean": pytest.approx(2e-3, rel=1e-15),
        "std": pytest.approx(1e-3, rel=1e-15),
        "min": 1e-3,
        "max": 3e-3,
        "duration": 4.0,
    }
    assert all(type(x) is float for x in d["los_rate_rms"]) and type(d["min"]) is float and type(d["max"]) is float
    assert json.loads(json.dumps(d))["seeds"] == [101, 102, 103]


def test_one_seed_has_no_spread() -> None:
    d = SeedEvaluation(seeds=(7,), rms=np.array([5e-4]), duration=2.0).to_dict()
    assert d["std"] == 0.0 and d["mean"] == d["min"] == d["max"] == 5e-4


def _pi_form(period: float = 0.0025):
    from gimbalstab.design import pi_notch_fixed_gain
    from gimbalstab.design.pi_notch import Notch, PINotchSpec

    return pi_notch_fixed_gain(PINotchSpec(kp=3.0, integral_corner_hz=8.0, period=period, saturation=10.0,
                                           notches=(Notch(frequency_hz=166.0, radius=0.99),)))


def test_a_run_must_outlast_the_discard() -> None:
    # simulation.discard = 0.5 s: a 0.5 s run has no samples to measure, a named error before any
    # simulation; one sample longer is measured.
    from gimbalstab.sim import sampled_plant
    from gimbalstab.tuning.evaluate import los_rate_rms

    s = load({"simulation": {"duration": 1.0}})
    plant = sampled_plant(s)
    with pytest.raises(ConfigError, match=r"^duration: must be longer than simulation\.discard = 0\.5 s, found 0\.5$"):
        los_rate_rms(_pi_form(), scenario=s, plant=plant, seed=3, duration=0.5)
    assert math.isfinite(los_rate_rms(_pi_form(), scenario=s, plant=plant, seed=3, duration=0.5 + 2 * 0.0025))


def test_the_evaluation_is_the_seeds_runs_bit_for_bit() -> None:
    # Same seed, same numbers (the house rule): each entry is los_rate_rms of its own seed; the
    # run length defaults to simulation.duration.
    from gimbalstab.sim import sampled_plant
    from gimbalstab.tuning.evaluate import evaluate_seeds, los_rate_rms

    s = load({"simulation": {"duration": 0.75}})
    form = _pi_form()
    ev = evaluate_seeds(form, scenario=s, seeds=(21, 22))
    assert ev.seeds == (21, 22) and ev.duration == 0.75
    plant = sampled_plant(s)
    assert list(ev.rms) == [los_rate_rms(form, scenario=s, plant=plant, seed=k, duration=0.75) for k in (21, 22)]
    assert ev.rms[0] != ev.rms[1]
    short = evaluate_seeds(form, scenario=s, seeds=(22,), duration=0.6)  # a given duration wins
    assert short.duration == 0.6
    assert list(short.rms) == [los_rate_rms(form, scenario=s, plant=plant, seed=22, duration=0.6)]
    with pytest.raises(ConfigError, match=r"^seeds: need at least one test seed$"):
        evaluate_seeds(form, scenario=s, seeds=())


def test_a_diverging_loop_scores_inf() -> None:
    # u = 1000 z with no saturation to speak of (1e300 V): the loop leaves the finite range
    # within the run, and its score is inf (the tuner's "infeasible"), not a NaN.
    from gimbalstab.design.fixed_gain import FixedGainForm
    from gimbalstab.sim import sampled_plant
    from gimbalstab.tuning.evaluate import los_rate_rms

    s = load({"simulation": {"duration": 0.75}})
    form = FixedGainForm(A_c=np.zeros((1, 1)), B_c=np.zeros((1, 2)), C_c=np.zeros(1), D_c=np.array([1e3, 0.0]),
                         E_c=np.zeros(1), saturation=1e300, period=0.0025)
    assert los_rate_rms(form, scenario=s, plant=sampled_plant(s), seed=1, duration=0.75) == math.inf


def test_margin_limits_are_checked_on_construction() -> None:
    from gimbalstab.tuning.evaluate import MarginLimits

    assert MarginLimits().demand == MarginDemand(gain_margin_db=6.0, phase_margin_deg=40.0)
    with pytest.raises(ConfigError, match=r"^min_gain_margin_db: must be a finite number >= 0 dB"):
        MarginLimits(min_gain_margin_db=-1.0)
    with pytest.raises(ConfigError, match=r"^min_phase_margin_deg: must lie in \[0, 180\) deg"):
        MarginLimits(min_phase_margin_deg=180.0)


# ---------------------------------------------------------------- the weight box


def test_a_range_with_low_equal_to_high_holds_the_weight_fixed() -> None:
    # low == high is allowed (documented: it holds the weight fixed), in log w and in log(1 + w);
    # high one ulp below low is refused, naming the weight.
    box = LQGSearchBox(control_weight=(1e-5, 1e-5), input_noise_psd=(0.0, 0.0))
    assert box.lower[0] == box.upper[0] == math.log(1e-5)
    assert box.lower[2] == box.upper[2] == 0.0
    below = np.nextafter(1e-5, 0.0)
    with pytest.raises(ConfigError, match=r"^control_weight: must be \(low, high\) with a positive number <= low <= high"):
        LQGSearchBox(control_weight=(1e-5, below))
    with pytest.raises(ConfigError, match=r"^input_noise_psd: must be \(low, high\) with 0 <= low <= high"):
        LQGSearchBox(input_noise_psd=(5e-324, 0.0))


# ---------------------------------------------------------------- the margin slack


def _margins(*, upper: float, lower: float, pm: float, stable: bool = True) -> SimpleNamespace:
    """The four fields of a LoopMargins that the slack reads."""
    return SimpleNamespace(stable=stable, gain_margin_upper_db=upper, gain_margin_lower_db=lower, phase_margin_deg=pm)


@pytest.mark.parametrize(("upper", "lower", "pm", "slack"), [
    (10.0, -7.0, 45.0, 1.0),  # the lower gain margin binds: 7 - 6 dB
    (6.5, -20.0, 60.0, 0.5),  # the upper one: 6.5 - 6 dB
    (20.0, -20.0, 41.0, 1.0),  # the phase margin: 41 - 40 deg
    (5.0, -20.0, 60.0, -1.0),  # missed by 1 dB
])
def test_the_slack_is_the_least_margin_over_its_demand(upper, lower, pm, slack) -> None:
    demand = MarginDemand(gain_margin_db=6.0, phase_margin_deg=40.0)
    assert margin_slack(_margins(upper=upper, lower=lower, pm=pm), demand) == slack  # binary-exact differences


def test_no_design_or_an_unstable_loop_has_no_slack() -> None:
    demand = MarginDemand(gain_margin_db=6.0, phase_margin_deg=40.0)
    assert margin_slack(None, demand) == -math.inf
    assert margin_slack(_margins(upper=math.nan, lower=math.nan, pm=90.0, stable=False), demand) == -math.inf


# ---------------------------------------------------------------- the root finder's walk, as documented


class _Counted:
    """A slack that records where it is evaluated and refuses to be called without end."""

    def __init__(self, f) -> None:
        self.f, self.calls = f, []

    def __call__(self, u: float) -> float:
        self.calls.append(u)
        if len(self.calls) > 200:
            raise RuntimeError("least_feasible does not stop")
        return self.f(u)


@pytest.mark.parametrize("slope", [None, 0.0])  # a slope guess of 0 is no guess
def test_the_walk_up_doubles_its_step_and_the_secant_lands_on_a_linear_root(slope) -> None:
    # slack = u - 1/2 from u0 = 0 (everything binary exact): steps of 1/4, 1/2 bracket the root in
    # [1/4, 3/4]; regula falsi on a line lands on it, u = 1/2, slack 0; the bracket's slope is 1.
    s = _Counted(lambda u: u - 0.5)
    assert least_feasible(s, 0.0, lo=-4.0, hi=4.0, slope=slope) == (0.5, 1.0)
    assert s.calls == [0.0, 0.25, 0.75, 0.5]


def test_the_walk_down_doubles_its_step_too() -> None:
    s = _Counted(lambda u: u - 0.5)
    assert least_feasible(s, 1.0, lo=-4.0, hi=4.0) == (0.5, 1.0)
    assert s.calls == [1.0, 0.75, 0.25, 0.5]


def test_a_start_on_the_root_is_the_answer() -> None:
    # The usual call: the start is the last boundary, where the slack is 0. With a slope guess the
    # step down is 1e-4 (1.25 |s0| / slope = 0, plus the floor); the bracket's slope is the line's, 2,
    # to the rounding of 2 (u - 1/2) at u = 0.4999 over a 1e-4 bracket (eps / 1e-4 = 2e-12).
    s = _Counted(lambda u: 2.0 * (u - 0.5))
    u, k = least_feasible(s, 0.5, lo=-4.0, hi=4.0, slope=2.0)
    assert u == 0.5 and k == pytest.approx(2.0, rel=1e-10)
    assert s.calls == [0.5, pytest.approx(0.4999, abs=1e-15)]


@pytest.mark.parametrize(("line", "guess"), [(2.0, 2.0), (2.0, 4.0), (0.5, 0.5)])
def test_a_slope_guess_puts_the_first_step_a_quarter_past_the_root(line, guess) -> None:
    # slack = line (u - 1) from u0 = 0: s0 = -line. The first step is 1.25 |s0| / guess + 1e-4:
    # 1.2501 with the true slope (past the root at 1: bracketed at once), 0.6251 with a guess
    # twice too steep (short of it: the step doubles). Either way the returned slope is the
    # line's, not the guess (to the rounding of the bracket's ends over its width, < 1e-12).
    s = _Counted(lambda u: line * (u - 1.0))
    u, k = least_feasible(s, 0.0, lo=-8.0, hi=8.0, slope=guess)
    assert s.calls[1] == pytest.approx(1.25 * line / guess + 1e-4, rel=1e-15)
    assert u is not None and 0.0 <= s.f(u) < SLACK_TOLERANCE
    assert k == pytest.approx(line, rel=1e-10)
    # with the true slope: the start, the bracket, the secant on the root, and at most one more
    # should rounding put the secant a hair on the infeasible side
    assert len(s.calls) <= (4 if guess == line else 5)


def _illinois(f, u0: float, *, step: float = 0.25, tol: float = SLACK_TOLERANCE) -> list[float]:
    """The textbook method, for a start below the root: steps that double from ``step`` until
    the slack is >= 0, then regula falsi, halving the value kept at an end that a step has
    left in place twice running (Dowell and Jarratt's Illinois modification), each secant point
    kept 1e-3 of the bracket inside it (the safeguard against a secant on an end); it stops when
    the feasible end's true slack is below ``tol``. The points it evaluates, in order."""
    calls = [u0]
    a, fa, d = u0, f(u0), step
    while True:
        b = a + d
        calls.append(b)
        fb = f(b)
        if fb >= 0:
            break
        a, fa, d = b, fb, 2 * d
    true_fb, kept = fb, None
    while true_fb >= tol:
        u = b - fb * (b - a) / (fb - fa)
        u = min(max(u, a + 1e-3 * (b - a)), b - 1e-3 * (b - a))
        calls.append(u)
        fu = f(u)
        if fu >= 0:
            if kept == "a":
                fa *= 0.5
            b, fb, true_fb, kept = u, fu, fu, "a"
        else:
            if kept == "b":
                fb *= 0.5
            a, fa, kept = u, fu, "b"
    return calls


CURVES = {
    "convex": lambda u: math.exp(u) - math.e,
    "concave": lambda u: math.e - math.exp(2.0 - u),
    "flat": lambda u: 50.0 * (u - 1.0) ** 3,  # a root of zero slope
}


@pytest.mark.parametrize(("curve", "u0"), [
    ("convex", -3.0), ("convex", -6.0), ("concave", -3.0), ("concave", -6.0),
    ("flat", -3.0),  # bracket [0.75, 4.75], slacks -0.78 and 2640: the secant falls on the infeasible end
    ("flat", -6.7),  # bracket [-2.95, 1.05], slacks -3080 and 0.006: it falls on the feasible end
])
def test_the_closing_is_regula_falsi_with_the_illinois_modification(curve, u0) -> None:
    # On a strongly curved slack plain regula falsi keeps one end for ever; the Illinois halving
    # is what moves it. The points evaluated are the textbook method's, each one, the
    # safeguard's included where a secant falls within 1e-3 of the bracket of an end.
    f = CURVES[curve]
    s = _Counted(f)
    least_feasible(s, u0, lo=-8.0, hi=8.0)
    reference = _illinois(f, u0)
    assert len(reference) >= 8  # both ends kept twice running, more than once
    assert s.calls == reference


def test_the_closing_stops_after_iterations_steps() -> None:
    # A jump between finite slacks, -1 to exactly tol at 0.3: no u has a slack in [0, tol), and
    # each step that lands infeasible puts the full -1 back at that end, so the bracket closes
    # slowly. The closing stops after `iterations` steps (60 by default, part of the signature),
    # on a feasible point: 3 points to bracket (0, 0.25, 0.75), then one per step.
    f = lambda u: -1.0 if u < 0.3 else SLACK_TOLERANCE  # noqa: E731
    for iterations in (None, 10):
        s = _Counted(f)
        kw = {} if iterations is None else {"iterations": iterations}
        u, _ = least_feasible(s, 0.0, lo=-4.0, hi=4.0, **kw)
        assert u is not None and f(u) >= 0.0
        assert len(s.calls) == 3 + (60 if iterations is None else iterations)


def test_the_tolerance_is_half_open() -> None:
    # A jump from no design (-inf) to a slack of exactly tol at 0.3: tol is not inside [0, tol),
    # so no u is an answer by its slack and the bracket is bisected onto the jump, to 1e-9. One
    # ulp below tol, the first feasible point is the answer (0.75, after 0 and 0.25).
    at = _Counted(lambda u: -math.inf if u < 0.3 else SLACK_TOLERANCE)
    u, _ = least_feasible(at, 0.0, lo=-4.0, hi=4.0)
    assert u is not None and 0.3 <= u < 0.3 + 1e-9
    below = _Counted(lambda u: -math.inf if u < 0.3 else float(np.nextafter(SLACK_TOLERANCE, 0.0)))
    assert least_feasible(below, 0.0, lo=-4.0, hi=4.0)[0] == 0.75 and below.calls == [0.0, 0.25, 0.75]


def test_a_bracket_exactly_1e_9_wide_is_closed_once_more() -> None:
    # "narrower than 1e-9" is strict: a first step of 1e-9 across a jump at 4e-10 gives a bracket
    # [0, 1e-9] exactly that wide, and one secant step (the midpoint: slacks -1 and +1) follows.
    s = _Counted(lambda u: -1.0 if u < 4e-10 else 1.0)
    u, _ = least_feasible(s, 0.0, lo=-1.0, hi=1.0, step=1e-9)
    assert s.calls[:2] == [0.0, 1e-9] and u == 5e-10


def test_the_slope_is_unknown_across_a_jump_from_minus_inf() -> None:
    # Infeasible is -inf below 0.3 and the slack is 1 above: bisection to a 1e-9 bracket, the
    # answer the jump, and no slope to report (the guess, None, comes back).
    s = _Counted(lambda u: -math.inf if u < 0.3 else 1.0)
    u, k = least_feasible(s, 0.0, lo=-4.0, hi=4.0)
    assert u is not None and 0.3 <= u < 0.3 + 1e-9 and k is None
    u, k = least_feasible(s, 0.0, lo=-4.0, hi=4.0, slope=3.0)
    assert k == 3.0


def test_a_slack_met_only_at_the_top_is_found_there() -> None:
    # Feasible only at u = hi (slack 0 there): the walk up reaches hi, where the slack is >= 0.
    s = _Counted(lambda u: 0.0 if u >= 1.0 else -1.0)
    u, _ = least_feasible(s, 0.5, lo=0.0, hi=1.0)
    assert u is not None and 1.0 - 1e-9 <= u <= 1.0
    # and feasible only at u = lo: every step down lands feasible until lo itself
    s = _Counted(lambda u: 0.0 if u <= 0.0 else 1.0)  # not monotone: lo is where the walk stops
    assert least_feasible(s, 0.5, lo=0.0, hi=1.0)[0] == 0.0


@pytest.mark.parametrize("curve", ["convex", "concave"])
@pytest.mark.parametrize("u0", [-6.0, 0.0, 6.0])
def test_a_strongly_curved_slack_is_closed_inside_the_tolerance(curve, u0) -> None:
    # exp(u) - e on [-8, 8] (root at 1, slope e there, 3000 at the top) and its mirror: plain
    # regula falsi keeps one end and creeps; the Illinois halving must get the true slack into
    # [0, tol) within the 60 iterations.
    f = (lambda u: math.exp(u) - math.e) if curve == "convex" else (lambda u: math.e - math.exp(2.0 - u))
    s = _Counted(f)
    u, k = least_feasible(s, u0, lo=-8.0, hi=8.0)
    assert u is not None and 0.0 <= f(u) < SLACK_TOLERANCE
    assert abs(u - 1.0) < SLACK_TOLERANCE / math.e  # the slope at the root is e
    assert k is not None and k > 0


# ---------------------------------------------------------------- margin-tight coordinates on a toy family

LO, HI = -4.0, 6.0  # the searched range of the tight coordinate; its middle is 1


class _Toy:
    """A family of points (p, u, q) whose gain margin is 6 + 2 (u - p - q) dB: the least u that meets
    6 dB is u* = p + q, and the slack is linear in u with slope 2. Its training rms grows with the
    margin bought: 1 + (p - 0.3)^2 + (q + 0.2)^2 + (u - u*), least at (0.3, 0.1, -0.2)."""

    def __init__(self) -> None:
        self.screened: list[tuple[float, ...]] = []

    def screen(self, x):
        self.screened.append(x)
        if len(self.screened) > 2000:
            raise RuntimeError("the boundary search does not stop")
        p, u, q = x
        return SimpleNamespace(margins=_margins(upper=6.0 + 2.0 * (u - p - q), lower=-30.0, pm=90.0))

    def value(self, x, demand):
        if margin_slack(self.screen(x).margins, demand) < 0:
            return math.inf
        p, u, q = x
        return 1.0 + (p - 0.3) ** 2 + (q + 0.2) ** 2 + (u - p - q)


GM6 = MarginDemand(gain_margin_db=6.0, phase_margin_deg=40.0)
ON_DEMAND = SLACK_TOLERANCE / 2  # the boundary's slack is in [0, tol), so its u in [u*, u* + tol / 2)


def _tight() -> tuple[_Toy, TightObjective]:
    toy = _Toy()
    return toy, TightObjective(toy, GM6, index=1, lo=LO, hi=HI)


def test_the_boundary_is_the_least_weight_that_meets_the_demand() -> None:
    toy, tight = _tight()
    u = tight.boundary((0.25, 0.5))
    assert u is not None and 0.75 <= u < 0.75 + ON_DEMAND
    assert toy.screened[0] == (0.25, 1.0, 0.5)  # the first search starts in the middle of [lo, hi]
    assert all(x[0] == 0.25 and x[2] == 0.5 for x in toy.screened)  # the weight goes in at its index
    assert tight.boundary((4.0, 3.0)) is None  # u* = 7 > hi: no weight in range meets it


def test_a_tight_point_is_its_offset_above_the_boundary() -> None:
    _, tight = _tight()
    u = tight.boundary((0.25, 0.5))
    assert tight.point((0.25, 0.5, 0.5)) == (0.25, u + 0.5, 0.5)
    assert tight.point((0.25, -1.0, 0.5)) == tight.point((0.25, 0.0, 0.5)) == (0.25, u, 0.5)  # t < 0 is 0
    assert tight.tight((0.25, u + 2.0, 0.5)) == (0.25, pytest.approx(2.0, abs=1e-15), 0.5)
    assert tight.tight((0.25, u - 2.0, 0.5)) == (0.25, 0.0, 0.5)  # below the boundary: on it
    assert tight.point((4.0, 0.0, 3.0)) is None and tight.tight((4.0, 0.0, 3.0)) is None
    assert tight.value((4.0, 0.0, 3.0)) == math.inf
    assert tight.value((0.25, 0.5, 0.5)) == 1.0 + 0.05**2 + 0.7**2 + (u + 0.5 - 0.75)


def test_each_boundary_is_searched_once_and_started_where_it_is_expected() -> None:
    toy, tight = _tight()
    # tight(x) starts its search at x's own weight
    tight.tight((0.25, 2.0, 0.5))
    assert toy.screened[0] == (0.25, 2.0, 0.5)
    first = tight.boundary((0.25, 0.5))
    n = len(toy.screened)
    # the same point, and the same point up to roundoff (2e-13 in a log weight), costs no design
    tight.point((0.25, 0.3, 0.5))
    tight.point((0.25 + 2e-13, 0.3, 0.5))
    assert len(toy.screened) == n
    # a new point starts from the last boundary found, with its slope (2): for a linear slack the
    # start, one step 1.25 times the distance to the root, the secant on it, and at most one more
    assert first is not None
    u = tight.boundary((2.0, 1.75))  # u* = 3.75, three units up
    assert u is not None and 3.75 <= u < 3.75 + ON_DEMAND
    new = toy.screened[n:]
    assert new[0] == (2.0, first, 1.75) and len(new) <= 4


def test_the_tight_search_ends_at_the_toy_optimum_on_the_demand() -> None:
    toy, tight = _tight()
    starts = [(0.0, 1.0, 0.0), (0.6, 2.0, -0.5), (4.0, 6.0, 3.0)]  # the last has no boundary: dropped
    polished = []

    def refine(f, y):
        return pattern_search(f, y, steps=(0.1, 0.1, 0.1), levels=8)

    def polish(f, y):
        polished.append(y)
        return refine(f, y)

    x, v, spread = tight_multistart(tight, starts, refine=refine, polish=polish)
    assert len(spread.values) == 2 and len(polished) == 1
    # the optimum (0.3, u* = 0.1, -0.2) to the search's last step (0.1 / 2^7 = 8e-4) and the
    # boundary's tolerance
    assert x[0] == pytest.approx(0.3, abs=1e-3) and x[2] == pytest.approx(-0.2, abs=1e-3)
    assert 0.0 <= x[1] - (x[0] + x[2]) < ON_DEMAND
    assert v == toy.value(x, GM6) and v <= spread.best
    # without a polish the restarts' best is the answer
    x2, v2, spread2 = tight_multistart(tight, starts, refine=refine)
    assert v2 == spread2.best


def test_a_best_point_without_a_design_is_a_named_bug() -> None:
    # A refine that reports a finite value where no weight meets the demand breaks the promise
    # tight_multistart relies on; it says so rather than return a point that is not one.
    _, tight = _tight()
    with pytest.raises(DesignError, match=r"^the margin-tight point \(4\.0, 0\.0, 3\.0\) has no design$"):
        tight_multistart(tight, [(0.0, 1.0, 0.0)], refine=lambda f, y: ((4.0, 0.0, 3.0), 1.0))


# ---------------------------------------------------------------- the cached design objective


def test_a_point_without_a_design_is_screened_once_and_infeasible() -> None:
    # design() raising DesignError (no stabilising solution, or a WeightRangeError) is a point
    # with no form and no margins, inf at any demand, designed once and never simulated.
    from gimbalstab.tuning.objective import DesignObjective, Screened

    calls = []

    def design(weights):
        calls.append(weights)
        raise DesignError("no stabilising solution")

    box = LQGSearchBox()
    obj = DesignObjective(load(), box, design, training_seed=1, duration=1.0, gain_span_db=16.0)
    x = box.coordinates({"control_weight": 1e-5, "process_noise_psd": 250.0, "input_noise_psd": 0.0,
                         "mode_weight": 0.0, "friction_rate": 0.0})
    assert obj.screen(x) == Screened(None, None)
    assert obj.value(x, GM6) == math.inf and obj.value(x, MarginDemand(gain_margin_db=0.0, phase_margin_deg=0.0)) == math.inf
    assert len(calls) == 1 and calls[0]["control_weight"] == pytest.approx(1e-5, rel=1e-15) and obj.rms == {}


def test_the_objective_is_the_training_seeds_run_on_the_screened_loop() -> None:
    # The screening of each point is loop_margins of its design's loop at the scenario's delay
    # (one sample here) on the continuous plant, 3000 points, the frequency-domain delay margin,
    # resolved to gain_span_db (3 dB here, less than these loops' margins: their gain margins read
    # as unbounded within it); the value is the training seed's run of that design, bit for bit.
    # Two points near the trade-off's designs (R_u = 1e-4 and 3e-4), each with its own screening.
    from gimbalstab.analysis.margins import continuous_plant_model, fixed_gain_loop, loop_margins
    from gimbalstab.sim import sampled_plant
    from gimbalstab.tuning.evaluate import los_rate_rms
    from gimbalstab.tuning.lqg_space import LQGObjective
    from tests.conftest import quiet_scenario

    s = quiet_scenario(sampling={"delay": 0.0025})
    box = LQGSearchBox()
    obj = LQGObjective(s, box, training_seed=1, duration=1.0, gain_span_db=3.0)
    weights = {"process_noise_psd": 1500.0, "input_noise_psd": 0.05, "mode_weight": 75.0, "friction_rate": 6.0}
    gm = []
    for ru in (1e-4, 3e-4):
        x = box.coordinates({**weights, "control_weight": ru})
        sc = obj.screen(x)
        assert sc.form is not None and sc.margins is not None and sc.margins.stable
        loop = fixed_gain_loop(s, sc.form, continuous_plant=continuous_plant_model(s), delay=s.loop_delay)
        m = loop_margins(loop, points=3000, exact_delay=False, gain_span_db=3.0)
        for field in ("gain_margin_upper_db", "gain_margin_lower_db", "phase_margin_deg", "delay_margin_s",
                      "delay_margin_exact"):
            assert getattr(sc.margins, field) == getattr(m, field), field
        gm.append((m.gain_margin_upper_db, m.phase_margin_deg))
        v = obj.value(x, MarginDemand(gain_margin_db=1.0, phase_margin_deg=10.0))
        assert v == los_rate_rms(sc.form, scenario=s, plant=sampled_plant(s), seed=1, duration=1.0)
    assert gm[0][0] == gm[1][0] == math.inf  # unbounded within the 3 dB asked for
    assert gm[1][1] != gm[0][1]  # two screenings, not one
    assert len(obj.screened) == 2 and len(obj.rms) == 2
