"""[gimbal.lti] from the command line: the brassboard's transfer function designs and simulates as the preset,
and every bad LTI table is one line and exit 2."""

from __future__ import annotations

import json
from pathlib import Path

import control
import numpy as np
import pytest

from gimbalstab.config.dump import dumps_toml
from tests._helpers import error_lines, load, run_cli as run

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "lti_plant.toml"
SS = "[gimbal.lti]\nA = [[0.0, 0.0], [0.0, -3.0]]\nB = [[1.0], [1.0]]\nC = [[1.0, 1.0], [1.0, 0.0]]\n"


def brassboard_lti(tmp_path: Path) -> Path:
    """A config whose [gimbal.lti] is the preset's torque-to-rate path, built by python-control."""
    s, ref = control.tf("s"), load()
    (m,) = ref.gimbal.modes
    g = 1 / (ref.gimbal.inertia * s) + m.modal_gain * s / (s**2 + 2 * m.damping * m.frequency * s + m.frequency**2)
    lti = {"num": [float(c) for c in g.num[0][0]], "den": [float(c) for c in g.den[0][0]]}
    cfg = tmp_path / "lti.toml"
    cfg.write_text(dumps_toml({"gimbal": {"lti": lti}}), encoding="utf-8")
    return cfg


def _invariant(d: dict) -> np.ndarray:
    """The LOS-rate, gyro and friction entries of K and G, and the command gain (the same states in both)."""
    keep = [i for i, n in enumerate(d["states"]) if not n.startswith(("mode_", "lti_"))]
    return np.concatenate([np.asarray(d["K"])[keep], np.asarray(d["G"])[keep], [d["command_gain"]]])


@pytest.mark.parametrize("config", ["built", "example"])
def test_design_and_simulate_on_the_brassboards_transfer_function_match_the_preset(tmp_path, capsys, config) -> None:
    cfg = brassboard_lti(tmp_path) if config == "built" else EXAMPLE
    code, out, _ = run(["design", "--config", str(cfg), "--json"], capsys)
    assert code == 0
    code, ref_out, _ = run(["design", "--json"], capsys)
    assert code == 0
    d, ref = json.loads(out), json.loads(ref_out)
    assert d["states"][1] == "lti_1" and ref["states"][1] == "mode_1_p"
    np.testing.assert_allclose(_invariant(d), _invariant(ref), rtol=1e-8)
    assert d["margins"]["stable"] is True

    metrics = {}
    for name, argv in (("lti", ["--config", str(cfg)]), ("preset", [])):
        code, _, err = run(["simulate", *argv, "--duration", "2", "--out", str(tmp_path / name)], capsys)
        assert code == 0, err
        metrics[name] = json.loads((tmp_path / name / "metrics.json").read_text(encoding="utf-8"))
    for key in ("los_rate_rms", "los_rate_peak", "control_rms", "friction_estimate_rms_error"):
        assert metrics["lti"][key] == pytest.approx(metrics["preset"][key], rel=1e-9), key


@pytest.mark.parametrize(
    "toml, message",
    [
        (SS.replace("B = [[1.0], [1.0]]", "B = [[1.0, 0.5], [1.0, 0.0]]"),
         "gimbal.lti.B: must have one column, the torque input (a SISO plant), found 2 columns"),
        ("[gimbal.lti]\nnum = [[1.0], [2.0]]\nden = [7.34, 0.0]\n",
         "gimbal.lti.num: must be a flat array of coefficients, highest power of s first: a transfer function here is SISO"),
        ("[gimbal.lti]\nnum = [1.0, 0.0, 0.0]\nden = [7.34, 0.0]\n",
         "gimbal.lti.num: has degree 2 above den's degree 1: the model is not proper"),
        ("[gimbal.lti]\nnum = [1.0, 0.0]\nden = [7.34, 0.0]\n",
         "gimbal.lti.num: has degree 1, den's degree: the model is proper but not strictly proper"),
        (SS + "D = [[0.0], [0.5]]\noutputs = [\"los\", \"bearing\"]\nlos_output = \"los\"\n",
         "gimbal.lti.D: must be zero: the model must be strictly proper"),
        (SS + "outputs = [\"los\", \"bearing\"]\nlos_output = \"nope\"\n",
         "gimbal.lti.los_output: no output named 'nope'; the model's outputs are los, bearing"),
        (SS + "outputs = [\"los\", \"bearing\"]\nlos_output = \"los\"\nbearing_output = \"rigid\"\n",
         "gimbal.lti.bearing_output: no output named 'rigid'; the model's outputs are los, bearing"),
        (SS, "gimbal.lti.los_output: must name the LOS-rate output, one of y0, y1"),
        ("[gimbal.lti]\nnum = [1.0]\nden = [1.0, 3.0]\n", "gimbal.lti.den: needs exactly one pole at s = 0, the rigid body"),
        ("[gimbal.lti]\nnum = [1.0, nan]\nden = [7.34, 0.0]\n", "gimbal.lti.num: must hold finite numbers, found [1.0, nan]"),
        (SS.replace("-3.0", "inf"), "gimbal.lti.A: must hold finite numbers, found [0.0, inf]"),
        ("[gimbal.lti]\nnum = [1.0]\nden = [7.34, 0.0]\n[[gimbal.modes]]\nfrequency_hz = 166.0\ndamping = 0.01\n"
         "modal_gain = -0.16\n",
         "gimbal.lti: give the plant as [gimbal.lti] or as gimbal.inertia and [[gimbal.modes]], not both; "
         "found gimbal.modes too"),
        ("[gimbal]\ninertia = 7.0\n[gimbal.lti]\nnum = [1.0]\nden = [7.34, 0.0]\n",
         "gimbal.lti: give the plant as [gimbal.lti] or as gimbal.inertia and [[gimbal.modes]], not both; "
         "found gimbal.inertia too"),
        ("[gimbal.lti]\nnum = [1.0]\nden = [7.34, 0.0]\ninertia = 7.0\n", "gimbal.lti.inertia: unknown key"),
        ("[gimbal]\nlti = 3\n", "gimbal.lti: must be a table, found 3"),
        ("[gimbal.lti]\nfile = \"nowhere.json\"\n", "gimbal.lti.file: file not found: "),
        ("[gimbal.lti]\nnum = [1.0]\nden = [7.34, 0.0]\n[friction]\nrelative_rate = \"bearing\"\n",
         "friction.relative_rate: needs a bearing-rate output of the LTI model"),
        ("[sampling]\nperiod = 0.0025\n[gimbal.lti]\nnum = [0.0, 1.0, 0.0, 7.0e6]\nden = [1.0, 50.0, 7.0e6, 0.0]\n",
         "sampling.period: Nyquist frequency 200 Hz is below the mode gimbal.lti (its mode 0) = 421.1 Hz"),
    ],
)
def test_bad_lti_tables_give_one_line_and_exit_2(tmp_path, capsys, toml: str, message: str) -> None:
    cfg = tmp_path / "bad.toml"
    cfg.write_text(toml, encoding="utf-8")
    for argv in (["design", "--config", str(cfg)], ["simulate", "--config", str(cfg), "--duration", "2"]):
        code, out, err = run(argv, capsys)
        lines = error_lines(err)
        assert code == 2 and out == "" and len(lines) == 1, err
        assert lines[0].startswith("gimbalstab: error: ") and message in lines[0], lines[0]


def test_sweeping_a_mode_of_an_lti_plant_and_selftune_on_it_give_one_line_and_exit_2(tmp_path, capsys) -> None:
    spec = tmp_path / "spec.toml"
    spec.write_text(f'samples = 2\n[scenario]\nconfig = {str(EXAMPLE)!r}\n[parameters."gimbal.modes[0].frequency_hz"]\n'
                    'distribution = "tolerance"\npercent = 5.0\n', encoding="utf-8")
    cases = [
        (["sweep", str(spec), "--out", str(tmp_path / "sweep"), "--serial"],
         'parameters."gimbal.modes[0].frequency_hz": cannot vary \'gimbal.modes[0].frequency_hz\': the plant is given '
         "as [gimbal.lti]"),
        (["selftune", "--config", str(EXAMPLE), "--out", str(tmp_path / "st")],
         "gimbal.lti: self-tuning schedules designs over a mode's frequency"),
        (["selftune", "--config", str(EXAMPLE), "--drift", "--out", str(tmp_path / "st")],
         "gimbal.lti: self-tuning schedules designs over a mode's frequency"),
    ]
    for argv, message in cases:
        code, out, err = run(argv, capsys)
        lines = error_lines(err)
        assert code == 2 and len(lines) == 1, err
        assert lines[0].startswith("gimbalstab: error: ") and message in lines[0], lines[0]
        assert not (tmp_path / "sweep").exists() and not (tmp_path / "st").exists()
