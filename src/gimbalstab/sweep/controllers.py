"""The controllers a sweep tests, by name, and the linear stability check of a run.

"lqg" is the paper's design, made on the plant the mode says. "pi-notch" is the tuned
PI + notch design the spec carries (``gimbalstab tune``; by default the shipped one),
tested unchanged on every sampled plant.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from gimbalstab.controllers import Controller, FixedGainController, PaperLQG
from gimbalstab.design import FixedGainForm, LQGDesign, design_scenario, lqg_fixed_gain
from gimbalstab.design.pi_notch import PINotchSpec, pi_notch_fixed_gain
from gimbalstab.errors import SweepError
from gimbalstab.params import Scenario
from gimbalstab.sim import SampledPlant


@dataclass(frozen=True)
class SweepController:
    """A designed controller: its fixed-gain form (for the stability check) and its runtime."""

    name: str
    form: FixedGainForm
    lqg: LQGDesign | None = None  # the paper-form design, for the readable PaperLQG

    def runtime(self) -> Controller:
        """A fresh runtime object, for the per-run reference simulation."""
        if self.lqg is not None:
            return PaperLQG(self.lqg)
        return FixedGainController(self.form)


def _lqg(scenario: Scenario) -> SweepController:
    d = design_scenario(scenario)
    return SweepController(name="lqg", form=lqg_fixed_gain(d, friction_estimate=True), lqg=d)


def design_function(name: str, *, pi_notch: PINotchSpec | None = None) -> Callable[[Scenario], SweepController]:
    """The design function of a controller name: ``scenario -> SweepController``.

    Raises
    ------
    SweepError
        For an unknown name, or "pi-notch" without a design.
    """
    if name == "lqg":
        return _lqg
    if name == "pi-notch":
        if pi_notch is None:
            raise SweepError("controller 'pi-notch' needs a PI + notch design (gimbalstab tune)")
        form = pi_notch_fixed_gain(pi_notch)
        return lambda scenario: SweepController(name="pi-notch", form=form)
    raise SweepError(f"unknown controller {name!r}; expected lqg or pi-notch")


def closed_loop_radius(plant: SampledPlant, form: FixedGainForm) -> float:
    """Spectral radius of the linear sampled closed loop: no friction, no saturation, cmd = 0.

    The truth plant over one sample is x' = Phi_T x + Gamma_T K_c K_T u, with
    Phi_T = Phi^m and Gamma_T = sum_j Phi^j Gamma over the m substeps; the gyro reads
    z = -10 K_G x4. A radius at or above 1 means the loop is unstable whatever the
    disturbance; below 1, the run is simulated.

    Examples
    --------
    >>> from gimbalstab.config import load_scenario
    >>> from gimbalstab.sim import sampled_plant
    >>> s = load_scenario()
    >>> r = closed_loop_radius(sampled_plant(s), _lqg(s).form)
    >>> bool(r < 1.0)
    True
    """
    Phi, Gamma = plant.Phi, plant.Gamma
    n = Phi.shape[0]
    Phi_T, Gamma_T, power = np.eye(n), np.zeros(n), np.eye(n)
    for _ in range(plant.substeps):
        Gamma_T = Gamma_T + power @ Gamma
        power = power @ Phi
    Phi_T = power
    Cz = np.zeros(n)
    Cz[3] = -plant.error_gain * plant.scale_factor  # z = 10 (cmd - K_G x4) at cmd = 0
    g = Gamma_T * plant.torque_gain
    d, b = form.D_c[0], form.B_c[:, 0]
    top = np.hstack([Phi_T + d * np.outer(g, Cz), np.outer(g, form.C_c)])
    bottom = np.hstack([np.outer(b, Cz), form.A_c])
    with np.errstate(all="ignore"):
        eig = np.linalg.eigvals(np.vstack([top, bottom]))
    return float(np.max(np.abs(eig)))
