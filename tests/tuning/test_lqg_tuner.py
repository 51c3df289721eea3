"""The LQG weight tuner (issue 6): its result meets the margins by an independent check."""

from __future__ import annotations

import dataclasses
import math

import control
import numpy as np
import pytest

from gimbalstab.analysis import run_metrics
from gimbalstab.controllers import NoControl
from gimbalstab.design.lqg import discretize_model
from gimbalstab.errors import ConfigError, DesignError
from gimbalstab.model import build_model
from gimbalstab.sim import sampled_plant, simulate
from gimbalstab.tuning.lqg import LQGTuningSpec, design_with_weights, tune_lqg
from tests.conftest import quiet_scenario

SMALL = LQGTuningSpec(
    control_weight_grid=(1e-7, 1e-6, 1e-5, 3e-5),
    process_noise_grid=(50.0, 250.0),
    input_noise_grid=(0.0, 100.0),
    duration=1.0,
)


def closed_loop_radius(s, form, *, gain: float) -> float:
    """Spectral radius of the linear loop with ``gain`` at the plant input, built here from the split ZOH."""
    m = build_model(gimbal=s.gimbal, gyro=s.gyro, actuator=s.actuator, estimator=s.estimator)
    p = discretize_model(m, s.estimator, period=s.sampling.period, delay=s.sampling.delay)
    A, B0, B1, C = p.Ad[:5, :5], p.B0[:5], p.B1[:5], p.C[:5]
    n = form.order
    N = 5 + 1 + n
    u = np.zeros(N)
    u[:5], u[6:] = form.D_c[0] * C, form.C_c
    M = np.zeros((N, N))
    M[:5, :5], M[:5, 5] = A, gain * B1
    M[:5] += gain * np.outer(B0, u)
    M[5] = u  # the previous control, before the gain
    M[6:, :5], M[6:, 6:] = np.outer(form.B_c[:, 0], C), form.A_c
    return float(max(abs(np.linalg.eigvals(M))))


def phase_margins_by_python_control(s, form) -> list[float]:
    """|PM| at every |L| = 1 crossing of the loop, from python-control's frequency response.

    The plant is python-control's ZOH of the continuous one, times z^-1 for a delay of one sample.
    """
    m = build_model(gimbal=s.gimbal, gyro=s.gyro, actuator=s.actuator, estimator=s.estimator)
    T = s.sampling.period
    P = control.sample_system(
        control.ss(m.truth.A, m.truth.B * m.torque_gain, -10 * m.scale_factor * m.truth.C[1:2], 0), T, method="zoh"
    )
    assert s.sampling.delay in (0.0, T)
    if s.sampling.delay == T:
        P = P * control.tf([1.0], [1.0, 0.0], T)
    K = control.ss(form.A_c, form.B_c[:, :1], form.C_c[None, :], form.D_c[:1][None, :], T)
    f = np.linspace(0.01, 0.5 / T * (1 - 1e-6), 200_001)
    L = -np.asarray(control.frequency_response(K * P, 2 * np.pi * f).complex).ravel()
    i = np.nonzero(np.diff(np.sign(np.abs(L) - 1.0)) != 0)[0]
    return [abs((math.degrees(np.angle(L[k])) + 360.0) % 360.0 - 180.0) for k in i]


@pytest.mark.parametrize("delay", [0.0, 0.0025])  # none, and one whole sample (delta = T)
def test_tuned_lqg_meets_its_margins_by_an_independent_check(delay):
    s = quiet_scenario(sampling={"delay": delay})
    r = tune_lqg(s, SMALL)
    g = 10 ** (SMALL.min_gain_margin_db / 20)
    for gain in (1.0, g * 0.999, 1 / (g * 0.999)):
        assert closed_loop_radius(s, r.form, gain=gain) < 1.0
    pms = phase_margins_by_python_control(s, r.form)
    assert pms and min(pms) >= SMALL.min_phase_margin_deg - 0.05
    assert r.margins.phase_margin_deg >= SMALL.min_phase_margin_deg
    # The size of the result: on the training run (seed 1, 1 s) the tuned loop holds the LOS rate
    # to under a tenth of what no control gives on the same run, and without delay to 2 mrad/s.
    plant = sampled_plant(s)
    none = simulate(plant, NoControl(period=plant.period), duration=SMALL.duration, rng=np.random.default_rng(1))
    none_rms = run_metrics(none, discard=s.simulation.discard, saturation=s.actuator.saturation).los_rate_rms
    assert math.isfinite(r.candidate.rms) and r.candidate.rms < 0.1 * none_rms
    if delay == 0.0:
        assert r.candidate.rms < 2e-3


def test_the_paper_weights_do_not_meet_the_margins():
    """R_u = 1e-7 with Q = 250: the paper's design, with PM near 25 deg, is screened out."""
    s = quiet_scenario()
    only_paper = dataclasses.replace(SMALL, control_weight_grid=(1e-7,), process_noise_grid=(250.0,), input_noise_grid=(0.0,))
    with pytest.raises(DesignError, match=r"no LQG on the weight grid meets GM >= 6 dB and PM >= 40 deg"):
        tune_lqg(s, only_paper)


def test_design_with_weights_is_the_core_design_at_the_paper_weights():
    from gimbalstab.design import design_scenario

    s = quiet_scenario()
    d = design_with_weights(s, control_weight=1e-7, process_noise=250.0, input_noise=0.0, mode_weight=0.0)
    core = design_scenario(s)
    np.testing.assert_allclose(d.K, core.K, rtol=1e-8)
    np.testing.assert_allclose(d.G, core.G, rtol=1e-8, atol=1e-12)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"min_gain_margin_db": -1.0}, r"min_gain_margin_db: must be a finite number >= 0"),
        ({"min_phase_margin_deg": 200.0}, r"min_phase_margin_deg: must lie in \[0, 180\)"),
        ({"control_weight_grid": ()}, r"control_weight_grid: must be a non-empty list"),
        ({"input_noise_grid": (-1.0,)}, r"input_noise_grid: must be a non-empty list of numbers >= 0"),
    ],
)
def test_bad_tuning_specs_are_named(kwargs, match):
    with pytest.raises(ConfigError, match=match):
        LQGTuningSpec(**kwargs)
