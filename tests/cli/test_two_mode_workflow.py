"""The two-mode gimbal of examples/two_mode.toml through every command: design, reproduce, tune,
compare, sweep and codegen, with the generated C held to the Python controller."""

from __future__ import annotations

import json

import numpy as np
import pyarrow.parquet as pq
import pytest

from gimbalstab.config.designs import load_pi_design
from gimbalstab.controllers import FixedGainController
from gimbalstab.design import design_scenario
from tests._helpers import run_cli as run
from tests._plants import TWO_MODE, two_mode
from tests.codegen._sil import build_shared

SWEEP = f"""
samples = 4
seed = 3
duration = 0.7
controllers = ["lqg", "pi-notch"]
pi_notch_design = "pi.toml"

[scenario]
config = "{TWO_MODE.as_posix()}"

[parameters."gimbal.modes[1].frequency_hz"]
distribution = "uniform"
low = 380.0
high = 440.0
"""


@pytest.fixture(scope="module")
def tuned(tmp_path_factory: pytest.TempPathFactory) -> object:
    folder = tmp_path_factory.mktemp("two_mode")
    pi = folder / "pi.toml"
    code = _main(["tune", "--config", str(TWO_MODE), "--out", str(pi), "--test-seeds", "1", "--test-duration", "1",
                  "--train-duration", "1", "--kp-grid", "2,3.5", "--corner-grid", "8,18", "--radius-grid", "0.9,0.99"])
    assert code == 0
    return folder


def _main(argv: list[str]) -> int:
    from gimbalstab.cli import main

    try:
        main(argv)
    except SystemExit as exc:
        return int(exc.code or 0)
    return 0


def test_tune_notches_both_modes(tuned) -> None:
    spec = load_pi_design(tuned / "pi.toml")
    assert [n.frequency_hz for n in spec.notches] == [166.0, 420.0] and spec.period == 0.001


def test_reproduce_and_compare(tuned, capsys) -> None:
    code, out, _ = run(["reproduce", "--config", str(TWO_MODE), "--out", str(tuned / "rep"), "--duration", "3"], capsys)
    assert code == 0
    s = json.loads((tuned / "rep" / "summary.json").read_text())
    assert s["improvement_rms"] > 30 and s["lqg"]["los_rate_rms"] < 2e-3  # far better than no control
    code, out, _ = run(["compare", "--config", str(TWO_MODE), "--design", str(tuned / "pi.toml"),
                        "--out", str(tuned / "cmp"), "--duration", "2"], capsys)
    assert code == 0
    c = json.loads((tuned / "cmp" / "compare.json").read_text())
    bands = [tuple(b["band_hz"]) for b in c["bands"]]
    assert bands[-1][1] == 500.0 and any(lo < 420.0 < hi for lo, hi in bands)  # a band at the second mode
    assert c["lqg"]["margins"]["stable"] and c["pi_notch"]["margins"]["stable"]


def test_sweep_varies_the_second_mode(tuned, capsys) -> None:
    (tuned / "spec.toml").write_text(SWEEP, encoding="utf-8")
    code, _, err = run(["sweep", str(tuned / "spec.toml"), "--out", str(tuned / "sweep"), "--serial", "--no-figures"],
                       capsys)
    assert code == 0, err
    table = pq.read_table(tuned / "sweep" / "results.parquet")
    f2 = np.array(table.column("gimbal.modes[1].frequency_hz").to_pylist())
    assert len(f2) == 8 and np.all((380.0 <= f2) & (f2 < 440.0)) and len(set(f2)) == 4


@pytest.mark.parametrize("controller", ["lqg", "pi-notch"])
def test_codegen_c_equals_python(tuned, capsys, controller: str) -> None:
    out = tuned / f"c_{controller}"
    argv = ["codegen", "--config", str(TWO_MODE), "--controller", controller, "--out", str(out)]
    if controller == "pi-notch":
        argv += ["--design", str(tuned / "pi.toml")]
    code, _, err = run(argv, capsys)
    assert code == 0, err
    s = two_mode()
    form = design_scenario(s).controller() if controller == "lqg" else load_pi_design(tuned / "pi.toml").controller()
    name = "gs_two_" + controller.replace("-", "_")
    c = build_shared(form, tuned / f"lib_{controller}", name=name, real="double").controller()
    py = FixedGainController(form)
    rng = np.random.default_rng(8)
    amp = 1e-2 if controller == "lqg" else 2.0
    for k in range(2000):
        z, cmd = amp * rng.standard_normal(), (0.4365 if k > 1000 else 0.0)
        u_c, u_py = c.step(z, cmd), py.step(z, cmd)
        assert abs(u_c - u_py) <= 1e-12 * (abs(u_py) + form.saturation)
    header = next(out.glob("*.h")).read_text()
    assert str(form.order) in header  # the two-mode LQG is of order 8, the PI + notch of order 5
    assert form.order == (8 if controller == "lqg" else 5)

