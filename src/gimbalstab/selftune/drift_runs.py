"""The drift scenarios: the truth drifts during each run, every design made at the nominal.

Each profile (:class:`~gimbalstab.selftune.drift.DriftProfile`) runs four controllers on the
same seeds and the same time-varying truth, all on the reference loop: the self-tuning LQG,
the paper's fixed LQG, the robust fixed LQG (the fallback) and the oracle LQG, which swaps to
the LQG designed at the truth at every switch of the truth plant.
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
from gimbalstab.selftune.drift import INERTIA, DriftProfile, OracleLQG, TruthSchedule, mode_of, parameter_value, \
    truth_schedule, with_parameter
from gimbalstab.sim import SampledPlant, sampled_plant, simulate

Array = np.ndarray
Progress = Callable[[str, float], None]

CONTROLLERS = ("selftune", "fixed", "robust", "oracle")
#: The band within which a step's estimate counts as settled, relative to the new value.
SETTLE_BAND = 0.05


def default_profiles(scenario: Scenario) -> tuple[DriftProfile, ...]:
    """The four drift scenarios, relative to the scenario's mode 0 and inertia.

    A ramp of the mode from f_0 to 120/166 f_0 (166 to 120 Hz on the brassboard) over 10 s
    from 2 s; a -20 % step of the mode at 4 s; +20 % and -20 % steps of the inertia at 4 s.
    """
    f0, J = parameter_value(scenario, "gimbal.modes[0].frequency_hz"), parameter_value(scenario, INERTIA)
    mode = "gimbal.modes[0].frequency_hz"
    return (
        DriftProfile(name="mode ramp", kind="ramp", parameter=mode, start=2.0, end=12.0, end_value=f0 * 120.0 / 166.0,
                     run_time=14.0),
        DriftProfile(name="mode step -20 %", kind="step", parameter=mode, start=4.0, end_value=0.8 * f0,
                     run_time=8.0),
        DriftProfile(name="inertia step +20 %", kind="step", parameter=INERTIA, start=4.0, end_value=1.2 * J,
                     run_time=8.0),
        DriftProfile(name="inertia step -20 %", kind="step", parameter=INERTIA, start=4.0, end_value=0.8 * J,
                     run_time=8.0),
    )


@dataclass(frozen=True, kw_only=True)
class DriftSpec:
    """Which drift scenarios and seeds.

    Attributes
    ----------
    profiles
        The scenarios; None means :func:`default_profiles`.
    seeds
        One run per seed and controller.
    """

    profiles: tuple[DriftProfile, ...] | None = None
    seeds: tuple[int, ...] = (101, 102, 103, 104)

    def __post_init__(self) -> None:
        if not self.seeds or not all(isinstance(s, int) and s >= 0 for s in self.seeds):
            raise ConfigError(f"must be a non-empty list of integers >= 0, found {list(self.seeds)!r}", key="seeds")

    def resolved(self, scenario: Scenario) -> tuple[DriftProfile, ...]:
        return default_profiles(scenario) if self.profiles is None else self.profiles


def check_profiles(scenario: Scenario, profiles: tuple[DriftProfile, ...]) -> None:
    """Refuse a profile whose parameter the gimbal lacks, or whose run ends within ``simulation.discard``.

    Raises
    ------
    ConfigError
        Naming ``selftune.drift.profiles[i].<key>``.
    """
    for i, p in enumerate(profiles):
        where = f"selftune.drift.profiles[{i}]"
        try:
            parameter_value(scenario, p.parameter)
        except ConfigError as exc:
            raise exc.with_prefix(where) from None
        if not p.run_time > scenario.simulation.discard:
            raise ConfigError(f"must be longer than simulation.discard = {scenario.simulation.discard} s, "
                              f"found {p.run_time!r}", key=f"{where}.run_time")


def settle_time(time: Array, estimate: Array, *, after: float, target: float, band: float = SETTLE_BAND) -> float:
    """Time from ``after`` until ``estimate`` enters ``target`` (1 +- band) for good, s; inf if it ends outside.

    Examples
    --------
    >>> t = np.arange(10) * 0.1
    >>> settle_time(t, np.array([1, 1, 1, 5, 2, 1.02, 1.2, 1.01, 1.0, 1.0]), after=0.25, target=1.0)
    0.45
    """
    late = time >= after
    outside = np.abs(estimate[late] / target - 1.0) > band
    if outside[-1]:
        return math.inf
    last_out = np.flatnonzero(outside)
    t = time[late]
    return float(round((t[last_out[-1] + 1] if len(last_out) else t[0]) - after, 12))


@dataclass(frozen=True)
class DriftRow:
    """One drift scenario's results.

    Attributes
    ----------
    profile
        As run.
    rms
        LOS-rate rms per controller and seed, rad/s (inf: diverged or sat at the saturation).
    estimate
        Per seed, how the scheduled frequency follows the truth's mode (:func:`estimate_summary`).
    trace
        The first seed's self-tuning record, with ``truth_hz`` (the truth's mode at each sample),
        ``truth`` (the drifting parameter) and ``los_rate``.
    fixed_final_radius
        The paper's fixed LQG's linear closed-loop spectral radius on the truth at the end value.
    """

    profile: DriftProfile
    rms: dict[str, tuple[float, ...]]
    estimate: tuple[dict[str, float], ...]
    trace: SelfTuneTrace
    truth_hz: Array
    truth: Array
    los_rate: Array
    fixed_final_radius: float

    def mean(self, controller: str) -> float:
        return float(np.mean(self.rms[controller]))

    @property
    def ratio_to_oracle(self) -> float:
        return self.mean("selftune") / self.mean("oracle")

    def to_dict(self) -> dict[str, object]:
        p = self.profile
        return {
            "name": p.name, "kind": p.kind, "parameter": p.parameter, "start": p.start, "end": p.end,
            "from": float(self.truth[0]), "to": p.end_value, "run_time": p.run_time, "levels": p.levels,
            "los_rate_rms": {c: list(v) for c, v in self.rms.items()},
            "mean_los_rate_rms": {c: self.mean(c) for c in self.rms},
            "stable": {c: bool(np.all(np.isfinite(v))) for c, v in self.rms.items()},
            "selftune_over_oracle": self.ratio_to_oracle, "fixed_final_spectral_radius": self.fixed_final_radius,
            "estimate": [dict(e) for e in self.estimate],
        }


def estimate_summary(profile: DriftProfile, trace: SelfTuneTrace, truth_hz: Array, *,
                     scheduled_mode: bool) -> dict[str, float]:
    """How the scheduled frequency follows the truth's mode.

    ``tracking_rms_pct`` and ``tracking_max_pct``: its error relative to the truth from 1 s
    after the drift starts to the end (the whole run if that is empty). A step adds ``settle_s`` and ``raw_settle_s``
    (:func:`settle_time` of the scheduled and of the raw estimate, 5 % band) when it steps the
    ``scheduled_mode``. Every profile
    gives ``scheduled_fraction``, ``switches`` and ``final_error_pct`` (the scheduled frequency
    over the truth, mean over the last second).
    """
    t, f = trace.time, trace.scheduled_hz
    err = 100.0 * (f / truth_hz - 1.0)
    late = t >= profile.start + 1.0
    if not late.any():  # the run diverged, or ended, within 1 s of the drift's start
        late[:] = True
    out = {"tracking_rms_pct": float(np.sqrt(np.mean(err[late] ** 2))),
           "tracking_max_pct": float(np.max(np.abs(err[late]))),
           "final_error_pct": float(np.mean(err[t >= t[-1] - 1.0])),
           "scheduled_fraction": float(np.mean(trace.scheduled)), "switches": float(len(trace.switches))}
    if profile.kind == "step" and scheduled_mode:
        target = float(truth_hz[-1])
        out["settle_s"] = settle_time(t, f, after=profile.start, target=target)
        out["raw_settle_s"] = settle_time(t, trace.estimate_hz, after=profile.start, target=target)
    return out


@dataclass(frozen=True)
class DriftTable:
    """All drift scenarios: rows, seeds, and the schedule's nominal."""

    rows: tuple[DriftRow, ...]
    seeds: tuple[int, ...]
    nominal_hz: float

    def to_dict(self) -> dict[str, object]:
        return {"seeds": list(self.seeds), "nominal_hz": self.nominal_hz, "controllers": list(CONTROLLERS),
                "settle_band": SETTLE_BAND, "rows": [r.to_dict() for r in self.rows]}


def _rms(scenario: Scenario, plant: SampledPlant, schedule: TruthSchedule, controller: Controller, *, seed: int,
         duration: float) -> tuple[float, Array]:
    r = simulate(plant, controller, duration=duration, rng=np.random.default_rng(seed), engine="reference",
                 truth_at=schedule)
    m = run_metrics(r, discard=scenario.simulation.discard, saturation=scenario.actuator.saturation)
    return (math.inf if m.diverged or m.saturated else m.los_rate_rms), r.los_rate


def drift_scenarios(scenario: Scenario, design: SelfTuneDesign, spec: DriftSpec, *,
                    progress: Progress | None = None) -> DriftTable:
    """Run the four controllers on every drift profile and seed (see the module)."""
    profiles = spec.resolved(scenario)
    check_profiles(scenario, profiles)
    paper, plant = design_scenario(scenario), sampled_plant(scenario)
    mode = design.schedule.mode
    rows, done, total = [], 0, len(profiles) * len(spec.seeds)
    for p in profiles:
        schedule = truth_schedule(scenario, p, duration=p.run_time)
        truth = schedule.truth
        moves = mode_of(p.parameter) == mode
        truth_hz = truth if moves else np.full(len(truth), design.schedule.nominal_hz)
        oracle = OracleLQG.at_truth(scenario, p, schedule)
        rms: dict[str, list[float]] = {c: [] for c in CONTROLLERS}
        estimates, first = [], None
        for seed in spec.seeds:
            st = design.controller()
            value, los = _rms(scenario, plant, schedule, st, seed=seed, duration=p.run_time)
            rms["selftune"].append(value)
            tr = st.trace()
            estimates.append(estimate_summary(p, tr, truth_hz[: len(tr.time)], scheduled_mode=moves))
            if first is None:
                first = (tr, los)
            for name, c in (("fixed", PaperLQG(paper)), ("robust", PaperLQG(design.fallback)), ("oracle", oracle)):
                rms[name].append(_rms(scenario, plant, schedule, c, seed=seed, duration=p.run_time)[0])
            done += 1
            if progress is not None:
                progress("drift", done / total)
        assert first is not None
        radius = fixed_gain_loop(with_parameter(scenario, p.parameter, p.end_value), paper.controller())
        rows.append(DriftRow(profile=p, rms={c: tuple(v) for c, v in rms.items()}, estimate=tuple(estimates),
                             trace=first[0], truth_hz=truth_hz, truth=truth, los_rate=first[1],
                             fixed_final_radius=radius.spectral_radius()))
    return DriftTable(rows=tuple(rows), seeds=tuple(spec.seeds), nominal_hz=float(design.schedule.nominal_hz))
