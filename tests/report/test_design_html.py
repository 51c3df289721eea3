"""``gimbalstab report --design FILE``: a design's loop, margins and poles on the config's plant, as a page."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from gimbalstab.analysis.loop import controller_loop_model, plant_loop_model
from gimbalstab.analysis.margins import fixed_gain_loop, loop_margins
from gimbalstab.config.design_file import load_design
from tests._helpers import error_lines, load, run_cli as run

control = pytest.importorskip("control")

HEAVIER = "[gimbal]\ninertia = 8.0\n"


@pytest.fixture
def design(tmp_path: Path, capsys) -> Path:
    path = tmp_path / "design.toml"
    code, _, err = run(["design", "--out", str(path)], capsys)
    assert code == 0, err
    return path


def test_the_page_shows_the_loop_python_control_computes(design: Path, tmp_path: Path, capsys) -> None:
    out = tmp_path / "page"
    code, stdout, err = run(["report", "--design", str(design), "--out", str(out)], capsys)
    assert code == 0, err
    assert stdout.strip() == f"wrote {out / 'report.html'}"
    data = np.loadtxt(out / "loop_response.csv", delimiter=",", skiprows=1)
    s, d = load({}), load_design(design)
    P, K = plant_loop_model(s).to_control(), controller_loop_model(d.form).to_control()
    w = 2 * np.pi * data[:, 0]
    L = -np.squeeze(control.frequency_response(K, w).complex) * np.squeeze(control.frequency_response(P, w).complex)
    mag = 20 * np.log10(np.abs(L))  # the loop broken at the plant input, L = -K P, as the page draws it
    np.testing.assert_allclose(data[:, 1], mag, rtol=0, atol=1e-8)
    summary = json.loads((out / "design.json").read_text())
    cl = control.feedback(P * K, sign=1)  # u = K z: the loop closes with a plus sign, L = -K P
    expected = np.sort_complex(control.poles(cl))
    shown = np.sort_complex(np.array([complex(re, im) for re, im in summary["margins"]["closed_loop_poles"]]))
    assert len(shown) == len(expected)
    np.testing.assert_allclose(np.abs(shown), np.abs(expected), rtol=1e-7)
    assert summary["plant_matches"] is True
    html = (out / "report.html").read_text()
    for div in ("fig-bode", "fig-nyquist", "fig-sensitivity", "fig-poles"):
        assert f'id="{div}"' in html
    assert "Margins that differ" not in html  # the file's margins were measured on this very plant
    assert "Static figures" not in html  # nothing to fall back on: the page has no PNGs


def test_report_dir_rebuilds_the_same_page(design: Path, tmp_path: Path, capsys) -> None:
    out = tmp_path / "page"
    assert run(["report", "--design", str(design), "--out", str(out)], capsys)[0] == 0
    first = (out / "report.html").read_bytes()
    (out / "report.html").unlink()
    code, stdout, err = run(["report", str(out)], capsys)
    assert code == 0, err
    assert (out / "report.html").read_bytes() == first


def test_a_design_shown_on_another_plant_says_so(design: Path, tmp_path: Path, capsys) -> None:
    heavier = tmp_path / "heavier.toml"
    heavier.write_text(HEAVIER, encoding="utf-8")
    out = tmp_path / "page"
    code, _, err = run(["report", "--design", str(design), "--config", str(heavier), "--out", str(out)], capsys)
    assert code == 2
    assert error_lines(err)[0].startswith("gimbalstab: error: --design: the design was made for another plant")
    assert not out.exists() or not any(out.iterdir())
    code, _, err = run(["report", "--design", str(design), "--config", str(heavier), "--out", str(out), "--other-plant"],
                       capsys)
    assert code == 0, err
    summary = json.loads((out / "design.json").read_text())
    assert summary["plant_matches"] is False
    heavy = loop_margins(fixed_gain_loop(load({"gimbal": {"inertia": 8.0}}), load_design(design).form, delay=0.0))
    assert summary["margins"]["gain_margin_upper_db"] == pytest.approx(heavy.gain_margin_upper_db, rel=1e-12)
    # Measured on the heavier plant, not copied from the file: less loop gain, more gain margin.
    assert summary["margins"]["gain_margin_upper_db"] > summary["margins_in_file"]["gain_margin_upper_db"] + 0.3
    assert "Margins that differ" in (out / "report.html").read_text()


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["report"], "gimbalstab: error: DIR: give a directory to rebuild, or --design FILE"),
        (["report", "somewhere", "--config", "c.toml"], "gimbalstab: error: --config: is for a design's page"),
        (["report", "somewhere", "--design", "d.toml"], "gimbalstab: error: DIR: give either a directory"),
        (["report", "--design", "missing.toml"], "gimbalstab: error: --design:"),
    ],
)
def test_bad_report_options_are_one_line(args: list[str], message: str, tmp_path: Path, capsys, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    code, _, err = run(args, capsys)
    assert code == 2
    lines = error_lines(err)
    assert len(lines) == 1 and lines[0].startswith(message), err
