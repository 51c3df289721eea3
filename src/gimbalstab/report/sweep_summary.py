"""A sweep's summary as ``summary.json``, as the terminal table of ``gimbalstab sweep`` and as page rows.

The numbers are :func:`gimbalstab.sweep.summarise`'s; this module only writes them down. In the
JSON a value that does not exist (a percentile with no stable run) is ``null``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

from gimbalstab.report.tables import format_table
from gimbalstab.sweep.summary import NO_CONTROL, PERCENTILES, ControllerSummary, ListedRun

HEADER = ("controller", "runs", "stable", "failed", "rms p50", "rms p90", "rms p99", "worst rms", "worst run")
NOTE = "LOS-rate rms in mrad/s, percentiles over the stable runs; worst: the stable run with the largest rms; {failed}"


def _safe(value: float) -> float | None:
    return value if math.isfinite(value) else None


def _listed(runs: Sequence[ListedRun], value: str) -> list[dict[str, Any]]:
    return [{"run": r.run, value: _safe(r.value), "why": r.reason} for r in runs]


def summary_document(summaries: Sequence[ControllerSummary]) -> list[dict[str, Any]]:
    """What ``summary.json`` holds: one object per controller."""
    return [
        {
            "controller": s.controller,
            "runs": s.runs,
            "stable_fraction": s.stable_fraction,
            "failed_fraction": s.failed_fraction,
            "los_rate_rms_percentiles": {f"p{q}": _safe(v) for q, v in s.los_rate_rms.items()},
            "worst": {
                "run": s.worst_run if s.worst_run >= 0 else None,
                "los_rate_rms": _safe(s.worst_rms),
                "failed": s.worst_flags,
                "parameters": s.worst_parameters,
            },
            "unstable": {"count": s.unstable, "largest_radius": _listed(s.unstable_runs, "closed_loop_radius")},
            "failed": {"count": s.failed, "max_saturation_fraction": s.max_saturation_fraction,
                       "criteria": list(s.criteria), "largest_rms": _listed(s.failed_runs, "los_rate_rms")},
        }
        for s in summaries
    ]


def _mrad(value: float | None) -> str:
    return "-" if value is None or not math.isfinite(value) else f"{value * 1e3:.4g}"


def summary_rows(summary: Sequence[dict[str, Any]]) -> list[list[str]]:
    """One row per controller of ``summary.json``, in the columns of :data:`HEADER`."""
    rows = []
    for s in summary:
        pct, worst = s["los_rate_rms_percentiles"], s["worst"]
        rows.append([str(s["controller"]), str(s["runs"]), f"{s['stable_fraction']:.2%}",
                     f"{s.get('failed_fraction', 0.0):.2%}", *(_mrad(pct.get(f"p{q}")) for q in PERCENTILES),
                     _mrad(worst["los_rate_rms"]), "-" if worst["run"] is None else str(worst["run"])])
    return rows


def summary_note(summary: Sequence[dict[str, Any]]) -> str:
    """What the summary's columns mean, with the saturation limit it was judged by."""
    criteria = [str(c) for c in summary[0]["failed"]["criteria"]]
    failed = "failed: stable, but " + " or ".join(criteria) if criteria else "failed: no test applies to these metrics"
    if not any(s["controller"] == NO_CONTROL for s in summary):
        failed += " (add \"none\" to the controllers to also flag runs worse than no control)"
    return NOTE.format(failed=failed)


def summary_text(summaries: Sequence[ControllerSummary]) -> str:
    """The terminal table, then each controller's worst case and its most unstable runs."""
    doc = summary_document(summaries)
    lines = [format_table(list(HEADER), summary_rows(doc)), f"({summary_note(doc)})", ""]
    for s in summaries:
        if s.worst_run < 0:
            lines.append(f"worst case of {s.controller}: no stable run")
        else:
            params = ", ".join(f"{k} = {v:.6g}" for k, v in s.worst_parameters.items()) or "the nominal plant"
            flags = f" (failed: {s.worst_flags})" if s.worst_flags else ""
            lines.append(f"worst case of {s.controller}: run {s.worst_run}, rms {_mrad(s.worst_rms)} mrad/s{flags}, at {params}")
        if s.unstable:
            shown = ", ".join(f"run {u.run} ({u.value:.6g})" if math.isfinite(u.value) else f"run {u.run}"
                              for u in s.unstable_runs)
            lines.append(f"  {s.unstable} unstable; largest spectral radius: {shown}")
        if s.failed:
            lines.append(f"  {s.failed} failed; largest rms: " + ", ".join(f"run {f.run} ({f.reason})" for f in s.failed_runs[:3]))
    return "\n".join(lines)
