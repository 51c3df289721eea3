"""The sampled-data loop: reproducibility, disturbance statistics, results I/O, error paths."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import scipy.integrate
import scipy.linalg

from gimbalstab.controllers import NoControl, PaperLQG
from gimbalstab.design import LQGDesign
from gimbalstab.errors import SimulationError
from gimbalstab.model import basemotion
from gimbalstab.model.basemotion import ShapedBaseMotion, shaping_filter
from gimbalstab.params import Scenario
from gimbalstab.sim import Command, SampledPlant, SimResult, sampled_plant, simulate
from gimbalstab.sim.results import SIGNALS


def eq17_variance_lyapunov(scenario: Scenario) -> float:
    """Stationary variance of eq. (17) driven by white noise of two-sided PSD q: A P + P A' + q B B' = 0."""
    f = shaping_filter(scenario.base_motion)
    q = scenario.base_motion.drive_psd
    P = scipy.linalg.solve_continuous_lyapunov(f.A, -q * f.B @ f.B.T)
    return float((f.C @ P @ f.C.T)[0, 0])


def eq17_variance_quad(scenario: Scenario) -> float:
    """The same from the printed transfer function: int_{-inf}^{inf} q |H(j 2 pi f)|^2 df."""
    p = scenario.base_motion
    w1, w2 = 2 * np.pi * p.frequency1_hz, 2 * np.pi * p.frequency2_hz

    def psd(f: float) -> float:
        s = 2j * np.pi * f
        H = p.gain * s**2 * (p.lead_time_constant * s + 1) / (
            (s**2 / w1**2 + 2 * p.damping1 * s / w1 + 1) * (s**2 / w2**2 + 2 * p.damping2 * s / w2 + 1)
        )
        return p.drive_psd * abs(H) ** 2

    low, _ = scipy.integrate.quad(psd, 0.0, 10.0, points=[0.435, 1.4], epsabs=0.0, epsrel=1e-10, limit=200)
    high, _ = scipy.integrate.quad(psd, 10.0, np.inf, epsabs=0.0, epsrel=1e-10, limit=200)
    return 2.0 * (low + high)  # the PSD is even in f


def quiet_plant(scenario: Scenario, **on: bool) -> SampledPlant:
    """The plant with every disturbance off except those named in ``on``."""
    kwargs = {"friction": False, "base_motion": False, "gyro_noise": False}
    kwargs.update(on)
    return sampled_plant(scenario, **kwargs)


def assert_results_identical(a: SimResult, b: SimResult) -> None:
    for name in SIGNALS + ("substep_time", "substep_los_rate"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    assert a.diverged_at == b.diverged_at and a.meta == b.meta


def test_same_seed_is_bit_identical(scenario: Scenario, design: LQGDesign) -> None:
    plant = sampled_plant(scenario)
    cmd = Command.rate_step(0.05, scale_factor=scenario.gyro.scale_factor, start=0.1)
    a = simulate(plant, PaperLQG(design), duration=0.5, rng=np.random.default_rng(7), command=cmd)
    b = simulate(plant, PaperLQG(design), duration=0.5, rng=np.random.default_rng(7), command=cmd)
    assert_results_identical(a, b)
    assert np.all(np.isfinite(a.los_rate)) and a.diverged_at is None


def test_different_seeds_differ(scenario: Scenario, design: LQGDesign) -> None:
    plant = sampled_plant(scenario)
    a = simulate(plant, PaperLQG(design), duration=0.5, rng=np.random.default_rng(7))
    b = simulate(plant, PaperLQG(design), duration=0.5, rng=np.random.default_rng(8))
    for name in ("base_rate", "measurement", "control"):
        assert not np.any(getattr(a, name) == getattr(b, name)), name
    assert a.los_rate[0] == b.los_rate[0] == 0.0  # both start at rest
    assert not np.any(a.los_rate[1:] == b.los_rate[1:])
    assert a.meta == b.meta


def test_disturbance_streams_do_not_depend_on_controller(scenario: Scenario, design: LQGDesign) -> None:
    plant = sampled_plant(scenario)
    a = simulate(plant, PaperLQG(design), duration=0.25, rng=np.random.default_rng(3))
    b = simulate(plant, NoControl(period=plant.period), duration=0.25, rng=np.random.default_rng(3))
    np.testing.assert_array_equal(a.base_rate, b.base_rate)


def test_base_motion_stationary_rms_matches_eq17(scenario: Scenario) -> None:
    var_lyap, var_quad = eq17_variance_lyapunov(scenario), eq17_variance_quad(scenario)
    np.testing.assert_allclose(var_quad, var_lyap, rtol=1e-6, atol=0.0)  # the two oracles agree
    rms = sampled_plant(scenario).base_motion.stationary_rms
    np.testing.assert_allclose(rms**2, var_lyap, rtol=1e-3, atol=0.0)


def test_base_motion_long_record_variance(scenario: Scenario) -> None:
    # 4000 s at the sample period (1.6e6 samples): the relative spread of the sample
    # variance is about 1.3 % (3.8 % over 400 s), so 10 % is a wide margin.
    gen = ShapedBaseMotion.build(scenario.base_motion, substep=scenario.sampling.period)
    np.testing.assert_allclose(gen.stationary_rms**2, eq17_variance_lyapunov(scenario), rtol=1e-3, atol=0.0)
    y = gen.generate(1_600_000, np.random.default_rng(2024))
    assert abs(np.mean(y)) < 0.05 * gen.stationary_rms
    np.testing.assert_allclose(np.var(y), gen.stationary_rms**2, rtol=0.10, atol=0.0)


def test_base_motion_generator_matches_state_recursion(scenario: Scenario) -> None:
    # The modal lfilter path against x' = Phi x + gamma w at the plant's substep, with the
    # same draws: x0 ~ N(0, P_stationary) first, then the held drive w (one per substep).
    gen = sampled_plant(scenario).base_motion
    n = 20_000
    y = gen.generate(n, np.random.default_rng(11))
    rng = np.random.default_rng(11)
    x = basemotion.draw_stationary(gen.stationary_cov, rng)
    w = np.sqrt(gen.drive_variance) * rng.standard_normal(n)
    Phi, gamma, c = gen.filter.A, gen.filter.B[:, 0], gen.filter.C[0]
    ref = np.empty(n)
    for j in range(n):
        ref[j] = c @ x
        x = Phi @ x + gamma * w[j]
    np.testing.assert_allclose(y, ref, rtol=0.0, atol=1e-9 * gen.stationary_rms)
    assert gen.drive_variance == pytest.approx(0.5 / (scenario.sampling.period / scenario.sampling.substeps), rel=1e-12)


def test_gyro_noise_std(scenario: Scenario) -> None:
    T = scenario.sampling.period
    expected = np.sqrt(scenario.gyro_noise.psd / T)  # sqrt(R/T)
    assert expected == pytest.approx(14.142e-3, rel=1e-4)  # about 14.1 mV (docs/model.md)
    n = 200_000
    noise = sampled_plant(scenario).gyro_noise.generate(n, T, np.random.default_rng(9))
    # Within 5 standard errors: sigma / sqrt(2 n) for the standard deviation of normal draws,
    # sigma / sqrt(n) for their mean.
    assert abs(np.std(noise) - expected) < 5 * expected / np.sqrt(2 * n)
    assert abs(np.mean(noise)) < 5 * expected / np.sqrt(n)


def test_gyro_noise_reaches_the_measurement(scenario: Scenario) -> None:
    # Only noise on, no control: the state stays at zero, so z is the noise itself.
    plant = quiet_plant(scenario, gyro_noise=True)
    r = simulate(plant, NoControl(period=plant.period), duration=5.0, rng=np.random.default_rng(4))
    np.testing.assert_array_equal(r.los_rate, np.zeros(2000))
    expected = np.sqrt(scenario.gyro_noise.psd / scenario.sampling.period)
    assert abs(np.std(r.measurement) - expected) < 5 * expected / np.sqrt(2 * 2000)  # 5 standard errors


def test_everything_off_stays_exactly_zero(scenario: Scenario, design: LQGDesign) -> None:
    plant = quiet_plant(scenario)
    r = simulate(plant, PaperLQG(design), duration=0.5, rng=np.random.default_rng(1), record_substeps=True)
    for name in ("los_rate", "base_rate", "control", "friction", "friction_estimate", "command", "measurement"):
        np.testing.assert_array_equal(getattr(r, name), np.zeros(200), err_msg=name)
    np.testing.assert_array_equal(r.substep_los_rate, np.zeros(200 * 64))


def test_friction_on_but_at_rest_stays_zero(scenario: Scenario, design: LQGDesign) -> None:
    # T_f(0) = 0: with no base motion, noise or command, friction cannot start a motion.
    plant = quiet_plant(scenario, friction=True)
    r = simulate(plant, PaperLQG(design), duration=0.25, rng=np.random.default_rng(1))
    np.testing.assert_array_equal(r.los_rate, np.zeros(100))
    np.testing.assert_array_equal(r.friction, np.zeros(100))


def test_save_load_round_trip_is_exact(scenario: Scenario, design: LQGDesign, tmp_path: Path) -> None:
    plant = sampled_plant(scenario)
    cmd = Command.rate_step(0.05, scale_factor=scenario.gyro.scale_factor, start=0.1)
    r = simulate(plant, PaperLQG(design), duration=0.25, rng=np.random.default_rng(6), command=cmd, record_substeps=True)
    r.save(tmp_path / "lqg")
    assert_results_identical(SimResult.load(tmp_path / "lqg"), r)
    # NaN friction estimates (no estimator) and no substeps survive too.
    n = simulate(plant, NoControl(period=plant.period), duration=0.1, rng=np.random.default_rng(6))
    n.save(tmp_path / "none")
    loaded = SimResult.load(tmp_path / "none")
    assert np.all(np.isnan(loaded.friction_estimate)) and loaded.substep_time.shape == (0,)
    for name in SIGNALS:
        np.testing.assert_array_equal(getattr(loaded, name), getattr(n, name), err_msg=name)


def test_controller_period_mismatch_raises(scenario: Scenario) -> None:
    plant = sampled_plant(scenario)
    with pytest.raises(SimulationError, match=r"controller period 0\.005 s differs .* 0\.0025 s"):
        simulate(plant, NoControl(period=0.005), duration=0.1, rng=np.random.default_rng(0))


@pytest.mark.parametrize("duration", [0.0, -1.0])
def test_nonpositive_duration_raises(scenario: Scenario, duration: float) -> None:
    plant = sampled_plant(scenario)
    with pytest.raises(SimulationError, match="duration must be > 0"):
        simulate(plant, NoControl(period=plant.period), duration=duration, rng=np.random.default_rng(0))


def test_rate_step_command_units(scenario: Scenario) -> None:
    # docs/model.md: the command is in gyro volts, 0.05 rad/s is cmd = 0.4365 V.
    cmd = Command.rate_step(0.05, scale_factor=scenario.gyro.scale_factor, start=0.01)
    assert cmd.amplitude == pytest.approx(0.4365, rel=1e-12)
    np.testing.assert_allclose(
        cmd.sample(np.array([0.0, 0.005, 0.01, 1.0])), [0.0, 0.0, 0.4365, 0.4365], rtol=1e-12, atol=0.0
    )
