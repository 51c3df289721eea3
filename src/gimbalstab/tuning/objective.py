"""What every design family's search space shares: a box of weights in log coordinates, and a cached objective.

A family is a box (:class:`WeightBox`: each weight's range, searched in log w, or in
log(1 + w) for weights that may be 0) and a design function from a point to a fixed-gain
form. :class:`DesignObjective` designs and screens each point once, simulates it at most
once, and answers for any margin demand.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, fields
from typing import ClassVar

from gimbalstab.analysis.margins import LoopMargins, MarginDemand, continuous_plant_model, fixed_gain_loop, loop_margins
from gimbalstab.design.fixed_gain import FixedGainForm
from gimbalstab.errors import ConfigError, DesignError
from gimbalstab.params import Scenario
from gimbalstab.sim import sampled_plant
from gimbalstab.tuning.evaluate import los_rate_rms
from gimbalstab.tuning.multistart import Point


class WeightBox:
    """Mixin of a frozen dataclass whose fields are (low, high) ranges of weights; low == high holds one fixed.

    ``LOG1P`` names the weights that may be 0: they are searched in log(1 + w), the others in log w.
    """

    LOG1P: ClassVar[frozenset[str]] = frozenset()

    def check_ranges(self) -> None:
        """Refuse a range that is not (low, high) with low <= high, low > 0 (or >= 0 in ``LOG1P``)."""
        for name in self.names:
            lo, hi = getattr(self, name)
            zero = name in self.LOG1P
            if not (math.isfinite(lo) and math.isfinite(hi) and lo <= hi and (lo >= 0 if zero else lo > 0)):
                least = "0" if zero else "a positive number"
                raise ConfigError(f"must be (low, high) with {least} <= low <= high, found {(lo, hi)!r}", key=name)

    @property
    def names(self) -> tuple[str, ...]:
        """The weights, in coordinate order."""
        return tuple(f.name for f in fields(self))  # type: ignore[arg-type]

    def coordinates(self, weights: dict[str, float]) -> Point:
        """The search coordinates of ``weights``."""
        return tuple(math.log1p(weights[n]) if n in self.LOG1P else math.log(weights[n]) for n in self.names)

    def weights(self, x: Point) -> dict[str, float]:
        """The weights at coordinates ``x``; a log(1 + w) below 0 is w = 0."""
        return {n: (math.expm1(max(v, 0.0)) if n in self.LOG1P else math.exp(v)) for n, v in zip(self.names, x)}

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


class DesignObjective:
    """Training LOS-rate rms of a family's design at a point, inf where it misses the demand.

    ``design(weights)`` gives the fixed-gain form, raising :class:`DesignError` where the
    weights have no design. Each point is designed and screened once and simulated at
    most once, whatever the number of demands it is asked about; margins are resolved up
    to ``gain_span_db``.
    """

    def __init__(self, scenario: Scenario, box: WeightBox, design: Callable[[dict[str, float]], FixedGainForm], *,
                 training_seed: int, duration: float, gain_span_db: float) -> None:
        self.scenario, self.box, self.design = scenario, box, design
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
                form = self.design(self.box.weights(x))
            except DesignError:
                self.screened[key] = Screened(None, None)
                return self.screened[key]
            loop = fixed_gain_loop(s, form, continuous_plant=self.continuous, delay=s.loop_delay)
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
