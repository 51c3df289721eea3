"""The friction study's HTML page: every law's row and figure, rebuilt from its files alone."""

from __future__ import annotations

import json
import re
import shutil

import plotly.offline
import pytest

from gimbalstab.errors import ReportError
from gimbalstab.report.study_html import load_study_bundle
from tests._helpers import error_lines, run_cli


@pytest.fixture(scope="module")
def made(tmp_path_factory):
    """A 1 s study of two laws written by the command line, with its page."""
    from gimbalstab.cli import main

    out = tmp_path_factory.mktemp("study")
    main(["study", "friction", "--duration", "1", "--laws", "dahl,coulomb", "--out", str(out)])
    return out


def _page(out) -> str:
    return (out / "report.html").read_text(encoding="utf-8")


def test_page_has_a_figure_and_a_row_per_law_in_the_order_asked(made):
    page = _page(made)
    assert page.count(plotly.offline.get_plotlyjs()) == 1
    assert re.findall(r'<div id="(fig-[a-z_]+)" class="plotly-graph-div"', page) == [
        "fig-summary", "fig-law_dahl", "fig-law_coulomb",
    ]
    rows = json.loads((made / "study.json").read_text())["laws"]
    for r in rows:
        assert f"<td>{r['law']}</td>" in page and f"<td>{r['lqg']['los_rate_rms'] * 1e3:.3f}</td>" in page
    assert re.findall(r'<img alt="([a-z_]+)" src="data:image/png;base64,', page) == [
        "friction_dahl", "friction_coulomb", "friction_summary",
    ]
    assert "study friction --out" in page and "--laws dahl,coulomb" in page and "every run: 1" in page
    assert not list(made.glob("runs/*/*/substeps.csv"))  # per sample only: the substep trace is in the PNG


def test_report_command_rebuilds_the_same_study_page(made, capsys):
    before = _page(made)
    (made / "report.html").unlink()
    code, _, _ = run_cli(["report", str(made)], capsys)
    assert code == 0 and _page(made) == before


@pytest.mark.parametrize(
    ("file", "damage", "match"),
    [
        ("study.json", "[", r"study\.json: not valid JSON"),
        ("study.json", '{"settings": {}, "laws": [{"law": "../../etc"}], "lqg_loses_to_none": [], "lqg_loses_to_pi": []}',
         r"study\.json: 'laws' must be a non-empty list of rows, each with its law, one of coulomb"),
        ("runs/dahl/lqg/run.json", None, r"runs/dahl/lqg/run\.json: file not found"),
    ],
)
def test_report_on_a_damaged_study_is_one_line_naming_the_file(made, tmp_path, capsys, file, damage, match):
    target = tmp_path / "copy"
    shutil.copytree(made, target)
    if damage is None:
        (target / file).unlink()
    else:
        (target / file).write_text(damage, encoding="utf-8")
    with pytest.raises(ReportError, match=match):
        load_study_bundle(target)
    code, _, err = run_cli(["report", str(target)], capsys)
    lines = error_lines(err)
    assert code == 2 and len(lines) == 1 and re.search(match, lines[0])
