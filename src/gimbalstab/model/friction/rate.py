"""The relative rate across the bearing, and the stick torque a Karnopp law needs."""

from __future__ import annotations

import numpy as np

from gimbalstab.errors import SimulationError

Array = np.ndarray

#: The friction's relative rate: the LOS rate, or the rigid-body (bearing) rate
#: (:meth:`gimbalstab.model.plant.StateMap.relative_rate`).
RELATIVE_RATES = ("los", "bearing")


def stick_torque(*, c: Array, Phi: Array, Gamma: Array, x: Array, drive_torque: float, next_base_rate: float) -> float:
    """The friction torque (in-oz) that makes the relative rate zero at the end of a substep.

    With the substep map x' = Phi x + Gamma (drive_torque - T_f) and relative rate
    c . x - base, it solves c . x' = next_base_rate:
    T_stick = drive_torque + (c . Phi x - next_base_rate) / (c . Gamma).

    Parameters
    ----------
    c
        From :meth:`gimbalstab.model.plant.StateMap.relative_rate`.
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
