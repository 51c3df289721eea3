"""``gimbalstab codegen``: the files it writes, their provenance, and one line + exit 2 on bad input."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from gimbalstab.cli import main
from gimbalstab.codegen import c_literal, config_hash
from gimbalstab.config import scenario_to_dict
from gimbalstab.config.designs import default_pi_design_path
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
    # 90 for the controller (test_emit.py); the preset's innovation monitor adds 5 multiplications (three terms
    # of nu, nu * nu * WEIGHT) and 2 + 20 additions (nu, the 20-sample window).
    assert f"{90 + 5 + 22} flops" in out and "wrote" in out
    header = (tmp_path / "gs_lqg.h").read_text()
    assert "#define GS_LQG_WINDOW 20u" in header and "innovation monitor: window 20" in header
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
        (["--name", "math"], r"^gimbalstab: error: --name: 'math' would write math\.h, which shadows the C standard header <math\.h>$"),
        (["--name", "stdio"], r"--name: 'stdio' would write stdio\.h, which shadows the C standard header <stdio\.h>"),
        (["--name", "String"], r"--name: 'String' would write String\.h, which shadows the C standard header <string\.h>"),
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
    # refused by the check before the design work, not by the write after it
    assert errors[0] == f"gimbalstab: error: --out: cannot write into {blocker / 'sub'}: {blocker} is a file, not a directory"


@pytest.mark.parametrize("real", ["double", "float"])
def test_pi_notch_emits_the_shipped_tuned_design(tmp_path: Path, capsys, real: str) -> None:
    from gimbalstab.config.designs import load_pi_design

    code, out, errors = run(["codegen", "--controller", "pi-notch", "--real", real, "--out", str(tmp_path)], capsys)
    assert code == 0 and errors == []
    source = (tmp_path / "gs_pi_notch.c").read_text()
    # The tuned Kp, printed to round-trip precision in the build's own type.
    assert (f"{load_pi_design().kp!r}" if real == "double" else c_literal(load_pi_design().kp, real="float")) in source
    compile_c([*STRICT, "-c", "gs_pi_notch.c", "-o", "gs_pi_notch.o"], cwd=tmp_path)


def test_pi_notch_reads_a_design_file(tmp_path: Path, capsys) -> None:
    design = tmp_path / "pi.toml"
    design.write_text(
        "[pi_notch]\nkp = 2.5\nintegral_corner_hz = 8.0\nperiod = 0.0025\nsaturation = 10.0\n"
        "[[pi_notch.notches]]\nfrequency_hz = 166.0\nradius = 0.95\n",
        encoding="utf-8",
    )
    code, _, errors = run(["codegen", "--controller", "pi-notch", "--design", str(design), "--out", str(tmp_path / "c")], capsys)
    assert code == 0 and errors == []
    assert "2.5" in (tmp_path / "c" / "gs_pi_notch.c").read_text()


@pytest.mark.parametrize(
    ("argv", "match"),
    [
        (["--controller", "pi-notch", "--design", "absent.toml"], r"design file not found: .*absent\.toml"),
        (["--controller", "pi-notch", "--config", "T.toml", "--design", "PI.toml"],
         r"the design's period 0\.0025 s|period 0\.0025 s differs|0\.0025 s.*0\.001 s"),
        (["--controller", "lqg", "--design", "PI.toml"], r"--controller: the design file holds a pi-notch controller, not lqg"),
    ],
)
def test_pi_notch_bad_design_is_one_line_and_exit_2(tmp_path: Path, capsys, argv: list[str], match: str) -> None:
    (tmp_path / "T.toml").write_text("[sampling]\nperiod = 0.001\n", encoding="utf-8")
    (tmp_path / "PI.toml").write_text(default_pi_design_path().read_text(), encoding="utf-8")
    argv = [str(tmp_path / a) if a.endswith(".toml") else a for a in argv]
    code, _, errors = run(["codegen", *argv, "--out", str(tmp_path / "c")], capsys)
    assert code == 2 and len(errors) == 1
    assert re.search(match, errors[0]), errors[0]
    assert not (tmp_path / "c").exists()


def test_without_a_design_the_pi_notch_is_designed_for_the_config(tmp_path: Path, capsys) -> None:
    """The shipped PI + notch is the brassboard's: at T = 1 ms one is tuned for the config, with a warning."""
    (tmp_path / "T.toml").write_text("[sampling]\nperiod = 0.001\n", encoding="utf-8")
    from tests._helpers import run_cli

    code, _, err = run_cli(["codegen", "--controller", "pi-notch", "--config", str(tmp_path / "T.toml"),
                            "--out", str(tmp_path / "c")], capsys)
    assert code == 0, err
    assert "tuning one for this config" in err
    header = (tmp_path / "c" / "gs_pi_notch.h").read_text()
    assert re.search(r"#define GS_PI_NOTCH_PERIOD 0\.001\b", header), header[:2000]
    code, _, err = run_cli(["codegen", "--controller", "pi-notch", "--out", str(tmp_path / "b")], capsys)
    assert code == 0 and "tuning one" not in err  # the brassboard's plant: the shipped design


def test_the_fault_policy_options_reach_the_c(tmp_path: Path, capsys) -> None:
    argv = ["codegen", "--z-limit", "5", "--cmd-limit", "2.5", "--safe-output", "-0.5", "--input-fault-limit", "12",
            "--out", str(tmp_path)]
    code, _, errors = run(argv, capsys)
    assert code == 0 and errors == []
    source = (tmp_path / "gs_lqg.c").read_text()
    assert "Z_LIMIT = 5.0;" in source and "CMD_LIMIT = 2.5;" in source and "U_SAFE = -0.5;" in source
    assert "faults     : |z| <= 5 V, |cmd| <= 2.5 V, safe output -0.5 V, also after 12 rejected" in source
    assert "#define GS_LQG_INPUT_FAULT_LIMIT 12u" in (tmp_path / "gs_lqg.h").read_text()


@pytest.mark.parametrize(
    ("argv", "match"),
    [
        (["--z-limit", "0"], r"^gimbalstab: error: --z-limit: must be a finite number > 0 V, found 0.0$"),
        (["--cmd-limit", "nan"], r"^gimbalstab: error: --cmd-limit: must be a finite number > 0 V"),
        (["--safe-output", "11"], r"^gimbalstab: error: --safe-output: must lie within the saturation \[-10, 10\] V"),
        (["--input-fault-limit", "0"], r"^gimbalstab: error: --input-fault-limit: must be an integer number of samples "
                                       r"from 1 to 65535, found 0$"),
        (["--input-fault-limit", "65536"], r"^gimbalstab: error: --input-fault-limit: must be an integer .* found 65536$"),
    ],
)
def test_a_bad_fault_policy_names_its_option(tmp_path: Path, capsys, argv: list[str], match: str) -> None:
    out = tmp_path / "c"
    code, _, errors = run(["codegen", *argv, "--out", str(out)], capsys)
    assert code == 2 and len(errors) == 1
    assert re.search(match, errors[0]), errors[0]
    assert not out.exists()


def test_codegen_refuses_a_design_file_whose_loop_is_unstable(tmp_path: Path, capsys) -> None:
    from tests._helpers import UNSTABLE_PI

    design = tmp_path / "unstable_pi.toml"
    design.write_text(UNSTABLE_PI, encoding="utf-8")
    out = tmp_path / "c"
    code = 0
    try:
        main(["codegen", "--controller", "pi-notch", "--design", str(design), "--out", str(out)])
    except SystemExit as exc:
        code = int(exc.code or 0)
    _, err = capsys.readouterr()
    lines = [line for line in err.splitlines() if line.startswith("gimbalstab: error:")]
    assert code == 2 and len(lines) == 1, err
    assert lines[0].startswith("gimbalstab: error: --design: the pi-notch design's linear loop is unstable on this config's")
    assert "--other-plant" not in lines[0]  # codegen has no such option
    assert not out.exists()


def test_codegen_warns_when_the_configs_own_design_is_unstable(tmp_path: Path, capsys) -> None:
    config = tmp_path / "delayed.toml"
    config.write_text("[sampling]\ndelay = 0.00125\n", encoding="utf-8")  # the paper's LQG is unstable at this delay
    out = tmp_path / "c"
    code = 0
    try:
        main(["codegen", "--config", str(config), "--out", str(out)])
    except SystemExit as exc:
        code = int(exc.code or 0)
    _, err = capsys.readouterr()
    warned = [line for line in err.splitlines() if "linear loop is unstable" in line]
    assert code == 0 and len(warned) == 1
    assert warned[0].startswith("gimbalstab: warning: the lqg design's linear loop is unstable on this plant")
    assert (out / "gs_lqg.c").exists()  # still written: a warning, not a refusal


def test_codegen_of_a_stable_design_does_not_warn(tmp_path: Path, capsys) -> None:
    try:
        main(["codegen", "--out", str(tmp_path)])
    except SystemExit as exc:
        assert not exc.code
    assert "unstable" not in capsys.readouterr().err


def test_the_monitor_keys_reach_the_lqg_and_the_pi_notch_has_no_monitor(tmp_path: Path, capsys) -> None:
    cfg = tmp_path / "monitor.toml"
    cfg.write_text("[monitor]\nwindow = 7\nreset_after = 3\n", encoding="utf-8")
    code, _, errors = run(["codegen", "--config", str(cfg), "--out", str(tmp_path / "lqg")], capsys)
    assert code == 0 and errors == []
    header = (tmp_path / "lqg" / "gs_lqg.h").read_text()
    assert "#define GS_LQG_WINDOW 7u" in header and "#define GS_LQG_RESET_AFTER 3u" in header
    code, _, errors = run(["codegen", "--controller", "pi-notch", "--out", str(tmp_path / "pi")], capsys)
    assert code == 0 and errors == []
    assert "_WINDOW" not in (tmp_path / "pi" / "gs_pi_notch.h").read_text()


@pytest.mark.parametrize("source", ["config", "design file"])
def test_the_same_input_gives_the_same_c_under_another_instruction_selection(tmp_path: Path, capsys, source: str) -> None:
    """The C and its count from this process, and from one with numba's generic CPU and one BLAS thread.

    The C depends on neither, nor on the process (hash seeds, the order of work). This does not change
    the BLAS kernel: that the zeros, and so the count, do not follow a kernel's rounding is tested by
    jittering the design (tests/design/test_fixed_gain.py). Across BLAS kernels a config's gains still
    differ in their last digits (docs/testing.md); a design file fixes them.
    """
    import os
    import subprocess
    import sys

    args = ["codegen"]
    if source == "design file":
        design = tmp_path / "design.toml"
        assert run(["design", "--out", str(design)], capsys)[0] == 0
        args += ["--design", str(design)]
    code, here, _ = run([*args, "--out", str(tmp_path / "here")], capsys)
    assert code == 0
    env = {**os.environ, "NUMBA_CPU_NAME": "generic", "OPENBLAS_NUM_THREADS": "1"}
    there = subprocess.run([sys.executable, "-m", "gimbalstab", *args, "--out", str(tmp_path / "there")],
                           env=env, capture_output=True, text=True, timeout=120)
    assert there.returncode == 0, there.stderr
    count = re.search(r"\d+ flops \(.*?\)", here)
    assert count is not None and count.group(0) in there.stdout
    for name in ("gs_lqg.c", "gs_lqg.h", "main_example.c"):
        assert (tmp_path / "here" / name).read_bytes() == (tmp_path / "there" / name).read_bytes(), name
