"""Plain-text tables for the terminal and for ``table.txt``."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any


def format_table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    """Columns padded to their widest cell, with a rule under the header."""
    widths = [max(len(str(r[i])) for r in [header, *rows]) for i in range(len(header))]
    line = lambda cells: "  ".join(str(c).ljust(w) for c, w in zip(cells, widths)).rstrip()  # noqa: E731
    return "\n".join([line(header), line(["-" * w for w in widths]), *(line(r) for r in rows)])


def _verdict(ok: bool) -> str:
    return "holds" if ok else "DOES NOT HOLD"


CLAIMS_HEADER = ("figure", "quantity", "paper", "gimbalstab", "verdict")


def claims_table(summary: dict[str, Any]) -> str:
    """Each figure of the reproduction next to the paper's claim for it."""
    return format_table(CLAIMS_HEADER, claims_rows(summary))


def claims_rows(summary: dict[str, Any]) -> list[list[str]]:
    """The rows of :func:`claims_table`, one per figure: :data:`CLAIMS_HEADER`'s columns."""
    lqg, none, fe, st = summary["lqg"], summary["no_control"], summary["friction_estimate"], summary["step"]
    paper = summary["paper"]
    bound = paper["los_rate_bound"]
    within = summary["los_rate_within_bound_fraction"]
    ms = lambda v: f"{v * 1e3:.1f} ms"  # noqa: E731
    rows = [
        [
            "Fig. 3",
            "LOS rate bound",
            f"within about ±{bound * 1e3:g} mrad/s",
            f"rms {lqg['los_rate_rms'] * 1e3:.3f}, peak {lqg['los_rate_peak'] * 1e3:.2f} mrad/s; "
            f"{within:.2%} of samples within ±{bound * 1e3:g}",
            "holds"
            if lqg["los_rate_peak"] <= bound
            else ("mostly: peaks exceed it" if within >= 0.99 else "DOES NOT HOLD"),
        ],
        [
            "Fig. 4",
            "control u",
            "within the ±10 V saturation",
            f"rms {lqg['control_rms']:.2f} V, {lqg['saturation_fraction']:.2%} of samples saturated",
            _verdict(lqg["saturation_fraction"] < 0.01),
        ],
        [
            "Fig. 5",
            "no control / LQG",
            f"as much as {paper['improvement_rms']:g}x",
            f"rms ratio {summary['improvement_rms']:.1f}x, peak ratio {summary['improvement_peak']:.1f}x "
            f"(no control: rms {none['los_rate_rms'] * 1e3:.1f} mrad/s)",
            _verdict(summary["improvement_rms"] >= paper["improvement_rms"]),
        ],
        [
            "Fig. 6",
            "friction estimate",
            "very accurately follows the actual",
            f"correlation {fe['correlation']:.3f}, rms error {fe['rms_error']:.2f} in-oz",
            _verdict(fe["correlation"] >= 0.9),
        ],
        [
            "Fig. 7",
            "actual friction",
            "values between ±T_o near reversals",
            f"{summary['friction_partial_fraction']:.1%} of samples strictly inside ±T_o",
            _verdict(summary["friction_partial_fraction"] > 0.0),
        ],
        [
            "Fig. 8",
            f"step to {st['rate']:g} rad/s",
            "fast response",
            f"rise {ms(st['rise_time'])}, overshoot {st['overshoot']:.1%}, 2 % settling {ms(st['settling_time'])}",
            _verdict(st["settling_time"] <= 0.05 and st["overshoot"] < 0.15),
        ],
    ]
    m = summary.get("margins")
    if m is not None:
        if m["stable"]:
            found = (
                f"GM [{_db(m['gain_margin_lower_db'])}, {_db(m['gain_margin_upper_db'])}] dB, "
                f"PM {_number(m['phase_margin_deg'], '.1f')} deg, delay margin {_number(m['delay_margin_s'], '.2f', 1e3)} ms"
            )
            fragile = _value(m["delay_margin_s"]) < summary["settings"]["period"] or _value(m["phase_margin_deg"]) < 30
        else:
            found, fragile = "closed loop unstable", True
        rows.append(["-", "robustness", "not reported", found, "FRAGILE: see compare" if fragile else "adequate"])
    return rows


def margins_rows(m: dict[str, Any]) -> list[list[str]]:
    """The loop margins (``LoopMargins.to_dict()``) as (quantity, value) rows."""
    ms = lambda v: "-" if v is None else (str(v) if isinstance(v, str) else f"{v * 1e3:.3f} ms")  # noqa: E731
    rows = [
        ["closed loop", "stable" if m["stable"] else "UNSTABLE"],
        ["stable gain interval", f"[{_db(m['gain_margin_lower_db'])}, {_db(m['gain_margin_upper_db'])}] dB"],
        ["smallest |phase margin|", f"{_num(m['phase_margin_deg'], '.1f')} deg"],
        ["delay margin", ms(m["delay_margin_s"])],
        ["delay margin (frequency-domain estimate)", ms(m["delay_margin_freq_s"])],
        ["min |1 + L|", f"{m['min_return_difference']:.3f} at {m['min_return_difference_hz']:.1f} Hz"],
        ["largest controller pole radius", f"{m['max_controller_pole_radius']:.4f}"],
    ]
    for f, pm in zip(m["crossovers_hz"], m["phase_margins_deg"]):
        rows.append([f"gain crossover {f:.2f} Hz", f"phase margin {pm:+.1f} deg"])
    for f, gm in zip(m["phase_crossovers_hz"], m["phase_crossover_gain_margins_db"]):
        rows.append([f"phase crossover {f:.2f} Hz", f"gain margin {gm:+.2f} dB"])
    return rows


def _num(value: object, fmt: str) -> str:
    if value is None:
        return "-"
    return str(value) if isinstance(value, str) else format(value, fmt)


def _db(value: object) -> str:
    return _num(value, "+.1f")


def _value(value: float | str | None) -> float:
    """A margin as a float: ``"inf"``/``"-inf"`` (as :meth:`LoopMargins.to_dict` writes them) and None as NaN."""
    return float("nan") if value is None else float(value)


def _number(value: float | str | None, spec: str, scale: float = 1.0) -> str:
    """A margin for the table; a margin without a crossing is infinite and prints as ``inf``."""
    v = _value(value)
    return format(v * scale, spec) if math.isfinite(v) else str(v)
