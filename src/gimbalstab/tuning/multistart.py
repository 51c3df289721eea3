"""Multi-start search: space-filling starts, local refinement from the best few, and their spread.

A local search from one start says nothing about how close to the best it ended. Started
from several points of a space-filling design, the refined values either agree (the
search has converged on one optimum) or they do not, and their spread says by how much.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.stats import qmc

from gimbalstab.errors import ConfigError

Point = tuple[float, ...]
Evaluate = Callable[[Point], float]  # a point -> its value, inf where infeasible
Refine = Callable[[Evaluate, Point], tuple[Point, float]]

#: Restarts whose values differ by more than this (relative to the best) have not converged.
CONVERGED_SPREAD = 0.03


def space_filling(lower: Sequence[float], upper: Sequence[float], *, n: int, seed: int) -> list[Point]:
    """``n`` points of a scrambled Sobol sequence in the box [lower, upper] (``n`` a power of two).

    Coordinates with ``lower == upper`` are held there.

    Examples
    --------
    >>> pts = space_filling((0.0, 1.0), (1.0, 1.0), n=4, seed=0)
    >>> len(pts), all(0 <= x < 1 and y == 1.0 for x, y in pts)
    (4, True)
    """
    lo, hi = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)
    if lo.shape != hi.shape or lo.ndim != 1 or not np.all(hi >= lo):
        raise ConfigError(f"must be a box with lower <= upper, found {tuple(lo)} to {tuple(hi)}", key="search box")
    if n < 1 or n & (n - 1):
        raise ConfigError(f"must be a power of two, found {n}", key="starts")
    unit = qmc.Sobol(d=len(lo), scramble=True, seed=np.random.default_rng(seed)).random(n)
    return [tuple(float(v) for v in lo + u * (hi - lo)) for u in unit]


@dataclass(frozen=True)
class RestartSpread:
    """The values that refinement reached from each start; NaN-free, one per restart.

    Attributes
    ----------
    values
        The refined value of each restart, in the order the starts were given.
    """

    values: tuple[float, ...]

    @property
    def best(self) -> float:
        return min(self.values)

    @property
    def median(self) -> float:
        return float(np.median(self.values))

    @property
    def worst(self) -> float:
        return max(self.values)

    @property
    def spread(self) -> float:
        """(worst - best) / best: 0 when every restart ended at the same value."""
        return (self.worst - self.best) / self.best if self.best > 0 else math.inf

    @property
    def converged(self) -> bool:
        """Whether the restarts agree to :data:`CONVERGED_SPREAD`; one restart proves nothing."""
        return len(self.values) > 1 and self.spread <= CONVERGED_SPREAD

    def to_dict(self) -> dict[str, object]:
        return {
            "restarts": len(self.values),
            "values": list(self.values),
            "best": self.best,
            "median": self.median,
            "worst": self.worst,
            "spread": self.spread,
            "converged": self.converged,
        }


def best_starts(values: dict[Point, float], *, count: int) -> list[Point]:
    """The ``count`` points of least finite value, best first (ties in the order given)."""
    finite = [x for x, v in values.items() if math.isfinite(v)]
    return sorted(finite, key=lambda x: values[x])[:count]


def multistart(evaluate: Evaluate, starts: Sequence[Point], *, refine: Refine) -> tuple[Point, float, RestartSpread]:
    """Refine from each start; the best end point, its value, and the spread over restarts.

    Parameters
    ----------
    evaluate
        The objective (inf where infeasible); every start must be feasible.
    starts
        At least one start, each distinct.
    refine
        The local search: ``refine(evaluate, start) -> (point, value)``.

    Examples
    --------
    >>> bowl = lambda x: 1.0 + (x[0] - 0.3) ** 2
    >>> from gimbalstab.tuning.pattern import pattern_search
    >>> x, v, s = multistart(bowl, [(0.0,), (1.0,)], refine=lambda f, x0: pattern_search(f, x0, steps=(0.25,), levels=10))
    >>> round(x[0], 2), s.converged
    (0.3, True)
    """
    if not starts:
        raise ConfigError("need at least one feasible start", key="starts")
    ends = [refine(evaluate, x0) for x0 in dict.fromkeys(starts)]
    x, value = min(ends, key=lambda e: e[1])
    return x, value, RestartSpread(tuple(v for _, v in ends))
