"""The H-infinity synthesis: its gamma against python-control's closed-loop norm, its maps, its errors."""

from __future__ import annotations

import math
import re

import control
import numpy as np
import pytest

from gimbalstab.design.hinf import (
    GAMMA_TOLERANCE,
    HinfWeights,
    design_hinf,
    design_hinf_or_explain,
    inverse_tustin,
    tustin,
)
from gimbalstab.errors import ConfigError
from gimbalstab.model import build_model
from gimbalstab.model.lti import ContinuousSS
from gimbalstab.tuning.hinf_space import sampled_design_plant
from tests.conftest import quiet_scenario

T = 0.0025
WEIGHTS = HinfWeights(sensitivity_bandwidth_hz=8.0, sensitivity_low_gain=1e-3, sensitivity_peak=2.5,
                      control_weight=0.05, disturbance_weight=10.0)


def plant_by_python_control(s):
    """u to z, sampled by python-control's ZOH of the continuous plant, times z^-1 for one sample of delay."""
    m = build_model(gimbal=s.gimbal, gyro=s.gyro, actuator=s.actuator, estimator=s.estimator)
    P = control.sample_system(
        control.ss(m.truth.A, m.truth.B * m.torque_gain, -10 * m.scale_factor * m.truth.C[1:2], 0), T, method="zoh")
    assert s.sampling.delay in (0.0, T)
    return P * control.tf([1.0], [1.0, 0.0], T) if s.sampling.delay == T else P


def closed_loop_by_python_control(s, w: HinfWeights, K):
    """[n, d] to [z_1, z_2] of the module's problem, built from python-control's blocks and interconnect."""
    wb = 2 / T * math.tan(math.pi * w.sensitivity_bandwidth_hz * T)
    WS = control.sample_system(control.tf([1 / w.sensitivity_peak, wb], [1.0, wb * w.sensitivity_low_gain]), T,
                               method="tustin")
    blocks = [
        control.ss(plant_by_python_control(s), inputs="up", outputs="yp"),
        control.summing_junction(["u", "dw"], "up", dt=T),
        control.summing_junction(["yp", "n"], "y", dt=T),
        control.ss([], [], [], [[w.disturbance_weight]], T, inputs="d", outputs="dw"),
        control.ss(WS, inputs="y", outputs="z1"),
        control.ss([], [], [], [[w.control_weight]], T, inputs="u", outputs="z2"),
        control.ss(K.A, K.B, K.C, K.D, T, inputs="y", outputs="u"),
    ]
    return control.interconnect(blocks, inplist=["n", "d"], outlist=["z1", "z2"])


@pytest.mark.parametrize("delay", [0.0, T])
@pytest.mark.parametrize("bandwidth_hz", [3.0, 8.0, 20.0])
def test_the_closed_loop_norm_is_gamma(delay, bandwidth_hz):
    s = quiet_scenario(sampling={"delay": delay})
    w = HinfWeights(**{**WEIGHTS.__dict__, "sensitivity_bandwidth_hz": bandwidth_hz})
    d = design_hinf(sampled_design_plant(s), w, saturation=10.0)
    cl = closed_loop_by_python_control(s, w, d.controller)
    assert np.max(np.abs(cl.poles())) < 1.0
    norm = float(control.norm(cl, p="inf"))
    # The controller reaches gamma (its norm is at most gamma), and gamma is the least one to the bisection's tolerance.
    # "At most" holds to the synthesis's accuracy: the controller comes from Riccati solutions with a
    # reciprocal condition number of about 1e-12 here, so it and the norm it reaches are accurate to
    # about eps / rcond ~ 1e-4, relative (measured: up to 2.6e-6 over gamma on one CPU, -1.9e-6 on
    # another). python-control's norm is a frequency-response value, so at most the true norm.
    assert d.riccati_rcond > 1e-13  # 1.3e-12 to 5.7e-12 here: the bound below is at most 2e-3
    assert norm <= d.gamma * (1 + np.finfo(float).eps / d.riccati_rcond)
    assert norm >= d.gamma / (1 + GAMMA_TOLERANCE) ** 2
    # More demanded of S (a higher bandwidth) can only cost gamma.
    harder = design_hinf(sampled_design_plant(s), HinfWeights(**{**w.__dict__, "sensitivity_bandwidth_hz": 2 * bandwidth_hz}),
                         saturation=10.0)
    assert harder.gamma > d.gamma


def test_tustin_is_python_controls():
    sys = ContinuousSS(A=[[0.0, 1.0], [-400.0, -4.0]], B=[[0.0], [1.0]], C=[[3.0, 0.5]], D=[[0.2]])
    ours = tustin(sys, T)
    theirs = control.sample_system(control.ss(sys.A, sys.B, sys.C, sys.D), T, method="tustin")
    f = np.linspace(0.1, 0.49 / T, 400)
    np.testing.assert_allclose(ours.frequency_response(f)[:, 0, 0],
                               np.asarray(control.frequency_response(theirs, 2 * np.pi * f).complex).ravel(),
                               rtol=1e-9, atol=1e-12)
    back = inverse_tustin(ours)
    np.testing.assert_allclose(back.frequency_response(f)[:, 0, 0], sys.frequency_response(f)[:, 0, 0], rtol=1e-9)


def test_a_failed_synthesis_names_the_weight_to_relax_and_the_value_that_works():
    plant = sampled_design_plant(quiet_scenario())
    bad = HinfWeights(**{**WEIGHTS.__dict__, "disturbance_weight": 1e6})
    with pytest.raises(ConfigError, match=r"synthesis failed.*relax this weight: 1e\+06 fails") as e:
        design_hinf_or_explain(plant, bad, saturation=10.0)
    assert e.value.key == "disturbance_weight"
    works = float(re.search(r"([0-9.e+]+) succeeds", e.value.message).group(1))
    assert works < 1e6
    design_hinf(plant, HinfWeights(**{**bad.__dict__, "disturbance_weight": works}), saturation=10.0)


@pytest.mark.parametrize(
    ("change", "key"),
    [({"sensitivity_peak": 0.5}, "sensitivity_peak"), ({"control_weight": 0.0}, "control_weight"),
     ({"disturbance_weight": -1.0}, "disturbance_weight"), ({"sensitivity_bandwidth_hz": math.nan}, "sensitivity_bandwidth_hz")],
)
def test_weights_out_of_range_are_refused_by_name(change, key):
    with pytest.raises(ConfigError) as e:
        HinfWeights(**change)
    assert e.value.key == key


def test_a_bandwidth_above_nyquist_is_refused():
    with pytest.raises(ConfigError, match="below the Nyquist frequency 200 Hz") as e:
        design_hinf(sampled_design_plant(quiet_scenario()), HinfWeights(sensitivity_bandwidth_hz=250.0), saturation=10.0)
    assert e.value.key == "sensitivity_bandwidth_hz"


def test_a_design_file_holds_the_hinf_controller_and_simulate_runs_it(tmp_path, capsys):
    from gimbalstab.config.design_file import hinf_design_file, load_design, save_design
    from tests._helpers import error_lines, run_cli

    s = quiet_scenario()
    d = design_hinf(sampled_design_plant(s), WEIGHTS, saturation=s.actuator.saturation)
    path = save_design(tmp_path / "hinf.toml", hinf_design_file(d, s, made={"source": "test"}, margins={}))
    back = load_design(path)
    assert back.family == "hinf"
    for name in ("A_c", "B_c", "C_c", "D_c", "E_c"):
        np.testing.assert_allclose(getattr(back.form, name), getattr(d.form(), name), rtol=1e-15, atol=0)
    code, out, err = run_cli(["simulate", "--design", str(path), "--duration", "1", "--out", str(tmp_path / "run")], capsys)
    assert code == 0 and error_lines(err) == [], err
    assert "hinf" in out
