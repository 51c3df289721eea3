"""The error-versus-margin trade-off: the best LOS-rate rms each family reaches at each gain margin.

For each computation delay delta and each family (the delay-aware LQG of
:mod:`gimbalstab.tuning.lqg`, and the PI + notch of :mod:`gimbalstab.tuning.search`), the
weight or gain grid is surveyed once: every point's margins at delta, and the training rms
of every point that meets the loosest demand. The best point at each demanded gain margin
is then run on test seeds distinct from the training seed. "Best" is best over the grid:
the figures are upper bounds on what each family can do at that margin.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from gimbalstab.analysis.margins import MarginDemand, continuous_plant_model, fixed_gain_loop, loop_margins
from gimbalstab.design.pi_notch import pi_notch_fixed_gain
from gimbalstab.errors import ConfigError, DesignError
from gimbalstab.params import Scenario
from gimbalstab.sim import sampled_plant
from gimbalstab.tuning.evaluate import DEFAULT_TEST_SEEDS, evaluate_seeds, los_rate_rms
from gimbalstab.tuning.pattern import pattern_search
from gimbalstab.tuning.lqg import LQGTuningSpec, best_candidate, design_with_weights, survey_lqg
from gimbalstab.tuning.search import Candidate, TuningSpec, CandidateEvaluator, grid_search, make_spec

Progress = Callable[[str, float], None]

GAIN_MARGINS_DB: tuple[float, ...] = (3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0)
FAMILIES = ("lqg", "pi-notch")


@dataclass(frozen=True)
class TradeoffPoint:
    """The best design of one family at one delay and one demanded gain margin.

    Attributes
    ----------
    family
        "lqg" or "pi-notch".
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

    def to_dict(self) -> dict[str, Any]:
        d = dataclasses.asdict(self)
        return {k: (None if isinstance(v, float) and math.isnan(v) else v) for k, v in d.items()}


@dataclass(frozen=True, kw_only=True)
class TradeoffSpec:
    """What the trade-off surveys: delays, margin demands, grids, training and test runs."""

    delays: tuple[float, ...]  # s, each in [0, T]
    gain_margins_db: tuple[float, ...] = GAIN_MARGINS_DB
    min_phase_margin_deg: float = 40.0
    lqg: LQGTuningSpec = LQGTuningSpec()
    pi: TuningSpec = TuningSpec()
    test_seeds: tuple[int, ...] = DEFAULT_TEST_SEEDS[:4]
    test_duration: float | None = None  # s; None: the scenario's duration
    refine: bool = True  # pattern-search each family's best grid point at each margin demand

    def __post_init__(self) -> None:
        if not self.gain_margins_db or not all(math.isfinite(g) and g >= 0 for g in self.gain_margins_db):
            raise ConfigError(f"must be a non-empty list of numbers >= 0 dB, found {self.gain_margins_db!r}", key="gain_margins_db")
        if not self.delays:
            raise ConfigError("need at least one delay", key="delays")
        if not 0 <= self.min_phase_margin_deg < 180:
            raise ConfigError(f"must lie in [0, 180) deg, found {self.min_phase_margin_deg!r}", key="min_phase_margin_deg")


Evaluate = Callable[[tuple[float, ...]], float]  # log-parameters -> training rms, inf if the margins fail


def refine(evaluate: Evaluate, x0: tuple[float, ...], *, step: float = 0.25, halvings: int = 4, budget: int = 80) -> tuple[tuple[float, ...], float]:
    """:func:`~gimbalstab.tuning.pattern.pattern_search` in log-parameters from a feasible start, with one step for all.

    The step halves ``halvings`` times; at most ``budget`` evaluations, ``x0``'s included.
    """
    spent = [0]

    def counted(x: tuple[float, ...]) -> float:
        spent[0] += 1
        return evaluate(x)

    return pattern_search(counted, x0, steps=[step] * len(x0), levels=halvings + 1,
                          budget_left=lambda: spent[0] < budget)


def _lqg_points(s: Scenario, spec: TradeoffSpec, progress: Progress | None) -> list[TradeoffPoint]:
    loosest = min(spec.gain_margins_db)
    pm = spec.min_phase_margin_deg
    tuning = dataclasses.replace(spec.lqg, min_gain_margin_db=loosest, min_phase_margin_deg=pm)
    cands = survey_lqg(
        s, tuning, simulate_if=lambda c: c.meets(MarginDemand(gain_margin_db=loosest, phase_margin_deg=pm)), progress=progress
    )
    cp = continuous_plant_model(s)
    plant = sampled_plant(s)
    out = []
    for g in spec.gain_margins_db:
        best = best_candidate(cands, MarginDemand(gain_margin_db=g, phase_margin_deg=pm))
        if best is None:
            out.append(TradeoffPoint("lqg", s.sampling.delay, g, False))
            continue

        def weights(x: tuple[float, ...]) -> dict[str, float]:
            return {"control_weight": math.exp(x[0]), "process_noise": math.exp(x[1]),
                    "input_noise": math.expm1(x[2]) if x[2] > 0 else 0.0}

        def evaluate(x: tuple[float, ...], g: float = g) -> float:
            try:
                form = design_with_weights(s, **weights(x)).controller()
            except DesignError:
                return math.inf
            m = loop_margins(fixed_gain_loop(s, form, continuous_plant=cp, delay=s.sampling.delay),
                             points=3000, exact_delay=False, gain_span_db=g + 6.0)
            if not MarginDemand(gain_margin_db=g, phase_margin_deg=pm).met_by_margins(m):
                return math.inf
            return los_rate_rms(form, scenario=s, plant=plant, seed=spec.lqg.training_seed, duration=spec.lqg.duration)

        x0 = (math.log(best.control_weight), math.log(best.process_noise), math.log1p(best.input_noise))
        x, rms = refine(evaluate, x0) if spec.refine else (x0, best.rms)
        w = weights(x)
        form = design_with_weights(s, **w).controller()
        out.append(_point("lqg", s, spec, g, form, rms, {
            "control_weight": w["control_weight"], "process_noise_psd": w["process_noise"],
            "input_noise_psd": w["input_noise"],
        }))
    return out


def _pi_points(s: Scenario, spec: TradeoffSpec, progress: Progress | None) -> list[TradeoffPoint]:
    loosest = min(spec.gain_margins_db)
    pm = spec.min_phase_margin_deg
    tuning = dataclasses.replace(spec.pi, min_gain_margin_db=loosest, min_phase_margin_deg=pm)
    _, cands = grid_search(
        s, tuning, kp=tuning.kp_grid, corner_hz=tuning.corner_grid_hz, radius=tuning.radius_grid,
        progress=progress, stage="pi-notch",
    )
    out = []
    for g in spec.gain_margins_db:
        ok = [c for c in cands if _pi_meets(c, g, pm) and math.isfinite(c.rms)]
        if not ok:
            out.append(TradeoffPoint("pi-notch", s.sampling.delay, g, False))
            continue
        best = min(ok, key=lambda c: c.rms)
        search = CandidateEvaluator(s, dataclasses.replace(tuning, min_gain_margin_db=g))

        def gains(x: tuple[float, ...]) -> tuple[float, float, float]:
            radius = min(max(1.0 - math.exp(x[2]), 0.05), tuning.radius_max)
            return math.exp(x[0]), math.exp(x[1]), radius

        def evaluate(x: tuple[float, ...], search: CandidateEvaluator = search) -> float:
            c = search.evaluate(*gains(x))
            return c.rms if c.feasible and math.isfinite(c.rms) else math.inf

        x0 = (math.log(best.kp), math.log(best.corner_hz), math.log(1.0 - best.radius))
        x, rms = refine(evaluate, x0) if spec.refine else (x0, best.rms)
        kp, fi, r = gains(x)
        form = pi_notch_fixed_gain(make_spec(s, tuning, kp=kp, corner_hz=fi, radius=r))
        out.append(_point("pi-notch", s, spec, g, form, rms, {
            "kp": kp, "integral_corner_hz": fi, "notch_radius": r,
        }))
    return out


def _pi_meets(c: Candidate, g: float, pm: float) -> bool:
    return MarginDemand(gain_margin_db=g, phase_margin_deg=pm).met_by(
        stable=c.feasible, gain_margin_upper_db=c.gain_margin_upper_db, gain_margin_lower_db=c.gain_margin_lower_db,
        phase_margin_deg=c.phase_margin_deg)


def _point(family: str, s: Scenario, spec: TradeoffSpec, g: float, form: Any, training: float,
           params: dict[str, float]) -> TradeoffPoint:
    ev = evaluate_seeds(form, scenario=s, seeds=spec.test_seeds, duration=spec.test_duration,
                        training_seed=spec.lqg.training_seed)
    margins = loop_margins(fixed_gain_loop(s, form, delay=s.sampling.delay))
    return TradeoffPoint(family, s.sampling.delay, g, True, training, ev.mean, ev.std, params, margins.to_dict())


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
    for delay in spec.delays:
        s = dataclasses.replace(scenario, sampling=dataclasses.replace(scenario.sampling, delay=float(delay)))
        tag = f"delta={delay * 1e3:g}ms"
        out += envelope(_lqg_points(s, spec, None if progress is None else lambda st, f: progress(f"{tag} {st}", f)))
        out += envelope(_pi_points(s, spec, None if progress is None else lambda st, f: progress(f"{tag} {st}", f)))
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


def best_by(points: Sequence[TradeoffPoint], *, family: str, delay: float, gain_margin_db: float) -> TradeoffPoint:
    """The point of one family, delay and margin demand."""
    for p in points:
        if p.family == family and p.delay == delay and p.gain_margin_db == gain_margin_db:
            return p
    raise ConfigError(f"no trade-off point for {family} at delay {delay} s and GM {gain_margin_db} dB")
