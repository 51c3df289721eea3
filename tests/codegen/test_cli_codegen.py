"""``gimbalstab codegen``: the files it writes, their provenance, and one line + exit 2 on bad input."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from gimbalstab.cli import main
from gimbalstab.codegen import config_hash
from gimbalstab.config import scenario_to_dict
from tests._helpers import load
from tests.codegen._sil import STRICT, compile_c


def run(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, list[str]]:
    code = 0
    try:
        main(argv)
    except SystemExit as exc:
        code = int(exc.code or 0)
    out, err = capsys.readouterr()
    errors = [line for line in err.splitlines() if not line.startswith("gimbalstab: warning:")]
    return code, out, errors


@pytest.mark.parametrize("real", ["double", "float"])
def test_codegen_writes_compilable_c_with_provenance(tmp_path: Path, capsys, real: str) -> None:
    code, out, errors = run(["codegen", "--real", real, "--out", str(tmp_path)], capsys)
    assert code == 0 and errors == []
    assert sorted(p.name for p in tmp_path.iterdir()) == ["gs_lqg.c", "gs_lqg.h", "main_example.c"]
    assert "98 flops" in out and "wrote" in out
    header = (tmp_path / "gs_lqg.h").read_text()
    assert f"typedef {real} gs_lqg_real;" in header
    assert "sha256 " + config_hash(scenario_to_dict(load())) in header
    compile_c([*STRICT, "-c", "gs_lqg.c", "-o", "gs_lqg.o"], cwd=tmp_path)


def test_config_and_name_reach_the_output(tmp_path: Path, capsys) -> None:
    cfg = tmp_path / "mode.toml"
    cfg.write_text("[gimbal]\nmode_frequency_hz = 150.0\n", encoding="utf-8")
    out = tmp_path / "c"
    code, _, errors = run(["codegen", "--config", str(cfg), "--name", "axis2", "--out", str(out)], capsys)
    assert code == 0 and errors == []
    source = (out / "axis2.c").read_text()
    assert "axis2_real axis2_step(axis2_state *s" in source
    expected = config_hash(scenario_to_dict(load({"gimbal": {"mode_frequency_hz": 150.0}})))
    assert expected != config_hash(scenario_to_dict(load())) and f"sha256 {expected}" in source


@pytest.mark.parametrize(
    ("argv", "match"),
    [
        (["--controller", "pid"], r"--controller.*'pid' is not one of 'lqg', 'pi-notch'"),
        (["--real", "half"], r"--real"),
        (["--name", "9lives"], r"--name: '9lives' is not a valid C identifier"),
        (["--name", "switch"], r"--name: 'switch' is a C keyword"),
        (["--name", "a.b"], r"--name: 'a\.b' is not a valid C identifier"),
    ],
)
def test_bad_arguments_are_one_line_and_exit_2(tmp_path: Path, capsys, argv: list[str], match: str) -> None:
    out = tmp_path / "c"
    code, _, errors = run(["codegen", *argv, "--out", str(out)], capsys)
    assert code == 2 and len(errors) == 1 and errors[0].startswith("gimbalstab: error: ")
    assert re.search(match, errors[0]), errors[0]
    assert not out.exists()


def test_unwritable_output_directory_is_one_line_and_exit_2(tmp_path: Path, capsys) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("not a directory")
    code, _, errors = run(["codegen", "--out", str(blocker / "sub")], capsys)
    assert code == 2 and len(errors) == 1
    assert re.search(r"--out: cannot write the C files to .*file/sub: Not a directory", errors[0]), errors[0]


def test_pi_notch_is_refused_until_its_tuned_design_lands(tmp_path: Path, capsys) -> None:
    # The library emits any PI + notch form (test_sil.py); what is missing is the tuned design to emit.
    code, _, errors = run(["codegen", "--controller", "pi-notch", "--out", str(tmp_path / "c")], capsys)
    assert code == 2 and len(errors) == 1
    assert "--controller: pi-notch needs the tuned PI + notch design of issue 3" in errors[0]
    assert not (tmp_path / "c").exists()
