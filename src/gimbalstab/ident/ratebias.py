"""The experiment's rate bias: the gimbal turns steadily, so that the friction never reverses.

The friction's relative rate is the LOS (or bearing) rate less the base rate. Under a
stabilising loop that holds the LOS still, the base motion reverses it thousands of times in
a 30 s experiment, and near each reversal the Coulomb friction responds to the excitation as
an amplitude-dependent damping that no linear plant holds. Held at a constant rate w_0 above
the base rate's largest excursion, the relative rate keeps its sign; the Coulomb friction is
then the constant torque T_o, which the PI's integrator carries and the FRF does not see.

The PI tracks w_0 as a rate command, added to the gyro error it reads (z + 10 K_G w_k, as a
DSP does in software). Before the log starts, w_k ramps from 0 to w_0 as a raised cosine over
:data:`RATE_RAMP_S` and the loop settles (sixteen of its slowest time constants), so the log
holds only the steady slew.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from gimbalstab.controllers.base import Controller
from gimbalstab.errors import ConfigError
from gimbalstab.ident.excitation import Excitation
from gimbalstab.params import Scenario
from gimbalstab.sim import SimResult, sampled_plant

Array = np.ndarray

#: The default rate bias, in multiples of the rms of the base rate and of the rigid body's rate
#: under the excitation together: on the brassboard (89 mrad/s of base rate, 6 mrad/s from a 2 V
#: multisine from 5 Hz) 0.54 rad/s. Over ten 30 s runs the base rate's largest excursion was
#: 4.3 rms; under the bias the LOS rate's own fluctuation is 8 mrad/s rms.
RATE_BIAS_RMS = 6.0

#: The ramp from rest to the rate bias, s (a raised cosine). At 0.55 rad/s over 0.5 s the rate
#: error reached 8.7 V of the PI's 10 V input range on the brassboard; over 1 s, 4.7 V.
RATE_RAMP_S = 1.0


@dataclass(frozen=True, kw_only=True)
class RateBias:
    """A rate command: w_0, its ramp, and the lead-in run before the log starts.

    Attributes
    ----------
    rate
        w_0, rad/s (either sign; 0: none).
    ramp_s
        Length of the raised-cosine ramp from 0 to w_0, s.
    lead_in_s
        The ramp plus the loop's settling, s: simulated (or run on hardware) before the log's
        first sample, with no excitation.
    """

    rate: float  # rad/s
    ramp_s: float  # s
    lead_in_s: float  # s

    def __post_init__(self) -> None:
        for name in ("rate", "ramp_s", "lead_in_s"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ConfigError(f"must be a finite number, found {value!r}", key=f"rate_bias.{name}")
        if self.ramp_s < 0 or self.lead_in_s < self.ramp_s:
            raise ConfigError(f"needs 0 <= ramp_s <= lead_in_s, found {self.ramp_s!r} and {self.lead_in_s!r}",
                              key="rate_bias")

    def lead_in_samples(self, period: float) -> int:
        """Samples of the lead-in at the sample period ``period`` (s)."""
        return int(math.ceil(self.lead_in_s / period - 1e-9)) if self.rate != 0.0 else 0

    def profile(self, *, samples: int, period: float) -> Array:
        """w_k, rad/s, over the lead-in and then ``samples`` samples: shape (lead-in + samples,)."""
        t = np.arange(self.lead_in_samples(period) + samples) * period
        if not self.ramp_s > 0:
            return np.full(len(t), float(self.rate))
        return float(self.rate) * np.where(t < self.ramp_s, 0.5 - 0.5 * np.cos(np.pi * t / self.ramp_s), 1.0)

    def travel_rad(self, duration: float) -> float:
        """The angle the gimbal turns through over the lead-in and ``duration`` s of log, rad."""
        return float(self.rate) * (self.lead_in_s - 0.5 * self.ramp_s + duration)

    def to_meta(self) -> dict[str, float]:
        """The sidecar's ``rate_bias`` entries."""
        return {"rate": float(self.rate), "ramp_s": float(self.ramp_s), "lead_in_s": float(self.lead_in_s)}

    @classmethod
    def from_meta(cls, meta: dict[str, Any]) -> RateBias | None:
        """The rate bias of a log's sidecar; None for a log without one.

        Raises
        ------
        ConfigError
            The sidecar's ``rate_bias`` lacks a finite ``rate``, ``ramp_s`` or ``lead_in_s``.
        """
        bias = meta.get("rate_bias")
        if bias is None:
            return None
        if not isinstance(bias, dict) or not all(k in bias for k in ("rate", "ramp_s", "lead_in_s")):
            raise ConfigError(f'needs {{"rate": rad/s, "ramp_s": s, "lead_in_s": s}}, found {bias!r}',
                              key="rate_bias")
        return cls(rate=bias["rate"], ramp_s=bias["ramp_s"], lead_in_s=bias["lead_in_s"])


class RateCommand:
    """Adds a rate command to the gyro error that ``inner`` reads: z + 10 K_G w_k.

    z = 10 (cmd - K_G gyro rate) + v with cmd = K_G w_k, so ``inner`` holds the LOS rate at w_k.
    ``offset`` is 10 K_G w_k, V, one value per sample (the last is held).
    """

    def __init__(self, inner: Controller, *, offset: Array) -> None:
        self.inner, self.offset, self.period = inner, offset, inner.period
        self._k = 0

    def reset(self) -> None:
        """Reset ``inner`` and rewind the command."""
        self.inner.reset()
        self._k = 0

    def step(self, z: float, cmd: float) -> float:
        """``inner.step(z + offset_k, cmd)``, V."""
        offset = float(self.offset[min(self._k, len(self.offset) - 1)])
        self._k += 1
        return self.inner.step(z + offset, cmd)


def loop_settle_s(scenario: Scenario, *, kp: float, integral_corner_hz: float) -> float:
    """Sixteen time constants of the PI loop's slowest pole on the rigid body, s.

    The loop u = Kp (1 + w_i / s) z on z = -10 K_G (K_c K_T / J) u / s has the poles of
    s^2 + a s + a w_i with a = 10 K_G Kp K_c K_T / J (the gyro and the modes are fast beside them).
    """
    gyro, b_0 = scenario.gyro, scenario.actuator.torque_gain / scenario.gimbal.inertia
    a = gyro.error_gain * gyro.scale_factor * kp * b_0
    poles = np.roots([1.0, a, a * 2.0 * np.pi * integral_corner_hz])
    return 16.0 / float(np.min(-poles.real))


def default_rate(scenario: Scenario, excitation: Excitation) -> float:
    """:data:`RATE_BIAS_RMS` times the rms of the base rate and the excitation's rigid-body rate together, rad/s.

    The base rate's rms is that of one draw of the config's base motion over the experiment's
    length (its own generator, seed 0: the experiment's streams are untouched); the excitation's
    rigid-body rate is (K_c K_T / J) times the integral of r over one period. 0 when the friction
    has no Coulomb part (``friction.coulomb_torque = 0``): a linear friction needs no bias, and a
    viscous one would carry b w_0 of torque (70 in-oz s/rad at 0.54 rad/s saturates the brassboard).
    """
    if scenario.friction.coulomb_torque == 0.0:
        return 0.0
    plant = sampled_plant(scenario)
    T = scenario.sampling.period
    base = 0.0
    if plant.base_motion is not None:
        record = plant.base_motion.generate(len(excitation.r) * plant.substeps, np.random.default_rng(0))
        base = float(np.sqrt(np.mean(np.asarray(record) ** 2)))
    one = excitation.r[: excitation.spec.samples_per_period]
    angle = np.cumsum(one - one.mean()) * T  # V s: periodic, since one period of r has zero mean
    rigid = scenario.actuator.torque_gain / scenario.gimbal.inertia * float(np.std(angle))
    return RATE_BIAS_RMS * float(np.hypot(base, rigid))


def relative_rate_check(res: SimResult, *, rate: float, kept_from: float) -> tuple[float | None, int]:
    """The friction's relative rate from ``kept_from`` s on: its least value in the direction of ``rate``, rad/s
    (None when the run ends first), and how often it changed sign."""
    keep = res.substep_time >= kept_from
    rel = res.substep_relative_rate[keep] * (1.0 if rate >= 0 else -1.0)
    return (float(np.min(rel)) if len(rel) else None), int(np.sum(np.diff(np.signbit(rel)) != 0))
