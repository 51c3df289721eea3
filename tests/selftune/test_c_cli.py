"""``gimbalstab codegen --controller selftune``: the files, the header's account, and one line + exit 2 on bad input."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from gimbalstab.codegen import config_hash
from gimbalstab.config import scenario_to_dict
from gimbalstab.selftune.c_cost import selftune_step_cost
from tests._helpers import error_lines, load, run_cli as run
from tests.codegen._sil import STRICT, compile_c

SMALL = """
[selftune]
frequency_range_hz = [108.0, 180.0]
grid_points = 8
max_rms_loss = 0.05
"""


@pytest.mark.filterwarnings("ignore::gimbalstab.errors.ConfigWarning")
def test_it_writes_the_selftune_c_with_its_interface(tmp_path: Path, capsys) -> None:
    cfg = tmp_path / "st.toml"
    cfg.write_text(SMALL, encoding="utf-8")
    out = tmp_path / "c"
    code, stdout, err = run(["codegen", "--controller", "selftune", "--config", str(cfg), "--out", str(out)], capsys)
    assert code == 0 and error_lines(err) == []
    assert sorted(p.name for p in out.iterdir()) == ["gs_selftune.c", "gs_selftune.h", "main_example.c"]
    cost = selftune_step_cost(grid=8, order=6, scalar_varies=(False, True))  # g_u = 0 on every design
    assert f"selftune (double, 8 filters of order 6): {cost.flops} flops" in stdout
    header = (out / "gs_selftune.h").read_text()
    assert "sha256 " + config_hash(scenario_to_dict(load())) in header
    for part in ("INTERFACE", "GS_SELFTUNE_FAULT_OUTAGE    4 samples in a row", "state.scheduled is 1",
                 "8 paper LQGs over gimbal.modes[0] = 108 to 180 Hz", "Margins at the plant input", "GM ["):
        assert part in header, part
    compile_c([*STRICT, "-O2", "-c", "gs_selftune.c"], cwd=out)


@pytest.mark.parametrize(("argv", "match"), [
    (["--real", "float"], r"^gimbalstab: error: --real: the self-tuning LQG is generated in double only"),
    (["--design", "x.toml"], r"^gimbalstab: error: --design: takes a fixed-gain design file"),
    (["--safe-output", "11"], r"^gimbalstab: error: --safe-output:"),
    (["--name", "int"], r"^gimbalstab: error: --name: 'int' is a C keyword"),
])
def test_bad_options_are_one_line_and_exit_2(tmp_path: Path, capsys, argv: list[str], match: str) -> None:
    code, _, err = run(["codegen", "--controller", "selftune", *argv, "--out", str(tmp_path / "o")], capsys)
    lines = error_lines(err)
    assert code == 2 and len(lines) == 1, lines
    assert re.search(match, lines[0]), lines[0]
    assert not (tmp_path / "o").exists()


def test_a_grid_too_coarse_is_refused_naming_the_interval(tmp_path: Path, capsys) -> None:
    cfg = tmp_path / "coarse.toml"
    cfg.write_text("[selftune]\nfrequency_range_hz = [108.0, 195.0]\ngrid_points = 3\n", encoding="utf-8")
    code, _, err = run(["codegen", "--controller", "selftune", "--config", str(cfg), "--out", str(tmp_path / "o")],
                       capsys)
    lines = error_lines(err)
    assert code == 2 and len(lines) == 1
    assert re.search(r"^gimbalstab: error: selftune\.grid_points: the grid is too coarse: between 108 and", lines[0])
    assert not (tmp_path / "o").exists()
