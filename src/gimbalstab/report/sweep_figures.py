"""Figures of a robustness sweep: rms histograms, rms against each parameter, stability maps.

Each function takes the results table (from :func:`gimbalstab.sweep.read_results`) and
returns a :class:`matplotlib.figure.Figure`; nothing here shows a window.
"""

from __future__ import annotations

from collections.abc import Sequence

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
import pyarrow as pa  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from gimbalstab.errors import GimbalstabError  # noqa: E402
from gimbalstab.report.sweep_interactive import histogram_edges, parameter_label  # noqa: E402
from gimbalstab.sweep.summary import parameter_columns  # noqa: E402

MRAD = 1e3
STABLE_COLOR, UNSTABLE_COLOR = "#1f5aa6", "#c0392b"
#: Above this many stable runs per panel, the metric against a parameter is drawn as a density (hexagonal bins).
DENSITY_ABOVE = 2000


def _column(table: pa.Table, name: str) -> np.ndarray:
    if name not in table.column_names:
        raise GimbalstabError(f"the results table has no column {name!r}")
    return np.asarray(table.column(name).to_numpy(zero_copy_only=False))


def _controllers(table: pa.Table) -> list[str]:
    return list(dict.fromkeys(table.column("controller").to_pylist()))


def _of(table: pa.Table, controller: str) -> pa.Table:
    return table.filter(pa.array([c == controller for c in table.column("controller").to_pylist()]))


def _scale(metric: str) -> tuple[float, str]:
    if metric.startswith("los_rate"):
        return MRAD, f"{metric} (mrad/s)"
    return 1.0, metric


def histogram_figure(table: pa.Table, *, metric: str = "los_rate_rms", bins: int = 40) -> Figure:
    """Histogram of a metric over the stable runs, one panel per controller.

    The bins are common to the controllers, and log-spaced on a log axis when the values span
    more than :data:`~gimbalstab.report.sweep_interactive.LOG_SPAN` (as on the page).
    """
    names = _controllers(table)
    fig = Figure(figsize=(8.0, 3.2 * len(names)), layout="constrained")
    axes = fig.subplots(len(names), 1, squeeze=False)[:, 0]
    scale, label = _scale(metric)
    stable_values = {}
    for name in names:
        rows = _of(table, name)
        v = _column(rows, metric).astype(float)[_column(rows, "stable").astype(bool)] * scale
        stable_values[name] = (rows, v[np.isfinite(v)])
    edges, log = histogram_edges(np.concatenate([v for _, v in stable_values.values()]), bins=bins)
    for ax, name in zip(axes, names):
        rows, values = stable_values[name]
        if len(values):
            ax.hist(values, bins=edges, color=STABLE_COLOR, alpha=0.85)
        if log:
            ax.set_xscale("log")
        ax.set_title(f"{name}: {len(values)} stable of {rows.num_rows} runs")
        ax.set_xlabel(label)
        ax.set_ylabel("runs")
        ax.grid(True, alpha=0.3)
    return fig


def metric_vs_parameters_figure(table: pa.Table, *, metrics: Sequence[str], metric: str = "los_rate_rms") -> Figure:
    """A metric against each swept parameter; unstable runs are marked along the top edge."""
    params = parameter_columns(table, metrics=tuple(metrics))
    if not params:
        raise GimbalstabError("the sweep has no swept parameters to plot against")
    names = _controllers(table)
    fig = Figure(figsize=(4.0 * len(params), 3.2 * len(names)), layout="constrained")
    axes = fig.subplots(len(names), len(params), squeeze=False)
    scale, label = _scale(metric)
    every = _column(table, metric).astype(float)[_column(table, "stable").astype(bool)] * scale
    log = histogram_edges(every[np.isfinite(every)])[1]
    for i, name in enumerate(names):
        rows = _of(table, name)
        stable = _column(rows, "stable").astype(bool) & np.isfinite(_column(rows, metric).astype(float))
        y = _column(rows, metric).astype(float) * scale
        top = np.nanmax(y[stable]) * (1.3 if log else 1.0) if np.any(stable) else 1.0
        for j, p in enumerate(params):
            ax = axes[i, j]
            x = _column(rows, p).astype(float)
            if int(np.sum(stable)) > DENSITY_ABOVE:
                ax.hexbin(x[stable], y[stable], gridsize=40, mincnt=1, cmap="Blues", yscale="log" if log else "linear")
            else:
                ax.plot(x[stable], y[stable], ".", ms=3, color=STABLE_COLOR, label="stable")
            if log:
                ax.set_yscale("log")
            if np.any(~stable):
                ax.plot(x[~stable], np.full(int(np.sum(~stable)), top), "x", color=UNSTABLE_COLOR, label="unstable")
                ax.legend(loc="upper left", fontsize=8)
            ax.set_xlabel(parameter_label(p))
            ax.set_ylabel(f"{name}: {label}" if j == 0 else "")
            ax.grid(True, alpha=0.3)
    return fig


def stability_map_figure(table: pa.Table, *, x: str, y: str, controller: str) -> Figure:
    """Fraction of stable runs over a 2-D grid of ``x`` and ``y`` (the sweep's two grid axes)."""
    rows = _of(table, controller)
    if rows.num_rows == 0:
        raise GimbalstabError(f"the results table has no runs of controller {controller!r}")
    xs, ys = _column(rows, x).astype(float), _column(rows, y).astype(float)
    stable = _column(rows, "stable").astype(bool)
    ux, uy = np.unique(xs), np.unique(ys)
    frac = np.full((len(uy), len(ux)), np.nan)
    for a, vy in enumerate(uy):
        for b, vx in enumerate(ux):
            at = (xs == vx) & (ys == vy)
            if np.any(at):
                frac[a, b] = float(np.mean(stable[at]))
    fig = Figure(figsize=(6.4, 5.0), layout="constrained")
    ax = fig.subplots()
    mesh = ax.pcolormesh(ux, uy, frac, shading="nearest", cmap="RdYlBu", vmin=0.0, vmax=1.0)
    fig.colorbar(mesh, ax=ax, label="fraction stable")
    ax.set_xlabel(parameter_label(x))
    ax.set_ylabel(parameter_label(y))
    ax.set_title(f"{controller}: stability over the grid")
    return fig


def sweep_figures(table: pa.Table, *, metrics: Sequence[str], grid: Sequence[str] = ()) -> dict[str, Figure]:
    """Every figure of a sweep, keyed by file stem.

    Parameters
    ----------
    table
        The results table.
    metrics
        The metric columns of the sweep (the rest are parameters).
    grid
        The key paths of its grid axes; two of them add a stability map per controller.
    """
    figs: dict[str, Figure] = {}
    if "los_rate_rms" in metrics:
        figs["hist_los_rate_rms"] = histogram_figure(table)
        if parameter_columns(table, metrics=tuple(metrics)):
            figs["los_rate_rms_vs_parameters"] = metric_vs_parameters_figure(table, metrics=metrics)
    if len(grid) == 2:
        for name in _controllers(table):
            figs[f"stability_map_{name}"] = stability_map_figure(table, x=grid[0], y=grid[1], controller=name)
    return figs
