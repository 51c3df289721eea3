"""The friction-law registry: one entry per law, and everything else is derived from it.

From the registry come the ``[friction] law`` choices and the ``[friction.<law>]``
sub-tables of the config schema (:mod:`gimbalstab.config.schema`), each law's kernel code
(its place in the registry, set on its class as ``code``), the compiled kernel's dispatch
(:mod:`gimbalstab.sim.kernel_friction`) and the laws of ``gimbalstab study friction``.

Adding a law is one module and one line (docs/architecture.md, "Adding a friction law"):
the module holds the law's parameter table (a frozen dataclass, read from
``[friction.<law>]``), its class (the interface of :class:`gimbalstab.model.friction.FrictionLaw`,
with a ``from_table(friction, table)`` constructor) and, for the kernel, a ``register_jitable``
step ``(p, rel, s, h, stick) -> (torque, next s)``; the line is its entry in :data:`BUILT_IN`,
or a call of :func:`register` from any module (a plug-in, or a test). A law registered at run
time is not compiled into the kernel (whose machine code numba caches on disk): the
simulator runs it in the NumPy reference loop, and ``engine="compiled"`` refuses it in one line.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import MISSING, dataclass, fields
from typing import Any

from gimbalstab.errors import ConfigError
from gimbalstab.model.friction.coulomb import (
    CoulombViscous,
    SmoothedCoulomb,
    Stribeck,
    coulomb_step,
    coulomb_viscous_step,
    stribeck_step,
)
from gimbalstab.model.friction.dynamic import Dahl, LuGre, dahl_step, lugre_step
from gimbalstab.model.friction.karnopp import Karnopp, karnopp_step
from gimbalstab.params_library import (
    FRICTION_LAWS,
    DahlParams,
    KarnoppParams,
    LuGreParams,
    StribeckParams,
    ViscousFrictionParams,
)

#: A compiled step: (params tuple, relative rate rad/s, scalar state, substep s, stick torque in-oz)
#: -> (torque held over the substep in-oz, next scalar state).
CompiledStep = Callable[[Any, float, float, float, float], tuple[float, float]]


@dataclass(frozen=True)
class FrictionLawEntry:
    """One friction law: its name, parameter table, reference implementation and compiled step.

    Attributes
    ----------
    name
        The ``[friction] law`` value, the ``[friction.<name>]`` sub-table and the study's label.
    law
        The NumPy reference: a class with the :class:`~gimbalstab.model.friction.FrictionLaw`
        interface and ``from_table(friction, table)``, ``friction`` the
        :class:`~gimbalstab.params.FrictionParams` and ``table`` its sub-table (None without one).
    table
        The frozen dataclass of ``[friction.<name>]`` (its fields typed, each with a default, and an
        optional ``check_friction(*, law, coulomb_torque)``), or None for a law of the shared
        ``[friction]`` keys alone. Every law other than the six that
        :class:`~gimbalstab.params.FrictionParams` names has one.
    compiled_step
        The kernel's step, or None: the law then runs in the reference loop only.
    """

    name: str
    law: type
    table: type | None
    compiled_step: CompiledStep | None

    @property
    def bearing_only(self) -> bool:
        """Whether the study runs it on the bearing rate whatever the scenario says (a law that sticks)."""
        return bool(self.law.needs_external_torque)  # type: ignore[attr-defined]


#: The laws the package ships, in kernel-code order. The compiled kernel holds these.
BUILT_IN: tuple[FrictionLawEntry, ...] = (
    FrictionLawEntry("coulomb", SmoothedCoulomb, None, coulomb_step),
    FrictionLawEntry("coulomb_viscous", CoulombViscous, ViscousFrictionParams, coulomb_viscous_step),
    FrictionLawEntry("stribeck", Stribeck, StribeckParams, stribeck_step),
    FrictionLawEntry("dahl", Dahl, DahlParams, dahl_step),
    FrictionLawEntry("lugre", LuGre, LuGreParams, lugre_step),
    FrictionLawEntry("karnopp", Karnopp, KarnoppParams, karnopp_step),
)

_LAWS: list[FrictionLawEntry] = []


def register(entry: FrictionLawEntry) -> int:
    """Add a law to the registry and set its class's ``code``; returns the code.

    Raises
    ------
    ValueError
        If the name is taken, the class is registered already, a law beyond the six of
        :data:`gimbalstab.params_library.FRICTION_LAWS` has no parameter table, or a field of
        the table has no default (a config names only the keys it changes).
    """
    if any(e.name == entry.name for e in _LAWS):
        raise ValueError(f"friction law {entry.name!r} is registered already")
    if any(e.law is entry.law for e in _LAWS):
        raise ValueError(f"{entry.law.__name__} is registered already, as another law")
    if entry.table is None and entry.name not in FRICTION_LAWS:
        raise ValueError(f"friction law {entry.name!r} needs a parameter table for [friction.{entry.name}]")
    if entry.table is not None and not all(
        f.default is not MISSING or f.default_factory is not MISSING for f in fields(entry.table)
    ):
        raise ValueError(f"every field of [friction.{entry.name}] ({entry.table.__name__}) needs a default")
    code = len(_LAWS)
    entry.law.code = code  # type: ignore[attr-defined]
    _LAWS.append(entry)
    return code


for _entry in BUILT_IN:
    register(_entry)


def laws() -> tuple[FrictionLawEntry, ...]:
    """Every registered law, in code order (the built-in ones first)."""
    return tuple(_LAWS)


def law_names() -> tuple[str, ...]:
    """The registered laws' names, in code order: the config's choices and the study's default list."""
    return tuple(e.name for e in _LAWS)


def entry(name: str) -> FrictionLawEntry:
    """The registered law called ``name``.

    Raises
    ------
    ConfigError
        Keyed ``friction.law``, if no law has that name.
    """
    for e in _LAWS:
        if e.name == name:
            return e
    raise ConfigError(f"must be one of {', '.join(law_names())}, found {name!r}", key="friction.law")


def unregister(name: str) -> None:
    """Remove a law registered at run time (for tests); the built-in laws stay.

    Raises
    ------
    ValueError
        For a built-in law, or one registered before another that is still registered.
    """
    e = entry(name)
    if e in BUILT_IN or _LAWS[-1] is not e:
        raise ValueError(f"only the last law registered at run time can be removed, not {name!r}")
    _LAWS.pop()
    e.law.code = -1  # type: ignore[attr-defined]
