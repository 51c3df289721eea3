"""Metrics of closed-loop runs: rms, peaks, estimation quality and step response."""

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
    "RunMetrics",
    "StepMetrics",
    "friction_estimate_metrics",
    "run_metrics",
    "step_metrics",
]
