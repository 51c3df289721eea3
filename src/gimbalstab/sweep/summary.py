"""The per-controller summary of a results table: stability, rms percentiles, the worst case, failed runs.

Three kinds of run are told apart:

- *unstable*: ``stable`` is False (an invalid plant, a failed design, a linear closed loop
  with spectral radius >= 1, or a divergence); its metrics are NaN. They are ranked by
  their closed-loop spectral radius, the largest first.
- *failed*: stable, but flagged by :func:`failure_flags`: it saturates on more than the
  spec's ``max_saturation_fraction`` of its samples, or its LOS-rate rms exceeds that of
  the uncontrolled gimbal on the same run (when the sweep lists the controller ``"none"``).
- the rest, stable and not failed.

Percentiles are over the stable runs (failed ones included: they are stable, and the
fraction failed is given beside them); the worst case is the stable run with the largest
LOS-rate rms, whatever its flags.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pyarrow as pa

from gimbalstab.errors import SweepError

PERCENTILES = (50, 90, 99)
FIXED_COLUMNS = ("run", "controller", "seed", "stable", "failure", "closed_loop_radius")
#: The controller that stands for the uncontrolled gimbal (u = 0).
NO_CONTROL = "none"
#: Unstable and failed runs listed per controller in a summary (all are in the table).
LISTED = 10


@dataclass(frozen=True)
class ListedRun:
    """One run named in a summary: its number, a value to rank it by and why it is listed."""

    run: int
    value: float  # closed-loop spectral radius (unstable runs) or LOS-rate rms in rad/s (failed runs)
    reason: str


@dataclass(frozen=True)
class ControllerSummary:
    """How one controller fared over a sweep.

    Attributes
    ----------
    controller
        Its name.
    runs
        Runs in the table.
    stable_fraction, failed_fraction
        Fraction of runs that were stable, and that were stable but flagged as failed.
    los_rate_rms
        LOS-rate rms at the 50th, 90th and 99th percentiles over the stable runs, rad/s
        (sample values, no interpolation; NaN when no run was stable).
    worst_run
        The stable run with the largest LOS-rate rms (lowest run number on ties); -1 when
        no run was stable.
    worst_rms
        Its rms, rad/s (NaN when no run was stable).
    worst_flags
        Its failure flags ("" when none).
    worst_parameters
        Its parameter values by key path.
    unstable, failed
        How many runs were unstable, and how many were failed.
    criteria
        What made a stable run failed in this table (a test whose column is missing is left out).
    max_saturation_fraction
        The saturation limit it was judged by.
    unstable_runs
        The :data:`LISTED` unstable runs with the largest spectral radius (value: the radius;
        a run that has none, an invalid plant or a failed design, comes last), with why.
    failed_runs
        The :data:`LISTED` failed runs with the largest rms (value: the rms), with their flags.
    """

    controller: str
    runs: int
    stable_fraction: float
    failed_fraction: float
    los_rate_rms: dict[int, float]
    worst_run: int
    worst_rms: float
    worst_flags: str
    worst_parameters: dict[str, float]
    unstable: int
    failed: int
    criteria: tuple[str, ...]
    max_saturation_fraction: float
    unstable_runs: tuple[ListedRun, ...]
    failed_runs: tuple[ListedRun, ...]


def parameter_columns(table: pa.Table, *, metrics: tuple[str, ...]) -> list[str]:
    """The swept-parameter columns of a results table (everything but fixed and metric columns)."""
    return [c for c in table.column_names if c not in FIXED_COLUMNS and c not in metrics]


def _floats(table: pa.Table, name: str) -> np.ndarray:
    if name not in table.column_names:
        return np.full(table.num_rows, math.nan)
    return np.asarray(table.column(name).to_numpy(zero_copy_only=False), dtype=float)


def failure_flags(table: pa.Table, *, max_saturation_fraction: float) -> list[str]:
    """Why each stable run of a results table failed, one string per row ("" for none).

    A stable run fails when its ``saturation_fraction`` exceeds ``max_saturation_fraction``,
    or when its ``los_rate_rms`` exceeds that of the controller ``"none"`` on the same run.
    Either test needs its column; without it (or without "none" rows) it flags nothing.

    Examples
    --------
    >>> t = pa.table({"run": [0, 0], "controller": ["lqg", "none"], "stable": [True, True],
    ...               "los_rate_rms": [0.05, 0.04], "saturation_fraction": [0.7, 0.0]})
    >>> failure_flags(t, max_saturation_fraction=0.05)[0]
    'saturated 70 % of samples (limit 5 %); rms 50 mrad/s above no control (40 mrad/s)'
    """
    runs = np.asarray(table.column("run").to_numpy(zero_copy_only=False), dtype=np.int64)
    names = table.column("controller").to_pylist()
    stable = np.asarray(table.column("stable").to_numpy(zero_copy_only=False), dtype=bool)
    rms, saturation = _floats(table, "los_rate_rms"), _floats(table, "saturation_fraction")
    uncontrolled = {int(r): float(v) for r, v, n in zip(runs, rms, names) if n == NO_CONTROL}
    flags = []
    for i, name in enumerate(names):
        why = []
        if stable[i] and saturation[i] > max_saturation_fraction:
            why.append(f"saturated {100 * saturation[i]:.3g} % of samples (limit {100 * max_saturation_fraction:.3g} %)")
        none_rms = uncontrolled.get(int(runs[i]), math.nan)
        if stable[i] and name != NO_CONTROL and rms[i] > none_rms:
            why.append(f"rms {rms[i] * 1e3:.4g} mrad/s above no control ({none_rms * 1e3:.4g} mrad/s)")
        flags.append("; ".join(why))
    return flags


def failure_criteria(table: pa.Table, *, max_saturation_fraction: float) -> tuple[str, ...]:
    """The tests :func:`failure_flags` can apply to ``table``, in words.

    Examples
    --------
    >>> failure_criteria(pa.table({"controller": ["lqg"], "saturation_fraction": [0.0]}), max_saturation_fraction=0.05)
    ('saturated on more than 5 % of its samples',)
    """
    out = []
    if "saturation_fraction" in table.column_names:
        out.append(f"saturated on more than {100 * max_saturation_fraction:.3g} % of its samples")
    if "los_rate_rms" in table.column_names and NO_CONTROL in table.column("controller").to_pylist():
        out.append("an rms above no control's on the same run")
    return tuple(out)


def _listed(runs: np.ndarray, value: np.ndarray, reasons: list[str], at: np.ndarray) -> tuple[ListedRun, ...]:
    """The rows ``at``, largest ``value`` first (NaN last, then by run), the first :data:`LISTED`."""
    key = np.where(np.isfinite(value[at]), -value[at], np.inf)
    order = at[np.lexsort((runs[at], key))][:LISTED]
    return tuple(ListedRun(run=int(runs[i]), value=float(value[i]), reason=reasons[i]) for i in order)


def summarise(table: pa.Table, *, metrics: tuple[str, ...], max_saturation_fraction: float) -> list[ControllerSummary]:
    """One :class:`ControllerSummary` per controller, in order of first appearance.

    Raises
    ------
    SweepError
        When the table is empty or has no ``los_rate_rms`` column.

    Examples
    --------
    >>> t = pa.table({"run": [0, 1], "controller": ["lqg", "lqg"], "seed": pa.array([1, 2], pa.uint64()),
    ...               "gimbal.inertia": [7.0, 8.0], "stable": [True, False], "failure": ["", "diverged"],
    ...               "closed_loop_radius": [0.9, 0.99], "los_rate_rms": [1e-3, float("nan")]})
    >>> s = summarise(t, metrics=("los_rate_rms",), max_saturation_fraction=0.05)[0]
    >>> s.stable_fraction, s.worst_run, s.worst_parameters, [u.run for u in s.unstable_runs]
    (0.5, 0, {'gimbal.inertia': 7.0}, [1])
    """
    if table.num_rows == 0:
        raise SweepError("the results table is empty")
    if "los_rate_rms" not in table.column_names:
        raise SweepError("the sweep did not record los_rate_rms, which the summary needs")
    params = parameter_columns(table, metrics=metrics)
    names = table.column("controller").to_pylist()
    all_flags = failure_flags(table, max_saturation_fraction=max_saturation_fraction)
    criteria = failure_criteria(table, max_saturation_fraction=max_saturation_fraction)
    out = []
    for name in dict.fromkeys(names):
        at = np.flatnonzero([n == name for n in names])
        rows = table.take(pa.array(at))
        flags = [all_flags[i] for i in at]
        runs = np.asarray(rows.column("run").to_numpy(zero_copy_only=False), dtype=np.int64)
        stable = np.asarray(rows.column("stable").to_numpy(zero_copy_only=False), dtype=bool)
        rms = np.where(stable, _floats(rows, "los_rate_rms"), math.nan)
        good = np.flatnonzero(np.isfinite(rms))
        pct = {q: float(np.quantile(rms[good], q / 100.0, method="inverted_cdf")) if len(good) else math.nan
               for q in PERCENTILES}
        worst = int(good[np.argmax(rms[good])]) if len(good) else -1  # first maximum: the lowest run number
        failed = np.flatnonzero([bool(f) for f in flags])
        unstable = np.flatnonzero(~stable)
        failures = [str(f or "") for f in rows.column("failure").to_pylist()]
        out.append(
            ControllerSummary(
                controller=name,
                runs=rows.num_rows,
                stable_fraction=float(np.mean(stable)),
                failed_fraction=len(failed) / rows.num_rows,
                los_rate_rms=pct,
                worst_run=int(runs[worst]) if worst >= 0 else -1,
                worst_rms=float(rms[worst]) if worst >= 0 else math.nan,
                worst_flags=flags[worst] if worst >= 0 else "",
                worst_parameters={p: float(rows.column(p)[worst].as_py()) for p in params} if worst >= 0 else {},
                unstable=len(unstable),
                failed=len(failed),
                criteria=criteria,
                max_saturation_fraction=max_saturation_fraction,
                unstable_runs=_listed(runs, _floats(rows, "closed_loop_radius"), failures, unstable),
                failed_runs=_listed(runs, rms, flags, failed),
            )
        )
    return out
