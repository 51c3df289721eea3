"""Figures of the reproduction: counterparts of the paper's Figs. 3-8.

Each function takes results and returns a :class:`matplotlib.figure.Figure`; only this
module imports matplotlib, and nothing here shows a window.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from gimbalstab.analysis.metrics import StepMetrics, window_rms  # noqa: E402
from gimbalstab.sim.results import SimResult  # noqa: E402

MRAD = 1e3
LQG_COLOR, NONE_COLOR, TRUTH_COLOR = "#1f5aa6", "#c0392b", "#444444"


def _figure(rows: int = 1, *, height: float = 3.6) -> tuple[Figure, list]:
    fig = Figure(figsize=(8.0, height * rows), layout="constrained")
    axes = fig.subplots(rows, 1, squeeze=False)[:, 0]
    for ax in axes:
        ax.grid(True, alpha=0.3)
    return fig, list(axes)


def _zoom_window(result: SimResult, *, length: float) -> tuple[float, float]:
    """A window of ``length`` s around the busiest friction reversal, for the zoomed panels."""
    flips = np.nonzero(np.diff(np.sign(result.friction)) != 0)[0]
    centre = result.time[flips[len(flips) // 2]] if len(flips) else result.time[len(result.time) // 2]
    start = float(np.clip(centre - length / 2, result.time[0], max(result.time[0], result.time[-1] - length)))
    return start, start + length


def los_rate_figure(result: SimResult, *, bound: float) -> Figure:
    """LOS rate of the LQG loop against time (Fig. 3), with the paper's ±bound."""
    fig, (ax,) = _figure()
    ax.plot(result.time, result.los_rate * MRAD, color=LQG_COLOR, lw=0.6, label="LQG")
    for sign in (1, -1):  # in the legend, not on the plot, where the trace's spikes would cover it
        ax.axhline(sign * bound * MRAD, color="k", ls="--", lw=0.8,
                   label=f"the paper's bound, ±{bound * MRAD:g} mrad/s" if sign > 0 else None)
    ax.legend(loc="upper right", fontsize=8, framealpha=0.9)
    ax.set(xlabel="time (s)", ylabel="LOS rate (mrad/s)",
           title="LOS rate under LQG control, zero command (the paper's Fig. 3)")
    return fig


def control_figure(result: SimResult, *, saturation: float) -> Figure:
    """Control voltage u against time (Fig. 4), with the saturation levels."""
    fig, (ax,) = _figure()
    ax.plot(result.time, result.control, color=LQG_COLOR, lw=0.6)
    for sign in (1, -1):
        ax.axhline(sign * saturation, color="k", ls="--", lw=0.8)
    ax.set(xlabel="time (s)", ylabel="control u (V)",
           title="LQG control voltage u; dashed: the amplifier's saturation ±u_max (the paper's Fig. 4)")
    return fig


def comparison_figure(lqg: SimResult, none: SimResult, *, discard: float) -> Figure:
    """LOS rate with and without control (Fig. 5), on a common scale and with the LQG magnified."""
    fig, (top, bottom) = _figure(2, height=3.0)
    rms_l, rms_n = window_rms(lqg.los_rate, lqg, discard), window_rms(none.los_rate, none, discard)
    top.plot(none.time, none.los_rate * MRAD, color=NONE_COLOR, lw=0.6, label=f"no control (rms {rms_n * MRAD:.3g})")
    top.plot(lqg.time, lqg.los_rate * MRAD, color=LQG_COLOR, lw=0.8, label=f"LQG (rms {rms_l * MRAD:.3g})")
    top.legend(loc="upper right", fontsize=8)
    top.set(xlabel="time (s)", ylabel="LOS rate (mrad/s)",
            title=f"LOS rate with and without control: the LQG lowers the rms {rms_n / rms_l:.0f}x (the paper's Fig. 5)")
    bottom.plot(lqg.time, lqg.los_rate * MRAD, color=LQG_COLOR, lw=0.6)
    bottom.set(xlabel="time (s)", ylabel="LQG LOS rate (mrad/s)", title="the LQG trace, magnified")
    return fig


def friction_estimate_figure(result: SimResult, *, zoom: float = 0.5) -> Figure:
    """Estimated against actual friction (Fig. 6): the whole run and a zoom on reversals."""
    fig, (top, bottom) = _figure(2, height=3.0)
    # the noisy estimate first and faint, the actual friction over it: else the estimate hides it
    top.plot(result.time, result.friction_estimate, color=LQG_COLOR, lw=0.5, alpha=0.45, label="LQG's estimate")
    top.plot(result.time, result.friction, color=TRUTH_COLOR, lw=1.0, label="actual T_f")
    top.legend(loc="upper right", fontsize=8, framealpha=0.9)
    top.set(xlabel="time (s)", ylabel="friction (in-oz)",
            title="The LQG's friction estimate against the actual bearing friction (the paper's Fig. 6)")
    a, b = _zoom_window(result, length=zoom)
    w = (result.time >= a) & (result.time <= b)
    bottom.plot(result.time[w], result.friction[w], color=TRUTH_COLOR, lw=1.2, label="actual T_f")
    bottom.plot(result.time[w], result.friction_estimate[w], color=LQG_COLOR, lw=1.0, ls="--", label="estimate")
    bottom.legend(loc="best", fontsize=8, framealpha=0.9)
    bottom.set(xlabel="time (s)", ylabel="friction (in-oz)", title=f"zoom: {zoom * 1e3:g} ms around a reversal")
    top.axvspan(a, b, color="orange", alpha=0.25)
    return fig


def friction_figure(result: SimResult, *, coulomb_torque: float, smoothing_rate: float, zoom: float = 0.05) -> Figure:
    """Actual friction (Fig. 7): the record, a zoom on one reversal, and the law it follows.

    The bottom panel plots each sample's friction against its relative rate, showing the
    continuous zone of width ±eps through which T_f passes between -T_o and +T_o.
    """
    fig, (top, middle, bottom) = _figure(3, height=2.6)
    for ax in (top, middle, bottom):
        for sign in (1, -1):
            ax.axhline(sign * coulomb_torque, color="k", ls="--", lw=0.8)
    top.plot(result.time, result.friction, color=TRUTH_COLOR, lw=0.6)
    top.set(xlabel="time (s)", ylabel="T_f (in-oz)",
            title="Actual bearing friction under LQG control; dashed: the Coulomb level ±T_o (the paper's Fig. 7)")
    a, b = _zoom_window(result, length=zoom)
    w = (result.time >= a) & (result.time <= b)
    middle.plot((result.time[w] - a) * 1e3, result.friction[w], color=TRUTH_COLOR, lw=1.0, marker=".", ms=4)
    middle.set(xlabel=f"time after {a:.3f} s (ms)", ylabel="T_f (in-oz)", title="zoom on one reversal, per sample")
    top.axvspan(a, b, color="orange", alpha=0.25)
    rel = (result.los_rate - result.base_rate) * MRAD
    span = 6 * smoothing_rate * MRAD
    near = np.abs(rel) <= span
    bottom.plot(rel[near], result.friction[near], ".", color=TRUTH_COLOR, ms=3)
    bottom.axvspan(-smoothing_rate * MRAD, smoothing_rate * MRAD, color="orange", alpha=0.2, label="±eps")
    bottom.legend(loc="upper left", fontsize=8)
    bottom.set(
        xlim=(-span, span),
        xlabel="relative rate x1 - base rate (mrad/s)",
        ylabel="T_f (in-oz)",
        title="friction against relative rate: continuous within ±eps",
    )
    return fig


def step_figure(result: SimResult, metrics: StepMetrics, *, band: float = 0.02) -> Figure:
    """LOS rate response to a constant command (Fig. 8), at substep resolution."""
    fig, (ax,) = _figure(height=4.0)
    t_ms = result.substep_time * 1e3
    target = metrics.target * MRAD
    ax.plot(t_ms, result.substep_los_rate * MRAD, color=LQG_COLOR, lw=1.0, label="LOS rate")
    ax.axhline(target, color="k", lw=0.8, label=f"command {metrics.target:g} rad/s")
    ax.axhspan(target * (1 - band), target * (1 + band), color="green", alpha=0.15, label=f"±{band:.0%} band")
    if np.isfinite(metrics.settling_time):
        ax.axvline(metrics.settling_time * 1e3, color="green", ls=":", lw=1.0)
    ax.legend(loc="lower right", fontsize=8)
    ax.set(
        xlabel="time (ms)",
        ylabel="LOS rate (mrad/s)",
        title=(
            f"Step command to {metrics.target:g} rad/s (the paper's Fig. 8): rise {metrics.rise_time * 1e3:.1f} ms, "
            f"overshoot {metrics.overshoot:.1%}, 2 % settling {metrics.settling_time * 1e3:.1f} ms"
        ),
    )
    ax.set_xlim(0, min(t_ms[-1], max(60.0, 3 * metrics.settling_time * 1e3 if np.isfinite(metrics.settling_time) else 60.0)))
    return fig


def save_figure(fig: Figure, stem: Path) -> list[Path]:
    """Save as ``stem.png`` (150 dpi) and ``stem.svg``; returns both paths."""
    paths = [stem.with_suffix(".png"), stem.with_suffix(".svg")]
    fig.savefig(paths[0], dpi=150)
    fig.savefig(paths[1])
    return paths
