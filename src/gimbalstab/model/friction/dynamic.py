"""Friction laws with an internal state: Dahl and LuGre.

Both are advanced by the exact solution of their state equation for a relative rate
held constant over the substep, so the update is unconditionally stable for any
substep ``h`` and any stiffness; the torque returned is the exact (or, for Dahl with
an exponent other than 1, Simpson's) average of the law's torque over the substep. As for
the memoryless laws, each law's ``*_step`` function is its one implementation, run by the
class's ``step`` and compiled into the kernel.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from numba.extending import register_jitable

from gimbalstab.model.friction.coulomb import _level, _ParamTuple
from gimbalstab.params import FrictionParams
from gimbalstab.params_library import DahlParams, LuGreParams

Array = np.ndarray


@register_jitable
def _relax(z0: float, z_ss: float, a: float, h: float) -> tuple[float, float]:
    """End value and substep mean of dz/dt = a (z_ss - z), a >= 0, over h: an exact exponential."""
    ah = a * h
    if ah == 0.0:
        return z0, z0
    e = -math.expm1(-ah)  # 1 - exp(-a h), accurate for small a h
    return z0 + (z_ss - z0) * e, z_ss + (z0 - z_ss) * (e / ah)


@register_jitable
def _dahl_u_after(u0: float, travel: float, k: float, a: float) -> float:
    """u = 1 - T sgn(v)/T_c after ``travel`` rad of du/dtheta = -k u^alpha, k = sigma / T_c, alpha != 1.

    (At alpha = 1, :func:`dahl_step` takes the exact exponential of :func:`_relax` instead.)
    """
    u0 = max(u0, 0.0)
    if u0 == 0.0:
        return 0.0
    w = u0 ** (1.0 - a) - (1.0 - a) * k * travel
    if a < 1.0:
        return w ** (1.0 / (1.0 - a)) if w > 0.0 else 0.0
    return float(w ** (1.0 / (1.0 - a)))


@register_jitable
def dahl_step(p: Any, rel: float, s: float, h: float, stick: float) -> tuple[float, float]:
    """:class:`Dahl`: mean torque over the substep and the next torque state, ``p = [T_c, sigma, alpha]``."""
    if rel == 0.0:
        return s, s
    sg = 1.0 if rel > 0.0 else -1.0
    Tc, travel = p[0], abs(rel) * h
    u0 = 1.0 - sg * s / Tc
    if p[2] == 1.0:
        u1, u_mean = _relax(u0, 0.0, (p[1] / Tc) * abs(rel), h)
    else:
        k = p[1] / Tc
        u1 = _dahl_u_after(u0, travel, k, p[2])
        um = _dahl_u_after(u0, 0.5 * travel, k, p[2])
        u_mean = (u0 + 4.0 * um + u1) / 6.0  # Simpson over the substep
    return sg * Tc * (1.0 - u_mean), sg * Tc * (1.0 - u1)


@register_jitable
def lugre_step(p: Any, rel: float, s: float, h: float, stick: float) -> tuple[float, float]:
    """:class:`LuGre`: mean torque over the substep and the next bristle state z (rad).

    ``p = [T_c, T_s, v_s, delta, sigma0, sigma1, sigma2]``.
    """
    if rel == 0.0:
        return p[4] * s, s
    g = _level(rel, p[0], p[1], p[2], p[3])
    a = p[4] * abs(rel) / g
    z_ss = math.copysign(g, rel) / p[4]
    z1, z_mean = _relax(s, z_ss, a, h)
    return p[4] * z_mean + p[5] * (z1 - s) / h + p[6] * rel, z1


class _OneState(_ParamTuple):
    """A law whose state is one float, stepped by its ``*_step``."""

    def _step(self, fn: Any, state: Array, rel_rate: float, h: float) -> tuple[float, Array]:
        torque, s1 = fn(self._p, rel_rate, float(state[0]), h, 0.0)
        return torque, (state if rel_rate == 0.0 else np.array([s1]))


@dataclass(frozen=True)
class Dahl(_OneState):
    """Dahl (1968): dT/dx = sigma |1 - T sgn(v) / T_c|^alpha sgn(1 - T sgn(v) / T_c).

    The torque depends on the relative displacement x only, not on its rate: it traces a
    rate-independent hysteresis loop, of reversal torque ``T_c tanh(sigma A / T_c)`` for
    alpha = 1 and a displacement amplitude A.

    State size 1 (``[T]``, the friction torque, in-oz),
    ``params = [T_c, sigma, alpha]``.

    Parameters
    ----------
    coulomb_torque
        T_c > 0, in-oz: the limit of |T|.
    stiffness
        sigma > 0, in-oz/rad: the slope dT/dx at a reversal from T = 0.
    exponent
        alpha > 0 (1 is the usual choice).

    Examples
    --------
    >>> import numpy as np
    >>> law = Dahl(coulomb_torque=4.0, stiffness=4e4, exponent=1.0)
    >>> t, s = law.step(law.initial_state(), 0.1, 1.0, 0.0)  # a long travel saturates
    >>> round(float(s[0]), 9)
    4.0
    """

    coulomb_torque: float  # in-oz
    stiffness: float  # in-oz/rad
    exponent: float  # -

    code: ClassVar[int] = -1  # set by the registry
    state_size: ClassVar[int] = 1
    needs_external_torque: ClassVar[bool] = False

    @classmethod
    def from_table(cls, p: FrictionParams, table: DahlParams) -> Dahl:
        """The law of ``[friction]`` and ``[friction.dahl]``."""
        return cls(coulomb_torque=p.coulomb_torque, stiffness=table.stiffness, exponent=table.exponent)

    @property
    def params(self) -> Array:
        """``[T_c (in-oz), sigma (in-oz/rad), alpha]``."""
        return np.array([self.coulomb_torque, self.stiffness, self.exponent])

    def initial_state(self) -> Array:
        """``[0.0]``: no presliding torque."""
        return np.zeros(1)

    def step(self, state: Array, rel_rate: float, h: float, external_torque: float) -> tuple[float, Array]:
        """Mean torque over the substep (in-oz) and the next state ``[T]``."""
        return self._step(dahl_step, state, rel_rate, h)


@dataclass(frozen=True)
class LuGre(_OneState):
    """LuGre (Canudas de Wit, Olsson, Astrom and Lischinsky, 1995), per unit bristle angle z.

    dz/dt = v - sigma0 |v| z / g(v),  T = sigma0 z + sigma1 dz/dt + sigma2 v,
    g(v) = T_c + (T_s - T_c) exp(-|v/v_s|^delta). In steady sliding z = g(v) sgn(v)/sigma0,
    so T = g(v) sgn(v) + sigma2 v: the Stribeck curve.

    For v held over a substep, dz/dt = a (z_ss - z) with a = sigma0 |v| / g(v) and
    z_ss = g(v) sgn(v) / sigma0: an exponential relaxation, solved exactly, so the
    update is unconditionally stable. The torque returned is the exact substep mean
    sigma0 mean(z) + sigma1 (z1 - z0)/h + sigma2 v.

    State size 1 (``[z]``, rad), ``params = [T_c, T_s, v_s, delta, sigma0,
    sigma1, sigma2]``.

    Parameters
    ----------
    coulomb_torque, breakaway_torque
        T_c and T_s >= T_c, in-oz; T_s > 0.
    stribeck_rate
        v_s > 0, rad/s.
    exponent
        delta > 0.
    stiffness
        sigma0 > 0, in-oz/rad (bristle stiffness).
    damping
        sigma1 >= 0, in-oz s/rad (bristle damping).
    viscous_coefficient
        sigma2 >= 0, in-oz s/rad.

    Examples
    --------
    >>> law = LuGre(coulomb_torque=4.0, breakaway_torque=6.0, stribeck_rate=0.01, exponent=2.0,
    ...             stiffness=4e4, damping=50.0, viscous_coefficient=1.0)
    >>> t, z = law.step(law.initial_state(), 0.01, 10.0, 0.0)
    >>> round(law.steady_torque(0.01), 6)
    4.745759
    """

    coulomb_torque: float  # in-oz
    breakaway_torque: float  # in-oz
    stribeck_rate: float  # rad/s
    exponent: float  # -
    stiffness: float  # sigma0, in-oz/rad
    damping: float  # sigma1, in-oz s/rad
    viscous_coefficient: float  # sigma2, in-oz s/rad

    code: ClassVar[int] = -1  # set by the registry
    state_size: ClassVar[int] = 1
    needs_external_torque: ClassVar[bool] = False

    @classmethod
    def from_table(cls, p: FrictionParams, table: LuGreParams) -> LuGre:
        """The law of ``[friction]`` and ``[friction.lugre]``."""
        return cls(coulomb_torque=p.coulomb_torque, breakaway_torque=table.breakaway_torque,
                   stribeck_rate=table.stribeck_rate, exponent=table.exponent, stiffness=table.stiffness,
                   damping=table.damping, viscous_coefficient=table.viscous_coefficient)

    @property
    def params(self) -> Array:
        """``[T_c, T_s (in-oz), v_s (rad/s), delta, sigma0 (in-oz/rad), sigma1, sigma2 (in-oz s/rad)]``."""
        return np.array(
            [
                self.coulomb_torque,
                self.breakaway_torque,
                self.stribeck_rate,
                self.exponent,
                self.stiffness,
                self.damping,
                self.viscous_coefficient,
            ]
        )

    def initial_state(self) -> Array:
        """``[0.0]``: relaxed bristles."""
        return np.zeros(1)

    def level(self, v: float) -> float:
        """g(v), in-oz."""
        return _level(v, self.coulomb_torque, self.breakaway_torque, self.stribeck_rate, self.exponent)

    def steady_torque(self, v: float) -> float:
        """Torque in steady sliding at relative rate ``v`` (rad/s): g(v) sgn(v) + sigma2 v, in-oz."""
        return math.copysign(self.level(v), v) * (v != 0.0) + self.viscous_coefficient * v

    def step(self, state: Array, rel_rate: float, h: float, external_torque: float) -> tuple[float, Array]:
        """Mean torque over the substep (in-oz) and the next state ``[z]`` (rad)."""
        return self._step(lugre_step, state, rel_rate, h)
