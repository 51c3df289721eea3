"""Bearing friction laws, each driven per substep by a held relative rate.

Every law is a frozen dataclass with one interface, so the reference loop and a
compiled kernel can drive any of them the same way:

``code: ClassVar[int]``
    Which law, for a kernel's dispatch: its place in the registry
    (:mod:`gimbalstab.model.friction.registry`), which sets it.
``params -> np.ndarray``
    The law's parameters as a 1-D float64 array, in the layout its class's docstring gives.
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

The laws, their parameter tables and their compiled steps are listed once, in
:mod:`gimbalstab.model.friction.registry`; each class's docstring gives its ``params``
layout. A law's ``*_step`` function is both its reference and its compiled step, so the
kernel and ``step`` agree to rounding (a test drives both with the same rates).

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

from gimbalstab.model.friction import registry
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
    """The law that ``p.law`` names, with its parameters (from the registry).

    Raises
    ------
    ConfigError
        Keyed ``friction.law``, if no registered law has that name.

    Examples
    --------
    >>> from gimbalstab.params import FrictionParams
    >>> law = friction_law(FrictionParams(coulomb_torque=4.47, smoothing_rate=1e-3, law="lugre"))
    >>> law.code, law.state_size
    (4, 1)
    """
    e = registry.entry(p.law)
    law: FrictionLaw = e.law.from_table(p, p.table(e.name))  # type: ignore[attr-defined]
    return law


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
    "registry",
    "stick_torque",
    "stribeck_level",
]
