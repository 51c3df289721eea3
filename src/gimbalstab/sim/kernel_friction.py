"""The friction laws of :mod:`gimbalstab.model.friction`, line for line in compiled code.

Each law is an integer code, a float parameter vector (``law.params``, zero-padded to
:data:`FRICTION_NPARAM`) and one scalar state (Dahl's torque, LuGre's bristle angle; the
memoryless laws pass it through). :func:`friction_torque` reproduces each law's ``step``
with the same operations in the same order, so the compiled loop and the reference
agree to rounding.

The kernel inlines this module's functions; :mod:`gimbalstab.sim.kernel_cache` drops numba's
cached kernel when any kernel module's source changes.
"""

from __future__ import annotations

import math

import numba

from gimbalstab.sim import kernel_cache  # noqa: F401 - first: drops a cache built from other kernel sources

# Codes are those of the model library (each law's ``code``); see its parameter table.
FRICTION_NONE = -1  # T_f = 0
FRICTION_SMOOTHED_COULOMB = 0  # [T_o, eps]
FRICTION_COULOMB_VISCOUS = 1  # [T_o, eps, b]
FRICTION_STRIBECK = 2  # [T_c, T_s, v_s, delta, b, eps]
FRICTION_DAHL = 3  # [T_c, sigma, alpha], state T
FRICTION_LUGRE = 4  # [T_c, T_s, v_s, delta, sigma0, sigma1, sigma2], state z
FRICTION_KARNOPP = 5  # [T_c, T_s, b, dv], reads the stick torque
FRICTION_CODES = (0, 1, 2, 3, 4, 5)
FRICTION_NPARAM = 8  # length of every law's (zero-padded) parameter vector


@numba.njit(cache=True, inline="always")
def _sat(q: float) -> float:  # pragma: no cover - compiled
    """q clipped to [-1, 1] (branches, which predict well: a substep is mostly saturated like the last)."""
    return 1.0 if q > 1.0 else -1.0 if q < -1.0 else q


@numba.njit(cache=True, inline="always")
def _relax(z0: float, z_ss: float, a: float, h: float) -> tuple[float, float]:  # pragma: no cover - compiled
    """End value and substep mean of dz/dt = a (z_ss - z): ``friction.dynamic._relax``."""
    ah = a * h
    if ah == 0.0:
        return z0, z0
    e = -math.expm1(-ah)
    return z0 + (z_ss - z0) * e, z_ss + (z0 - z_ss) * (e / ah)


@numba.njit(cache=True, inline="always")
def _stribeck_level(v: float, tc: float, ts: float, vs: float, delta: float) -> float:  # pragma: no cover
    """g(v) = T_c + (T_s - T_c) exp(-|v / v_s|^delta): ``friction.stribeck_level``."""
    return tc + (ts - tc) * math.exp(-(abs(v / vs) ** delta))


@numba.njit(cache=True)
def _dahl_u_after(u0: float, travel: float, k: float, a: float) -> float:  # pragma: no cover - compiled
    """``Dahl._u_after`` for alpha != 1: u after ``travel`` rad of du/dtheta = -k u^alpha."""
    u0 = max(u0, 0.0)
    if u0 == 0.0:
        return 0.0
    w = u0 ** (1.0 - a) - (1.0 - a) * k * travel
    if a < 1.0:
        return w ** (1.0 / (1.0 - a)) if w > 0.0 else 0.0
    return w ** (1.0 / (1.0 - a))


@numba.njit(cache=True)
def _dahl(p: tuple[float, ...], rel: float, s: float, h: float) -> tuple[float, float]:  # pragma: no cover
    """``Dahl.step``: mean torque over the substep and the next torque state."""
    if rel == 0.0:
        return s, s
    sg = 1.0 if rel > 0.0 else -1.0
    tc, travel = p[0], abs(rel) * h
    u0 = 1.0 - sg * s / tc
    if p[2] == 1.0:
        u1, u_mean = _relax(u0, 0.0, (p[1] / tc) * abs(rel), h)
    else:
        k = p[1] / tc
        u1 = _dahl_u_after(u0, travel, k, p[2])
        um = _dahl_u_after(u0, 0.5 * travel, k, p[2])
        u_mean = (u0 + 4.0 * um + u1) / 6.0
    return sg * tc * (1.0 - u_mean), sg * tc * (1.0 - u1)


@numba.njit(cache=True)
def _lugre(p: tuple[float, ...], rel: float, s: float, h: float) -> tuple[float, float]:  # pragma: no cover
    """``LuGre.step``: mean torque over the substep and the next bristle state."""
    if rel == 0.0:
        return p[4] * s, s
    g = _stribeck_level(rel, p[0], p[1], p[2], p[3])
    a = p[4] * abs(rel) / g
    z_ss = math.copysign(g, rel) / p[4]
    z1, z_mean = _relax(s, z_ss, a, h)
    return p[4] * z_mean + p[5] * (z1 - s) / h + p[6] * rel, z1


@numba.njit(cache=True, inline="always")
def friction_torque(
    code: int, p: tuple[float, ...], rel: float, s: float, h: float, stick: float
) -> tuple[float, float]:  # pragma: no cover - compiled
    """Friction torque (in-oz) held over the next substep of ``h`` s, and the law's next state.

    ``p`` holds the law's :data:`FRICTION_NPARAM` parameters, ``rel`` is the relative rate
    (rad/s) held over the substep, ``s`` the law's scalar state and ``stick`` the stick
    torque (in-oz) that Karnopp reads.
    """
    if code == FRICTION_SMOOTHED_COULOMB:
        return p[0] * _sat(rel / p[1]), s
    if code == FRICTION_COULOMB_VISCOUS:
        return p[0] * _sat(rel / p[1]) + p[2] * rel, s
    if code == FRICTION_STRIBECK:
        return _sat(rel / p[5]) * _stribeck_level(rel, p[0], p[1], p[2], p[3]) + p[4] * rel, s
    if code == FRICTION_DAHL:
        return _dahl(p, rel, s, h)
    if code == FRICTION_LUGRE:
        return _lugre(p, rel, s, h)
    if code == FRICTION_KARNOPP:
        if abs(rel) < p[3]:
            ts = p[1]
            return (ts if stick > ts else -ts if stick < -ts else stick), s
        return (1.0 if rel > 0.0 else -1.0) * p[0] + p[2] * rel, s
    return 0.0, s
