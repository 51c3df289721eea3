"""Gyro models: the paper's white noise (default) and an inertial gyro's error terms; Allan deviation.

Both models share the interface of :mod:`gimbalstab.model.noise`: ``sample(n, period,
rng) -> GyroSamples`` before a run, and ``measure(true_rate, rate_error)`` per sample, so a
simulator reads ``z_k = 10 (cmd_k - K_G measure(x4_k, rate_error_k)) + voltage_k``. For
the default white model ``measure`` returns x4 unchanged and the voltage is exactly
:meth:`WhiteGyroNoise.generate`'s.
"""

from __future__ import annotations

from gimbalstab.model.gyro.allan import AllanDeviation, allan_deviation
from gimbalstab.model.gyro.inertial import InertialGyro, angle_random_walk, gauss_markov, quantize
from gimbalstab.model.noise import GyroSamples, WhiteGyroNoise
from gimbalstab.params import GyroNoiseParams


def gyro_noise_model(p: GyroNoiseParams) -> WhiteGyroNoise | InertialGyro:
    """The gyro model that ``p.model`` names.

    Examples
    --------
    >>> from gimbalstab.params import GyroNoiseParams
    >>> type(gyro_noise_model(GyroNoiseParams(psd=5e-7))).__name__
    'WhiteGyroNoise'
    """
    if p.model == "inertial":
        return InertialGyro.from_params(p.psd, p.inertial)
    return WhiteGyroNoise.from_params(p)


__all__ = [
    "AllanDeviation",
    "GyroSamples",
    "InertialGyro",
    "WhiteGyroNoise",
    "allan_deviation",
    "angle_random_walk",
    "gauss_markov",
    "gyro_noise_model",
    "quantize",
]
