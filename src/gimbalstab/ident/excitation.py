"""Excitation signals for the identification experiment: periodic multisine, chirp and PRBS.

Every signal is periodic with a whole number of samples per period, so that the spectral
estimate over one period per segment sees it without leakage. Its amplitude is in V at the
motor command (added to the stabilising controller's u).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.signal

from gimbalstab.errors import ConfigError

Array = np.ndarray

#: The signals :func:`design_excitation` can make.
SIGNALS = ("multisine", "chirp", "prbs")


@dataclass(frozen=True, kw_only=True)
class ExcitationSpec:
    """What the excitation is: its kind, band, size and length.

    Attributes
    ----------
    signal
        One of :data:`SIGNALS`.
    band_low_hz, band_high_hz
        The excited band, Hz: 0 < low < high < Nyquist of ``sample_period``.
    rms
        Root-mean-square amplitude of r, V.
    period_s
        Length of one period of the signal, s; the frequency resolution is 1 / period_s.
    periods
        How many periods the experiment plays (the first is dropped as transient).
    sample_period
        T, the loop's sample period, s.
    """

    signal: str = "multisine"
    band_low_hz: float  # Hz
    band_high_hz: float  # Hz
    rms: float  # V
    period_s: float  # s
    periods: int
    sample_period: float  # s

    def __post_init__(self) -> None:
        if self.signal not in SIGNALS:
            raise ConfigError(f"must be one of {', '.join(SIGNALS)}, found {self.signal!r}", key="signal")
        for name in ("band_low_hz", "band_high_hz", "rms", "period_s", "sample_period"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
                raise ConfigError(f"must be a finite number > 0, found {value!r}", key=name)
        if isinstance(self.periods, bool) or not isinstance(self.periods, int) or self.periods < 2:
            raise ConfigError(f"must be an integer >= 2 (one is dropped as transient), found {self.periods!r}",
                              key="periods")
        nyquist = 0.5 / self.sample_period
        if not self.band_low_hz < self.band_high_hz < nyquist:
            raise ConfigError(
                f"needs 0 < low < high < Nyquist = {nyquist:.4g} Hz, found [{self.band_low_hz}, {self.band_high_hz}]",
                key="band_hz",
            )
        if self.band_high_hz - self.band_low_hz < 1.0 / self.period_s or self.band_low_hz < 1.0 / self.period_s:
            raise ConfigError(
                f"the band [{self.band_low_hz}, {self.band_high_hz}] Hz holds no line of the {1 / self.period_s:.4g} Hz "
                f"grid of a {self.period_s} s period, or starts below its first line",
                key="band_hz",
            )

    @property
    def samples_per_period(self) -> int:
        """P, samples in one period."""
        return int(round(self.period_s / self.sample_period))


@dataclass(frozen=True)
class Excitation:
    """A designed excitation: its spec, the signal r_k (V, shape (periods * P,)) and its excited lines (Hz)."""

    spec: ExcitationSpec
    r: Array
    lines_hz: Array

    @property
    def time(self) -> Array:
        """t_k = k T, s."""
        return np.arange(len(self.r)) * self.spec.sample_period

    def to_c_array(self, *, name: str = "gimbalstab_excitation") -> str:
        """One period of r as a C array of floats (V), for a DSP to play back at the loop rate."""
        one = self.r[: self.spec.samples_per_period]
        body = ",\n".join("    " + ", ".join(f"{v:.9e}f" for v in one[i : i + 6]) for i in range(0, len(one), 6))
        return (
            f"/* {self.spec.signal} excitation, {self.spec.band_low_hz:g}-{self.spec.band_high_hz:g} Hz, "
            f"{self.spec.rms:g} V rms, one period of {len(one)} samples at T = {self.spec.sample_period:g} s */\n"
            f"#define {name.upper()}_LENGTH {len(one)}\n"
            f"static const float {name}[{len(one)}] = {{\n{body}\n}};\n"
        )


def _bins(spec: ExcitationSpec) -> Array:
    P = spec.samples_per_period
    f = np.arange(P // 2 + 1) / (P * spec.sample_period)
    return np.flatnonzero((f >= spec.band_low_hz) & (f <= spec.band_high_hz) & (np.arange(len(f)) < P / 2))


def _multisine(spec: ExcitationSpec) -> Array:
    """Flat-spectrum multisine with Schroeder phases phi_k = -pi k (k - 1) / K (low crest factor)."""
    P, k = spec.samples_per_period, _bins(spec)
    K = len(k)
    spectrum = np.zeros(P // 2 + 1, dtype=complex)
    j = np.arange(1, K + 1)
    spectrum[k] = np.exp(-1j * np.pi * j * (j - 1) / K)
    return np.fft.irfft(spectrum, n=P)


def _chirp(spec: ExcitationSpec) -> Array:
    """A logarithmic sweep from the band's low to its high edge over one period."""
    t = np.arange(spec.samples_per_period) * spec.sample_period
    return np.asarray(scipy.signal.chirp(t, f0=spec.band_low_hz, t1=spec.period_s, f1=spec.band_high_hz,
                                         method="logarithmic"))


def _prbs(spec: ExcitationSpec) -> Array:
    """A maximum-length binary sequence held for ``hold`` samples, its period fitted into P samples.

    The hold puts the first spectral null at f_clock = 1 / (hold T) > 2.5 band_high; the
    sequence of 2^n - 1 chips is zero-padded to P samples (P is kept as the period).
    """
    P = spec.samples_per_period
    hold = max(1, int(1.0 / (2.5 * spec.band_high_hz * spec.sample_period)))
    nbits = max(2, int(math.floor(math.log2(P / hold + 1))))
    seq = scipy.signal.max_len_seq(nbits)[0].astype(float) * 2.0 - 1.0
    one = np.repeat(seq, hold)[:P]
    return np.concatenate([one, np.zeros(P - len(one))])


def design_excitation(spec: ExcitationSpec) -> Excitation:
    """The periodic excitation of ``spec``, scaled to its rms and repeated ``periods`` times.

    Parameters
    ----------
    spec
        The signal, its band (Hz), rms (V), period (s) and sample period (s).

    Returns
    -------
    Excitation
        r_k in V, and the frequencies (Hz) of the period's lines inside the band.

    Examples
    --------
    >>> e = design_excitation(ExcitationSpec(band_low_hz=2.0, band_high_hz=10.0, rms=0.5, period_s=1.0,
    ...                                      periods=3, sample_period=0.01))
    >>> e.r.shape, e.lines_hz[:3].tolist(), round(float(e.r.std()), 6)
    ((300,), [2.0, 3.0, 4.0], 0.5)
    """
    one = {"multisine": _multisine, "chirp": _chirp, "prbs": _prbs}[spec.signal](spec)
    one = one - one.mean()
    one *= spec.rms / np.sqrt(np.mean(one**2))
    lines = _bins(spec) / (spec.samples_per_period * spec.sample_period)
    return Excitation(spec=spec, r=np.tile(one, spec.periods), lines_hz=lines)
