"""Figures of ``gimbalstab study friction``: one per friction law, and a summary across laws.

Each function takes results and returns a :class:`matplotlib.figure.Figure`.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from gimbalstab.analysis.metrics import statistics_window  # noqa: E402
from gimbalstab.sim.results import SimResult  # noqa: E402

MRAD = 1e3
COLORS = {"no_control": "#c0392b", "pi_notch": "#d35400", "lqg": "#1f5aa6"}
LABELS = {"no_control": "no control", "pi_notch": "PI + notch", "lqg": "LQG"}
TRUTH_COLOR = "#444444"


def _rms_after(result: SimResult, discard: float) -> float:
    keep = statistics_window(result, discard) & np.isfinite(result.los_rate)
    return float(np.sqrt(np.mean(result.los_rate[keep] ** 2))) if np.any(keep) else float("nan")


def zoom_window(result: SimResult, *, discard: float, length: float) -> tuple[float, float]:
    """A window of ``length`` s centred on the largest |LOS rate| after ``discard`` (the worst transient).

    Examples
    --------
    >>> import numpy as np
    >>> t = np.arange(1000) * 0.01
    >>> z = np.zeros(1000)
    >>> los = np.where(np.arange(1000) == 600, 1.0, 0.0)
    >>> zoom_window(SimResult(t, los, z, z, z, z, z, z, z), discard=0.5, length=1.0)
    (5.5, 6.5)
    """
    t = result.time
    keep = (t >= discard - 1e-12) & np.isfinite(result.los_rate)
    if not np.any(keep):
        keep = np.isfinite(result.los_rate)
    idx = np.nonzero(keep)[0]
    centre = float(t[idx[np.argmax(np.abs(result.los_rate[idx]))]])
    end = float(t[idx[-1]])
    start = float(np.clip(centre - length / 2, t[0], max(t[0], end - length)))
    return start, start + length


def _law_trace(result: SimResult, *, discard: float, points: int = 60_000) -> tuple[np.ndarray, np.ndarray, str]:
    """Relative rate (rad/s) and friction (in-oz) of a run after ``discard``, thinned to about ``points``.

    The substep record (the rate the law is driven by) when the run kept one; else the
    samples' LOS relative rate x1 - base, which is the driving rate only for ``los``.
    """
    if len(result.substep_relative_rate) and len(result.substep_relative_rate) == len(result.substep_friction):
        t, rel, torque, what = (result.substep_time, result.substep_relative_rate, result.substep_friction,
                                "every substep")
    else:
        t, rel, torque, what = result.time, result.los_rate - result.base_rate, result.friction, "samples, x1 - base"
    keep = np.nonzero((t >= discard - 1e-12) & np.isfinite(rel) & np.isfinite(torque))[0]
    step = max(1, len(keep) // points)
    return rel[keep[::step]], torque[keep[::step]], what if step == 1 else f"{what}, 1 in {step} shown"


def law_figure(
    runs: dict[str, SimResult], *, law: str, relative_rate: str, discard: float, zoom: float = 0.25
) -> Figure:
    """One law: LOS rates, a zoom on the LQG's worst transient, its friction estimate, and the law.

    Parameters
    ----------
    runs
        ``{"no_control" | "pi_notch" | "lqg": SimResult}`` under this law, on one seed.
    law, relative_rate
        For the titles.
    discard
        Start-up excluded from the rms in the legends, s.
    zoom
        Length of the zoom window, s.
    """
    fig = Figure(figsize=(8.5, 11.0), layout="constrained")
    full, near, fric, curve = fig.subplots(4, 1)
    for ax in (full, near, fric, curve):
        ax.grid(True, alpha=0.3)
    for key in ("no_control", "pi_notch", "lqg"):
        r = runs[key]
        label = f"{LABELS[key]} (rms {_rms_after(r, discard) * MRAD:.3g} mrad/s)"
        if r.diverged_at is not None:
            label += f", diverged at {r.diverged_at:.3g} s"
        full.plot(r.time, r.los_rate * MRAD, color=COLORS[key], lw=0.6, label=label)
    full.legend(loc="best", fontsize=8, framealpha=0.9)
    full.set(xlabel="time (s)", ylabel="LOS rate (mrad/s)",
             title=f"friction law '{law}' on the {relative_rate} rate — LOS rate, whole run")

    lqg = runs["lqg"]
    a, b = zoom_window(lqg, discard=discard, length=zoom)
    full.axvspan(a, b, color="orange", alpha=0.25)
    for key in ("pi_notch", "lqg"):
        r = runs[key]
        w = (r.time >= a) & (r.time <= b)
        near.plot(r.time[w], r.los_rate[w] * MRAD, color=COLORS[key], lw=1.0, label=LABELS[key])
    near.legend(loc="upper right", fontsize=8)
    near.set(xlabel="time (s)", ylabel="LOS rate (mrad/s)",
             title=f"zoom: {zoom * 1e3:g} ms around the LQG's largest |LOS rate| (no control is off this scale)")

    w = (lqg.time >= a) & (lqg.time <= b)
    fric.plot(lqg.time[w], lqg.friction[w], color=TRUTH_COLOR, lw=1.2, label="actual T_f")
    fric.plot(lqg.time[w], lqg.friction_estimate[w], color=COLORS["lqg"], lw=1.0, ls="--", label="LQG estimate")
    fric.legend(loc="best", fontsize=8, framealpha=0.9)
    fric.set(xlabel="time (s)", ylabel="friction (in-oz)", title="the same window: friction against the LQG's estimate")

    rel, torque, what = _law_trace(lqg, discard=discard)
    curve.plot(rel * MRAD, torque, ".", color=TRUTH_COLOR, ms=1.5, alpha=0.5, rasterized=True)
    curve.set_xscale("symlog", linthresh=1.0)
    name = "x1 + x3/w_r^2 - base" if relative_rate == "bearing" and what.startswith("every") else "x1 - base"
    curve.set(xlabel=f"relative rate {name} (mrad/s; linear within ±1)", ylabel="T_f (in-oz)",
              title=f"friction against the law's relative rate under the LQG ({what})")
    return fig


def summary_figure(rows: Sequence[dict[str, Any]]) -> Figure:
    """Across laws: the LOS-rate rms of each controller (log scale) and the LQG's friction estimate.

    Parameters
    ----------
    rows
        The study's rows (:func:`gimbalstab.report.study.law_row`).
    """
    fig = Figure(figsize=(9.0, 7.5), layout="constrained")
    top, bottom = fig.subplots(2, 1)
    laws = [r["law"] for r in rows]
    x = np.arange(len(laws))
    width = 0.27
    for i, key in enumerate(("no_control", "pi_notch", "lqg")):
        values = np.array([r[key]["los_rate_rms"] for r in rows]) * MRAD
        bars = top.bar(x + (i - 1) * width, values, width, color=COLORS[key], label=LABELS[key])
        for bar, r in zip(bars, rows):
            if r[key]["diverged"]:
                top.text(bar.get_x() + width / 2, bar.get_height(), "diverged", rotation=90, ha="center",
                         va="bottom", fontsize=7)
    for xi, r in zip(x, rows):
        top.text(xi + width, r["lqg"]["los_rate_rms"] * MRAD, f"{r['none_over_lqg']:.0f}x", ha="center",
                 va="bottom", fontsize=8, color=COLORS["lqg"])
    top.set_yscale("log")
    finite = [r[k]["los_rate_rms"] * MRAD for r in rows for k in ("no_control", "pi_notch", "lqg")]
    finite = [v for v in finite if np.isfinite(v) and v > 0]
    if finite:
        top.set_ylim(min(finite) / 2.0, max(finite) * 6.0)
    top.set_xticks(x, [f"{r['law']}\n({r['relative_rate']})" for r in rows])
    top.set(ylabel="LOS-rate rms (mrad/s)",
            title="LOS-rate rms under each friction law (label over LQG: no control / LQG)")
    top.grid(True, axis="y", which="both", alpha=0.3)
    top.legend(loc="upper center", fontsize=8, ncol=3)

    corr = [r["friction_estimate"]["correlation"] for r in rows]
    err = [r["friction_estimate"]["rms_error"] for r in rows]
    level = [r["friction_rms"] for r in rows]
    bottom.bar(x - width / 2, level, width, color=TRUTH_COLOR, label="actual T_f rms")
    bottom.bar(x + width / 2, err, width, color=COLORS["lqg"], label="estimate error rms")
    for xi, c, e, lv in zip(x, corr, err, level):
        c_text = "n/a" if c is None or not np.isfinite(c) else f"{c:.2f}"
        bottom.text(xi, max(e, lv), f"corr {c_text}", ha="center", va="bottom", fontsize=8)
    bottom.set_xticks(x, laws)
    bottom.set(ylabel="torque (in-oz)", title="the LQG's friction estimate under each law (corr: estimate vs actual)")
    bottom.set_ylim(0, 1.45 * max(max(err), max(level)))
    bottom.grid(True, axis="y", alpha=0.3)
    bottom.legend(loc="upper center", fontsize=8, ncol=2)
    return fig
