"""The trade-off's HTML page (``tradeoff --html``), built from its directory's files.

Next to ``tradeoff.png``/``.svg``, ``tradeoff.json`` and ``tradeoff_table.txt`` of
:func:`gimbalstab.report.tradeoff.write_tradeoff`, a directory holds ``provenance.json`` and
``config.toml``; the page reads only these. ``tradeoff.json`` holds every point (the chosen
weights or gains and the margins they reach), so no run is kept.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from itertools import product
from pathlib import Path
from typing import Any

import plotly.graph_objects as go
from plotly.subplots import make_subplots

from gimbalstab.errors import ReportError
from gimbalstab.report.files import read_json, read_png, read_provenance, write_provenance
from gimbalstab.report.interactive import LQG_COLOR, MRAD, NONE_COLOR, finish_layout
from gimbalstab.report.page import Page, PageFigure, PageTable, figure_div, write_page
from gimbalstab.report.tradeoff import (
    RESTART_HEADER,
    SENSOR_TAG,
    TRADEOFF_HEADER,
    restart_rows,
    sensor_sets,
    tradeoff_rows,
)
from gimbalstab.tuning.tradeoff import TradeoffPoint

TITLE = "gimbalstab: LOS-rate error against gain margin, LQG, PI + notch and H-infinity"
FIGURE_STEMS = ("tradeoff",)
POINT_FLOATS = ("training_rms", "test_mean", "test_std")
HINF_COLOR = "#7b3fa0"


@dataclass(frozen=True)
class TradeoffBundle:
    """Everything the trade-off's page shows, as read from its directory."""

    directory: Path
    points: list[TradeoffPoint]
    settings: dict[str, Any]
    period: float
    provenance: dict[str, Any]
    config_toml: str
    png: dict[str, bytes]
    missing_png: list[str]


def write_tradeoff_data(out: Path, *, command: str, config_toml: str, seeds: Mapping[str, object]) -> list[Path]:
    """Write ``provenance.json`` and ``config.toml`` next to the trade-off's files."""
    return write_provenance(out, command=command, seeds=seeds, config_toml=config_toml)


def _point(d: Any, path: Path, i: int) -> TradeoffPoint:
    if not isinstance(d, dict):
        raise ReportError(f"{path}: points[{i}] is not an object")
    fields: dict[str, Any] = {k: (math.nan if k in POINT_FLOATS and v is None else v) for k, v in d.items()
                              if k != "design_file"}  # derived from the others (TradeoffPoint.design_file)
    try:
        return TradeoffPoint(**fields)
    except TypeError as exc:
        raise ReportError(f"{path}: points[{i}] is malformed ({exc})") from None


def load_tradeoff_bundle(directory: Path) -> TradeoffBundle:
    """Read what :func:`write_tradeoff_data` and ``write_tradeoff`` wrote.

    Raises
    ------
    ReportError
        Naming the first missing or malformed file.
    """
    if not directory.is_dir():
        raise ReportError(f"{directory}: not a directory")
    path = directory / "tradeoff.json"
    doc = read_json(path, required=("points", "settings"))
    if not isinstance(doc["points"], list) or not doc["points"]:
        raise ReportError(f"{path}: 'points' must be a non-empty list")
    provenance, config_toml = read_provenance(directory)
    try:
        period = float(doc["settings"]["period"])
    except (KeyError, TypeError, ValueError) as exc:
        raise ReportError(f"{path}: settings.period is missing or malformed ({exc!r})") from None
    png, missing = read_png(directory, FIGURE_STEMS)
    return TradeoffBundle(directory=directory, points=[_point(d, path, i) for i, d in enumerate(doc["points"])],
                          settings=doc["settings"], period=period, provenance=provenance, config_toml=config_toml,
                          png=png, missing_png=missing)


def tradeoff_curve(points: Sequence[TradeoffPoint], *, period: float) -> go.Figure:
    """Best test-seed LOS-rate rms against the demanded gain margin, and each family over the LQG; one column per delay.

    Hovering a margin demand shows, for each family, its rms, the chosen weights or gains and the
    margins they reach.
    """
    delays = sorted({p.delay for p in points})
    titles = [f"delay {d * 1e3:g} ms ({d / period:g} T)" for d in delays]
    fig = make_subplots(rows=2, cols=len(delays), shared_xaxes=True, vertical_spacing=0.08, row_heights=[0.6, 0.4],
                        subplot_titles=titles)
    styles = {"lqg": (LQG_COLOR, "circle", "LQG"), "pi-notch": (NONE_COLOR, "square", "PI + notch"),
              "hinf": (HINF_COLOR, "triangle-up", "H-infinity")}
    for (col, delay), sensors in product(enumerate(delays, start=1), sensor_sets(points)):
        dash, tag = ("solid", "") if sensors == "gyro" else ("dash", SENSOR_TAG)
        best: dict[str, dict[float, TradeoffPoint]] = {}
        for family, (color, symbol, label) in styles.items():
            pts = sorted((p for p in points if p.family == family and p.delay == delay and p.found and p.sensors == sensors),
                         key=lambda p: p.gain_margin_db)
            best[family] = {p.gain_margin_db: p for p in pts}
            text = [_tradeoff_text(label, p) for p in pts]
            fig.add_trace(go.Scatter(
                x=[p.gain_margin_db for p in pts], y=[p.test_mean * MRAD for p in pts], mode="lines+markers",
                name=label + tag, legendgroup=family + tag, showlegend=col == 1, line={"color": color, "dash": dash},
                marker={"symbol": symbol, "size": 9, "color": color},
                error_y={"type": "data", "array": [p.test_std * MRAD for p in pts], "visible": True},
                text=text, hovertemplate="%{text}<extra></extra>"), row=1, col=col)
        for family, color, short in (("pi-notch", "black", "PI"), ("hinf", HINF_COLOR, "H-inf")):
            common = sorted(set(best["lqg"]) & set(best[family]))
            ratio = [best[family][g].test_mean / best["lqg"][g].test_mean for g in common]
            if common:
                fig.add_trace(go.Scatter(x=common, y=ratio, mode="lines+markers", name=f"{styles[family][2]} / LQG{tag}",
                                         legendgroup=f"ratio {family}{tag}", showlegend=col == 1,
                                         line={"color": color, "dash": dash},
                                         hovertemplate=f"GM %{{x:g}} dB<br>{short} / LQG %{{y:.3f}}<extra></extra>"),
                              row=2, col=col)
        fig.add_hline(y=1.0, line={"width": 1, "color": "grey"}, row=2, col=col)
        fig.update_xaxes(title_text="demanded gain margin, both ways (dB)", row=2, col=col)
    fig.update_yaxes(title_text="best LOS-rate rms (mrad/s)", row=1, col=1)
    fig.update_yaxes(title_text="rms ratio (-)", row=2, col=1)
    fig.update_layout(hovermode="x unified")  # both families at one demand: their points may nearly coincide
    return finish_layout(fig, title="Best LOS-rate rms against the demanded gain margin (mean ± std over test seeds)",
                   height=640)


def _tradeoff_text(label: str, p: TradeoffPoint) -> str:
    params = ", ".join(f"{k} {v:.4g}" for k, v in p.parameters.items())
    m = p.margins
    gm = f"[{_fmt(m.get('gain_margin_lower_db'), '+.1f')}, {_fmt(m.get('gain_margin_upper_db'), '+.1f')}] dB"
    return (f"{label}, GM >= {p.gain_margin_db:g} dB<br>rms {p.test_mean * MRAD:.3f} ± {p.test_std * MRAD:.3f} mrad/s"
            f"<br>{params}<br>reached: GM {gm}, PM {_fmt(m.get('phase_margin_deg'), '.1f')} deg")


def _fmt(value: object, spec: str) -> str:
    return format(value, spec) if isinstance(value, int | float) else str(value)


def chosen_rows(points: Sequence[TradeoffPoint]) -> list[list[str]]:
    """One row per found point: its family, delay, demand, parameters and the margins reached."""
    rows = []
    for p in sorted((p for p in points if p.found), key=lambda p: (p.sensors, p.delay, p.family, p.gain_margin_db)):
        m = p.margins
        rows.append([
            p.family + ("" if p.sensors == "gyro" else SENSOR_TAG), f"{p.delay * 1e3:g}", f"{p.gain_margin_db:g}",
            ", ".join(f"{k} = {v:.4g}" for k, v in p.parameters.items()),
            f"[{_fmt(m.get('gain_margin_lower_db'), '+.2f')}, {_fmt(m.get('gain_margin_upper_db'), '+.2f')}]",
            _fmt(m.get("phase_margin_deg"), ".1f"),
            f"{p.test_mean * MRAD:.3f} ± {p.test_std * MRAD:.3f}",
            str(p.design_file),
        ])
    return rows


def tradeoff_page(bundle: TradeoffBundle) -> Page:
    """The trade-off's tables and figure."""
    tables = [
        PageTable(id="tradeoff", title="Best LOS-rate rms at each demanded gain margin", header=TRADEOFF_HEADER,
                  rows=tradeoff_rows(bundle.points)),
        PageTable(id="chosen", title="The chosen designs and the margins they reach",
                  header=("family", "delay (ms)", "GM demand (dB)", "parameters", "GM reached (dB)", "PM (deg)",
                          "test rms (mrad/s)", "design file"), rows=chosen_rows(bundle.points),
                  note=("Each design file is in the directory; 'gimbalstab design --from-tradeoff DIR --gm G [--delay T] "
                        "[--family F] [--sensors gyro+base]' picks one (a base-gyro row's with --sensors gyro+base).")),
        PageTable(id="restarts", title="How close to best: the training rms each restart of the search reached",
                  header=RESTART_HEADER, rows=restart_rows(bundle.points)),
    ]
    fig = tradeoff_curve(bundle.points, period=bundle.period)
    figures = [PageFigure(html=figure_div(fig, div_id="fig-tradeoff"),
                          caption="Hover a demanded margin for each family's weights or gains and the margins they reach.")]
    return Page(title=TITLE, provenance=bundle.provenance, config_toml=bundle.config_toml, tables=tables,
                figures=figures, png=bundle.png, missing_png=bundle.missing_png,
                data_note="Every point, with its weights or gains and the margins they reach, is in tradeoff.json.")


def write_tradeoff_report(directory: Path) -> Path:
    """Build ``report.html`` in a trade-off's directory from the files there; returns its path.

    Raises
    ------
    ReportError
        Naming the first missing or malformed file.
    """
    bundle = load_tradeoff_bundle(directory)
    return write_page(directory, lambda: tradeoff_page(bundle), source="tradeoff.json", malformed=(KeyError, TypeError, ValueError, AttributeError))
