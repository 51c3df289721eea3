"""Metrics of closed-loop runs: rms, peaks, estimation quality and step response."""

from gimbalstab.analysis.margins import Loop, LoopMargins, fixed_gain_loop, loop_margins
from gimbalstab.analysis.metrics import (
    FrictionEstimateMetrics,
    RunMetrics,
    StepMetrics,
    friction_estimate_metrics,
    run_metrics,
    step_metrics,
)

__all__ = [
    "FrictionEstimateMetrics",
    "Loop",
    "LoopMargins",
    "RunMetrics",
    "StepMetrics",
    "fixed_gain_loop",
    "friction_estimate_metrics",
    "loop_margins",
    "run_metrics",
    "step_metrics",
]
