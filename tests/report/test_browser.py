"""The 20 s reproduction's and comparison's pages, opened in headless Chromium with the network blocked.

The browser is the system's (Debian's ``chromium``), driven by Playwright; these tests fail,
never skip, when it is missing.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import time
from pathlib import Path

import pytest
from playwright.sync_api import TimeoutError as PlaywrightTimeout

INSTALL = "apt-get update && apt-get install -y chromium"
MAX_PAGE_BYTES = 10 * 2**20


def chromium_executable() -> str:
    """The system Chromium, or a failed test that says how to install it."""
    for name in (os.environ.get("GIMBALSTAB_CHROMIUM", ""), "chromium", "chromium-browser"):
        path = shutil.which(name) if name else None
        if path:
            return path
    pytest.fail(f"the browser tests need the system Chromium; install it with: {INSTALL}", pytrace=False)


#: The pages checked: the command that writes each (at its defaults: 20 s, seed 1), and its figures.
PAGES = {
    "reproduce": ("fig-time_traces", "fig-with_without_control", "fig-psd", "fig-bode", "fig-friction_law", "fig-step"),
    "compare": ("fig-traces", "fig-psd", "fig-bode", "fig-nyquist"),
}


@pytest.fixture(scope="module", params=sorted(PAGES))
def written(request, tmp_path_factory) -> tuple[str, Path]:
    """The command and the directory it wrote, with its page."""
    from gimbalstab.cli import main

    out = tmp_path_factory.mktemp(request.param)
    main([request.param, "--out", str(out)])
    return request.param, out


def lqg_margins(command: str, out: Path) -> dict:
    """The LQG loop's margins as the command wrote them."""
    if command == "reproduce":
        return json.loads((out / "summary.json").read_text())["margins"]
    return json.loads((out / "compare.json").read_text())["lqg"]["margins"]


@pytest.fixture(scope="module")
def browser():
    from playwright.sync_api import sync_playwright

    executable = chromium_executable()
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=executable, headless=True, args=["--no-sandbox"])
        yield b
        b.close()


@pytest.fixture(scope="module")
def opened(browser, written):
    """The page, loaded from file:// with every other request aborted; (page, log, seconds to render)."""
    command, out = written
    page = browser.new_page(viewport={"width": 1280, "height": 900})
    log: dict[str, list[str]] = {"errors": [], "blocked": []}
    page.on("console", lambda m: log["errors"].append(m.text) if m.type == "error" else None)
    page.on("pageerror", lambda e: log["errors"].append(str(e)))

    def route(r):
        if r.request.url.startswith("file://"):
            r.continue_()
        else:
            log["blocked"].append(r.request.url)
            r.abort()

    page.route("**/*", route)
    start = time.perf_counter()
    page.goto((out / "report.html").as_uri())
    page.wait_for_function(f"document.querySelectorAll('.js-plotly-plot').length === {len(PAGES[command])}",
                           timeout=60_000)
    seconds = time.perf_counter() - start
    yield page, log, seconds
    page.close()


def test_page_has_no_console_error_and_asks_for_nothing_outside(opened, written):
    page, log, seconds = opened
    assert log["errors"] == []
    assert log["blocked"] == []
    print(f"first render of the 20 s {written[0]} page: {seconds:.2f} s")


def test_every_figure_has_drawn_its_traces(opened, written):
    page, _, _ = opened
    figures = page.evaluate(
        """() => Array.from(document.querySelectorAll('.plotly-graph-div')).map(gd => ({
            id: gd.id,
            traces: gd.data.length,
            drawn: Array.from(gd.querySelectorAll('.scatterlayer .trace path.js-line, .scatterlayer .trace path.point'))
                .filter(p => (p.getAttribute('d') || '').length > 10).length,
            width: gd.getBoundingClientRect().width,
        }))"""
    )
    assert tuple(f["id"] for f in figures) == PAGES[written[0]]
    for f in figures:
        assert f["traces"] >= 1 and f["drawn"] >= 1, f
        assert f["width"] > 600, f


def test_hover_on_the_bode_plot_shows_the_crossover_and_its_margin(opened, written):
    page, _, _ = opened
    margins = lqg_margins(*written)
    f_c, pm = margins["crossovers_hz"][0], margins["phase_margins_deg"][0]
    page.locator("#fig-bode").scroll_into_view_if_needed()
    # The centre of the first gain-crossover marker as drawn, from the SVG itself.
    x, y = page.evaluate(
        """() => {
            const gd = document.getElementById('fig-bode');
            const trace = Array.from(gd.querySelectorAll('.scatterlayer .trace'))
                .find(g => g.__data__[0].trace.name === 'LQG gain crossover (phase margin)');
            const point = trace.querySelector('path.point');
            const r = point.getBoundingClientRect();
            return [r.left + r.width / 2, r.top + r.height / 2];
        }"""
    )
    page.mouse.move(x - 40, y - 40)
    page.mouse.move(x, y)
    try:
        page.wait_for_function(
            """() => Array.from(document.querySelectorAll('#fig-bode .hoverlayer .hovertext'))
                .some(t => t.textContent.includes('gain crossover'))""",
            timeout=5_000,
        )
    except PlaywrightTimeout:
        pass  # the assertion below shows what the label said instead
    labels = [t.text_content() or "" for t in page.locator("#fig-bode .hoverlayer .hovertext").all()]
    marker = [t for t in labels if "gain crossover" in t]
    assert marker, labels
    assert f"LQG gain crossover {f_c:.2f} Hz" in marker[0]
    assert f"phase margin {pm:+.1f} deg" in marker[0]
    curve = [re.fullmatch(r"\|L\| LQG([\d.]+) Hz(-?[\d.]+) dB", t) for t in labels]
    curve = [m for m in curve if m]  # and the curve's own value there, near 0 dB
    assert curve and abs(float(curve[0].group(2))) < 1.0, labels


def test_page_is_under_10_mb_and_screenshot_is_saved(opened, written, tmp_path):
    page, _, _ = opened
    size = (written[1] / "report.html").stat().st_size
    print(f"report.html of the 20 s {written[0]}: {size / 2**20:.2f} MiB")
    assert size < MAX_PAGE_BYTES
    shot = tmp_path / "report.png"
    page.screenshot(path=str(shot), full_page=True)
    assert shot.stat().st_size > 50_000  # a drawn page, not a blank one
