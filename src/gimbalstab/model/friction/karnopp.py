"""Karnopp (1985) stick-slip friction: true sticking inside a zero-rate band."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from numba.extending import register_jitable

from gimbalstab.model.friction.coulomb import _Memoryless
from gimbalstab.params import FrictionParams
from gimbalstab.params_library import KarnoppParams

Array = np.ndarray


@register_jitable
def karnopp_step(p: Any, rel: float, s: float, h: float, stick: float) -> tuple[float, float]:
    """:class:`Karnopp`: clip(stick, -T_s, T_s) for |v| < dv, else T_c sgn(v) + b v; ``p = [T_c, T_s, b, dv]``."""
    if abs(rel) < p[3]:
        Ts = p[1]
        return (Ts if stick > Ts else -Ts if stick < -Ts else stick), s
    return (1.0 if rel > 0.0 else -1.0) * p[0] + p[2] * rel, s


@dataclass(frozen=True)
class Karnopp(_Memoryless):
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

    State size 0, ``params = [T_c, T_s, b, dv]``.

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

    code: ClassVar[int] = -1  # set by the registry
    state_size: ClassVar[int] = 0
    needs_external_torque: ClassVar[bool] = True

    @classmethod
    def from_table(cls, p: FrictionParams, table: KarnoppParams) -> Karnopp:
        """The law of ``[friction]`` and ``[friction.karnopp]``."""
        return cls(coulomb_torque=p.coulomb_torque, breakaway_torque=table.breakaway_torque,
                   viscous_coefficient=table.viscous_coefficient, zero_rate_band=table.zero_rate_band)

    @property
    def params(self) -> Array:
        """``[T_c, T_s (in-oz), b (in-oz s/rad), dv (rad/s)]``."""
        return np.array([self.coulomb_torque, self.breakaway_torque, self.viscous_coefficient, self.zero_rate_band])

    def sticks(self, rel_rate: float, external_torque: float) -> bool:
        """Whether the bearing is held over this substep."""
        return abs(rel_rate) < self.zero_rate_band and abs(external_torque) <= self.breakaway_torque

    def step(self, state: Array, rel_rate: float, h: float, external_torque: float) -> tuple[float, Array]:
        """Torque held over a substep (in-oz) and the (empty) next state."""
        return karnopp_step(self._p, rel_rate, 0.0, h, external_torque)[0], state
