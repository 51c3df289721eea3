"""The closed-loop bias, shown: on one closed-loop log, the direct z/u estimate against the indirect one.

The friction is a linear damper (no Coulomb part), so the true plant is linear and known in
closed form (:func:`gimbalstab.ident.linear_truth`), and the base motion reaches the gimbal
through it as a torque disturbance, which the loop feeds back into u. The excitation's band
starts at 1 Hz, so that it covers the loop's crossover (near 2 Hz). There the direct
estimate S_uz / S_uu leans towards the controller's inverse; the indirect one does not.
"""

from __future__ import annotations

import numpy as np
import pytest

from gimbalstab.ident import closed_loop_bias, frf_of_log, linear_truth
from tests._helpers import load
from tests.ident._data import SUBSTEPS, experiment
from tests.ident.test_validate import VISCOUS


@pytest.mark.slow
@pytest.mark.parametrize("seed", [1, 2, 3])
def test_near_the_crossover_the_indirect_estimate_is_closer_to_the_truth_than_the_direct_one(seed: int) -> None:
    s = load({"sampling": {"substeps": SUBSTEPS}, "friction": VISCOUS})
    frf = frf_of_log(experiment(s, seconds=60, seed=seed, low=1.0))
    near = closed_loop_bias(frf, linear_truth(s, frf.frequency_hz))["near_crossover"]
    k = near["lines"]
    assert k >= 3 and near["frequency_hz"][0] == 1.0  # the lines from 1 Hz on where 1/3 <= |L| <= 3
    direct, indirect = near["direct"], near["indirect"]
    # mean |error|^2 / sigma^2 is about 1 (standard deviation 1 / sqrt(k)) for an unbiased estimate;
    # the direct one's exceeds the indirect one's by more than five of those standard deviations
    margin = 5.0 / np.sqrt(k)
    assert direct["mean_error_over_sigma_squared"] > indirect["mean_error_over_sigma_squared"] + margin, near
    assert direct["rms_relative_error"] > indirect["rms_relative_error"], near
