"""Gyro (sensor) noise generators."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gimbalstab.params import GyroNoiseParams


@dataclass(frozen=True)
class WhiteGyroNoise:
    """Band-limited white noise on z, held per sample: v_k ~ N(0, R / T) (eq. 9).

    Parameters
    ----------
    psd
        R, two-sided, V^2/Hz.
    """

    psd: float  # V^2/Hz

    @classmethod
    def from_params(cls, p: GyroNoiseParams) -> WhiteGyroNoise:
        return cls(psd=p.psd)

    def generate(self, n: int, period: float, rng: np.random.Generator) -> np.ndarray:
        """``n`` samples of v_k, V."""
        return np.sqrt(self.psd / period) * rng.standard_normal(n)
