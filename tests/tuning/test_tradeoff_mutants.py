"""The trade-off's plumbing: which demand, budget, seed and progress label each stage is handed.

The trade-off survey is a chain of small stages: each family's pool of starts is screened against
the loosest gain-margin demand, each demand is then searched from the strictest down (the LQG's on
its margin boundary, with a polish of its best), each demand's best is run on the test seeds and
its loop margins are taken at the full loop delay, and each point is labelled with its delay and
sensor set. A stage that silently falls back to a default (a 6 dB / 40 deg demand instead of the
spec's, the scenario's own delay, the default test seeds, no progress report) gives plausible but
wrong figures, and the full-size tests cannot tell because their specs happen to use the defaults.

So each test here runs one stage on a tiny stand-in (a family whose "loop" margins are its
coordinates, fake test runs, fake grid screening) with values that differ from every default, and
checks what the stage passed on or returned. No design is simulated; the whole file runs in well
under a second of real work.
"""

from __future__ import annotations

import dataclasses
import math
from types import SimpleNamespace

import pytest

from gimbalstab.analysis.margins import MarginDemand
from gimbalstab.design.hinf import HinfWeights
from gimbalstab.errors import ConfigError, DesignError
from gimbalstab.tuning import tradeoff as tm
from gimbalstab.tuning.hinf_space import HinfSearchBox
from gimbalstab.tuning.lqg import LQGTuningSpec
from gimbalstab.tuning.lqg_space import LQGSearchBox
from gimbalstab.tuning.multistart import RestartSpread, space_filling
from gimbalstab.tuning.search import Candidate, TuningSpec
from gimbalstab.tuning.tight import TightObjective
from gimbalstab.tuning.tradeoff import TradeoffPoint, TradeoffSpec
from tests.conftest import quiet_scenario

#: A scenario whose loop delay (delta + tau = 1.5 ms) differs from both its computation delay and 0.
S = quiet_scenario(sampling={"delay": 0.001}, gyro={"transport_delay": 0.0005})
PM = 30.0  # a phase-margin demand that is not MarginDemand's default 40 deg


def _spec(**kw) -> TradeoffSpec:  # type: ignore[no-untyped-def]
    base = dict(delays=(0.001,), gain_margins_db=(3.0, 8.0), min_phase_margin_deg=PM, restarts=1, refine=False)
    base.update(kw)
    return TradeoffSpec(**base)


# --- a stand-in family: a point x = (gain margin dB, phase margin deg) of its own loop -------------------


class LineFamily:
    """A design family whose point is its loop's margins: x = (GM, PM), both ways GM.

    A point meets a demand when both its coordinates do; its training rms, x0 + x1 / 100, grows
    with the margin bought, as in the real families. Every demand asked about is kept.
    """

    def __init__(self, *, has_design: bool = True) -> None:
        self.has_design = has_design
        self.demands: list[MarginDemand] = []

    def value(self, x, demand: MarginDemand) -> float:  # type: ignore[no-untyped-def]
        self.demands.append(demand)
        if x[0] >= demand.gain_margin_db and x[1] >= demand.phase_margin_deg:
            return x[0] + x[1] / 100
        return math.inf

    def screen(self, x):  # type: ignore[no-untyped-def]
        return SimpleNamespace(form=("form", x) if self.has_design else None, margins=None)


BOX = SimpleNamespace(weights=lambda x: {"gm": x[0], "pm": x[1]})
POOL = [(4.0, 35.0), (9.0, 35.0), (9.0, 50.0), (2.0, 60.0)]


class IdentityTight:
    """Margin-tight coordinates that are the family's own (tight(x) = x): only what is evaluated is kept."""

    def __init__(self, f) -> None:  # type: ignore[no-untyped-def]
        self.f, self.evaluated = f, []

    def tight(self, x):  # type: ignore[no-untyped-def]
        return x

    def point(self, y):  # type: ignore[no-untyped-def]
        return y

    def value(self, y) -> float:  # type: ignore[no-untyped-def]
        self.evaluated.append(y)
        return self.f(y)


@pytest.fixture
def no_test_runs(monkeypatch):  # type: ignore[no-untyped-def]
    """Replace the test-seed runs of each found point by a record of what it was given."""
    given: list[tuple] = []

    def point(family, s, spec, g, form, training, params, spread):  # type: ignore[no-untyped-def]
        given.append((family, g, form, training, params))
        return TradeoffPoint(family, s.sampling.delay, g, True, training, parameters=params, restarts=spread.to_dict())

    monkeypatch.setattr(tm, "_point", point)
    return given


# --- _box_points: the pool screened at the loosest demand, every demand with the spec's phase margin ------


def test_box_points_screen_at_the_loosest_demand_and_search_with_the_specs_phase_margin(no_test_runs):
    fam = LineFamily()
    points = tm._box_points("lqg", S, _spec(), fam, BOX, list(POOL), None, budget=5)
    # the pool is screened once, each point against the loosest demand: 3 dB and the spec's 30 deg
    assert fam.demands[:len(POOL)] == [MarginDemand(gain_margin_db=3.0, phase_margin_deg=PM)] * len(POOL)
    # every demand of the search carries the spec's phase margin
    assert {d.phase_margin_deg for d in fam.demands} == {PM}
    assert {d.gain_margin_db for d in fam.demands[len(POOL):]} == {3.0, 8.0}
    # at 8 dB only (9, 35) and (9, 50) qualify, (9, 35) the cheaper; at 3 dB (4, 35) is best. A 40 deg
    # demand would have left only (9, 50) at both.
    assert [(p.gain_margin_db, p.parameters) for p in points] == [
        (3.0, {"gm": 4.0, "pm": 35.0}), (8.0, {"gm": 9.0, "pm": 35.0})]
    assert [g[2] for g in no_test_runs] == [("form", (4.0, 35.0)), ("form", (9.0, 35.0))]


def test_box_points_refuse_a_found_point_without_a_design_naming_it(no_test_runs):
    fam = LineFamily(has_design=False)
    with pytest.raises(DesignError, match=r"^the trade-off's point \(9\.0, 35\.0\) has no design$"):
        tm._box_points("lqg", S, _spec(gain_margins_db=(8.0,)), fam, BOX, list(POOL), None, budget=5)


def test_box_points_search_in_margin_tight_coordinates_when_given_them(no_test_runs):
    fam = LineFamily()
    asked: list[float] = []

    def tight(g: float) -> IdentityTight:
        asked.append(g)
        return IdentityTight(lambda y: fam.value(y, MarginDemand(gain_margin_db=g, phase_margin_deg=PM)))

    points = tm._box_points("lqg", S, _spec(), fam, BOX, list(POOL), None, budget=5, tight=tight)
    assert asked == [8.0, 3.0]  # one margin-tight objective per demand, the strictest first
    assert [p.parameters["gm"] for p in points] == [4.0, 9.0]


# --- _search_demands: the polish of each demand's best in margin-tight coordinates ------------------------


def _polished(monkeypatch, *, refine: bool = True,  # type: ignore[no-untyped-def]
              polish_budget: int = 60) -> list[list[tuple[float, ...]]]:
    """The points each local search evaluated, from a start at the minimum of a bowl at x = 6."""
    runs: list[list[tuple[float, ...]]] = []
    real = tm.refine

    def counted(e, x0, **kw):  # type: ignore[no-untyped-def]
        seen: list[tuple[float, ...]] = []
        runs.append(seen)
        return real(lambda x: seen.append(x) or e(x), x0, **kw)

    monkeypatch.setattr(tm, "refine", counted)
    spec = _spec(gain_margins_db=(5.0,), refine=refine, refine_step=0.4, polish_budget=polish_budget)
    bowl = lambda x: (x[0] - 6.0) ** 2 if x[0] >= 5.0 else math.inf  # noqa: E731
    found = tm._search_demands(spec, [(6.0,)], lambda g: bowl, budget=100, tight=lambda g: IdentityTight(bowl))
    assert found[5.0][0] == (6.0,) and found[5.0][1] == 0.0
    return runs


def _probes(step: float, halvings: int) -> list[tuple[float, ...]]:
    """What a pattern search from the minimum x = 6 evaluates: x0, then 6 +- each step size in turn."""
    out = [(6.0,)]
    for j in range(halvings + 1):
        s = step / 2**j
        out += [(6.0 + s,), (6.0 - s,)]
    return out


def test_the_best_restart_is_polished_at_a_quarter_of_the_first_step_halved_three_times(monkeypatch):
    restart, polish = _polished(monkeypatch)
    assert restart == _probes(0.4, 4)  # the restart: the spec's first step, halved 4 times
    assert polish == _probes(0.4 * 0.25, 3)  # the polish: 0.1, halved 3 times


def test_the_polish_keeps_to_its_own_budget(monkeypatch):
    # a budget of one evaluation is spent on the polish's start: no sweep begins
    restart, polish = _polished(monkeypatch, polish_budget=1)
    assert restart == _probes(0.4, 4) and polish == [(6.0,)]


def test_without_refinement_nothing_is_polished(monkeypatch):
    assert _polished(monkeypatch, refine=False) == []


# --- _gain_span: how far the margin screening resolves -------------------------------------------------


def test_gain_span_is_6_db_past_the_strictest_demand_and_never_below_16_db():
    # the screening resolves gain margins 6 dB past the strictest demand, or past 10 dB if that is stricter
    assert tm._gain_span(_spec(gain_margins_db=(3.0, 8.0))) == 16.0
    assert tm._gain_span(_spec(gain_margins_db=(10.0,))) == 16.0
    assert tm._gain_span(_spec(gain_margins_db=(4.0, 12.5))) == 18.5


# --- _lqg_points and _hinf_points: the pool, the budget, the margin boundary and progress ---------------


class Captured:
    """Stand-ins for a family's objective and for _box_points that keep what they were given."""

    def __init__(self, monkeypatch, objective_name: str) -> None:  # type: ignore[no-untyped-def]
        self.objective_kw: dict = {}
        self.box_call: dict = {}

        def objective(s, box, **kw):  # type: ignore[no-untyped-def]
            self.objective_kw = dict(kw, scenario=s, box=box)
            return SimpleNamespace(name="stand-in objective")

        def box_points(family, s, spec, objective, box, pool, progress, *, budget, tight=None):  # type: ignore[no-untyped-def]
            self.box_call = dict(family=family, objective=objective, box=box, pool=pool, progress=progress,
                                 budget=budget, tight=tight)
            return []

        monkeypatch.setattr(tm, objective_name, objective)
        monkeypatch.setattr(tm, "_box_points", box_points)


LQG_SPEC = _spec(gain_margins_db=(3.0, 8.0), starts=4, lqg_refine_budget=11,
                 lqg=LQGTuningSpec(training_seed=7, duration=2.0, control_weight_grid=(1e-5, 1e-4),
                                   process_noise_grid=(10.0,), input_noise_grid=(0.0,)))


def test_lqg_points_hand_on_the_seeded_pool_its_budget_and_the_progress(monkeypatch):
    c = Captured(monkeypatch, "LQGObjective")
    progress = lambda stage, f: None  # noqa: E731
    tm._lqg_points(S, LQG_SPEC, progress)
    box = LQG_SPEC.lqg_box
    assert c.objective_kw == dict(training_seed=7, duration=2.0, gain_span_db=16.0, scenario=S, box=box)
    # the Sobol set is seeded by the training seed (the same pool on every run), then the tuner's grid
    assert c.box_call["pool"] == space_filling(box.lower, box.upper, n=4, seed=7) + box.grid_starts(LQG_SPEC.lqg)
    assert len(c.box_call["pool"]) == 4 + 2
    assert c.box_call["family"] == "lqg" and c.box_call["budget"] == 11
    assert c.box_call["progress"] is progress
    assert c.box_call["tight"] is not None


def test_lqg_points_search_on_the_control_weights_margin_boundary_of_each_demand(monkeypatch):
    c = Captured(monkeypatch, "LQGObjective")
    tm._lqg_points(S, LQG_SPEC, None)
    t = c.box_call["tight"](8.0)
    assert isinstance(t, TightObjective) and t.objective is c.box_call["objective"]
    assert t.demand == MarginDemand(gain_margin_db=8.0, phase_margin_deg=PM)
    box = LQG_SPEC.lqg_box
    assert box.names[t.index] == "control_weight"
    # the boundary is looked for up to a factor 100 outside the box's R_u range, on either side
    lo, hi = box.control_weight
    assert t.lo == pytest.approx(math.log(lo / 100), rel=1e-12) and t.hi == pytest.approx(math.log(hi * 100), rel=1e-12)


def test_hinf_points_hand_on_the_seeded_pool_with_the_users_weights_last(monkeypatch):
    c = Captured(monkeypatch, "HinfObjective")
    box = HinfSearchBox(sensitivity_bandwidth_hz=(3.0, 20.0), disturbance_weight=(1.0, 30.0))
    user = HinfWeights(sensitivity_bandwidth_hz=10.0, disturbance_weight=3.0)
    spec = dataclasses.replace(LQG_SPEC, hinf_box=box, hinf_starts=4, hinf_refine_budget=9, hinf_start=user)
    progress = lambda stage, f: None  # noqa: E731
    tm._hinf_points(S, spec, progress)
    assert c.objective_kw == dict(training_seed=7, duration=2.0, gain_span_db=16.0, scenario=S, box=box)
    assert c.box_call["pool"] == (space_filling(box.lower, box.upper, n=4, seed=7)
                                  + [box.coordinates(dataclasses.asdict(user))])
    assert c.box_call["family"] == "hinf" and c.box_call["budget"] == 9 and c.box_call["progress"] is progress
    assert c.box_call["tight"] is None


# --- _pi_points: the grid's demand and progress, and the per-demand check of grid points ---------------


def _cand(kp: float, *, gm: float, feasible: bool = True, rms: float = 1e-3, pm: float = 45.0) -> Candidate:
    return Candidate(kp=kp, corner_hz=8.0, radius=0.99, feasible=feasible, rms=rms if feasible else math.nan,
                     gain_margin_upper_db=gm, gain_margin_lower_db=-gm, phase_margin_deg=pm, mode_gain_db=-20.0)


GRID = [_cand(2.0, gm=9.0, rms=2e-3), _cand(4.0, gm=5.0, rms=1e-3), _cand(6.0, gm=2.0, feasible=False)]


def _x(c: Candidate) -> tuple[float, float, float]:
    return (math.log(c.kp), math.log(c.corner_hz), math.log(1.0 - c.radius))


class PiStandIns:
    """Fake grid screening and candidate evaluator; the demands' objectives kept for the test to call."""

    def __init__(self, monkeypatch, answers) -> None:  # type: ignore[no-untyped-def]
        self.grid_call: dict = {}
        self.evaluators: list = []
        self.asked: list[tuple[float, float, float]] = []
        self.searched: dict = {}
        outer = self

        def grid_search(s, tuning, *, kp, corner_hz, radius, progress=None, stage="grid"):  # type: ignore[no-untyped-def]
            outer.grid_call = dict(tuning=tuning, kp=kp, corner_hz=corner_hz, radius=radius, progress=progress,
                                   stage=stage)
            return None, list(GRID)

        class Evaluator:
            def __init__(self, s, tuning) -> None:  # type: ignore[no-untyped-def]
                outer.evaluators.append(tuning)

            def evaluate(self, kp, fi, r):  # type: ignore[no-untyped-def]
                outer.asked.append((kp, fi, r))
                return answers(kp)

        def search_demands(spec, pool, objective, **kw):  # type: ignore[no-untyped-def]
            outer.searched = dict(spec=spec, pool=pool, objective=objective, **kw)
            return {}

        monkeypatch.setattr(tm, "grid_search", grid_search)
        monkeypatch.setattr(tm, "CandidateEvaluator", Evaluator)
        monkeypatch.setattr(tm, "_search_demands", search_demands)


PI_SPEC = _spec(gain_margins_db=(8.0, 3.0), pi=TuningSpec(kp_grid=(2.0, 4.0, 6.0), corner_grid_hz=(8.0,),
                                                           radius_grid=(0.99,), duration=1.0))


def test_pi_grid_is_screened_at_the_loosest_demand_and_reports_progress_as_pi_notch(monkeypatch):
    st = PiStandIns(monkeypatch, lambda kp: _cand(kp, gm=9.0))
    progress = lambda stage, f: None  # noqa: E731
    points = tm._pi_points(S, PI_SPEC, progress)
    t = st.grid_call["tuning"]
    assert (t.min_gain_margin_db, t.min_phase_margin_deg) == (3.0, PM)
    assert st.grid_call["kp"] == (2.0, 4.0, 6.0) and st.grid_call["progress"] is progress
    assert st.grid_call["stage"] == "pi-notch"
    assert st.searched["pool"] == [_x(c) for c in GRID]
    # nothing found (the search stand-in finds nothing): each demand reported, not found, in the spec's order
    assert [(p.family, p.gain_margin_db, p.found) for p in points] == [("pi-notch", 8.0, False),
                                                                       ("pi-notch", 3.0, False)]


def test_pi_each_demand_screens_new_points_at_its_own_gain_margin(monkeypatch):
    st = PiStandIns(monkeypatch, lambda kp: _cand(kp, gm=9.0, rms=2e-3))
    tm._pi_points(S, PI_SPEC, None)
    f = st.searched["objective"](8.0)
    assert [(t.min_gain_margin_db, t.min_phase_margin_deg) for t in st.evaluators] == [(8.0, PM)]
    # a grid point that met the loosest demand and meets this one: only its rms is asked for, at its gains
    assert f(_x(GRID[0])) == 2e-3
    assert st.asked == [pytest.approx((2.0, 8.0, 0.99), rel=1e-12)]


def test_pi_a_grid_point_whose_known_margins_miss_the_demand_is_not_screened_again(monkeypatch):
    # the evaluator stand-in would call every point feasible: a grid point must be ruled out by its
    # own known margins (5 dB < 8 dB; not stable at all) before it is asked
    st = PiStandIns(monkeypatch, lambda kp: _cand(kp, gm=9.0))
    tm._pi_points(S, PI_SPEC, None)
    assert st.searched["objective"](8.0)(_x(GRID[1])) == math.inf
    assert st.searched["objective"](3.0)(_x(GRID[2])) == math.inf
    assert st.asked == []
    assert st.searched["objective"](3.0)(_x(GRID[1])) == 1e-3  # it does meet 3 dB


@pytest.mark.parametrize(("answer", "expected"), [
    (dict(feasible=True, rms=1.5e-3), 1.5e-3),
    (dict(feasible=False), math.inf),  # screened out: no run (NaN rms), counted infeasible
    (dict(feasible=False, rms=1.5e-3), math.inf),  # screened out: a run's rms does not count, whatever it is
    (dict(feasible=True, rms=math.inf), math.inf),  # a run that diverged
])
def test_pi_a_new_point_counts_only_if_the_evaluator_finds_it_feasible_with_a_finite_rms(monkeypatch, answer,
                                                                                         expected):
    def reply(kp):  # type: ignore[no-untyped-def]
        c = _cand(kp, gm=9.0, feasible=True, rms=answer.get("rms", math.nan))
        return dataclasses.replace(c, feasible=answer["feasible"])

    st = PiStandIns(monkeypatch, reply)
    tm._pi_points(S, PI_SPEC, None)
    x = (math.log(3.0), math.log(8.0), math.log(0.01))  # between grid points: a local search's step
    assert st.searched["objective"](8.0)(x) == expected
    assert st.asked == [pytest.approx((3.0, 8.0, 0.99), rel=1e-12)]


# --- _points: demands nothing met are reported, not found, and do not stop the rest ---------------------


def test_points_report_a_demand_not_found_and_go_on_to_the_next(no_test_runs):
    spec = _spec(gain_margins_db=(9.0, 4.0, 3.0))
    found = {4.0: ((5.0,), 5.0, RestartSpread((5.0, 5.1))), 3.0: ((3.5,), 3.5, RestartSpread((3.5,)))}
    out = tm._points("hinf", S, spec, found, lambda x: (("form", x), {"w": x[0]}))
    assert len(out) == 3
    missing = out[0]
    assert isinstance(missing, TradeoffPoint)
    assert (missing.family, missing.delay, missing.gain_margin_db) == ("hinf", 0.001, 9.0)
    assert missing.found is False and math.isnan(missing.training_rms) and missing.parameters == {}
    assert missing.design_file is None
    assert [(p.gain_margin_db, p.found, p.parameters) for p in out[1:]] == [(4.0, True, {"w": 5.0}),
                                                                            (3.0, True, {"w": 3.5})]
    assert no_test_runs == [("hinf", 4.0, ("form", (5.0,)), 5.0, {"w": 5.0}),
                            ("hinf", 3.0, ("form", (3.5,)), 3.5, {"w": 3.5})]


# --- _point: the test runs and the margins of one found design --------------------------------------------


def test_point_runs_the_spec_test_seeds_for_the_test_duration_and_takes_margins_at_the_loop_delay(monkeypatch):
    calls: dict = {}

    def evaluate_seeds(form, **kw):  # type: ignore[no-untyped-def]
        calls["seeds"] = dict(kw, form=form)
        return SimpleNamespace(mean=2.0e-3, std=1.0e-4)

    def fixed_gain_loop(s, form, **kw):  # type: ignore[no-untyped-def]
        calls["loop"] = dict(kw, scenario=s, form=form)
        return "the loop"

    margins = SimpleNamespace(to_dict=lambda: {"gain_margin_upper_db": 7.5})

    def loop_margins(loop):  # type: ignore[no-untyped-def]
        calls["margins"] = loop
        return margins

    monkeypatch.setattr(tm, "evaluate_seeds", evaluate_seeds)
    monkeypatch.setattr(tm, "fixed_gain_loop", fixed_gain_loop)
    monkeypatch.setattr(tm, "loop_margins", loop_margins)
    spec = _spec(test_seeds=(201, 202), test_duration=2.5, lqg=LQGTuningSpec(training_seed=7))
    spread = RestartSpread((1.9e-3, 2.2e-3))
    p = tm._point("lqg", S, spec, 8.0, "form", 1.9e-3, {"w": 1.0}, spread)
    assert calls["seeds"] == dict(form="form", scenario=S, seeds=(201, 202), duration=2.5, training_seed=7)
    assert S.loop_delay == pytest.approx(0.0015) and calls["loop"] == dict(scenario=S, form="form", delay=S.loop_delay)
    assert calls["margins"] == "the loop"
    assert p == TradeoffPoint("lqg", 0.001, 8.0, True, 1.9e-3, 2.0e-3, 1.0e-4, {"w": 1.0},
                              {"gain_margin_upper_db": 7.5}, spread.to_dict())


# --- tradeoff: each delay and sensor set reaches the families, the progress and the points -----------


@pytest.mark.filterwarnings("ignore::gimbalstab.errors.ConfigWarning")  # the preset's mode near Nyquist
def test_tradeoff_runs_each_family_at_each_delay_and_sensor_set_and_labels_them(monkeypatch):
    runs: list[tuple[str, float, bool]] = []

    def family(name):  # type: ignore[no-untyped-def]
        def run(s, spec, progress):  # type: ignore[no-untyped-def]
            runs.append((name, s.sampling.delay, s.base_gyro.enabled))
            if progress is not None:
                progress(f"{name} starts", 1.0)
            return [TradeoffPoint(name, s.sampling.delay, g, True, training_rms=1.0) for g in spec.gain_margins_db]
        return run

    for name, fn in (("lqg", "_lqg_points"), ("pi-notch", "_pi_points"), ("hinf", "_hinf_points")):
        monkeypatch.setattr(tm, fn, family(name))
    scenario = quiet_scenario()
    assert scenario.sampling.delay == 0.0
    spec = TradeoffSpec(delays=(0.001, 0.00125), gain_margins_db=(3.0, 6.0), families=("lqg", "hinf"),
                        sensors=("gyro", "gyro+base"))
    stages: list[str] = []
    out = tm.tradeoff(scenario, spec, progress=lambda stage, f: stages.append(stage))
    assert runs == [("lqg", 0.001, False), ("hinf", 0.001, False), ("lqg", 0.00125, False), ("hinf", 0.00125, False),
                    ("lqg", 0.001, True), ("hinf", 0.001, True), ("lqg", 0.00125, True), ("hinf", 0.00125, True)]
    assert stages == ["delta=1ms lqg starts", "delta=1ms hinf starts", "delta=1.25ms lqg starts",
                      "delta=1.25ms hinf starts", "delta=1ms gyro+base lqg starts", "delta=1ms gyro+base hinf starts",
                      "delta=1.25ms gyro+base lqg starts", "delta=1.25ms gyro+base hinf starts"]
    # two demands per run: every run's points carry its family, delay and sensor set
    assert [(p.sensors, p.family, p.delay) for p in out[::2]] == [
        (s, f, d) for s in ("gyro", "gyro+base") for d in (0.001, 0.00125) for f in ("lqg", "hinf")]
    assert [p.sensors for p in out] == ["gyro"] * 8 + ["gyro+base"] * 8


# --- the spec: training and test seeds kept apart, before any work -----------------------------------


@pytest.mark.parametrize("key", ["lqg", "pi"])
def test_a_training_seed_among_the_test_seeds_is_refused_for_either_family(key: str) -> None:
    tuning = LQGTuningSpec(training_seed=102) if key == "lqg" else TuningSpec(training_seed=102)
    with pytest.raises(ConfigError, match=rf"^{key}\.training_seed: is among the test seeds \[101, 102\], found 102$"):
        _spec(test_seeds=(101, 102), **{key: tuning})


def test_the_pi_notch_point_is_checked_against_its_own_training_seed(monkeypatch) -> None:
    given: dict = {}

    def evaluate_seeds(form, **kw):  # type: ignore[no-untyped-def]
        given[kw["training_seed"]] = form
        return SimpleNamespace(mean=1.0, std=0.0)

    monkeypatch.setattr(tm, "evaluate_seeds", evaluate_seeds)
    monkeypatch.setattr(tm, "fixed_gain_loop", lambda s, form, **kw: None)
    monkeypatch.setattr(tm, "loop_margins", lambda loop: SimpleNamespace(to_dict=dict))
    spec = _spec(test_seeds=(201,), lqg=LQGTuningSpec(training_seed=7), pi=TuningSpec(training_seed=9))
    for family in ("lqg", "hinf", "pi-notch"):
        tm._point(family, S, spec, 8.0, family, 1e-3, {}, RestartSpread((1e-3,)))
    assert given == {7: "hinf", 9: "pi-notch"}  # the LQG's seed for both box families, the PI's for the PI
