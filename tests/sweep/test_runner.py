"""One chunk of runs: determinism, and unstable or invalid plants as rows, not crashes."""

from __future__ import annotations

import math
import sys
import types

import control
import numpy as np
import pytest
from scipy.signal import cont2discrete

from gimbalstab.errors import SweepError
from gimbalstab.model import build_model
from gimbalstab.sim import sampled_plant
from gimbalstab.sweep import run_chunk
from gimbalstab.sweep import controllers as sweep_controllers
from gimbalstab.sweep.controllers import closed_loop_radius, design_function
from tests.sweep._specs import load

GRID = """
samples = 1
seed = 5
duration = 0.6
metrics = ["los_rate_rms", "friction_estimate_rms_error"]
[parameters."gimbal.mode_frequency_hz"]
distribution = "list"
values = [166.0]
[parameters."gimbal.mode_damping"]
distribution = "grid"
values = [0.01, -0.01]
[parameters."gimbal.inertia"]
distribution = "grid"
values = [7.34, 3.0]
"""


def same_rows(a: list[dict], b: list[dict]) -> bool:
    def key(row: dict) -> dict:
        return {k: ("nan" if isinstance(v, float) and math.isnan(v) else v) for k, v in row.items()}

    return [key(r) for r in a] == [key(r) for r in b]


def test_rows_do_not_depend_on_the_chunk(tmp_path):
    from tests.sweep._specs import SMALL

    spec = load(tmp_path, SMALL)
    whole = run_chunk(spec, [0, 1, 2, 3])
    assert same_rows(run_chunk(spec, [3, 1]), [whole[3], whole[1]])
    assert [r["run"] for r in whole] == [0, 1, 2, 3]
    assert all(r["controller"] == "lqg" for r in whole)


def test_invalid_and_unstable_plants_are_flagged_rows(tmp_path):
    spec = load(tmp_path, GRID)
    rows = {(r["gimbal.inertia"], r["gimbal.mode_damping"]): r for r in run_chunk(spec, range(spec.n_runs))}
    ok = rows[(7.34, 0.01)]
    assert ok["stable"] and ok["failure"] == "" and 0 < ok["los_rate_rms"] < 5e-3
    assert ok["closed_loop_radius"] < 1 and 0 < ok["friction_estimate_rms_error"] < 4.47
    bad = rows[(7.34, -0.01)]
    assert not bad["stable"] and bad["failure"].startswith("invalid plant: gimbal.mode_damping: must be >= 0")
    assert math.isnan(bad["los_rate_rms"])
    light = rows[(3.0, 0.01)]  # J far below the design's: the loop gain is 2.4x too high
    assert not light["stable"] and light["failure"].startswith("linear closed loop unstable: spectral radius")
    assert light["closed_loop_radius"] >= 1 and math.isnan(light["los_rate_rms"])


def test_redesign_mode_designs_on_the_sampled_plant(tmp_path):
    text = GRID.replace("values = [0.01, -0.01]", "values = [0.01]")
    nominal = {r["gimbal.inertia"]: r for r in run_chunk(load(tmp_path, text), [0, 1])}
    redesign = {r["gimbal.inertia"]: r for r in run_chunk(load(tmp_path, 'mode = "redesign"\n' + text), [0, 1])}
    assert same_rows([nominal[7.34]], [redesign[7.34]])  # the nominal plant: the same design
    assert not nominal[3.0]["stable"] and redesign[3.0]["stable"]


def test_closed_loop_radius_matches_python_control(brassboard):
    """Against a one-step ZOH of the continuous truth plant and control.feedback."""
    ctrl = design_function("lqg")(brassboard)
    plant = sampled_plant(brassboard)
    m = build_model(gimbal=brassboard.gimbal, gyro=brassboard.gyro, actuator=brassboard.actuator, estimator=brassboard.estimator)
    T = brassboard.sampling.period
    n = m.truth.A.shape[0]
    Cz = np.zeros((1, n))
    Cz[0, 3] = -plant.error_gain * plant.scale_factor
    Ad, Bd, Cd, Dd, _ = cont2discrete((m.truth.A, m.truth.B[:, :1] * m.torque_gain, Cz, np.zeros((1, 1))), T)
    P = control.ss(Ad, Bd, Cd, Dd, T)
    f = ctrl.form
    K = control.ss(f.A_c, f.B_c[:, :1], f.C_c[None, :], f.D_c[:1][None, :], T)
    poles = control.poles(control.feedback(P, K, sign=+1))
    np.testing.assert_allclose(closed_loop_radius(plant, f), np.max(np.abs(poles)), rtol=1e-9)


def test_pi_notch_without_its_tuner_is_a_clear_error(monkeypatch):
    monkeypatch.setattr(sweep_controllers, "PI_NOTCH_MODULE", "gimbalstab.design.no_such_module")
    with pytest.raises(SweepError, match=r"'pi-notch' is not available: gimbalstab\.design\.no_such_module"):
        design_function("pi-notch")
    fake = types.ModuleType("gimbalstab_fake_pi_notch")
    monkeypatch.setitem(sys.modules, "gimbalstab_fake_pi_notch", fake)
    monkeypatch.setattr(sweep_controllers, "PI_NOTCH_MODULE", "gimbalstab_fake_pi_notch")
    with pytest.raises(SweepError, match=r"has no design_pi_notch\(scenario\) -> FixedGainForm"):
        design_function("pi-notch")
