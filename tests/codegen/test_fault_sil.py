"""The generated C through the simulator's faults: the z the Python controller saw, fed to the C.

Each standard fault (docs/faults.md) runs in the Python closed loop; the faulted z and cmd
sequence that the Python controller stepped on is then fed to the C, compiled -Werror as
a shared library and as the sanitized (ASan + UBSan) driver. u and the fault bits must
agree sample for sample, and so do the fault and outage counts. The held dropout and the
stuck gyro also run over 50 and 200 ms, long enough for an input outage: the safe output,
then the restart from a zero state when z is back in its span. A replayed sequence is
cut at 1.2 s: the LQG's A_c has a spectral radius of 1.025, so the open-loop replay
amplifies rounding past 1e-8 V after about 1.7 s. The C also closes the loop itself
(``gimbalstab.codegen.sil``), through the long faults until the loop has re-acquired; in the loop
the rounding stays at 1e-12 V. Then closes the loop (``gimbalstab.codegen.sil``),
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
#: The faults of the README's longer tables that can cause an input outage.
LONG = tuple(Fault(kind=kind, start=START, end=START + w, **kw)  # type: ignore[arg-type]
             for w in (0.05, 0.2) for kind, kw in (("dropout", {"hold": True}), ("stuck", {"value": 2.0})))
LONG_DURATION = 2.5  # s: every LONG fault has re-acquired by then, with 0.5 s to spare
FAULTS = standard_faults(start=START, window=WINDOW, period=0.0025) + LONG


@pytest.fixture(scope="module")
def python_runs(kind: str, forms: dict[str, FixedGainForm], brassboard_scenario: Scenario):  # type: ignore[no-untyped-def]
    plant = sampled_plant(brassboard_scenario)
    out = {}
    for fault in FAULTS:
        rec = Recorder(FixedGainController(forms[kind]))
        res = simulate(plant, rec, duration=DURATION, rng=np.random.default_rng(SEED), faults=(fault,))
        out[fault] = (res, rec)
    return out


def outages_of(z: np.ndarray, limit: int) -> int:
    """Runs of at least ``limit`` samples in a row outside the default +-10 V span of z (or NaN)."""
    runs, n = 0, 0
    for rejected in ~(np.abs(z) <= 10.0):
        n = n + 1 if rejected else 0
        runs += n == limit
    return runs


@pytest.mark.parametrize("fault", LONG, ids=lambda f: f.describe())
def test_the_c_closes_the_loop_through_a_long_fault_as_the_python_does(
    fault: Fault, kind: str, forms: dict[str, FixedGainForm], brassboard_scenario: Scenario
) -> None:
    plant = sampled_plant(brassboard_scenario)
    runs = []
    for ctrl in (FixedGainController(forms[kind]), compiled_controller(forms[kind])):
        rec = Recorder(ctrl)
        res = simulate(plant, rec, duration=LONG_DURATION, rng=np.random.default_rng(SEED), faults=(fault,))
        runs.append((res, rec))
    (py, py_rec), (c, c_rec) = runs
    np.testing.assert_allclose(c.los_rate, py.los_rate, rtol=0, atol=1e-9 * float(np.max(np.abs(py.los_rate))))
    np.testing.assert_allclose(c_rec.u, py_rec.u, rtol=0, atol=ATOL * forms[kind].saturation)
    assert c_rec.bits == py_rec.bits
    py_ctrl, c_ctrl = py_rec.inner, c_rec.inner
    assert (c_ctrl.n_faults, c_ctrl.n_outages, c_ctrl.outage) == (py_ctrl.n_faults, py_ctrl.n_outages, py_ctrl.outage)
    assert py_ctrl.n_outages == outages_of(py.measurement, py_ctrl.faults.input_fault_limit)
    assert np.abs(py.measurement[-1]) <= 10.0 and py_ctrl.outage == 0  # z back in its span: re-acquired


def test_the_c_gives_the_python_u_and_flags_on_every_faulted_sequence(python_runs, double_build: Built) -> None:  # type: ignore[no-untyped-def]
    c = double_build.controller()
    for fault, (res, rec) in python_runs.items():
        c.reset()
        before, outages_before = c.n_faults, c.n_outages
        u, bits = [], []
        for z, cmd in zip(res.measurement, res.command):
            u.append(c.step(float(z), float(cmd)))
            bits.append(c.fault)
        scale = double_build.form.saturation
        assert np.all(np.isfinite(u)), fault
        np.testing.assert_allclose(u, rec.u, rtol=0, atol=ATOL * scale, err_msg=str(fault))
        assert bits == rec.bits, fault
        assert c.n_faults - before == rec.inner.n_faults, fault
        assert c.n_outages - outages_before == rec.inner.n_outages and c.outage == rec.inner.outage, fault


def test_the_sanitized_driver_runs_the_same_sequences(python_runs, sanitized_driver: Path) -> None:  # type: ignore[no-untyped-def]
    lines: list[str] = []
    for res, _ in python_runs.values():
        lines += ["reset", *sample_lines(res.measurement, res.command)]
    u, bits, count, outages = run_driver(sanitized_driver, lines)
    want_u = np.concatenate([rec.u for _, rec in python_runs.values()])
    want_bits = np.concatenate([rec.bits for _, rec in python_runs.values()])
    want_count = np.cumsum([rec.inner.n_faults for _, rec in python_runs.values()])  # n_faults survives reset
    want_outages = np.cumsum([rec.inner.n_outages for _, rec in python_runs.values()])  # so does n_outages
    ends = np.cumsum([len(rec.u) for _, rec in python_runs.values()]) - 1
    np.testing.assert_allclose(u, want_u, rtol=0, atol=ATOL * 10.0)
    assert np.array_equal(bits, want_bits) and np.array_equal(count[ends], want_count)
    assert np.array_equal(outages[ends], want_outages) and want_outages[-1] > 0  # outages and restarts replayed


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
        # 8 rejected samples in a row pass the default input-fault limit of 4: an outage
        assert cells[2] == "input+outage" and cells[3] == "8" and cells[-1] == "yes |"
        assert " / " not in row  # Python and C agree on every figure
    assert out_json.exists()


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--window", "0"], r"^gimbalstab: error: --window: must be a finite number > 0 s"),
        (["--start", "nan"], r"^gimbalstab: error: --start: must be a finite number >= 0 s"),
        (["--duration", "1.2"], r"^gimbalstab: error: --duration: must reach 0.5 s past the last fault's end"),
        (["--window", "0.0001", "--start", "1.0001"], r"^gimbalstab: error: --start, --window: the window"),
        (["--input-fault-limit", "0"], r"^gimbalstab: error: --input-fault-limit: must be an integer number of samples"),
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
