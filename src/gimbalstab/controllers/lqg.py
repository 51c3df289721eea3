"""The paper-form LQG runtime, eqs. (10), (11) and (16): the readable reference."""

from __future__ import annotations

import numpy as np

from gimbalstab.design.lqg import LQGDesign


class PaperLQG:
    """Current-form Kalman filter and friction-cancelling LQR law (docs/model.md).

    Each step predicts with the controls actually applied, corrects with the measurement of
    this instant, then computes and saturates the control. A design for a computation delay
    also predicts with the control of two samples back, which acted for the first delta
    seconds of the last sample, and feeds the last control back through g_u.

    Examples
    --------
    >>> from gimbalstab.config import load_scenario
    >>> from gimbalstab.design import design_scenario
    >>> ctrl = PaperLQG(design_scenario(load_scenario()))
    >>> ctrl.step(0.0, 0.0)
    0.0
    """

    def __init__(self, design: LQGDesign) -> None:
        self.design = design
        self.period = design.plant.period
        self.reset()

    def reset(self) -> None:
        """Zero state estimate and zero previous controls."""
        n = len(self.design.K)
        self.x_hat = np.zeros(n)
        self.x_bar = np.zeros(n)
        self.innovation = 0.0
        self.u = 0.0  # u_{k-1}
        self.u_before = 0.0  # u_{k-2}

    @property
    def friction_estimate(self) -> float:
        """T_f hat, in-oz."""
        return float(self.x_hat[self.design.plant.states.friction])

    def step(self, z: float, cmd: float) -> float:
        """One sample of eqs. (11), (10), (16), in that order."""
        d, p = self.design, self.design.plant
        self.x_bar = p.Ad @ self.x_hat + p.B0 * self.u  # eq. (11), with the applied u_{k-1}
        if p.delayed:
            self.x_bar = self.x_bar + p.B1 * self.u_before  # u_{k-2}, applied for the first delta s
        self.innovation = float(z - p.C @ self.x_bar - d.error_gain * cmd)  # z_k - C x_bar_k - 10 cmd_k
        self.x_hat = self.x_bar + d.K * self.innovation  # eq. (10)
        u_lin = -d.G @ self.x_hat - d.previous_control_gain * self.u + d.command_gain * cmd  # eq. (16)
        self.u_before, self.u = self.u, float(np.clip(u_lin, -d.saturation, d.saturation))
        return self.u
