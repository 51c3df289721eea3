"""The static-offset scenario: the truth's mode frequency scaled, every design made at the nominal.

For each scale factor s the truth plant has the scheduled mode at s f_0, and four controllers
run on the same seeds: the self-tuning LQG, the paper's fixed LQG (designed at f_0), the
robust fixed LQG that the supervisor falls back to, and an oracle LQG designed at s f_0.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from gimbalstab.analysis.loop import fixed_gain_loop
from gimbalstab.analysis.metrics import run_metrics
from gimbalstab.controllers.base import Controller
from gimbalstab.controllers.lqg import PaperLQG
from gimbalstab.design.lqg import design_scenario
from gimbalstab.errors import ConfigError
from gimbalstab.params import Scenario
from gimbalstab.selftune.build import SelfTuneDesign
from gimbalstab.selftune.controller import SelfTuneTrace
from gimbalstab.selftune.schedule import design_at_frequency, with_mode_frequency
from gimbalstab.sim import SampledPlant, sampled_plant, simulate
from gimbalstab.sim.results import SimResult

Array = np.ndarray
Progress = Callable[[str, float], None]

CONTROLLERS = ("selftune", "fixed", "robust", "oracle")
#: The scales of the done-when table: 0.7 to 1.15 of the nominal in steps of 0.05.
DEFAULT_SCALES: tuple[float, ...] = tuple(round(0.7 + 0.05 * i, 2) for i in range(10))


@dataclass(frozen=True, kw_only=True)
class StaticOffsetSpec:
    """Which offsets, seeds and run length.

    Attributes
    ----------
    scales
        Truth mode frequency over the nominal, each > 0.
    seeds
        One run per seed and controller.
    duration
        Simulated time per run, s (statistics skip ``simulation.discard``).
    """

    scales: tuple[float, ...] = DEFAULT_SCALES
    seeds: tuple[int, ...] = (101, 102, 103, 104)
    duration: float = 20.0  # s

    def __post_init__(self) -> None:
        if not self.scales or not all(isinstance(s, (int, float)) and math.isfinite(s) and s > 0 for s in self.scales):
            raise ConfigError(f"must be a non-empty list of numbers > 0, found {list(self.scales)!r}", key="scales")
        if not self.seeds or not all(isinstance(s, int) and s >= 0 for s in self.seeds):
            raise ConfigError(f"must be a non-empty list of integers >= 0, found {list(self.seeds)!r}", key="seeds")
        if not (isinstance(self.duration, (int, float)) and math.isfinite(self.duration) and self.duration > 0):
            raise ConfigError(f"must be a finite number > 0 s, found {self.duration!r}", key="duration")


@dataclass(frozen=True)
class OffsetRow:
    """One offset's results.

    Attributes
    ----------
    scale, frequency_hz
        Truth mode frequency over the nominal, and in Hz.
    rms
        LOS-rate rms per controller (:data:`CONTROLLERS`) and seed, rad/s; inf for a run that
        diverged or sat at the saturation (a limit cycle).
    fixed_spectral_radius
        The paper's fixed LQG's linear closed-loop spectral radius on this truth.
    estimate_hz
        The self-tuning LQG's scheduled frequency, mean over the second half of each run, Hz, per seed.
    scheduled_fraction
        Fraction of samples in which the scheduled LQG acted, per seed.
    switches
        The supervisor's switches per seed.
    """

    scale: float
    frequency_hz: float
    rms: dict[str, tuple[float, ...]]
    fixed_spectral_radius: float
    estimate_hz: tuple[float, ...]
    scheduled_fraction: tuple[float, ...]
    switches: tuple[int, ...]

    def mean(self, controller: str) -> float:
        """Mean rms over seeds of one controller, rad/s (inf if any run was unstable)."""
        return float(np.mean(self.rms[controller]))

    def stable(self, controller: str) -> bool:
        return bool(np.all(np.isfinite(self.rms[controller])))

    @property
    def ratio_to_oracle(self) -> float:
        """Mean self-tuning rms over mean oracle rms."""
        return self.mean("selftune") / self.mean("oracle")

    def to_dict(self) -> dict[str, object]:
        return {
            "scale": self.scale, "frequency_hz": self.frequency_hz,
            "los_rate_rms": {c: list(v) for c, v in self.rms.items()},
            "mean_los_rate_rms": {c: self.mean(c) for c in self.rms},
            "stable": {c: self.stable(c) for c in self.rms},
            "selftune_over_oracle": self.ratio_to_oracle,
            "fixed_spectral_radius": self.fixed_spectral_radius,
            "estimate_hz": list(self.estimate_hz),
            "scheduled_fraction": list(self.scheduled_fraction), "switches": list(self.switches),
        }


@dataclass(frozen=True)
class ExampleRun:
    """One self-tuning run kept whole for the figures: the first seed at the first scale.

    Attributes
    ----------
    scale, frequency_hz
        Its truth's mode, over the nominal and in Hz.
    time, los_rate
        t_k (s) and the LOS rate (rad/s).
    trace
        The controller's record: estimate, scheduled frequency, acting controller, switches.
    """

    scale: float
    frequency_hz: float
    time: Array
    los_rate: Array
    trace: SelfTuneTrace


@dataclass(frozen=True)
class StaticOffsetTable:
    """The static-offset table and the done-when checks.

    Attributes
    ----------
    rows
        One per scale, in the spec's order.
    seeds, duration
        As run.
    nominal_hz
        f_0, Hz.
    example
        The first seed's self-tuning run at the first scale.
    """

    rows: tuple[OffsetRow, ...]
    seeds: tuple[int, ...]
    duration: float
    nominal_hz: float
    example: ExampleRun

    def summary(self) -> dict[str, object]:
        """The three targets: stable everywhere, within 15 % of the oracle, nominal within 5 % of the paper's."""
        worst = max(self.rows, key=lambda r: r.ratio_to_oracle)
        nominal = [r for r in self.rows if abs(r.scale - 1.0) < 1e-9]
        out: dict[str, object] = {
            "selftune_stable_everywhere": all(r.stable("selftune") for r in self.rows),
            "worst_selftune_over_oracle": worst.ratio_to_oracle,
            "worst_at_scale": worst.scale,
            "within_15_percent_of_oracle": all(r.ratio_to_oracle <= 1.15 for r in self.rows),
            "fixed_unstable_at_scales": [r.scale for r in self.rows if not r.stable("fixed")],
        }
        if nominal:
            ratio = nominal[0].mean("selftune") / nominal[0].mean("fixed")
            out["nominal_selftune_over_paper"] = ratio
            out["nominal_within_5_percent"] = ratio <= 1.05
        return out

    def to_dict(self) -> dict[str, object]:
        return {"seeds": list(self.seeds), "duration": self.duration, "nominal_hz": self.nominal_hz,
                "controllers": list(CONTROLLERS), "summary": self.summary(), "rows": [r.to_dict() for r in self.rows]}


def check_run_length(scenario: Scenario, spec: StaticOffsetSpec) -> None:
    """Refuse runs no longer than the start-up that statistics skip.

    Raises
    ------
    ConfigError
        Naming ``selftune.static_offsets.duration``.
    """
    if not spec.duration > scenario.simulation.discard:
        raise ConfigError(f"must be longer than simulation.discard = {scenario.simulation.discard} s, "
                          f"found {spec.duration!r}", key="selftune.static_offsets.duration")


def _run(plant: SampledPlant, controller: Controller, *, scenario: Scenario, seed: int,
         duration: float) -> tuple[float, SimResult]:
    """The LOS-rate rms of one run (inf if it diverged or sat at the saturation), and the run."""
    r = simulate(plant, controller, duration=duration, rng=np.random.default_rng(seed))
    m = run_metrics(r, discard=scenario.simulation.discard, saturation=scenario.actuator.saturation)
    return (math.inf if m.diverged or m.saturated else m.los_rate_rms), r


def static_offsets(scenario: Scenario, design: SelfTuneDesign, spec: StaticOffsetSpec, *,
                   progress: Progress | None = None) -> StaticOffsetTable:
    """Run the four controllers at every offset and seed (see the module).

    Raises
    ------
    ConfigError
        From :func:`check_run_length`.
    """
    check_run_length(scenario, spec)
    mode, f0 = design.schedule.mode, design.schedule.nominal_hz
    paper = design_scenario(scenario)
    rows, done, total = [], 0, len(spec.scales) * len(spec.seeds)
    example: ExampleRun | None = None
    for scale in spec.scales:
        f = scale * f0
        truth = with_mode_frequency(scenario, mode=mode, frequency_hz=f)
        plant = sampled_plant(truth)
        oracle = design_at_frequency(scenario, mode=mode, frequency_hz=f)
        fixed = {"fixed": paper, "robust": design.fallback, "oracle": oracle}
        rms: dict[str, list[float]] = {c: [] for c in CONTROLLERS}
        estimates, fractions, switches = [], [], []
        for seed in spec.seeds:
            st = design.controller()
            value, run = _run(plant, st, scenario=scenario, seed=seed, duration=spec.duration)
            rms["selftune"].append(value)
            tr = st.trace()
            if example is None:
                example = ExampleRun(scale=float(scale), frequency_hz=float(f), time=run.time, los_rate=run.los_rate,
                                     trace=tr)
            half = tr.time >= 0.5 * tr.time[-1]
            estimates.append(float(np.mean(tr.scheduled_hz[half])))
            fractions.append(float(np.mean(tr.scheduled)))
            switches.append(len(tr.switches))
            for name, d in fixed.items():
                rms[name].append(_run(plant, PaperLQG(d), scenario=scenario, seed=seed, duration=spec.duration)[0])
            done += 1
            if progress is not None:
                progress("selftune", done / total)
        rows.append(OffsetRow(
            scale=float(scale), frequency_hz=float(f), rms={c: tuple(v) for c, v in rms.items()},
            fixed_spectral_radius=fixed_gain_loop(truth, paper.controller()).spectral_radius(),
            estimate_hz=tuple(estimates), scheduled_fraction=tuple(fractions), switches=tuple(switches)))
    if example is None:  # StaticOffsetSpec refuses an empty list of scales or seeds
        raise ConfigError("needs at least one scale and one seed", key="static_offsets")
    return StaticOffsetTable(rows=tuple(rows), seeds=tuple(spec.seeds), duration=float(spec.duration),
                             nominal_hz=float(f0), example=example)
