"""A run of an unstable linear loop is flagged in metrics.json and in the study, and warned about."""

from __future__ import annotations

import json
from pathlib import Path

from tests._helpers import UNSTABLE_PI, error_lines, run_cli as run


def _json(path: Path) -> dict:
    def refuse(token: str):
        raise AssertionError(f"not JSON: bare {token}")

    return json.loads(path.read_text(encoding="utf-8"), parse_constant=refuse)


def _warnings(err: str, text: str) -> list[str]:
    return [line for line in err.splitlines() if line.startswith("gimbalstab: warning: ") and text in line]


def test_simulate_flags_an_lqg_whose_linear_loop_is_unstable(tmp_path: Path, capsys) -> None:
    # The paper's LQG ignores a half-sample computation delay; on that plant its loop is unstable
    # (spectral radius 1.024), which the run alone does not say.
    config = tmp_path / "delay.toml"
    config.write_text("[sampling]\ndelay = 0.00125\n", encoding="utf-8")
    out = tmp_path / "sim"
    code, stdout, err = run(["simulate", "--config", str(config), "--duration", "1", "--out", str(out)], capsys)
    assert code == 0 and error_lines(err) == []
    assert len(_warnings(err, "the LQG design's linear loop is unstable on this plant")) == 1
    metrics = _json(out / "metrics.json")
    assert metrics["linear_loop_stable"] is False and metrics["linear_loop_spectral_radius"] > 1.0
    assert "linear_loop_stable" in stdout


def test_simulate_of_the_brassboard_flags_a_stable_loop(tmp_path: Path, capsys) -> None:
    out = tmp_path / "sim"
    code, _, err = run(["simulate", "--duration", "1", "--out", str(out)], capsys)
    assert code == 0 and "unstable" not in err
    metrics = _json(out / "metrics.json")
    assert metrics["linear_loop_stable"] is True and 0.5 < metrics["linear_loop_spectral_radius"] < 1.0


def test_the_study_refuses_an_unstable_design_before_any_run(tmp_path: Path, capsys) -> None:
    design = tmp_path / "unstable_pi.toml"
    design.write_text(UNSTABLE_PI, encoding="utf-8")
    out = tmp_path / "study"
    argv = ["study", "friction", "--design", str(design), "--laws", "coulomb", "--duration", "1", "--no-html",
            "--out", str(out)]
    code, _, err = run(argv, capsys)
    lines = error_lines(err)
    assert code == 2 and len(lines) == 1, err
    assert lines[0].startswith("gimbalstab: error: --design: the pi-notch design's linear loop is unstable")
    assert "pass --other-plant" in lines[0] and not out.exists()


def test_the_study_flags_an_unstable_pi_it_is_asked_to_test_and_never_counts_it(tmp_path: Path, capsys) -> None:
    design = tmp_path / "unstable_pi.toml"
    design.write_text(UNSTABLE_PI, encoding="utf-8")
    out = tmp_path / "study"
    argv = ["study", "friction", "--design", str(design), "--other-plant", "--laws", "coulomb", "--duration", "1",
            "--no-html", "--out", str(out)]
    code, stdout, err = run(argv, capsys)
    assert code == 0 and error_lines(err) == []
    assert len(_warnings(err, "the PI + notch design's linear loop is unstable on this plant")) == 1
    row = _json(out / "study.json")["laws"][0]
    assert row["pi_notch"]["linear_loop_stable"] is False and row["lqg"]["linear_loop_stable"] is True
    assert row["lqg_beats_pi"] is True
    pi_cell = next(line for line in stdout.splitlines() if line.startswith("coulomb"))
    assert "(unstable loop)" in pi_cell
