"""Runtime of the one fixed-gain form (DESIGN.md 2)."""

from __future__ import annotations

import numpy as np

from gimbalstab.design.fixed_gain import FixedGainForm


class FixedGainController:
    """Simulates a :class:`~gimbalstab.design.FixedGainForm` one sample at a time."""

    def __init__(self, form: FixedGainForm) -> None:
        self.form = form
        self.period = form.period
        self.reset()

    def reset(self) -> None:
        """Zero controller state."""
        self.x_c = np.zeros(self.form.order)

    def step(self, z: float, cmd: float) -> float:
        """u_lin = C_c x_c + D_c e; u = clip(u_lin); x_c <- A_c x_c + B_c e + E_c (u - u_lin)."""
        f = self.form
        e = np.array([z, cmd])
        u_lin = float(f.C_c @ self.x_c + f.D_c @ e)
        u = min(max(u_lin, -f.saturation), f.saturation)
        self.x_c = f.A_c @ self.x_c + f.B_c @ e + f.E_c * (u - u_lin)
        return u
