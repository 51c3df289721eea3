"""Every command's page (reproduce, compare, tradeoff, study, sweep, a design), opened in headless Chromium, network blocked.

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

import numpy as np
import pyarrow.parquet as pq
import pytest
from playwright.sync_api import TimeoutError as PlaywrightTimeout

from tests.report._sweep_dir import make_sweep_dir
from tests.report._tradeoff_dir import make_tradeoff_dir

INSTALL = "apt-get update && apt-get install -y chromium"
MAX_PAGE_BYTES = 10 * 2**20


def chromium_executable() -> str:
    """The system Chromium, or a failed test that says how to install it."""
    for name in (os.environ.get("GIMBALSTAB_CHROMIUM", ""), "chromium", "chromium-browser"):
        path = shutil.which(name) if name else None
        if path:
            return path
    pytest.fail(f"the browser tests need the system Chromium; install it with: {INSTALL}", pytrace=False)


#: The pages checked, and their figures: ``reproduce``, ``compare`` and ``study friction`` at their
#: defaults (20 s, seed 1), a trade-off at reduced grids (the command's defaults take a minute), and
#: a sweep of 1,000 short runs (0.6 s: the page's size and drawing depend on the runs, not their length).
SWEEP_RUNS = 1000
PAGES = {
    "sweep": ("fig-distributions", "fig-parameters"),
    "reproduce": ("fig-time_traces", "fig-with_without_control", "fig-psd", "fig-bode", "fig-friction_law", "fig-step"),
    "compare": ("fig-traces", "fig-psd", "fig-bode", "fig-nyquist"),
    "tradeoff": ("fig-tradeoff",),
    "design": ("fig-bode", "fig-nyquist", "fig-sensitivity", "fig-poles"),
    "study": ("fig-summary", "fig-law_coulomb", "fig-law_coulomb_viscous", "fig-law_stribeck", "fig-law_dahl",
              "fig-law_lugre", "fig-law_karnopp"),
}


@pytest.fixture(scope="module", params=sorted(PAGES))
def written(request, tmp_path_factory) -> tuple[str, Path]:
    """The command and the directory it wrote, with its page."""
    from gimbalstab.cli import main

    out = tmp_path_factory.mktemp(request.param)
    if request.param == "tradeoff":
        make_tradeoff_dir(out)
    elif request.param == "sweep":
        out = make_sweep_dir(out, samples=SWEEP_RUNS)
    elif request.param == "study":
        main(["study", "friction", "--out", str(out)])
    elif request.param == "design":
        main(["design", "--out", str(out / "lqg.toml")])
        main(["report", "--design", str(out / "lqg.toml"), "--out", str(out)])
    else:
        main([request.param, "--out", str(out)])
    return request.param, out


def expected_hover(command: str, out: Path) -> tuple[str, str, list[str]]:
    """Which figure and trace to hover (its first point; a sweep's worst stable run), and what its label must say."""
    if command == "sweep":
        run, rms, value = worst_stable_run(out)
        return "fig-parameters", "LQG", [f"LQG, run {run}", f"los_rate_rms {float(np.float32(rms * 1e3)):.4g} mrad/s",
                                          f"friction.coulomb_torque {float(np.float32(value)):.5g}"]
    if command == "tradeoff":
        points = json.loads((out / "tradeoff.json").read_text())["points"]
        first = min((p for p in points if p["family"] == "lqg" and p["found"] and p["delay"] == min(q["delay"] for q in points)),
                    key=lambda p: p["gain_margin_db"])
        rms = f"rms {first['test_mean'] * 1e3:.3f} ± {first['test_std'] * 1e3:.3f} mrad/s"
        return "fig-tradeoff", "LQG", [f"LQG, GM >= {first['gain_margin_db']:g} dB", rms, "control_weight"]
    if command == "study":
        first = json.loads((out / "study.json").read_text())["laws"][0]
        return "fig-summary", "LQG", [f"{first['lqg']['los_rate_rms'] * 1e3:.3f} mrad/s", first["law"]]
    if command == "reproduce":
        margins = json.loads((out / "summary.json").read_text())["margins"]
    elif command == "design":
        margins = json.loads((out / "design.json").read_text())["margins"]
    else:
        margins = json.loads((out / "compare.json").read_text())["lqg"]["margins"]
    f_c, pm = margins["crossovers_hz"][0], margins["phase_margins_deg"][0]
    return "fig-bode", "LQG gain crossover (phase margin)", [f"LQG gain crossover {f_c:.2f} Hz", f"phase margin {pm:+.1f} deg"]


def worst_stable_run(out: Path) -> tuple[int, float, float]:
    """The sweep's stable run with the largest LOS-rate rms: its run, rms (rad/s) and first parameter."""
    t = pq.read_table(out / "results.parquet").to_pydict()
    stable = [i for i, ok in enumerate(t["stable"]) if ok]
    i = max(stable, key=lambda k: t["los_rate_rms"][k])
    return t["run"][i], t["los_rate_rms"][i], t["friction.coulomb_torque"][i]


#: Where a marker is drawn: an SVG point from its path; a WebGL point (the sweep's) from the axes.
POINTER = {
    "svg": """([div, name]) => {
        const gd = document.getElementById(div);
        const trace = Array.from(gd.querySelectorAll('.scatterlayer .trace'))
            .find(g => g.__data__[0].trace.name === name);
        const r = trace.querySelector('path.point').getBoundingClientRect();
        return [r.left + r.width / 2, r.top + r.height / 2];
    }""",
    "gl": """([div, name, run]) => {
        const gd = document.getElementById(div);
        const t = gd._fullData.find(t => t.name === name && t.xaxis === 'x');
        const i = Array.from(t.customdata).indexOf(run);
        const xa = gd._fullLayout.xaxis, ya = gd._fullLayout.yaxis, r = gd.getBoundingClientRect();
        return [r.left + xa._offset + xa.c2p(t.x[i]), r.top + ya._offset + ya.c2p(t.y[i])];
    }""",
}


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
    print(f"first render of the {written[0]} page: {seconds:.2f} s")


def test_every_figure_has_drawn_its_traces(opened, written):
    page, _, _ = opened
    figures = page.evaluate(
        """() => Array.from(document.querySelectorAll('.plotly-graph-div')).map(gd => ({
            id: gd.id,
            traces: gd.data.length,
            drawn: Array.from(gd.querySelectorAll('.scatterlayer .trace path.js-line, .scatterlayer .trace path.point'))
                .filter(p => (p.getAttribute('d') || '').length > 10).length,
            painted: Array.from(gd.querySelectorAll('canvas.gl-canvas-context')).map(c => {  // WebGL traces
                const copy = document.createElement('canvas');
                copy.width = c.width;
                copy.height = c.height;
                copy.getContext('2d').drawImage(c, 0, 0);
                return copy.getContext('2d').getImageData(0, 0, c.width, c.height).data.filter((v, i) => i % 4 === 3 && v > 0).length;
            }).reduce((a, b) => a + b, 0),
            gl: gd._fullData.filter(t => t.type === 'scattergl').length,
            width: gd.getBoundingClientRect().width,
        }))"""
    )
    assert tuple(f["id"] for f in figures) == PAGES[written[0]]
    for f in figures:
        if f["gl"]:  # every trace WebGL, painted on its canvas: thousands of pixels for a thousand runs
            assert f["gl"] == f["traces"] and f["painted"] > 1000, f
        else:
            assert f["traces"] >= 1 and f["drawn"] >= 1, f
        assert f["width"] > 600, f


def test_hover_shows_the_value_under_the_pointer(opened, written):
    """On a Bode plot, the first LQG gain crossover's frequency and phase margin; elsewhere a point's rms."""
    page, _, _ = opened
    div, trace, wanted = expected_hover(*written)
    page.locator(f"#{div}").scroll_into_view_if_needed()
    # The centre of the trace's first marker as drawn, from the SVG itself (a sweep's worst run, from its axes).
    if written[0] == "sweep":
        x, y = page.evaluate(POINTER["gl"], [div, trace, worst_stable_run(written[1])[0]])
    else:
        x, y = page.evaluate(POINTER["svg"], [div, trace])
    page.mouse.move(x - 40, y - 40)
    page.mouse.move(x, y)
    try:
        page.wait_for_function(
            """([div, text]) => Array.from(document.querySelectorAll(`#${div} .hoverlayer .hovertext, #${div} .hoverlayer .legend`))
                .some(t => t.textContent.includes(text))""",
            arg=[div, wanted[0]],
            timeout=5_000,
        )
    except PlaywrightTimeout:
        pass  # the assertion below shows what the label said instead
    shown = page.locator(f"#{div} .hoverlayer .hovertext, #{div} .hoverlayer .legend")  # one label per trace, or unified
    labels = [t.text_content() or "" for t in shown.all()]
    label = [t for t in labels if wanted[0] in t]
    assert label, labels
    for text in wanted[1:]:
        assert text in label[0], label[0]
    if written[0] == "sweep":  # that run, not one whose number starts with its digits
        assert re.match(r"LQG, run (\d+)", label[0]).group(0) == wanted[0], label[0]
    if div == "fig-bode":  # and the curve's own value beside it, near 0 dB
        curve = [m for m in (re.fullmatch(r"\|L\| LQG([\d.]+) Hz(-?[\d.]+) dB", t) for t in labels) if m]
        assert curve and abs(float(curve[0].group(2))) < 1.0, labels


def test_page_is_under_10_mb_and_screenshot_is_saved(opened, written, tmp_path):
    page, _, _ = opened
    size = (written[1] / "report.html").stat().st_size
    print(f"report.html of {written[0]}: {size / 2**20:.2f} MiB")
    assert size < MAX_PAGE_BYTES
    shot = tmp_path / "report.png"
    page.screenshot(path=str(shot), full_page=True)
    assert shot.stat().st_size > 50_000  # a drawn page, not a blank one
