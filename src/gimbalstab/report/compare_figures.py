"""Figures of ``gimbalstab compare``: the counterparts of the paper's Figs. 9 and 10, and the loops.

Each function takes results and returns a :class:`matplotlib.figure.Figure`.
"""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from gimbalstab.analysis.margins import Loop, LoopMargins, frequency_grid  # noqa: E402
from gimbalstab.analysis.metrics import window_rms  # noqa: E402
from gimbalstab.analysis.psd import PSD  # noqa: E402
from gimbalstab.sim.results import SimResult  # noqa: E402

COLORS = {"LQG": "#1f5aa6", "PI + notch": "#d35400"}
MRAD = 1e3


def _color(name: str) -> str:
    return COLORS.get(name, "#444444")


def psd_figure(psds: dict[str, PSD], *, title: str, mode_hz: tuple[float, ...] = ()) -> Figure:
    """Welch PSDs of the gyro-output error on a log scale, their integrals in the legend.

    A Welch integral scatters by a few per cent about the time-domain mean square (the
    friction transients are not stationary); the comparison table gives the latter.
    """
    fig = Figure(figsize=(8.0, 4.2), layout="constrained")
    ax = fig.subplots()
    for name, p in psds.items():
        keep = p.frequency_hz > 0
        ax.semilogy(p.frequency_hz[keep], p.density[keep], color=_color(name), lw=0.9,
                    label=f"{name}: PSD integral {p.mean_square:.1f} {p.unit}² (rms {p.rms:.2f} {p.unit})")
    for i, f in enumerate(mode_hz):
        ax.axvline(f, color="k", ls=":", lw=0.8)
        label = " bending mode" if len(mode_hz) == 1 else f" mode {i + 1}"
        ax.text(f, ax.get_ylim()[0], label, va="bottom", ha="left", fontsize=8)
    unit = next(iter(psds.values())).unit
    ax.set(xlabel="frequency (Hz)", ylabel=f"PSD ({unit}²/Hz)", title=title, xlim=(0, max(p.frequency_hz[-1] for p in psds.values())))
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(loc="lower left", fontsize=8)
    return fig


def cumulative_rms_figure(psds: dict[str, PSD]) -> Figure:
    """Cumulative rms of the gyro-output error against frequency (log axis)."""
    fig = Figure(figsize=(8.0, 4.0), layout="constrained")
    ax = fig.subplots()
    for name, p in psds.items():
        keep = p.frequency_hz > 0
        ax.semilogx(p.frequency_hz[keep], p.cumulative_rms()[keep], color=_color(name), lw=1.2, label=f"{name} (PSD total {p.rms:.2f} {p.unit})")
    unit = next(iter(psds.values())).unit
    ax.set(xlabel="frequency (Hz)", ylabel=f"cumulative rms ({unit})", title="Cumulative rms of the gyro-output error, 0 to f")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(loc="upper left", fontsize=8)
    return fig


def time_histories_figure(runs: dict[str, SimResult], *, discard: float) -> Figure:
    """LOS rate and gyro-output error of each controller, side by side on common axes."""
    fig = Figure(figsize=(11.0, 5.5), layout="constrained")
    axes = fig.subplots(2, len(runs), sharex=True, sharey="row", squeeze=False)
    for j, (name, r) in enumerate(runs.items()):
        los_rms = window_rms(r.los_rate, r, discard) * MRAD
        err = r.gyro_output * 1e3
        err_rms = window_rms(err, r, discard)
        axes[0, j].plot(r.time, r.los_rate * MRAD, color=_color(name), lw=0.5)
        axes[0, j].set(title=f"{name}: LOS rate rms {los_rms:.3f} mrad/s")
        axes[1, j].plot(r.time, err, color=_color(name), lw=0.5)
        axes[1, j].set(title=f"{name}: gyro-output error rms {err_rms:.2f} mV", xlabel="time (s)")
        for ax in axes[:, j]:
            ax.grid(True, alpha=0.3)
            ax.axvspan(r.time[0], discard, color="0.85", lw=0, label=f"start-up, first {discard:g} s: left out of the rms")
    axes[0, 0].legend(loc="upper right", fontsize=8, framealpha=0.9)
    axes[0, 0].set_ylabel("LOS rate (mrad/s)")
    axes[1, 0].set_ylabel("gyro-output error (mV)")
    return fig


def bode_figure(loops: dict[str, tuple[Loop, LoopMargins]]) -> Figure:
    """|L| and phase of each loop broken at the plant input, with every crossover marked."""
    fig = Figure(figsize=(8.0, 6.5), layout="constrained")
    mag_ax, ph_ax = fig.subplots(2, 1, sharex=True)
    lines: list[str] = []
    for name, (loop, m) in loops.items():
        f = frequency_grid(loop.period, points=6000, low_hz=0.1)
        L = loop.response(f)
        c = _color(name)
        mag_ax.semilogx(f, 20 * np.log10(np.abs(L)), color=c, lw=1.0, label=name)
        ph_ax.semilogx(f, np.degrees(np.unwrap(np.angle(L))), color=c, lw=1.0)
        for g in m.gain_crossovers:
            mag_ax.plot(g.frequency_hz, 0.0, "o", color=c, ms=4)
        for p in m.phase_crossovers:
            mag_ax.plot(p.frequency_hz, -p.value, "s", color=c, ms=4, mfc="none")
        lines.append(f"{name}: PM " + ", ".join(f"{g.value:+.1f}° @ {g.frequency_hz:.1f} Hz" for g in m.gain_crossovers)
                     + f"; GM [{m.gain_margin_lower_db:+.1f}, {m.gain_margin_upper_db:+.1f}] dB")
    mag_ax.axhline(0, color="k", lw=0.8)
    mag_ax.set(ylabel="|L| (dB)", title="Loop broken at the plant input (o: gain crossovers, □: phase crossovers)")
    ph_ax.set(xlabel="frequency (Hz)", ylabel="phase of L (deg, unwrapped)")
    for ax in (mag_ax, ph_ax):
        ax.grid(True, which="both", alpha=0.3)
    mag_ax.legend(loc="lower left", fontsize=8)
    mag_ax.text(0.99, 0.97, "\n".join(lines), transform=mag_ax.transAxes, ha="right", va="top", fontsize=7,
                bbox={"facecolor": "white", "alpha": 0.85, "edgecolor": "0.7"})
    return fig


def nyquist_figure(loops: dict[str, tuple[Loop, LoopMargins]], *, radius: float = 3.0) -> Figure:
    """Nyquist plots near -1 (clipped to a disc of ``radius``), with the unit circle."""
    fig = Figure(figsize=(7.0, 6.5), layout="constrained")
    ax = fig.subplots()
    t = np.linspace(0, 2 * np.pi, 400)
    ax.plot(np.cos(t), np.sin(t), color="0.6", lw=0.8, ls="--")
    ax.plot([-1], [0], "k+", ms=12)
    for name, (loop, m) in loops.items():
        f = frequency_grid(loop.period, points=20000, low_hz=0.01)
        L = loop.response(f)
        L = np.where(np.abs(L) <= radius, L, np.nan)
        c = _color(name)
        ax.plot(L.real, L.imag, color=c, lw=1.0, label=f"{name}: min |1+L| = {m.min_return_difference:.2f}")
        ax.plot(L.real, -L.imag, color=c, lw=0.6, ls=":")
    ax.set(xlim=(-radius, radius), ylim=(-radius, radius), aspect="equal", xlabel="Re L", ylabel="Im L",
           title="Nyquist plot near -1 (dotted: negative frequencies)")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper right", fontsize=8)
    return fig
