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
        self.diagnostic = float("nan")

    @property
    def friction_estimate(self) -> float:
        """The form's diagnostic output at the last step (T_f hat for the LQG, in-oz); NaN if none."""
        return self.diagnostic

    def step(self, z: float, cmd: float) -> float:
        """u_lin = C_c x_c + D_c e; u = clip(u_lin); x_c <- A_c x_c + B_c e + E_c (u - u_lin)."""
        f = self.form
        e = np.array([z, cmd])
        u_lin = float(f.C_c @ self.x_c + f.D_c @ e)
        u = min(max(u_lin, -f.saturation), f.saturation)
        if f.F_c is not None and f.F_d is not None:
            self.diagnostic = float(f.F_c @ self.x_c + f.F_d @ e)
        self.x_c = f.A_c @ self.x_c + f.B_c @ e + f.E_c * (u - u_lin)
        return u


def fixed_gain_form_of(controller: object) -> FixedGainForm | None:
    """The fixed-gain form that behaves as ``controller`` from its reset state, or None.

    Known are :class:`FixedGainController`, :class:`~gimbalstab.controllers.PaperLQG`
    (through :func:`~gimbalstab.design.lqg_fixed_gain` with its T_f hat row)
    and :class:`~gimbalstab.controllers.NoControl` (order 0, u = 0). The compiled
    simulator runs these; any other controller goes through the reference loop.

    Examples
    --------
    >>> from gimbalstab.controllers import NoControl
    >>> fixed_gain_form_of(NoControl(period=0.0025)).order
    0
    """
    from gimbalstab.controllers.base import NoControl
    from gimbalstab.controllers.lqg import PaperLQG
    from gimbalstab.design.fixed_gain import lqg_fixed_gain

    if isinstance(controller, FixedGainController):
        return controller.form
    if isinstance(controller, PaperLQG):
        return lqg_fixed_gain(controller.design, friction_estimate=True)
    if isinstance(controller, NoControl):
        z = np.zeros(0)
        return FixedGainForm(
            A_c=np.zeros((0, 0)), B_c=np.zeros((0, 2)), C_c=z, D_c=np.zeros(2), E_c=z,
            saturation=float("inf"), period=controller.period,
        )
    return None
