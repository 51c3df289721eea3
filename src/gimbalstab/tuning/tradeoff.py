"""The error-versus-margin trade-off: the best LOS-rate rms each family reaches at each gain margin.

For each computation delay delta and each family (the delay-aware LQG of
:mod:`gimbalstab.tuning.lqg_space`, the PI + notch of :mod:`gimbalstab.tuning.search`, and
the H-infinity mixed-sensitivity design of :mod:`gimbalstab.tuning.hinf_space`), a pool of
starts is screened once: a scrambled Sobol set over the LQG's weights together with the LQG
tuner's weight grid, the PI + notch's gain grid, and a Sobol set over the H-infinity weights. At each demanded gain margin, the strictest first, a pattern search
runs from the few best starts that meet it and from the next stricter demand's best (the
LQG's on its margin boundary, :mod:`gimbalstab.tuning.tight`, and its best polished); the
spread of the values they reach says whether the search has converged. Each demand's best
is then run on test seeds distinct from the training seed. "Best" is best found: the
figures are upper bounds on what each family can do at that margin.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from gimbalstab.analysis.margins import MarginDemand, continuous_plant_model, fixed_gain_loop, loop_margins
from gimbalstab.design.fixed_gain import FixedGainForm
from gimbalstab.design.pi_notch import pi_notch_fixed_gain
from gimbalstab.errors import ConfigError, DesignError
from gimbalstab.params import Scenario
from gimbalstab.sim import sampled_plant
from gimbalstab.tuning.evaluate import DEFAULT_TEST_SEEDS, evaluate_seeds, los_rate_rms
from gimbalstab.design.hinf import HinfWeights
from gimbalstab.threads import one_blas_thread
from gimbalstab.tuning.hinf_space import HinfObjective, HinfSearchBox
from gimbalstab.tuning.lqg import LQGTuningSpec
from gimbalstab.tuning.lqg_space import LQGObjective, LQGSearchBox
from gimbalstab.tuning.multistart import Point, RestartSpread, best_starts, multistart, space_filling
from gimbalstab.tuning.objective import DesignObjective, WeightBox
from gimbalstab.tuning.pattern import pattern_search
from gimbalstab.tuning.tight import TightObjective, tight_multistart
from gimbalstab.tuning.search import Candidate, TuningSpec, CandidateEvaluator, grid_search, make_spec

Progress = Callable[[str, float], None]

GAIN_MARGINS_DB: tuple[float, ...] = (3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0)
FAMILIES = ("lqg", "pi-notch", "hinf")
#: The sensor sets: the LOS gyro alone (the paper's), or with a base gyro and its friction feed-forward
#: (docs/base-sensor.md). Every family of a run gets the same set.
SENSORS = ("gyro", "gyro+base")
DEFAULT_STARTS = 512  # Sobol points over the LQG's weights
DEFAULT_HINF_STARTS = 64  # Sobol points over the H-infinity weights
DEFAULT_RESTARTS = 3  # local searches per demand from the best starts
TRAINING_DURATION = 20.0  # s: as long as a test run, so that a design is not chosen for one short run's luck
POLISH_STEP = 0.25  # the polish of each demand's best starts at this fraction of the restarts' first step ...
POLISH_HALVINGS = 3  # ... and halves it this often
TIGHT_REACH = math.log(100.0)  # how far outside the box's R_u range the margin boundary is looked for
TRADEOFF_DESIGNS = "designs"  # the folder of a tradeoff directory that holds one design file per found point


def design_file_name(family: str, *, delay: float, gain_margin_db: float, sensors: str = "gyro") -> str:
    """The file name of one trade-off point's design, e.g. ``lqg_delay1ms_gm6dB.toml`` (``lqg_base_...`` with a base gyro)."""
    tag = "" if sensors == "gyro" else "_base"
    return f"{family}{tag}_delay{delay * 1e3:g}ms_gm{gain_margin_db:g}dB.toml"


def with_sensors(scenario: Scenario, sensors: str) -> Scenario:
    """The scenario with the base gyro and its feed-forward on (``"gyro+base"``) or off (``"gyro"``)."""
    if sensors not in SENSORS:
        raise ConfigError(f"must be one of {', '.join(SENSORS)}, found {sensors!r}", key="sensors")
    return dataclasses.replace(scenario, base_gyro=dataclasses.replace(scenario.base_gyro, enabled=sensors != "gyro"))


#: The largest gain margin a trade-off demands, dB: beyond 60 dB (x1000) no loop keeps the gain to stabilise.
MAX_GAIN_MARGIN_DB = 60.0
#: The most Sobol starts of one family's search: each is a design and its margins.
MAX_STARTS = 2**16

@dataclass(frozen=True)
class TradeoffPoint:
    """The best design of one family at one delay and one demanded gain margin.

    Attributes
    ----------
    family
        "lqg", "pi-notch" or "hinf".
    delay
        delta, s.
    gain_margin_db
        The demanded gain margin (both ways), dB; the phase margin demand is common.
    found
        Whether any grid point meets the demand.
    training_rms
        LOS-rate rms on the training seed, rad/s (NaN if not found).
    test_mean, test_std
        LOS-rate rms over the test seeds, rad/s.
    parameters
        The chosen weights or gains.
    margins
        The chosen loop's margins (:meth:`LoopMargins.to_dict`, exact delay margin).
    restarts
        The training rms reached from each start (:meth:`RestartSpread.to_dict`): best,
        median, worst, and whether they agree to 3 %.
    sensors
        The sensor set (:data:`SENSORS`) every run of the point had.
    """

    family: str
    delay: float
    gain_margin_db: float
    found: bool
    training_rms: float = math.nan
    test_mean: float = math.nan
    test_std: float = math.nan
    parameters: dict[str, float] = dataclasses.field(default_factory=dict)
    margins: dict[str, object] = dataclasses.field(default_factory=dict)
    restarts: dict[str, object] = dataclasses.field(default_factory=dict)
    sensors: str = "gyro"

    @property
    def design_file(self) -> str | None:
        """Where ``gimbalstab tradeoff`` writes this point's design, relative to its directory (None if not found)."""
        if not self.found:
            return None
        name = design_file_name(self.family, delay=self.delay, gain_margin_db=self.gain_margin_db, sensors=self.sensors)
        return f"{TRADEOFF_DESIGNS}/{name}"

    def to_dict(self) -> dict[str, Any]:
        d = dataclasses.asdict(self)
        return {k: (None if isinstance(v, float) and math.isnan(v) else v) for k, v in d.items()}


@dataclass(frozen=True, kw_only=True)
class TradeoffSpec:
    """What the trade-off surveys: delays, margin demands, grids, training and test runs.

    The LQG and the H-infinity family train on ``lqg``'s seed and duration, the PI + notch on
    ``pi``'s; neither training seed may be among ``test_seeds``.
    """

    delays: tuple[float, ...]  # s, each in [0, T]
    gain_margins_db: tuple[float, ...] = GAIN_MARGINS_DB
    min_phase_margin_deg: float = 40.0
    lqg: LQGTuningSpec = LQGTuningSpec(duration=TRAINING_DURATION)
    pi: TuningSpec = TuningSpec(duration=TRAINING_DURATION)
    test_seeds: tuple[int, ...] = DEFAULT_TEST_SEEDS[:4]
    test_duration: float | None = None  # s; None: the scenario's duration
    refine: bool = True  # pattern-search from each start at each margin demand
    lqg_box: LQGSearchBox = LQGSearchBox()
    starts: int = DEFAULT_STARTS  # Sobol points over the LQG's box (a power of two)
    restarts: int = DEFAULT_RESTARTS  # local searches per demand from the best starts, plus the stricter demand's best
    refine_budget: int = 100  # evaluations per local search (the PI + notch's)
    lqg_refine_budget: int = 40  # evaluations per margin-tight local search of the LQG (each a few margin screenings)
    polish_budget: int = 60  # evaluations of the polish of each demand's best LQG design
    refine_step: float = 0.5  # first step of the local search, in log-parameters; it halves 4 times
    families: tuple[str, ...] = FAMILIES
    hinf_box: HinfSearchBox = HinfSearchBox()
    hinf_starts: int = DEFAULT_HINF_STARTS  # Sobol points over the H-infinity box (a power of two)
    hinf_refine_budget: int = 40  # evaluations per local search of the H-infinity family
    hinf_start: HinfWeights | None = None  # the user's weights: one more start (must have a design)
    sensors: tuple[str, ...] = ("gyro",)  # the sensor sets (SENSORS) to survey, each for every family

    def __post_init__(self) -> None:
        if not self.families or any(f not in FAMILIES for f in self.families):
            raise ConfigError(f"must be some of {', '.join(FAMILIES)}, found {', '.join(self.families) or 'none'}",
                              key="families")
        if not self.sensors or any(x not in SENSORS for x in self.sensors) or len(set(self.sensors)) != len(self.sensors):
            raise ConfigError(f"must be some of {', '.join(SENSORS)}, found {', '.join(self.sensors) or 'none'}",
                              key="sensors")
        if not self.gain_margins_db or not all(math.isfinite(g) and g >= 0 for g in self.gain_margins_db):
            raise ConfigError(f"must be a non-empty list of numbers >= 0 dB, found {self.gain_margins_db!r}", key="gain_margins_db")
        if max(self.gain_margins_db) > MAX_GAIN_MARGIN_DB:
            raise ConfigError(f"each must be at most {MAX_GAIN_MARGIN_DB:g} dB (a loop gain that may grow {10 ** (MAX_GAIN_MARGIN_DB / 20):g}"
                              f" times), found {max(self.gain_margins_db):g}", key="gain_margins_db")
        if not self.delays:
            raise ConfigError("need at least one delay", key="delays")
        for key, seed in (("lqg.training_seed", self.lqg.training_seed), ("pi.training_seed", self.pi.training_seed)):
            if seed in self.test_seeds:  # a design must not be judged on the seed it was tuned on
                raise ConfigError(f"is among the test seeds {list(self.test_seeds)}, found {seed}", key=key)
        if not 0 <= self.min_phase_margin_deg < 180:
            raise ConfigError(f"must lie in [0, 180) deg, found {self.min_phase_margin_deg!r}", key="min_phase_margin_deg")
        if not (math.isfinite(self.refine_step) and self.refine_step > 0):
            raise ConfigError(f"must be > 0, found {self.refine_step!r}", key="refine_step")
        for name in ("starts", "restarts", "refine_budget", "lqg_refine_budget", "polish_budget", "hinf_starts",
                     "hinf_refine_budget"):
            if not getattr(self, name) >= 1:
                raise ConfigError(f"must be >= 1, found {getattr(self, name)!r}", key=name)
        for name in ("starts", "hinf_starts"):
            n = getattr(self, name)
            if n > MAX_STARTS:
                raise ConfigError(f"must be at most {MAX_STARTS} (each start is a design and its margins), found {n}",
                                  key=name)
            if n & (n - 1):
                raise ConfigError(f"must be a power of two (a Sobol sequence's balance), found {n}", key=name)


Evaluate = Callable[[tuple[float, ...]], float]  # log-parameters -> training rms, inf if the margins fail


def refine(evaluate: Evaluate, x0: tuple[float, ...], *, step: float = 0.25, halvings: int = 4, budget: int = 80) -> tuple[tuple[float, ...], float]:
    """:func:`~gimbalstab.tuning.pattern.pattern_search` (with pattern moves) in log-parameters from a feasible start, one step for all.

    The step halves ``halvings`` times. No sweep starts once ``budget`` evaluations, ``x0``'s
    included, are spent, so the last sweep can end up to 2 n + 1 evaluations past it (n
    parameters).
    """
    spent = [0]

    def counted(x: tuple[float, ...]) -> float:
        spent[0] += 1
        return evaluate(x)

    return pattern_search(counted, x0, steps=[step] * len(x0), levels=halvings + 1,
                          budget_left=lambda: spent[0] < budget, pattern_moves=True)


def _search_demands(
    spec: TradeoffSpec,
    pool: Sequence[Point],
    objective: Callable[[float], Evaluate],
    *,
    budget: int | None = None,
    tight: Callable[[float], TightObjective] | None = None,
) -> dict[float, tuple[Point, float, RestartSpread]]:
    """Each demand's multi-start search, the strictest first; demands nothing meets are left out.

    The restarts at a demand are the ``spec.restarts`` pool points of least training rms that
    meet it, and the best design of the next stricter demand (which meets this one too). With
    ``tight`` (the demand's margin-tight objective), the restarts run in margin-tight
    coordinates and the best is polished with a shorter step (:func:`tight_multistart`).
    """
    found: dict[float, tuple[Point, float, RestartSpread]] = {}
    winner: Point | None = None
    for g in sorted(set(spec.gain_margins_db), reverse=True):
        f = objective(g)
        starts = best_starts({x: f(x) for x in pool}, count=spec.restarts) + ([winner] if winner is not None else [])
        if not starts:
            continue

        n = spec.refine_budget if budget is None else budget

        def local(e: Evaluate, x0: Point) -> tuple[Point, float]:
            return refine(e, x0, step=spec.refine_step, budget=n) if spec.refine else (x0, e(x0))

        def polish(e: Evaluate, x0: Point) -> tuple[Point, float]:  # a shorter step from the restarts' best
            return refine(e, x0, step=spec.refine_step * POLISH_STEP, halvings=POLISH_HALVINGS, budget=spec.polish_budget)

        if tight is None:
            found[g] = multistart(f, starts, refine=local)
        else:
            found[g] = tight_multistart(tight(g), starts, refine=local, polish=polish if spec.refine else None)
        winner = found[g][0]
    return found


def _lqg_points(s: Scenario, spec: TradeoffSpec, progress: Progress | None) -> list[TradeoffPoint]:
    box = spec.lqg_box
    with one_blas_thread():  # small designs and eigenvalue problems: BLAS threads only wait for a core
        objective = LQGObjective(s, box, training_seed=spec.lqg.training_seed, duration=spec.lqg.duration,
                                 gain_span_db=_gain_span(spec))
        pool = space_filling(box.lower, box.upper, n=spec.starts, seed=spec.lqg.training_seed) + box.grid_starts(spec.lqg)
        i = box.names.index("control_weight")  # R_u buys margin as it rises: the search runs on the boundary

        def tight(g: float) -> TightObjective:
            demand = MarginDemand(gain_margin_db=g, phase_margin_deg=spec.min_phase_margin_deg)
            return TightObjective(objective, demand, index=i, lo=box.lower[i] - TIGHT_REACH, hi=box.upper[i] + TIGHT_REACH)

        return _box_points("lqg", s, spec, objective, box, pool, progress, budget=spec.lqg_refine_budget, tight=tight)


def _hinf_points(s: Scenario, spec: TradeoffSpec, progress: Progress | None) -> list[TradeoffPoint]:
    box = spec.hinf_box
    with one_blas_thread():  # a synthesis is a few small Riccati equations: BLAS threads only wait for a core
        objective = HinfObjective(s, box, training_seed=spec.lqg.training_seed, duration=spec.lqg.duration,
                                  gain_span_db=_gain_span(spec))
        pool = space_filling(box.lower, box.upper, n=spec.hinf_starts, seed=spec.lqg.training_seed)
        if spec.hinf_start is not None:
            pool.append(box.coordinates(dataclasses.asdict(spec.hinf_start)))
        return _box_points("hinf", s, spec, objective, box, pool, progress, budget=spec.hinf_refine_budget)


def _gain_span(spec: TradeoffSpec) -> float:
    """How far the margin screening resolves gain margins, dB: past the strictest demand."""
    return max(max(spec.gain_margins_db), 10.0) + 6.0


def _box_points(family: str, s: Scenario, spec: TradeoffSpec, objective: DesignObjective, box: WeightBox,
                pool: list[Point], progress: Progress | None, *, budget: int,
                tight: Callable[[float], TightObjective] | None = None) -> list[TradeoffPoint]:
    """A weight-box family's points: the pool screened once, then each demand's multi-start search."""
    pm = spec.min_phase_margin_deg
    loosest = MarginDemand(gain_margin_db=min(spec.gain_margins_db), phase_margin_deg=pm)
    for i, x in enumerate(pool):  # screen the pool once (and simulate what meets the loosest demand)
        objective.value(x, loosest)
        if progress is not None:
            progress(f"{family} starts", (i + 1) / len(pool))

    def at(g: float) -> Evaluate:
        demand = MarginDemand(gain_margin_db=g, phase_margin_deg=pm)
        return lambda x: objective.value(x, demand)

    def design(x: Point) -> tuple[FixedGainForm, dict[str, float]]:
        form = objective.screen(x).form
        if form is None:  # a feasible point has a design: this is a bug, not a user's error
            raise DesignError(f"the trade-off's point {x} has no design")
        return form, box.weights(x)

    return _points(family, s, spec, _search_demands(spec, pool, at, budget=budget, tight=tight), design)


def _pi_points(s: Scenario, spec: TradeoffSpec, progress: Progress | None) -> list[TradeoffPoint]:
    loosest = min(spec.gain_margins_db)
    pm = spec.min_phase_margin_deg
    tuning = dataclasses.replace(spec.pi, min_gain_margin_db=loosest, min_phase_margin_deg=pm)
    _, cands = grid_search(
        s, tuning, kp=tuning.kp_grid, corner_hz=tuning.corner_grid_hz, radius=tuning.radius_grid,
        progress=progress, stage="pi-notch",
    )
    grid: dict[Point, Candidate] = {(math.log(c.kp), math.log(c.corner_hz), math.log(1.0 - c.radius)): c for c in cands}

    def gains(x: Point) -> tuple[float, float, float]:
        radius = min(max(1.0 - math.exp(x[2]), 0.05), tuning.radius_max)
        return math.exp(x[0]), math.exp(x[1]), radius

    def at(g: float) -> Evaluate:
        search = CandidateEvaluator(s, dataclasses.replace(tuning, min_gain_margin_db=g))

        def evaluate(x: Point) -> float:
            c = grid.get(x)  # a grid point's margins are known: only its rms is needed
            if c is not None and not (_pi_meets(c, g, pm) and math.isfinite(c.rms)):
                return math.inf
            c = search.evaluate(*gains(x))
            return c.rms if c.feasible and math.isfinite(c.rms) else math.inf

        return evaluate

    def design(x: Point) -> tuple[FixedGainForm, dict[str, float]]:
        kp, fi, r = gains(x)
        form = pi_notch_fixed_gain(make_spec(s, tuning, kp=kp, corner_hz=fi, radius=r))
        return form, {"kp": kp, "integral_corner_hz": fi, "notch_radius": r}

    return _points("pi-notch", s, spec, _search_demands(spec, list(grid), at), design)


def _points(family: str, s: Scenario, spec: TradeoffSpec, found: dict[float, tuple[Point, float, RestartSpread]],
            design: Callable[[Point], tuple[FixedGainForm, dict[str, float]]]) -> list[TradeoffPoint]:
    """Each demand's point: the search's best design run on the test seeds, or not found."""
    out = []
    for g in spec.gain_margins_db:
        if g not in found:
            out.append(TradeoffPoint(family, s.sampling.delay, g, False))
            continue
        x, rms, spread = found[g]
        form, params = design(x)
        out.append(_point(family, s, spec, g, form, rms, params, spread))
    return out


def _pi_meets(c: Candidate, g: float, pm: float) -> bool:
    return MarginDemand(gain_margin_db=g, phase_margin_deg=pm).met_by(
        stable=c.feasible, gain_margin_upper_db=c.gain_margin_upper_db, gain_margin_lower_db=c.gain_margin_lower_db,
        phase_margin_deg=c.phase_margin_deg)


def _point(family: str, s: Scenario, spec: TradeoffSpec, g: float, form: FixedGainForm, training: float,
           params: dict[str, float], spread: RestartSpread) -> TradeoffPoint:
    training_seed = spec.pi.training_seed if family == "pi-notch" else spec.lqg.training_seed  # hinf trains as the LQG
    ev = evaluate_seeds(form, scenario=s, seeds=spec.test_seeds, duration=spec.test_duration,
                        training_seed=training_seed)
    margins = loop_margins(fixed_gain_loop(s, form, delay=s.loop_delay))
    return TradeoffPoint(family, s.sampling.delay, g, True, training, ev.mean, ev.std, params, margins.to_dict(),
                         spread.to_dict())


def tradeoff(scenario: Scenario, spec: TradeoffSpec, *, progress: Progress | None = None) -> list[TradeoffPoint]:
    """The best LOS-rate rms of each family against the demanded gain margin, at each delay.

    Parameters
    ----------
    scenario
        Plant and conventions; its ``sampling.delay`` is replaced by each of ``spec.delays``.
    spec
        Delays, margin demands, grids and runs.
    progress
        Called as ``progress(stage, fraction)``.
    """
    out: list[TradeoffPoint] = []
    for sensors in spec.sensors:  # the same families, delays and demands with each sensor set
        for delay in spec.delays:
            s = dataclasses.replace(with_sensors(scenario, sensors),
                                    sampling=dataclasses.replace(scenario.sampling, delay=float(delay)))
            tag = f"delta={delay * 1e3:g}ms" + ("" if sensors == "gyro" else f" {sensors}")
            for family in spec.families:
                run = {"lqg": _lqg_points, "pi-notch": _pi_points, "hinf": _hinf_points}[family]
                found = run(s, spec, None if progress is None else lambda st, f: progress(f"{tag} {st}", f))
                out += [dataclasses.replace(p, sensors=sensors) for p in envelope(found)]
    return out


def envelope(points: Sequence[TradeoffPoint]) -> list[TradeoffPoint]:
    """Each demand's point is the best found (least training rms) at that demand or a stricter one.

    A design that holds a stricter margin holds the looser one too, so a local search that
    stalled at a loose demand must not report worse than one run at a stricter demand.
    """
    out = []
    for p in points:
        stricter = [q for q in points if q.found and q.gain_margin_db >= p.gain_margin_db]
        if not stricter:
            out.append(p)
            continue
        best = min(stricter, key=lambda q: q.training_rms)
        out.append(dataclasses.replace(best, gain_margin_db=p.gain_margin_db))
    return out


def best_by(points: Sequence[TradeoffPoint], *, family: str, delay: float, gain_margin_db: float,
            sensors: str = "gyro") -> TradeoffPoint:
    """The point of one family, delay, margin demand and sensor set."""
    for p in points:
        if p.family == family and p.delay == delay and p.gain_margin_db == gain_margin_db and p.sensors == sensors:
            return p
    raise ConfigError(f"no trade-off point for {family} at delay {delay} s and GM {gain_margin_db} dB")
