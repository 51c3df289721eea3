"""Power spectral densities of closed-loop signals, their cumulative rms and band powers."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.signal

from gimbalstab.errors import GimbalstabError

Array = np.ndarray

#: Band edges of the PSD comparison below the modes, Hz: the base motion (< 5 Hz) and the loop's
#: crossover region.
LOW_BAND_EDGES_HZ = (0.0, 1.0, 5.0, 20.0, 60.0, 120.0)


def mode_band_hz(frequency_hz: float) -> tuple[float, float]:
    """The band around a mode at f Hz: f (1 -+ 16/166), the brassboard's 150-182 Hz around 166 Hz.

    Examples
    --------
    >>> mode_band_hz(166.0)
    (150.0, 182.0)
    """
    half = frequency_hz * 16.0 / 166.0
    return frequency_hz - half, frequency_hz + half


def psd_bands(mode_hz: Sequence[float], nyquist_hz: float) -> tuple[tuple[float, float], ...]:
    """The bands of the PSD comparison, Hz: :data:`LOW_BAND_EDGES_HZ`, a band around each mode, Nyquist.

    Each mode gets its :func:`mode_band_hz`.

    Examples
    --------
    >>> psd_bands([166.0], 200.0)[-3:]
    ((120.0, 150.0), (150.0, 182.0), (182.0, 200.0))
    """
    edges = set(LOW_BAND_EDGES_HZ) | {nyquist_hz}
    for f in mode_hz:
        edges |= set(mode_band_hz(f))
    cut = sorted(e for e in edges if 0.0 <= e <= nyquist_hz)
    return tuple(zip(cut[:-1], cut[1:]))


#: The bands of the brassboard (one mode at 166 Hz, Nyquist 200 Hz).
DEFAULT_BANDS_HZ: tuple[tuple[float, float], ...] = psd_bands([166.0], 200.0)


@dataclass(frozen=True)
class PSD:
    """A one-sided PSD.

    Attributes
    ----------
    frequency_hz
        Frequencies, Hz, shape (m,), from 0 to Nyquist.
    density
        One-sided PSD, (unit)^2/Hz, shape (m,); it integrates to the mean square.
    unit
        Unit of the signal, e.g. ``"mV"``.
    """

    frequency_hz: Array
    density: Array
    unit: str

    @property
    def mean_square(self) -> float:
        """Integral of the PSD over frequency, unit^2."""
        return float(np.trapezoid(self.density, self.frequency_hz))

    @property
    def rms(self) -> float:
        """sqrt(mean square), unit."""
        return float(np.sqrt(self.mean_square))

    def cumulative_rms(self) -> Array:
        """sqrt of the integral of the PSD from 0 to each frequency, unit, shape (m,)."""
        f, p = self.frequency_hz, self.density
        steps = 0.5 * (p[1:] + p[:-1]) * np.diff(f)
        return np.sqrt(np.concatenate([[0.0], np.cumsum(steps)]))

    def band_mean_square(self, low_hz: float, high_hz: float) -> float:
        """Integral of the PSD over [low, high] Hz, unit^2 (linearly interpolated at the ends)."""
        f, p = self.frequency_hz, self.density
        lo, hi = max(low_hz, float(f[0])), min(high_hz, float(f[-1]))
        if hi <= lo:
            return 0.0
        inside = (f > lo) & (f < hi)
        ff = np.concatenate([[lo], f[inside], [hi]])
        pp = np.interp(ff, f, p)
        return float(np.trapezoid(pp, ff))


def welch_psd(signal: Array, *, period: float, unit: str, scale: float = 1.0, segment: int = 1024) -> PSD:
    """Welch PSD (Hann window, 50 % overlap, mean removed) of ``scale * signal``.

    Parameters
    ----------
    signal
        Samples, shape (N,).
    period
        Sample period, s.
    unit
        Unit of ``scale * signal``.
    scale
        Unit conversion, e.g. 1e3 for V to mV.
    segment
        Welch segment length, samples (shortened to N if the record is shorter).

    Examples
    --------
    >>> import numpy as np
    >>> x = np.random.default_rng(0).standard_normal(200_000)
    >>> p = welch_psd(x, period=0.001, unit="V")
    >>> round(p.mean_square, 1)
    1.0
    """
    x = np.asarray(signal, dtype=float)
    if x.ndim != 1 or len(x) < 16:
        raise GimbalstabError(f"a PSD needs a 1-D record of at least 16 samples, found shape {x.shape}")
    if not np.all(np.isfinite(x)):
        raise GimbalstabError("a PSD needs a finite record (did the run diverge?)")
    f, p = scipy.signal.welch(scale * x, fs=1.0 / period, window="hann", nperseg=min(segment, len(x)),
                              detrend="constant", scaling="density", return_onesided=True)
    return PSD(frequency_hz=f, density=p, unit=unit)


def band_table(psds: dict[str, PSD], bands: Sequence[tuple[float, float]] = DEFAULT_BANDS_HZ) -> list[dict[str, object]]:
    """Mean square of each PSD in each band, and which is lowest there."""
    rows: list[dict[str, object]] = []
    for lo, hi in bands:
        ms = {name: p.band_mean_square(lo, hi) for name, p in psds.items()}
        lowest = min(ms, key=lambda k: ms[k])
        rows.append({"band_hz": [lo, hi], "mean_square": ms, "lowest": lowest})
    return rows
