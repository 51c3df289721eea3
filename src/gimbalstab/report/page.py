"""One self-contained HTML page of a study: the Jinja2 template and the pieces it is filled with.

The page holds plotly's JavaScript once, in its head; every figure is a ``<div>`` drawn by
that copy, so it opens without a network. The matplotlib PNGs are embedded (base64) as the
figures a printer gets. Each command's page module (``html`` for ``reproduce``,
``compare_html`` for ``compare``) builds the tables and figures and calls :func:`render_page`.
"""

from __future__ import annotations

import base64
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import jinja2
import plotly.graph_objects as go
import plotly.offline
from markupsafe import Markup

from gimbalstab.errors import ReportError

REPORT_NAME = "report.html"
RUNS_NOTE = Markup(
    "Long traces are drawn as a min/max envelope per pixel; every sample is in <code>runs/*/signals.csv</code>."
)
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


@dataclass(frozen=True)
class PageTable:
    """One table of a page; with ``verdicts`` its last column is coloured by :func:`verdict_class`."""

    id: str
    title: str
    header: Sequence[str]
    rows: Sequence[Sequence[str]]
    note: str = ""
    verdicts: bool = False


@dataclass(frozen=True)
class Page:
    """Everything a page shows.

    Attributes
    ----------
    title
        The page's heading.
    provenance
        ``provenance.json``: ``command``, ``created_utc``, ``seeds`` and ``versions``.
    config_toml
        The scenario of record.
    tables, figures
        In page order.
    tables_after
        Tables shown after the figures (long lists a reader scrolls to).
    png
        Matplotlib PNG bytes by file stem, in page order (the print fallback).
    missing_png
        Stems whose PNG was not found.
    data_note
        Where the full data are, after the page's opening line.
    config_name
        The file in the directory that ``config_toml`` was read from.
    """

    title: str
    provenance: dict[str, Any]
    config_toml: str
    tables: Sequence[PageTable]
    figures: Sequence[PageFigure]
    png: dict[str, bytes] = field(default_factory=dict)
    missing_png: Sequence[str] = ()
    data_note: str = RUNS_NOTE
    config_name: str = "config.toml"
    tables_after: Sequence[PageTable] = ()


def verdict_class(verdict: str) -> str:
    """``good`` for a claim that holds (or a "yes"), ``partial`` for a "mostly", else ``bad``."""
    if verdict in ("holds", "adequate", "yes"):
        return "good"
    return "partial" if verdict.startswith("mostly") else "bad"


def figure_div(fig: go.Figure, *, div_id: str) -> Markup:
    """The figure as a ``<div>`` plus the script that draws it, without plotly's JavaScript.

    The id is fixed (not plotly's random one) so the same files give the same page.
    """
    html = fig.to_html(full_html=False, include_plotlyjs=False, div_id=div_id, config={"displaylogo": False})
    return Markup(html)


def render_page(page: Page) -> str:
    """The page as one HTML string, plotly's JavaScript inlined once."""
    return _ENV.get_template("page.html.j2").render(
        title=page.title,
        plotly_js=Markup(plotly.offline.get_plotlyjs()),
        provenance=page.provenance,
        versions=dict(page.provenance["versions"]),
        tables=page.tables,
        tables_after=page.tables_after,
        figures=page.figures,
        png=[(stem, base64.b64encode(data).decode("ascii")) for stem, data in page.png.items()],
        missing_png=list(page.missing_png),
        config_toml=page.config_toml,
        config_name=page.config_name,
        data_note=page.data_note,
        verdict_class=verdict_class,
    )


def write_page(
    directory: Path,
    build: Callable[[], Page],
    *,
    source: str,
    malformed: tuple[type[Exception], ...] = (KeyError, TypeError, ValueError),
) -> Path:
    """Render ``build()`` into ``directory``'s ``report.html`` and return its path.

    ``source`` names the file the page is built from: an error of a kind in ``malformed`` while
    building (a file with the keys but the wrong contents) is a one-line ReportError naming it.
    """
    try:
        page = render_page(build())
    except malformed as exc:
        raise ReportError(f"{directory / source}: malformed ({exc.__class__.__name__}: {exc})") from None
    path = directory / REPORT_NAME
    path.write_text(page, encoding="utf-8")
    return path
