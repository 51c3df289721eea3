"""The identification figure: the measured FRF against the fit, with the +-2 sigma band and the coherence.

Takes an :class:`~gimbalstab.ident.Identification` and returns a :class:`matplotlib.figure.Figure`.
"""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from gimbalstab.ident import Identification  # noqa: E402

Array = np.ndarray


def identification_figure(result: Identification, *, truth: Array | None = None) -> Figure:
    """Magnitude and phase of the indirect and direct estimates, the fit with +-2 sigma, and the coherence.

    Parameters
    ----------
    result
        From :func:`gimbalstab.ident.identify`.
    truth
        Optionally the true response at ``result.frf.frequency_hz`` (V/V, complex), e.g. from a
        simulated experiment, drawn for comparison.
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
        ax_mag.semilogx(f, db(truth), "--", color="#2e8b57", lw=1.0, label="true")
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
