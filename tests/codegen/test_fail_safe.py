"""The controller fails safe, in C and in Python alike: absurd inputs are faults, and an
overflowed state sends the output to the safe value instead of latching the last one.

Tolerances are those of ``test_sil.py``: a double build equals the Python controller to
1e-12 of the output's full scale; flags and fault counts are equal exactly.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from gimbalstab.codegen import generate_c
from gimbalstab.controllers import FAULT_INPUT, FAULT_STATE, FaultPolicy, FixedGainController
from gimbalstab.design import FixedGainForm
from gimbalstab.errors import ConfigError
from gimbalstab.params import Scenario
from gimbalstab.sim import Command, sampled_plant, simulate
from tests.codegen._sil import PROVENANCE, Built, build_shared
from tests.codegen.test_sil import AMPLITUDES, RTOL, assert_u_equal, drive, run_c, run_python

# Finite but absurd, and non-finite, samples: each must be rejected like a NaN.
BAD = {
    100: (1e300, None),  # the gyro error of the report: the state used to jump to 1e303
    101: (10.5, None),  # just outside the default +-10 V ADC span
    180: (-11.0, None),
    181: (None, 20.0),  # a command outside its span
    250: (np.nan, None),
    251: (None, -np.inf),
}


def with_bad_samples(z: np.ndarray, cmd: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    z, cmd = z.copy(), cmd.copy()
    for k, (zk, ck) in BAD.items():
        if zk is not None:
            z[k] = zk
        if ck is not None:
            cmd[k] = ck
    good = np.array([k not in BAD for k in range(len(z))])
    return z, cmd, good


def run_with_flags(ctrl, z: np.ndarray, cmd: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    u, flags, counts = [], [], []
    for zk, ck in zip(z, cmd):
        u.append(ctrl.step(float(zk), float(ck)))
        flags.append(ctrl.fault)
        counts.append(ctrl.n_faults)
    return np.array(u), np.array(flags), np.array(counts)


def test_out_of_span_inputs_are_rejected_like_nan_in_c_and_python(double_build: Built, kind: str) -> None:
    form = double_build.form
    z, cmd = drive(11, 400, amplitude=AMPLITUDES[kind][0])
    z, cmd, good = with_bad_samples(z, cmd)
    u_c, f_c, n_c = run_with_flags(double_build.controller(), z, cmd)
    u_py, f_py, n_py = run_with_flags(FixedGainController(form), z, cmd)
    assert_u_equal(u_c, u_py, form.saturation)
    np.testing.assert_array_equal(f_c, f_py)
    np.testing.assert_array_equal(n_c, n_py)
    first = min(BAD)
    np.testing.assert_array_equal(f_py, np.where(np.arange(len(z)) >= first, FAULT_INPUT, 0))
    assert n_py[-1] == len(BAD)
    for k in BAD:  # each rejected sample holds the output before it
        assert u_py[k] == u_py[k - 1]
    # The good samples see exactly what they would have seen had the bad ones never come:
    # a 1e300 no longer throws the state out and holds the output saturated.
    u_ref, _ = run_python(form, z[good], cmd[good])
    assert_u_equal(u_py[good], u_ref, form.saturation)


def test_a_float_build_rejects_the_same_samples(float_build: Built, kind: str) -> None:
    z, cmd = drive(12, 400, amplitude=AMPLITUDES[kind][0])
    z, cmd, _ = with_bad_samples(z, cmd)
    _, f_c, n_c = run_with_flags(float_build.controller(), z, cmd)
    _, f_py, n_py = run_with_flags(FixedGainController(float_build.form), z, cmd)
    np.testing.assert_array_equal(f_c, f_py)
    np.testing.assert_array_equal(n_c, n_py)


def test_a_configured_policy_is_the_same_in_c_and_python(lqg_form: FixedGainForm, tmp_path: Path) -> None:
    policy = FaultPolicy(z_limit=0.02, cmd_limit=0.5, safe_output=-1.5)
    built = build_shared(lqg_form, tmp_path, name="gs_policy", real="double", faults=policy)
    assert "|z| <= 0.02 V, |cmd| <= 0.5 V, safe output -1.5 V" in built.sources.header
    z, cmd = drive(13, 600, amplitude=1e-2)  # |z| > 0.02 V now and then: input faults
    c, py = built.controller(), FixedGainController(lqg_form, faults=policy)
    assert c.state.u_last == py.u_last == -1.5  # the held output before the first good sample
    u_c, f_c, n_c = run_with_flags(c, z, cmd)
    u_py, f_py, n_py = run_with_flags(py, z, cmd)
    rejected = (np.abs(z) > 0.02) | (np.abs(cmd) > 0.5)
    assert 0 < rejected.sum() < len(z) // 5  # some samples rejected, most not
    assert_u_equal(u_c, u_py, lqg_form.saturation)
    np.testing.assert_array_equal(f_c, f_py)
    assert n_py[-1] == rejected.sum() and n_c[-1] == n_py[-1]
    for ctrl in (c, py):  # a state fault now gives -1.5 V
        if isinstance(ctrl, FixedGainController):
            ctrl.x_c[:] = np.inf
        else:
            for i in range(ctrl.order):
                ctrl.state.x[i] = np.inf
        assert ctrl.step(0.0, 0.0) == -1.5 and ctrl.fault & FAULT_STATE


def _overflow_at(ctrl, k: int):
    """The protocol around ``ctrl``, overflowing its state just before sample ``k``."""

    class Overflowing:
        period = ctrl.period

        def __init__(self) -> None:
            self.k = 0

        def reset(self) -> None:
            ctrl.reset()
            self.k = 0

        def step(self, z: float, cmd: float) -> float:
            if self.k == k:
                if isinstance(ctrl, FixedGainController):
                    ctrl.x_c[:] = np.inf
                else:
                    for i in range(ctrl.order):
                        ctrl.state.x[i] = np.inf
            self.k += 1
            return ctrl.step(z, cmd)

    return Overflowing()


def test_after_a_state_fault_in_closed_loop_the_gimbal_does_not_run_away(
    double_build: Built, brassboard_scenario: Scenario
) -> None:
    # The state overflows just as the 0.05 rad/s step drives u to +10 V. Holding that last
    # output, as the C did, runs the gimbal away (12.5 rad/s within 3 s); at the safe 0 V
    # it only drifts with the base motion and the friction.
    plant = sampled_plant(brassboard_scenario)
    command = Command.rate_step(0.05, scale_factor=brassboard_scenario.gyro.scale_factor, start=0.25)
    form = double_build.form

    def run(ctrl):
        return simulate(plant, ctrl, duration=3.0, rng=np.random.default_rng(2), command=command, engine="reference")

    nominal = run(FixedGainController(form))
    k = int(np.nonzero(np.abs(nominal.control) == form.saturation)[0][0]) + 1
    runs = {
        name: run(_overflow_at(ctrl, k))
        for name, ctrl in (("py", FixedGainController(form)), ("c", double_build.controller()))
    }
    for r in runs.values():
        assert_u_equal(r.control[:k], nominal.control[:k], form.saturation)
        assert abs(r.control[k - 1]) == form.saturation  # the last output before the fault
        assert np.all(r.control[k:] == 0.0)
        assert np.max(np.abs(r.los_rate)) < 1.0  # rad/s
    np.testing.assert_allclose(runs["c"].los_rate, runs["py"].los_rate, rtol=0.0, atol=RTOL * np.max(np.abs(runs["py"].los_rate)))


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"z_limit": 0.0}, r"^z_limit: must be a finite number > 0 V"),
        ({"cmd_limit": np.inf}, r"^cmd_limit: must be a finite number > 0 V"),
        ({"safe_output": np.nan}, r"^safe_output: must be a finite number of volts"),
    ],
)
def test_a_bad_policy_is_refused(kwargs: dict, match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        FaultPolicy(**kwargs)


def test_a_safe_output_beyond_the_saturation_is_refused(lqg_form: FixedGainForm) -> None:
    policy = FaultPolicy(safe_output=12.0)
    with pytest.raises(ConfigError, match=r"^safe_output: must lie within the saturation \[-10, 10\] V, found 12.0$"):
        FixedGainController(lqg_form, faults=policy)
    with pytest.raises(ConfigError, match=r"^safe_output: must lie within the saturation"):
        generate_c(lqg_form, name="gs_x", provenance=PROVENANCE, faults=policy)
