"""Gyro (sensor) noise: the paper's white noise on z, and the sample container of every gyro model.

Every gyro model (this one and those of :mod:`gimbalstab.model.gyro`) offers

- ``sample(n, period, rng) -> GyroSamples``: the per-sample noise, drawn up front;
- ``measure(true_rate, rate_error)``: the gyro's rate reading from the true gyro rate x4.

A simulator then reads ``z_k = error_gain (cmd_k - K_G measure(x4_k, rate_error_k)) + voltage_k``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gimbalstab.params import GyroNoiseParams

Array = np.ndarray


@dataclass(frozen=True, eq=False)
class GyroSamples:
    """Noise of ``n`` samples, drawn before a run.

    Attributes
    ----------
    voltage
        Additive noise on z, V, shape (n,): the paper's v_k.
    rate_error
        Additive rate error inside the gyro (random walk, bias), rad/s, shape (n,).
    """

    voltage: Array
    rate_error: Array


@dataclass(frozen=True)
class WhiteGyroNoise:
    """Band-limited white noise on z, held per sample: v_k ~ N(0, R / T) (eq. 9).

    Parameters
    ----------
    psd
        R, two-sided, V^2/Hz. In rate terms it is white noise of two-sided PSD
        R / (10 K_G)^2 (rad/s)^2/Hz, i.e. an angle random walk sqrt(R) / (10 K_G) rad/sqrt(s).

    Examples
    --------
    >>> import numpy as np
    >>> WhiteGyroNoise(psd=5e-7).generate(3, 0.0025, np.random.default_rng(1)).shape
    (3,)
    """

    psd: float  # V^2/Hz

    @classmethod
    def from_params(cls, p: GyroNoiseParams) -> WhiteGyroNoise:
        return cls(psd=p.psd)

    def generate(self, n: int, period: float, rng: np.random.Generator) -> np.ndarray:
        """``n`` samples of v_k, V."""
        return np.sqrt(self.psd / period) * rng.standard_normal(n)

    def sample(self, n: int, period: float, rng: np.random.Generator) -> GyroSamples:
        """:meth:`generate` as the voltage, with no rate error; draws exactly what :meth:`generate` draws."""
        return GyroSamples(voltage=self.generate(n, period, rng), rate_error=np.zeros(n))

    def measure(self, true_rate: float | Array, rate_error: float | Array) -> float | Array:
        """The ideal gyro reads the true rate (rad/s)."""
        return true_rate
