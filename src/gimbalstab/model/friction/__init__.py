"""Bearing friction laws, each driven per substep by a held relative rate.

Every law is a frozen dataclass with one interface, so the reference loop and a
compiled kernel can drive any of them the same way:

``code: ClassVar[int]``
    Which law, for a kernel's dispatch (table below).
``params -> np.ndarray``
    The law's parameters as a 1-D float64 array, in the layout below.
``state_size: ClassVar[int]`` and ``initial_state() -> np.ndarray``
    The law's internal state is explicit: a float64 array of that length (empty for
    memoryless laws), zero at the start of a run.
``needs_external_torque: ClassVar[bool]``
    Whether ``step`` reads ``external_torque`` (Karnopp only; the others ignore it).
``step(state, rel_rate, h, external_torque) -> (torque, new_state)``
    Pure: given the state at the start of a substep of ``h`` s, the relative rate
    (rad/s) held over it and, for Karnopp, the stick torque (in-oz), return the friction
    torque T_f (in-oz) to hold over the substep and the state at its end. ``state`` is
    not modified. T_f opposes the relative rate: the plant sees net torque
    ``K_c K_T u - T_f``.

========  =================  ====  =====================================================
code      law                state params
========  =================  ====  =====================================================
0         coulomb            -     [T_o, eps]
1         coulomb_viscous    -     [T_o, eps, b]
2         stribeck           -     [T_c, T_s, v_s, delta, b, eps]
3         dahl               [T]   [T_c, sigma, alpha]
4         lugre              [z]   [T_c, T_s, v_s, delta, sigma0, sigma1, sigma2]
5         karnopp            -     [T_c, T_s, b, dv]
========  =================  ====  =====================================================

Mirroring a law in a kernel: hold ``params`` and ``state`` as float64 arrays, switch on
``code``, and reproduce ``step`` line for line (each is a few scalar operations with
``exp``/``expm1``; Dahl and LuGre use the exact exponential update of
:func:`gimbalstab.model.friction.dynamic._relax`). A test should drive the kernel and
``step`` with the same rates and compare to rtol 1e-12.

The relative rate is ``c . x - base_rate`` with ``c`` from :meth:`~gimbalstab.model.plant.StateMap.relative_rate`:
the LOS rate x1 (the paper's Fig. 1, the default) or the bearing rate x1 + x3 / w_r^2.
For Karnopp the simulator passes ``external_torque = stick_torque(...)`` computed from
its substep map; it needs the bearing rate on the brassboard (the scenario enforces it).

Each law returns the exact mean of its torque over the substep for the held rate
(Simpson's rule for Dahl with alpha != 1), so the default smoothed Coulomb is evaluated
exactly as before: ``T_o clip(rel_rate / eps, -1, 1)`` at the start of the substep.
"""

from __future__ import annotations

from typing import ClassVar, Protocol

import numpy as np

from gimbalstab.model.friction.coulomb import CoulombViscous, SmoothedCoulomb, Stribeck, stribeck_level
from gimbalstab.model.friction.dynamic import Dahl, LuGre
from gimbalstab.model.friction.karnopp import Karnopp
from gimbalstab.model.friction.rate import RELATIVE_RATES, stick_torque
from gimbalstab.params import FrictionParams


class FrictionLaw(Protocol):
    """The interface every law implements (see the module docstring)."""

    code: ClassVar[int]
    state_size: ClassVar[int]
    needs_external_torque: ClassVar[bool]

    @property
    def params(self) -> np.ndarray: ...

    def initial_state(self) -> np.ndarray: ...

    def step(
        self, state: np.ndarray, rel_rate: float, h: float, external_torque: float
    ) -> tuple[float, np.ndarray]: ...


def friction_law(p: FrictionParams) -> FrictionLaw:
    """The law that ``p.law`` names, with its parameters.

    Examples
    --------
    >>> from gimbalstab.params import FrictionParams
    >>> law = friction_law(FrictionParams(coulomb_torque=4.47, smoothing_rate=1e-3, law="lugre"))
    >>> law.code, law.state_size
    (4, 1)
    """
    To, eps = p.coulomb_torque, p.smoothing_rate
    if p.law == "coulomb":
        return SmoothedCoulomb(coulomb_torque=To, smoothing_rate=eps)
    if p.law == "coulomb_viscous":
        return CoulombViscous(
            coulomb_torque=To, smoothing_rate=eps, viscous_coefficient=p.coulomb_viscous.viscous_coefficient
        )
    if p.law == "stribeck":
        s = p.stribeck
        return Stribeck(
            coulomb_torque=To,
            breakaway_torque=s.breakaway_torque,
            stribeck_rate=s.stribeck_rate,
            exponent=s.exponent,
            viscous_coefficient=s.viscous_coefficient,
            smoothing_rate=eps,
        )
    if p.law == "dahl":
        return Dahl(coulomb_torque=To, stiffness=p.dahl.stiffness, exponent=p.dahl.exponent)
    if p.law == "lugre":
        g = p.lugre
        return LuGre(
            coulomb_torque=To,
            breakaway_torque=g.breakaway_torque,
            stribeck_rate=g.stribeck_rate,
            exponent=g.exponent,
            stiffness=g.stiffness,
            damping=g.damping,
            viscous_coefficient=g.viscous_coefficient,
        )
    k = p.karnopp
    return Karnopp(
        coulomb_torque=To,
        breakaway_torque=k.breakaway_torque,
        viscous_coefficient=k.viscous_coefficient,
        zero_rate_band=k.zero_rate_band,
    )


__all__ = [
    "RELATIVE_RATES",
    "CoulombViscous",
    "Dahl",
    "FrictionLaw",
    "Karnopp",
    "LuGre",
    "SmoothedCoulomb",
    "Stribeck",
    "friction_law",
    "stick_torque",
    "stribeck_level",
]
