"""Friction laws with an internal state: Dahl and LuGre.

Both are advanced by the exact solution of their state equation for a relative rate
held constant over the substep, so the update is unconditionally stable for any
substep ``h`` and any stiffness; the torque returned is the exact (or, for Dahl with
an exponent other than 1, Simpson's) average of the law's torque over the substep.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from gimbalstab.model.friction.coulomb import stribeck_level

Array = np.ndarray


def _relax(z0: float, z_ss: float, a: float, h: float) -> tuple[float, float]:
    """End value and substep mean of dz/dt = a (z_ss - z), a >= 0, over h: an exact exponential."""
    ah = a * h
    if ah == 0.0:
        return z0, z0
    e = -math.expm1(-ah)  # 1 - exp(-a h), accurate for small a h
    return z0 + (z_ss - z0) * e, z_ss + (z0 - z_ss) * (e / ah)


@dataclass(frozen=True)
class Dahl:
    """Dahl (1968): dT/dx = sigma |1 - T sgn(v) / T_c|^alpha sgn(1 - T sgn(v) / T_c).

    The torque depends on the relative displacement x only, not on its rate: it traces a
    rate-independent hysteresis loop, of reversal torque ``T_c tanh(sigma A / T_c)`` for
    alpha = 1 and a displacement amplitude A.

    Kernel code 3, state size 1 (``[T]``, the friction torque, in-oz),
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

    code: ClassVar[int] = 3
    state_size: ClassVar[int] = 1
    needs_external_torque: ClassVar[bool] = False

    @property
    def params(self) -> Array:
        """``[T_c (in-oz), sigma (in-oz/rad), alpha]``."""
        return np.array([self.coulomb_torque, self.stiffness, self.exponent])

    def initial_state(self) -> Array:
        """``[0.0]``: no presliding torque."""
        return np.zeros(1)

    def _u_after(self, u0: float, travel: float) -> float:
        """u = 1 - T sgn(v)/T_c after ``travel`` rad: du/dtheta = -(sigma/T_c) u^alpha."""
        k, a = self.stiffness / self.coulomb_torque, self.exponent
        if a == 1.0:
            return u0 * math.exp(-k * travel)
        u0 = max(u0, 0.0)
        if u0 == 0.0:
            return 0.0
        w = u0 ** (1.0 - a) - (1.0 - a) * k * travel
        if a < 1.0:
            return w ** (1.0 / (1.0 - a)) if w > 0.0 else 0.0
        return float(w ** (1.0 / (1.0 - a)))

    def step(self, state: Array, rel_rate: float, h: float, external_torque: float) -> tuple[float, Array]:
        """Mean torque over the substep (in-oz) and the next state ``[T]``."""
        T0 = float(state[0])
        if rel_rate == 0.0:
            return T0, state
        s = 1.0 if rel_rate > 0.0 else -1.0
        Tc, travel = self.coulomb_torque, abs(rel_rate) * h
        u0 = 1.0 - s * T0 / Tc
        if self.exponent == 1.0:
            k = self.stiffness / Tc
            u1, u_mean = _relax(u0, 0.0, k * abs(rel_rate), h)
        else:
            u1 = self._u_after(u0, travel)
            um = self._u_after(u0, 0.5 * travel)
            u_mean = (u0 + 4.0 * um + u1) / 6.0  # Simpson over the substep
        return s * Tc * (1.0 - u_mean), np.array([s * Tc * (1.0 - u1)])


@dataclass(frozen=True)
class LuGre:
    """LuGre (Canudas de Wit, Olsson, Astrom and Lischinsky, 1995), per unit bristle angle z.

    dz/dt = v - sigma0 |v| z / g(v),  T = sigma0 z + sigma1 dz/dt + sigma2 v,
    g(v) = T_c + (T_s - T_c) exp(-|v/v_s|^delta). In steady sliding z = g(v) sgn(v)/sigma0,
    so T = g(v) sgn(v) + sigma2 v: the Stribeck curve.

    For v held over a substep, dz/dt = a (z_ss - z) with a = sigma0 |v| / g(v) and
    z_ss = g(v) sgn(v) / sigma0: an exponential relaxation, solved exactly, so the
    update is unconditionally stable. The torque returned is the exact substep mean
    sigma0 mean(z) + sigma1 (z1 - z0)/h + sigma2 v.

    Kernel code 4, state size 1 (``[z]``, rad), ``params = [T_c, T_s, v_s, delta, sigma0,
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

    code: ClassVar[int] = 4
    state_size: ClassVar[int] = 1
    needs_external_torque: ClassVar[bool] = False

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
        return stribeck_level(
            v,
            coulomb=self.coulomb_torque,
            breakaway=self.breakaway_torque,
            stribeck_rate=self.stribeck_rate,
            exponent=self.exponent,
        )

    def steady_torque(self, v: float) -> float:
        """Torque in steady sliding at relative rate ``v`` (rad/s): g(v) sgn(v) + sigma2 v, in-oz."""
        return math.copysign(self.level(v), v) * (v != 0.0) + self.viscous_coefficient * v

    def step(self, state: Array, rel_rate: float, h: float, external_torque: float) -> tuple[float, Array]:
        """Mean torque over the substep (in-oz) and the next state ``[z]`` (rad)."""
        z0 = float(state[0])
        if rel_rate == 0.0:
            return self.stiffness * z0, state
        g = self.level(rel_rate)
        a = self.stiffness * abs(rel_rate) / g
        z_ss = math.copysign(g, rel_rate) / self.stiffness
        z1, z_mean = _relax(z0, z_ss, a, h)
        T = self.stiffness * z_mean + self.damping * (z1 - z0) / h + self.viscous_coefficient * rel_rate
        return T, np.array([z1])
