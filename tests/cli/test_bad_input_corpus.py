"""A corpus of bad input, one class of mistake per entry, across the commands.

Every entry must end in exactly one line on stderr naming what was wrong, exit code 2,
and no traceback, and nothing may be written: the way a new user would meet them.
"""

from __future__ import annotations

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
]


@pytest.mark.parametrize(("argv", "named"), BAD_OPTIONS, ids=[" ".join(a) for a, _ in BAD_OPTIONS])
def test_a_bad_option_is_one_line_naming_it(tmp_path: Path, capsys, monkeypatch, argv, named):
    monkeypatch.chdir(tmp_path)  # a command that wrongly went ahead would write here
    takes_out = argv[0] in ("simulate", "reproduce", "codegen", "compare", "tune", "tradeoff", "study")
    if takes_out and "--out" not in argv:
        argv = [*argv, "--out", str(tmp_path / "out" / ("pi.toml" if argv[0] == "tune" else ""))]
    code, _, err = run(argv, capsys)
    lines = error_lines(err)
    assert code == 2 and len(lines) == 1 and "Traceback" not in err, err
    assert lines[0].startswith("gimbalstab: error: ") and named in lines[0], lines[0]
    assert {p.name for p in tmp_path.iterdir()} <= {"out"}  # nothing in the working directory
    assert not any((tmp_path / "out").rglob("*"))  # nor in --out
