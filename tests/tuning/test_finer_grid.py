"""The tuned design is not beaten by more than 5 % by a finer grid within the same margins.

Reduced size by default; GIMBALSTAB_TEST_SIZE=full trains on 3 s and searches a grid four
times as fine in each direction (docs/testing.md)."""

from __future__ import annotations

import numpy as np
import pytest

from gimbalstab.tuning import TuningSpec, grid_search, tune_pi_notch
from tests.conftest import sized


@pytest.mark.slow
def test_finer_grid_does_not_beat_the_tuner_by_more_than_5_percent(brassboard):
    t = TuningSpec(kp_grid=(3.0, 4.0, 5.0), corner_grid_hz=(6.0, 12.0), radius_grid=(0.95, 0.99),
                   duration=sized(1.0, 3.0), refine_halvings=3, max_evaluations=24)
    tuned = tune_pi_notch(brassboard, t)
    # a grid twice (full size: four times) as fine in each direction, around and beyond the coarse one
    kp = np.geomspace(3.0, 5.0, sized(7, 13))
    fi = np.geomspace(6.0, 18.0, sized(5, 9))
    r = (0.95, 0.99, 0.995, 0.999)
    best, _ = grid_search(brassboard, t, kp=kp, corner_hz=fi, radius=r)
    assert best is not None
    assert best.rms >= 0.95 * tuned.training_rms, (best, tuned.training_rms)
