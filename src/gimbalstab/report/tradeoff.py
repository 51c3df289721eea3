"""``gimbalstab tradeoff``: the best LOS-rate rms of the LQG, the PI + notch and the H-infinity design against gain margin."""

from __future__ import annotations

import dataclasses

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from gimbalstab import __version__
from gimbalstab.params import Scenario
from gimbalstab.report.figures import save_figure
from gimbalstab.report.jsonio import write_json
from gimbalstab.report.tables import format_table
from gimbalstab.tuning.tradeoff import FAMILIES, SENSORS, TradeoffPoint, TradeoffSpec

MRAD = 1e3
STYLE = {"lqg": ("#1f5aa6", "o", "LQG (delay-aware, tuned weights)"), "pi-notch": ("#c0392b", "s", "PI + notch (tuned)"),
         "hinf": ("#7b3fa0", "^", "H-infinity mixed sensitivity (tuned weights)")}
#: The ratio panel's curves: (numerator family, its line style, its label), each over the LQG.
RATIOS = (("pi-notch", "k-o", "PI + notch / LQG (paired seeds)"), ("hinf", "-^", "H-infinity / LQG (paired seeds)"))


def tradeoff_figure(points: list[TradeoffPoint], *, period: float, paper_ratio: float = 4.94 / 3.42) -> Figure:
    """Best test-seed LOS-rate rms against the demanded gain margin (top), and PI/LQG and H-inf/LQG (bottom).

    One column per delay. Both families run on the same test seeds, so the seed-to-seed
    spread (error bars) is largely common to both; the ratio panel is the paired comparison.
    """
    delays = sorted({p.delay for p in points})
    fig = Figure(figsize=(5.0 * len(delays), 6.4), layout="constrained")
    axes = fig.subplots(2, len(delays), squeeze=False, sharex=True, height_ratios=[3, 2])
    for j, delay in enumerate(delays):
        top, bottom = axes[0, j], axes[1, j]
        for sensors in sensor_sets(points):  # the base gyro's curves dashed, with their label's suffix
            ls, tag, hollow = ("-", "", False) if sensors == "gyro" else ("--", SENSOR_TAG, True)
            found: dict[str, dict[float, TradeoffPoint]] = {}
            for fam in (f for f in FAMILIES if any(p.family == f for p in points)):
                pts = {p.gain_margin_db: p for p in points
                       if p.family == fam and p.delay == delay and p.found and p.sensors == sensors}
                found[fam] = pts
                gm = np.array(sorted(pts))
                rms = np.array([pts[g].test_mean for g in gm]) * MRAD
                err = np.array([pts[g].test_std for g in gm]) * MRAD
                color, marker, label = STYLE[fam]
                top.errorbar(gm, rms, yerr=err, color=color, marker=marker, capsize=3, lw=1.2, ls=ls, label=label + tag,
                             **({"mfc": "white"} if hollow else {}))
            for fam, line, label in RATIOS:
                common = sorted(set(found.get("lqg", {})) & set(found.get(fam, {})))
                ratio = [found[fam][g].test_mean / found["lqg"][g].test_mean for g in common]
                if common:
                    bottom.plot(common, ratio, line.replace("-", ""), ms=4, ls=ls, label=label + tag,
                                **({"color": STYLE[fam][0]} if fam == "hinf" else {}), **({"mfc": "white"} if hollow else {}))
        bottom.axhline(1.0, color="grey", lw=0.8)
        bottom.axhline(paper_ratio, color="green", ls="--", lw=0.8, label=f"paper's hardware ratio {paper_ratio:.2f}")
        top.set(title=f"delay {delay * 1e3:g} ms ({delay / period:g} T), PM >= 40 deg")
        bottom.set(xlabel="demanded gain margin, both ways (dB)")
        for ax in (top, bottom):
            ax.grid(True, alpha=0.3)
    axes[0, 0].set_ylabel("best LOS-rate rms,\nmean over test seeds (mrad/s)")
    axes[1, 0].set_ylabel("rms ratio (-)")
    axes[0, 0].legend(loc="upper left", fontsize=8)
    axes[1, 0].legend(loc="best", fontsize=8)
    return fig


#: What a curve or row of the base gyro's sensor set adds to its label.
SENSOR_TAG = ", + base gyro"


def sensor_sets(points: Sequence[TradeoffPoint]) -> list[str]:
    """The sensor sets the points hold, in :data:`~gimbalstab.tuning.tradeoff.SENSORS` order."""
    return [x for x in SENSORS if any(p.sensors == x for p in points)]


TRADEOFF_HEADER = ("delay (ms)", "GM (dB)", "LQG rms (mrad/s)", "PI + notch rms (mrad/s)", "H-inf rms (mrad/s)",
                   "PI / LQG", "H-inf / LQG")


def tradeoff_table(points: Sequence[TradeoffPoint]) -> str:
    """One row per delay and margin demand (and sensor set): each family's best rms and the PI/LQG ratio."""
    return format_table(TRADEOFF_HEADER, tradeoff_rows(points))


def tradeoff_rows(points: Sequence[TradeoffPoint]) -> list[list[str]]:
    """The rows of :func:`tradeoff_table`: :data:`TRADEOFF_HEADER`'s columns."""
    rows = []
    for sensors, delay in ((x, d) for x in sensor_sets(points) for d in sorted({p.delay for p in points})):
        for g in sorted({p.gain_margin_db for p in points}):
            cells = {p.family: p for p in points if p.delay == delay and p.gain_margin_db == g and p.sensors == sensors}
            lqg, pi, hinf = cells.get("lqg"), cells.get("pi-notch"), cells.get("hinf")

            def fmt(p: TradeoffPoint | None) -> str:
                if p is None:
                    return "-"  # the family was not surveyed
                return f"{p.test_mean * MRAD:.3f} ± {p.test_std * MRAD:.3f}" if p.found else "none"

            def ratio(p: TradeoffPoint | None) -> str:
                ok = lqg is not None and p is not None and lqg.found and p.found
                return f"{p.test_mean / lqg.test_mean:.3f}" if ok and p is not None and lqg is not None else "-"

            where = f"{delay * 1e3:g}" + ("" if sensors == "gyro" else SENSOR_TAG)
            rows.append([where, f"{g:g}", fmt(lqg), fmt(pi), fmt(hinf), ratio(pi), ratio(hinf)])
    return rows


RESTART_HEADER = ("delay (ms)", "GM (dB)", "family", "restarts", "training rms best / median / worst (mrad/s)",
                  "spread", "search")


def restart_rows(points: Sequence[TradeoffPoint]) -> list[list[str]]:
    """One row per found point with a restart record: the spread of the restarts' training rms.

    A spread over 3 % (or a single restart) is "not converged": the point is an upper bound
    that a longer search may lower.
    """
    rows = []
    for p in sorted((p for p in points if p.found and p.restarts),
                    key=lambda p: (p.sensors, p.delay, p.gain_margin_db, p.family)):
        r: dict[str, Any] = p.restarts
        values = f"{float(r['best']) * MRAD:.3f} / {float(r['median']) * MRAD:.3f} / {float(r['worst']) * MRAD:.3f}"
        where = f"{p.delay * 1e3:g}" + ("" if p.sensors == "gyro" else SENSOR_TAG)
        rows.append([where, f"{p.gain_margin_db:g}", p.family, str(r["restarts"]), values,
                     f"{float(r['spread']) * 100:.1f} %", "converged" if r["converged"] else "not converged"])
    return rows


def restart_table(points: Sequence[TradeoffPoint]) -> str:
    """:func:`restart_rows` as text."""
    return format_table(RESTART_HEADER, restart_rows(points))


def write_tradeoff(points: list[TradeoffPoint], spec: TradeoffSpec, scenario: Scenario, out: Path) -> list[Path]:
    """Write ``tradeoff.png``/``.svg``, ``tradeoff.json`` and ``tradeoff_table.txt`` into ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    written = save_figure(tradeoff_figure(points, period=scenario.sampling.period), out / "tradeoff")
    doc = {
        "points": [{**p.to_dict(), "design_file": p.design_file} for p in points],
        "settings": {
            "delays": list(spec.delays),
            "gain_margins_db": list(spec.gain_margins_db),
            "min_phase_margin_deg": spec.min_phase_margin_deg,
            "test_seeds": list(spec.test_seeds),
            "test_duration": spec.test_duration if spec.test_duration is not None else scenario.simulation.duration,
            "training_seed": spec.lqg.training_seed,
            "training_duration": spec.lqg.duration,
            "refine": spec.refine,
            "starts": spec.starts,
            "restarts": spec.restarts,
            "refine_budget": spec.refine_budget,
            "lqg_refine_budget": spec.lqg_refine_budget,
            "polish_budget": spec.polish_budget,
            "refine_step": spec.refine_step,
            "lqg_box": {name: list(getattr(spec.lqg_box, name)) for name in spec.lqg_box.names},
            "families": list(spec.families),
            "sensors": list(spec.sensors),
            "hinf_box": {name: list(getattr(spec.hinf_box, name)) for name in spec.hinf_box.names},
            "hinf_starts": spec.hinf_starts,
            "hinf_refine_budget": spec.hinf_refine_budget,
            "hinf_start": None if spec.hinf_start is None else dataclasses.asdict(spec.hinf_start),
            "period": scenario.sampling.period,
            "version": __version__,
        },
    }
    write_json(out / "tradeoff.json", doc)
    text = tradeoff_table(points) + "\n\nsearch: restarts per demand\n" + restart_table(points) + "\n"
    (out / "tradeoff_table.txt").write_text(text, encoding="utf-8")
    return written + [out / "tradeoff.json", out / "tradeoff_table.txt"]
