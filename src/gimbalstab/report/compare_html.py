"""The comparison's HTML page (``compare --html``), built from its directory's files.

Next to the figures, ``compare.json`` and ``compare_table.txt`` of
:func:`gimbalstab.report.compare.write_comparison`, a directory holds ``runs/lqg`` and
``runs/pi_notch`` (every sample), ``loop_response_lqg.csv`` and ``loop_response_pi_notch.csv``,
``provenance.json`` and ``config.toml``; the page reads only these.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from gimbalstab.analysis.metrics import statistics_window
from gimbalstab.analysis.psd import welch_psd
from gimbalstab.errors import ReportError
from gimbalstab.report import interactive
from gimbalstab.report.compare import (
    BAND_HEADER,
    COMPARISON_HEADER,
    KEYS,
    NAMES,
    Comparison,
    band_rows,
    comparison_rows,
)
from gimbalstab.report.files import (
    LoopResponse,
    loop_response,
    read_json,
    read_loop_response,
    read_png,
    read_provenance,
    read_run,
    write_loop_response,
    write_provenance,
)
from gimbalstab.report.page import Page, PageFigure, PageTable, figure_div, write_page
from gimbalstab.report.tables import margins_rows
from gimbalstab.sim import SimResult

TITLE = "gimbalstab: the paper's LQG against the PI + notch (Figs. 9 and 10)"
FIGURE_STEMS = ("psd_both", "fig9_psd_lqg", "fig10_psd_pi_notch", "cumulative_rms", "time_histories", "bode", "nyquist")
SUMMARY_KEYS = ("lqg", "pi_notch", "ratios_pi_over_lqg", "bands", "paper_hardware", "pi_design", "settings")


@dataclass(frozen=True)
class ComparisonBundle:
    """Everything the comparison's page shows, as read from its directory (keyed by :data:`NAMES`)."""

    directory: Path
    summary: dict[str, Any]
    provenance: dict[str, Any]
    config_toml: str
    runs: dict[str, SimResult]
    loops: dict[str, LoopResponse]
    png: dict[str, bytes]
    missing_png: list[str]


def write_comparison_data(cmp: Comparison, out: Path, *, command: str, config_toml: str) -> list[Path]:
    """Write both runs, both loop responses, ``provenance.json`` and ``config.toml`` into ``out``."""
    written: list[Path] = []
    for name in NAMES:
        run_dir = out / "runs" / KEYS[name]
        cmp.runs[name].save(run_dir)
        written += sorted(run_dir.iterdir())
        loop, _ = cmp.loops[name]
        written.append(write_loop_response(loop_response(loop), out / f"loop_response_{KEYS[name]}.csv"))
    seeds = {KEYS[n]: cmp.scenario.simulation.seed for n in NAMES}
    return written + write_provenance(out, command=command, seeds=seeds, config_toml=config_toml)


def load_comparison_bundle(directory: Path) -> ComparisonBundle:
    """Read what :func:`write_comparison_data` and ``write_comparison`` wrote.

    Raises
    ------
    ReportError
        Naming the first missing or malformed file.
    """
    if not directory.is_dir():
        raise ReportError(f"{directory}: not a directory")
    summary = read_json(directory / "compare.json", required=SUMMARY_KEYS)
    provenance, config_toml = read_provenance(directory)
    png, missing = read_png(directory, FIGURE_STEMS)
    return ComparisonBundle(
        directory=directory,
        summary=summary,
        provenance=provenance,
        config_toml=config_toml,
        runs={n: read_run(directory / "runs" / KEYS[n]) for n in NAMES},
        loops={n: read_loop_response(directory / f"loop_response_{KEYS[n]}.csv") for n in NAMES},
        png=png,
        missing_png=missing,
    )


def comparison_figures(bundle: ComparisonBundle) -> list[PageFigure]:
    """The interactive figures of the comparison, in page order."""
    s = bundle.summary
    period, discard = float(s["settings"]["period"]), float(s["settings"]["discard"])
    psds = {}
    for n in NAMES:
        run = bundle.runs[n]
        keep = statistics_window(run, discard)
        psds[n] = welch_psd(run.gyro_output[keep] - run.command[keep], period=period, unit="mV", scale=1e3)
    margins = {n: s[KEYS[n]]["margins"] for n in NAMES}
    figs = [
        ("traces", interactive.loops_traces(bundle.runs), "The same base motion, friction and gyro noise drive both."),
        ("psd", interactive.psd_figure(psds, title="Figs. 9 and 10 — gyro-output error PSDs and their cumulative rms"),
         f"Gyro output minus command after the first {discard:g} s, mV; 1024-sample Welch segments."),
        ("bode", interactive.bode_figure({n: (bundle.loops[n], margins[n]) for n in NAMES}),
         "Circles: gain crossovers with their phase margins; diamonds: phase crossovers with their gain margins."),
        ("nyquist", interactive.nyquist_figure(bundle.loops), "Hover a curve for its frequency; zoom out for the rest."),
    ]
    return [PageFigure(html=figure_div(fig, div_id=f"fig-{name}"), caption=caption) for name, fig, caption in figs]


def comparison_page(bundle: ComparisonBundle) -> Page:
    """The comparison's tables and figures."""
    s = bundle.summary
    tables = [
        PageTable(id="comparison", title="LQG against PI + notch, and the paper's brassboard", header=COMPARISON_HEADER,
                  rows=comparison_rows(s)),
        PageTable(id="bands", title="Gyro-output error by band", header=BAND_HEADER, rows=band_rows(s)),
        *(PageTable(id=f"margins-{KEYS[n]}", title=f"Loop margins: {n}", header=("quantity", "value"),
                    rows=margins_rows(s[KEYS[n]]["margins"])) for n in NAMES),
    ]
    return Page(title=TITLE, provenance=bundle.provenance, config_toml=bundle.config_toml, tables=tables,
                figures=comparison_figures(bundle), png=bundle.png, missing_png=bundle.missing_png)


def write_comparison_report(directory: Path) -> Path:
    """Build ``report.html`` in a comparison's directory from the files there; returns its path.

    Raises
    ------
    ReportError
        Naming the first missing or malformed file.
    """
    bundle = load_comparison_bundle(directory)
    return write_page(directory, lambda: comparison_page(bundle), source="compare.json")
