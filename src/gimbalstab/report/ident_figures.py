"""The identification figure: the measured FRF against the fit, with the +-2 sigma band and the coherence.

Takes an :class:`~gimbalstab.ident.Identification` and returns a :class:`matplotlib.figure.Figure`.
"""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from gimbalstab.ident import FRFEstimate, Identification, Validation  # noqa: E402

Array = np.ndarray


def identification_figure(result: Identification, *, truth: Array | None = None, truth_label: str = "true") -> Figure:
    """Magnitude and phase of the indirect and direct estimates, the fit with +-2 sigma, and the coherence.

    Parameters
    ----------
    result
        From :func:`gimbalstab.ident.identify`.
    truth
        Optionally the true response at ``result.frf.frequency_hz`` (V/V, complex), e.g. from a
        simulated experiment, drawn for comparison.
    truth_label
        Its legend entry.
    """
    frf = result.frf
    f = frf.frequency_hz
    fit = result.response(f)
    band = result.response_band(f)
    fig = Figure(figsize=(8.0, 7.5), layout="constrained")
    ax_mag, ax_ph, ax_coh = fig.subplots(3, 1, sharex=True, gridspec_kw={"height_ratios": [3, 2, 1.2]})
    db = lambda g: 20.0 * np.log10(np.abs(g))  # noqa: E731
    ax_mag.semilogx(f, db(frf.response), ".", ms=3, color="#1f5aa6", label="indirect S_rz / S_ru")
    if np.any(np.isfinite(frf.direct)):
        ax_mag.semilogx(f, db(frf.direct), ".", ms=2, color="#d35400", alpha=0.6, label="direct S_uz / S_uu")
    ax_mag.semilogx(f, db(fit), "k-", lw=1.0, label=f"fit, {result.fit.structure.modes} mode(s)")
    lo, hi = np.maximum(np.abs(fit) - 2 * band, 1e-300), np.abs(fit) + 2 * band
    ax_mag.fill_between(f, 20 * np.log10(lo), 20 * np.log10(hi), color="k", alpha=0.15, lw=0, label="fit +- 2 sigma")
    if truth is not None:
        ax_mag.semilogx(f, db(truth), "--", color="#2e8b57", lw=1.0, label=truth_label)
    ax_mag.set(ylabel="|z/u| (dB)", title=f"FRF fit {result.fit.fit_percent:.1f} %, reduced chi-square "
               f"{result.fit.chi2_reduced:.3g}")
    ax_mag.legend(fontsize=8, loc="lower left")
    ph = lambda g: np.degrees(np.unwrap(np.angle(g)))  # noqa: E731
    ax_ph.semilogx(f, ph(frf.response), ".", ms=3, color="#1f5aa6")
    if np.any(np.isfinite(frf.direct)):
        ax_ph.semilogx(f, ph(frf.direct), ".", ms=2, color="#d35400", alpha=0.6)
    ax_ph.semilogx(f, ph(fit), "k-", lw=1.0)
    if truth is not None:
        ax_ph.semilogx(f, ph(truth), "--", color="#2e8b57", lw=1.0)
    ax_ph.set(ylabel="phase (deg)")
    ax_coh.semilogx(f, frf.coherence, ".", ms=3, color="#1f5aa6")
    ax_coh.axhline(0.5, color="k", ls=":", lw=0.8)
    ax_coh.set(xlabel="frequency (Hz)", ylabel="coherence", ylim=(0, 1.02))
    for ax in (ax_mag, ax_ph, ax_coh):
        ax.grid(True, which="both", alpha=0.3)
    return fig


def coherence_figure(frf: FRFEstimate) -> Figure:
    """The coherence of z with the excitation at every line, against the 0.5 that identify needs."""
    fig = Figure(figsize=(8.0, 3.0), layout="constrained")
    ax = fig.subplots()
    ax.semilogx(frf.frequency_hz, frf.coherence, ".", ms=3, color="#1f5aa6")
    ax.axhline(0.5, color="k", ls=":", lw=0.8, label="0.5")
    ax.set(xlabel="frequency (Hz)", ylabel="coherence", ylim=(0, 1.02),
           title=f"coherence of z with the excitation, median {float(np.median(frf.coherence)):.3g}")
    ax.grid(True, which="both", alpha=0.3)
    return fig


def validation_figure(result: Validation) -> Figure:
    """The logged z averaged over the periods against each simulated model, and the FRF against each model's."""
    fig = Figure(figsize=(8.0, 7.0), layout="constrained")
    ax_t, ax_f = fig.subplots(2, 1)
    colors = ("#d35400", "#2e8b57", "#8e44ad")
    ax_t.plot(result.time, result.measured_period, color="#1f5aa6", lw=1.2, label="logged z, period average")
    for m, c in zip(result.models, colors):
        ax_t.plot(result.time, m.period_response, color=c, lw=0.9, ls="--",
                  label=f"{m.label}: {m.period_percent:.1f} %")
    ax_t.set(xlabel="time within the period (s)", ylabel="z, high-passed (V)",
             title=f"period average of {result.averages} periods; noise limit {result.noise_limit[1]:.1f} %")
    ax_t.legend(fontsize=8, loc="upper right")
    f = result.frf.frequency_hz
    ax_f.semilogx(f, 20 * np.log10(np.abs(result.frf.response)), ".", ms=3, color="#1f5aa6", label="logged, indirect")
    for m, c in zip(result.models, colors):
        ax_f.semilogx(f, 20 * np.log10(np.abs(m.frequency_response)), color=c, lw=1.0,
                      label=f"{m.label}: {m.frf_percent:.1f} %")
    ax_f.set(xlabel="frequency (Hz)", ylabel="|z/u| (dB)", title=f"FRF; noise limit {result.noise_limit[2]:.1f} %")
    ax_f.legend(fontsize=8, loc="lower left")
    for ax in (ax_t, ax_f):
        ax.grid(True, which="both", alpha=0.3)
    return fig
