"""The per-controller summary of a results table: stability, rms percentiles, the worst case."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pyarrow as pa

from gimbalstab.errors import SweepError

PERCENTILES = (50, 90, 99)
FIXED_COLUMNS = ("run", "controller", "seed", "stable", "failure", "closed_loop_radius")


@dataclass(frozen=True)
class ControllerSummary:
    """How one controller fared over a sweep.

    Attributes
    ----------
    controller
        Its name.
    runs
        Runs in the table.
    stable_fraction
        Fraction of runs that were stable (and valid).
    los_rate_rms
        LOS-rate rms at the 50th, 90th and 99th percentiles over all runs, rad/s. An
        unstable run counts as an infinite rms, so a percentile is inf once more runs
        than its tail are unstable. Percentiles are sample values (no interpolation).
    worst_run
        The run with the largest rms (an unstable one first, lowest run number on ties).
    worst_rms
        Its rms, rad/s (inf if unstable).
    worst_failure
        Its failure reason, "" if stable.
    worst_parameters
        Its parameter values by key path.
    """

    controller: str
    runs: int
    stable_fraction: float
    los_rate_rms: dict[int, float]
    worst_run: int
    worst_rms: float
    worst_failure: str
    worst_parameters: dict[str, float]


def parameter_columns(table: pa.Table, *, metrics: tuple[str, ...]) -> list[str]:
    """The swept-parameter columns of a results table (everything but fixed and metric columns)."""
    return [c for c in table.column_names if c not in FIXED_COLUMNS and c not in metrics]


def summarise(table: pa.Table, *, metrics: tuple[str, ...]) -> list[ControllerSummary]:
    """One :class:`ControllerSummary` per controller, in order of first appearance.

    Raises
    ------
    SweepError
        When the table is empty or has no ``los_rate_rms`` column.

    Examples
    --------
    >>> t = pa.table({"run": [0, 1], "controller": ["lqg", "lqg"], "seed": pa.array([1, 2], pa.uint64()),
    ...               "gimbal.inertia": [7.0, 8.0], "stable": [True, False], "failure": ["", "diverged"],
    ...               "closed_loop_radius": [0.9, 1.1], "los_rate_rms": [1e-3, float("nan")]})
    >>> s = summarise(t, metrics=("los_rate_rms",))[0]
    >>> s.stable_fraction, s.worst_run, s.worst_parameters
    (0.5, 1, {'gimbal.inertia': 8.0})
    """
    if table.num_rows == 0:
        raise SweepError("the results table is empty")
    if "los_rate_rms" not in table.column_names:
        raise SweepError("the sweep did not record los_rate_rms, which the summary needs")
    params = parameter_columns(table, metrics=metrics)
    names = table.column("controller").to_pylist()
    out = []
    for name in dict.fromkeys(names):
        rows = table.filter(pa.array([n == name for n in names]))
        stable = np.asarray(rows.column("stable").to_numpy(zero_copy_only=False), dtype=bool)
        rms = np.asarray(rows.column("los_rate_rms").to_numpy(zero_copy_only=False), dtype=float)
        score = np.where(stable & np.isfinite(rms), rms, np.inf)
        pct = {q: float(np.quantile(score, q / 100.0, method="inverted_cdf")) for q in PERCENTILES}
        worst = int(np.argmax(score))  # first maximum: the lowest run number among ties
        out.append(
            ControllerSummary(
                controller=name,
                runs=rows.num_rows,
                stable_fraction=float(np.mean(stable)),
                los_rate_rms=pct,
                worst_run=int(rows.column("run")[worst].as_py()),
                worst_rms=float(score[worst]),
                worst_failure=str(rows.column("failure")[worst].as_py()),
                worst_parameters={p: float(rows.column(p)[worst].as_py()) for p in params},
            )
        )
    return out
