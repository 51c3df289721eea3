"""The LQG family as a search space: a box of weights, and its objective with one cache for every demand.

A point is a tuple of coordinates: log R_u, log Q, log(1 + q) and log(1 + w_m), so that the
LTR weight q and the mode weight w_m may be 0 (off). The measurement noise R stays the
scenario's: the Kalman gain depends on Q and q only through Q/R and q/R, so with both free
a free R would add no design (``tests/tuning/test_lqg_space.py`` checks it).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, fields

from gimbalstab.analysis.margins import LoopMargins, MarginDemand, continuous_plant_model, fixed_gain_loop, loop_margins
from gimbalstab.design.fixed_gain import FixedGainForm
from gimbalstab.errors import ConfigError, DesignError
from gimbalstab.params import Scenario
from gimbalstab.sim import sampled_plant
from gimbalstab.tuning.evaluate import los_rate_rms
from gimbalstab.tuning.lqg import LQGTuningSpec, design_with_weights
from gimbalstab.tuning.multistart import Point

_LOG1P = frozenset({"input_noise_psd", "mode_weight"})  # may be 0: searched in log(1 + w)


@dataclass(frozen=True, kw_only=True)
class LQGSearchBox:
    """The range of each LQG weight that the trade-off searches, (low, high); low == high holds it fixed.

    Attributes
    ----------
    control_weight
        R_u, (rad/s)^2/V^2.
    process_noise_psd
        Q of the friction random walk, (in-oz)^2/s.
    input_noise_psd
        LTR input-torque noise PSD q, (in-oz)^2/Hz (0: no LTR).
    mode_weight
        w_m, the LQR weight on the modes' rate (0: the paper's cost).
    """

    control_weight: tuple[float, float] = (1e-8, 3e-4)  # (rad/s)^2/V^2
    process_noise_psd: tuple[float, float] = (10.0, 1000.0)  # (in-oz)^2/s
    input_noise_psd: tuple[float, float] = (0.0, 1000.0)  # (in-oz)^2/Hz
    mode_weight: tuple[float, float] = (0.0, 100.0)  # dimensionless

    def __post_init__(self) -> None:
        for f in fields(self):
            lo, hi = getattr(self, f.name)
            least = "0" if f.name in _LOG1P else "a positive number"
            if not (math.isfinite(lo) and math.isfinite(hi) and lo <= hi and (lo >= 0 if f.name in _LOG1P else lo > 0)):
                raise ConfigError(f"must be (low, high) with {least} <= low <= high, found {(lo, hi)!r}", key=f.name)

    @property
    def names(self) -> tuple[str, ...]:
        """The weights, in coordinate order."""
        return tuple(f.name for f in fields(self))

    def coordinates(self, weights: dict[str, float]) -> Point:
        """The search coordinates of ``weights``."""
        return tuple(math.log1p(weights[n]) if n in _LOG1P else math.log(weights[n]) for n in self.names)

    def weights(self, x: Point) -> dict[str, float]:
        """The weights at coordinates ``x``; a log(1 + w) below 0 is w = 0."""
        return {n: (math.expm1(max(v, 0.0)) if n in _LOG1P else math.exp(v)) for n, v in zip(self.names, x)}

    def grid_starts(self, tuning: LQGTuningSpec) -> list[Point]:
        """The points of the LQG tuner's weight grid that lie in the box, at the box's least mode weight.

        The grid's corners (q = 0, the least Q) are where a Sobol set puts few points and where
        strict margin demands put their best designs.
        """
        out = []
        for ru, q, ltr in itertools.product(tuning.control_weight_grid, tuning.process_noise_grid, tuning.input_noise_grid):
            w = {"control_weight": ru, "process_noise_psd": q, "input_noise_psd": ltr, "mode_weight": self.mode_weight[0]}
            if all(getattr(self, n)[0] <= w[n] <= getattr(self, n)[1] for n in self.names):
                out.append(self.coordinates(w))
        return out

    @property
    def lower(self) -> Point:
        return self.coordinates({n: getattr(self, n)[0] for n in self.names})

    @property
    def upper(self) -> Point:
        return self.coordinates({n: getattr(self, n)[1] for n in self.names})


@dataclass(frozen=True)
class Screened:
    """One design: its fixed-gain form (None if it has no solution) and its margins at the scenario's delay."""

    form: FixedGainForm | None
    margins: LoopMargins | None


class LQGObjective:
    """Training LOS-rate rms of the LQG at a point, inf where it misses the demand.

    Each point is designed and screened once and simulated at most once, whatever the
    number of demands it is asked about; margins are resolved up to ``gain_span_db``.
    """

    def __init__(self, scenario: Scenario, box: LQGSearchBox, *, training_seed: int, duration: float,
                 gain_span_db: float) -> None:
        self.scenario, self.box = scenario, box
        self.training_seed, self.duration, self.gain_span_db = training_seed, duration, gain_span_db
        self.plant = sampled_plant(scenario)
        self.continuous = continuous_plant_model(scenario)
        self.screened: dict[tuple[float, ...], Screened] = {}
        self.rms: dict[tuple[float, ...], float] = {}

    def _key(self, x: Point) -> tuple[float, ...]:
        return tuple(float(f"{w:.10g}") for w in self.box.weights(x).values())

    def screen(self, x: Point) -> Screened:
        key = self._key(x)
        if key not in self.screened:
            s = self.scenario
            try:
                w = self.box.weights(x)
                form = design_with_weights(s, control_weight=w["control_weight"], process_noise=w["process_noise_psd"],
                                           input_noise=w["input_noise_psd"], mode_weight=w["mode_weight"]).controller()
            except DesignError:
                self.screened[key] = Screened(None, None)
                return self.screened[key]
            loop = fixed_gain_loop(s, form, continuous_plant=self.continuous, delay=s.sampling.delay)
            m = loop_margins(loop, points=3000, exact_delay=False, gain_span_db=self.gain_span_db)
            self.screened[key] = Screened(form, m)
        return self.screened[key]

    def value(self, x: Point, demand: MarginDemand) -> float:
        """The training rms at ``x`` (rad/s) if its loop meets ``demand``, else inf."""
        sc = self.screen(x)
        if sc.form is None or sc.margins is None or not demand.met_by_margins(sc.margins):
            return math.inf
        key = self._key(x)
        if key not in self.rms:
            self.rms[key] = los_rate_rms(sc.form, scenario=self.scenario, plant=self.plant, seed=self.training_seed,
                                         duration=self.duration)
        return self.rms[key]
