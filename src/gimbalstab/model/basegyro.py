"""A rate gyro on the base and the friction feed-forward it drives (docs/base-sensor.md).

The base gyro reads z_b,k = theta_dot_B(t_k) + n_k (rad/s), n_k white, from a random stream of
its own. The friction's relative rate is the LOS rate less the base rate, and the loop holds
the LOS rate near the command, so the relative rate is predicted as ``cmd_k / K_G - z_b,k``
(the base rate extrapolated ``lead_time`` s ahead by the last two readings, for a delayed
loop), and the friction as the smoothed Coulomb (+ viscous) law of
:mod:`gimbalstab.model.friction.coulomb` at that rate::

    T_ff,k = T_o sat(v_hat / eps) + b v_hat,   u_ff,k = T_ff,k / (K_c K_T)

:func:`feedforward_torque` is the one implementation: the reference loop calls it as Python,
the compiled kernel compiles it in (``register_jitable``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np
from numba.extending import register_jitable

from gimbalstab.model.friction.coulomb import coulomb_viscous_step
from gimbalstab.params import Scenario

#: The layout of :attr:`BaseGyroFeedforward.params`.
FF_TO, FF_EPS, FF_B, FF_LEAD, FF_INV_KG = 0, 1, 2, 3, 4
FF_NPARAM = 5


@register_jitable
def feedforward_torque(p: Any, cmd: float, reading: float, previous: float) -> float:
    """T_ff (in-oz) from the command (V), this sample's base-gyro reading and the last one (rad/s).

    ``p`` is :attr:`BaseGyroFeedforward.params`; ``previous`` is NaN at the first sample
    (no extrapolation then).
    """
    base = reading
    if p[3] != 0.0 and previous == previous:  # v_B(t_k + lead) ~ z_b,k + lead (z_b,k - z_b,k-1) / T
        base = reading + p[3] * (reading - previous)
    rel = cmd * p[4] - base  # the predicted relative rate: the commanded LOS rate less the base rate
    return coulomb_viscous_step(p, rel, 0.0, 0.0, 0.0)[0]


@dataclass(frozen=True)
class BaseGyroFeedforward:
    """The base gyro's noise and the feed-forward's constants, as the simulators run them.

    Attributes
    ----------
    noise_sd
        sd of n_k, rad/s per sample.
    coulomb_torque, smoothing_rate, viscous_coefficient
        T_o (in-oz), eps (rad/s) and b (in-oz s/rad) of the predicted friction.
    lead_time
        s: how far ahead the base rate is extrapolated.
    period
        T, s.
    scale_factor
        K_G, V/(rad/s): the command is in gyro volts.
    torque_gain
        K_c K_T, in-oz/V.

    Examples
    --------
    >>> ff = BaseGyroFeedforward(noise_sd=0.0, coulomb_torque=4.47, smoothing_rate=1e-3, viscous_coefficient=0.0,
    ...                          lead_time=0.0, period=0.0025, scale_factor=8.73, torque_gain=2.0)
    >>> ff.torque(cmd=0.0, reading=0.1, previous=math.nan)  # the base turns forward: the gimbal slips back
    -4.47
    """

    noise_sd: float  # rad/s
    coulomb_torque: float  # in-oz
    smoothing_rate: float  # rad/s
    viscous_coefficient: float  # in-oz s/rad
    lead_time: float  # s
    period: float  # s
    scale_factor: float  # V/(rad/s)
    torque_gain: float  # in-oz/V

    @classmethod
    def from_scenario(cls, scenario: Scenario, *, scale_factor: float, torque_gain: float) -> BaseGyroFeedforward:
        """The scenario's ``[base_gyro]`` (its NaN levels from ``[friction]``) on a plant with these gains."""
        b, T = scenario.base_gyro, scenario.sampling.period
        t_o, eps = b.levels(coulomb_torque=scenario.friction.coulomb_torque,
                            smoothing_rate=scenario.friction.smoothing_rate)
        return cls(noise_sd=math.sqrt(b.psd / T) / scale_factor, coulomb_torque=t_o, smoothing_rate=eps,
                   viscous_coefficient=b.viscous_coefficient, lead_time=b.lead_time, period=T,
                   scale_factor=scale_factor, torque_gain=torque_gain)

    @property
    def params(self) -> np.ndarray:
        """``[T_o, eps, b, lead / T, 1 / K_G]``: what :func:`feedforward_torque` reads."""
        return np.array([self.coulomb_torque, self.smoothing_rate, self.viscous_coefficient,
                         self.lead_time / self.period, 1.0 / self.scale_factor])

    def noise(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """n_k of ``n`` samples, rad/s (the run's base-gyro stream)."""
        return self.noise_sd * rng.standard_normal(n)

    def torque(self, *, cmd: float, reading: float, previous: float) -> float:
        """T_ff, in-oz (:func:`feedforward_torque`)."""
        return float(feedforward_torque(self._p, cmd, reading, previous))

    @cached_property
    def _p(self) -> tuple[float, ...]:
        return tuple(float(v) for v in self.params)
