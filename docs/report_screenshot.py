"""Regenerate docs/report.png and docs/report_bode.png: the reproduction's page in headless Chromium.

Run from the repository root after ``make run`` (``gimbalstab reproduce --out results``)::

    .venv/bin/python docs/report_screenshot.py results/report.html docs/report.png

The first image is the top of the page; the second (``<name>_bode.png``) is the Bode plot with
the pointer on the first gain crossover, its phase margin showing.

It needs Debian's ``chromium`` (``apt-get install -y chromium``) and Playwright (the test extra).
Every request that is not a file is aborted, as in the browser tests.
"""

from __future__ import annotations

import shutil
import sys
from pathlib import Path

from playwright.sync_api import sync_playwright

#: The part of the page shown: the tables and the first figures (the whole page is ~6,500 px).
HEIGHT_PX = 3000


def main(page_path: Path, image_path: Path) -> None:
    """Open ``page_path`` offline; save the top of it to ``image_path`` and the hovered Bode plot beside it."""
    executable = shutil.which("chromium") or shutil.which("chromium-browser")
    if executable is None:
        raise SystemExit("chromium not found: apt-get update && apt-get install -y chromium")
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=executable, headless=True, args=["--no-sandbox"])
        page = browser.new_page(viewport={"width": 1280, "height": HEIGHT_PX})
        page.route("**/*", lambda r: r.continue_() if r.request.url.startswith("file://") else r.abort())
        page.goto(page_path.resolve().as_uri())
        page.wait_for_function("document.querySelectorAll('.js-plotly-plot').length === 6")
        page.screenshot(path=str(image_path))
        page.set_viewport_size({"width": 1280, "height": 900})
        bode = page.locator("#fig-bode")
        bode.scroll_into_view_if_needed()
        x, y = page.evaluate(
            """() => {
                const gd = document.getElementById('fig-bode');
                const trace = Array.from(gd.querySelectorAll('.scatterlayer .trace'))
                    .find(g => g.__data__[0].trace.name === 'LQG gain crossover (phase margin)');
                const r = trace.querySelector('path.point').getBoundingClientRect();
                return [r.left + r.width / 2, r.top + r.height / 2];
            }"""
        )
        page.mouse.move(x, y)
        page.wait_for_selector("#fig-bode .hoverlayer .hovertext")
        bode.screenshot(path=str(image_path.with_name(f"{image_path.stem}_bode.png")))
        browser.close()


if __name__ == "__main__":
    main(Path(sys.argv[1]), Path(sys.argv[2]))
