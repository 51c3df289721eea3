"""Tune the LQG's weights for the least simulated LOS-rate rms under margin limits.

The family is the delay-aware LQG of :func:`gimbalstab.design.design_lqg` at the scenario's
computation delay delta (at delta = 0 it is the paper's design): the tuner chooses the
control weight R_u, the friction process-noise PSD Q and the loop-transfer-recovery input
noise q. Every grid point is screened by its loop margins at delta before it is simulated,
as the PI + notch tuner does; the margins are those of the loop broken at the plant input.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from gimbalstab.analysis.margins import LoopMargins, MarginDemand, continuous_plant_model, fixed_gain_loop, loop_margins
from gimbalstab.design.lqg import LQGDesign, design_lqg
from gimbalstab.design.fixed_gain import FixedGainForm
from gimbalstab.errors import ConfigError, DesignError
from gimbalstab.model.plant import build_model
from gimbalstab.params import Scenario
from gimbalstab.sim import sampled_plant
from gimbalstab.tuning.evaluate import MarginLimits, los_rate_rms

Progress = Callable[[str, float], None]


@dataclass(frozen=True, kw_only=True)
class LQGTuningSpec(MarginLimits):
    """The weights the LQG tuner may choose; the margins it must hold are its :class:`MarginLimits`.

    Attributes
    ----------
    control_weight_grid
        R_u values, (rad/s)^2/V^2.
    process_noise_grid
        Q values of the friction random walk, (in-oz)^2/s.
    input_noise_grid
        LTR input-torque noise PSD q values, (in-oz)^2/Hz (0: no LTR).
    training_seed, duration
        Seed and length (s) of every training run.
    """

    control_weight_grid: tuple[float, ...] = (1e-8, 3e-8, 1e-7, 3e-7, 1e-6, 3e-6, 1e-5, 3e-5, 1e-4, 3e-4)
    process_noise_grid: tuple[float, ...] = (10.0, 50.0, 250.0, 1000.0)
    input_noise_grid: tuple[float, ...] = (0.0, 1.0, 10.0, 100.0, 1000.0)
    training_seed: int = 1
    duration: float = 3.0  # s

    def __post_init__(self) -> None:
        super().__post_init__()
        for name in ("control_weight_grid", "process_noise_grid"):
            grid = getattr(self, name)
            if not grid or not all(math.isfinite(v) and v > 0 for v in grid):
                raise ConfigError(f"must be a non-empty list of positive numbers, found {grid!r}", key=name)
        if not self.input_noise_grid or not all(math.isfinite(v) and v >= 0 for v in self.input_noise_grid):
            raise ConfigError(f"must be a non-empty list of numbers >= 0, found {self.input_noise_grid!r}", key="input_noise_grid")
        if not self.duration > 0:
            raise ConfigError(f"must be > 0 s, found {self.duration!r}", key="duration")


@dataclass(frozen=True)
class LQGCandidate:
    """One grid point: its weights, margins at delta, and training rms (NaN if not simulated)."""

    control_weight: float
    process_noise: float
    input_noise: float
    stable: bool
    gain_margin_upper_db: float
    gain_margin_lower_db: float
    phase_margin_deg: float
    rms: float

    def meets(self, demand: MarginDemand) -> bool:
        """Whether the loop meets ``demand``."""
        return demand.met_by(stable=self.stable, gain_margin_upper_db=self.gain_margin_upper_db,
                             gain_margin_lower_db=self.gain_margin_lower_db, phase_margin_deg=self.phase_margin_deg)


@dataclass(frozen=True)
class LQGTuningResult:
    """The tuned LQG: its design, fixed-gain form, exact margins and training rms."""

    design: LQGDesign
    form: FixedGainForm
    margins: LoopMargins
    candidate: LQGCandidate
    tuning: LQGTuningSpec
    candidates: tuple[LQGCandidate, ...]


def design_with_weights(
    scenario: Scenario, *, control_weight: float, process_noise: float, input_noise: float, mode_weight: float,
    friction_rate: float | None = None,
) -> LQGDesign:
    """The delay-aware LQG of ``scenario`` (at its sampling.delay) with the given weights.

    ``friction_rate`` r_f (1/s) replaces the estimator's friction model by dT_f/dt = -r_f T_f + w
    (estimator.friction_time_constant = 1 / r_f; 0: the paper's random walk); None keeps the scenario's.
    """
    est = dataclasses.replace(scenario.estimator, process_noise_psd=process_noise)
    if friction_rate is not None:
        est = dataclasses.replace(est, friction_time_constant=1.0 / friction_rate if friction_rate > 0 else math.inf)
    reg = dataclasses.replace(scenario.regulator, control_weight=control_weight, mode_weight=mode_weight)
    model = build_model(gimbal=scenario.gimbal, gyro=scenario.gyro, actuator=scenario.actuator, estimator=est)
    return design_lqg(
        model,
        estimator=est,
        regulator=reg,
        period=scenario.sampling.period,
        delay=scenario.loop_delay,
        saturation=scenario.actuator.saturation,
        input_noise_psd=input_noise,
    )


def survey_lqg(
    scenario: Scenario,
    tuning: LQGTuningSpec = LQGTuningSpec(),
    *,
    simulate_if: Callable[[LQGCandidate], bool] | None = None,
    progress: Progress | None = None,
) -> list[LQGCandidate]:
    """Screen every grid point by its margins at delta, and simulate those that pass.

    ``simulate_if`` decides which screened points are simulated (default: those meeting
    the spec's margins); a survey for several margin demands passes the loosest.
    """
    cp = continuous_plant_model(scenario)
    plant = sampled_plant(scenario)
    delay = scenario.loop_delay
    span = max(tuning.min_gain_margin_db, 10.0) + 6.0
    wanted = simulate_if or (
        lambda c: c.meets(tuning.demand)
    )
    points = list(itertools.product(tuning.control_weight_grid, tuning.process_noise_grid, tuning.input_noise_grid))
    out: list[LQGCandidate] = []
    for i, (ru, q, ltr) in enumerate(points):
        try:
            form = design_with_weights(scenario, control_weight=ru, process_noise=q, input_noise=ltr,
                                       mode_weight=scenario.regulator.mode_weight).controller()
        except DesignError:
            out.append(LQGCandidate(ru, q, ltr, False, math.nan, math.nan, math.nan, math.nan))
            continue
        m = loop_margins(
            fixed_gain_loop(scenario, form, continuous_plant=cp, delay=delay),
            points=3000,
            exact_delay=False,
            gain_span_db=span,
        )
        c = LQGCandidate(ru, q, ltr, m.stable, m.gain_margin_upper_db, m.gain_margin_lower_db, m.phase_margin_deg, math.nan)
        if wanted(c):
            rms = los_rate_rms(form, scenario=scenario, plant=plant, seed=tuning.training_seed, duration=tuning.duration)
            c = dataclasses.replace(c, rms=rms)
        out.append(c)
        if progress is not None:
            progress("lqg weights", (i + 1) / len(points))
    return out


def best_candidate(candidates: Sequence[LQGCandidate], demand: MarginDemand) -> LQGCandidate | None:
    """The simulated candidate of least training rms that meets the margins, or None."""
    ok = [
        c
        for c in candidates
        if c.meets(demand) and math.isfinite(c.rms)
    ]
    return min(ok, key=lambda c: c.rms) if ok else None


def tune_lqg(
    scenario: Scenario, tuning: LQGTuningSpec = LQGTuningSpec(), *, progress: Progress | None = None
) -> LQGTuningResult:
    """Choose R_u, Q and the LTR weight for the least training LOS-rate rms under the margins.

    Raises
    ------
    DesignError
        When no grid point meets the margin demands at the scenario's delay.

    Examples
    --------
    >>> from gimbalstab.config import load_scenario
    >>> s = load_scenario()  # the brassboard (it warns that its mode lies near Nyquist)
    >>> t = LQGTuningSpec(control_weight_grid=(1e-5,), process_noise_grid=(250.0,), input_noise_grid=(100.0,), duration=1.0)
    >>> r = tune_lqg(s, t)
    >>> bool(r.margins.gain_margin_upper_db >= 6.0 and r.margins.phase_margin_deg >= 40.0)
    True
    """
    cands = survey_lqg(scenario, tuning, progress=progress)
    best = best_candidate(cands, tuning.demand)
    if best is None:
        raise DesignError(
            f"no LQG on the weight grid meets GM >= {tuning.min_gain_margin_db:g} dB and PM >= "
            f"{tuning.min_phase_margin_deg:g} deg at delay {scenario.loop_delay:g} s"
        )
    design = design_with_weights(
        scenario, control_weight=best.control_weight, process_noise=best.process_noise, input_noise=best.input_noise,
        mode_weight=scenario.regulator.mode_weight,
    )
    form = design.controller()
    margins = loop_margins(fixed_gain_loop(scenario, form, delay=scenario.loop_delay))
    return LQGTuningResult(
        design=design, form=form, margins=margins, candidate=best, tuning=tuning, candidates=tuple(cands)
    )
