"""Build the self-tuning LQG from a scenario and a spec: the schedule, its check, and the fallback."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from gimbalstab.analysis.loop import fixed_gain_loop
from gimbalstab.design.lqg import LQGDesign, design_lqg
from gimbalstab.errors import ConfigError, WeightRangeError
from gimbalstab.model.plant import scenario_model
from gimbalstab.params import Scenario
from gimbalstab.selftune.check import ScheduleCheck, check_schedule
from gimbalstab.selftune.controller import SelfTuningLQG
from gimbalstab.selftune.schedule import GainSchedule, design_schedule, with_mode_frequency
from gimbalstab.selftune.spec import SelfTuneSpec


_FALLBACK_KEYS = {"regulator.control_weight": "selftune.fallback.control_weight",
                  "input_noise_psd": "selftune.fallback.input_noise_psd"}


def fallback_design(scenario: Scenario, spec: SelfTuneSpec) -> LQGDesign:
    """The robust fixed LQG at the nominal plant, with the fallback's R_u and LTR weight.

    Raises
    ------
    ConfigError
        Naming ``selftune.fallback`` when it is not stable (spectral radius below
        ``selftune.max_spectral_radius``) over the whole range, checked at the grid and at
        the midpoints.
    """
    fb = spec.fallback
    regulator = dataclasses.replace(scenario.regulator, control_weight=fb.control_weight)
    try:
        d = design_lqg(scenario_model(scenario), estimator=scenario.estimator, regulator=regulator,
                       period=scenario.sampling.period, saturation=scenario.actuator.saturation,
                       input_noise_psd=fb.input_noise_psd)
    except WeightRangeError as exc:  # the fallback's own weights are named as the fallback's keys
        key = _FALLBACK_KEYS.get(exc.key or "", exc.key)
        raise WeightRangeError(exc.message, key=key) from None
    grid = spec.grid_hz
    points = sorted(set(grid) | {0.5 * (a + b) for a, b in zip(grid, grid[1:])})
    form = d.controller()
    for f in points:
        rho = fixed_gain_loop(with_mode_frequency(scenario, mode=spec.mode, frequency_hz=f), form).spectral_radius()
        if not rho < spec.max_spectral_radius:
            raise ConfigError(
                f"the fallback LQG (control_weight = {fb.control_weight:g}, input_noise_psd = {fb.input_noise_psd:g}) "
                f"is not robust over the range: spectral radius {rho:.4f} with the mode at {f:.4g} Hz, above "
                f"selftune.max_spectral_radius = {spec.max_spectral_radius:g}; raise either weight",
                key="selftune.fallback")
    return d


@dataclass(frozen=True)
class SelfTuneDesign:
    """Everything offline: the schedule, its check, and the fallback.

    Attributes
    ----------
    spec
        What it was designed for.
    schedule
        The LQG designs on the grid.
    check
        The interpolated schedule's stability check.
    fallback
        The robust fixed LQG.
    """

    spec: SelfTuneSpec
    schedule: GainSchedule
    check: ScheduleCheck
    fallback: LQGDesign

    def controller(self) -> SelfTuningLQG:
        """A fresh self-tuning LQG of this design."""
        return SelfTuningLQG(self.schedule, self.fallback, self.spec)


def design_selftune(scenario: Scenario, spec: SelfTuneSpec) -> SelfTuneDesign:
    """Design the schedule, check it (refusing a grid too coarse) and design the fallback.

    Raises
    ------
    ConfigError
        From :func:`design_schedule`, :func:`check_schedule` and :func:`fallback_design`.
    """
    schedule = design_schedule(scenario, spec)
    check = check_schedule(schedule, scenario, check_points=spec.check_points,
                           max_spectral_radius=spec.max_spectral_radius, check_tolerance_hz=spec.check_tolerance_hz,
                           max_rms_loss=spec.max_rms_loss)
    return SelfTuneDesign(spec=spec, schedule=schedule, check=check, fallback=fallback_design(scenario, spec))
