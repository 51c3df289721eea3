"""A corpus of bad input, one class of mistake per entry, across the commands.

Every entry must end in exactly one line on stderr naming what was wrong, exit code 2,
and no traceback, and nothing may be written: the way a new user would meet them.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import pytest

from tests._helpers import error_lines, run_cli as run

# (file name, TOML text, the key the error must name)
BAD_CONFIGS = [
    ("negative_inertia", "[gimbal]\ninertia = -1\n", "gimbal.inertia"),
    ("string_inertia", '[gimbal]\ninertia = "heavy"\n', "gimbal.inertia"),
    ("nan_period", "[sampling]\nperiod = nan\n", "sampling.period"),
    ("zero_substeps", "[sampling]\nsubsteps = 0\n", "sampling.substeps"),
    ("negative_seed", "[simulation]\nseed = -1\n", "simulation.seed"),
    ("float_seed", "[simulation]\nseed = 1.5\n", "simulation.seed"),
    ("zero_saturation", "[actuator]\nsaturation = 0.0\n", "actuator.saturation"),
    ("infinite_saturation", "[actuator]\nsaturation = inf\n", "actuator.saturation"),
    ("unknown_law", '[friction]\nlaw = "magic"\n', "friction.law"),
    ("zero_smoothing", "[friction]\nsmoothing_rate = 0.0\n", "friction.smoothing_rate"),
    ("zero_q", "[estimator]\nprocess_noise_psd = 0.0\n", "estimator.process_noise_psd"),
    ("zero_control_weight", "[regulator]\ncontrol_weight = 0.0\n", "regulator.control_weight"),
    ("huge_control_weight", "[regulator]\ncontrol_weight = 1e30\n", "regulator.control_weight"),
    ("huge_torque_constant", "[actuator]\ntorque_constant = 1e12\n", "actuator.torque_constant"),
    ("negative_delay", "[sampling]\ndelay = -0.001\n", "sampling.delay"),
    ("mode_above_nyquist", "[gimbal]\nmode_frequency_hz = 250.0\n", "sampling.period"),
    ("missing_psd_table", '[base_motion]\nmodel = "psd_table"\n[base_motion.psd_table]\nfile = "nope.csv"\n',
     "base_motion.psd_table.file"),
    ("table_as_value", "gimbal = 3\n", "gimbal"),
    ("unknown_key", "[gimbal]\ninertai = 1.0\n", "gimbal.inertai"),
    ("discard_too_long", "[simulation]\ndiscard = 100.0\n", "simulation.discard"),
    ("negative_step_duration", "[simulation]\nstep_duration = -1.0\n", "simulation.step_duration"),
    ("zero_step_rate", "[simulation]\nstep_rate = 0.0\n", "simulation.step_rate"),
    ("undamped_mode", "[gimbal]\nmode_damping = 0.0\n", "gimbal.modes[0].damping"),
    ("huge_inertia", "[gimbal]\ninertia = 1e12\n", "gimbal.inertia"),
    ("tiny_inertia", "[gimbal]\ninertia = 1e-300\n", "gimbal.inertia"),
    ("huge_transport_delay", "[gyro]\ntransport_delay = 1e6\n", "gyro.transport_delay: gives a loop delay of 1e+06 s"),
    ("tiny_period", "[sampling]\nperiod = 1e-9\n", "sampling.period"),
]

COMMANDS = {
    "design": ["design"],
    "simulate": ["simulate", "--duration", "1"],
    "reproduce": ["reproduce", "--duration", "1"],
    "codegen": ["codegen"],
}


@pytest.mark.parametrize("command", sorted(COMMANDS))
@pytest.mark.parametrize(("name", "text", "key"), BAD_CONFIGS, ids=[c[0] for c in BAD_CONFIGS])
def test_a_bad_config_is_one_line_naming_its_key(tmp_path: Path, capsys, command, name, text, key):
    config = tmp_path / f"{name}.toml"
    config.write_text(text, encoding="utf-8")
    out = tmp_path / "out"
    argv = [*COMMANDS[command], "--config", str(config)]
    if command != "design":
        argv += ["--out", str(out)]
    code, _, err = run(argv, capsys)
    lines = error_lines(err)
    assert code == 2 and len(lines) == 1 and "Traceback" not in err, err
    assert lines[0].startswith("gimbalstab: error: " + key), lines[0]
    assert not out.exists() or list(out.iterdir()) == []


# (argv, the option or key the error must name); --out is added where the command takes one.
BAD_OPTIONS = [
    (["simulate", "--duration", "-1"], "simulation.duration"),
    (["simulate", "--duration", "nan"], "simulation.duration"),
    (["simulate", "--seed", "-5"], "simulation.seed"),
    (["simulate", "--seed", "x"], "Invalid value for '--seed'"),
    (["simulate", "--controller", "pid"], "Invalid value for '--controller'"),
    (["reproduce", "--duration", "0"], "simulation.duration"),
    (["codegen", "--name", ""], "--name"),
    (["codegen", "--name", "math"], "--name"),
    (["codegen", "--z-limit", "-1"], "--z-limit"),
    (["codegen", "--safe-output", "20"], "--safe-output"),
    (["codegen", "--real", "half"], "Invalid value for '--real'"),
    (["compare", "--duration", "0.1"], "simulation.discard"),
    (["tune", "--notch", "abc"], "--notch"),
    (["tune", "--kp-grid", ""], "--kp-grid"),
    (["tune", "--min-gm", "nan"], "--min-gm"),
    (["tune", "--test-seeds", "-3"], "--test-seeds"),
    (["tune", "--test-duration", "0"], "--test-duration"),
    (["tradeoff", "--delays", "0.01"], "--delays"),
    (["tradeoff", "--test-seeds", "100"], "--test-seeds"),
    (["tradeoff", "--gm", "1,2,x"], "--gm"),
    (["tradeoff", "--pm", "nan"], "--pm"),
    (["study", "friction", "--laws", "magic"], "laws"),
    (["study", "friction", "--duration", "0.2"], "simulation.discard"),
    (["design", "--ltr", "1"], "--ltr"),
    (["design", "--delay-aware", "--ltr", "-1"], "--ltr"),
    (["reproduce", "--out", ""], "Invalid value for '--out'"),
    (["design", "--bogus"], "No such option: --bogus"),
    (["nonexistent"], "No such command 'nonexistent'"),
    (["experiment", "--seed", "-1", "--out", "out"], "Invalid value for '--seed'"),
    (["experiment", "--integral-corner", "-1", "--out", "out"], "--integral-corner"),
    (["experiment", "--kp", "nan", "--out", "out"], "--kp"),
    (["selftune", "--seed", "3"], "--seed"),
    (["selftune", "--seed", "-1", "--sweep", "2"], "Invalid value for '--seed'"),
    (["identify", "log.csv", "--modes", "1", "--band", "100", "10", "--out", "out/p.toml"], "--band: is inverted"),
    (["identify", "log.csv", "--modes", "100", "--out", "out/p.toml"], "--modes: must be an integer in [0, 8]"),
    (["experiment", "--rms", "1e9", "--out", "out"], "--rms: the excitation's peak of 1.84e+09 V reaches "
     "actuator.saturation = 10 V"),
    (["experiment", "--duration", "1e9", "--out", "out"], "--duration: a run of 1e+09 s"),
    (["faults", "--no-c", "--duration", "1e9", "--out", "out/f.json"], "--duration: a run of 1e+09 s"),
    (["tradeoff", "--test-duration", "1e9"], "--test-duration: a run of 1e+09 s"),
    (["tune", "--test-duration", "1e9"], "--test-duration: a run of 1e+09 s"),
    (["identify", "log.csv", "--modes", "1", "--band", "0", "1e9", "--out", "out/p.toml"], "--band: LOW must be > 0 Hz"),
    (["identify", "log.csv", "--modes", "1", "--band", "1", "1e9", "--out", "out/p.toml"], "--band: HIGH 1e+09 Hz"),
    (["tradeoff", "--gm", "6,,7"], "--gm: has an empty item"),
    (["tradeoff", "--gm", "1e9"], "--gm: each must be at most 60 dB"),
    (["tradeoff", "--starts", "1099511627776"], "--starts: must be at most 65536"),
    (["tradeoff", "--sensors", "gyro,"], "--sensors: has an empty item"),
    (["selftune", "--sweep", "1000000000000"], "--sweep: must be at most 10,000,000 plants"),
    (["sweep", "spec.toml", "--serial", "--scheduler", "127.0.0.1:1"], "--scheduler"),
    (["sweep", "spec.toml", "--workers", "0", "--scheduler", "127.0.0.1:1"], "--scheduler"),
]


@pytest.mark.parametrize(("argv", "named"), BAD_OPTIONS, ids=[" ".join(a) for a, _ in BAD_OPTIONS])
def test_a_bad_option_is_one_line_naming_it(tmp_path: Path, capsys, monkeypatch, argv, named):
    monkeypatch.chdir(tmp_path)  # a command that wrongly went ahead would write here
    takes_out = argv[0] in ("simulate", "reproduce", "codegen", "compare", "tune", "tradeoff", "study", "selftune",
                            "sweep")
    if takes_out and "--out" not in argv:
        argv = [*argv, "--out", str(tmp_path / "out" / ("pi.toml" if argv[0] == "tune" else ""))]
    code, _, err = run(argv, capsys)
    lines = error_lines(err)
    assert code == 2 and len(lines) == 1 and "Traceback" not in err, err
    assert lines[0].startswith("gimbalstab: error: ") and named in lines[0], lines[0]
    assert {p.name for p in tmp_path.iterdir()} <= {"out"}  # nothing in the working directory
    assert not any((tmp_path / "out").rglob("*"))  # nor in --out


# --- hand-edited design files --------------------------------------------------------------------------------------
# Each edit of the design file `gimbalstab design --out` writes for the brassboard, and the start of the one error line:
# refused as the file is read, by every command that runs a design, before any work.
def _edit(key: str, value: str) -> Callable[[str], str]:
    return lambda text: re.sub(rf"^{key} = .*$", f"{key} = {value}", text, count=1, flags=re.M)


def _c_c(change: Callable[[list[str]], list[str]]) -> Callable[[str], str]:
    def edit(text: str) -> str:
        row = re.search(r"^C_c = \[(.*)\]$", text, flags=re.M)
        assert row is not None
        return text.replace(row.group(0), "C_c = [" + ", ".join(change(row.group(1).split(", "))) + "]")
    return edit


BAD_DESIGNS = [
    ("negative_saturation", _edit("saturation", "-10.0"), "--design: controller.saturation: must be a finite number > 0"),
    ("nan_saturation", _edit("saturation", "nan"), "--design: controller.saturation: must be a finite number > 0"),
    ("saturation_just_above_the_actuator", _edit("saturation", "10.001"),
     "--design: the design's controller.saturation = 10.001 V exceeds this config's actuator.saturation = 10 V"),
    ("saturation_above_the_actuator", _edit("saturation", "1e300"),
     "--design: the design's controller.saturation = 1e+300 V exceeds this config's actuator.saturation = 10 V"),
    ("nan_threshold", _edit("threshold", "nan"), "--design: monitor.threshold: must be a finite number > 0"),
    ("zero_window", _edit("window", "0"), "--design: monitor.window: must be a whole number of samples in [1, 1000]"),
    ("zero_false_alarm", _edit("false_alarm", "0.0"), "--design: monitor.false_alarm: must be a probability"),
    ("empty_plant_hash", _edit("plant_hash", '""'), "--design: design.plant_hash: must be the sha256 of the plant"),
    ("edited_plant_hash", _edit("plant_hash", '"' + "0" * 64 + '"'), "--design: the design was made for another plant"),
    ("overflowing_gain", _c_c(lambda c: ["1e308", *c[1:]]), "--design: the design's gains overflow its closed loop"),
    ("unstable_gains", _c_c(lambda c: [repr(100 * float(v)) for v in c]),
     "--design: the lqg design's linear loop is unstable on this config's plant"),
    ("short_C_c", _c_c(lambda c: c[1:]), "--design: controller.C_c: must have shape (6,), found (5,)"),
]

DESIGN_COMMANDS = {
    "simulate": ["simulate", "--duration", "1"],
    "codegen": ["codegen"],
    "compare": ["compare", "--duration", "1"],
}


@pytest.fixture(scope="module")
def design_text(tmp_path_factory: pytest.TempPathFactory) -> str:
    path = tmp_path_factory.mktemp("design") / "design.toml"
    from gimbalstab.cli import main

    try:
        main(["design", "--out", str(path)])
    except SystemExit as exc:
        assert not exc.code
    return path.read_text(encoding="utf-8")


@pytest.mark.parametrize("command", sorted(DESIGN_COMMANDS))
@pytest.mark.parametrize(("name", "edit", "message"), BAD_DESIGNS, ids=[c[0] for c in BAD_DESIGNS])
def test_an_edited_design_file_is_one_line_before_any_work(tmp_path: Path, capsys, design_text, command, name, edit,
                                                           message):
    text = edit(design_text)
    assert text != design_text
    design = tmp_path / f"{name}.toml"
    design.write_text(text, encoding="utf-8")
    out = tmp_path / "out"
    code, _, err = run([*DESIGN_COMMANDS[command], "--design", str(design), "--out", str(out)], capsys)
    lines = error_lines(err)
    assert code == 2 and len(lines) == 1 and "Traceback" not in err, err
    assert lines[0].startswith("gimbalstab: error: " + message), lines[0]
    assert not out.exists() or list(out.iterdir()) == []


def test_the_unedited_design_file_runs(tmp_path: Path, capsys, design_text):
    design = tmp_path / "design.toml"
    design.write_text(design_text, encoding="utf-8")
    code, _, err = run(["simulate", "--duration", "1", "--design", str(design)], capsys)
    assert code == 0 and error_lines(err) == [], err


def test_a_design_without_a_plant_record_is_tested_with_other_plant_and_warned(tmp_path: Path, capsys, design_text):
    design = tmp_path / "design.toml"
    design.write_text(_edit("plant_hash", '""')(design_text), encoding="utf-8")
    code, _, err = run(["simulate", "--duration", "1", "--design", str(design), "--other-plant"], capsys)
    assert code == 0 and error_lines(err) == [], err
    assert "--design: the design has no plant record (design.plant_hash)" in err


def test_a_pi_notch_design_with_gains_and_no_plant_record_is_warned_too(tmp_path: Path, capsys):
    """A PI + notch file with a [controller] (tune's, the trade-off's) holds gains like an LQG's; a tune file
    of [pi_notch] alone has none to miss."""
    from gimbalstab.config.design_file import default_pi_design, pi_notch_design_file, save_design
    from tests._helpers import load

    s = load()
    with_gains, spec_only = tmp_path / "with_gains.toml", tmp_path / "spec_only.toml"
    save_design(with_gains, pi_notch_design_file(default_pi_design(s), s, made={}, margins={}))
    text = with_gains.read_text(encoding="utf-8")
    with_gains.write_text(re.sub(r'plant_hash = "[0-9a-f]*"', 'plant_hash = ""', text), encoding="utf-8")
    spec_only.write_text(text[text.index("[pi_notch]"):], encoding="utf-8")
    for design, warned in ((with_gains, True), (spec_only, False)):
        code, _, err = run(["simulate", "--duration", "1", "--design", str(design), "--other-plant"], capsys)
        assert code == 0 and error_lines(err) == [], err
        assert ("--design: the design has no plant record" in err) is warned, (design.name, err)


# --- files that are not regular files: refused before they are opened (a FIFO would block the read) -------------
@pytest.mark.parametrize("kind", ["fifo", "directory"])
@pytest.mark.parametrize("argv", [["simulate", "--duration", "1", "--config"], ["identify", "--modes", "1", "--out",
                                                                               "out/p.toml"]], ids=["config", "log"])
def test_a_fifo_or_a_directory_is_refused_as_a_config_or_a_log(tmp_path: Path, monkeypatch, kind, argv):
    monkeypatch.chdir(tmp_path)
    path = tmp_path / ("input.toml" if argv[0] == "simulate" else "input.csv")
    if kind == "fifo":
        os.mkfifo(path)
    else:
        path.mkdir()
    argv = [*argv, str(path)] if argv[0] == "simulate" else [argv[0], str(path), *argv[1:]]
    # In a process of its own, bounded: a FIFO that is opened blocks until a writer comes.
    done = subprocess.run([sys.executable, "-m", "gimbalstab", *argv], capture_output=True, text=True, timeout=60)
    code, err = done.returncode, done.stderr
    lines = error_lines(err)
    assert code == 2 and len(lines) == 1 and "Traceback" not in err, err
    name = "a FIFO" if kind == "fifo" else "a directory"
    assert lines[0].endswith(f"{path} is {name}, not a regular file"), lines[0]


GRID = '[parameters."gimbal.inertia"]\ndistribution = "grid"\nstart = 5.0\nstop = 9.0\nnum = {num}\n'


@pytest.mark.parametrize(("text", "named"), [
    ("samples = 1\nduration = 1.0\n" + GRID.format(num=100_000_000),
     'parameters."gimbal.inertia".num: must be at most 10,000,000'),
    ("samples = 1000\nduration = 1.0\n" + GRID.format(num=100_000),
     "samples: times the grid's 100,000 points gives 100,000,000 runs per controller; at most 10,000,000"),
], ids=["grid_axis", "grid_product"])
def test_a_sweep_too_large_is_refused_before_its_grid_is_made(tmp_path: Path, capsys, text, named):
    spec = tmp_path / "spec.toml"
    spec.write_text(text, encoding="utf-8")
    code, _, err = run(["sweep", str(spec), "--out", str(tmp_path / "out"), "--serial"], capsys)
    lines = error_lines(err)
    assert code == 2 and len(lines) == 1, err
    assert lines[0].startswith(f"gimbalstab: error: {named}"), lines[0]
    assert not (tmp_path / "out").exists()


# --- outputs that cannot be written: refused before the work ---------------------------------------------------------
# (argv before --out, whether --out names a file, the function of the command's module that starts its work). The work
# is replaced by one that fails the test, so a refusal that came after it would be seen; a command that enters its
# staged output directory first needs no such stand-in.
OUT_COMMANDS = {
    "simulate": (["simulate", "--duration", "1"], False, None),
    "reproduce": (["reproduce", "--duration", "1"], False, None),
    "compare": (["compare"], False, None),
    "tradeoff": (["tradeoff"], False, None),
    "study": (["study", "friction"], False, None),
    "selftune": (["selftune"], False, None),
    "sweep": (["sweep", "SPEC", "--serial"], False, "gimbalstab.cli.sweep.run_sweep"),
    "codegen": (["codegen"], False, "gimbalstab.cli.codegen._fixed_gain_sources"),
    "experiment": (["experiment"], False, "gimbalstab.cli.ident.run_experiment"),
    "design": (["design"], True, "gimbalstab.cli.commands.designed"),
    "tune": (["tune"], True, "gimbalstab.cli.compare.tune_pi_notch"),
    "faults": (["faults", "--no-c"], True, "gimbalstab.cli.faults.fault_study"),
    "identify": (["identify", "LOG", "--modes", "1"], True, "gimbalstab.cli.ident.run_identify"),
    "validate": (["validate", "PLANT", "LOG"], True, "gimbalstab.cli.ident.run_validate"),
}


@pytest.fixture(scope="module")
def experiment_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("log")
    config = out / "fast.toml"
    config.write_text("[sampling]\nsubsteps = 8\n", encoding="utf-8")
    from gimbalstab.cli import main

    try:
        main(["experiment", "--config", str(config), "--duration", "6", "--out", str(out)])
    except SystemExit as exc:
        assert not exc.code
    return out / "experiment.csv"


def _out_argv(command: str, out: Path, experiment_log: Path, tmp_path: Path) -> list[str]:
    from gimbalstab.sweep import example_path

    plant = tmp_path / "plant.toml"
    plant.write_text("", encoding="utf-8")
    fill = {"SPEC": str(example_path()), "LOG": str(experiment_log), "PLANT": str(plant)}
    return [*(fill.get(a, a) for a in OUT_COMMANDS[command][0]), "--out", str(out)]


def _no_work(monkeypatch: pytest.MonkeyPatch, command: str) -> None:
    target = OUT_COMMANDS[command][2]
    if target is not None:
        def started(*args: object, **kwargs: object) -> None:
            raise AssertionError(f"{command}: the work started before --out was checked")

        monkeypatch.setattr(target, started)


@pytest.mark.parametrize("command", sorted(OUT_COMMANDS))
def test_an_out_under_a_regular_file_is_one_line_before_the_work(tmp_path: Path, capsys, monkeypatch, experiment_log,
                                                                 command):
    in_the_way = tmp_path / "a_file"
    in_the_way.write_text("", encoding="utf-8")
    out = in_the_way / "sub" / ("out.toml" if OUT_COMMANDS[command][1] else "out")
    _no_work(monkeypatch, command)
    code, stdout, err = run(_out_argv(command, out, experiment_log, tmp_path), capsys)
    lines = error_lines(err)
    assert code == 2 and len(lines) == 1 and "Traceback" not in err, err
    assert lines[0] == f"gimbalstab: error: --out: cannot write into {out.parent if OUT_COMMANDS[command][1] else out}: "\
                       f"{in_the_way} is a file, not a directory", lines[0]
    assert "wrote" not in stdout


@pytest.mark.parametrize("command", sorted(c for c, (_, is_file, _) in OUT_COMMANDS.items() if is_file))
def test_a_file_out_naming_a_directory_is_one_line_before_the_work(tmp_path: Path, capsys, monkeypatch, experiment_log,
                                                                  command):
    out = tmp_path / "a_directory"
    out.mkdir()
    _no_work(monkeypatch, command)
    code, _, err = run(_out_argv(command, out, experiment_log, tmp_path), capsys)
    lines = error_lines(err)
    assert code == 2 and len(lines) == 1 and "Traceback" not in err, err
    assert lines[0] == f"gimbalstab: error: --out: {out} is a directory: name the file to write", lines[0]
    assert list(out.iterdir()) == []


def test_the_check_of_out_creates_nothing(tmp_path: Path) -> None:
    """The check before the work makes no directory: a command refused later leaves none behind."""
    from gimbalstab.cli.app import check_out

    check_out(tmp_path / "new" / "deeper" / "plant.toml", is_file=True)
    check_out(tmp_path / "new_directory")
    assert list(tmp_path.iterdir()) == []


def test_an_excitation_rms_is_refused_just_past_the_saturation_and_taken_just_below(tmp_path: Path, capsys,
                                                                                   monkeypatch) -> None:
    """--rms is refused when the excitation's own peak reaches actuator.saturation, at the rms the error names."""
    code, _, err = run(["experiment", "--rms", "100", "--duration", "6", "--out", str(tmp_path / "a")], capsys)
    largest = float(re.search(r"use at most ([0-9.]+) V", err).group(1))  # type: ignore[union-attr]

    class Reached(Exception):
        pass

    def reached(*args: object, **kwargs: object) -> None:
        raise Reached

    monkeypatch.setattr("gimbalstab.cli.ident.run_experiment", reached)
    with pytest.raises(Reached):
        run(["experiment", "--rms", repr(0.995 * largest), "--duration", "6", "--out", str(tmp_path / "b")], capsys)
    code, _, err = run(["experiment", "--rms", repr(1.005 * largest), "--duration", "6", "--out", str(tmp_path / "c")],
                       capsys)
    assert code == 2 and "--rms: the excitation's peak of " in err, err
