"""The HTML report: one self-contained page, rebuilt from its directory's files alone."""

from __future__ import annotations

import base64
import html
import json
import re
import tomllib

import numpy as np
import plotly.offline
import pytest

from gimbalstab.errors import ReportError
from gimbalstab.report import interactive
from gimbalstab.report.bundle import FIGURE_STEMS, load_reproduction_bundle
from gimbalstab.sim.results import SimResult
from tests._helpers import error_lines, load, run_cli

ARGV = ["reproduce", "--duration", "2", "--seed", "3"]


@pytest.fixture(scope="module")
def made(tmp_path_factory):
    """A 2 s reproduction written by the command line, with its page."""
    from gimbalstab.cli import main

    out = tmp_path_factory.mktemp("reproduction")
    main([*ARGV, "--out", str(out)])  # an error exits (SystemExit 2) and fails every test here
    return out


def _page(out) -> str:
    return (out / "report.html").read_text(encoding="utf-8")


def test_page_embeds_plotly_once_and_loads_nothing_from_outside(made):
    page = _page(made)
    assert len(re.findall(r"\* plotly\.js v\d", page)) == 1  # the library's banner
    assert page.count("Plotly.newPlot(") == 6
    assert len(re.findall(r'class="plotly-graph-div"', page)) == 6
    assert not re.search(r"<script[^>]+src=", page) and not re.search(r"<link[^>]+href=", page)
    library = plotly.offline.get_plotlyjs()
    assert page.count(library) == 1
    rest = page.replace(library, "")  # the library names a map CDN it uses only for geo plots
    assert "cdn." not in rest and "mathjax" not in rest.lower()


def test_page_holds_the_tables_provenance_and_print_fallback(made):
    page = _page(made)
    summary = json.loads((made / "summary.json").read_text())
    assert 'id="claims"' in page and "FRAGILE: see compare" in page
    assert f"rms ratio {summary['improvement_rms']:.1f}x" in page  # the numbers of this run, not a constant
    assert f"{summary['margins']['phase_margin_deg']:.1f} deg" in page
    command = f"gimbalstab reproduce --out {made} --duration 2.0 --seed 3 --html"  # as parsed, in option order
    assert json.loads((made / "provenance.json").read_text())["command"] == command
    assert f"<code>{html.escape(command)}</code>" in page
    assert "lqg: 3, no_control: 3, step: 3" in page
    for stem in FIGURE_STEMS:  # the print fallback: the very PNGs of the directory
        data = re.search(rf'<img alt="{stem}" src="data:image/png;base64,([^"]+)"', page).group(1)
        assert base64.b64decode(data) == (made / f"{stem}.png").read_bytes()
    config = html.unescape(re.search(r'<pre id="config">(.*?)</pre>', page, re.S).group(1))
    shown = tomllib.loads(config)
    assert shown["simulation"]["duration"] == 2.0 and shown["simulation"]["seed"] == 3
    assert shown == tomllib.loads((made / "config.toml").read_text())


def test_config_of_record_reloads_as_the_run_scenario(made):
    from gimbalstab.config import load_scenario

    with pytest.warns(Warning):  # the brassboard's near-Nyquist mode
        s = load_scenario(made / "config.toml")
    assert s == load({"simulation": {"duration": 2.0, "seed": 3}})


def test_report_command_rebuilds_the_same_page_from_files(made, capsys):
    before = _page(made)
    (made / "report.html").unlink()
    code, out, _ = run_cli(["report", str(made)], capsys)
    assert code == 0 and "report.html" in out
    assert _page(made) == before


def test_no_html_writes_no_page(tmp_path, capsys):
    code, _, _ = run_cli(["reproduce", "--duration", "1", "--no-html", "--out", str(tmp_path)], capsys)
    assert code == 0
    assert (tmp_path / "summary.json").exists()
    assert not (tmp_path / "report.html").exists() and not (tmp_path / "runs").exists()


def _copy(made, tmp_path):
    import shutil

    target = tmp_path / "copy"
    shutil.copytree(made, target)
    return target


@pytest.mark.parametrize(
    ("file", "damage", "match"),
    [
        ("summary.json", None, r"summary\.json: file not found"),
        ("summary.json", '{"lqg": {', r"summary\.json: not valid JSON"),
        ("summary.json", '{"lqg": NaN}', r"summary\.json: not valid JSON \(non-standard JSON constant NaN\)"),
        ("summary.json", "[1, 2]", r"summary\.json: expected a JSON object"),
        ("summary.json", '{"lqg": {}}', r"summary\.json: missing key 'no_control'"),
        ("provenance.json", None, r"provenance\.json: file not found"),
        ("provenance.json", '{"command": "x"', r"provenance\.json: not valid JSON"),
        ("runs/step/run.json", "{", r"runs/step/run\.json: not valid JSON"),
        ("loop_response.csv", "frequency_hz\nabc\n", r"loop_response\.csv: cannot read"),
    ],
)
def test_report_on_a_damaged_directory_is_one_line_naming_the_file(made, tmp_path, capsys, file, damage, match):
    target = _copy(made, tmp_path)
    if damage is None:
        (target / file).unlink()
    else:
        (target / file).write_text(damage, encoding="utf-8")
    with pytest.raises(ReportError, match=match):
        load_reproduction_bundle(target)
    code, _, err = run_cli(["report", str(target)], capsys)
    lines = error_lines(err)
    assert code == 2 and len(lines) == 1 and lines[0].startswith("gimbalstab: error: ")
    assert re.search(match, lines[0])


def test_summary_with_the_keys_but_wrong_contents_names_summary_json(made, tmp_path, capsys):
    target = _copy(made, tmp_path)
    d = json.loads((target / "summary.json").read_text())
    d["settings"] = {"period": "fast"}
    (target / "summary.json").write_text(json.dumps(d))
    code, _, err = run_cli(["report", str(target)], capsys)
    lines = error_lines(err)
    assert code == 2 and len(lines) == 1 and "summary.json: malformed" in lines[0]


def test_report_on_a_missing_directory_is_one_line(tmp_path, capsys):
    code, _, err = run_cli(["report", str(tmp_path / "absent")], capsys)
    lines = error_lines(err)
    assert code == 2 and len(lines) == 1 and "absent: not a directory" in lines[0]


def test_a_one_sample_spike_reaches_the_page_figure():
    n = 80_000  # 200 s at 400 Hz: the envelope thins it 25-fold
    t = np.arange(n) * 2.5e-3
    z = np.zeros(n)
    los = 1e-4 * np.sin(2 * np.pi * t)
    los[61_234] = 10e-3
    run = SimResult(time=t, los_rate=los, base_rate=z, control=z, friction=z, friction_estimate=z, command=z,
                    measurement=z, gyro_output=z)
    fig = interactive.time_traces(run, bound=5e-3, saturation=10.0)
    shown = np.asarray(fig.data[0].y)
    assert len(shown) <= 2 * interactive.DISPLAY_BINS < n
    assert shown.max() == pytest.approx(10.0, rel=1e-12)  # mrad/s


def test_page_text_is_escaped():
    from gimbalstab.report.page import Page, PageTable, render_page

    hostile = '<script>alert("x")</script>'
    page = render_page(Page(
        title="t", config_toml=f"note = '{hostile}'\n", figures=[],
        provenance={"command": f"gimbalstab reproduce --out '{hostile}'", "created_utc": "now", "seeds": {"lqg": 1},
                    "versions": {"gimbalstab": "0"}},
        tables=[PageTable(id="x", title="x", header=("a", "verdict"), rows=[[hostile, "holds"]], verdicts=True)],
    ))
    body = page.split("</head>", 1)[1]
    assert "<script>" not in body
    assert body.count("&lt;script&gt;alert(&#34;x&#34;)&lt;/script&gt;") == 4  # command twice, the cell, the config
    assert '<td class="verdict-good">holds</td>' in body
