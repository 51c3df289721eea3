"""Bearing friction laws, driven by the relative rate across the bearing."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gimbalstab.params import FrictionParams


@dataclass(frozen=True)
class SmoothedCoulomb:
    """T_f = T_o clip(dtheta / eps, -1, 1): Fig. 2(b), made continuous near zero (Sec. V).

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

    @classmethod
    def from_params(cls, p: FrictionParams) -> SmoothedCoulomb:
        return cls(coulomb_torque=p.coulomb_torque, smoothing_rate=p.smoothing_rate)

    def torque(self, relative_rate: float) -> float:
        """Friction torque (in-oz) opposing a relative rate (rad/s)."""
        s = relative_rate / self.smoothing_rate
        return self.coulomb_torque * (1.0 if s > 1.0 else -1.0 if s < -1.0 else s)

    def torque_array(self, relative_rate: np.ndarray) -> np.ndarray:
        """Vectorised :meth:`torque`."""
        return self.coulomb_torque * np.clip(relative_rate / self.smoothing_rate, -1.0, 1.0)
