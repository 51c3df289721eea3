"""The identified standard errors are calibrated, both ways: too wide fails as surely as too narrow.

Over independent experiments (seeds 1-20 at full size), the z-scores (estimate - truth) / standard
error of each parameter must have an rms in [0.7, 1.4]: 30 s multisines under the default PI and
its rate bias, friction, base motion and gyro noise on, the brassboard and the two-mode gimbal.

At the reduced size of ``make test`` (6 seeds) the interval is the one with the same tail
probabilities for 6 draws instead of 20: under calibration 20 rms^2 is chi-square with 20 degrees
of freedom, which falls below 0.7^2 with probability 0.028 and above 1.4^2 with 0.0063; for 6 the
same quantiles of chi-square(6), over 6, give [0.465, 1.731]. Measured rms at full size: docs/testing.md.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
import scipy.stats

from gimbalstab.errors import ConfigWarning
from gimbalstab.ident import identify
from tests._helpers import load
from tests._plants import two_mode
from tests.conftest import sized
from tests.ident._data import SUBSTEPS, experiment, true_theta

SEEDS = sized(range(1, 7), range(1, 21))
FULL_LOW, FULL_HIGH, FULL_N = 0.7, 1.4, 20


def rms_interval(n: int) -> tuple[float, float]:
    """The rms interval for n calibrated z-scores with the tail probabilities of [0.7, 1.4] at 20."""
    chi2 = scipy.stats.chi2
    lo_p, hi_p = chi2.cdf(FULL_N * FULL_LOW**2, FULL_N), chi2.sf(FULL_N * FULL_HIGH**2, FULL_N)
    return math.sqrt(chi2.ppf(lo_p, n) / n), math.sqrt(chi2.isf(hi_p, n) / n)


def test_the_interval_at_20_draws_is_the_issue_of_record() -> None:
    assert rms_interval(20) == pytest.approx((0.7, 1.4), rel=1e-9)
    assert rms_interval(6) == pytest.approx((0.465, 1.731), abs=1e-3)


@pytest.mark.slow
@pytest.mark.parametrize("which", ["brassboard", "two_mode"])
def test_z_scores_of_every_parameter_have_unit_rms(which: str) -> None:
    s = load({"sampling": {"substeps": SUBSTEPS}}) if which == "brassboard" else two_mode(sampling={"substeps": SUBSTEPS})
    truth = true_theta(s)
    z: dict[str, list[float]] = {name: [] for name in truth}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConfigWarning)
        for seed in SEEDS:
            result = identify(experiment(s, seconds=30, seed=seed), scenario=s, modes=len(s.gimbal.modes))
            for name, true in truth.items():
                value, se = result.parameter(name)
                z[name].append((value - true) / se)
    low, high = rms_interval(len(SEEDS))
    rms = {name: float(np.sqrt(np.mean(np.square(v)))) for name, v in z.items()}
    assert all(low <= r <= high for r in rms.values()), (which, {k: round(v, 3) for k, v in rms.items()}, (low, high))
