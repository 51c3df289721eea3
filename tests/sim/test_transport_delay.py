"""A transport delay tau in the measurement, run as tau more delay of u, against an explicit delayed-measurement loop.

The explicit loop below integrates the frictionless plant exactly between events (scipy's
expm, not the package's ZOH) and gives the controller at t_k the gyro reading of t_k - tau.
The simulator instead reads the gyro at t_k and applies u_k at t_k + delta + tau. For an LTI
loop at cmd = 0 the two are one loop on sampling grids shifted by tau: the same controls
u_k, and the simulator's LOS rate at t_k is the explicit loop's at t_k - tau.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg

from gimbalstab.controllers import PaperLQG
from gimbalstab.design import design_scenario
from gimbalstab.errors import ConfigError
from gimbalstab.model.lti import delay_lag
from gimbalstab.model.plant import scenario_model
from gimbalstab.sim import sampled_plant, simulate
from gimbalstab.sim.batch import simulate_batch, simulate_compiled
from gimbalstab.design import lqg_fixed_gain
from tests._helpers import error_lines, load, run_cli

T = 0.0025  # s, the brassboard's period


def _exact(A: np.ndarray, B: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    M = np.zeros((A.shape[0] + 1, A.shape[0] + 1))
    M[:-1, :-1], M[:-1, -1] = A, B
    E = scipy.linalg.expm(M * dt)
    return E[:-1, :-1], E[:-1, -1]


def explicit_delayed_measurement(scenario, controller, *, duration: float, rng: np.random.Generator):
    """(u_k, LOS rate at t_k - tau) of the loop whose z_k reads the gyro at t_k - tau (0 before t = 0)."""
    p = scenario_model(scenario).plant()  # u (V) to [LOS rate, gyro rate], frictionless
    A, B, C = p.A, p.B[:, 0], p.C
    tau, delta = scenario.gyro.transport_delay, scenario.sampling.delay
    noise = sampled_plant(scenario).gyro_noise.sample(int(round(duration / T)), T, rng.spawn(2)[1])
    eg, kg = scenario.gyro.error_gain, scenario.gyro.scale_factor
    x, now, u_held, pending = np.zeros(A.shape[0]), 0.0, 0.0, []  # pending: (time, u) switches ahead

    def advance_to(t: float) -> None:
        nonlocal x, now, u_held
        while pending and pending[0][0] <= t:
            ts, us = pending.pop(0)
            if ts > now:
                Phi, G = _exact(A, B, ts - now)
                x, now = Phi @ x + G * u_held, ts
            u_held = us
        if t > now:
            Phi, G = _exact(A, B, t - now)
            x, now = Phi @ x + G * u_held, t

    controller.reset()
    us, los = [], []
    for k in range(len(noise.voltage)):
        t_read = k * T - tau
        reading = los_at = 0.0
        if t_read >= 0.0:
            advance_to(t_read)
            reading, los_at = float(C[1] @ x), float(C[0] @ x)
        u = controller.step(eg * (0.0 - kg * reading) + noise.voltage[k], 0.0)
        pending.append((k * T + delta, u))
        us.append(u)
        los.append(los_at)
    return np.array(us), np.array(los)


def robust_design():
    """A delay-aware LQG for delta = T with LTR, whose loop is stable at every delay tested here (radius 0.996)."""
    s = load({"regulator": {"control_weight": 1e-3}, "sampling": {"delay": T}})
    return design_scenario(s, delay_aware=True, input_noise_psd=100.0)


@pytest.mark.parametrize(
    "tau, delta",
    [(0.4 * T, 0.3 * T), (1.3 * T + 1e-6, 0.0), (2.0 * T, 0.5 * T), (2.0 * T, 0.0), (3.0 * T, T)],
    ids=["within_a_sample", "one_sample_and_a_split", "two_samples_and_a_split", "two_samples", "three_plus_delta_T"],
)
def test_transport_delay_equals_an_explicit_delayed_measurement(tau: float, delta: float) -> None:
    s = load({"gyro": {"transport_delay": tau}, "sampling": {"delay": delta}})
    design = robust_design()  # any fixed controller: the claim is about the loop, not the design
    want_u, want_los = explicit_delayed_measurement(s, PaperLQG(design), duration=0.5, rng=np.random.default_rng(3))
    plant = sampled_plant(s, friction=False, base_motion=False)
    assert plant.delay == pytest.approx(tau + delta, rel=1e-15)
    late = np.arange(len(want_u)) * T >= tau - 1e-12  # the explicit loop's LOS rate exists from t = tau on
    for engine in ("reference", "compiled"):
        r = simulate(plant, PaperLQG(design), duration=0.5, rng=np.random.default_rng(3), engine=engine)
        np.testing.assert_allclose(r.control, want_u, rtol=0.0, atol=1e-12 * np.max(np.abs(want_u)), err_msg=engine)
        np.testing.assert_allclose(r.los_rate[late], want_los[late], rtol=0.0,
                                   atol=1e-12 * np.max(np.abs(want_los)), err_msg=engine)
    assert np.max(np.abs(want_los)) > 1e-5  # the gyro noise moved the loop


def test_kernel_equals_the_reference_with_friction_and_base_motion_over_whole_samples() -> None:
    from tests.sim.test_kernel import SLOPE, assert_close, both

    s = load({"gyro": {"transport_delay": 1.3 * T + 1e-6}, "actuator": {"electrical_pole_hz": 300.0}})
    plant = sampled_plant(s)
    assert plant.lag == 1 and plant.split is not None
    fast, ref = both(plant, PaperLQG(robust_design()), duration=0.6)
    assert_close(fast, ref, friction_slope=SLOPE)
    form = lqg_fixed_gain(robust_design(), friction_estimate=True)
    b = simulate_batch([plant], [form], duration=0.3, rngs=[np.random.default_rng(8)], discard=0.0,
                       signals=("los_rate",))
    one = simulate_compiled(plant, form, duration=0.3, rng=np.random.default_rng(8))
    np.testing.assert_array_equal(b.signals["los_rate"][0], one.los_rate)


def test_a_negative_transport_delay_is_refused_naming_its_key(tmp_path, capsys) -> None:
    with pytest.raises(ConfigError, match=r"^gyro\.transport_delay: must be >= 0, found -0\.001$"):
        load({"gyro": {"transport_delay": -0.001}})
    path = tmp_path / "bad.toml"
    path.write_text("[gyro]\ntransport_delay = -0.001\n")
    code, _, err = run_cli(["simulate", "--config", str(path), "--duration", "1"], capsys)
    lines = error_lines(err)
    assert code == 2 and len(lines) == 1 and "gyro.transport_delay" in lines[0], err


@pytest.mark.parametrize("tau", [0.6 * T, 1.4 * T, 2.0 * T])
def test_a_delay_aware_design_for_the_loop_delay_stabilises_it(tau: float) -> None:
    """With tau folded into the loop delay, the delay-aware LQG (past controls as states beyond T) is stable there."""
    s = load({"gyro": {"transport_delay": tau}, "sampling": {"delay": 0.5 * T}, "regulator": {"control_weight": 1e-5}})
    d = design_scenario(s, delay_aware=True, input_noise_psd=100.0)
    lag, rest = delay_lag(tau + 0.5 * T, period=T)
    assert d.plant.delay == pytest.approx(tau + 0.5 * T) and len(d.plant.states.past_controls) == lag + (rest > 0)
    from gimbalstab.analysis.loop import fixed_gain_loop

    loop = fixed_gain_loop(s, d.controller(), delay=0.5 * T)
    assert max(abs(np.linalg.eigvals(loop._delayed_matrix(tau + 0.5 * T)))) < 1.0
    free = max(abs(np.linalg.eigvals(fixed_gain_loop(s, design_scenario(s).controller())._delayed_matrix(tau + 0.5 * T))))
    assert free > 1.0  # the paper's design does not survive this delay
    plant = sampled_plant(s)
    r = simulate(plant, PaperLQG(d), duration=1.0, rng=np.random.default_rng(2))
    assert r.diverged_at is None and np.std(r.los_rate[r.time > 0.5]) < 0.02  # the base rate's rms is 89 mrad/s
    # eq. (16) with past controls as states: u = -G x (true state) leaves no LOS rate under a constant T_f
    p, sm = d.plant, d.plant.states
    assert not p.delayed and d.previous_control_gain == 0.0  # every delayed control is a state now
    x = np.zeros(len(d.G))
    x[sm.friction] = 4.47
    for _ in range(4000):
        x = p.Ad @ x + p.B0 * float(-d.G @ x)
    assert abs(x[sm.los_rate]) < 1e-12
    x[:] = 0.0
    x[sm.friction] = 4.47
    G = d.G.copy()
    G[sm.friction] = -1.0 / s.actuator.torque_gain  # without the past controls' share
    for _ in range(4000):
        x = p.Ad @ x + p.B0 * float(-G @ x)
    assert abs(x[sm.los_rate]) > 1e-4
