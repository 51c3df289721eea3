"""The reproduction's HTML page, built from its directory's files (:mod:`gimbalstab.report.bundle`)."""

from __future__ import annotations

from pathlib import Path

from gimbalstab.analysis.metrics import statistics_window
from gimbalstab.analysis.psd import welch_psd
from gimbalstab.report import interactive
from gimbalstab.report.bundle import ReproductionBundle, load_reproduction_bundle
from gimbalstab.report.page import Page, PageFigure, PageTable, figure_div, write_page
from gimbalstab.report.tables import CLAIMS_HEADER, claims_rows, margins_rows

TITLE = "gimbalstab: reproduction of Li, Hullender & DiRenzo (1998), Sec. V"


def reproduction_figures(bundle: ReproductionBundle) -> list[PageFigure]:
    """The six interactive figures of the reproduction, in page order."""
    s, runs = bundle.summary, bundle.runs
    settings, paper, step = s["settings"], s["paper"], s["step"]
    lqg, none = runs["lqg"], runs["no_control"]
    discard = float(settings["discard"])
    psds = {
        name: welch_psd(run.los_rate[statistics_window(run, discard)], period=float(settings["period"]), unit="mrad/s",
                        scale=1e3)
        for name, run in (("LQG", lqg), ("no control", none))
    }
    settling = step["settling_time"]
    figs = [
        ("time_traces", interactive.time_traces(lqg, bound=paper["los_rate_bound"], saturation=settings["saturation"]),
         "LOS rate, control and friction share one time axis: zoom one, the others follow."),
        ("with_without_control", interactive.with_without_control(lqg, none, discard=settings["discard"]),
         "The same base motion and gyro noise drive both runs (one seed)."),
        ("psd", interactive.psd_figure(psds), f"After the first {settings['discard']:g} s; 1024-sample Welch segments."),
        ("bode", interactive.bode_figure({"LQG": (bundle.loop, s["margins"])}),
         "Circles: gain crossovers with their phase margins; diamonds: phase crossovers with their gain margins."),
        ("friction_law", interactive.friction_law(lqg, coulomb_torque=settings["coulomb_torque"], smoothing_rate=settings["eps"]),
         "Samples of the LQG run whose relative rate is within 6 eps of zero."),
        ("step", interactive.step_response(step=runs["step"], target=step["rate"],
                                           settling_time=float("inf") if settling is None else settling),
         "No base motion or gyro noise, with friction; plant substep resolution."),
    ]
    return [PageFigure(html=figure_div(fig, div_id=f"fig-{name}"), caption=caption) for name, fig, caption in figs]


def reproduction_page(bundle: ReproductionBundle) -> Page:
    """The reproduction's tables and figures."""
    tables = [
        PageTable(id="claims", title="The paper against gimbalstab", header=CLAIMS_HEADER,
                  rows=claims_rows(bundle.summary), verdicts=True),
        PageTable(id="margins", title="Loop margins", header=("quantity", "value"),
                  rows=margins_rows(bundle.summary["margins"]),
                  note="The loop broken at the plant input, at the config's computation delay; see the Bode plot below."),
    ]
    return Page(title=TITLE, provenance=bundle.provenance, config_toml=bundle.config_toml, tables=tables,
                figures=reproduction_figures(bundle), png=bundle.png, missing_png=bundle.missing_png)


def write_reproduction_report(directory: Path) -> Path:
    """Build ``report.html`` in a reproduction's directory from the files there; returns its path.

    Raises
    ------
    ReportError
        Naming the first missing or malformed file.
    """
    bundle = load_reproduction_bundle(directory)
    return write_page(directory, lambda: reproduction_page(bundle), source="summary.json")
