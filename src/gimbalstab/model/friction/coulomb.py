"""Memoryless friction laws: smoothed Coulomb, Coulomb + viscous, Stribeck.

Each is a function of the held relative rate alone, so its state is empty and the
torque it holds over a substep is exactly the law evaluated at that rate.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from gimbalstab.params import FrictionParams

Array = np.ndarray
_EMPTY = np.zeros(0)
_EMPTY.setflags(write=False)


def _sat(x: float) -> float:
    return 1.0 if x > 1.0 else -1.0 if x < -1.0 else x


@dataclass(frozen=True)
class SmoothedCoulomb:
    """T_f = T_o clip(dtheta / eps, -1, 1): Fig. 2(b), made continuous near zero (Sec. V).

    Kernel code 0, state size 0, ``params = [T_o, eps]``.

    Parameters
    ----------
    coulomb_torque
        T_o, in-oz.
    smoothing_rate
        eps, rad/s: the relative rate at which the full T_o is reached.

    Examples
    --------
    >>> SmoothedCoulomb(coulomb_torque=4.47, smoothing_rate=1e-3).torque(0.5)
    4.47
    """

    coulomb_torque: float  # in-oz
    smoothing_rate: float  # rad/s

    code: ClassVar[int] = 0
    state_size: ClassVar[int] = 0
    needs_external_torque: ClassVar[bool] = False

    @classmethod
    def from_params(cls, p: FrictionParams) -> SmoothedCoulomb:
        return cls(coulomb_torque=p.coulomb_torque, smoothing_rate=p.smoothing_rate)

    @property
    def params(self) -> Array:
        """``[T_o (in-oz), eps (rad/s)]``."""
        return np.array([self.coulomb_torque, self.smoothing_rate])

    def initial_state(self) -> Array:
        """The empty state."""
        return _EMPTY

    def torque(self, relative_rate: float) -> float:
        """Friction torque (in-oz) opposing a relative rate (rad/s)."""
        s = relative_rate / self.smoothing_rate
        return self.coulomb_torque * (1.0 if s > 1.0 else -1.0 if s < -1.0 else s)

    def torque_array(self, relative_rate: np.ndarray) -> np.ndarray:
        """Vectorised :meth:`torque`."""
        return self.coulomb_torque * np.clip(relative_rate / self.smoothing_rate, -1.0, 1.0)

    def step(self, state: Array, rel_rate: float, h: float, external_torque: float) -> tuple[float, Array]:
        """Torque held over a substep (in-oz) and the (empty) next state; ``h`` is unused."""
        return self.torque(rel_rate), state


@dataclass(frozen=True)
class CoulombViscous:
    """T_f = T_o clip(dtheta / eps, -1, 1) + b dtheta.

    Kernel code 1, state size 0, ``params = [T_o, eps, b]``.

    Parameters
    ----------
    coulomb_torque
        T_o, in-oz.
    smoothing_rate
        eps, rad/s.
    viscous_coefficient
        b, in-oz s/rad.

    Examples
    --------
    >>> CoulombViscous(coulomb_torque=4.0, smoothing_rate=1e-3, viscous_coefficient=2.0).torque(-0.5)
    -5.0
    """

    coulomb_torque: float  # in-oz
    smoothing_rate: float  # rad/s
    viscous_coefficient: float  # in-oz s/rad

    code: ClassVar[int] = 1
    state_size: ClassVar[int] = 0
    needs_external_torque: ClassVar[bool] = False

    @property
    def params(self) -> Array:
        """``[T_o (in-oz), eps (rad/s), b (in-oz s/rad)]``."""
        return np.array([self.coulomb_torque, self.smoothing_rate, self.viscous_coefficient])

    def initial_state(self) -> Array:
        """The empty state."""
        return _EMPTY

    def torque(self, relative_rate: float) -> float:
        """Friction torque (in-oz) at a relative rate (rad/s)."""
        return self.coulomb_torque * _sat(relative_rate / self.smoothing_rate) + self.viscous_coefficient * relative_rate

    def step(self, state: Array, rel_rate: float, h: float, external_torque: float) -> tuple[float, Array]:
        """Torque held over a substep (in-oz) and the (empty) next state."""
        return self.torque(rel_rate), state


def stribeck_level(v: float, *, coulomb: float, breakaway: float, stribeck_rate: float, exponent: float) -> float:
    """g(v) = T_c + (T_s - T_c) exp(-|v / v_s|^delta), in-oz: the Stribeck curve's magnitude."""
    return coulomb + (breakaway - coulomb) * math.exp(-(abs(v / stribeck_rate) ** exponent))


@dataclass(frozen=True)
class Stribeck:
    """T_f = clip(dtheta / eps, -1, 1) g(dtheta) + b dtheta, g from :func:`stribeck_level`.

    Kernel code 2, state size 0, ``params = [T_c, T_s, v_s, delta, b, eps]``.

    Parameters
    ----------
    coulomb_torque
        T_c, in-oz: the level at high rate.
    breakaway_torque
        T_s >= T_c, in-oz: the level as the rate tends to zero.
    stribeck_rate
        v_s > 0, rad/s.
    exponent
        delta > 0 (2 is Gaussian, 1 is Tustin's exponential).
    viscous_coefficient
        b, in-oz s/rad.
    smoothing_rate
        eps, rad/s: the zero crossing is continuous over ``|dtheta| < eps``.

    Examples
    --------
    >>> law = Stribeck(coulomb_torque=4.0, breakaway_torque=6.0, stribeck_rate=0.01,
    ...                exponent=2.0, viscous_coefficient=0.0, smoothing_rate=1e-3)
    >>> round(law.torque(0.01), 6)  # 4 + 2 exp(-1)
    4.735759
    """

    coulomb_torque: float  # in-oz
    breakaway_torque: float  # in-oz
    stribeck_rate: float  # rad/s
    exponent: float  # -
    viscous_coefficient: float  # in-oz s/rad
    smoothing_rate: float  # rad/s

    code: ClassVar[int] = 2
    state_size: ClassVar[int] = 0
    needs_external_torque: ClassVar[bool] = False

    @property
    def params(self) -> Array:
        """``[T_c, T_s (in-oz), v_s (rad/s), delta, b (in-oz s/rad), eps (rad/s)]``."""
        return np.array(
            [
                self.coulomb_torque,
                self.breakaway_torque,
                self.stribeck_rate,
                self.exponent,
                self.viscous_coefficient,
                self.smoothing_rate,
            ]
        )

    def initial_state(self) -> Array:
        """The empty state."""
        return _EMPTY

    def torque(self, relative_rate: float) -> float:
        """Friction torque (in-oz) at a relative rate (rad/s)."""
        g = stribeck_level(
            relative_rate,
            coulomb=self.coulomb_torque,
            breakaway=self.breakaway_torque,
            stribeck_rate=self.stribeck_rate,
            exponent=self.exponent,
        )
        return _sat(relative_rate / self.smoothing_rate) * g + self.viscous_coefficient * relative_rate

    def step(self, state: Array, rel_rate: float, h: float, external_torque: float) -> tuple[float, Array]:
        """Torque held over a substep (in-oz) and the (empty) next state."""
        return self.torque(rel_rate), state
