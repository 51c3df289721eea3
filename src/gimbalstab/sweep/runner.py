"""One chunk of runs: draw each run's plant, design (or reuse) each controller, simulate, measure.

:func:`run_chunk` is the one function the executors call, on any worker. It simulates
the chunk's runs in one call of the compiled batch engine
(:func:`gimbalstab.sim.batch.simulate_batch`, one numba thread per worker), grouped
by what a batch must share; a plant whose friction law the kernel does not know goes
through :func:`gimbalstab.sim.simulate` one run at a time. Either way, run ``r`` is the
run of ``simulate(plant, controller, rng=np.random.default_rng(seed))``, and its numbers
do not depend on the other runs of its chunk.

A run that cannot be built or is unstable is a row, not an exception: ``stable`` is
False and ``failure`` says why (an invalid plant, a failed design, an unstable linear
loop, or a divergence in simulation), with its metrics NaN.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

import numpy as np

from gimbalstab.analysis import friction_estimate_metrics, run_metrics
from gimbalstab.errors import ConfigError, ConfigWarning, DesignError, GimbalstabError, SweepError
from gimbalstab.params import Scenario
from gimbalstab.sim import SampledPlant, SimResult, sampled_plant, simulate
from gimbalstab.sweep.controllers import SweepController, closed_loop_radius, design_function
from gimbalstab.params import with_values
from gimbalstab.sweep.sampling import run_values
from gimbalstab.sweep.spec import SweepSpec

Row = dict[str, Any]
BATCH_THREADS = 1  # numba threads per chunk: Dask already runs one chunk per core


def nominal_designs(spec: SweepSpec) -> dict[str, SweepController]:
    """Each controller designed on the nominal plant (mode "nominal").

    Raises
    ------
    SweepError
        When a controller cannot be designed on the nominal plant: no run could test it.
    """
    out = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConfigWarning)
        for name in spec.controllers:
            try:
                out[name] = design_function(name, pi_notch=spec.pi_notch, lqg_form=spec.lqg_form)(spec.base)
            except DesignError as exc:
                raise SweepError(f"controller {name!r} cannot be designed on the nominal plant: {exc}") from None
    return out


@contextmanager
def _quiet() -> Iterator[None]:
    """Sampled plants near Nyquist and overflowing unstable loops are results, not warnings."""
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore", ConfigWarning)
        warnings.simplefilter("ignore", RuntimeWarning)
        yield


@dataclass
class _Job:
    """One controller on one run's plant, waiting for its simulation."""

    row: Row
    scenario: Scenario
    plant: SampledPlant
    ctrl: SweepController
    seed: int

    def batch_key(self) -> tuple[Any, ...] | None:
        """What the runs of one batch call must share; None if the kernel cannot run it."""
        from gimbalstab.sim import batch as batch_engine  # numba loads on first use

        if not batch_engine.supported(self.plant):
            return None
        p = self.plant
        return (p.period, p.substeps, p.Phi.shape[0], self.ctrl.form.order, self.scenario.simulation.discard)


def _prepare(spec: SweepSpec, run: int, designs: dict[str, SweepController] | None) -> tuple[list[Row], list[_Job]]:
    """The rows of a run with what is known before simulation, and the simulations it needs."""
    if spec.seed is None:
        raise SweepError("the sweep's seed entropy must be resolved before its runs")
    values, seed = run_values(spec, spec.seed, run)
    scenario: Scenario | None = None
    plant: SampledPlant | None = None
    invalid = ""
    try:
        scenario = with_values(spec.base, values)
        plant = sampled_plant(scenario)
    except ConfigError as exc:
        invalid = f"invalid plant: {exc}"
    rows, jobs = [], []
    for name in spec.controllers:
        row: Row = {
            "run": run,
            "seed": seed,
            **values,
            "controller": name,
            "stable": False,
            "failure": invalid,
            "closed_loop_radius": math.nan,
            **{m: math.nan for m in spec.metrics},
        }
        rows.append(row)
        if scenario is None or plant is None:
            continue
        try:
            ctrl = designs[name] if designs is not None else design_function(name, pi_notch=spec.pi_notch, lqg_form=spec.lqg_form)(scenario)
            row["closed_loop_radius"] = radius = closed_loop_radius(scenario, ctrl.form)
        except DesignError as exc:
            row["failure"] = f"design failed: {exc}"
            continue
        except (np.linalg.LinAlgError, FloatingPointError) as exc:
            row["failure"] = f"{type(exc).__name__}: {exc}"
            continue
        if ctrl.closes_loop and not radius < 1.0:
            row["failure"] = f"linear closed loop unstable: spectral radius {radius:.6g}"
            continue
        jobs.append(_Job(row=row, scenario=scenario, plant=plant, ctrl=ctrl, seed=seed))
    return rows, jobs


def _finish(job: _Job, metrics: dict[str, float], diverged_at: float | None) -> None:
    if diverged_at is not None:
        job.row["failure"] = f"diverged at {diverged_at:.6g} s"
        return
    job.row.update(metrics)
    job.row["stable"] = True


def _reference_metrics(result: SimResult, scenario: Scenario, names: Sequence[str]) -> dict[str, float]:
    discard, u_max = scenario.simulation.discard, scenario.actuator.saturation
    values: dict[str, float] = dict(run_metrics(result, discard=discard, saturation=u_max).to_dict())
    values["friction_estimate_rms_error"] = values["friction_estimate_correlation"] = math.nan
    if np.all(np.isfinite(result.friction_estimate)):
        fe = friction_estimate_metrics(result, discard=discard)
        values["friction_estimate_rms_error"] = fe.rms_error
        values["friction_estimate_correlation"] = fe.correlation
    return {n: float(values[n]) for n in names}


def _simulate(spec: SweepSpec, jobs: list[_Job]) -> None:
    """Simulate every job, in batches where the kernel can, and fill its row."""
    from gimbalstab.sim import batch as batch_engine

    groups: dict[tuple[Any, ...], list[_Job]] = {}
    for job in jobs:
        key = job.batch_key()
        if key is None:
            try:
                result = simulate(job.plant, job.ctrl.runtime(), duration=spec.duration, rng=np.random.default_rng(job.seed))
                _finish(job, _reference_metrics(result, job.scenario, spec.metrics), result.diverged_at)
            except GimbalstabError as exc:
                job.row["failure"] = f"{type(exc).__name__}: {exc}"
            continue
        groups.setdefault(key, []).append(job)
    for key, group in groups.items():
        b = batch_engine.simulate_batch(
            [j.plant for j in group],
            [j.ctrl.form for j in group],
            duration=spec.duration,
            rngs=[np.random.default_rng(j.seed) for j in group],
            discard=key[-1],
            workers=BATCH_THREADS,
        )
        for i, job in enumerate(group):
            at = float(b.diverged_at[i]) if bool(b.diverged[i]) else None
            _finish(job, {m: float(getattr(b, m)[i]) for m in spec.metrics}, at)


def run_chunk(spec: SweepSpec, indices: Sequence[int], *, progress: Callable[[int], None] | None = None) -> list[Row]:
    """The rows of the runs ``indices``: one per run and controller, in run then controller order.

    Deterministic: the rows of a run do not depend on the chunk it is in or the process
    that runs it.

    Parameters
    ----------
    spec
        The sweep, with its seed entropy resolved.
    indices
        Run indices.
    progress
        Called with the number of runs prepared so far in this chunk, then once more
        when the chunk's simulations are done (serial use).
    """
    rows: list[Row] = []
    jobs: list[_Job] = []
    with _quiet():
        designs = nominal_designs(spec) if spec.mode == "nominal" else None
        for run in indices:
            r, j = _prepare(spec, int(run), designs)
            rows += r
            jobs += j
        _simulate(spec, jobs)
    for row in rows:
        row["failure"] = " ".join(str(row["failure"]).split())
    if progress is not None:
        progress(len(indices))
    return rows
