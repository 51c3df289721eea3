"""The innovation monitor in the generated C equals the Python controller's: output, state,
fault bits, violation and re-initialisation counts (tolerances of ``test_sil.py``)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from gimbalstab.codegen import generate_c
from gimbalstab.controllers import FAULT_INNOVATION, FaultPolicy, FixedGainController, InnovationMonitor, lqg_innovation_monitor
from gimbalstab.controllers.fixed_gain import FAULT_OUTAGE
from gimbalstab.design import FixedGainForm, design_scenario
from gimbalstab.errors import ConfigError
from gimbalstab.params import Scenario
from gimbalstab.params_library import MonitorParams
from tests.codegen._sil import PROVENANCE, Built, build_sanitized_driver, build_shared, run_driver, sample_lines
from tests.codegen.test_sil import RTOL, assert_u_equal, drive

# A monitor that fires often: the design's variance, a 5-sample window, 8 in a row re-initialise.
BUSY = MonitorParams(window=5, false_alarm=1e-3, variance_margin=1.0, reset_after=8)


@pytest.fixture(scope="session")
def monitors(brassboard_scenario: Scenario) -> dict[str, InnovationMonitor]:
    design = design_scenario(brassboard_scenario)
    return {
        "preset": lqg_innovation_monitor(design, brassboard_scenario.monitor),
        "busy": lqg_innovation_monitor(design, BUSY),
    }


@pytest.fixture(scope="session", params=["preset", "busy"])
def monitored(
    request: pytest.FixtureRequest, lqg_form: FixedGainForm, monitors: dict[str, InnovationMonitor],
    tmp_path_factory: pytest.TempPathFactory,
) -> Built:
    which = str(request.param)
    directory = tmp_path_factory.mktemp(f"monitor_{which}")
    return build_shared(lqg_form, directory, name=f"gs_mon_{which}", real="double", monitor=monitors[which])


def with_bursts(seed: int, n: int) -> tuple[np.ndarray, np.ndarray]:
    """``drive``'s z and cmd, with bursts of +-3 V (within the span) that the gate must see."""
    z, cmd = drive(seed, n, amplitude=1e-2)
    rng = np.random.default_rng(seed + 100)
    for start in (150, 420, 700):
        z[start : start + 30] = 3.0 * np.sign(rng.standard_normal(30))
    z[500] = np.nan  # a rejected sample: it must not enter the window
    return z, cmd


def run_all(ctrl, z: np.ndarray, cmd: np.ndarray) -> dict[str, np.ndarray]:
    out: dict[str, list] = {k: [] for k in ("u", "x", "fault", "n_faults", "n_violations", "n_reinits")}
    for zk, ck in zip(z, cmd):
        out["u"].append(ctrl.step(float(zk), float(ck)))
        out["fault"].append(ctrl.fault)
        out["n_faults"].append(ctrl.n_faults)
        if isinstance(ctrl, FixedGainController):
            out["x"].append(ctrl.x_c.copy())
            out["n_violations"].append(ctrl.monitor_state.n_violations)
            out["n_reinits"].append(ctrl.monitor_state.n_reinits)
        else:
            out["x"].append(ctrl.x)
            out["n_violations"].append(ctrl.state.n_violations)
            out["n_reinits"].append(ctrl.state.n_reinits)
    return {k: np.array(v) for k, v in out.items()}


def test_the_c_monitor_equals_the_python_monitor(monitored: Built) -> None:
    form, monitor = monitored.form, monitored.monitor
    z, cmd = with_bursts(31, 900)
    c = run_all(monitored.controller(), z, cmd)
    py = run_all(FixedGainController(form, monitor=monitor), z, cmd)
    assert_u_equal(c["u"], py["u"], form.saturation)
    np.testing.assert_allclose(c["x"], py["x"], rtol=0.0, atol=RTOL * np.max(np.abs(py["x"])))
    for key in ("fault", "n_faults", "n_violations", "n_reinits"):
        np.testing.assert_array_equal(c[key], py[key], err_msg=key)
    # The sequence exercises what it should: violations (each burst sample alone passes either
    # gate: 9 V^2 weight > threshold), re-initialisations, and one rejected sample.
    assert 9.0 * monitor.weight > monitor.threshold and py["n_violations"][-1] >= 90
    assert py["fault"][-1] & FAULT_INNOVATION and py["n_faults"][-1] == 1
    assert py["n_reinits"][-1] >= 3


def test_a_reset_clears_the_c_window_as_in_python(monitored: Built) -> None:
    form, monitor = monitored.form, monitored.monitor
    z, cmd = with_bursts(32, 900)
    c, py = monitored.controller(), FixedGainController(form, monitor=monitor)
    first = run_all(c, z[:160], cmd[:160]), run_all(py, z[:160], cmd[:160])  # into the first burst
    assert first[1]["fault"][-1] & FAULT_INNOVATION
    c.reset()
    py.reset()
    assert c.fault == py.fault == 0 and list(c.state.chi) == py.monitor_state.window == [0.0] * monitor.window
    c_after, py_after = run_all(c, z[160:], cmd[160:]), run_all(py, z[160:], cmd[160:])
    assert_u_equal(c_after["u"], py_after["u"], form.saturation)
    np.testing.assert_array_equal(c_after["n_violations"], py_after["n_violations"])


def test_a_float_build_with_a_monitor_compiles_clean_and_sees_the_same_bursts(
    lqg_form: FixedGainForm, monitors: dict[str, InnovationMonitor], tmp_path: Path
) -> None:
    built = build_shared(lqg_form, tmp_path, name="gs_mon_f", real="float", monitor=monitors["busy"])  # -Werror -Wconversion
    z, cmd = with_bursts(33, 900)
    c = run_all(built.controller(), z, cmd)
    py = run_all(FixedGainController(lqg_form, monitor=monitors["busy"]), z, cmd)
    # Bursts of 3 V put q far beyond the gate, so float rounding decides no sample of them.
    burst = np.zeros(len(z), dtype=bool)
    for start in (150, 420, 700):
        burst[start : start + 30] = True
    np.testing.assert_array_equal(c["fault"][burst] & FAULT_INNOVATION, py["fault"][burst] & FAULT_INNOVATION)
    assert c["n_reinits"][-1] == py["n_reinits"][-1] >= 3


def test_the_header_and_cost_describe_the_monitor(monitored: Built) -> None:
    src, monitor = monitored.sources, monitored.monitor
    NAME = src.name.upper()
    assert f"#define {NAME}_WINDOW {monitor.window}u" in src.header
    assert f"#define {NAME}_RESET_AFTER {monitor.reset_after}u" in src.header
    assert f"innovation monitor: window {monitor.window}" in src.header
    bare = generate_c(monitored.form, name="gs_bare", provenance=PROVENANCE).cost
    # nu: one term on the state (C has one non-zero entry) and two on [z, cmd]; then nu * nu * WEIGHT.
    assert src.cost.multiplications - bare.multiplications == 3 + 2
    assert src.cost.additions - bare.additions == 2 + monitor.window
    assert src.cost.comparisons - bare.comparisons == 1


def test_without_a_monitor_the_c_has_none(lqg_form: FixedGainForm) -> None:
    src = generate_c(lqg_form, name="gs_plain", provenance=PROVENANCE)
    assert "GS_PLAIN_FAULT_INNOVATION 4u" in src.header  # the bit exists and is never raised
    assert "chi[" not in src.header and "GATE" not in src.source


def test_a_monitor_of_another_order_is_refused(forms: dict[str, FixedGainForm], monitors: dict[str, InnovationMonitor]) -> None:
    with pytest.raises(ConfigError, match=r"^monitor\.H_c: has 6 entries, the controller 3 states$"):
        generate_c(forms["pi-notch"], name="gs_x", provenance=PROVENANCE, monitor=monitors["preset"])


def test_the_monitor_runs_clean_under_address_and_undefined_behaviour_sanitizers(
    lqg_form: FixedGainForm, monitors: dict[str, InnovationMonitor], tmp_path: Path
) -> None:
    # The window is a ring buffer: every slot written and summed, wrapping, cleared on reset.
    exe = build_sanitized_driver(lqg_form, tmp_path, name="gs_mon_asan", real="double", monitor=monitors["busy"])
    z, cmd = with_bursts(34, 900)
    lines = sample_lines(z[:450], cmd[:450]) + ["reset"] + sample_lines(z[450:], cmd[450:])
    u, fault, count, _ = run_driver(exe, lines)
    py = FixedGainController(lqg_form, monitor=monitors["busy"])
    first = run_all(py, z[:450], cmd[:450])
    py.reset()
    second = run_all(py, z[450:], cmd[450:])
    assert_u_equal(u, np.concatenate([first["u"], second["u"]]), lqg_form.saturation)
    np.testing.assert_array_equal(fault, np.concatenate([first["fault"], second["fault"]]))
    np.testing.assert_array_equal(count, np.concatenate([first["n_faults"], second["n_faults"]]))
    assert np.any(fault & FAULT_INNOVATION)


def test_an_outage_restarts_the_estimator_and_clears_the_window_in_c_as_in_python(
    lqg_form: FixedGainForm, monitors: dict[str, InnovationMonitor], tmp_path: Path
) -> None:
    policy = FaultPolicy(input_fault_limit=6)  # not the default: the option must reach the C
    built = build_shared(lqg_form, tmp_path, name="gs_mon_out", real="double", faults=policy, monitor=monitors["busy"])
    z, cmd = with_bursts(35, 900)
    z[170:175] = 50.0  # 5 rejected in a row, inside a burst: held output, the running state kept
    z[600:640] = -50.0  # 40 in a row: an outage
    c_ctrl, py_ctrl = built.controller(), FixedGainController(lqg_form, faults=policy, monitor=monitors["busy"])
    c, py = run_all(c_ctrl, z, cmd), run_all(py_ctrl, z, cmd)
    assert_u_equal(c["u"], py["u"], lqg_form.saturation)
    np.testing.assert_allclose(c["x"], py["x"], rtol=0.0, atol=RTOL * np.max(np.abs(py["x"])))
    for key in ("fault", "n_faults", "n_violations", "n_reinits"):
        np.testing.assert_array_equal(c[key], py[key], err_msg=key)
    assert c_ctrl.n_outages == py_ctrl.n_outages == 1 and py["fault"][-1] & FAULT_OUTAGE
    assert np.all(py["u"][605:640] == 0.0) and py["u"][604] == py["u"][599]  # safe from the 6th on
    assert np.all(py["u"][170:175] == py["u"][169])
    # the first accepted sample after the outage starts from x_c = 0 and an empty window
    restart = run_all(FixedGainController(lqg_form, faults=policy, monitor=monitors["busy"]), z[640:641], cmd[640:641])
    assert_u_equal(py["u"][640:641], restart["u"], lqg_form.saturation)
    np.testing.assert_array_equal(py["x"][640], restart["x"][0])
