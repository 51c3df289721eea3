"""Base motion with a user's PSD: a Gaussian record synthesised by inverse FFT."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.integrate

from gimbalstab.errors import ConfigError
from gimbalstab.params_library import PsdTableParams

Array = np.ndarray


def interpolate_psd(frequency_hz: Array, table_hz: Array, table_psd: Array) -> Array:
    """The tabulated PSD at ``frequency_hz``: log-log interpolation, zero outside the table.

    A segment with a zero end is interpolated linearly instead.

    Parameters
    ----------
    frequency_hz
        Where to evaluate, Hz.
    table_hz, table_psd
        The table: strictly increasing frequencies (Hz) and PSD values (any units).

    Examples
    --------
    >>> import numpy as np
    >>> interpolate_psd(np.array([2.0, 20.0]), np.array([1.0, 10.0]), np.array([1.0, 100.0])).tolist()
    [4.0, 0.0]
    """
    f = np.asarray(frequency_hz, dtype=float)
    fa, pa = np.asarray(table_hz, dtype=float), np.asarray(table_psd, dtype=float)
    out = np.zeros_like(f)
    inside = (f >= fa[0]) & (f <= fa[-1])
    fi = f[inside]
    i = np.clip(np.searchsorted(fa, fi, side="right") - 1, 0, len(fa) - 2)
    f0, f1, p0, p1 = fa[i], fa[i + 1], pa[i], pa[i + 1]
    t_log = np.log(fi / f0) / np.log(f1 / f0)
    positive = (p0 > 0) & (p1 > 0)
    with np.errstate(divide="ignore", invalid="ignore"):
        loglog = np.exp(np.log(np.where(positive, p0, 1.0)) * (1 - t_log) + np.log(np.where(positive, p1, 1.0)) * t_log)
    linear = p0 + (p1 - p0) * (fi - f0) / (f1 - f0)
    out[inside] = np.where(positive, loglog, linear)
    return out


@dataclass(frozen=True, eq=False)
class PsdTableBaseMotion:
    """Base rate with a given one-sided PSD S(f), (rad/s)^2/Hz, so that var = int_0^inf S df.

    A record of n substeps of ``h`` s is synthesised in the frequency domain: on the grid
    f_k = k / (n h), each bin gets an independent circular complex Gaussian amplitude of
    mean square ``n^2 S(f_k) df / 2`` (df = 1 / (n h)), and ``numpy.fft.irfft`` returns a
    real, stationary Gaussian record whose expected periodogram is S at the grid
    frequencies. The record is periodic in n h; content below 1 / (n h) and above the
    table is absent, and the mean (f = 0) is zero.

    Parameters
    ----------
    frequency_hz, psd
        The table (Hz; one-sided (rad/s)^2/Hz), interpolated by :func:`interpolate_psd`.
    substep
        h, s.
    """

    frequency_hz: Array
    psd: Array
    substep: float

    @classmethod
    def build(cls, p: PsdTableParams, *, substep: float) -> PsdTableBaseMotion:
        """From the config table; the table must lie below the substep Nyquist frequency."""
        nyquist = 0.5 / substep
        if p.frequency_hz and p.frequency_hz[-1] > nyquist:
            raise ConfigError(
                f"the table reaches {p.frequency_hz[-1]:g} Hz, above the substep Nyquist frequency {nyquist:.4g} Hz",
                key="base_motion.psd_table.file",
            )
        return cls(frequency_hz=np.array(p.frequency_hz), psd=np.array(p.psd), substep=substep)

    def psd_at(self, frequency_hz: Array) -> Array:
        """The one-sided PSD the record is drawn from, (rad/s)^2/Hz."""
        return interpolate_psd(frequency_hz, self.frequency_hz, self.psd)

    @property
    def variance(self) -> float:
        """The table's variance int S df, (rad/s)^2 (trapezoid in log-log segments, fine grid)."""
        f = np.geomspace(self.frequency_hz[0], self.frequency_hz[-1], 20001)
        return float(scipy.integrate.trapezoid(self.psd_at(f), f))

    def generate(self, n: int, rng: np.random.Generator) -> Array:
        """Base rate (rad/s) at the start of each of ``n`` substeps."""
        df = 1.0 / (n * self.substep)
        k = np.arange(n // 2 + 1)
        S = self.psd_at(k * df)
        S[0] = 0.0
        if n % 2 == 0:
            S[-1] = 0.0  # the Nyquist bin is real; leave it empty
        scale = n * np.sqrt(S * df / 4.0)  # per real and imaginary part: E|X|^2 = n^2 S df / 2
        X = scale * (rng.standard_normal(len(k)) + 1j * rng.standard_normal(len(k)))
        return np.fft.irfft(X, n=n)
