"""The one pattern search of the tuners: coordinate moves in log-parameters, halving the steps."""

from __future__ import annotations

from collections.abc import Callable, Sequence

Point = tuple[float, ...]


def pattern_search(
    evaluate: Callable[[Point], float],
    x0: Sequence[float],
    *,
    steps: Sequence[float],
    levels: int,
    value0: float | None = None,
    budget_left: Callable[[], bool] | None = None,
    clamp: Callable[[list[float]], list[float]] | None = None,
    after_sweep: Callable[[int], None] | None = None,
    pattern_moves: bool = False,
) -> tuple[Point, float]:
    """Minimise ``evaluate`` from ``x0`` (inf marks an infeasible point); the best point and its value.

    Each sweep moves every coordinate by +step and then -step, in turn, keeping any move that
    lowers the value. A sweep that improves nothing halves every step; the search ends after
    ``levels`` step sizes, or before a sweep when ``budget_left()`` is false. With
    ``pattern_moves`` (Hooke and Jeeves), a sweep that improves is followed by one trial of the
    same move again, x + (x - x_before), which follows a valley or a constraint that runs
    across the coordinates faster than coordinate moves can.

    Parameters
    ----------
    evaluate
        The objective; it is called once per trial point (and at ``x0`` unless ``value0`` is given).
    x0, steps
        The start and the first step of each coordinate.
    levels
        How many step sizes to try.
    value0
        ``evaluate(x0)`` when already known.
    budget_left
        Checked before each sweep.
    clamp
        Applied to each trial point before it is evaluated.
    after_sweep
        Called after each sweep with the number of halvings so far.
    pattern_moves
        Try the sweep's move again after each improving sweep.

    Examples
    --------
    >>> x, v = pattern_search(lambda x: (x[0] - 0.3) ** 2, (0.0,), steps=(0.25,), levels=8)
    >>> round(x[0], 3), v < 1e-4
    (0.301, True)
    """
    x: Point = tuple(x0)
    best = evaluate(x) if value0 is None else value0
    step = list(steps)
    halvings = 0
    while halvings < levels and (budget_left is None or budget_left()):
        improved, before = False, x
        for i in range(len(x)):
            for sign in (1.0, -1.0):
                y = list(x)
                y[i] += sign * step[i]
                if clamp is not None:
                    y = clamp(y)
                value = evaluate(tuple(y))
                if value < best:
                    x, best, improved = tuple(y), value, True
        if improved and pattern_moves:
            y = [2 * a - b for a, b in zip(x, before)]
            if clamp is not None:
                y = clamp(y)
            value = evaluate(tuple(y))
            if value < best:
                x, best = tuple(y), value
        if not improved:
            step = [s / 2 for s in step]
            halvings += 1
        if after_sweep is not None:
            after_sweep(halvings)
    return x, best
