"""Bad input found by trying gimbalstab as a new user would: one line naming the key or option, exit 2.

Each case here failed before its fix (a traceback, a silent wrong answer, or an error
that named no key); each command must fail before its work starts where it can.
"""

from __future__ import annotations

import time
from pathlib import Path

import pytest

from tests._helpers import UNSTABLE_PI, error_lines, run_cli as run


def toml(tmp_path: Path, text: str, *, name: str = "config.toml") -> str:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return str(path)


def one_error(err: str) -> str:
    lines = error_lines(err)
    assert len(lines) == 1, err
    assert "Traceback" not in err
    return lines[0]


@pytest.mark.parametrize(
    ("text", "key"),
    [
        ("[simulation]\nstep_duration = 0.001\n", "simulation.step_duration"),
        ("[simulation]\nstep_rate = 0.0\n", "simulation.step_rate"),
    ],
)
def test_a_step_test_that_cannot_be_measured_is_refused_before_the_runs(tmp_path, capsys, text, key):
    out = tmp_path / "out"
    code, _, err = run(["reproduce", "--config", toml(tmp_path, text), "--out", str(out)], capsys)
    assert code == 2
    assert one_error(err).startswith(f"gimbalstab: error: {key}: ")
    assert not out.exists()  # refused while reading the config


def test_a_step_window_too_short_for_the_response_names_step_duration(tmp_path, capsys):
    # 1 rad/s saturates the motor: the response has not reached 90 % within 50 ms.
    out = tmp_path / "out"
    text = "[simulation]\nstep_rate = 1.0\nstep_duration = 0.05\n"
    started = time.monotonic()
    code, _, err = run(["reproduce", "--config", toml(tmp_path, text), "--out", str(out), "--duration", "60"], capsys)
    assert code == 2
    line = one_error(err)
    assert line.startswith("gimbalstab: error: simulation.step_duration: the step response has not risen")
    assert "lengthen simulation.step_duration" in line
    assert list(out.iterdir()) == []  # nothing written
    assert time.monotonic() - started < 30.0  # the 60 s runs were not started


def test_the_fig8_row_follows_step_rate(tmp_path, capsys):
    text = "[simulation]\nstep_rate = -0.02\n"
    code, out, _ = run(
        ["reproduce", "--config", toml(tmp_path, text), "--out", str(tmp_path / "o"), "--duration", "1"], capsys
    )
    assert code == 0
    row = next(line for line in out.splitlines() if line.startswith("Fig. 8"))
    assert "step to -0.02 rad/s" in row and "0.05" not in row
    assert "holds" in row  # a measured response: the LQG follows a small negative step too


CANNOT = "the paper's LQG cannot be designed for this plant"


@pytest.mark.parametrize(
    ("text", "start", "advice"),
    [
        ("[gimbal]\nmode_damping = 0.0\n", f"gimbal.modes[0].damping: {CANNOT}", "give the mode its measured damping ratio"),
        ("[gimbal]\ninertia = 1e12\n", f"gimbal.inertia: {CANNOT}", "use a smaller gimbal.inertia"),
        # At a period of 1 ns one sample of u barely moves the LOS rate: the preset's R_u leaves its valid
        # range for this plant. A run short enough to fit in memory at this period (a 20 s one is
        # refused before the design); the simulation keys are not the plant's.
        ("[sampling]\nperiod = 1e-9\n[simulation]\nduration = 1e-3\ndiscard = 1e-4\nstep_duration = 1e-5\n",
         "sampling.period: with sampling.period = 1e-09 (preset 0.0025), the preset's design weights leave their "
         "valid range for this plant: regulator.control_weight: must lie in [1.81e-32, 3.67e-09] (rad/s)^2/V^2",
         "set them for this plant"),
    ],
)
@pytest.mark.parametrize("command", [["design"], ["design", "--delay-aware"], ["simulate"], ["codegen"]])
def test_a_plant_the_lqg_cannot_be_designed_for_names_its_keys(tmp_path, capsys, text, start, advice, command):
    argv = [*command, "--config", toml(tmp_path, text)]
    if command == ["codegen"]:
        argv += ["--out", str(tmp_path / "c")]
    code, _, err = run(argv, capsys)
    assert code == 2
    line = one_error(err)
    assert line.startswith(f"gimbalstab: error: {start}"), line
    assert advice in line
    assert "Riccati" not in line and "eq. (16)" not in line  # no advice meant for a developer
    assert "simulation." not in line


def test_only_the_involved_keys_are_named_when_others_changed_too(tmp_path, capsys):
    text = "[gimbal]\ninertia = 1e12\n[gyro_noise]\npsd = 2e-6\n"
    out = tmp_path / "out"
    code, _, err = run(["reproduce", "--config", toml(tmp_path, text), "--out", str(out)], capsys)
    assert code == 2
    line = one_error(err)
    assert line.startswith("gimbalstab: error: gimbal.inertia: ") and "gyro_noise" not in line
    assert "gimbal.inertia = 1e+12 (preset 7.34)" in line
    assert not out.exists()  # refused before the runs


def test_a_design_error_without_a_known_state_names_the_changed_keys():
    from gimbalstab.cli.advice import explain_design_error
    from gimbalstab.errors import DesignError
    from tests.conftest import quiet_scenario

    s = quiet_scenario(regulator={"control_weight": 1e-3})
    err = explain_design_error(s, DesignError("LQR on x1..x3: the Riccati solver failed (singular)"))
    assert err.key == "regulator.control_weight"
    assert "(LQR on x1..x3 has no stabilising solution) with regulator.control_weight = 0.001" in err.message
    assert "move the keys back towards the preset" in err.message


def test_the_preset_itself_has_no_changed_keys():
    from gimbalstab.cli.advice import changed_keys
    from tests.conftest import quiet_scenario

    assert changed_keys(quiet_scenario()) == {}
    assert changed_keys(quiet_scenario(estimator={"friction_time_constant": 0.5})) == {
        "estimator.friction_time_constant": (0.5, float("inf"))
    }


@pytest.mark.parametrize("seeds", ["-3", "1001"])
def test_tune_test_seeds_outside_the_bound_is_refused(tmp_path, capsys, seeds):
    out = tmp_path / "pi.toml"
    code, _, err = run(["tune", "--test-seeds", seeds, "--out", str(out)], capsys)
    assert code == 2
    assert one_error(err) == f"gimbalstab: error: --test-seeds: must lie in [0, 1000] (0 skips the evaluation), found {seeds}"
    assert not out.exists()


OPTION_ERRORS = [
    (["tradeoff", "--gm", "-5"], "--gm", "must be a non-empty list of numbers >= 0 dB"),
    (["tradeoff", "--gm", ","], "--gm", "must be a non-empty list"),
    (["tradeoff", "--pm", "1000"], "--pm", "must lie in [0, 180) deg"),
    (["tradeoff", "--delays", ","], "--delays", "need at least one delay"),
    (["tradeoff", "--test-duration", "0.2"], "--test-duration", "must be longer than simulation.discard = 0.5 s, found 0.2"),
    (["tradeoff", "--test-duration", "nan"], "--test-duration", "must be a finite number"),
    (["tune", "--test-duration", "-1"], "--test-duration", "must be > 0, found -1.0"),
    (["tune", "--train-duration", "0.5"], "--train-duration", "must be longer than simulation.discard = 0.5 s, found 0.5"),
    (["tune", "--min-gm", "-1"], "--min-gm", "must be a finite number >= 0 dB"),
    (["tune", "--kp-grid", "x"], "--kp-grid", "must be comma-separated numbers"),
    (["tune", "--train-seed", "101"], "--train-seed", "is among the test seeds"),
    (["design", "--delay-aware", "--ltr", "-1"], "--ltr", "must be >= 0 and finite, found -1.0"),
    (["design", "--delay-aware", "--ltr", "1e30"], "--ltr", "must lie in [0, 9.13e+07] (in-oz)^2/Hz for this plant"),
    (["design", "--ltr", "1"], "--ltr", "loop-transfer recovery needs --delay-aware"),
]


@pytest.mark.parametrize(("argv", "option", "message"), OPTION_ERRORS, ids=[" ".join(a) for a, _, _ in OPTION_ERRORS])
def test_option_errors_name_the_option_before_the_work_starts(tmp_path, capsys, argv, option, message):
    out = tmp_path / "out"
    if argv[0] != "design":
        argv = [*argv, "--out", str(out / "pi.toml") if argv[0] == "tune" else str(out)]
    started = time.monotonic()
    code, _, err = run(argv, capsys)
    assert code == 2
    line = one_error(err)
    assert line.startswith(f"gimbalstab: error: {option}: "), line
    assert message in line
    assert not out.exists()  # nothing made, nothing run
    assert time.monotonic() - started < 10.0


@pytest.mark.parametrize(("argv", "message"), [
    (["design", "--delay-aware", "--ltr", "1e30"],
     "--ltr: must lie in [0, 9.13e+07] (in-oz)^2/Hz for this plant with estimator.process_noise_psd = 250 (in-oz)^2/s "
     "and measurement_noise_psd = 5e-07 V^2/Hz, found 1e+30: "),
    (["design", "--config", "{regulator}"], "regulator.control_weight: must lie in [1.15e-17, 2.33e+06] (rad/s)^2/V^2 for this plant"),
])
def test_an_absurd_weight_is_refused_by_its_range_before_any_riccati_solve(tmp_path, capsys, monkeypatch, argv, message):
    # On the development machine --ltr 1e30 once failed in the solver (exit 2) and designed on another
    # CPU (exit 0); the range is checked first, on every machine.
    import scipy.linalg

    def no_solver(*args, **kwargs):
        raise AssertionError("the Riccati solver ran")

    monkeypatch.setattr(scipy.linalg, "solve_discrete_are", no_solver)
    argv = [a.replace("{regulator}", toml(tmp_path, "[regulator]\ncontrol_weight = 1e20\n")) for a in argv]
    code, _, err = run(argv, capsys)
    assert code == 2
    assert one_error(err).startswith(f"gimbalstab: error: {message}"), err


@pytest.mark.parametrize(
    "command",
    [["reproduce"], ["simulate"], ["codegen"], ["compare"], ["tune"], ["tradeoff"], ["study", "friction"], ["sweep", "x.toml"]],
)
def test_an_empty_out_is_refused_instead_of_writing_into_the_working_directory(tmp_path, capsys, monkeypatch, command):
    monkeypatch.chdir(tmp_path)
    code, _, err = run([*command, "--out", ""], capsys)
    assert code == 2
    assert one_error(err) == "gimbalstab: error: Invalid value for '--out': must be a path, found ''"
    assert list(tmp_path.iterdir()) == []


def _strict_json(text: str):
    import json

    def refuse(token: str):
        raise AssertionError(f"not JSON: bare {token}")

    return json.loads(text, parse_constant=refuse)


def test_metrics_json_writes_a_nan_as_null(tmp_path, capsys):
    # Without friction the friction estimate's correlation with it is undefined (NaN).
    out = tmp_path / "out"
    config = toml(tmp_path, "[friction]\ncoulomb_torque = 0.0\n")
    code, stdout, _ = run(["simulate", "--config", config, "--duration", "1", "--out", str(out)], capsys)
    assert code == 0
    assert "friction_estimate_correlation  nan" in stdout
    metrics = _strict_json((out / "metrics.json").read_text(encoding="utf-8"))
    assert metrics["friction_estimate_correlation"] is None
    assert metrics["friction_estimate_rms_error"] > 0.0


def test_every_json_writer_is_strict():
    from gimbalstab.report.jsonio import dumps_json

    doc = {"nan": float("nan"), "inf": float("inf"), "rows": [(1.0, float("-inf"))], "ok": 2.5}
    assert _strict_json(dumps_json(doc)) == {"nan": None, "inf": "inf", "rows": [[1.0, "-inf"]], "ok": 2.5}


def test_compare_tested_with_an_unstable_pi_warns_and_tabulates_instead_of_crashing(tmp_path, capsys):
    out = tmp_path / "out"
    design = toml(tmp_path, UNSTABLE_PI, name="unstable_pi.toml")
    code, _, err = run(["compare", "--design", design, "--duration", "1", "--out", str(out)], capsys)
    assert code == 2 and "--design: the pi-notch design's linear loop is unstable" in err and not out.exists()
    code, stdout, err = run(["compare", "--design", design, "--other-plant", "--duration", "1", "--out", str(out)], capsys)
    assert code == 0 and "Traceback" not in err
    warned = [line for line in err.splitlines() if "PI + notch loop is unstable" in line]
    assert len(warned) == 1 and warned[0].startswith("gimbalstab: warning: ")
    row = next(line for line in stdout.splitlines() if line.startswith("delay margin (ms)"))
    assert row.split()[-2:] == ["unstable", "-"]
    summary = _strict_json((out / "compare.json").read_text(encoding="utf-8"))
    assert summary["pi_notch"]["margins"]["stable"] is False and summary["lqg"]["margins"]["stable"] is True


def test_changed_keys_flattens_an_array_of_tables():
    from gimbalstab.cli.advice import _flat

    doc = {"gimbal": {"inertia": 7.34, "modes": [{"damping": 0.0, "frequency_hz": 166.0}]}, "x": [1.0, 2.0]}
    assert _flat(doc) == {
        "gimbal.inertia": 7.34, "gimbal.modes[0].damping": 0.0, "gimbal.modes[0].frequency_hz": 166.0, "x": [1.0, 2.0]
    }


MORE_OPTION_ERRORS = [
    (["tune", "--train-seed", "-1"], "--train-seed", "must be >= 0, found -1"),
    (["tune", "--notch", "-5"], "--notch", "each must lie in (0, 200) Hz"),
    (["tune", "--notch", "166,500"], "--notch", "found 500.0"),
    (["codegen", "--name", "x" * 300], "--name", "is 300 characters long; at most 25"),
]


@pytest.mark.parametrize(("argv", "option", "message"), MORE_OPTION_ERRORS, ids=[a[0] + " " + a[1] for a, _, _ in MORE_OPTION_ERRORS])
def test_more_option_errors_name_the_option(tmp_path, capsys, argv, option, message):
    out = tmp_path / "out"
    code, _, err = run([*argv, "--out", str(out / "pi.toml") if argv[0] == "tune" else str(out)], capsys)
    assert code == 2
    line = one_error(err)
    assert line.startswith(f"gimbalstab: error: {option}: ") and message in line, line
    assert not out.exists()


@pytest.mark.parametrize("runner, keep", [("run_simulation", True), ("metrics_only_summary", False)])
def test_running_out_of_memory_is_one_line(monkeypatch, capsys, tmp_path, runner, keep):
    import gimbalstab.cli.commands as commands

    def exhausted(*args, **kwargs):
        raise MemoryError

    monkeypatch.setattr(commands, runner, exhausted)  # with --out the signals are kept; without, the metrics only
    code, _, err = run(["simulate", "--duration", "1"] + (["--out", str(tmp_path / "o")] if keep else []), capsys)
    assert code == 2
    assert one_error(err).startswith("gimbalstab: error: not enough memory for this run; shorten it")
    assert not (tmp_path / "o").exists() or not any((tmp_path / "o").iterdir())  # nothing half-written


def test_a_friction_limit_cycle_is_flagged_saturated_and_never_wins_the_study(tmp_path, capsys):
    # Friction x100 (T_o = 447 in-oz): the LQG sits at +-10 V in a +-4 rad/s limit cycle.
    # It does not diverge, and its rms is a little below no control's.
    config = toml(tmp_path, "[friction]\ncoulomb_torque = 447.0\n")
    out = tmp_path / "sim"
    code, _, _ = run(["simulate", "--config", config, "--duration", "3", "--out", str(out)], capsys)
    assert code == 0
    metrics = _strict_json((out / "metrics.json").read_text(encoding="utf-8"))
    assert metrics["saturated"] is True and metrics["diverged"] is False
    assert metrics["saturation_fraction"] > 0.9 and metrics["los_rate_peak"] > 1.0

    study = tmp_path / "study"
    argv = ["study", "friction", "--config", config, "--laws", "coulomb", "--duration", "3", "--out", str(study)]
    code, stdout, _ = run(argv, capsys)
    assert code == 0
    row = _strict_json((study / "study.json").read_text(encoding="utf-8"))["laws"][0]
    assert row["none_over_lqg"] > 1.0  # by the rms alone the LQG would "beat" no control
    assert row["lqg"]["saturated"] is True and row["lqg_beats_none"] is False
    assert "(saturated 100%)" in stdout


def test_the_brassboard_lqg_is_not_flagged_saturated(tmp_path, capsys):
    out = tmp_path / "sim"
    code, _, _ = run(["simulate", "--duration", "2", "--out", str(out)], capsys)
    assert code == 0
    metrics = _strict_json((out / "metrics.json").read_text(encoding="utf-8"))
    assert metrics["saturated"] is False and metrics["saturation_fraction"] < 0.01
