"""Interactive (plotly) figures of the reproduction, for its HTML page.

Each function takes results and returns a :class:`plotly.graph_objects.Figure`; only the
report layer imports plotly. Long traces are thinned with :func:`minmax_envelope`, so a
one-sample spike is still drawn; the CSV files keep every sample.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import plotly.graph_objects as go
from plotly.subplots import make_subplots

from gimbalstab.analysis.metrics import window_rms
from gimbalstab.analysis.psd import PSD
from gimbalstab.report.files import LoopResponse
from gimbalstab.report.envelope import minmax_envelope
from gimbalstab.sim.results import SimResult

Array = np.ndarray
MRAD = 1e3
LQG_COLOR, NONE_COLOR, TRUTH_COLOR, MARK_COLOR = "#1f5aa6", "#c0392b", "#444444", "#e67e22"
#: Bins of the display envelope: about the width of a full-page plot in pixels.
DISPLAY_BINS = 1600


def _line(x: Array, y: Array, *, name: str, color: str, bins: int = DISPLAY_BINS, **kw: Any) -> go.Scatter:
    xr, yr = minmax_envelope(x, y, bins=bins)
    return go.Scatter(x=xr, y=yr, mode="lines", name=name, line={"color": color, "width": 1}, **kw)


def finish_layout(fig: go.Figure, *, title: str, height: int) -> go.Figure:
    """The house layout of a page figure: title, height, white template, legend on top."""
    fig.update_layout(
        title={"text": title, "x": 0.01}, height=height, template="plotly_white",
        margin={"l": 70, "r": 20, "t": 60, "b": 50}, legend={"orientation": "h", "y": 1.02, "x": 1, "xanchor": "right"},
    )
    return fig


def time_traces(lqg: SimResult, *, bound: float, saturation: float) -> go.Figure:
    """LOS rate, control u, and friction with its estimate against time, on one linked x axis (Figs. 3, 4, 6).

    Parameters
    ----------
    lqg
        The LQG run.
    bound
        The paper's LOS-rate bound, rad/s (drawn at ±bound).
    saturation
        Actuator saturation u_max, V (drawn at ±u_max).
    """
    t = lqg.time
    fig = make_subplots(rows=3, cols=1, shared_xaxes=True, vertical_spacing=0.04)
    fig.add_trace(_line(t, lqg.los_rate * MRAD, name="LOS rate (LQG)", color=LQG_COLOR), row=1, col=1)
    fig.add_trace(_line(t, lqg.control, name="control u", color=LQG_COLOR, showlegend=False), row=2, col=1)
    # the noisy estimate first and faint, the actual friction over it: else the estimate hides it
    fig.add_trace(_line(t, lqg.friction_estimate, name="friction estimate", color=MARK_COLOR, opacity=0.5), row=3, col=1)
    fig.add_trace(_line(t, lqg.friction, name="actual friction T_f", color=TRUTH_COLOR), row=3, col=1)
    for row, level in ((1, bound * MRAD), (2, saturation)):
        for sign in (1, -1):
            fig.add_hline(y=sign * level, line={"dash": "dash", "width": 1, "color": "black"}, row=row, col=1)
    fig.update_yaxes(title_text="LOS rate (mrad/s)", row=1, col=1)
    fig.update_yaxes(title_text="u (V)", row=2, col=1)
    fig.update_yaxes(title_text="friction (in-oz)", row=3, col=1)
    fig.update_xaxes(title_text="time (s)", row=3, col=1)
    fig.update_layout(hovermode="x unified")
    title = (f"The LQG run: LOS rate (dashed: the paper's bound ±{bound * MRAD:g} mrad/s), u (dashed: ±u_max), "
             "friction and its estimate (the paper's Figs. 3, 4, 6)")
    return finish_layout(fig, title=title, height=760)


def loops_traces(runs: dict[str, SimResult], *, colors: Sequence[str] = (LQG_COLOR, NONE_COLOR)) -> go.Figure:
    """LOS rate and control u of several runs against time, on one linked x axis."""
    fig = make_subplots(rows=2, cols=1, shared_xaxes=True, vertical_spacing=0.05)
    for (name, run), color in zip(runs.items(), colors):
        fig.add_trace(_line(run.time, run.los_rate * MRAD, name=name, color=color, legendgroup=name), row=1, col=1)
        fig.add_trace(_line(run.time, run.control, name=f"{name} u", color=color, legendgroup=name, showlegend=False),
                      row=2, col=1)
    fig.update_yaxes(title_text="LOS rate (mrad/s)", row=1, col=1)
    fig.update_yaxes(title_text="u (V)", row=2, col=1)
    fig.update_xaxes(title_text="time (s)", row=2, col=1)
    fig.update_layout(hovermode="x unified")
    return finish_layout(fig, title="LOS rate and control u of both loops: one seed, one time axis", height=620)


def with_without_control(lqg: SimResult, none: SimResult, *, discard: float) -> go.Figure:
    """LOS rate with and without control against time (Fig. 5), with the rms after ``discard`` s."""
    rms_l, rms_n = window_rms(lqg.los_rate, lqg, discard), window_rms(none.los_rate, none, discard)
    fig = go.Figure()
    fig.add_trace(_line(none.time, none.los_rate * MRAD, name=f"no control (rms {rms_n * MRAD:.3g} mrad/s)", color=NONE_COLOR))
    fig.add_trace(_line(lqg.time, lqg.los_rate * MRAD, name=f"LQG (rms {rms_l * MRAD:.3g} mrad/s)", color=LQG_COLOR))
    fig.update_xaxes(title_text="time (s)")
    fig.update_yaxes(title_text="LOS rate (mrad/s)")
    fig.update_layout(hovermode="x unified")
    title = f"LOS rate with and without control: the LQG lowers the rms {rms_n / rms_l:.0f}x (the paper's Fig. 5)"
    return finish_layout(fig, title=title, height=420)


def friction_law(lqg: SimResult, *, coulomb_torque: float, smoothing_rate: float) -> go.Figure:
    """Each sample's friction against its relative rate near zero (Fig. 7): continuous within ±eps."""
    rel = (lqg.los_rate - lqg.base_rate) * MRAD
    span = 6 * smoothing_rate * MRAD
    near = np.abs(rel) <= span
    fig = go.Figure()
    fig.add_vrect(x0=-smoothing_rate * MRAD, x1=smoothing_rate * MRAD, fillcolor=MARK_COLOR, opacity=0.2, line_width=0)
    for sign in (1, -1):
        fig.add_hline(y=sign * coulomb_torque, line={"dash": "dash", "width": 1, "color": "black"})
    fig.add_trace(go.Scatter(x=rel[near], y=lqg.friction[near], mode="markers", name="samples",
                             marker={"color": TRUTH_COLOR, "size": 4}))
    fig.update_xaxes(title_text="relative rate x1 - base rate (mrad/s)", range=[-span, span])
    fig.update_yaxes(title_text="T_f (in-oz)")
    title = (f"Friction against relative rate (shaded ±eps = ±{smoothing_rate * MRAD:g} mrad/s, dashed ±T_o; "
             "the paper's Fig. 7)")
    return finish_layout(fig, title=title, height=420)


def step_response(step: SimResult, *, target: float, settling_time: float, band: float = 0.02) -> go.Figure:
    """LOS rate at substep resolution after a constant rate command (Fig. 8)."""
    t_ms, y = step.substep_time * 1e3, step.substep_los_rate * MRAD
    fig = go.Figure()
    fig.add_hrect(y0=target * MRAD * (1 - band), y1=target * MRAD * (1 + band), fillcolor="green", opacity=0.15, line_width=0)
    fig.add_hline(y=target * MRAD, line={"width": 1, "color": "black"})
    if np.isfinite(settling_time):
        fig.add_vline(x=settling_time * 1e3, line={"dash": "dot", "width": 1, "color": "green"})
    fig.add_trace(_line(t_ms, y, name="LOS rate", color=LQG_COLOR))
    shown = max(60.0, 3e3 * settling_time) if np.isfinite(settling_time) else 60.0
    fig.update_xaxes(title_text="time (ms)", range=[0.0, min(float(t_ms[-1]), shown)])  # zoom out for the rest
    fig.update_yaxes(title_text="LOS rate (mrad/s)")
    settle = f"{settling_time * 1e3:.1f} ms" if np.isfinite(settling_time) else "not reached"
    title = f"Step command to {target:g} rad/s (band ±{band:.0%}); 2 % settling {settle} (the paper's Fig. 8)"
    return finish_layout(fig, title=title, height=420)


def psd_figure(
    psds: dict[str, PSD],
    *,
    title: str = "LOS-rate PSDs (Welch, Hann) and the rms accumulated from 0 Hz",
    colors: Sequence[str] = (LQG_COLOR, NONE_COLOR),
) -> go.Figure:
    """PSDs (log-log) and their cumulative rms against frequency, on a linked x axis."""
    fig = make_subplots(rows=2, cols=1, shared_xaxes=True, vertical_spacing=0.06)
    for (name, p), color in zip(psds.items(), colors):
        f = p.frequency_hz[1:]  # the log axis cannot show 0 Hz
        fig.add_trace(go.Scatter(x=f, y=p.density[1:], mode="lines", name=name, line={"color": color, "width": 1},
                                 legendgroup=name), row=1, col=1)
        fig.add_trace(go.Scatter(x=f, y=p.cumulative_rms()[1:], mode="lines", name=f"{name}, cumulative rms",
                                 line={"color": color, "width": 1.5}, legendgroup=name, showlegend=False), row=2, col=1)
    unit = next(iter(psds.values())).unit
    fig.update_xaxes(type="log")
    fig.update_xaxes(title_text="frequency (Hz)", row=2, col=1)
    fig.update_yaxes(type="log", title_text=f"PSD ({unit})²/Hz", row=1, col=1)
    fig.update_yaxes(type="log", title_text=f"cumulative rms ({unit})", row=2, col=1)
    fig.update_layout(hovermode="x unified")
    return finish_layout(fig, title=title, height=620)


def bode_figure(loops: dict[str, tuple[LoopResponse, dict[str, Any]]]) -> go.Figure:
    """Bode plot of loops broken at the plant input, every crossover marked and labelled on hover.

    Parameters
    ----------
    loops
        By name: the loop's frequency response and its ``LoopMargins.to_dict()``, whose
        ``crossovers_hz`` go with ``phase_margins_deg`` and ``phase_crossovers_hz`` with
        ``phase_crossover_gain_margins_db``.
    """
    fig = make_subplots(rows=2, cols=1, shared_xaxes=True, vertical_spacing=0.06)
    fig.add_hline(y=0.0, line={"dash": "dash", "width": 1, "color": "black"}, row=1, col=1)
    phase = np.concatenate([lr.phase_deg for lr, _ in loops.values()])
    lo, hi = np.ceil((phase.min() + 180) / 360), np.floor((phase.max() + 180) / 360)
    for k in range(int(lo), int(hi) + 1):  # -180 + k 360 deg within the plotted phase: L real negative
        fig.add_hline(y=360.0 * k - 180.0, line={"dash": "dash", "width": 1, "color": "black"}, row=2, col=1)
    for rank, ((name, (lr, margins)), color) in enumerate(zip(loops.items(), (LQG_COLOR, NONE_COLOR, TRUTH_COLOR))):
        _bode_loop(fig, name, lr, margins, color=color, rank=10 * rank)
    fig.update_xaxes(type="log", hoverformat=".2f", tickformat="~g")  # ticks as numbers, hover to 0.01 Hz
    fig.update_xaxes(title_text="frequency (Hz)", row=2, col=1)
    fig.update_yaxes(title_text="|L| (dB)", row=1, col=1)
    fig.update_yaxes(title_text="angle L (deg)", row=2, col=1)
    fig.update_layout(hovermode="x")  # the curve's value and, near a crossover, its margin: one label each
    title = "Loop broken at the plant input: |L| and angle L; hover a marker for its margin"
    return finish_layout(fig, title=title, height=640)


def _bode_loop(fig: go.Figure, name: str, lr: LoopResponse, margins: dict[str, Any], *, color: str, rank: int) -> None:
    f = lr.frequency_hz
    phase_at = lambda x: np.interp(np.log(x), np.log(f), lr.phase_deg)  # noqa: E731
    mag_at = lambda x: np.interp(np.log(x), np.log(f), lr.magnitude_db)  # noqa: E731
    marks = [
        ("gain crossover", "phase margin", "deg", "circle", margins.get("crossovers_hz", []),
         margins.get("phase_margins_deg", []), "+.1f"),
        ("phase crossover", "gain margin", "dB", "diamond", margins.get("phase_crossovers_hz", []),
         margins.get("phase_crossover_gain_margins_db", []), "+.2f"),
    ]
    for i, (what, margin, unit, symbol, at, values, fmt) in enumerate(marks):
        x = np.asarray(at, dtype=float)
        if not len(x):
            continue
        text = [f"{name} {what} {a:.2f} Hz<br>{margin} {format(v, fmt)} {unit}" for a, v in zip(x, values)]
        y_mag = np.zeros_like(x) if what == "gain crossover" else mag_at(x)
        for row, y in ((1, y_mag), (2, phase_at(x))):
            fig.add_trace(go.Scatter(x=x, y=y, mode="markers", name=f"{name} {what} ({margin})", showlegend=row == 1,
                                     legendgroup=f"{name} {what}", legendrank=rank + 2 + i, text=text,
                                     marker={"color": color if i == 0 else MARK_COLOR, "size": 10, "symbol": symbol,
                                             "line": {"width": 1, "color": "black"}},
                                     hovertemplate="%{text}<extra></extra>"), row=row, col=1)
    # The curves go in after the markers (legendrank keeps each loop's curve first in the legend).
    hover = "%{x:.2f} Hz<br>%{y:.2f} "
    fig.add_trace(go.Scatter(x=f, y=lr.magnitude_db, mode="lines", name=f"|L| {name}", line={"color": color},
                             legendrank=rank + 1, hovertemplate=hover + f"dB<extra>|L| {name}</extra>"), row=1, col=1)
    fig.add_trace(go.Scatter(x=f, y=lr.phase_deg, mode="lines", name=f"angle L {name}", line={"color": color},
                             showlegend=False, hovertemplate=hover + f"deg<extra>angle L {name}</extra>"), row=2, col=1)


def nyquist_figure(loops: dict[str, LoopResponse], *, reach: float = 3.0) -> go.Figure:
    """Nyquist plot of each loop near the critical point -1, positive frequencies.

    The view spans ``reach`` around -1 (|L| is large at low frequency); zoom out to see more.
    """
    fig = go.Figure()
    for (name, lr), color in zip(loops.items(), (LQG_COLOR, NONE_COLOR, TRUTH_COLOR)):
        L = 10 ** (lr.magnitude_db / 20) * np.exp(1j * np.radians(lr.phase_deg))
        fig.add_trace(go.Scatter(x=L.real, y=L.imag, mode="lines", name=name, line={"color": color},
                                 customdata=lr.frequency_hz,
                                 hovertemplate="%{customdata:.2f} Hz<br>L = %{x:.3f} %{y:+.3f}j<extra>" + name + "</extra>"))
    theta = np.linspace(0, 2 * np.pi, 200)
    fig.add_trace(go.Scatter(x=-1 + np.cos(theta) * 0.5, y=np.sin(theta) * 0.5, mode="lines", name="|1 + L| = 0.5",
                             line={"color": "grey", "dash": "dot", "width": 1}, hoverinfo="skip"))
    fig.add_trace(go.Scatter(x=[-1.0], y=[0.0], mode="markers", name="-1", marker={"color": "black", "symbol": "x", "size": 10}))
    fig.update_xaxes(title_text="Re L", range=[-1 - reach, -1 + reach])
    fig.update_yaxes(title_text="Im L", range=[-reach, reach], scaleanchor="x", scaleratio=1)
    fig.update_layout(hovermode="closest")
    return finish_layout(fig, title="Nyquist plot near -1 (dotted: |1 + L| = 0.5)", height=620)

