"""The reproduction's HTML page: one self-contained file, built from its directory's files.

The page holds plotly's JavaScript once, in its head; every figure is a ``<div>`` drawn by
that copy, so the page opens without a network. The matplotlib PNGs are embedded (base64)
as the figures a printer gets.
"""

from __future__ import annotations

import base64
from dataclasses import dataclass
from pathlib import Path

import jinja2
import plotly.graph_objects as go
import plotly.offline
from markupsafe import Markup

from gimbalstab.analysis.psd import welch_psd
from gimbalstab.errors import ReportError
from gimbalstab.report import interactive
from gimbalstab.report.bundle import FIGURE_STEMS, ReproductionBundle, load_reproduction_bundle
from gimbalstab.report.tables import CLAIMS_HEADER, claims_rows, margins_rows

REPORT_NAME = "report.html"
_ENV = jinja2.Environment(
    loader=jinja2.PackageLoader("gimbalstab.report", "templates"),
    autoescape=jinja2.select_autoescape(default=True, default_for_string=True),
    undefined=jinja2.StrictUndefined,
    keep_trailing_newline=True,
)


@dataclass(frozen=True)
class PageFigure:
    """One interactive figure of a page: its ``<div>`` and a caption."""

    html: Markup
    caption: str


def figure_div(fig: go.Figure, *, div_id: str) -> Markup:
    """The figure as a ``<div>`` plus the script that draws it, without plotly's JavaScript.

    The id is fixed (not plotly's random one) so the same files give the same page.
    """
    html = fig.to_html(full_html=False, include_plotlyjs=False, div_id=div_id, config={"displaylogo": False})
    return Markup(html)


def reproduction_figures(bundle: ReproductionBundle) -> list[PageFigure]:
    """The six interactive figures of the reproduction, in page order."""
    s, runs = bundle.summary, bundle.runs
    settings, paper, step = s["settings"], s["paper"], s["step"]
    lqg, none = runs["lqg"], runs["no_control"]
    period = float(settings["period"])
    keep = lqg.time >= float(settings["discard"])
    psds = {
        name: welch_psd(run.los_rate[keep], period=period, unit="mrad/s", scale=1e3)
        for name, run in (("LQG", lqg), ("no control", none))
    }
    settling = step["settling_time"]
    figs = [
        ("time_traces", interactive.time_traces(lqg, bound=paper["los_rate_bound"], saturation=settings["saturation"]),
         "LOS rate, control and friction share one time axis: zoom one, the others follow."),
        ("with_without_control", interactive.with_without_control(lqg, none, discard=settings["discard"]),
         "The same base motion and gyro noise drive both runs (one seed)."),
        ("psd", interactive.psd_figure(psds), f"After the first {settings['discard']:g} s; 1024-sample Welch segments."),
        ("bode", interactive.bode_figure(bundle.loop, s["margins"]),
         "Circles: gain crossovers with their phase margins; diamonds: phase crossovers with their gain margins."),
        ("friction_law", interactive.friction_law(lqg, coulomb_torque=settings["coulomb_torque"], smoothing_rate=settings["eps"]),
         "Samples of the LQG run whose relative rate is within 6 eps of zero."),
        ("step", interactive.step_response(step=runs["step"], target=step["rate"],
                                           settling_time=float("inf") if settling is None else settling),
         "No base motion or gyro noise, with friction; plant substep resolution."),
    ]
    return [PageFigure(html=figure_div(fig, div_id=f"fig-{name}"), caption=caption) for name, fig, caption in figs]


def render_reproduction_page(bundle: ReproductionBundle) -> str:
    """The reproduction's page as one HTML string."""
    versions = dict(bundle.provenance["versions"])
    versions.setdefault("gimbalstab", bundle.summary["settings"].get("version", "unknown"))
    png = [(stem, base64.b64encode(bundle.png[stem]).decode("ascii")) for stem in FIGURE_STEMS if stem in bundle.png]
    return _ENV.get_template("reproduction.html.j2").render(
        title="gimbalstab: reproduction of Li, Hullender & DiRenzo (1998), Sec. V",
        plotly_js=Markup(plotly.offline.get_plotlyjs()),
        provenance=bundle.provenance,
        versions=versions,
        claims_header=CLAIMS_HEADER,
        claims_rows=claims_rows(bundle.summary),
        margin_rows=margins_rows(bundle.summary["margins"]),
        figures=reproduction_figures(bundle),
        png=png,
        missing_png=[stem for stem in FIGURE_STEMS if stem not in bundle.png],
        config_toml=bundle.config_toml,
    )


def write_reproduction_report(directory: Path) -> Path:
    """Build ``report.html`` in a reproduction's directory from the files there; returns its path.

    Raises
    ------
    ReportError
        Naming the first missing or malformed file.
    """
    bundle = load_reproduction_bundle(directory)
    try:
        page = render_reproduction_page(bundle)
    except (KeyError, TypeError, ValueError) as exc:  # a summary.json with the keys but wrong contents
        raise ReportError(f"{directory / 'summary.json'}: malformed ({exc.__class__.__name__}: {exc})") from None
    path = directory / REPORT_NAME
    path.write_text(page, encoding="utf-8")
    return path
