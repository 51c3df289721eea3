"""The generated C through the simulator's faults: the z the Python controller saw, fed to the C.

Each standard fault (docs/faults.md) runs in the Python closed loop; the faulted z and cmd
sequence that the Python controller stepped on is then fed to the C, compiled -Werror as
a shared library and as the sanitized (ASan + UBSan) driver. u and the fault bits must
agree sample for sample. Then the C itself closes the loop (``gimbalstab.codegen.sil``),
and ``gimbalstab faults`` prints the table from both.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from gimbalstab.codegen.sil import compiled_controller
from gimbalstab.controllers import FixedGainController
from gimbalstab.design import FixedGainForm
from gimbalstab.model.faults import Fault
from gimbalstab.params import Scenario
from gimbalstab.report.faults import Recorder, standard_faults
from gimbalstab.sim import sampled_plant, simulate
from tests._helpers import error_lines, run_cli
from tests.codegen._sil import Built, run_driver, sample_lines

START, WINDOW, DURATION, SEED = 0.6, 0.02, 1.2, 3
# u to 1e-9 of u_max: the LQG form's A_c reaches 1.3e5, so the state update's rounding grows to about
# 1e-10 V over a faulted run (a fault handled differently would differ by tenths of a volt).
ATOL = 1e-9
FAULTS = standard_faults(start=START, window=WINDOW, period=0.0025)


@pytest.fixture(scope="module")
def python_runs(kind: str, forms: dict[str, FixedGainForm], brassboard_scenario: Scenario):  # type: ignore[no-untyped-def]
    plant = sampled_plant(brassboard_scenario)
    out = {}
    for fault in FAULTS:
        rec = Recorder(FixedGainController(forms[kind]))
        res = simulate(plant, rec, duration=DURATION, rng=np.random.default_rng(SEED), faults=(fault,))
        out[fault] = (res, rec)
    return out


def test_the_c_gives_the_python_u_and_flags_on_every_faulted_sequence(python_runs, double_build: Built) -> None:  # type: ignore[no-untyped-def]
    c = double_build.controller()
    for fault, (res, rec) in python_runs.items():
        c.reset()
        before = c.n_faults
        u, bits = [], []
        for z, cmd in zip(res.measurement, res.command):
            u.append(c.step(float(z), float(cmd)))
            bits.append(c.fault)
        scale = double_build.form.saturation
        assert np.all(np.isfinite(u)), fault
        np.testing.assert_allclose(u, rec.u, rtol=0, atol=ATOL * scale, err_msg=str(fault))
        assert bits == rec.bits, fault
        assert c.n_faults - before == rec.inner.n_faults, fault


def test_the_sanitized_driver_runs_the_same_sequences(python_runs, sanitized_driver: Path) -> None:  # type: ignore[no-untyped-def]
    lines: list[str] = []
    for res, _ in python_runs.values():
        lines += ["reset", *sample_lines(res.measurement, res.command)]
    u, bits, count = run_driver(sanitized_driver, lines)
    want_u = np.concatenate([rec.u for _, rec in python_runs.values()])
    want_bits = np.concatenate([rec.bits for _, rec in python_runs.values()])
    want_count = np.cumsum([rec.inner.n_faults for _, rec in python_runs.values()])  # n_faults survives reset
    ends = np.cumsum([len(rec.u) for _, rec in python_runs.values()]) - 1
    np.testing.assert_allclose(u, want_u, rtol=0, atol=ATOL * 10.0)
    assert np.array_equal(bits, want_bits) and np.array_equal(count[ends], want_count)


def test_the_c_closes_the_loop_as_the_python_does(kind: str, forms: dict[str, FixedGainForm],
                                                  brassboard_scenario: Scenario) -> None:
    plant = sampled_plant(brassboard_scenario)
    fault = (Fault(kind="nan", start=START, end=START + WINDOW),)
    runs = []
    for ctrl in (FixedGainController(forms[kind]), compiled_controller(forms[kind])):
        rec = Recorder(ctrl)
        runs.append((simulate(plant, rec, duration=1.0, rng=np.random.default_rng(SEED), faults=fault), rec))
    (py, py_rec), (c, c_rec) = runs
    peak = float(np.max(np.abs(py.los_rate)))
    np.testing.assert_allclose(c.los_rate, py.los_rate, rtol=0, atol=1e-9 * peak)
    assert c_rec.bits == py_rec.bits and c_rec.inner.n_faults == py_rec.inner.n_faults == 8


def test_cli_prints_the_table_from_python_and_c(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    config = tmp_path / "faults.toml"
    config.write_text('[[faults]]\nkind = "nan"\nstart = 0.6\nend = 0.62\n', encoding="utf-8")
    out_json = tmp_path / "rows.json"
    code, out, err = run_cli(["faults", "--config", str(config), "--duration", "1.2", "--out", str(out_json)], capsys)
    assert code == 0 and error_lines(err) == []
    rows = [line for line in out.splitlines() if line.startswith("| nan")]
    assert [r.split(" | ")[1] for r in rows] == ["LQG", "PI + notch"]
    for row in rows:
        cells = row.split(" | ")
        assert cells[2] == "input" and cells[3] == "8" and cells[-1] == "yes |"
        assert " / " not in row  # Python and C agree on every figure
    assert out_json.exists()


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--window", "0"], r"^gimbalstab: error: --window: must be a finite number > 0 s"),
        (["--start", "nan"], r"^gimbalstab: error: --start: must be a finite number >= 0 s"),
        (["--duration", "1.2"], r"^gimbalstab: error: --duration: must reach 0.5 s past the last fault's end"),
        (["--window", "0.0001", "--start", "1.0001"], r"^gimbalstab: error: --start, --window: the window"),
    ],
)
def test_cli_refuses_bad_options_in_one_line(argv: list[str], message: str, capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = run_cli(["faults", "--no-c", *argv], capsys)
    lines = error_lines(err)
    assert code == 2 and len(lines) == 1
    assert re.match(message, lines[0]), lines


def test_cli_without_a_compiler_says_so_before_the_runs(monkeypatch: pytest.MonkeyPatch,
                                                       capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.setenv("CC", "/nonexistent/cc")
    code, out, err = run_cli(["faults"], capsys)
    assert code == 2 and out == ""
    assert error_lines(err) == ["gimbalstab: error: cannot run the C compiler /nonexistent/cc: FileNotFoundError"]
