"""The controllers a sweep tests, by name, and the linear stability check of a run.

"lqg" is the paper's design, made on the plant the mode says. "pi-notch" is the tuned
PI + notch design the spec carries (``gimbalstab tune``; by default the shipped one),
tested unchanged on every sampled plant. "none" is the uncontrolled gimbal (u = 0): its
linear loop is the open-loop plant, whose rigid body is a pole at z = 1, so its radius is
recorded but does not make the run unstable (friction holds the gimbal back).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from gimbalstab.analysis.loop import fixed_gain_loop
from gimbalstab.controllers import Controller, FixedGainController, NoControl, PaperLQG
from gimbalstab.controllers.fixed_gain import fixed_gain_form_of
from gimbalstab.design import FixedGainForm, LQGDesign, design_scenario, lqg_fixed_gain
from gimbalstab.design.pi_notch import PINotchSpec, pi_notch_fixed_gain
from gimbalstab.errors import SweepError
from gimbalstab.params import Scenario


@dataclass(frozen=True)
class SweepController:
    """A designed controller: its fixed-gain form (for the stability check) and its runtime."""

    name: str
    form: FixedGainForm
    lqg: LQGDesign | None = None  # the paper-form design, for the readable PaperLQG
    closes_loop: bool = True  # False for "none": its radius does not make a run unstable

    def runtime(self) -> Controller:
        """A fresh runtime object, for the per-run reference simulation."""
        if self.lqg is not None:
            return PaperLQG(self.lqg)
        return FixedGainController(self.form)


def _lqg(scenario: Scenario) -> SweepController:
    d = design_scenario(scenario)
    return SweepController(name="lqg", form=lqg_fixed_gain(d, friction_estimate=True), lqg=d)


def design_function(
    name: str, *, pi_notch: PINotchSpec | None = None, lqg_form: FixedGainForm | None = None
) -> Callable[[Scenario], SweepController]:
    """The design function of a controller name: ``scenario -> SweepController``.

    Raises
    ------
    SweepError
        For an unknown name, or "pi-notch" without a design.
    """
    if name == "lqg" and lqg_form is not None:  # a design file's LQG, tested as it is on every plant
        return lambda scenario: SweepController(name="lqg", form=lqg_form)
    if name == "lqg":
        return _lqg
    if name == "pi-notch":
        if pi_notch is None:
            raise SweepError("controller 'pi-notch' needs a PI + notch design (gimbalstab tune)")
        form = pi_notch_fixed_gain(pi_notch)
        return lambda scenario: SweepController(name="pi-notch", form=form)
    if name == "none":
        return _none
    raise SweepError(f"unknown controller {name!r}; expected lqg, pi-notch or none")


def _none(scenario: Scenario) -> SweepController:
    form = fixed_gain_form_of(NoControl(period=scenario.sampling.period))
    if form is None:
        raise SweepError("no fixed-gain form for NoControl")
    return SweepController(name="none", form=form, closes_loop=False)


def closed_loop_radius(scenario: Scenario, form: FixedGainForm) -> float:
    """Spectral radius of the linear sampled closed loop: no friction, no saturation, cmd = 0.

    The loop is the one the margins are computed on (:func:`gimbalstab.analysis.loop.fixed_gain_loop`),
    with the scenario's computation delay in the sampled plant. A radius at or above 1 means
    the loop is unstable whatever the disturbance; below 1, the run is simulated.

    Examples
    --------
    >>> from gimbalstab.config import load_scenario
    >>> s = load_scenario()
    >>> bool(closed_loop_radius(s, _lqg(s).form) < 1.0)
    True
    >>> d = load_scenario(overrides={"sampling": {"delay": 0.0025}})
    >>> round(closed_loop_radius(d, _lqg(d).form), 3)  # the paper's design, one sample late
    1.218
    """
    with np.errstate(all="ignore"):
        return fixed_gain_loop(scenario, form, delay=scenario.loop_delay).spectral_radius()
