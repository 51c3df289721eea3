"""A design's page (``gimbalstab report --design FILE``): its loop on the config's plant, its margins and poles.

The directory holds ``design.json`` (how the design was made, the margins measured on the
config's plant, the poles), ``design.toml`` (the design file itself), ``loop_response.csv``,
``provenance.json`` and ``config.toml``; the page reads only these, so ``gimbalstab report DIR``
rebuilds it.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import plotly.graph_objects as go
from plotly.subplots import make_subplots

from gimbalstab.analysis.margins import Loop
from gimbalstab.errors import ReportError
from gimbalstab.report import interactive
from gimbalstab.report.files import (
    LoopResponse,
    loop_response,
    read_json,
    read_loop_response,
    read_provenance,
    write_loop_response,
    write_provenance,
)
from gimbalstab.report.interactive import LQG_COLOR, NONE_COLOR, finish_layout
from gimbalstab.report.jsonio import write_json
from gimbalstab.report.page import Page, PageFigure, PageTable, figure_div, write_page
from gimbalstab.report.tables import margins_rows

SUMMARY_KEYS = ("family", "order", "period", "delay", "made", "plant_matches", "margins", "margins_in_file")
FAMILY_NAMES = {"lqg": "LQG", "pi-notch": "PI + notch", "hinf": "H-infinity"}
RUNS_NOTE = "The design file is design.toml beside this page; the loop response is loop_response.csv."


@dataclass(frozen=True)
class DesignBundle:
    """What the design's page shows, as read from its directory."""

    directory: Path
    summary: dict[str, Any]
    provenance: dict[str, Any]
    config_toml: str
    loop: LoopResponse


def write_design_data(
    out: Path, *, summary: dict[str, Any], design_toml: str, loop: Loop, command: str, config_toml: str
) -> list[Path]:
    """Write ``design.json``, ``design.toml``, ``loop_response.csv``, ``provenance.json`` and ``config.toml``.

    ``summary`` carries :data:`SUMMARY_KEYS`: ``margins`` is ``LoopMargins.to_dict()`` of
    ``loop`` and ``margins_in_file`` what the design file recorded when it was made.
    """
    missing = [k for k in SUMMARY_KEYS if k not in summary]
    if missing:
        raise ValueError(f"the design summary lacks {missing}")
    toml_path = out / "design.toml"
    toml_path.write_text(design_toml, encoding="utf-8")
    written = [write_json(out / "design.json", summary), toml_path,
               write_loop_response(loop_response(loop), out / "loop_response.csv")]
    return written + write_provenance(out, command=command, seeds={}, config_toml=config_toml)


def load_design_bundle(directory: Path) -> DesignBundle:
    """Read what :func:`write_design_data` wrote; a ReportError names the first missing or malformed file."""
    if not directory.is_dir():
        raise ReportError(f"{directory}: not a directory")
    provenance, config_toml = read_provenance(directory)
    return DesignBundle(directory=directory, summary=read_json(directory / "design.json", required=SUMMARY_KEYS),
                        provenance=provenance, config_toml=config_toml,
                        loop=read_loop_response(directory / "loop_response.csv"))


def sensitivity_figure(lr: LoopResponse) -> go.Figure:
    """|S| = |1 / (1 + L)| and |T| = |L / (1 + L)| against frequency: disturbance rejection and its cost."""
    L = 10 ** (lr.magnitude_db / 20) * np.exp(1j * np.radians(lr.phase_deg))
    S, T = 1.0 / (1.0 + L), L / (1.0 + L)
    fig = go.Figure()
    fig.add_hline(y=0.0, line={"dash": "dash", "width": 1, "color": "black"})
    fig.add_hline(y=6.0, line={"dash": "dot", "width": 1, "color": "grey"},
                  annotation_text="|S| = 6 dB (|1 + L| = 0.5)", annotation_position="top left")
    hover = "%{x:.2f} Hz<br>%{y:.2f} dB<extra>"
    fig.add_trace(go.Scatter(x=lr.frequency_hz, y=20 * np.log10(np.abs(S)), mode="lines", line={"color": LQG_COLOR},
                             name="|S|: disturbance to LOS rate, against no control", hovertemplate=hover + "|S|</extra>"))
    fig.add_trace(go.Scatter(x=lr.frequency_hz, y=20 * np.log10(np.abs(T)), mode="lines", line={"color": NONE_COLOR},
                             name="|T|: gyro noise to LOS rate", hovertemplate=hover + "|T|</extra>"))
    fig.update_xaxes(type="log", title_text="frequency (Hz)", tickformat="~g")
    fig.update_yaxes(title_text="dB")
    fig.update_layout(hovermode="x")
    return finish_layout(fig, title="Sensitivity |S| and complementary sensitivity |T| of the loop", height=480)


def pole_map(margins: dict[str, Any]) -> go.Figure:
    """The closed loop's and the controller's poles in the z-plane, with the unit circle."""
    fig = make_subplots(rows=1, cols=1)
    theta = np.linspace(0.0, 2.0 * np.pi, 361)
    fig.add_trace(go.Scatter(x=np.cos(theta), y=np.sin(theta), mode="lines", name="|z| = 1",
                             line={"color": "black", "width": 1}, hoverinfo="skip"))
    for key, name, symbol, color in (("closed_loop_poles", "closed-loop poles", "x", LQG_COLOR),
                                     ("controller_poles", "controller poles", "circle-open", NONE_COLOR)):
        p = np.asarray(margins[key], dtype=float).reshape(-1, 2)
        fig.add_trace(go.Scatter(x=p[:, 0], y=p[:, 1], mode="markers", name=name,
                                 marker={"symbol": symbol, "size": 10, "color": color},
                                 customdata=np.hypot(p[:, 0], p[:, 1]),
                                 hovertemplate="z = %{x:.4f} %{y:+.4f}j<br>|z| = %{customdata:.5f}<extra>" + name + "</extra>"))
    fig.update_xaxes(title_text="Re z", range=[-1.15, 1.15])
    fig.update_yaxes(title_text="Im z", range=[-1.15, 1.15], scaleanchor="x", scaleratio=1)
    return finish_layout(fig, title="Poles in the z-plane: a pole outside |z| = 1 is unstable", height=560)


def made_rows(summary: dict[str, Any]) -> list[list[str]]:
    """How the design was made, and what it is, as (quantity, value) rows."""
    rows = [["family", str(summary["family"])], ["controller order", str(summary["order"])],
            ["sample period", f"{summary['period'] * 1e3:g} ms"],
            ["computation delay of the config", f"{summary['delay'] * 1e3:g} ms"],
            ["made for this config's plant", "yes" if summary["plant_matches"] else "NO: another plant (--other-plant)"]]
    rows += [[str(k), f"{v:.6g}" if isinstance(v, float) else str(v)] for k, v in summary["made"].items()]
    return rows


def changed_rows(summary: dict[str, Any]) -> list[list[str]]:
    """The margins the file recorded against those measured now, where they differ by more than rounding."""
    now, then = summary["margins"], summary["margins_in_file"]
    rows = []
    for key, value in then.items():
        new = now.get(key)
        if isinstance(value, float) and isinstance(new, float) and abs(new - value) > 1e-6 * max(1.0, abs(value)):
            rows.append([key, f"{value:.6g}", f"{new:.6g}"])
        elif type(value) is not type(new) and not (isinstance(value, float) and isinstance(new, float)):
            rows.append([key, str(value), str(new)])
    return rows


def design_page(bundle: DesignBundle) -> Page:
    """The design's tables and figures."""
    s, lr = bundle.summary, bundle.loop
    tables = [PageTable(id="made", title="The design and how it was made", header=("quantity", "value"),
                        rows=made_rows(s)),
              PageTable(id="margins", title="Loop margins on this config's plant, broken at the plant input",
                        header=("quantity", "value"), rows=margins_rows(s["margins"]))]
    changed = changed_rows(s)
    if changed:
        tables.append(PageTable(id="changed", title="Margins that differ from those the design file recorded",
                                header=("quantity", "in the file", "on this plant"), rows=changed,
                                note="The file's margins were measured on the plant it was made for."))
    name = FAMILY_NAMES.get(s["family"], s["family"])
    figs = [
        ("bode", interactive.bode_figure({name: (lr, s["margins"])}),
         "Circles: gain crossovers with their phase margins; diamonds: phase crossovers with their gain margins."),
        ("nyquist", interactive.nyquist_figure({name: lr}), "Hover the curve for its frequency; zoom out for the rest."),
        ("sensitivity", sensitivity_figure(lr), "Below 0 dB the loop rejects a disturbance; above it amplifies it."),
        ("poles", pole_map(s["margins"]), "Hover a pole for its radius."),
    ]
    figures = [PageFigure(html=figure_div(fig, div_id=f"fig-{key}"), caption=caption) for key, fig, caption in figs]
    return Page(title=f"gimbalstab: the {name} design, its loop and its margins", provenance=bundle.provenance,
                config_toml=bundle.config_toml, tables=tables, figures=figures, data_note=RUNS_NOTE)


def write_design_report(directory: Path) -> Path:
    """Build ``report.html`` in a design's directory from its files (a ReportError names a bad one); returns its path."""
    bundle = load_design_bundle(directory)
    return write_page(directory, lambda: design_page(bundle), source="design.json")
