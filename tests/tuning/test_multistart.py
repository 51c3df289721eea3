"""Multi-start search: the space-filling starts, the restart spread and its convergence verdict."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gimbalstab.errors import ConfigError
from gimbalstab.tuning.multistart import RestartSpread, best_starts, multistart, space_filling
from gimbalstab.tuning.pattern import pattern_search


def test_space_filling_points_fill_the_box_evenly():
    pts = np.array(space_filling((-2.0, 0.0, 5.0), (2.0, 1.0, 5.0), n=256, seed=3))
    assert pts.shape == (256, 3)
    assert np.all(pts[:, 0] >= -2.0) and np.all(pts[:, 0] < 2.0) and np.all(pts[:, 2] == 5.0)
    # A Sobol set of 2^8 points puts 1/4 of them in each quarter of a coordinate's range, exactly.
    counts = np.histogram(pts[:, 0], bins=4, range=(-2.0, 2.0))[0]
    assert list(counts) == [64, 64, 64, 64]


def test_space_filling_is_reproducible_and_seeded():
    a = space_filling((0.0,), (1.0,), n=8, seed=1)
    assert a == space_filling((0.0,), (1.0,), n=8, seed=1)
    assert a != space_filling((0.0,), (1.0,), n=8, seed=2)


@pytest.mark.parametrize(("lo", "hi", "n", "match"), [
    ((0.0,), (1.0,), 6, "starts: must be a power of two"),
    ((1.0,), (0.0,), 8, "lower <= upper"),
])
def test_space_filling_bad_input(lo, hi, n, match):
    with pytest.raises(ConfigError, match=match):
        space_filling(lo, hi, n=n, seed=0)


def test_spread_statistics():
    s = RestartSpread((1.0, 1.2, 1.01, 1.1))
    assert (s.best, s.worst) == (1.0, 1.2)
    assert s.median == pytest.approx(1.055, rel=1e-12)
    assert s.spread == pytest.approx(0.2, rel=1e-12) and not s.converged
    assert RestartSpread((1.0, 1.029, 1.01)).converged
    assert not RestartSpread((1.0, 1.031)).converged
    assert not RestartSpread((1.0,)).converged  # one restart proves nothing
    d = s.to_dict()
    assert d["restarts"] == 4 and d["converged"] is False and d["values"] == [1.0, 1.2, 1.01, 1.1]


def test_best_starts_skips_infeasible_points():
    values = {(0.0,): 3.0, (1.0,): math.inf, (2.0,): 1.0, (3.0,): 2.0}
    assert best_starts(values, count=2) == [(2.0,), (3.0,)]
    assert best_starts({(0.0,): math.inf}, count=3) == []


def _local(f, x0):
    return pattern_search(f, x0, steps=(0.25,), levels=12)


def test_restarts_in_two_basins_are_not_converged():
    # Two wells: 1 + (x - 1)^2 near x = 1 and 1.5 + (x + 1)^2 near x = -1, split at x = 0.
    def two_wells(x):
        return 1.0 + (x[0] - 1.0) ** 2 if x[0] > 0 else 1.5 + (x[0] + 1.0) ** 2

    x, v, s = multistart(two_wells, [(-0.5,), (0.5,)], refine=_local)
    assert x[0] == pytest.approx(1.0, abs=1e-3) and v == pytest.approx(1.0, abs=1e-6)
    assert s.worst == pytest.approx(1.5, abs=1e-6) and not s.converged


def test_restarts_in_one_basin_converge():
    x, v, s = multistart(lambda x: 2.0 + (x[0] - 0.3) ** 2, [(-1.0,), (0.0,), (2.0,)], refine=_local)
    assert s.converged and s.spread < 1e-5 and len(s.values) == 3


def test_multistart_needs_a_start():
    with pytest.raises(ConfigError, match="starts: need at least one feasible start"):
        multistart(lambda x: 0.0, [], refine=_local)
