"""Property: any z/cmd sequence, NaN, infinities and absurd values included, gives the same
outputs, fault bits and counts from the generated C and from the Python controller.

Each controller is compiled once per session (the ``double_build`` fixture and the monitored
LQG below); hypothesis then drives the loaded library. Tolerances are ``test_sil.py``'s.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from gimbalstab.controllers import FixedGainController, InnovationMonitor, lqg_innovation_monitor
from gimbalstab.design import FixedGainForm, design_scenario
from gimbalstab.params import Scenario
from gimbalstab.params_library import MonitorParams
from tests.codegen._sil import Built, build_shared
from tests.codegen.test_sil import AMPLITUDES, assert_u_equal

ABSURD = [math.nan, math.inf, -math.inf, 1e300, -1e300, 1e-300, 10.0, -10.0, 10.000000000000002, 9.999999999999998]


def samples(amplitude: float) -> st.SearchStrategy[float]:
    """Mostly values on the controller's scale, sometimes at or past a span, sometimes anything at all."""
    return st.one_of(
        st.floats(-3 * amplitude, 3 * amplitude),
        st.floats(-3 * amplitude, 3 * amplitude),
        st.sampled_from(ABSURD),
        st.floats(allow_nan=True, allow_infinity=True),
    )


def sequences(amplitude: float) -> st.SearchStrategy[list[tuple[float, float]]]:
    return st.lists(st.tuples(samples(amplitude), samples(0.5)), min_size=1, max_size=120)


def _trace(ctrl, seq: list[tuple[float, float]], *, python: bool) -> dict[str, list]:
    out: dict[str, list] = {"u": [], "fault": [], "n_faults": [], "n_violations": [], "n_reinits": []}
    for z, cmd in seq:
        out["u"].append(ctrl.step(z, cmd))
        out["fault"].append(ctrl.fault)
        out["n_faults"].append(ctrl.n_faults)
        watch = ctrl.monitor_state if python else ctrl.state
        if watch is not None and hasattr(watch, "n_violations"):
            out["n_violations"].append(watch.n_violations)
            out["n_reinits"].append(watch.n_reinits)
    return out


def assert_same(c: dict[str, list], py: dict[str, list], u_max: float) -> None:
    u_c, u_py = np.array(c["u"]), np.array(py["u"])
    assert np.all(np.isfinite(u_c)) and np.all(np.abs(u_c) <= u_max)  # whatever came in
    assert_u_equal(u_c, u_py, u_max)
    for key in ("fault", "n_faults", "n_violations", "n_reinits"):
        assert c[key] == py[key], key


@pytest.fixture(scope="session")
def monitored_lqg(
    lqg_form: FixedGainForm, brassboard_scenario: Scenario, tmp_path_factory: pytest.TempPathFactory
) -> tuple[Built, InnovationMonitor]:
    """The LQG with a monitor that fires often (5-sample window at the design's variance)."""
    monitor = lqg_innovation_monitor(
        design_scenario(brassboard_scenario),
        MonitorParams(window=5, false_alarm=1e-3, variance_margin=1.0, reset_after=6),
    )
    built = build_shared(lqg_form, tmp_path_factory.mktemp("prop_monitor"), name="gs_prop_mon", real="double", monitor=monitor)
    return built, monitor


@given(data=st.data())
def test_any_sequence_gives_the_same_outputs_and_flags(double_build: Built, kind: str, data: st.DataObject) -> None:
    seq = data.draw(sequences(AMPLITUDES[kind][0]), label="z, cmd")
    c, py = double_build.controller(), FixedGainController(double_build.form)
    assert_same(_trace(c, seq, python=False), _trace(py, seq, python=True), double_build.form.saturation)


@given(seq=sequences(AMPLITUDES["lqg"][0]))
def test_any_sequence_gives_the_same_monitor_flags(monitored_lqg: tuple[Built, InnovationMonitor], seq) -> None:
    built, monitor = monitored_lqg
    c, py = built.controller(), FixedGainController(built.form, monitor=monitor)
    assert_same(_trace(c, seq, python=False), _trace(py, seq, python=True), built.form.saturation)
