"""``gimbalstab study friction`` from the command line: the table, the files, one-line exit-2 errors."""

from __future__ import annotations

import json
import re

import pytest

from tests._helpers import error_lines as errors, run_cli as run


def test_study_friction_prints_the_table_and_writes_the_files(tmp_path, capsys):
    out_dir = tmp_path / "study"
    code, out, err = run(["study", "friction", "--duration", "1", "--seed", "4", "--laws", "stribeck,karnopp",
                          "--out", str(out_dir)], capsys)
    assert code == 0, err
    assert errors(err) == []
    rows = [line.split() for line in out.splitlines() if line.split() and line.split()[0] in ("stribeck", "karnopp")]
    assert [(r[0], r[1]) for r in rows] == [("stribeck", "los"), ("karnopp", "bearing")]
    assert all(r[-1] == "yes" for r in rows)  # the LQG beats no control
    d = json.loads((out_dir / "study.json").read_text())
    assert [r["law"] for r in d["laws"]] == ["stribeck", "karnopp"]
    assert d["settings"]["seed"] == 4 and d["settings"]["duration"] == 1.0
    for stem in ("friction_stribeck", "friction_karnopp", "friction_summary"):
        assert (out_dir / f"{stem}.png").exists() and (out_dir / f"{stem}.svg").exists()
    assert (out_dir / "study_table.txt").read_text().splitlines()[0].startswith("law")
    # 3 figures (PNG, SVG), study.json, the table; with the page: 2 laws x 3 runs (signals.csv,
    # run.json), provenance.json, config.toml and report.html.
    assert f"wrote {3 * 2 + 2 + 2 * 3 * 2 + 3} files to {out_dir}/" in out
    assert (out_dir / "report.html").exists()


def test_study_is_a_command_group(capsys):
    code, out, _ = run(["study", "--help"], capsys)
    assert code == 0 and re.search(r"^\s+friction\s", out, re.M)


@pytest.mark.parametrize(
    "argv, match",
    [
        (["--laws", "coulomb,stiction"], r"laws: unknown friction law 'stiction'; expected some of coulomb"),
        (["--laws", ""], r"laws: needs at least one friction law"),
        (["--duration", "abc"], r"Invalid value for '--duration'"),
        (["--duration", "-1"], r"simulation.duration: must be > 0"),
        (["--duration", "0.25"], r"simulation.discard: must be shorter than simulation.duration = 0.25 s"),
        (["--config", "no/such/file.toml"], r"config file not found: no/such/file.toml"),
        (["--design", "no/such/pi.toml"], r"design file not found: no/such/pi.toml"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(argv, match, tmp_path, capsys):
    code, out, err = run(["study", "friction", *argv, "--out", str(tmp_path / "o")], capsys)
    assert code == 2
    lines = errors(err)
    assert len(lines) == 1 and lines[0].startswith("gimbalstab: error: "), err
    assert re.search(match, lines[0]), lines[0]
    assert not (tmp_path / "o").exists()  # refused before any run or output
