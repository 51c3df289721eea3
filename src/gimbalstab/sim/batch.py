"""Compiled runs of the closed loop: one run as a :class:`SimResult`, or a batch of runs.

A batch holds many seeds or parameter sets (plants and fixed-gain controllers, of any
sizes) and runs them in parallel on numba threads, each with the very function a single
run uses, so run r of a batch equals the single run with its inputs, bit for bit. By
default it keeps only the summary metrics; the per-sample signals and the substep history
are kept only when asked for, so its memory is a few hundred bytes per run plus what the
caller requests.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from gimbalstab.design.fixed_gain import FixedGainForm
from gimbalstab.errors import SimulationError
from gimbalstab.sim import kernel as K
from gimbalstab.sim.packing import ExternalStep, friction_arrays, pack, supported  # noqa: F401 - part of this API
from gimbalstab.sim.plant import SampledPlant
from gimbalstab.sim.results import SimResult

Array = np.ndarray

#: Per-sample signals a batch can keep, in the kernel's row order.
BATCH_SIGNALS = ("los_rate", "control", "friction", "friction_estimate", "measurement", "base_rate")


def _check_period(plant: SampledPlant, form: FixedGainForm | ExternalStep) -> None:
    if abs(form.period - plant.period) > 1e-12 * plant.period:
        raise SimulationError(
            f"controller period {form.period} s differs from the plant's sample period {plant.period} s"
        )


def _samples(duration: float, period: float) -> int:
    if not duration > 0:
        raise SimulationError(f"duration must be > 0 s, found {duration}")
    return int(round(duration / period))


def simulate_compiled(
    plant: SampledPlant,
    form: FixedGainForm | ExternalStep,
    *,
    duration: float,
    rng: np.random.Generator,
    command: tuple[float, float] = (0.0, 0.0),
    record_substeps: bool = False,
    progress: Callable[[float], None] | None = None,
    closed_form: bool = True,
) -> SimResult:
    """One run of the compiled loop, the same as :func:`gimbalstab.sim.simulate` with ``engine="reference"``.

    Parameters
    ----------
    plant, form
        The truth plant and the controller in fixed-gain form, or its C step.
    duration
        Simulated time, s.
    rng
        Root of the random streams, as in the reference.
    command
        ``(amplitude V, start s)`` of the command step.
    record_substeps
        Keep x1, the friction's relative rate and its torque at every substep as well.
    progress
        Called with the fraction done, about a hundred times per run.
    closed_form
        Step a sample in closed form when its friction torque stays constant throughout
        (:func:`gimbalstab.sim.kernel._closed_sample`). The results
        differ from stepping every substep by rounding only; ``False`` steps every substep.
    """
    _check_period(plant, form)
    T, m = plant.period, plant.substeps
    N = _samples(duration, T)
    packed = pack(plant, form, N=N, rng=rng, command=command, discard=np.inf, record=True,
                  record_substeps=record_substeps, closed_form=closed_form)
    out = np.full((6, N), np.nan)
    sub = np.full((3, N * m if record_substeps else 0), np.nan)
    run, st, rec = packed.run, packed.state, K.Record(out, sub)
    tick = N if progress is None else max(1, N // 100)
    for k0 in range(0, N, tick):
        k1 = min(N, k0 + tick)
        K.advance(k0, k1, run, st, rec)
        if st.status[0]:
            K.advance(k1, N, run, st, rec)  # the base-rate record goes on to the end, as in the reference
            break
        if progress is not None and k1 % tick == 0:
            progress(k1 / N)
    status = st.status
    time = np.arange(N) * T
    cmd = np.where(time >= command[1], command[0], 0.0)
    base = out[5] if plant.base_motion is not None else np.zeros(N)
    return SimResult(
        time=time,
        los_rate=out[0],
        base_rate=base,
        control=out[1],
        friction=out[2],
        friction_estimate=out[3],
        command=cmd,
        measurement=out[4],
        gyro_output=cmd - out[4] / plant.error_gain,
        substep_time=np.arange(sub.shape[1]) * (T / m),
        substep_los_rate=sub[0],
        substep_relative_rate=sub[1] if plant.friction is not None else np.empty(0),
        substep_friction=sub[2] if plant.friction is not None else np.empty(0),
        diverged_at=float(status[0] * T) if status[0] else None,
        meta={"duration": float(N * T), "substeps": m, "period": T, "delay": plant.delay},
    )


@dataclass(frozen=True)
class BatchResult:
    """Summary metrics of each run of a batch, plus the signals that were asked for.

    Statistics cover the samples with ``t >= discard`` (and before divergence), as
    :func:`gimbalstab.analysis.run_metrics` computes them; each array has shape (R,).

    Attributes
    ----------
    los_rate_rms, los_rate_peak
        rms and max |x1|, rad/s.
    gyro_output_rms
        rms of the gyro output as read, V.
    control_rms
        rms of the applied u, V.
    saturation_fraction
        Fraction of samples at the saturation level.
    friction_estimate_rms_error, friction_estimate_correlation
        rms of T_f hat - T_f (in-oz) and Pearson correlation; NaN without an estimate.
    diverged, diverged_at
        Whether and when (s; NaN if not) the run left the finite range.
    time
        Sample instants t_k, s, shape (N,) when signals or substeps were kept, else (0,).
    signals
        The requested per-sample signals of :data:`BATCH_SIGNALS`, each (R, N).
    substep_los_rate
        x1 at every substep, (R, N * substeps), or (R, 0) when not asked for.
    """

    los_rate_rms: Array
    los_rate_peak: Array
    gyro_output_rms: Array
    control_rms: Array
    saturation_fraction: Array
    friction_estimate_rms_error: Array
    friction_estimate_correlation: Array
    diverged: Array
    diverged_at: Array
    time: Array
    signals: dict[str, Array]
    substep_los_rate: Array

    @property
    def runs(self) -> int:
        return int(self.los_rate_rms.shape[0])


def _broadcast(name: str, items: Sequence[object], runs: int) -> list[object]:
    if len(items) == runs:
        return list(items)
    if len(items) == 1:
        return list(items) * runs
    raise SimulationError(f"{name} must have 1 or {runs} entries, found {len(items)}")


def simulate_batch(
    plants: Sequence[SampledPlant],
    forms: Sequence[FixedGainForm | ExternalStep],
    *,
    duration: float,
    rngs: Sequence[np.random.Generator],
    discard: float,
    command: tuple[float, float] = (0.0, 0.0),
    signals: Sequence[str] = (),
    record_substeps: bool = False,
    workers: int | None = None,
    progress: Callable[[float], None] | None = None,
) -> BatchResult:
    """Run R closed loops in parallel: seeds, plants or controllers varied per run.

    Run r is the run of :func:`gimbalstab.sim.simulate` with ``plants[r]``, ``forms[r]``
    and ``rng=rngs[r]`` (a sequence of length 1 is used for every run, except ``rngs``).

    Parameters
    ----------
    plants, forms
        Truth plants (same period and substeps) and controllers in fixed-gain form,
        one per run or one for all; or C steps (:class:`~gimbalstab.sim.packing.ExternalStep`),
        one per run, each with its own state.
    duration
        Simulated time, s.
    rngs
        One distinct root generator per run, e.g. ``np.random.default_rng(seed).spawn(R)``.
        They are advanced in place, so use each in one batch at a time.
    discard
        Start-up time left out of the statistics, s.
    command
        ``(amplitude V, start s)`` of the command step, shared by every run.
    signals
        Names from :data:`BATCH_SIGNALS` to keep per sample (memory 48 N bytes per run).
    record_substeps
        Keep x1 at every substep (memory 8 N substeps bytes per run).
    workers
        numba threads (default: all).
    progress
        Called with the fraction done, about a hundred times (the batch is then advanced in
        chunks, with the same results).

    Examples
    --------
    >>> import numpy as np
    >>> from gimbalstab.config import load_scenario
    >>> from gimbalstab.design import design_scenario, lqg_fixed_gain
    >>> from gimbalstab.sim import sampled_plant
    >>> s = load_scenario()
    >>> b = simulate_batch([sampled_plant(s)], [lqg_fixed_gain(design_scenario(s))], duration=0.2,
    ...                    rngs=np.random.default_rng(1).spawn(4), discard=0.1)
    >>> b.los_rate_rms.shape
    (4,)
    """
    runs = len(rngs)
    if runs == 0 or len({id(g) for g in rngs}) != runs:
        raise SimulationError(f"rngs must hold one distinct generator per run, found {runs} entries")
    unknown = sorted(set(signals) - set(BATCH_SIGNALS))
    if unknown:
        raise SimulationError(f"unknown signals {unknown}; expected a subset of {list(BATCH_SIGNALS)}")
    plant_list: list[SampledPlant] = _broadcast("plants", plants, runs)  # type: ignore[assignment]
    form_list: list[FixedGainForm | ExternalStep] = _broadcast("forms", forms, runs)  # type: ignore[assignment]
    own = [id(f.state) for f in form_list if isinstance(f, ExternalStep)]
    if len(set(own)) != len(own):
        raise SimulationError("each run's C step (ExternalStep) needs a state of its own")
    p0 = plant_list[0]
    for p, f in zip(plant_list, form_list):
        _check_period(p, f)
        if (p.period, p.substeps) != (p0.period, p0.substeps):
            raise SimulationError("every plant of a batch must share its period and substeps")
    T, m, N = p0.period, p0.substeps, _samples(duration, p0.period)
    keep = len(signals) > 0
    out = np.full((runs, 6, N if keep else 0), np.nan)
    sub = np.full((runs, 1, N * m if record_substeps else 0), np.nan)
    import numba  # on first use: the batch is the one caller that sets the thread count
    from numba.typed import List

    packs = [pack(p, f, N=N, rng=g, command=command, discard=discard, record=keep, record_substeps=record_substeps)
             for p, f, g in zip(plant_list, form_list, rngs)]
    runs_, states, recs = List(), List(), List()
    for r, pk in enumerate(packs):
        runs_.append(pk.run)
        states.append(pk.state)
        recs.append(K.Record(out[r], sub[r]))
    previous = numba.get_num_threads()
    numba.set_num_threads(workers or int(getattr(numba.config, "NUMBA_NUM_THREADS")))
    run_batch: Any = K.advance_batch
    try:
        tick = N if progress is None else max(1, N // 100)
        for k0 in range(0, N, tick):
            run_batch(k0, min(N, k0 + tick), runs_, states, recs)
            if progress is not None:
                progress(min(N, k0 + tick) / N)
    finally:
        numba.set_num_threads(previous)
    acc = np.stack([pk.state.acc for pk in packs])
    status = np.array([pk.state.status[0] for pk in packs])
    return _batch_result(acc, status, T=T, N=N, out=out, signals=signals, sub=sub[:, 0])


def _batch_result(
    acc: Array, status: Array, *, T: float, N: int, out: Array, signals: Sequence[str], sub: Array
) -> BatchResult:
    with np.errstate(invalid="ignore", divide="ignore"):
        n = np.where(acc[:, K.ACC_N] > 0, acc[:, K.ACC_N], np.nan)
        mean_h, mean_f = acc[:, K.ACC_FH] / n, acc[:, K.ACC_F] / n
        var_h = acc[:, K.ACC_FH2] / n - mean_h**2
        var_f = acc[:, K.ACC_F2] / n - mean_f**2
        cov = acc[:, K.ACC_FHF] / n - mean_h * mean_f
        ok = (var_h > 0) & (var_f > 0)
        corr = np.where(ok, cov / np.sqrt(np.where(ok, var_h * var_f, 1.0)), np.nan)
        return BatchResult(
            los_rate_rms=np.sqrt(acc[:, K.ACC_LOS2] / n),
            los_rate_peak=np.where(np.isfinite(n), acc[:, K.ACC_LOSMAX], np.nan),
            gyro_output_rms=np.sqrt(acc[:, K.ACC_GY2] / n),
            control_rms=np.sqrt(acc[:, K.ACC_U2] / n),
            saturation_fraction=acc[:, K.ACC_SAT] / n,
            friction_estimate_rms_error=np.sqrt(acc[:, K.ACC_E2] / n),
            friction_estimate_correlation=corr,
            diverged=status > 0,
            diverged_at=np.where(status > 0, status * T, np.nan),
            time=np.arange(N if signals or sub.shape[1] else 0) * T,  # with signals only: it grows with N
            signals={s: out[:, BATCH_SIGNALS.index(s)] for s in signals},
            substep_los_rate=sub,
        )
