"""Interactive (plotly) figures of a robustness sweep, for its HTML page.

A sweep of 10,000 runs must still give a page of a few MB that opens in a second or two, so
the distributions are binned here and only the counts go into the page (the metric against
the parameters is :mod:`gimbalstab.report.sweep_parameters`, binned too). The full-precision
rows stay in ``results.parquet``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import plotly.graph_objects as go
import pyarrow as pa
from plotly.subplots import make_subplots

from gimbalstab.errors import ReportError
from gimbalstab.report.interactive import LQG_COLOR, MARK_COLOR, NONE_COLOR, TRUTH_COLOR, finish_layout
from gimbalstab.sweep.sampling import parameter_unit

Array = np.ndarray
#: Each metric's display scale and unit (a metric not listed is shown as recorded).
METRIC_UNITS = {
    "los_rate_rms": (1e3, "mrad/s"),
    "los_rate_peak": (1e3, "mrad/s"),
    "gyro_output_rms": (1e3, "mV"),
    "control_rms": (1.0, "V"),
    "saturation_fraction": (100.0, "%"),
    "friction_estimate_rms_error": (1.0, "in-oz"),
    "friction_estimate_correlation": (1.0, "-"),
}
CONTROLLER_NAMES = {"lqg": "LQG", "pi-notch": "PI + notch", "none": "no control"}
COLORS = (LQG_COLOR, MARK_COLOR, TRUTH_COLOR)
UNSTABLE_COLOR = NONE_COLOR
HISTOGRAM_BINS = 40
#: A metric whose finite values span more than this ratio (all > 0) is binned and drawn on a log axis.
LOG_SPAN = 100.0


@dataclass(frozen=True)
class Runs:
    """One controller's rows of a results table, as arrays.

    Attributes
    ----------
    controller
        Its name (``"lqg"``, ``"pi-notch"``).
    run, seed
        Run numbers and simulation seeds, shape (n,).
    stable
        True where the run was stable and valid, shape (n,).
    radius
        Closed-loop spectral radius, shape (n,) (NaN where the run could not be built).
    failure
        Why an unstable run failed ("" if stable), n strings.
    columns
        Every parameter and metric column by name, float64, shape (n,) each (NaN where not recorded).
    """

    controller: str
    run: Array
    seed: Array
    stable: Array
    radius: Array
    failure: list[str]
    columns: dict[str, Array]


def controller_runs(table: pa.Table, *, columns: Sequence[str]) -> list[Runs]:
    """The rows of each controller (in order of first appearance), with the named float columns.

    Raises
    ------
    ReportError
        When a column is missing (the caller puts the file's name in front).
    """
    needed = ("run", "controller", "seed", "stable", "failure", "closed_loop_radius", *columns)
    missing = [c for c in needed if c not in table.column_names]
    if missing:
        raise ReportError(f"the results table has no column {missing[0]!r}")
    names = np.asarray(table.column("controller").to_pylist(), dtype=object)
    out = []
    for name in dict.fromkeys(names.tolist()):
        at = np.flatnonzero(names == name)
        rows = table.take(pa.array(at))
        out.append(Runs(
            controller=str(name),
            run=np.asarray(rows.column("run").to_numpy(zero_copy_only=False), dtype=np.int64),
            seed=np.asarray(rows.column("seed").to_numpy(zero_copy_only=False), dtype=np.uint64),
            stable=np.asarray(rows.column("stable").to_numpy(zero_copy_only=False), dtype=bool),
            radius=np.asarray(rows.column("closed_loop_radius").to_numpy(zero_copy_only=False), dtype=float),
            failure=[str(f or "") for f in rows.column("failure").to_pylist()],
            columns={c: np.asarray(rows.column(c).to_numpy(zero_copy_only=False), dtype=float) for c in columns},
        ))
    return out


def display_name(controller: str) -> str:
    """``"LQG"`` for ``"lqg"``, ``"PI + notch"`` for ``"pi-notch"``; others as they are."""
    return CONTROLLER_NAMES.get(controller, controller)


def metric_label(metric: str) -> str:
    """The metric with its display unit, e.g. ``"los_rate_rms (mrad/s)"``."""
    return f"{metric} ({METRIC_UNITS.get(metric, (1.0, '-'))[1]})"


def parameter_label(key: str) -> str:
    """The key path with its unit, e.g. ``"gimbal.inertia (in-oz-s^2)"``; a unit not known is left out."""
    unit = parameter_unit(key)
    return f"{key} ({unit})" if unit else key


def scaled(metric: str, values: Array) -> Array:
    """The metric's values in its display unit (:data:`METRIC_UNITS`)."""
    return values * METRIC_UNITS.get(metric, (1.0, "-"))[0]


def _is_log(values: Array) -> bool:
    return bool(len(values)) and float(values.min()) > 0 and float(values.max()) > LOG_SPAN * float(values.min())


def histogram_edges(values: Array, *, bins: int = HISTOGRAM_BINS) -> tuple[Array, bool]:
    """Bin edges common to every controller's values of one metric, and whether they are log-spaced.

    Parameters
    ----------
    values
        Every finite value of the metric, any unit, shape (n,).
    bins
        Number of bins.

    Returns
    -------
    edges
        Shape (bins + 1,), increasing; the last edge is the largest value (included in the last bin).
    log
        True when the values are all positive and span more than :data:`LOG_SPAN`.

    Examples
    --------
    >>> edges, log = histogram_edges(np.array([1.0, 2.0, 3.0]), bins=2)
    >>> edges.tolist(), log
    ([1.0, 2.0, 3.0], False)
    """
    if not len(values):
        return np.linspace(0.0, 1.0, bins + 1), False
    lo, hi = float(values.min()), float(values.max())
    if _is_log(values):
        return np.geomspace(lo, hi, bins + 1), True
    if not hi > lo:  # every run gave the same number
        half = 0.5 * abs(lo) if lo else 0.5
        lo, hi = lo - half, hi + half
    return np.linspace(lo, hi, bins + 1), False


def rgba(color: str, alpha: float) -> str:
    """``"rgba(r,g,b,alpha)"`` of a ``"#rrggbb"`` colour."""
    r, g, b = (int(color[i:i + 2], 16) for i in (1, 3, 5))
    return f"rgba({r},{g},{b},{alpha})"


def distributions_figure(runs: Sequence[Runs], *, metrics: Sequence[str], bins: int = HISTOGRAM_BINS) -> go.Figure:
    """A histogram of each metric over the stable runs, every controller overlaid on common bins.

    The counts are computed here; a bin is drawn as a step, and hovering it shows its range and
    count. A metric spanning more than :data:`LOG_SPAN` is binned and drawn on a log axis.
    """
    cols = 1 if len(metrics) == 1 else 2
    n_rows = math.ceil(len(metrics) / cols)
    fig = make_subplots(rows=n_rows, cols=cols, subplot_titles=[metric_label(m) for m in metrics],
                        vertical_spacing=0.5 / max(n_rows, 1) if n_rows > 1 else 0.1, horizontal_spacing=0.08)
    for k, metric in enumerate(metrics):
        row, col = k // cols + 1, k % cols + 1
        values = {r.controller: scaled(metric, r.columns[metric][r.stable]) for r in runs}
        values = {c: v[np.isfinite(v)] for c, v in values.items()}
        edges, log = histogram_edges(np.concatenate(list(values.values())), bins=bins)
        unit = METRIC_UNITS.get(metric, (1.0, "-"))[1]
        for j, r in enumerate(runs):
            counts = np.histogram(values[r.controller], bins=edges)[0]
            color = COLORS[j % len(COLORS)]
            name = display_name(r.controller)
            text = [f"{name}: {c} of {len(values[r.controller])} stable runs<br>{metric} in [{a:.4g}, {b:.4g}] {unit}"
                    for c, a, b in zip(counts, edges[:-1], edges[1:])]
            fig.add_trace(go.Scatter(
                x=edges.astype(np.float32), y=np.append(counts, counts[-1]).astype(np.int32), mode="lines",
                line={"shape": "hv", "color": color, "width": 1.5}, fill="tozeroy", fillcolor=rgba(color, 0.25),
                name=name, legendgroup=r.controller, showlegend=k == 0, text=[*text, text[-1]],
                hovertemplate="%{text}<extra></extra>"), row=row, col=col)
        if log:
            fig.update_xaxes(type="log", row=row, col=col)
        fig.update_yaxes(title_text="runs" if col == 1 else None, row=row, col=col)
    fig.update_layout(hovermode="closest")
    return finish_layout(fig, title="Distribution of each metric over the stable runs", height=300 * n_rows + 80)
