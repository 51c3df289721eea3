"""Tuning of the conventional baseline: PI + notch under margin limits, and its evaluation on seeds."""

from gimbalstab.tuning.evaluate import DEFAULT_TEST_SEEDS, SeedEvaluation, evaluate_seeds, los_rate_rms
from gimbalstab.tuning.search import Candidate, TuningResult, TuningSpec, grid_search, make_spec, tune_pi_notch

__all__ = [
    "DEFAULT_TEST_SEEDS",
    "Candidate",
    "SeedEvaluation",
    "TuningResult",
    "TuningSpec",
    "evaluate_seeds",
    "grid_search",
    "los_rate_rms",
    "make_spec",
    "tune_pi_notch",
]
