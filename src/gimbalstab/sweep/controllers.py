"""The controllers a sweep tests, by name, and the linear stability check of a run.

Each name resolves to a design function ``scenario -> SweepController``. "lqg" is the
paper's design. "pi-notch" comes from ``gimbalstab.design.pi_notch``, which must provide
``design_pi_notch(scenario) -> FixedGainForm`` (the PI + notch tuner of issue 3); until
it does, asking for it is a :class:`~gimbalstab.errors.SweepError`, raised before any run.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from gimbalstab.controllers import Controller, FixedGainController, PaperLQG
from gimbalstab.design import FixedGainForm, LQGDesign, design_scenario, lqg_fixed_gain
from gimbalstab.errors import SweepError
from gimbalstab.params import Scenario
from gimbalstab.sim import SampledPlant

PI_NOTCH_MODULE = "gimbalstab.design.pi_notch"
PI_NOTCH_FUNCTION = "design_pi_notch"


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


def _pi_notch_function() -> Callable[[Scenario], FixedGainForm]:
    try:
        module = importlib.import_module(PI_NOTCH_MODULE)
    except ModuleNotFoundError:
        raise SweepError(
            f"controller 'pi-notch' is not available: {PI_NOTCH_MODULE} is not installed (issue 3)"
        ) from None
    fn = getattr(module, PI_NOTCH_FUNCTION, None)
    if not callable(fn):
        raise SweepError(
            f"controller 'pi-notch' is not available yet: {PI_NOTCH_MODULE} has no "
            f"{PI_NOTCH_FUNCTION}(scenario) -> FixedGainForm (the PI + notch tuner of issue 3)"
        )
    return fn


def _pi_notch(scenario: Scenario) -> SweepController:
    form = _pi_notch_function()(scenario)
    if not isinstance(form, FixedGainForm):
        raise SweepError(f"{PI_NOTCH_MODULE}.{PI_NOTCH_FUNCTION} returned {type(form).__name__}, not a FixedGainForm")
    return SweepController(name="pi-notch", form=form)


def design_function(name: str) -> Callable[[Scenario], SweepController]:
    """The design function of a controller name; checks that it can be built at all."""
    if name == "lqg":
        return _lqg
    if name == "pi-notch":
        _pi_notch_function()
        return _pi_notch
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
