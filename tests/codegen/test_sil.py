"""Software-in-the-loop: the generated C computes what FixedGainController computes.

Tolerances. A double build is held to |u_C - u_Py| <= 1e-12 (|u_Py| + u_max) at every
sample, i.e. 1e-12 relative to the output's full scale. The C sums left to right; NumPy's
BLAS (OpenBLAS, with FMA and blocked sums that depend on the CPU) does not, so the two differ
at the rounding level of the terms of u_lin (about 1e-14 of u_max here), and a purely
per-sample relative test would fail wherever u crosses zero. A float build is held to the
closed-loop LOS-rate rms of the double design, within 1 %, over 20 s. Closed loops run on
the reference (NumPy) loop for both controllers, so that only the controllers differ.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from gimbalstab.analysis import run_metrics
from gimbalstab.controllers import FixedGainController
from gimbalstab.design import FixedGainForm
from gimbalstab.params import Scenario
from gimbalstab.sim import Command, sampled_plant, simulate
from tests.codegen._sil import Built, CController, run_driver, sample_lines

RTOL = 1e-12  # relative, per sample, to |u| + u_max
FLOAT_RMS_RTOL = 0.01
FAULT_INPUT, FAULT_STATE = 1, 2
# z amplitudes (V) that drive each controller, open loop, partly into saturation.
AMPLITUDES = {"lqg": (1e-2, 1e-3, 1e-1), "pi-notch": (1.0, 2.0, 5.0)}


def drive(seed: int, n: int, *, amplitude: float) -> tuple[np.ndarray, np.ndarray]:
    """A random z (V), within the default +-10 V span, and a command (V) with a step at n / 2."""
    rng = np.random.default_rng(seed)
    z = np.clip(amplitude * rng.standard_normal(n), -9.99, 9.99)
    cmd = np.where(np.arange(n) >= n // 2, 0.4365, 0.0) + 0.05 * rng.standard_normal(n)
    return z, cmd


def run_python(form: FixedGainForm, z: np.ndarray, cmd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    ctrl = FixedGainController(form)
    u, x = [], []
    for zk, ck in zip(z, cmd):
        u.append(ctrl.step(float(zk), float(ck)))
        x.append(ctrl.x_c.copy())
    return np.array(u), np.array(x)


def run_c(ctrl: CController, z: np.ndarray, cmd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    u, x = [], []
    for zk, ck in zip(z, cmd):
        u.append(ctrl.step(float(zk), float(ck)))
        x.append(ctrl.x)
    return np.array(u), np.array(x)


def assert_u_equal(u_c: np.ndarray, u_py: np.ndarray, u_max: float) -> None:
    np.testing.assert_allclose(u_c, u_py, rtol=RTOL, atol=RTOL * u_max)


@pytest.mark.parametrize("case", range(3))
def test_double_equals_python_through_saturation(double_build: Built, kind: str, case: int) -> None:
    form = double_build.form
    z, cmd = drive(case, 2000, amplitude=AMPLITUDES[kind][case])
    u_py, x_py = run_python(form, z, cmd)
    ctrl = double_build.controller()
    u_c, x_c = run_c(ctrl, z, cmd)
    saturated = np.abs(u_py) == form.saturation
    assert 0.05 < saturated.mean() < 0.95  # both regimes, and the anti-windup path, are exercised
    assert np.all(np.abs(u_c) <= form.saturation)
    np.testing.assert_array_equal(np.abs(u_c) == form.saturation, saturated)
    assert_u_equal(u_c, u_py, form.saturation)
    scale = np.max(np.abs(x_py), axis=0)
    assert np.all(np.abs(x_c - x_py) <= RTOL * scale)
    assert ctrl.fault == 0 and ctrl.n_faults == 0


def test_double_equals_python_in_closed_loop(double_build: Built, brassboard_scenario: Scenario) -> None:
    plant = sampled_plant(brassboard_scenario)
    command = Command.rate_step(0.05, scale_factor=brassboard_scenario.gyro.scale_factor, start=0.25)
    py, c = (
        simulate(plant, ctrl, duration=1.0, rng=np.random.default_rng(5), command=command, engine="reference")
        for ctrl in (FixedGainController(double_build.form), double_build.controller())
    )
    assert py.diverged_at is None and c.diverged_at is None
    assert np.any(np.abs(py.control) == double_build.form.saturation)  # the step saturates
    assert_u_equal(c.control, py.control, double_build.form.saturation)
    np.testing.assert_allclose(c.los_rate, py.los_rate, rtol=0.0, atol=RTOL * np.max(np.abs(py.los_rate)))


def test_non_finite_input_holds_the_last_safe_output(double_build: Built, kind: str) -> None:
    form = double_build.form
    z, cmd = drive(7, 400, amplitude=AMPLITUDES[kind][0])
    bad = {100: (np.nan, cmd[100]), 101: (z[101], np.inf), 250: (-np.inf, np.nan)}
    for k, (zk, ck) in bad.items():
        z[k], cmd[k] = zk, ck
    ctrl = double_build.controller()
    u_c, x_c = run_c(ctrl, z, cmd)
    good = np.array([k not in bad for k in range(len(z))])
    # Python never sees the rejected samples: the C state must be as if they never came.
    u_ref, x_ref = run_python(form, z[good], cmd[good])
    assert_u_equal(u_c[good], u_ref, form.saturation)
    np.testing.assert_allclose(x_c[good], x_ref, rtol=0.0, atol=RTOL * np.max(np.abs(x_ref)))
    for k in bad:
        assert u_c[k] == u_c[k - 1] if k - 1 not in bad else u_c[k] == u_c[k - 2]
        np.testing.assert_array_equal(x_c[k], x_c[k - 1])
    assert np.all(np.isfinite(u_c))
    assert ctrl.fault == FAULT_INPUT and ctrl.n_faults == len(bad)


def test_reset_after_a_fault_is_a_fresh_start(double_build: Built, kind: str) -> None:
    form = double_build.form
    z, cmd = drive(8, 300, amplitude=AMPLITUDES[kind][0])
    ctrl = double_build.controller()
    run_c(ctrl, np.r_[z[:50], np.nan], np.r_[cmd[:50], 0.0])
    assert ctrl.fault == FAULT_INPUT
    ctrl.reset()
    assert ctrl.fault == 0 and np.all(ctrl.x == 0.0) and ctrl.state.u_last == 0.0
    assert ctrl.n_faults == 1  # kept by reset, cleared by init
    u_c, _ = run_c(ctrl, z, cmd)
    u_py, _ = run_python(form, z, cmd)
    assert_u_equal(u_c, u_py, form.saturation)


def test_state_overflow_gives_the_safe_output_until_reset(double_build: Built) -> None:
    ctrl, py = double_build.controller(), FixedGainController(double_build.form)
    u0 = ctrl.step(1e-2, 0.0)
    assert u0 == py.step(1e-2, 0.0) and u0 != 0.0
    for i in range(ctrl.order):  # as if the state had run away and overflowed
        ctrl.state.x[i] = np.inf
    py.x_c[:] = np.inf
    # A state fault gives the safe output (0 V), not the last output, also when an input
    # fault comes on top of it.
    samples = [(1e-2, 0.0), (1e-2, 0.0), (np.nan, 0.0), (1e-2, 0.0)]
    out_c = [ctrl.step(z, c) for z, c in samples]
    out_py = [py.step(z, c) for z, c in samples]
    assert out_c == out_py == [0.0] * 4
    assert ctrl.fault == py.fault == FAULT_STATE | FAULT_INPUT and ctrl.n_faults == py.n_faults == 4
    ctrl.reset()
    py.reset()
    assert ctrl.step(1e-2, 0.0) == py.step(1e-2, 0.0) == u0
    assert ctrl.fault == py.fault == 0


def test_sanitized_build_equals_python(
    sanitized_driver: Path, forms: dict[str, FixedGainForm], kind: str
) -> None:
    form = forms[kind]
    z, cmd = drive(9, 600, amplitude=AMPLITUDES[kind][1])
    z[300] = np.nan
    lines = sample_lines(z, cmd) + ["reset"] + sample_lines(z[:200], cmd[:200])
    u_c, fault, count, _ = run_driver(sanitized_driver, lines)
    assert len(u_c) == 800
    good = np.arange(600) != 300
    u_ref, _ = run_python(form, z[good], cmd[good])
    assert_u_equal(u_c[:600][good], u_ref, form.saturation)
    assert u_c[300] == u_c[299]
    assert np.any(np.abs(u_c[:600]) == form.saturation)  # the run saturates
    np.testing.assert_array_equal(fault[:600], np.where(np.arange(600) >= 300, FAULT_INPUT, 0))
    assert count[-1] == 1
    # After the reset: a fresh start with the fault cleared.
    assert_u_equal(u_c[600:], u_ref[:200], form.saturation)
    assert np.all(fault[600:] == 0)


def test_float_closed_loop_rms_within_one_percent_of_double(
    float_build: Built, brassboard_scenario: Scenario
) -> None:
    form = float_build.form
    ctrl = float_build.controller()
    u = ctrl.step(0.0123, 0.0)
    assert u == float(np.float32(u)) and u != 0.0  # the arithmetic is single precision
    plant = sampled_plant(brassboard_scenario)
    runs = [
        simulate(plant, c, duration=20.0, rng=np.random.default_rng(1), engine="reference")
        for c in (FixedGainController(form), float_build.controller())
    ]
    assert all(r.diverged_at is None for r in runs)
    rms_double, rms_float = (
        run_metrics(r, discard=brassboard_scenario.simulation.discard, saturation=form.saturation).los_rate_rms
        for r in runs
    )
    assert 1e-4 < rms_double < 5e-3  # rad/s: the loop works, the comparison means something
    assert abs(rms_float - rms_double) <= FLOAT_RMS_RTOL * rms_double
