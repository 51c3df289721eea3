"""The relative rate across the bearing, and the stick torque a Karnopp law needs."""

from __future__ import annotations

import numpy as np

from gimbalstab.errors import ConfigError, SimulationError

Array = np.ndarray

RELATIVE_RATES = ("los", "bearing")


def relative_rate_row(kind: str, *, mode_frequency: float) -> Array:
    """Row c over the truth states x1..x5 with relative rate = c . x - base rate (rad/s).

    Parameters
    ----------
    kind
        ``"los"``: the LOS rate x1, as in the paper's Fig. 1 (the default).
        ``"bearing"``: the rigid-body rate x1 + x3 / w_r^2, which excludes the bending mode;
        it responds to torque as 1/J, where the LOS rate responds, over a short substep,
        as 1/J + alpha (< 0 on the brassboard: the mode is non-collocated).
    mode_frequency
        w_r, rad/s.

    Examples
    --------
    >>> relative_rate_row("bearing", mode_frequency=2.0).tolist()
    [1.0, 0.0, 0.25, 0.0, 0.0]
    """
    c = np.zeros(5)
    c[0] = 1.0
    if kind == "bearing":
        c[2] = 1.0 / mode_frequency**2
    elif kind != "los":
        raise ConfigError(f"must be one of {', '.join(RELATIVE_RATES)}, found {kind!r}", key="relative_rate")
    return c


def stick_torque(*, c: Array, Phi: Array, Gamma: Array, x: Array, drive_torque: float, next_base_rate: float) -> float:
    """The friction torque (in-oz) that makes the relative rate zero at the end of a substep.

    With the substep map x' = Phi x + Gamma (drive_torque - T_f) and relative rate
    c . x - base, it solves c . x' = next_base_rate:
    T_stick = drive_torque + (c . Phi x - next_base_rate) / (c . Gamma).

    Parameters
    ----------
    c
        From :func:`relative_rate_row`.
    Phi, Gamma
        The truth plant's ZOH over one substep (Gamma per in-oz of net torque).
    x
        The state at the start of the substep.
    drive_torque
        K_c K_T u, in-oz.
    next_base_rate
        Base rate at the end of the substep, rad/s.

    Raises
    ------
    SimulationError
        If c . Gamma <= 0: this relative rate cannot be held by a torque at the bearing.
    """
    cg = float(c @ Gamma)
    if not cg > 0.0:
        raise SimulationError(
            f"the relative rate responds to bearing torque with gain c.Gamma = {cg:.3g} <= 0 over a "
            "substep, so no friction torque can stick it; use relative_rate = 'bearing'"
        )
    return float(drive_torque + (float(c @ (Phi @ x)) - next_base_rate) / cg)
