"""The trade-off's HTML page: its points, tables and provenance, rebuilt from tradeoff.json alone."""

from __future__ import annotations

import json
import re
import shutil

import plotly.offline
import pytest

from gimbalstab.errors import ReportError
from gimbalstab.report.tradeoff_html import load_tradeoff_bundle
from tests._helpers import error_lines, run_cli
from tests.report._tradeoff_dir import COMMAND, make_tradeoff_dir


@pytest.fixture(scope="module")
def made(tmp_path_factory):
    return make_tradeoff_dir(tmp_path_factory.mktemp("tradeoff"))


def _page(out) -> str:
    return (out / "report.html").read_text(encoding="utf-8")


def test_page_shows_every_found_point_with_its_numbers(made):
    page = _page(made)
    assert page.count(plotly.offline.get_plotlyjs()) == 1
    assert re.findall(r'<div id="(fig-[a-z_]+)" class="plotly-graph-div"', page) == ["fig-tradeoff"]
    points = json.loads((made / "tradeoff.json").read_text())["points"]
    found = [p for p in points if p["found"]]
    assert found and len(re.findall(r"<tr><td>(lqg|pi-notch|hinf)</td>", page)) == len(found)
    assert {p["family"] for p in found} == {"lqg", "pi-notch", "hinf"}
    for p in found:
        assert f"{p['test_mean'] * 1e3:.3f} ± {p['test_std'] * 1e3:.3f}" in page
    assert "delay 2.5 ms (1 T)" in page  # one column per delay
    assert f"<code>{COMMAND}</code>" in page and "test: [101, 102]" in page
    assert "runs/*/signals.csv" not in page  # a trade-off keeps no runs


def test_report_command_rebuilds_the_same_tradeoff_page(made, capsys):
    before = _page(made)
    (made / "report.html").unlink()
    code, _, _ = run_cli(["report", str(made)], capsys)
    assert code == 0 and _page(made) == before


@pytest.mark.parametrize(
    ("damage", "match"),
    [
        ("{", r"tradeoff\.json: not valid JSON"),
        ('{"points": [], "settings": {}}', r"tradeoff\.json: 'points' must be a non-empty list"),
        ('{"points": [{"family": "lqg"}], "settings": {"period": 0.0025}}', r"tradeoff\.json: points\[0\] is malformed"),
        ('{"points": [{"family": "lqg"}], "settings": {}}', r"tradeoff\.json: settings\.period is missing"),
    ],
)
def test_report_on_a_damaged_tradeoff_is_one_line_naming_the_file(made, tmp_path, capsys, damage, match):
    target = tmp_path / "copy"
    shutil.copytree(made, target)
    (target / "tradeoff.json").write_text(damage, encoding="utf-8")
    with pytest.raises(ReportError, match=match):
        load_tradeoff_bundle(target)
    code, _, err = run_cli(["report", str(target)], capsys)
    lines = error_lines(err)
    assert code == 2 and len(lines) == 1 and re.search(match, lines[0])
