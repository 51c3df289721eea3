"""Margin-tight coordinates: the root finder, the monotonicity it relies on, and the projection onto the demand."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from gimbalstab.analysis.margins import MarginDemand
from gimbalstab.errors import ConfigWarning
from gimbalstab.tuning.lqg_space import LQGObjective, LQGSearchBox
from gimbalstab.tuning.tight import SLACK_TOLERANCE, TightObjective, least_feasible, margin_slack, tight_multistart
from gimbalstab.tuning.tradeoff import refine
from tests.conftest import quiet_scenario
from tests.tuning.test_lqg_tuner import closed_loop_radius

T = 0.0025
BOX = LQGSearchBox()
WEIGHTS = [  # (Q, q, w_m, r_f): near the trade-off's designs, the paper's corner, and far from both
    dict(process_noise_psd=1500.0, input_noise_psd=0.05, mode_weight=75.0, friction_rate=6.0),
    dict(process_noise_psd=10.0, input_noise_psd=0.0, mode_weight=0.0, friction_rate=0.0),
    dict(process_noise_psd=250.0, input_noise_psd=100.0, mode_weight=10.0, friction_rate=50.0),
    dict(process_noise_psd=75.0, input_noise_psd=0.0, mode_weight=2.0, friction_rate=4.8),  # no R_u meets 6 dB at T
]


def _objective(delay: float) -> LQGObjective:
    s = quiet_scenario(sampling={"delay": delay})
    return LQGObjective(s, BOX, training_seed=1, duration=1.0, gain_span_db=16.0)


@pytest.mark.parametrize("slope", [0.3, 1.0, 40.0])
def test_least_feasible_lands_inside_the_tolerance_on_the_feasible_side(slope):
    calls = []

    def slack(u: float) -> float:  # monotone and curved: a root at u = 0.7
        calls.append(u)
        return slope * math.sinh(u - 0.7) if u > -1.0 else -math.inf

    for u0 in (-3.0, 0.0, 0.69, 5.0):
        for guess in (None, slope, 100 * slope, slope / 100):  # a slope guess, good or bad, only changes the cost
            calls.clear()
            u, k = least_feasible(slack, u0, lo=-8.0, hi=8.0, slope=guess)
            assert u is not None and 0.0 <= slack(u) < SLACK_TOLERANCE
            assert len(calls) < 40
            assert k is not None and k > 0


def test_least_feasible_at_the_ends():
    assert least_feasible(lambda u: 1.0, 0.0, lo=-2.0, hi=2.0)[0] == -2.0  # every u meets it: the least allowed
    assert least_feasible(lambda u: -1.0, 0.0, lo=-2.0, hi=2.0)[0] is None  # none does
    u, _ = least_feasible(lambda u: -math.inf if u < 1.5 else 0.5, 0.0, lo=-2.0, hi=2.0)
    assert u == pytest.approx(1.5, abs=1e-8)


@pytest.mark.parametrize("edge", [0.3, 0.41, 0.77])
def test_least_feasible_stops_on_the_true_slack_not_a_halved_one(edge):
    """A slack that jumps from -inf to just over the tolerance: no u has a slack in [0, tol), so the answer is the edge.

    The bisection halves the feasible end's value when two steps in a row land infeasible; a stop
    on that halved value would answer a u well above the edge with its true slack >= tol.
    """
    height = 1.5 * SLACK_TOLERANCE

    def slack(u: float) -> float:
        return -math.inf if u < edge else height + 1e-6 * (u - edge)

    for u0 in (0.9, 1.0, 0.5):
        u, _ = least_feasible(slack, u0, lo=0.0, hi=1.0)
        assert u is not None and slack(u) >= 0.0
        assert u - edge < 1e-8, (u0, u)


@pytest.mark.parametrize("delay", [0.0, T])
@pytest.mark.parametrize("i", range(len(WEIGHTS)))
def test_a_larger_control_weight_never_loses_the_demand(delay, i):
    # What the bisection on R_u relies on: along R_u, the demand is met from one value on and
    # at every larger one (a single switch from missed to met).
    obj = _objective(delay)
    demand = MarginDemand(gain_margin_db=6.0, phase_margin_deg=40.0)
    met = [margin_slack(obj.screen(BOX.coordinates({**WEIGHTS[i], "control_weight": ru})).margins, demand) >= 0
           for ru in np.logspace(-8, math.log10(3e-4), 30)]
    assert met == sorted(met), met
    assert any(met) == (delay == 0.0 or i < 3)


@pytest.mark.parametrize("delay", [0.0, T])
def test_the_projection_lands_on_the_demanded_gain_margin(delay):
    # With no phase margin demanded, the gain margin binds: the projected loop holds 6 dB and at
    # most 6.001 dB, by the split-ZOH loop of test_lqg_tuner, independent of the margin routine;
    # a control weight 1 % smaller loses the demand.
    obj = _objective(delay)
    demand = MarginDemand(gain_margin_db=6.0, phase_margin_deg=0.0)
    tight = TightObjective(obj, demand, index=0, lo=math.log(1e-10), hi=math.log(1e-2))
    w = {**WEIGHTS[0 if delay else 3], "control_weight": 1e-4}
    y = tight.tight(BOX.coordinates(w))
    assert y is not None and y[0] > 0 and y[1:] == BOX.coordinates(w)[1:]
    x = tight.point((0.0, *y[1:]))
    assert x is not None
    m = obj.screen(x).margins
    assert m is not None and 6.0 <= m.gain_margin_upper_db < 6.0 + SLACK_TOLERANCE
    s, form = obj.scenario, obj.screen(x).form
    g = 10 ** (6.0 / 20)
    assert closed_loop_radius(s, form, gain=0.9999 * g) < 1.0
    assert closed_loop_radius(s, form, gain=1.0003 * g) >= 1.0  # 6.0026 dB: beyond the tolerance
    below = obj.screen((x[0] - 0.01, *x[1:]))
    assert not demand.met_by_margins(below.margins)
    assert closed_loop_radius(s, below.form, gain=g) >= 1.0


def test_a_tight_search_ends_on_or_inside_the_demand_and_no_worse_than_its_start():
    obj = _objective(0.0)
    demand = MarginDemand(gain_margin_db=6.0, phase_margin_deg=40.0)
    tight = TightObjective(obj, demand, index=0, lo=math.log(1e-10), hi=math.log(1e-2))
    x0 = BOX.coordinates({**WEIGHTS[1], "control_weight": 1e-4})
    v0 = obj.value(x0, demand)
    assert math.isfinite(v0)
    x, v, spread = tight_multistart(tight, [x0], refine=lambda e, y: refine(e, y, step=0.5, budget=12),
                                    polish=lambda e, y: refine(e, y, step=0.05, halvings=1, budget=6))
    assert v <= spread.best <= v0 and v == obj.value(x, demand)
    m = obj.screen(x).margins
    assert m is not None and demand.met_by_margins(m)


def test_the_tradeoffs_lqg_search_ends_on_the_demand_and_passes_the_independent_check():
    # The trade-off's LQG path (margin-tight restarts and the polish) at a small budget: each
    # point is the design its parameters give, holds its demand by the split-ZOH loop, and no
    # restart's value is below the polished training rms.
    from gimbalstab.tuning.lqg import LQGTuningSpec, design_with_weights
    from gimbalstab.tuning.tradeoff import TradeoffSpec, tradeoff

    spec = TradeoffSpec(delays=(0.0,), gain_margins_db=(6.0,), families=("lqg",), starts=8, restarts=2,
                        lqg=LQGTuningSpec(control_weight_grid=(3e-5,), process_noise_grid=(50.0,),
                                          input_noise_grid=(0.0,), duration=1.0),
                        test_seeds=(101,), test_duration=1.0, lqg_refine_budget=8, polish_budget=6)
    s = quiet_scenario()
    with warnings.catch_warnings():  # the scenario rebuilt at each delay warns of the mode near Nyquist again
        warnings.simplefilter("ignore", ConfigWarning)
        (p,) = tradeoff(s, spec)
    assert p.found and p.training_rms <= p.restarts["best"]
    q = p.parameters
    form = design_with_weights(s, control_weight=q["control_weight"], process_noise=q["process_noise_psd"],
                               input_noise=q["input_noise_psd"], mode_weight=q["mode_weight"],
                               friction_rate=q["friction_rate"]).controller()
    g = 10 ** (6.0 / 20)
    for gain in (1.0, 0.999 * g):
        assert closed_loop_radius(s, form, gain=gain) < 1.0
    assert p.margins["phase_margin_deg"] >= 40.0
