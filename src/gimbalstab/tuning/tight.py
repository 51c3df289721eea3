"""Margin-tight coordinates: a search that runs on the margin constraint, not into it.

The best designs under a margin demand sit on it (GM = 6.00 dB exactly at GM >= 6 dB), where a
pattern search whose objective is inf beyond the constraint stalls: every move that trades
bandwidth for margin along the boundary crosses it. The LQG's control weight R_u trades the two
monotonically (a larger R_u: a slower loop with more margin; ``tests/tuning/test_tight.py``
checks it on the brassboard), so for the other weights the least R_u that meets the demand,
R_u*, is found by root finding on the margin slack, and the search runs over
t = log(R_u / R_u*) >= 0 and the other weights: t = 0 is on the constraint, and no point of the
searched box is infeasible where R_u* exists.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

from gimbalstab.analysis.margins import LoopMargins, MarginDemand
from gimbalstab.errors import DesignError
from gimbalstab.tuning.multistart import Point, Refine, RestartSpread, multistart
from gimbalstab.tuning.objective import DesignObjective

#: The margin slack of :func:`least_feasible`'s answer lies in [0, this): dB for a gain margin, deg for a phase margin.
SLACK_TOLERANCE = 1e-3


def margin_slack(m: LoopMargins | None, demand: MarginDemand) -> float:
    """How far a loop lies inside ``demand``: the least of GM_upper - g, -GM_lower - g (dB) and PM - pm (deg).

    ``-inf`` for no design or an unstable loop; >= 0 exactly when the demand is met.
    """
    if m is None or not m.stable:
        return -math.inf
    return min(m.gain_margin_upper_db - demand.gain_margin_db, -m.gain_margin_lower_db - demand.gain_margin_db,
               m.phase_margin_deg - demand.phase_margin_deg)


def least_feasible(slack: Callable[[float], float], u0: float, *, lo: float, hi: float, step: float = 0.25,
                   slope: float | None = None, tol: float = SLACK_TOLERANCE,
                   iterations: int = 60) -> tuple[float | None, float | None]:
    """The least u in [lo, hi] with slack(u) >= 0, for a slack that does not fall as u rises, and the slack's slope there.

    Brackets the root from ``u0``: the first step is ``step``, or with ``slope`` (a guess of
    d slack / du) a quarter past where that slope puts the root; the steps double until the
    bracket holds the root. It is closed by regula falsi with the Illinois modification
    (bisection where the infeasible end's slack is -inf). The answer's slack lies in [0,
    ``tol``), or the answer is ``lo`` (every u meets the demand), or the bracket is narrower
    than 1e-9, or ``iterations`` steps were taken (a slack that jumps, whose Illinois steps keep
    landing infeasible: the answer still meets the demand, just above the least u). The answer
    is None where slack(hi) < 0; the slope is the final bracket's (None where it is not known),
    a guess for the next call nearby.

    Examples
    --------
    >>> u, k = least_feasible(lambda u: 2.0 * u - 1.0, 3.0, lo=-10.0, hi=10.0)
    >>> 0.0 <= 2.0 * u - 1.0 < 1e-3, round(k, 6)
    (True, 2.0)
    """
    u0 = min(max(u0, lo), hi)
    s0 = slack(u0)
    d = step
    if slope is not None and slope > 0 and math.isfinite(s0):
        d = 1.25 * abs(s0) / slope + 1e-4
    if s0 >= 0:  # walk down to an infeasible point
        b, fb = u0, s0
        while True:
            if b <= lo:
                return lo, slope
            a = max(b - d, lo)
            fa = slack(a)
            if fa < 0:
                break
            b, fb, d = a, fa, 2 * d
    else:  # walk up to a feasible point
        a, fa = u0, s0
        while True:
            if a >= hi:
                return None, slope
            b = min(a + d, hi)
            fb = slack(b)
            if fb >= 0:
                break
            a, fa, d = b, fb, 2 * d
    side = 0
    fa0, fb0 = fa, fb  # the ends' true slacks: the Illinois halvings change fa, fb, not these
    for _ in range(iterations):
        if fb0 < tol or b - a < 1e-9:  # the true slack at b, not its halved value
            break
        if math.isfinite(fa):
            u = b - fb * (b - a) / (fb - fa)
            u = min(max(u, a + 1e-3 * (b - a)), b - 1e-3 * (b - a))
        else:
            u = 0.5 * (a + b)
        fu = slack(u)
        if fu >= 0:
            b, fb, fb0 = u, fu, fu
            if side == 1 and math.isfinite(fa):
                fa *= 0.5  # Illinois: the end that stayed twice has its value halved
            side = 1
        else:
            a, fa, fa0 = u, fu, fu
            if side == -1:
                fb *= 0.5
            side = -1
    k = (fb0 - fa0) / (b - a) if math.isfinite(fa0) and b > a else slope
    return b, k


class TightObjective:
    """A family's objective at one demand in margin-tight coordinates (:mod:`gimbalstab.tuning.tight`).

    Coordinate ``index`` of the family's point (a log weight that buys margin as it rises) is
    replaced by t = its offset above the least value that meets ``demand``; t < 0 is read as 0.
    The least value is searched within [``lo``, ``hi``] (log weight) and cached per point.
    """

    def __init__(self, objective: DesignObjective, demand: MarginDemand, *, index: int, lo: float, hi: float) -> None:
        self.objective, self.demand, self.index, self.lo, self.hi = objective, demand, index, lo, hi
        self.least: dict[Point, float | None] = {}
        self.hint: float | None = None  # the last boundary found ...
        self.slope: float | None = None  # ... and the margin slack's slope there

    def _rest(self, y: Point) -> Point:
        return tuple(v for i, v in enumerate(y) if i != self.index)

    def _with(self, rest: Point, u: float) -> Point:
        r = list(rest)
        r.insert(self.index, u)
        return tuple(r)

    def boundary(self, rest: Point, hint: float | None = None) -> float | None:
        """The least log weight at which the point with the other coordinates ``rest`` meets the demand."""
        key = tuple(round(v, 12) for v in rest)
        if key not in self.least:
            u0 = hint if hint is not None else self.hint if self.hint is not None else 0.5 * (self.lo + self.hi)
            found, slope = least_feasible(
                lambda u: margin_slack(self.objective.screen(self._with(rest, u)).margins, self.demand),
                u0, lo=self.lo, hi=self.hi, slope=self.slope)
            self.least[key] = found
            if found is not None:
                self.hint, self.slope = found, slope
        return self.least[key]

    def point(self, y: Point) -> Point | None:
        """The family's point at tight coordinates ``y``; None where no value of the weight meets the demand."""
        rest = self._rest(y)
        u = self.boundary(rest)
        return None if u is None else self._with(rest, u + max(y[self.index], 0.0))

    def tight(self, x: Point) -> Point | None:
        """The tight coordinates of the family's point ``x`` (t = 0 if ``x`` lies below the boundary)."""
        rest = self._rest(x)
        u = self.boundary(rest, hint=x[self.index])
        return None if u is None else self._with(rest, max(x[self.index] - u, 0.0))

    def value(self, y: Point) -> float:
        """The family's objective at ``point(y)``: the training rms, inf where no point exists."""
        x = self.point(y)
        return math.inf if x is None else self.objective.value(x, self.demand)


def tight_multistart(objective: TightObjective, starts: Sequence[Point], *, refine: Refine,
                     polish: Refine | None = None) -> tuple[Point, float, RestartSpread]:
    """:func:`~gimbalstab.tuning.multistart.multistart` in margin-tight coordinates; the best in the family's.

    Each start (a family point that meets the demand) is taken to its tight coordinates, which
    name the same point; each restart refines there, and ``polish`` (a shorter step) refines the
    best once more. The spread is the restarts', before the polish.
    """
    ys = [y for y in (objective.tight(x) for x in starts) if y is not None]
    y, value, spread = multistart(objective.value, ys, refine=refine)
    if polish is not None:
        y, value = polish(objective.value, y)
    x = objective.point(y)
    if x is None:  # the restarts' best meets the demand, so its boundary exists: this is a bug
        raise DesignError(f"the margin-tight point {y} has no design")
    return x, value, spread
