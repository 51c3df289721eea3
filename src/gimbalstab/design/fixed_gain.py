"""The one form of every fixed-gain controller (DESIGN.md 2).

    u_lin = C_c x_c + D_c [z, cmd]
    u     = clip(u_lin, -u_max, u_max)
    x_c  <- A_c x_c + B_c [z, cmd] + E_c (u - u_lin)
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from gimbalstab.design.lqg import LQGDesign
from gimbalstab.model.lti import DiscreteSS

Array = np.ndarray


@dataclass(frozen=True)
class FixedGainForm:
    """A linear discrete controller followed by a saturation whose output is fed back.

    Attributes
    ----------
    A_c, B_c, C_c, D_c, E_c
        Shapes (n, n), (n, 2), (n,), (2,), (n,). Inputs are ``[z (V), cmd (V)]``.
    saturation
        u_max, V.
    period
        Sample period, s.
    F_c, F_d
        Optional diagnostic output ``y_d = F_c x_c + F_d [z, cmd]``, shapes (n,) and (2,),
        evaluated with the state before its update (for the LQG, the friction estimate
        T_f hat, in-oz). None when the controller has none.
    """

    A_c: Array
    B_c: Array
    C_c: Array
    D_c: Array
    E_c: Array
    saturation: float
    period: float
    F_c: Array | None = None
    F_d: Array | None = None

    @property
    def order(self) -> int:
        return int(self.A_c.shape[0])

    def linear(self) -> DiscreteSS:
        """The linear region as a system from ``[z, cmd]`` (V) to ``u_lin`` (V): u = u_lin, so E_c drops out."""
        n = self.order
        return DiscreteSS(
            A=self.A_c.reshape(n, n), B=self.B_c.reshape(n, 2), C=self.C_c.reshape(1, n),
            D=self.D_c.reshape(1, 2), dt=self.period,
        )

    def to_control(self) -> Any:
        """:meth:`linear` as a python-control ``StateSpace`` with inputs ``z, cmd`` and output ``u``, ``dt`` set.

        Examples
        --------
        >>> from gimbalstab.config import load_scenario
        >>> from gimbalstab.design import design_scenario
        >>> k = design_scenario(load_scenario()).controller().to_control()
        >>> k.input_labels, k.output_labels, k.dt
        (['z', 'cmd'], ['u'], 0.0025)
        """
        return self.linear().to_control(inputs=["z", "cmd"], outputs=["u"])


def lqg_fixed_gain(design: LQGDesign, *, friction_estimate: bool = False) -> FixedGainForm:
    """The LQG of eqs. (10), (11), (16) in fixed-gain form, with x_c the prior x_bar_k.

    x_hat = (I - K C) x_bar + K z - 10 K cmd, u_lin = -G x_hat + g_c cmd, and
    x_bar' = A_d x_hat + B_d u with u the applied (saturated) control. With
    ``friction_estimate``, the diagnostic row (F_c, F_d) gives T_f hat (in-oz), the friction
    state of x_hat.
    """
    p = design.plant
    n = p.Ad.shape[0]
    K, G, C = design.K, design.G, p.C
    I_KC = np.eye(n) - np.outer(K, C)
    Hz = K  # x_hat's gain on z
    Hc = -design.error_gain * K  # x_hat's gain on cmd
    C_c = -G @ I_KC
    D_c = np.array([-G @ Hz, -G @ Hc + design.command_gain])
    A_c = p.Ad @ I_KC + np.outer(p.Bd, C_c)
    B_c = np.column_stack([p.Ad @ Hz, p.Ad @ Hc]) + np.outer(p.Bd, D_c)
    f = p.states.friction
    F_c = I_KC[f].copy()  # T_f hat = x_hat[friction]
    F_d = np.array([Hz[f], Hc[f]])
    return FixedGainForm(
        A_c=A_c,
        B_c=B_c,
        C_c=C_c,
        D_c=D_c,
        E_c=p.Bd.copy(),
        saturation=design.saturation,
        period=p.period,
        F_c=F_c if friction_estimate else None,
        F_d=F_d if friction_estimate else None,
    )
