"""``gimbalstab selftune``: the static-offset and drift tables of the self-tuning LQG, their figures and JSON."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from gimbalstab import __version__
from gimbalstab.report.figures import save_figure
from gimbalstab.report.jsonio import write_json
from gimbalstab.report.tables import format_table
from gimbalstab.selftune.build import SelfTuneDesign
from gimbalstab.selftune.drift_runs import SETTLE_BAND, DriftTable
from gimbalstab.selftune.offsets import ExampleRun, StaticOffsetTable

MRAD = 1e3
LABELS = {"selftune": "self-tuning LQG", "fixed": "paper's LQG (fixed at nominal)",
          "robust": "robust fixed LQG (fallback)", "oracle": "oracle LQG (at the true plant)"}
COLORS = {"selftune": "#1f5aa6", "fixed": "#c0392b", "robust": "#7f8c8d", "oracle": "#27ae60"}


def _mrad(x: float) -> str:
    return f"{x * MRAD:.4f}" if math.isfinite(x) else "unstable"


def selftune_table(table: StaticOffsetTable) -> str:
    """The static-offset table as text: mean rms per controller, the ratio to the oracle, the estimate."""
    header = ("scale", "f (Hz)", "self-tuning", "paper fixed", "(its radius)", "robust fixed", "oracle",
              "self/oracle", "estimate (Hz)", "scheduled")
    rows = [(f"{r.scale:.2f}", f"{r.frequency_hz:.1f}", _mrad(r.mean("selftune")), _mrad(r.mean("fixed")),
             f"{r.fixed_spectral_radius:.4f}",
             _mrad(r.mean("robust")), _mrad(r.mean("oracle")), f"{r.ratio_to_oracle:.3f}",
             f"{np.mean(r.estimate_hz):.1f}", f"{100 * np.mean(r.scheduled_fraction):.0f} %") for r in table.rows]
    s = table.summary()
    lines = [f"LOS-rate rms (mrad/s), mean over {len(table.seeds)} seeds of {table.duration:g} s; 'unstable': a run "
             "diverged or sat at the saturation; (its radius): the paper's LQG's linear closed-loop spectral radius",
             format_table(header, rows), "",
             f"self-tuning stable everywhere: {s['selftune_stable_everywhere']}",
             f"worst self-tuning / oracle: {s['worst_selftune_over_oracle']:.3f} at scale {s['worst_at_scale']:.2f}"
             f" (target <= 1.15: {s['within_15_percent_of_oracle']})",
             f"paper's fixed LQG unstable at scales: {s['fixed_unstable_at_scales']}"]
    if "nominal_selftune_over_paper" in s:
        lines.append(f"nominal self-tuning / paper's LQG: {s['nominal_selftune_over_paper']:.3f}"
                     f" (target <= 1.05: {s['nominal_within_5_percent']})")
    return "\n".join(lines)


def selftune_figure(table: StaticOffsetTable) -> Figure:
    """LOS-rate rms against the mode's scale (top, unstable runs marked on the upper edge), and the estimate (bottom)."""
    fig = Figure(figsize=(7.0, 6.4), layout="constrained")
    top, bottom = fig.subplots(2, 1, sharex=True, height_ratios=[3, 2])
    scale = np.array([r.scale for r in table.rows])
    finite = [r.mean(c) for r in table.rows for c in r.rms if math.isfinite(r.mean(c))]
    ceiling = 1.5 * max(finite) * MRAD if finite else 1.0
    for c, label in LABELS.items():
        y = np.array([r.mean(c) for r in table.rows]) * MRAD
        ok = np.isfinite(y)
        top.plot(scale[ok], y[ok], "-o", color=COLORS[c], ms=4, label=label)
        if not np.all(ok):
            top.plot(scale[~ok], np.full((~ok).sum(), ceiling), "x", color=COLORS[c], ms=8, mew=2,
                     label=f"{label}: unstable")
    top.set(ylabel="LOS-rate rms (mrad/s)", yscale="log",
            title=f"static mode offset, {len(table.seeds)} seeds x {table.duration:g} s")
    top.legend(fontsize=7, loc="upper center")
    est = np.array([np.mean(r.estimate_hz) for r in table.rows])
    spread = np.array([np.std(r.estimate_hz) for r in table.rows])
    truth = np.array([r.frequency_hz for r in table.rows])
    bottom.errorbar(scale, 100 * (est / truth - 1.0), yerr=100 * spread / truth, fmt="o-", color=COLORS["selftune"],
                    capsize=3, ms=4, label="scheduled frequency over the truth, less 1")
    bottom.axhline(0.0, color="grey", lw=0.8)
    bottom.set(xlabel="truth mode frequency / nominal", ylabel="estimate error (%)")
    bottom.legend(fontsize=7)
    for ax in (top, bottom):
        ax.grid(True, alpha=0.3)
    return fig


def selftune_trace_figure(example: ExampleRun) -> Figure:
    """One self-tuning run: the estimate against the truth (top), the LOS rate, and the acting controller."""
    tr = example.trace
    fig = Figure(figsize=(7.0, 6.4), layout="constrained")
    est, los, mode = fig.subplots(3, 1, sharex=True, height_ratios=[3, 2, 1])
    finite = np.isfinite(tr.spread_hz)
    est.plot(tr.time[finite], tr.estimate_hz[finite], color="#9bb7dd", lw=0.8, label="raw estimate")
    est.plot(tr.time, tr.scheduled_hz, color=COLORS["selftune"], lw=1.4, label="scheduled (clamped, rate-limited)")
    est.axhline(example.frequency_hz, color=COLORS["oracle"], ls="--", lw=1.2, label="truth")
    est.set(ylabel="mode frequency (Hz)", title=f"mode at {example.scale:g} x nominal ({example.frequency_hz:.1f} Hz)")
    est.legend(fontsize=7)
    los.plot(example.time, example.los_rate * MRAD, color="k", lw=0.6)
    los.set(ylabel="LOS rate (mrad/s)")
    mode.step(tr.time, tr.scheduled.astype(float), where="post", color=COLORS["selftune"])
    for s in tr.switches:
        mode.axvline(s.time, color=COLORS["fixed"] if s.to == "fallback" else COLORS["oracle"], lw=0.8, alpha=0.6)
    mode.set(yticks=[0, 1], yticklabels=["fallback", "scheduled"], xlabel="time (s)", ylim=(-0.2, 1.2))
    for ax in (est, los, mode):
        ax.grid(True, alpha=0.3)
    return fig


def _record(design: SelfTuneDesign, command: str) -> dict[str, object]:
    """The JSON record's header: the version, the command, and the schedule with its estimator's settings."""
    spec = design.spec
    return {"gimbalstab_version": __version__, "command": command,
            "schedule": {"grid_hz": design.schedule.grid_hz.tolist(), "mode": design.schedule.mode,
                         "nominal_hz": design.schedule.nominal_hz, "forgetting_factor": spec.forgetting_factor,
                         "change_forgetting_factor": spec.change_forgetting_factor,
                         "change_threshold": spec.change_threshold, "check": design.check.to_dict()}}


def _write_record(directory: Path, name: str, doc: dict[str, object], text: str) -> list[Path]:
    """``name.json`` and ``name.txt``."""
    path = directory / f"{name}.txt"
    path.write_text(text + "\n", encoding="utf-8")
    return [write_json(directory / f"{name}.json", doc), path]


def write_selftune(table: StaticOffsetTable, design: SelfTuneDesign, directory: Path, *, command: str) -> list[Path]:
    """Write ``selftune.json``, ``selftune.txt`` and the figures ``selftune`` and ``selftune_trace`` (.png, .svg)."""
    doc = _record(design, command) | {
        "static_offsets": table.to_dict(),
        "example_run": {"scale": table.example.scale, "seed": table.seeds[0],
                        "switches": [w.to_dict() for w in table.example.trace.switches]},
    }
    paths = _write_record(directory, "selftune", doc, selftune_table(table))
    paths += save_figure(selftune_figure(table), directory / "selftune")
    paths += save_figure(selftune_trace_figure(table.example), directory / "selftune_trace")
    return paths


def _seconds(x: float) -> str:
    return f"{x:.3f}" if math.isfinite(x) else "never"


def drift_table(table: DriftTable) -> str:
    """The drift scenarios as text: mean rms per controller, the ratio to the oracle, how the estimate follows."""
    header = ("scenario", "self-tuning", "paper fixed", "(end radius)", "robust fixed", "oracle", "self/oracle",
              "tracking rms / max (%)", "final error (%)", "settle (s)", "raw settle (s)", "scheduled")
    rows = []
    for r in table.rows:
        e = r.estimate
        settle = [_seconds(x["settle_s"]) for x in e] if "settle_s" in e[0] else ["-"]
        raw = [_seconds(x["raw_settle_s"]) for x in e] if "raw_settle_s" in e[0] else ["-"]
        rows.append((r.profile.name, _mrad(r.mean("selftune")), _mrad(r.mean("fixed")),
                     f"{r.fixed_final_radius:.4f}", _mrad(r.mean("robust")),
                     _mrad(r.mean("oracle")), f"{r.ratio_to_oracle:.3f}",
                     f"{np.mean([x['tracking_rms_pct'] for x in e]):.2f} / "
                     f"{np.max([x['tracking_max_pct'] for x in e]):.2f}",
                     f"{np.mean([x['final_error_pct'] for x in e]):+.2f}", ", ".join(settle), ", ".join(raw),
                     f"{100 * np.mean([x['scheduled_fraction'] for x in e]):.0f} %"))
    return "\n".join([
        f"LOS-rate rms (mrad/s), mean over {len(table.seeds)} seeds, every controller on the same drifting truth; "
        "'unstable': a run diverged or sat at the saturation. The oracle swaps to the LQG designed at the truth "
        "wherever the truth plant switches. (end radius): the paper's LQG's linear closed-loop spectral radius on "
        "the truth at the end value. Tracking: the scheduled frequency against the truth's mode, from 1 s "
        f"after the drift starts; settle: per seed, from the step until within {100 * SETTLE_BAND:g} % of the new "
        "value for good (scheduled, and raw estimate).",
        format_table(header, rows)])


def drift_figure(table: DriftTable) -> Figure:
    """Per scenario (columns): the estimate against the truth, the LOS rate, the acting controller (first seed)."""
    n = len(table.rows)
    fig = Figure(figsize=(3.6 * n, 6.4), layout="constrained")
    axes = np.asarray(fig.subplots(3, n, sharex="col", height_ratios=[3, 2, 1], squeeze=False))
    for j, r in enumerate(table.rows):
        tr, est, los, mode = r.trace, axes[0, j], axes[1, j], axes[2, j]
        k = len(tr.time)
        finite = np.isfinite(tr.spread_hz)
        est.plot(tr.time[finite], tr.estimate_hz[finite], color="#9bb7dd", lw=0.8, label="raw estimate")
        est.plot(tr.time, tr.scheduled_hz, color=COLORS["selftune"], lw=1.4, label="scheduled")
        est.plot(tr.time, r.truth_hz[:k], color=COLORS["oracle"], ls="--", lw=1.2, label="truth's mode")
        est.set(title=r.profile.name, ylabel="mode frequency (Hz)" if j == 0 else None)
        los.plot(tr.time, r.los_rate[:k] * MRAD, color="k", lw=0.6)
        los.set(ylabel="LOS rate (mrad/s)" if j == 0 else None)
        mode.step(tr.time, tr.scheduled.astype(float), where="post", color=COLORS["selftune"])
        mode.set(yticks=[0, 1], yticklabels=["fallback", "scheduled"] if j == 0 else [], xlabel="time (s)",
                 ylim=(-0.2, 1.2))
        for ax in (est, los, mode):  # labelled once, in the estimate's legend
            ax.axvline(r.profile.start, color="grey", lw=0.8, ls=":", label="the drift starts" if ax is est else None)
            ax.grid(True, alpha=0.3)
    axes[0, 0].legend(fontsize=7)
    return fig


def write_drift(table: DriftTable, design: SelfTuneDesign, directory: Path, *, command: str) -> list[Path]:
    """Write ``drift.json``, ``drift.txt`` and the figure ``drift`` (.png, .svg)."""
    doc = _record(design, command) | {
        "oracle": "the paper's LQG designed at the truth's parameter, swapped in where the truth plant switches",
        "drift": table.to_dict(),
        "example_runs": [{"name": r.profile.name, "seed": table.seeds[0],
                          "switches": [w.to_dict() for w in r.trace.switches]} for r in table.rows],
    }
    paths = _write_record(directory, "drift", doc, drift_table(table))
    paths += save_figure(drift_figure(table), directory / "drift")
    return paths
