"""The comparison's HTML page: self-contained, rebuilt from its directory's files alone."""

from __future__ import annotations

import json
import re

import plotly.offline
import pytest

from gimbalstab.errors import ReportError
from gimbalstab.report.compare_html import FIGURE_STEMS, load_comparison_bundle
from tests._helpers import error_lines, run_cli


@pytest.fixture(scope="module")
def made(tmp_path_factory):
    """A 2 s comparison written by the command line, with its page."""
    from gimbalstab.cli import main

    out = tmp_path_factory.mktemp("comparison")
    main(["compare", "--duration", "2", "--seed", "4", "--out", str(out)])  # an error exits and fails every test
    return out


def _page(out) -> str:
    return (out / "report.html").read_text(encoding="utf-8")


def test_page_embeds_plotly_once_with_four_figures_and_this_runs_numbers(made):
    page = _page(made)
    assert page.count(plotly.offline.get_plotlyjs()) == 1
    assert re.findall(r'<div id="(fig-[a-z_]+)" class="plotly-graph-div"', page) == [
        "fig-traces", "fig-psd", "fig-bode", "fig-nyquist",
    ]
    d = json.loads((made / "compare.json").read_text())
    assert f"<td>{d['lqg']['metrics']['gyro_error_rms_mV']:.3f}</td>" in page
    assert f"<td>{d['pi_notch']['metrics']['gyro_error_rms_mV']:.3f}</td>" in page
    assert f"phase margin {d['pi_notch']['margins']['phase_margins_deg'][0]:+.1f} deg" in page
    assert "lqg: 4, pi_notch: 4" in page
    assert 'id="margins-lqg"' in page and 'id="margins-pi_notch"' in page
    assert re.findall(r'<img alt="([a-z0-9_]+)" src="data:image/png;base64,', page) == list(FIGURE_STEMS)


def test_report_command_rebuilds_the_same_comparison_page(made, capsys):
    before = _page(made)
    (made / "report.html").unlink()
    code, out, _ = run_cli(["report", str(made)], capsys)
    assert code == 0 and "report.html" in out
    assert _page(made) == before


@pytest.mark.parametrize(
    ("file", "damage", "match"),
    [
        ("compare.json", '{"lqg": ', r"compare\.json: not valid JSON"),
        ("compare.json", '{"lqg": {}}', r"compare\.json: missing key 'pi_notch'"),
        ("loop_response_pi_notch.csv", None, r"loop_response_pi_notch\.csv: cannot read"),
        ("runs/pi_notch/run.json", '{"meta": Infinity}', r"runs/pi_notch/run\.json: not valid JSON"),
    ],
)
def test_report_on_a_damaged_comparison_is_one_line_naming_the_file(made, tmp_path, capsys, file, damage, match):
    import shutil

    target = tmp_path / "copy"
    shutil.copytree(made, target)
    if damage is None:
        (target / file).unlink()
    else:
        (target / file).write_text(damage, encoding="utf-8")
    with pytest.raises(ReportError, match=match):
        load_comparison_bundle(target)
    code, _, err = run_cli(["report", str(target)], capsys)
    lines = error_lines(err)
    assert code == 2 and len(lines) == 1 and re.search(match, lines[0])


def test_report_on_a_directory_of_neither_kind_says_so(tmp_path, capsys):
    code, _, err = run_cli(["report", str(tmp_path)], capsys)
    lines = error_lines(err)
    assert code == 2 and len(lines) == 1
    assert "summary.json: file not found, nor compare.json" in lines[0]


def test_compare_no_html_writes_no_page(tmp_path, capsys):
    code, _, _ = run_cli(["compare", "--duration", "1", "--no-html", "--out", str(tmp_path)], capsys)
    assert code == 0 and (tmp_path / "compare.json").exists()
    assert not (tmp_path / "report.html").exists() and not (tmp_path / "runs").exists()
