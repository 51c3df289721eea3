"""The sweep page's metric-against-parameter figure: where the runs fall, the worst runs, the unstable runs.

Drawing every run of a 10,000-run sweep as a point costs the page its first render (WebGL,
which headless Chromium draws in software, takes over a second to start; SVG, longer for
that many points). What a person reads off the figure is where the runs lie and which ones
are bad, so each panel holds

- the density of the stable runs, a 2-D histogram computed here (only the counts go into
  the page; hover a cell for its count);
- the :data:`WORST_MARKERS` stable runs with the largest metric, as points to hover;
- every unstable run counted in a red band above the data, by parameter value, and the
  :data:`UNSTABLE_MARKERS` with the largest closed-loop spectral radius as crosses in it.

Every run's row stays in ``results.parquet``; the page's tables list the worst and the most
unstable runs.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import plotly.graph_objects as go
from plotly.subplots import make_subplots

from gimbalstab.errors import ReportError
from gimbalstab.report.interactive import finish_layout
from gimbalstab.report.sweep_interactive import (
    COLORS,
    METRIC_UNITS,
    UNSTABLE_COLOR,
    Runs,
    display_name,
    histogram_edges,
    metric_label,
    parameter_label,
    rgba,
    scaled,
)

Array = np.ndarray
#: Stable runs marked per controller (the largest metric first), and unstable runs (the largest radius first).
WORST_MARKERS, UNSTABLE_MARKERS = 10, 100
#: Bins of the density along a parameter and along the metric.
X_BINS, Y_BINS = 40, 30
MAX_COLUMNS = 3


def _band(edges: Array, log: bool) -> tuple[float, float]:
    """Where the unstable runs are drawn: a band just above the metric's range."""
    lo, hi = float(edges[0]), float(edges[-1])
    if log:
        return hi * 1.15, hi * 1.6
    return hi + 0.04 * (hi - lo), hi + 0.12 * (hi - lo)


def _by_radius(r: Runs, count: int) -> Array:
    """The unstable runs' indices, the largest spectral radius first (none: last), the first ``count``."""
    bad = np.flatnonzero(~r.stable)
    key = np.where(np.isfinite(r.radius[bad]), -r.radius[bad], np.inf)
    return bad[np.lexsort((r.run[bad], key))][:count]


def parameters_figure(runs: Sequence[Runs], *, parameters: Sequence[str], metric: str) -> go.Figure:
    """A metric against each swept parameter: one row of panels per controller, one panel per parameter.

    Raises
    ------
    ReportError
        When the sweep has no swept parameter.
    """
    if not parameters:
        raise ReportError("the sweep has no swept parameters to plot against")
    unit = METRIC_UNITS.get(metric, (1.0, "-"))[1]
    ys = [scaled(metric, r.columns[metric]) for r in runs]
    good = [r.stable & np.isfinite(y) for r, y in zip(runs, ys)]
    y_edges, log = histogram_edges(np.concatenate([y[g] for y, g in zip(ys, good)]), bins=Y_BINS)
    band = _band(y_edges, log)
    cols = min(len(parameters), MAX_COLUMNS)
    per = math.ceil(len(parameters) / cols)
    n_rows = per * len(runs)
    fig = make_subplots(rows=n_rows, cols=cols, shared_yaxes="all", horizontal_spacing=0.03,
                        vertical_spacing=0.4 / n_rows if n_rows > 1 else 0.1)
    for j, (r, y, g) in enumerate(zip(runs, ys, good)):
        name, color = display_name(r.controller), COLORS[j % len(COLORS)]
        stable_at = np.flatnonzero(g)
        worst = stable_at[np.argsort(-y[stable_at], kind="stable")[:WORST_MARKERS]]
        bad, shown = np.flatnonzero(~r.stable), _by_radius(r, UNSTABLE_MARKERS)
        radius = [f"{v:.6g}" if np.isfinite(v) else "none" for v in r.radius[shown]]
        for k, parameter in enumerate(parameters):
            row, col = j * per + k // cols + 1, k % cols + 1
            x = r.columns[parameter]
            x_edges, x_log = histogram_edges(np.concatenate([q.columns[parameter] for q in runs]), bins=X_BINS)
            counts = np.histogram2d(x[g], y[g], bins=(x_edges, y_edges))[0].T
            fig.add_trace(go.Heatmap(
                x=x_edges.astype(np.float32), y=y_edges.astype(np.float32),
                z=np.where(counts > 0, counts, np.nan).astype(np.float32), zmin=1, showscale=False,
                colorscale=[[0.0, rgba(color, 0.18)], [1.0, color]], hoverongaps=False, name=f"{name}: stable runs",
                hovertemplate=f"{name}: %{{z}} stable runs<br>{parameter} near %{{x:.4~g}}<br>{metric} near %{{y:.3~g}} {unit}"
                              "<extra></extra>"), row=row, col=col)
            if len(bad):
                n_bad = np.histogram(x[bad], bins=x_edges)[0]
                fig.add_trace(go.Heatmap(
                    x=x_edges.astype(np.float32), y=np.array(band, dtype=np.float32),
                    z=np.where(n_bad > 0, n_bad, np.nan).astype(np.float32)[None, :], zmin=0, showscale=False,
                    colorscale=[[0.0, rgba(UNSTABLE_COLOR, 0.15)], [1.0, rgba(UNSTABLE_COLOR, 0.6)]], hoverongaps=False,
                    name=f"{name}: unstable runs",
                    hovertemplate=f"{name}: %{{z}} unstable runs<br>{parameter} near %{{x:.4~g}}<extra></extra>"), row=row, col=col)
                fig.add_trace(go.Scatter(
                    x=x[shown].astype(np.float32), y=np.full(len(shown), math.sqrt(band[0] * band[1]) if log else sum(band) / 2,
                                                             dtype=np.float32),
                    customdata=r.run[shown].astype(np.int32), text=radius, mode="markers", name=f"{name} unstable",
                    legendgroup=f"{r.controller} unstable", showlegend=k == 0,
                    marker={"color": UNSTABLE_COLOR, "symbol": "x", "size": 6},
                    hovertemplate=f"{name}, run %{{customdata}}: unstable, spectral radius %{{text}}<br>"
                                  f"{parameter} %{{x:.5~g}}<extra></extra>"), row=row, col=col)
            fig.add_trace(go.Scatter(
                x=x[worst].astype(np.float32), y=y[worst].astype(np.float32), customdata=r.run[worst].astype(np.int32),
                mode="markers", name=name, legendgroup=r.controller, showlegend=k == 0,
                marker={"color": color, "size": 7, "line": {"color": "black", "width": 1}},
                hovertemplate=f"{name}, run %{{customdata}}<br>{parameter} %{{x:.5~g}}<br>{metric} %{{y:.4~g}} {unit}<extra></extra>"),
                row=row, col=col)
            fig.update_xaxes(title_text=parameter_label(parameter), type="log" if x_log else "linear", row=row, col=col)
            if col == 1:
                fig.update_yaxes(title_text=f"{name}: {metric_label(metric)}", row=row, col=col)
    top = band[1] * 1.05 if log else band[1] + 0.01 * (band[1] - float(y_edges[0]))
    bottom = float(y_edges[0]) / 1.05 if log else float(y_edges[0]) - 0.02 * (band[1] - float(y_edges[0]))
    fig.update_yaxes(type="log" if log else "linear", range=[math.log10(bottom), math.log10(top)] if log else [bottom, top])
    fig.update_layout(hovermode="closest")
    return finish_layout(fig, title=f"{metric} against each swept parameter (red band: unstable runs)",
                         height=250 * n_rows + 90)


def stability_map_figure(runs: Sequence[Runs], *, x: str, y: str, metric: str) -> go.Figure:
    """Fraction of stable runs at each point of a 2-D grid of ``x`` and ``y``, one panel per controller.

    Hovering a cell shows how many of its runs were stable and the median of ``metric`` over them.
    """
    unit = METRIC_UNITS.get(metric, (1.0, "-"))[1]
    xs = np.unique(np.concatenate([r.columns[x] for r in runs]))
    ys = np.unique(np.concatenate([r.columns[y] for r in runs]))
    fig = make_subplots(rows=1, cols=len(runs), shared_yaxes=True, horizontal_spacing=0.05,
                        subplot_titles=[display_name(r.controller) for r in runs])
    for j, r in enumerate(runs):
        ix, iy = np.searchsorted(xs, r.columns[x]), np.searchsorted(ys, r.columns[y])
        total, stable = np.zeros((len(ys), len(xs))), np.zeros((len(ys), len(xs)))
        np.add.at(total, (iy, ix), 1)
        np.add.at(stable, (iy, ix), r.stable)
        values = scaled(metric, r.columns[metric])
        median = np.full(total.shape, np.nan)
        for a, b in zip(*np.nonzero(stable)):
            at = (iy == a) & (ix == b) & r.stable & np.isfinite(values)
            median[a, b] = np.median(values[at]) if np.any(at) else np.nan
        text = [[f"{int(stable[a, b])} of {int(total[a, b])} stable, median {metric} "
                 + (f"{median[a, b]:.4g} {unit}" if np.isfinite(median[a, b]) else "-") for b in range(len(xs))]
                for a in range(len(ys))]
        fig.add_trace(go.Heatmap(
            x=xs, y=ys, z=np.where(total > 0, stable / np.maximum(total, 1), np.nan), zmin=0.0, zmax=1.0,
            colorscale="RdYlBu", showscale=j == len(runs) - 1, colorbar={"title": {"text": "stable"}}, text=text,
            name=f"{display_name(r.controller)}: fraction stable", hoverongaps=False,
            hovertemplate=f"{display_name(r.controller)}: %{{text}}<br>{x} %{{x:.5~g}}<br>{y} %{{y:.5~g}}<extra></extra>"),
            row=1, col=j + 1)
        fig.update_xaxes(title_text=parameter_label(x), row=1, col=j + 1)
    fig.update_yaxes(title_text=parameter_label(y), row=1, col=1)
    return finish_layout(fig, title="Fraction of stable runs over the grid", height=420)
