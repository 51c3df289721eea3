"""Gyro models: Allan-deviation signatures (ARW slope -1/2, Gauss-Markov closed form), exact
quantisation and scale factor, and the default white noise unchanged."""

from __future__ import annotations

import numpy as np
import pytest

from gimbalstab.errors import ConfigError
from gimbalstab.model.gyro import (
    InertialGyro,
    WhiteGyroNoise,
    allan_deviation,
    angle_random_walk,
    gauss_markov,
    gyro_noise_model,
    quantize,
)
from gimbalstab.params import GyroNoiseParams
from gimbalstab.params_library import InertialGyroParams

T = 0.0025  # s


def test_allan_deviation_of_a_rate_ramp_is_tau_over_root_two():
    # rate = R t: every second difference of the integrated angle is R tau^2 exactly.
    ad = allan_deviation(0.3 * np.arange(1000) * T, sample_period=T, cluster_sizes=np.array([1, 7, 100, 499]))
    np.testing.assert_allclose(ad.deviation, 0.3 * ad.tau / np.sqrt(2), rtol=1e-9)
    np.testing.assert_array_equal(ad.count, 1001 - 2 * np.array([1, 7, 100, 499]))


def test_angle_random_walk_has_the_minus_half_slope_and_level_n():
    N = 2.9e-5  # rad/sqrt(s)
    x = angle_random_walk(2**18, coefficient=N, period=T, rng=np.random.default_rng(11))
    ad = allan_deviation(x, sample_period=T)
    assert ad.slope(tau_min=10 * T, tau_max=len(x) * T / 100) == pytest.approx(-0.5, abs=0.03)
    at_1s = np.interp(0.0, np.log(ad.tau), np.log(ad.deviation))  # log sigma at tau = 1 s
    assert np.exp(at_1s) == pytest.approx(N, rel=0.05)  # sigma(tau) = N / sqrt(tau)


def test_gauss_markov_bias_matches_its_allan_closed_form():
    sigma, tc = 1e-4, 1.0
    b = gauss_markov(2**20, sigma=sigma, time_constant=tc, period=T, rng=np.random.default_rng(5))
    assert np.std(b) == pytest.approx(sigma, rel=0.05)
    ad = allan_deviation(b, sample_period=T)
    keep = (ad.tau >= 4 * T) & (ad.tau <= 10 * tc)
    tau = ad.tau[keep]
    # IEEE 952: q_c^2 = 2 sigma^2 / T_c; sigma_A^2 = (q_c T_c)^2/tau [1 - T_c/(2 tau)(3 - 4 e^-x + e^-2x)], x = tau/T_c.
    x = tau / tc
    theory = np.sqrt(2 * sigma**2 * tc / tau * (1 - (3 - 4 * np.exp(-x) + np.exp(-2 * x)) / (2 * x)))
    np.testing.assert_allclose(ad.deviation[keep], theory, rtol=0.05)


def test_quantisation_steps_are_exact():
    q = 5e-5
    ramp = np.linspace(-3.2e-4, 3.2e-4, 20001)
    out = np.asarray(quantize(ramp, q))
    k = np.round(out / q)
    np.testing.assert_array_equal(out, q * k)  # every output is an integer multiple of q
    assert np.all(np.abs(out - ramp) <= 0.5 * q * (1 + 1e-12))
    jumps = np.diff(out)[np.diff(out) != 0]
    np.testing.assert_allclose(jumps, q, rtol=1e-12)  # monotone staircase of steps of exactly q
    assert set(k.astype(int)) == set(range(-6, 7))
    assert quantize(1.23e-4, 0.0) == 1.23e-4


def test_scale_factor_error_and_quantum_in_the_reading():
    g = InertialGyro(white=WhiteGyroNoise(psd=0.0), angle_random_walk=0.0, bias_sigmas=(), bias_time_constants=(),
                     rate_quantum=0.0, scale_factor_error=5e-4)
    rates = np.array([-0.2, 0.0, 0.05, 1.0])
    np.testing.assert_allclose(g.measure(rates, 0.0), 1.0005 * rates, rtol=1e-15)
    gq = InertialGyro(white=WhiteGyroNoise(psd=0.0), angle_random_walk=0.0, bias_sigmas=(), bias_time_constants=(),
                      rate_quantum=1e-3, scale_factor_error=0.0)
    np.testing.assert_allclose(gq.measure(np.array([0.0124, -0.0004]), np.array([0.0002, 0.0])), [0.013, -0.0], atol=1e-18)
    np.testing.assert_array_equal(gq.measure_params, [1.0, 1e-3])


def test_default_gyro_is_the_papers_white_noise_bit_for_bit():
    model = gyro_noise_model(GyroNoiseParams(psd=5e-7))
    assert isinstance(model, WhiteGyroNoise)
    s = model.sample(1000, T, np.random.default_rng(9))
    np.testing.assert_array_equal(s.voltage, np.sqrt(5e-7 / T) * np.random.default_rng(9).standard_normal(1000))
    assert np.all(s.rate_error == 0.0)
    x4 = np.random.default_rng(0).standard_normal(10)
    assert model.measure(x4, s.rate_error[:10]) is x4


def test_inertial_gyro_keeps_the_white_voltage_and_separates_its_streams():
    p = InertialGyroParams()
    g = gyro_noise_model(GyroNoiseParams(psd=5e-7, model="inertial", inertial=p))
    assert isinstance(g, InertialGyro)
    s = g.sample(4000, T, np.random.default_rng(9))
    np.testing.assert_array_equal(s.voltage, WhiteGyroNoise(psd=5e-7).generate(4000, T, np.random.default_rng(9)))
    # The random walk and each bias term come from their own child stream, in order.
    streams = np.random.default_rng(9).spawn(3)
    expected = angle_random_walk(4000, coefficient=p.angle_random_walk, period=T, rng=streams[0])
    for sigma, tau, stream in zip(p.bias_sigmas, p.bias_time_constants, streams[1:]):
        expected += gauss_markov(4000, sigma=sigma, time_constant=tau, period=T, rng=stream)
    np.testing.assert_array_equal(s.rate_error, expected)
    no_bias = InertialGyro.from_params(5e-7, InertialGyroParams(bias_sigmas=(), bias_time_constants=()))
    np.testing.assert_array_equal(
        no_bias.sample(4000, T, np.random.default_rng(9)).rate_error,
        angle_random_walk(4000, coefficient=p.angle_random_walk, period=T, rng=np.random.default_rng(9).spawn(1)[0]),
    )


def test_allan_rejects_bad_cluster_sizes():
    with pytest.raises(ConfigError, match=r"cluster sizes must lie in 1\.\.4"):
        allan_deviation(np.zeros(10), sample_period=T, cluster_sizes=np.array([5]))
