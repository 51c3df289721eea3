"""Karnopp (1985) stick-slip friction: true sticking inside a zero-rate band."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

Array = np.ndarray
_EMPTY = np.zeros(0)
_EMPTY.setflags(write=False)


@dataclass(frozen=True)
class Karnopp:
    """Stick inside ``|v| < dv`` while the torque needed to stick is below breakaway; slip otherwise.

    - ``|v| >= dv`` (slip): T = T_c sgn(v) + b v.
    - ``|v| < dv`` (stick band): T = clip(T_stick, -T_s, T_s). While ``|T_stick| <= T_s``
      the friction supplies exactly the stick torque, so the relative rate is zero at the
      end of the substep and stays zero: the bearing sticks. A larger demand breaks away
      at T_s in its direction.

    ``external_torque`` is the stick torque T_stick (in-oz): the friction torque that would
    make the relative rate exactly zero at the end of the substep, given the held drive
    torque and the base rate. The simulator computes it from its substep map with
    :func:`gimbalstab.model.friction.stick_torque`; it is the only law that needs it
    (``needs_external_torque``).

    Kernel code 5, state size 0, ``params = [T_c, T_s, b, dv]``.

    Parameters
    ----------
    coulomb_torque
        T_c, in-oz.
    breakaway_torque
        T_s >= T_c, in-oz.
    viscous_coefficient
        b >= 0, in-oz s/rad.
    zero_rate_band
        dv > 0, rad/s: the half-width of the stick band. It must exceed the rate change
        one substep of the drive can cause, or the law can step over the band.

    Examples
    --------
    >>> law = Karnopp(coulomb_torque=4.0, breakaway_torque=6.0, viscous_coefficient=0.0, zero_rate_band=1e-3)
    >>> law.step(law.initial_state(), 0.0, 1e-4, 5.0)[0]  # sticks: supplies the 5 in-oz asked
    5.0
    >>> law.step(law.initial_state(), 0.0, 1e-4, 7.0)[0]  # breaks away
    6.0
    """

    coulomb_torque: float  # in-oz
    breakaway_torque: float  # in-oz
    viscous_coefficient: float  # in-oz s/rad
    zero_rate_band: float  # rad/s

    code: ClassVar[int] = 5
    state_size: ClassVar[int] = 0
    needs_external_torque: ClassVar[bool] = True

    @property
    def params(self) -> Array:
        """``[T_c, T_s (in-oz), b (in-oz s/rad), dv (rad/s)]``."""
        return np.array([self.coulomb_torque, self.breakaway_torque, self.viscous_coefficient, self.zero_rate_band])

    def initial_state(self) -> Array:
        """The empty state."""
        return _EMPTY

    def sticks(self, rel_rate: float, external_torque: float) -> bool:
        """Whether the bearing is held over this substep."""
        return abs(rel_rate) < self.zero_rate_band and abs(external_torque) <= self.breakaway_torque

    def step(self, state: Array, rel_rate: float, h: float, external_torque: float) -> tuple[float, Array]:
        """Torque held over a substep (in-oz) and the (empty) next state."""
        if abs(rel_rate) < self.zero_rate_band:
            Ts = self.breakaway_torque
            return (Ts if external_torque > Ts else -Ts if external_torque < -Ts else external_torque), state
        sign = 1.0 if rel_rate > 0.0 else -1.0
        return sign * self.coulomb_torque + self.viscous_coefficient * rel_rate, state
