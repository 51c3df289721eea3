"""The friction study's HTML page (``study friction --html``), built from its directory's files.

Next to the figures, ``study.json`` and ``study_table.txt`` of
:func:`gimbalstab.report.study.write_study`, a directory holds ``runs/<law>/<controller>``
(every sample; the LQG's per-substep law trace stays in its PNG), ``provenance.json`` and
``config.toml``; the page reads only these.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import plotly.graph_objects as go
from plotly.subplots import make_subplots

from gimbalstab.errors import ReportError
from gimbalstab.model.friction import registry
from gimbalstab.report.files import read_json, read_png, read_provenance, read_run, write_provenance
from gimbalstab.report.interactive import LQG_COLOR, MARK_COLOR, MRAD, NONE_COLOR, TRUTH_COLOR, finish_layout
from gimbalstab.report.page import Page, PageFigure, PageTable, figure_div, write_page
from gimbalstab.report.envelope import minmax_envelope
from gimbalstab.report.study import CONTROLLERS, STUDY_HEADER, STUDY_NOTE, FrictionStudy, study_rows
from gimbalstab.sim import SimResult

TITLE = "gimbalstab: the paper's LQG, no control and the PI + notch under six friction laws"
COLORS = {"no_control": NONE_COLOR, "pi_notch": MARK_COLOR, "lqg": LQG_COLOR}
#: Fewer bins than a single-run page, and single precision (ample for a screen): six laws of five
#: traces each share one page with six large PNGs, under 10 MB.
STUDY_BINS = 1000


def _thin(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    xr, yr = minmax_envelope(x, y, bins=STUDY_BINS)
    return xr.astype(np.float32), yr.astype(np.float32)


@dataclass(frozen=True)
class StudyBundle:
    """Everything the study's page shows, as read from its directory."""

    directory: Path
    summary: dict[str, Any]
    provenance: dict[str, Any]
    config_toml: str
    runs: dict[str, dict[str, SimResult]]  # law -> controller -> run
    png: dict[str, bytes]
    missing_png: list[str]


def write_study_data(study: FrictionStudy, out: Path, *, command: str, config_toml: str) -> list[Path]:
    """Write every run (per sample, without substeps), ``provenance.json`` and ``config.toml`` into ``out``."""
    written: list[Path] = []
    empty = np.empty(0)
    for law in study.laws:
        for key, run in law.runs.items():
            run_dir = out / "runs" / law.law / key
            dataclasses.replace(run, substep_time=empty, substep_los_rate=empty, substep_relative_rate=empty,
                                substep_friction=empty).save(run_dir)
            written += sorted(run_dir.iterdir())
    seeds = {"every run": study.scenario.simulation.seed}
    return written + write_provenance(out, command=command, seeds=seeds, config_toml=config_toml)


def load_study_bundle(directory: Path) -> StudyBundle:
    """Read what :func:`write_study_data` and ``write_study`` wrote.

    Raises
    ------
    ReportError
        Naming the first missing or malformed file.
    """
    if not directory.is_dir():
        raise ReportError(f"{directory}: not a directory")
    path = directory / "study.json"
    summary = read_json(path, required=("settings", "laws", "lqg_loses_to_none", "lqg_loses_to_pi"))
    rows = summary["laws"]
    known = registry.law_names()
    if not isinstance(rows, list) or not rows or not all(isinstance(r, dict) and r.get("law") in known for r in rows):
        raise ReportError(f"{path}: 'laws' must be a non-empty list of rows, each with its law, "
                          f"one of {', '.join(known)}")
    provenance, config_toml = read_provenance(directory)
    runs = {r["law"]: {key: read_run(directory / "runs" / r["law"] / key) for key in CONTROLLERS} for r in rows}
    stems = tuple(f"friction_{r['law']}" for r in rows) + ("friction_summary",)
    png, missing = read_png(directory, stems)
    return StudyBundle(directory=directory, summary=summary, provenance=provenance, config_toml=config_toml,
                       runs=runs, png=png, missing_png=missing)


def summary_figure(rows: Sequence[dict[str, Any]]) -> go.Figure:
    """LOS-rate rms of each controller under each law (log scale); hover a law for all three."""
    laws = [r["law"] for r in rows]
    fig = go.Figure()
    for key, name in CONTROLLERS.items():
        fig.add_trace(go.Scatter(x=laws, y=[r[key]["los_rate_rms"] * MRAD for r in rows], mode="markers+lines",
                                 name=name, line={"color": COLORS[key], "width": 1},
                                 marker={"color": COLORS[key], "size": 10},
                                 hovertemplate="%{y:.3f} mrad/s"))
    fig.update_yaxes(type="log", title_text="LOS-rate rms (mrad/s)")
    fig.update_xaxes(title_text="friction law")
    fig.update_layout(hovermode="x unified")
    return finish_layout(fig, title="LOS-rate rms under each friction law, after the start-up", height=460)


def law_figure(law: str, runs: dict[str, SimResult], *, relative_rate: str) -> go.Figure:
    """One law on one time axis: the LOS rate under the two controllers, without control, and the friction.

    The uncontrolled LOS rate is a hundred times larger, so it has its own row.
    """
    fig = make_subplots(rows=3, cols=1, shared_xaxes=True, vertical_spacing=0.05, row_heights=[0.4, 0.25, 0.35])
    for key, row in (("pi_notch", 1), ("lqg", 1), ("no_control", 2)):
        r = runs[key]
        t, y = _thin(r.time, r.los_rate * MRAD)
        fig.add_trace(go.Scatter(x=t, y=y, mode="lines", name=CONTROLLERS[key], line={"color": COLORS[key], "width": 1},
                                 legendgroup=key), row=row, col=1)
    lqg = runs["lqg"]
    for y, name, color, opacity in ((lqg.friction_estimate, "LQG estimate", LQG_COLOR, 0.6),
                                    (lqg.friction, "actual friction (LQG run)", TRUTH_COLOR, 1.0)):
        t, yr = _thin(lqg.time, y)
        fig.add_trace(go.Scatter(x=t, y=yr, mode="lines", name=name, line={"color": color, "width": 1},
                                 opacity=opacity), row=3, col=1)
    fig.update_yaxes(title_text="LOS rate (mrad/s)", row=1, col=1)
    fig.update_yaxes(title_text="no control (mrad/s)", row=2, col=1)
    fig.update_yaxes(title_text="friction (in-oz)", row=3, col=1)
    fig.update_xaxes(title_text="time (s)", row=3, col=1)
    fig.update_layout(hovermode="x unified")
    return finish_layout(fig, title=f"{law} friction (driven by the {relative_rate} relative rate)", height=680)


def study_page(bundle: StudyBundle) -> Page:
    """The study's tables and figures."""
    s = bundle.summary
    rows = s["laws"]
    losers = ", ".join(s["lqg_loses_to_pi"]) or "none"
    tables = [PageTable(id="study", title="Each friction law: LOS-rate rms of each controller", header=STUDY_HEADER,
                        rows=study_rows(rows), verdicts=True,
                        note=f"{STUDY_NOTE} Laws where the PI + notch beats the LQG: {losers}.")]
    figs = [("summary", summary_figure(rows), "Hover a law for the three controllers' rms.")]
    figs += [(f"law_{r['law']}", law_figure(r["law"], bundle.runs[r["law"]], relative_rate=r["relative_rate"]),
              "The same base motion and gyro noise drive every run (one seed).") for r in rows]
    figures = [PageFigure(html=figure_div(fig, div_id=f"fig-{name}"), caption=caption) for name, fig, caption in figs]
    return Page(title=TITLE, provenance=bundle.provenance, config_toml=bundle.config_toml, tables=tables,
                figures=figures, png=bundle.png, missing_png=bundle.missing_png)


def write_study_report(directory: Path) -> Path:
    """Build ``report.html`` in a friction study's directory from the files there; returns its path.

    Raises
    ------
    ReportError
        Naming the first missing or malformed file.
    """
    bundle = load_study_bundle(directory)
    return write_page(directory, lambda: study_page(bundle), source="study.json")
