"""The pattern search: coordinate moves, and Hooke and Jeeves' pattern moves along a diagonal valley."""

from __future__ import annotations

import math

import pytest

from gimbalstab.tuning.pattern import pattern_search


def _valley(x):
    # A narrow valley along x0 = x1 with its floor falling to 0 at (3, 3): coordinate moves must zigzag.
    return 100.0 * (x[0] - x[1]) ** 2 + (x[0] + x[1] - 6.0) ** 2


def _budgeted(pattern_moves: bool, budget: int) -> float:
    spent = [0]

    def f(x):
        spent[0] += 1
        return _valley(x)

    _, v = pattern_search(f, (0.0, 0.0), steps=(0.5, 0.5), levels=20, budget_left=lambda: spent[0] < budget,
                          pattern_moves=pattern_moves)
    return v


@pytest.mark.parametrize("budget", [80, 160])
def test_pattern_moves_go_further_down_a_diagonal_valley_on_the_same_budget(budget):
    assert _budgeted(True, budget) < 0.6 * _budgeted(False, budget)


def test_pattern_moves_still_find_the_minimum_and_respect_infeasibility():
    x, v = pattern_search(lambda x: _valley(x) if x[0] <= 2.0 else math.inf, (0.0, 0.0), steps=(0.5, 0.5),
                          levels=30, pattern_moves=True)
    assert x[0] <= 2.0
    # the constrained minimum of the valley on x0 <= 2: x0 = 2, x1 = (200 + 4) / 101 ... approximately
    assert v == pytest.approx(_valley((2.0, 204.0 / 101.0)), rel=1e-3, abs=1e-3)
