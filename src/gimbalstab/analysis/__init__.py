"""Metrics of closed-loop runs: rms, peaks, estimation quality and step response."""

from gimbalstab.analysis.margins import Loop, LoopMargins, fixed_gain_loop, loop_margins
from gimbalstab.analysis.metrics import (
    FrictionEstimateMetrics,
    LinearLoopCheck,
    RunMetrics,
    StepMetrics,
    friction_estimate_metrics,
    linear_loop_check,
    run_metrics,
    statistics_window,
    step_metrics,
    window_rms,
)

__all__ = [
    "FrictionEstimateMetrics",
    "LinearLoopCheck",
    "Loop",
    "LoopMargins",
    "RunMetrics",
    "StepMetrics",
    "fixed_gain_loop",
    "friction_estimate_metrics",
    "linear_loop_check",
    "loop_margins",
    "run_metrics",
    "statistics_window",
    "step_metrics",
    "window_rms",
]
