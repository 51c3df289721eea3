"""The tuner's verdicts at their edges: the test seeds' summary, the weight box's ranges, the margin slack."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from gimbalstab.errors import ConfigError
from gimbalstab.tuning.evaluate import SeedEvaluation
from gimbalstab.tuning.lqg_space import LQGSearchBox

# ---------------------------------------------------------------- the test seeds' summary


def test_the_seed_summary_is_the_design_files_test_table() -> None:
    # `gimbalstab tune` writes this dict as the design file's made.test: every key, plain floats
    # and ints. rms = 1, 2, 3 mrad/s: mean 2, sample std exactly 1 (ddof = 1), range [1, 3].
    ev = SeedEvaluation(seeds=(101, 102, 103), rms=np.array([2e-3, 1e-3, 3e-3]), duration=4.0)
    d = ev.to_dict()
    assert d == {
        "seeds": [101, 102, 103],
        "los_rate_rms": [2e-3, 1e-3, 3e-3],
        "mean": pytest.approx(2e-3, rel=1e-15),
        "std": pytest.approx(1e-3, rel=1e-15),
        "min": 1e-3,
        "max": 3e-3,
        "duration": 4.0,
    }
    assert all(type(x) is float for x in d["los_rate_rms"]) and type(d["min"]) is float and type(d["max"]) is float
    assert json.loads(json.dumps(d))["seeds"] == [101, 102, 103]


def test_one_seed_has_no_spread() -> None:
    d = SeedEvaluation(seeds=(7,), rms=np.array([5e-4]), duration=2.0).to_dict()
    assert d["std"] == 0.0 and d["mean"] == d["min"] == d["max"] == 5e-4


# ---------------------------------------------------------------- the weight box


def test_a_range_with_low_equal_to_high_holds_the_weight_fixed() -> None:
    # low == high is allowed (documented: it holds the weight fixed), in log w and in log(1 + w);
    # high one ulp below low is refused, naming the weight.
    box = LQGSearchBox(control_weight=(1e-5, 1e-5), input_noise_psd=(0.0, 0.0))
    assert box.lower[0] == box.upper[0] == math.log(1e-5)
    assert box.lower[2] == box.upper[2] == 0.0
    below = np.nextafter(1e-5, 0.0)
    with pytest.raises(ConfigError, match=r"^control_weight: must be \(low, high\) with a positive number <= low <= high"):
        LQGSearchBox(control_weight=(1e-5, below))
    with pytest.raises(ConfigError, match=r"^input_noise_psd: must be \(low, high\) with 0 <= low <= high"):
        LQGSearchBox(input_noise_psd=(5e-324, 0.0))
