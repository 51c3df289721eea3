"""Tune a PI + notch: minimise the simulated LOS-rate rms on a training seed under margin limits.

The search runs over (Kp, integral corner frequency, notch pole radius): a coarse grid, screened
by the loop margins before anything is simulated, then a pattern search from the best grid
point in (log Kp, log f_i, log(1 - r)), halving its steps when no neighbour improves.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from gimbalstab.analysis.margins import (
    LoopMargins,
    continuous_plant_model,
    fixed_gain_loop,
    loop_margins,
)
from gimbalstab.analysis.psd import mode_band_hz
from gimbalstab.design.pi_notch import Notch, PINotchSpec, pi_notch_fixed_gain
from gimbalstab.errors import ConfigError, DesignError
from gimbalstab.params import Scenario
from gimbalstab.sim import sampled_plant
from gimbalstab.tuning.evaluate import MarginLimits, los_rate_rms
from gimbalstab.tuning.pattern import pattern_search

Progress = Callable[[str, float], None]


@dataclass(frozen=True, kw_only=True)
class TuningSpec(MarginLimits):
    """What the tuner may choose and what it must hold to.

    Attributes
    ----------
    min_gain_margin_db, min_phase_margin_deg
        The margins demanded (:class:`~gimbalstab.tuning.evaluate.MarginLimits`).
    gain_stabilise
        Also demand |L| <= ``max_mode_gain_db`` across the mode bands.
    mode_band_hz
        The bending-mode band, Hz (low, high); None (the default): the band of
        :func:`~gimbalstab.analysis.psd.mode_band_hz` around each of the scenario's modes.
    max_mode_gain_db
        Loop-gain ceiling in the mode band when ``gain_stabilise``, dB.
    notch_frequencies_hz
        The notches, Hz; all share the tuned pole radius. None (the default): one at each of
        the scenario's modes.
    kp_grid, corner_grid_hz, radius_grid
        The coarse grid.
    radius_max
        Upper bound of the radius in refinement.
    training_seed, duration
        The seed and length (s) of every training run.
    refine_halvings, max_evaluations
        Refinement stops after this many step halvings, or after simulating this many candidates.
    tracking_time
        Anti-windup tracking time T_t, s (None: 1 / w_i).
    """

    gain_stabilise: bool = False
    mode_band_hz: tuple[float, float] | None = None  # Hz; None: around each mode
    max_mode_gain_db: float = -6.0  # dB
    notch_frequencies_hz: tuple[float, ...] | None = None  # Hz; None: one at each mode
    kp_grid: tuple[float, ...] = (1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0, 5.0, 6.0)
    corner_grid_hz: tuple[float, ...] = (1.0, 2.0, 4.0, 6.0, 8.0, 12.0, 16.0, 24.0)  # Hz
    radius_grid: tuple[float, ...] = (0.3, 0.6, 0.8, 0.9, 0.95, 0.99)
    radius_max: float = 0.999
    training_seed: int = 1
    duration: float = 3.0  # s
    refine_halvings: int = 4
    max_evaluations: int = 80
    tracking_time: float | None = None  # s

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.mode_band_hz is not None and not 0 < self.mode_band_hz[0] < self.mode_band_hz[1]:
            raise ConfigError(f"must be (low, high) with 0 < low < high, found {self.mode_band_hz!r}", key="mode_band_hz")
        for name in ("kp_grid", "corner_grid_hz", "radius_grid"):
            values = getattr(self, name)
            if not values:
                raise ConfigError("must not be empty", key=name)
        for r in (*self.radius_grid, self.radius_max):
            if not 0 < r < 1:
                raise ConfigError(f"pole radius must lie in (0, 1), found {r!r}", key="radius_grid")
        if any(not k > 0 for k in self.kp_grid):
            raise ConfigError(f"gains must be > 0, found {self.kp_grid!r}", key="kp_grid")
        if any(not f > 0 for f in self.corner_grid_hz):
            raise ConfigError(f"corner frequencies must be > 0 Hz, found {self.corner_grid_hz!r}", key="corner_grid_hz")
        if not self.duration > 0:
            raise ConfigError(f"must be > 0 s, found {self.duration!r}", key="duration")

    def notches(self, scenario: Scenario) -> tuple[float, ...]:
        """The notch frequencies, Hz, for ``scenario``'s gimbal."""
        if self.notch_frequencies_hz is not None:
            return tuple(self.notch_frequencies_hz)
        return tuple(m.frequency_hz for m in scenario.gimbal.modes)

    def mode_bands(self, scenario: Scenario) -> tuple[tuple[float, float], ...]:
        """The bands, Hz, in which gain stabilisation caps |L|, for ``scenario``'s gimbal."""
        if self.mode_band_hz is not None:
            return (self.mode_band_hz,)
        return tuple(mode_band_hz(m.frequency_hz) for m in scenario.gimbal.modes)


@dataclass(frozen=True)
class Candidate:
    """One point of the search and what was found there.

    ``rms`` is the training LOS-rate rms (rad/s), NaN when the margins ruled the point out
    before simulation. ``mode_gain_db`` is the largest |L| in the mode band.
    """

    kp: float
    corner_hz: float
    radius: float
    feasible: bool
    rms: float
    gain_margin_upper_db: float
    gain_margin_lower_db: float
    phase_margin_deg: float
    mode_gain_db: float


@dataclass(frozen=True)
class TuningResult:
    """The tuned design.

    Attributes
    ----------
    spec
        The chosen PI + notch.
    margins
        Its loop margins (exact delay margin).
    training_rms
        LOS-rate rms on the training seed, rad/s.
    tuning
        The demands and settings of the search.
    candidates
        Every point tried, in order.
    """

    spec: PINotchSpec
    margins: LoopMargins
    training_rms: float
    tuning: TuningSpec
    candidates: tuple[Candidate, ...] = field(default_factory=tuple)


def make_spec(scenario: Scenario, tuning: TuningSpec, *, kp: float, corner_hz: float, radius: float) -> PINotchSpec:
    """The PI + notch at one point of the search space."""
    notches = tuple(Notch(frequency_hz=f, radius=radius) for f in tuning.notches(scenario))
    return PINotchSpec(
        kp=kp,
        integral_corner_hz=corner_hz,
        notches=notches,
        period=scenario.sampling.period,
        saturation=scenario.actuator.saturation,
        tracking_time=tuning.tracking_time,
    )


class CandidateEvaluator:
    """PI + notch candidates screened by their margins and simulated on the training seed, with a cache.

    Shared by the grid, the refinement and the error-versus-margin tradeoff
    (:mod:`gimbalstab.tuning.tradeoff`): ``screen`` checks a design's margins against the
    tuning spec, ``evaluate`` also simulates a feasible one (once per point).
    """

    def __init__(self, scenario: Scenario, tuning: TuningSpec) -> None:
        self.scenario, self.tuning = scenario, tuning
        self.plant = sampled_plant(scenario)
        self.continuous = continuous_plant_model(scenario)
        self.cache: dict[tuple[float, float, float], Candidate] = {}
        self.simulated = 0

    def screen(self, kp: float, fi: float, r: float) -> tuple[bool, LoopMargins, float]:
        t = self.tuning
        form = pi_notch_fixed_gain(make_spec(self.scenario, t, kp=kp, corner_hz=fi, radius=r))
        loop = fixed_gain_loop(self.scenario, form, continuous_plant=self.continuous, delay=self.scenario.loop_delay)
        m = loop_margins(loop, points=4000, exact_delay=False, gain_span_db=t.min_gain_margin_db + 6.0)
        bands = t.mode_bands(self.scenario)
        peak = max((float(np.max(np.abs(loop.response(np.linspace(lo, hi, 400))))) for lo, hi in bands), default=0.0)
        mode_db = float(20 * np.log10(peak)) if peak > 0 else -math.inf
        ok = t.demand.met_by_margins(m) and (not t.gain_stabilise or mode_db <= t.max_mode_gain_db)
        return ok, m, mode_db

    def evaluate(self, kp: float, fi: float, r: float, *, simulate: bool = True) -> Candidate:
        key = (round(kp, 10), round(fi, 10), round(r, 12))
        if key in self.cache and (not simulate or not math.isnan(self.cache[key].rms) or not self.cache[key].feasible):
            return self.cache[key]
        ok, m, mode_db = self.screen(kp, fi, r)
        rms = math.nan
        if ok and simulate:
            form = pi_notch_fixed_gain(make_spec(self.scenario, self.tuning, kp=kp, corner_hz=fi, radius=r))
            rms = los_rate_rms(form, scenario=self.scenario, plant=self.plant, seed=self.tuning.training_seed,
                               duration=self.tuning.duration)
            self.simulated += 1
        c = Candidate(kp, fi, r, ok, rms, m.gain_margin_upper_db, m.gain_margin_lower_db, m.phase_margin_deg, mode_db)
        self.cache[key] = c  # a point first screened, then simulated, keeps its first place
        return c


def grid_search(
    scenario: Scenario,
    tuning: TuningSpec,
    *,
    kp: Sequence[float],
    corner_hz: Sequence[float],
    radius: Sequence[float],
    progress: Progress | None = None,
    stage: str = "grid",
) -> tuple[Candidate | None, list[Candidate]]:
    """Screen every grid point by its margins, simulate the feasible ones, return the best and all."""
    search = CandidateEvaluator(scenario, tuning)
    return _grid(search, kp, corner_hz, radius, progress, stage)


def _grid(
    search: CandidateEvaluator, kp: Sequence[float], fi: Sequence[float], r: Sequence[float], progress: Progress | None, stage: str
) -> tuple[Candidate | None, list[Candidate]]:
    points = list(itertools.product(kp, fi, r))
    screened = []
    for i, (k, f, rr) in enumerate(points):
        screened.append(search.evaluate(k, f, rr, simulate=False))
        if progress is not None:
            progress(f"{stage} margins", (i + 1) / len(points))
    feasible = [c for c in screened if c.feasible]
    out = []
    for i, c in enumerate(feasible):
        out.append(search.evaluate(c.kp, c.corner_hz, c.radius))
        if progress is not None:
            progress(f"{stage} sims", (i + 1) / len(feasible))
    infeasible = [c for c in screened if not c.feasible]
    best = min(out, key=lambda c: c.rms) if out else None
    return best, out + infeasible


def _closest_miss(cands: list[Candidate], t: TuningSpec) -> str:
    stable = [c for c in cands if math.isfinite(c.gain_margin_upper_db)]
    if not stable:
        return "no grid point gives a stable loop"
    c = max(stable, key=lambda c: min(c.gain_margin_upper_db, -c.gain_margin_lower_db) + c.phase_margin_deg / 10)
    return (
        f"the closest is Kp = {c.kp:g}, f_i = {c.corner_hz:g} Hz, r = {c.radius:g} with GM "
        f"[{c.gain_margin_lower_db:.1f}, +{c.gain_margin_upper_db:.1f}] dB, PM {c.phase_margin_deg:.1f} deg"
        + (f", mode-band gain {c.mode_gain_db:.1f} dB" if t.gain_stabilise else "")
    )


def tune_pi_notch(scenario: Scenario, tuning: TuningSpec = TuningSpec(), *, progress: Progress | None = None) -> TuningResult:
    """Choose Kp, the integral corner and the notch radius for the least training LOS-rate rms.

    Parameters
    ----------
    scenario
        Plant, disturbances and conventions.
    tuning
        Demands, grid and settings.
    progress
        Called as ``progress(stage, fraction)``.

    Raises
    ------
    DesignError
        When no coarse-grid point meets the margin demands.
    ConfigError
        When a notch lies at or above Nyquist.

    Examples
    --------
    >>> from gimbalstab.config import load_scenario
    >>> s = load_scenario()  # the brassboard (it warns that its mode lies near Nyquist)
    >>> t = TuningSpec(kp_grid=(3.0,), corner_grid_hz=(8.0,), radius_grid=(0.99,), duration=1.0, refine_halvings=0)
    >>> round(tune_pi_notch(s, t).spec.kp, 3)
    3.0
    """
    make_spec(scenario, tuning, kp=1.0, corner_hz=1.0, radius=0.5)  # notch frequencies checked first
    search = CandidateEvaluator(scenario, tuning)
    best, cands = _grid(search, tuning.kp_grid, tuning.corner_grid_hz, tuning.radius_grid, progress, "grid")
    if best is None:
        raise DesignError(
            f"no PI + notch on the coarse grid meets GM >= {tuning.min_gain_margin_db:g} dB and PM >= "
            f"{tuning.min_phase_margin_deg:g} deg" + (f" with mode-band gain <= {tuning.max_mode_gain_db:g} dB"
                                                       if tuning.gain_stabilise else "")
            + f"; {_closest_miss(cands, tuning)}"
        )
    lo_r, hi_r = math.log(1 - tuning.radius_max), math.log(1 - 1e-3)
    budget = search.simulated + tuning.max_evaluations

    seen: dict[tuple[float, ...], Candidate] = {}

    def rms(y: tuple[float, ...]) -> float:
        c = seen[y] = search.evaluate(math.exp(y[0]), math.exp(y[1]), 1 - math.exp(y[2]))
        return c.rms if c.feasible else math.inf

    def report(halvings: int) -> None:
        if progress is not None:
            done = 1.0 - (budget - search.simulated) / tuning.max_evaluations
            progress("refine", min(1.0, max(halvings / max(tuning.refine_halvings, 1), done)))

    x0 = (math.log(best.kp), math.log(best.corner_hz), math.log(1 - best.radius))
    x, _ = pattern_search(
        rms,
        x0,
        steps=(0.15, 0.25, 0.4),
        levels=tuning.refine_halvings,
        value0=best.rms,
        budget_left=lambda: search.simulated < budget,
        clamp=lambda y: [y[0], y[1], min(max(y[2], lo_r), hi_r)],
        after_sweep=report,
    )
    best = seen.get(x, best) if x != x0 else best
    spec = make_spec(scenario, tuning, kp=best.kp, corner_hz=best.corner_hz, radius=best.radius)
    margins = loop_margins(fixed_gain_loop(scenario, pi_notch_fixed_gain(spec), delay=scenario.loop_delay))
    return TuningResult(spec=spec, margins=margins, training_rms=best.rms, tuning=tuning, candidates=tuple(search.cache.values()))
