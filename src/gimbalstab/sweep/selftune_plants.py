"""The self-tuning LQG against the two fixed LQGs on many sampled plants, all compiled.

Run ``i`` draws its truth from ``SeedSequence(seed, spawn_key=(i,))``, in this order: the
inertia J, then each mode's damping and modal gain, each scaled by U(1 - spread, 1 + spread),
then the scheduled mode's frequency scaled by U(lo, hi) of ``frequency_scale``; and then the
seed of its disturbances. On that truth and seed three controllers run: the self-tuning
LQG's generated C, called by the compiled loop each sample (:class:`~gimbalstab.sim.packing.ExternalStep`),
the paper's LQG fixed at the nominal, and the robust fallback LQG, both in fixed-gain form.
A run is stable when it neither diverges nor sits at the saturation over more than half of
its samples (:data:`gimbalstab.analysis.metrics.SATURATED_FRACTION`), as in the static-offset table.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from gimbalstab.analysis.metrics import SATURATED_FRACTION
from gimbalstab.controllers.fixed_gain import fixed_gain_form_of
from gimbalstab.controllers.lqg import PaperLQG
from gimbalstab.design.fixed_gain import FixedGainForm
from gimbalstab.design.lqg import design_scenario
from gimbalstab.errors import ConfigError
from gimbalstab.params import Scenario, with_values
from gimbalstab.selftune.build import SelfTuneDesign
from gimbalstab.selftune.c_sil import compiled_selftune
from gimbalstab.sim import SampledPlant, sampled_plant
from gimbalstab.sim.batch import BatchResult, ExternalStep, simulate_batch
from gimbalstab.sweep.spec import MAX_RUNS

Array = np.ndarray
CONTROLLERS = ("selftune", "fixed", "robust")
CHUNK = 250  # runs packed at a time
QUANTILES = (0.5, 0.99)


@dataclass(frozen=True, kw_only=True)
class PlantSweepSpec:
    """How many plants, from which seed, how long, how far from the nominal.

    Attributes
    ----------
    runs
        Number of sampled plants (each run by the three controllers).
    seed
        Root of every run's draws.
    duration
        Simulated time per run, s (statistics skip ``simulation.discard``).
    spread
        J and every mode's damping and modal gain are scaled by U(1 - spread, 1 + spread).
    frequency_scale
        The scheduled mode's frequency is scaled by U(lo, hi).
    """

    runs: int = 10_000
    seed: int = 0
    duration: float = 20.0  # s
    spread: float = 0.3
    frequency_scale: tuple[float, float] = (0.7, 1.15)

    def __post_init__(self) -> None:
        if not (isinstance(self.runs, int) and self.runs >= 1):
            raise ConfigError(f"must be an integer >= 1, found {self.runs!r}", key="--sweep")
        if self.runs > MAX_RUNS:
            raise ConfigError(f"must be at most {MAX_RUNS:,} plants, a sweep's runs per controller, found {self.runs:,}",
                              key="--sweep")
        if not (isinstance(self.seed, int) and self.seed >= 0):
            raise ConfigError(f"must be an integer >= 0, found {self.seed!r}", key="--seed")
        if not (isinstance(self.duration, (int, float)) and math.isfinite(self.duration) and self.duration > 0):
            raise ConfigError(f"must be a finite number > 0 s, found {self.duration!r}", key="--duration")
        lo, hi = self.frequency_scale
        if not (0 <= self.spread < 1 and 0 < lo <= hi):
            raise ConfigError(f"needs 0 <= spread < 1 and 0 < lo <= hi, found {self.spread}, {self.frequency_scale}",
                              key="frequency_scale")


def draw_truth(scenario: Scenario, spec: PlantSweepSpec, run: int, *, mode: int) -> tuple[dict[str, float], int]:
    """Run ``run``'s parameter values by key path, and the seed of its disturbances (see the module)."""
    rng = np.random.default_rng(np.random.SeedSequence(spec.seed, spawn_key=(run,)))
    lo, hi = 1.0 - spec.spread, 1.0 + spec.spread
    g = scenario.gimbal
    values = {"gimbal.inertia": g.inertia * rng.uniform(lo, hi)}
    for i, m in enumerate(g.modes):
        values[f"gimbal.modes[{i}].damping"] = m.damping * rng.uniform(lo, hi)
        values[f"gimbal.modes[{i}].modal_gain"] = m.modal_gain * rng.uniform(lo, hi)
    values[f"gimbal.modes[{mode}].frequency_hz"] = g.modes[mode].frequency_hz * rng.uniform(*spec.frequency_scale)
    return values, int(rng.integers(2**63))


def truth_plant(scenario: Scenario, values: dict[str, float]) -> SampledPlant:
    """The sampled truth with ``values`` (the near-Nyquist warning of each draw silenced)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return sampled_plant(with_values(scenario, values))


@dataclass(frozen=True)
class PlantSweep:
    """The runs' draws and each controller's results, one entry per run.

    Attributes
    ----------
    spec
        As run.
    values
        Each key path's drawn values, shape (runs,).
    seeds
        The disturbances' seed of each run.
    rms, peak, saturation_fraction
        Per controller (:data:`CONTROLLERS`): LOS-rate rms and peak (rad/s) and the fraction of
        samples at the saturation, over t >= discard and before any divergence.
    diverged
        Per controller, whether the run diverged.
    """

    spec: PlantSweepSpec
    values: dict[str, Array]
    seeds: Array
    rms: dict[str, Array]
    peak: dict[str, Array]
    saturation_fraction: dict[str, Array]
    diverged: dict[str, Array]

    def stable(self, controller: str) -> Array:
        """Neither diverged nor saturated over more than half of the samples."""
        return ~self.diverged[controller] & (self.saturation_fraction[controller] <= SATURATED_FRACTION)

    def summary(self, *, worst: int = 5) -> dict[str, object]:
        """Per controller: fraction stable, rms quantiles (stable runs; all, unstable as inf), the worst
        stable runs, the first unstable ones and the range of each drawn value over the unstable runs."""
        out: dict[str, object] = {}
        for c in CONTROLLERS:
            ok = self.stable(c)
            rms_all = np.where(ok, self.rms[c], np.inf)
            kept, lost = np.flatnonzero(ok), np.flatnonzero(~ok)
            order = kept[np.argsort(self.rms[c][kept], kind="stable")[::-1][:worst]]
            out[c] = {
                "stable_fraction": float(np.mean(ok)), "unstable_runs": int(lost.size),
                "los_rate_rms_stable": _quantiles(self.rms[c][ok]), "los_rate_rms_all": _quantiles(rms_all),
                "worst_stable": [self.run_record(int(i), c) for i in order],
                "first_unstable": [self.run_record(int(i), c) for i in lost[:worst]],
                "unstable_range": {k: [float(v[lost].min()), float(v[lost].max())] if lost.size else None
                                   for k, v in self.values.items()},
            }
        return out

    def run_record(self, i: int, controller: str) -> dict[str, object]:
        return {"run": i, "los_rate_rms": float(self.rms[controller][i]), "stable": bool(self.stable(controller)[i]),
                "diverged": bool(self.diverged[controller][i]),
                "saturation_fraction": float(self.saturation_fraction[controller][i]),
                **{k: float(v[i]) for k, v in self.values.items()}}

    def columns(self) -> dict[str, Array]:
        """One column per draw and per controller's result, for a table of one row per run."""
        cols: dict[str, Array] = {"run": np.arange(self.spec.runs), "seed": self.seeds, **self.values}
        for c in CONTROLLERS:
            cols |= {f"{c}_los_rate_rms": self.rms[c], f"{c}_los_rate_peak": self.peak[c],
                     f"{c}_saturation_fraction": self.saturation_fraction[c], f"{c}_diverged": self.diverged[c],
                     f"{c}_stable": self.stable(c)}
        return cols


def _quantiles(a: Array) -> dict[str, float]:
    """p50 and p99 (the smallest value with at least that fraction of the runs at or below it); NaN if empty."""
    if a.size == 0:
        return {f"p{round(100 * q)}": math.nan for q in QUANTILES}
    return {f"p{round(100 * q)}": float(np.quantile(a, q, method="inverted_cdf")) for q in QUANTILES}


def check_sweep_length(scenario: Scenario, spec: PlantSweepSpec) -> None:
    """Refuse runs no longer than the start-up that statistics skip (a :class:`ConfigError` naming ``--duration``)."""
    if not spec.duration > scenario.simulation.discard:
        raise ConfigError(f"must be longer than simulation.discard = {scenario.simulation.discard} s, "
                          f"found {spec.duration!r}", key="--duration")


def refuse_base_gyro(scenario: Scenario) -> None:
    """Refuse ``[base_gyro] enabled = true``: the self-tuning LQG (its Python and its C step) has no feed-forward input.

    Raises
    ------
    ConfigError
        Keyed ``base_gyro.enabled``, before any design or run.
    """
    if scenario.base_gyro.enabled:
        raise ConfigError("the self-tuning LQG does not run the base gyro's friction feed-forward yet; set it to false "
                          "to compare the controllers without it", key="base_gyro.enabled")


def sweep_plants(scenario: Scenario, design: SelfTuneDesign, spec: PlantSweepSpec, *,
                 progress: Callable[[str, float], None] | None = None) -> PlantSweep:
    """Run the three controllers on ``spec.runs`` sampled plants, one thread (see the module).

    Raises
    ------
    ConfigError
        Naming ``--duration`` when the runs are no longer than ``simulation.discard``, or
        ``base_gyro.enabled`` (:func:`refuse_base_gyro`).
    gimbalstab.codegen.sil.SILError
        When the self-tuning LQG's C cannot be compiled.
    """
    refuse_base_gyro(scenario)
    check_sweep_length(scenario, spec)
    discard, umax = scenario.simulation.discard, scenario.actuator.saturation
    mode = design.schedule.mode
    draws = [draw_truth(scenario, spec, i, mode=mode) for i in range(spec.runs)]
    forms: dict[str, FixedGainForm | None] = {
        "fixed": fixed_gain_form_of(PaperLQG(design_scenario(scenario))),
        "robust": fixed_gain_form_of(PaperLQG(design.fallback))}
    compiled = compiled_selftune(design, name="gs_selftune_sweep")
    parts: dict[str, list[BatchResult]] = {c: [] for c in CONTROLLERS}
    for r0 in range(0, spec.runs, CHUNK):
        chunk = draws[r0:r0 + CHUNK]
        plants = [truth_plant(scenario, v) for v, _ in chunk]
        steps: dict[str, list[FixedGainForm | ExternalStep]] = {
            "selftune": [compiled.external_step(saturation=umax) for _ in chunk]}
        steps |= {c: [f] for c, f in forms.items() if f is not None}
        for c in CONTROLLERS:
            parts[c].append(simulate_batch(plants, steps[c], duration=spec.duration, discard=discard, workers=1,
                                           rngs=[np.random.default_rng(s) for _, s in chunk]))
        if progress is not None:
            progress("sweep", min(spec.runs, r0 + CHUNK) / spec.runs)

    def cat(c: str, field: str) -> Array:
        return np.concatenate([getattr(b, field) for b in parts[c]])

    return PlantSweep(
        spec=spec, values={k: np.array([v[k] for v, _ in draws]) for k in draws[0][0]},
        seeds=np.array([s for _, s in draws], dtype=np.int64),
        rms={c: cat(c, "los_rate_rms") for c in CONTROLLERS}, peak={c: cat(c, "los_rate_peak") for c in CONTROLLERS},
        saturation_fraction={c: cat(c, "saturation_fraction") for c in CONTROLLERS},
        diverged={c: cat(c, "diverged") for c in CONTROLLERS})


def write_runs(sweep: PlantSweep, path: Path) -> Path:
    """The table of one row per run (:meth:`PlantSweep.columns`) as Parquet."""
    pq.write_table(pa.table(sweep.columns()), path, compression="zstd")
    return path


def sweep_record(sweep: PlantSweep, *, command: str, nominal_hz: float) -> dict[str, object]:
    """The JSON record: the spec, the command, the nominal and the summary."""
    s = sweep.spec
    return {"command": command, "runs": s.runs, "seed": s.seed, "duration": s.duration, "spread": s.spread,
            "frequency_scale": list(s.frequency_scale), "nominal_hz": nominal_hz,
            "stable_rule": f"not diverged and at the saturation in at most {SATURATED_FRACTION:g} of the samples",
            "quantiles": "inverted_cdf; 'all' counts an unstable run as inf", "controllers": sweep.summary()}

