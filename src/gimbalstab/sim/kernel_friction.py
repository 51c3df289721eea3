"""The compiled kernel's friction: each built-in law's own step, dispatched on its code.

Each law is an integer code (its place in :mod:`gimbalstab.model.friction.registry`), a float
parameter vector (``law.params``, zero-padded to :data:`FRICTION_NPARAM`) and one scalar state
(Dahl's torque, LuGre's bristle angle; the memoryless laws pass it through). The steps are the
laws' own ``*_step`` functions (``register_jitable``), which the reference ``step`` runs too, so
the compiled loop and the reference agree to rounding. Nothing here names a law: the slots
below are filled from the registry's built-in laws, in code order.

The kernel inlines this module's functions; :mod:`gimbalstab.sim.kernel_cache` drops numba's
cached kernel when any kernel module's or friction law's source changes.
"""

from __future__ import annotations

import numba

from gimbalstab.model.friction.registry import BUILT_IN, CompiledStep
from gimbalstab.sim import kernel_cache  # noqa: F401 - before any cached function: drops a stale cache

FRICTION_NONE = -1  # T_f = 0
FRICTION_NPARAM = 8  # length of every law's (zero-padded) parameter vector
FRICTION_SLOTS = 8  # compiled laws the dispatch holds


@numba.njit(cache=True, inline="always")
def _no_law(
    p: tuple[float, ...], rel: float, s: float, h: float, stick: float
) -> tuple[float, float]:  # pragma: no cover - compiled
    """An empty slot: no torque."""
    return 0.0, s


def _slots() -> tuple[CompiledStep, ...]:
    """The built-in laws' compiled steps in code order, padded with empty slots."""
    if len(BUILT_IN) > FRICTION_SLOTS:
        raise RuntimeError(f"the kernel holds {FRICTION_SLOTS} compiled friction laws, the registry {len(BUILT_IN)}")
    steps: list[CompiledStep] = [e.compiled_step if e.compiled_step is not None else _no_law for e in BUILT_IN]
    return tuple(steps + [_no_law] * (FRICTION_SLOTS - len(steps)))


#: The codes the kernel runs: the built-in laws with a compiled step (a law registered at run time is not one).
FRICTION_CODES = tuple(code for code, e in enumerate(BUILT_IN) if e.compiled_step is not None)
#: The law whose saturated samples the kernel takes in closed form.
FRICTION_SMOOTHED_COULOMB = next(code for code, e in enumerate(BUILT_IN) if e.name == "coulomb")
_S0, _S1, _S2, _S3, _S4, _S5, _S6, _S7 = _slots()


@numba.njit(cache=True, inline="always")
def friction_torque(
    code: int, p: tuple[float, ...], rel: float, s: float, h: float, stick: float
) -> tuple[float, float]:  # pragma: no cover - compiled
    """Friction torque (in-oz) held over the next substep of ``h`` s, and the law's next state.

    ``p`` holds the law's :data:`FRICTION_NPARAM` parameters, ``rel`` is the relative rate
    (rad/s) held over the substep, ``s`` the law's scalar state and ``stick`` the stick
    torque (in-oz) that a sticking law (Karnopp) reads.
    """
    if code == 0:
        return _S0(p, rel, s, h, stick)
    if code == 1:
        return _S1(p, rel, s, h, stick)
    if code == 2:
        return _S2(p, rel, s, h, stick)
    if code == 3:
        return _S3(p, rel, s, h, stick)
    if code == 4:
        return _S4(p, rel, s, h, stick)
    if code == 5:
        return _S5(p, rel, s, h, stick)
    if code == 6:
        return _S6(p, rel, s, h, stick)
    if code == 7:
        return _S7(p, rel, s, h, stick)
    return 0.0, s
