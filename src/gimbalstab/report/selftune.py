"""``gimbalstab selftune``: the static-offset table of the self-tuning LQG, its figure and its JSON."""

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


def write_selftune(table: StaticOffsetTable, design: SelfTuneDesign, directory: Path, *, command: str) -> list[Path]:
    """Write ``selftune.json``, ``selftune.txt`` and the figures ``selftune`` and ``selftune_trace`` (.png, .svg)."""
    spec = design.spec
    doc = {
        "gimbalstab_version": __version__, "command": command,
        "schedule": {"grid_hz": design.schedule.grid_hz.tolist(), "mode": design.schedule.mode,
                     "nominal_hz": design.schedule.nominal_hz, "forgetting_factor": spec.forgetting_factor,
                     "check": design.check.to_dict()},
        "static_offsets": table.to_dict(),
        "example_run": {"scale": table.example.scale, "seed": table.seeds[0],
                        "switches": [w.to_dict() for w in table.example.trace.switches]},
    }
    paths = [write_json(directory / "selftune.json", doc)]
    text = directory / "selftune.txt"
    text.write_text(selftune_table(table) + "\n", encoding="utf-8")
    paths.append(text)
    paths += save_figure(selftune_figure(table), directory / "selftune")
    paths += save_figure(selftune_trace_figure(table.example), directory / "selftune_trace")
    return paths
