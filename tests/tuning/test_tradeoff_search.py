"""The trade-off's search on toy objectives: the local search's steps and budget, the order of the
demands and the warm start each passes on, and the PI + notch's demand check."""

from __future__ import annotations

import dataclasses
import math

import pytest

from gimbalstab.analysis.margins import MarginDemand
from gimbalstab.design.hinf import HinfWeights
from gimbalstab.tuning import tradeoff as tradeoff_module
from gimbalstab.tuning.search import Candidate
from gimbalstab.tuning.tradeoff import TradeoffSpec, _pi_meets, _search_demands, refine
from tests.conftest import quiet_scenario
from tests.tuning.test_tradeoff import SPEC


class Recorder:
    """An objective that keeps every point it is asked about."""

    def __init__(self, f):  # type: ignore[no-untyped-def]
        self.f, self.points = f, []

    def __call__(self, x: tuple[float, ...]) -> float:
        self.points.append(x)
        return self.f(x)


def test_refine_from_a_minimum_probes_five_step_sizes_from_a_quarter_down():
    # x0 is the minimum: no move ever improves, so each sweep halves the step. The defaults:
    # a first step of 0.25 in each coordinate, halved 4 times, so 5 step sizes.
    e = Recorder(lambda x: sum(v * v for v in x))
    x, value = refine(e, (0.0, 0.0))
    assert x == (0.0, 0.0) and value == 0.0
    steps = [0.25 / 2**j for j in range(5)]
    expected = [(0.0, 0.0)] + [p for s in steps for p in ((s, 0.0), (-s, 0.0), (0.0, s), (0.0, -s))]
    assert e.points == expected


def test_refine_halvings_sets_the_number_of_step_sizes():
    e = Recorder(lambda x: x[0] ** 2)
    refine(e, (0.0,), step=1.0, halvings=2)
    assert e.points == [(0.0,), (1.0,), (-1.0,), (0.5,), (-0.5,), (0.25,), (-0.25,)]


def test_refine_repeats_an_improving_sweep_as_a_pattern_move():
    # Downhill everywhere: the first sweep moves +step in x, then in y (each -step trial goes
    # back uphill), and the pattern move tries the sweep's whole move once more, to (1, 1).
    e = Recorder(lambda x: -sum(x))
    x, _ = refine(e, (0.0, 0.0), step=0.5, budget=2)
    assert e.points == [(0.0, 0.0), (0.5, 0.0), (0.0, 0.0), (0.5, 0.5), (0.5, 0.0), (1.0, 1.0)]
    assert x == (1.0, 1.0)


def _downhill_count(dims: int, **kw: int) -> int:
    e = Recorder(lambda x: -sum(x))
    refine(e, (0.0,) * dims, step=1.0, **kw)
    return len(e.points)


@pytest.mark.parametrize("budget", [10, 11, 12, 13])
def test_refine_stops_at_the_first_sweep_that_would_start_with_its_budget_spent(budget: int):
    # One coordinate, always improving: x0, then sweeps of 3 (+step, -step, the pattern move).
    # A sweep starts while fewer than `budget` evaluations have been made, x0's included.
    n = 1
    while n < budget:
        n += 3
    assert _downhill_count(1, budget=budget) == n


def test_refine_default_budget_is_80_evaluations():
    # 39 coordinates: x0 and one sweep of 2 x 39 + 1 = 79 make exactly 80, so an 80-evaluation
    # budget stops there and an 81-evaluation one runs a second sweep.
    assert _downhill_count(39) == 80
    assert _downhill_count(39, budget=81) == 159


def _toy_spec(gains: tuple[float, ...], *, restarts: int = 2, refine_on: bool = False) -> TradeoffSpec:
    return TradeoffSpec(delays=(0.0,), gain_margins_db=gains, restarts=restarts, refine=refine_on)


def test_demands_are_searched_from_the_strictest_down():
    asked: list[float] = []

    def objective(g: float):  # type: ignore[no-untyped-def]
        asked.append(g)
        return lambda x: x[0] if x[0] >= g else math.inf

    pool = [(float(v),) for v in range(10)]
    found = _search_demands(_toy_spec((3.0, 8.0, 5.0, 8.0)), pool, objective)
    assert asked == [8.0, 5.0, 3.0]
    assert {g: found[g][0] for g in found} == {8.0: (8.0,), 5.0: (5.0,), 3.0: (3.0,)}


def test_a_demand_nothing_meets_is_left_out_and_the_looser_ones_are_still_searched():
    pool = [(float(v),) for v in range(4)]
    found = _search_demands(_toy_spec((9.0, 2.0, 1.0)), pool,
                            lambda g: (lambda x: x[0] if x[0] >= g else math.inf))
    assert sorted(found) == [1.0, 2.0]


def test_the_stricter_demands_best_is_one_more_restart_at_the_next_demand():
    # With refinement the strict demand's best (x = 6, reached from the pool's 5.5 and 7.5) is not
    # a pool point; the looser demand restarts from its own 2 best pool points and from it.
    pool = [(5.5,), (7.5,), (9.5,)]

    def objective(g: float):  # type: ignore[no-untyped-def]
        return lambda x: (x[0] - 6.0) ** 2 if x[0] >= g else math.inf

    spec = TradeoffSpec(delays=(0.0,), gain_margins_db=(5.0, 4.0), restarts=2, refine=True, refine_step=0.5)
    found = _search_demands(spec, pool, objective)
    assert found[5.0][0] == pytest.approx((6.0,), abs=1e-9)
    assert len(found[5.0][2].values) == 2  # the strictest demand: its pool starts only
    assert len(found[4.0][2].values) == 3


def _candidate(*, gm: float, pm: float, feasible: bool = True) -> Candidate:
    return Candidate(kp=1.0, corner_hz=1.0, radius=0.5, feasible=feasible, rms=1.0, gain_margin_upper_db=gm,
                     gain_margin_lower_db=-gm, phase_margin_deg=pm, mode_gain_db=-20.0)


@pytest.mark.parametrize(("gm", "pm", "g", "demand_pm", "meets"), [
    (4.0, 45.0, 3.0, 40.0, True),    # below the default 6 dB, above the demand's 3
    (4.0, 45.0, 5.0, 40.0, False),
    (8.0, 35.0, 6.0, 30.0, True),    # below the default 40 deg, above the demand's 30
    (8.0, 35.0, 6.0, 38.0, False),
])
def test_the_pi_meets_the_demand_asked_not_the_default_one(gm: float, pm: float, g: float, demand_pm: float,
                                                            meets: bool):
    assert MarginDemand().gain_margin_db == 6.0 and MarginDemand().phase_margin_deg == 40.0
    assert _pi_meets(_candidate(gm=gm, pm=pm), g, demand_pm) is meets


def test_an_unstable_pi_meets_no_demand():
    assert not _pi_meets(_candidate(gm=20.0, pm=80.0, feasible=False), 0.0, 0.0)


def test_the_hinf_family_also_starts_from_the_users_weights_and_refines_within_its_own_budget(monkeypatch):
    # The search itself replaced by "stay at the start": what is checked is what _hinf_points hands
    # it. The user's weights are one more start after the Sobol pool (the progress counts them), and
    # every local search gets the H-infinity family's budget, not the PI's.
    budgets: list[int] = []

    def stay(e, x0, *, step, budget, halvings=4):  # type: ignore[no-untyped-def]
        budgets.append(budget)
        return x0, e(x0)

    monkeypatch.setattr(tradeoff_module, "refine", stay)
    spec = dataclasses.replace(SPEC, families=("hinf",), gain_margins_db=(4.0,), hinf_starts=2, restarts=1,
                               refine=True, hinf_refine_budget=7, refine_budget=100,
                               hinf_start=HinfWeights(sensitivity_bandwidth_hz=10.0, disturbance_weight=3.0))
    stages: list[tuple[str, float]] = []
    points = tradeoff_module.tradeoff(quiet_scenario(), spec, progress=lambda stage, f: stages.append((stage, f)))
    assert [f for stage, f in stages if stage.endswith("hinf starts")] == [1 / 3, 2 / 3, 1.0], stages
    assert points and all(p.family == "hinf" for p in points)
    assert budgets and set(budgets) == {7}
