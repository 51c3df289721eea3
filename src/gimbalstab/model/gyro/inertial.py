"""Rate-domain gyro error terms (IEEE Std 952 style) and the gyro that combines them."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.signal

from gimbalstab.model.noise import GyroSamples, WhiteGyroNoise
from gimbalstab.params_library import InertialGyroParams

Array = np.ndarray


def angle_random_walk(n: int, *, coefficient: float, period: float, rng: np.random.Generator) -> Array:
    """White rate noise of two-sided PSD N^2, held per sample: ``n`` samples, rad/s.

    Its Allan deviation is N / sqrt(tau) (slope -1/2).

    Parameters
    ----------
    coefficient
        N, rad/s/sqrt(Hz) = rad/sqrt(s).
    period
        Sample period T, s: each sample is N(0, N^2 / T).
    """
    return (coefficient / np.sqrt(period)) * rng.standard_normal(n)


def gauss_markov(n: int, *, sigma: float, time_constant: float, period: float, rng: np.random.Generator) -> Array:
    """First-order Gauss-Markov bias, exactly discretised and started stationary: ``n`` samples, rad/s.

    b_k = phi b_{k-1} + sigma sqrt(1 - phi^2) w_k, phi = exp(-T / tau_c), b_0 ~ N(0, sigma^2).

    Parameters
    ----------
    sigma
        Stationary standard deviation, rad/s.
    time_constant
        Correlation time tau_c, s.
    period
        Sample period T, s.
    """
    phi = np.exp(-period / time_constant)
    w = rng.standard_normal(n)
    b0 = sigma * w[0]
    if n == 1:
        return np.array([b0])
    drive = sigma * np.sqrt(-np.expm1(-2 * period / time_constant)) * w[1:]
    rest = scipy.signal.lfilter([1.0], [1.0, -phi], drive, zi=[phi * b0])[0]
    return np.concatenate([[b0], rest])


def quantize(rate: float | Array, quantum: float) -> float | Array:
    """Round a rate to the nearest multiple of ``quantum`` (rad/s); 0 switches it off."""
    if quantum == 0.0:
        return rate
    return quantum * np.round(np.asarray(rate) / quantum)


@dataclass(frozen=True)
class InertialGyro:
    """The paper's white noise on z plus the rate-domain terms of an inertial gyro.

    The reading is Q((1 + s) omega + n_ARW + sum_i b_i), with omega the true gyro rate x4,
    s the scale-factor error, n_ARW the angle random walk, b_i Gauss-Markov bias terms
    (a sum of them with spread time constants approximates a flat bias-instability
    floor) and Q rounding to ``rate_quantum``.

    Kernel layout: ``measure`` uses ``[1 + s, rate_quantum]``; the noise is drawn up front.

    Parameters
    ----------
    white
        The paper's v_k on z.
    angle_random_walk
        N, rad/sqrt(s).
    bias_sigmas, bias_time_constants
        Stationary std (rad/s) and correlation time (s) of each bias term.
    rate_quantum
        Rate quantum, rad/s (0: none).
    scale_factor_error
        s, dimensionless.
    """

    white: WhiteGyroNoise
    angle_random_walk: float  # rad/sqrt(s)
    bias_sigmas: tuple[float, ...]  # rad/s
    bias_time_constants: tuple[float, ...]  # s
    rate_quantum: float  # rad/s
    scale_factor_error: float  # -

    @classmethod
    def from_params(cls, psd: float, p: InertialGyroParams) -> InertialGyro:
        return cls(
            white=WhiteGyroNoise(psd=psd),
            angle_random_walk=p.angle_random_walk,
            bias_sigmas=p.bias_sigmas,
            bias_time_constants=p.bias_time_constants,
            rate_quantum=p.rate_quantum,
            scale_factor_error=p.scale_factor_error,
        )

    def sample(self, n: int, period: float, rng: np.random.Generator) -> GyroSamples:
        """Noise of ``n`` samples of period ``period`` (s).

        The white voltage is drawn first, exactly as :class:`WhiteGyroNoise` draws it; the
        random walk and each bias term then draw from their own children of ``rng``, so
        switching one term on or off leaves the others' numbers unchanged.
        """
        voltage = self.white.generate(n, period, rng)
        streams = rng.spawn(1 + len(self.bias_sigmas))
        rate = angle_random_walk(n, coefficient=self.angle_random_walk, period=period, rng=streams[0])
        for sigma, tau, stream in zip(self.bias_sigmas, self.bias_time_constants, streams[1:]):
            rate += gauss_markov(n, sigma=sigma, time_constant=tau, period=period, rng=stream)
        return GyroSamples(voltage=voltage, rate_error=rate)

    def measure(self, true_rate: float | Array, rate_error: float | Array) -> float | Array:
        """The gyro's rate reading, rad/s, from the true rate and the sample's rate error (rad/s)."""
        return quantize((1.0 + self.scale_factor_error) * np.asarray(true_rate) + rate_error, self.rate_quantum)

    @property
    def measure_params(self) -> Array:
        """``[1 + scale_factor_error, rate_quantum]`` for a kernel."""
        return np.array([1.0 + self.scale_factor_error, self.rate_quantum])
