"""Memoryless friction laws: smoothed Coulomb, Coulomb + viscous, Stribeck.

Each is a function of the held relative rate alone, so its state is empty and the
torque it holds over a substep is exactly the law evaluated at that rate. Each law's
``*_step`` function is its one implementation: the class's ``step`` calls it, and the
compiled kernel compiles it (``register_jitable``: plain Python here, inlined by numba there).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from typing import Any, ClassVar

import numpy as np
from numba.extending import register_jitable

from gimbalstab.params import FrictionParams
from gimbalstab.params_library import StribeckParams, ViscousFrictionParams

Array = np.ndarray
_EMPTY = np.zeros(0)
_EMPTY.setflags(write=False)


@register_jitable
def _sat(x: float) -> float:
    """x clipped to [-1, 1] (branches, which predict well: a substep is mostly saturated like the last)."""
    return 1.0 if x > 1.0 else -1.0 if x < -1.0 else x


@register_jitable
def coulomb_step(p: Any, rel: float, s: float, h: float, stick: float) -> tuple[float, float]:
    """:class:`SmoothedCoulomb`: T_o sat(v / eps), ``p = [T_o, eps]``; the state ``s`` passes through."""
    return p[0] * _sat(rel / p[1]), s


@register_jitable
def coulomb_viscous_step(p: Any, rel: float, s: float, h: float, stick: float) -> tuple[float, float]:
    """:class:`CoulombViscous`: T_o sat(v / eps) + b v, ``p = [T_o, eps, b]``."""
    return p[0] * _sat(rel / p[1]) + p[2] * rel, s


@register_jitable
def _level(v: float, tc: float, ts: float, vs: float, delta: float) -> float:
    """g(v) = T_c + (T_s - T_c) exp(-|v / v_s|^delta), in-oz (positional, for compiled callers)."""
    return tc + (ts - tc) * math.exp(-(abs(v / vs) ** delta))


@register_jitable
def stribeck_step(p: Any, rel: float, s: float, h: float, stick: float) -> tuple[float, float]:
    """:class:`Stribeck`: sat(v / eps) g(v) + b v, ``p = [T_c, T_s, v_s, delta, b, eps]``."""
    return _sat(rel / p[5]) * _level(rel, p[0], p[1], p[2], p[3]) + p[4] * rel, s


class _ParamTuple:
    """A law's ``params`` as a tuple of floats, as its ``*_step`` takes them (computed once)."""

    @cached_property
    def _p(self) -> tuple[float, ...]:
        return tuple(float(v) for v in self.params)  # type: ignore[attr-defined]


class _Memoryless(_ParamTuple):
    """A law whose state is empty."""

    def initial_state(self) -> Array:
        """The empty state."""
        return _EMPTY


@dataclass(frozen=True)
class SmoothedCoulomb(_Memoryless):
    """T_f = T_o clip(dtheta / eps, -1, 1): Fig. 2(b), made continuous near zero (Sec. V).

    State size 0, ``params = [T_o, eps]``.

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

    code: ClassVar[int] = -1  # set by the registry
    state_size: ClassVar[int] = 0
    needs_external_torque: ClassVar[bool] = False

    @classmethod
    def from_table(cls, p: FrictionParams, table: None) -> SmoothedCoulomb:
        """The law of ``[friction]`` (it has no sub-table)."""
        return cls(coulomb_torque=p.coulomb_torque, smoothing_rate=p.smoothing_rate)

    @property
    def params(self) -> Array:
        """``[T_o (in-oz), eps (rad/s)]``."""
        return np.array([self.coulomb_torque, self.smoothing_rate])

    def torque(self, relative_rate: float) -> float:
        """Friction torque (in-oz) opposing a relative rate (rad/s)."""
        return coulomb_step(self._p, relative_rate, 0.0, 0.0, 0.0)[0]

    def torque_array(self, relative_rate: np.ndarray) -> np.ndarray:
        """Vectorised :meth:`torque`."""
        return self.coulomb_torque * np.clip(relative_rate / self.smoothing_rate, -1.0, 1.0)

    def step(self, state: Array, rel_rate: float, h: float, external_torque: float) -> tuple[float, Array]:
        """Torque held over a substep (in-oz) and the (empty) next state; ``h`` is unused."""
        return coulomb_step(self._p, rel_rate, 0.0, h, external_torque)[0], state


@dataclass(frozen=True)
class CoulombViscous(_Memoryless):
    """T_f = T_o clip(dtheta / eps, -1, 1) + b dtheta.

    State size 0, ``params = [T_o, eps, b]``.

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

    code: ClassVar[int] = -1  # set by the registry
    state_size: ClassVar[int] = 0
    needs_external_torque: ClassVar[bool] = False

    @classmethod
    def from_table(cls, p: FrictionParams, table: ViscousFrictionParams) -> CoulombViscous:
        """The law of ``[friction]`` and ``[friction.coulomb_viscous]``."""
        return cls(coulomb_torque=p.coulomb_torque, smoothing_rate=p.smoothing_rate,
                   viscous_coefficient=table.viscous_coefficient)

    @property
    def params(self) -> Array:
        """``[T_o (in-oz), eps (rad/s), b (in-oz s/rad)]``."""
        return np.array([self.coulomb_torque, self.smoothing_rate, self.viscous_coefficient])

    def torque(self, relative_rate: float) -> float:
        """Friction torque (in-oz) at a relative rate (rad/s)."""
        return coulomb_viscous_step(self._p, relative_rate, 0.0, 0.0, 0.0)[0]

    def step(self, state: Array, rel_rate: float, h: float, external_torque: float) -> tuple[float, Array]:
        """Torque held over a substep (in-oz) and the (empty) next state."""
        return coulomb_viscous_step(self._p, rel_rate, 0.0, h, external_torque)[0], state


def stribeck_level(v: float, *, coulomb: float, breakaway: float, stribeck_rate: float, exponent: float) -> float:
    """g(v) = T_c + (T_s - T_c) exp(-|v / v_s|^delta), in-oz: the Stribeck curve's magnitude."""
    return _level(v, coulomb, breakaway, stribeck_rate, exponent)


@dataclass(frozen=True)
class Stribeck(_Memoryless):
    """T_f = clip(dtheta / eps, -1, 1) g(dtheta) + b dtheta, g from :func:`stribeck_level`.

    State size 0, ``params = [T_c, T_s, v_s, delta, b, eps]``.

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

    code: ClassVar[int] = -1  # set by the registry
    state_size: ClassVar[int] = 0
    needs_external_torque: ClassVar[bool] = False

    @classmethod
    def from_table(cls, p: FrictionParams, table: StribeckParams) -> Stribeck:
        """The law of ``[friction]`` and ``[friction.stribeck]``."""
        return cls(coulomb_torque=p.coulomb_torque, breakaway_torque=table.breakaway_torque,
                   stribeck_rate=table.stribeck_rate, exponent=table.exponent,
                   viscous_coefficient=table.viscous_coefficient, smoothing_rate=p.smoothing_rate)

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

    def torque(self, relative_rate: float) -> float:
        """Friction torque (in-oz) at a relative rate (rad/s)."""
        return stribeck_step(self._p, relative_rate, 0.0, 0.0, 0.0)[0]

    def step(self, state: Array, rel_rate: float, h: float, external_torque: float) -> tuple[float, Array]:
        """Torque held over a substep (in-oz) and the (empty) next state."""
        return stribeck_step(self._p, rel_rate, 0.0, h, external_torque)[0], state
