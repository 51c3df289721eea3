"""The plant's frequency response from closed-loop data, with its coherence and its uncertainty.

Under feedback the gyro noise and the friction reach u through the controller, so the
direct estimate S_uz / S_uu is biased towards the controller's inverse. The excitation r
is independent of both; the indirect estimate G = S_rz / S_ru = (S_rz / S_rr) / (S_ru / S_rr)
is therefore unbiased. Spectra come from :func:`scipy.signal.csd` and :func:`scipy.signal.welch`
with one excitation period per segment (boxcar window, no overlap), so a periodic excitation
has no leakage. The three signals first pass one
high-pass filter (second order, at half the band's lowest frequency): the ratio of spectra is
unchanged by it, and the slow drift of the LOS rate no longer leaks into the band. (Without it
that leakage, which telescopes across consecutive periods, inflates the period-to-period
scatter and so each line's standard deviation, about twice over on the brassboard.) The
loop's and the filter's transients are dropped: whole periods covering at least 16 time
constants of the filter (one period of 1 s for a band from 5 Hz).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.signal

from gimbalstab.errors import ConfigError

Array = np.ndarray

#: A band whose coherence with the excitation stays below MIN_COHERENCE is an error: fewer than
#: MIN_COHERENT_FRACTION of its lines may reach it (an estimate from n_d averages of pure noise
#: exceeds 0.5 with probability 2^-(n_d - 1), so a few lines do by chance).
MIN_COHERENCE = 0.5
MIN_COHERENT_FRACTION = 0.1


@dataclass(frozen=True, kw_only=True)
class FRFEstimate:
    """The frequency response from u (V) to z (V) at the excited lines, each array of shape (L,).

    Attributes
    ----------
    frequency_hz
        The excited lines inside the band, Hz, strictly increasing.
    response
        The indirect estimate S_rz / S_ru, V/V (complex).
    direct
        The direct estimate S_uz / S_uu, V/V (complex), biased under feedback; NaN when not measured.
    sigma
        Standard deviation of ``response`` (complex: E|G_hat - G|^2 = sigma^2), V/V.
    coherence
        Squared coherence of z with the excitation, |S_rz|^2 / (S_rr S_zz), in [0, 1].
    averages
        Number of periods averaged (n_d); 0 for an FRF read from a file, whose sigma is then
        known only up to a factor.
    period
        T, the loop's sample period, s (the response is that of the sampled loop).
    sensitivity
        S_ru / S_rr, the measured response from the excitation to u: 1 / (1 + L) with L the
        experiment's loop gain, shape (L,); empty when not measured (an FRF from a file).
    """

    frequency_hz: Array
    response: Array
    direct: Array
    sigma: Array
    coherence: Array
    averages: int
    period: float  # s
    sensitivity: Array = field(default_factory=lambda: np.zeros(0, dtype=complex))

    @property
    def loop_gain(self) -> Array:
        """|L| = |S_rr / S_ru - 1|, the experiment's loop gain at each line (empty when not measured)."""
        return np.asarray(np.abs(1.0 / self.sensitivity - 1.0)) if len(self.sensitivity) else np.zeros(0)


def _csd(x: Array, y: Array, nperseg: int, fs: float) -> Array:
    return np.asarray(scipy.signal.csd(x, y, fs=fs, window="boxcar", nperseg=nperseg, noverlap=0, detrend=False,
                                       scaling="spectrum")[1])


def highpass(*, low_hz: float, period: float, samples_per_period: int) -> tuple[Array, int]:
    """The high-pass applied before the spectra, and the whole periods its transient and the loop's take.

    Parameters
    ----------
    low_hz
        The band's lowest frequency, Hz; the filter's corner is half of it (second order).
    period
        T, s.
    samples_per_period
        P, samples in one excitation period.

    Returns
    -------
    sos, drop
        The filter as second-order sections, and the number of leading periods to drop
        (at least one, covering 16 time constants of the filter).
    """
    corner = 0.5 * low_hz  # Hz
    settle = 16.0 / (np.sqrt(0.5) * 2.0 * np.pi * corner)  # s: its transient decays to e^-16
    drop = max(1, int(np.ceil(settle / (samples_per_period * period) - 1e-9)))
    sos = scipy.signal.butter(2, corner, btype="highpass", fs=1.0 / period, output="sos")
    return np.asarray(sos), drop


def estimate_frf(
    *, r: Array, u: Array, z: Array, period: float, samples_per_period: int, band_hz: tuple[float, float],
    check_coherence: bool = True,
) -> FRFEstimate:
    """Estimate G(e^{j w T}) from u to z at the excited lines of the band.

    Parameters
    ----------
    r, u, z
        Excitation, applied command and gyro-error reading, V, shape (N,).
    period
        T, s.
    samples_per_period
        P, samples in one period of the excitation (one segment).
    band_hz
        (low, high), Hz: the lines used.
    check_coherence
        Raise when the coherence stays below :data:`MIN_COHERENCE` over the band.

    Raises
    ------
    ConfigError
        The log holds fewer than three excitation periods past the transient, or is shorter than two periods of the band's
        lowest frequency; the band holds no excitation; the coherence is below 0.5 at more
        than 90 % of the band's lines.

    Examples
    --------
    >>> import numpy as np
    >>> rng = np.random.default_rng(0)
    >>> r = np.tile(rng.standard_normal(100), 8)
    >>> z = 2.0 * np.roll(r, 1)  # a pure gain of 2 and one sample of delay
    >>> est = estimate_frf(r=r, u=r, z=z, period=0.01, samples_per_period=100, band_hz=(3.0, 10.0))
    >>> bool(np.allclose(est.response, 2.0 * np.exp(-2j * np.pi * est.frequency_hz * 0.01)))
    True
    """
    low, high = band_hz
    P, fs = int(samples_per_period), 1.0 / period
    n = len(r)
    duration = n * period
    if duration < 2.0 / low:
        raise ConfigError(f"the log lasts {duration:.4g} s, shorter than two periods ({2.0 / low:.4g} s) of the "
                          f"band's lowest frequency {low:g} Hz", key="log")
    periods = n // P
    sos, drop = highpass(low_hz=low, period=period, samples_per_period=P)
    if periods < drop + 3:
        raise ConfigError(f"the log holds {n / P:.3g} excitation periods of {P * period:.4g} s; at least {drop + 3} "
                          f"are needed ({drop} transient, three averaged)", key="log")
    # One high-pass on r, u and z alike leaves S_rz / S_ru unchanged, and keeps the LOS drift
    # below the band from leaking into the band through the boxcar's sidelobes.
    r_, u_, z_ = (scipy.signal.sosfilt(sos, x)[drop * P : periods * P] for x in (r, u, z))
    f = np.fft.rfftfreq(P, d=period)
    S_rr = np.asarray(scipy.signal.welch(r_, fs=fs, window="boxcar", nperseg=P, noverlap=0, detrend=False,
                                         scaling="spectrum")[1])
    total = float(np.sum(S_rr))
    lines = np.flatnonzero((f >= low) & (f <= high) & (S_rr > 1e-8 * max(total, np.finfo(float).tiny)))
    if total <= 0.0 or len(lines) == 0:
        raise ConfigError(f"the excitation r has no power in the band [{low:g}, {high:g}] Hz", key="band_hz")
    S_ru, S_rz = _csd(r_, u_, P, fs)[lines], _csd(r_, z_, P, fs)[lines]
    S_uu = np.asarray(scipy.signal.welch(u_, fs=fs, window="boxcar", nperseg=P, noverlap=0, detrend=False,
                                         scaling="spectrum")[1])[lines]
    S_zz = np.asarray(scipy.signal.welch(z_, fs=fs, window="boxcar", nperseg=P, noverlap=0, detrend=False,
                                         scaling="spectrum")[1])[lines]
    S_uz = _csd(u_, z_, P, fs)[lines]
    S_rr = S_rr[lines]
    G = S_rz / S_ru  # indirect, unbiased under feedback
    direct = S_uz / S_uu
    n_d = periods - drop
    # E|Z - G U|^2: what of z the excitation does not explain, through the estimated G
    S_ee = np.maximum(S_zz - 2.0 * np.real(np.conj(G) * S_uz) + np.abs(G) ** 2 * S_uu, 0.0)
    # var(G_hat) = S_ee / (n_d S_uu^r). S_ee is a scaled chi-square of 2 (n_d - 1) degrees of freedom
    # of mean (n_d - 1) / n_d of the truth, so E[|G_hat - G|^2 / sigma^2] = n_d / (n_d - 2) with n_d;
    # with n_d - 2, 1 / sigma^2, the fit's weight, is unbiased (the sample maximum likelihood's correction).
    sigma = np.sqrt(S_ee * S_rr / ((n_d - 2) * np.abs(S_ru) ** 2))
    coherence = np.clip(np.abs(S_rz) ** 2 / (S_rr * S_zz), 0.0, 1.0)
    good = float(np.mean(coherence >= MIN_COHERENCE))
    if check_coherence and good < MIN_COHERENT_FRACTION:
        raise ConfigError(f"the coherence of z with the excitation is below {MIN_COHERENCE} over the band "
                          f"[{low:g}, {high:g}] Hz ({100 * good:.0f} % of its lines reach it, median "
                          f"{float(np.median(coherence)):.3g}); raise the excitation's rms or the log's length",
                          key="coherence")
    return FRFEstimate(frequency_hz=f[lines], response=G, direct=direct, sigma=sigma, coherence=coherence,
                       averages=n_d, period=period, sensitivity=S_ru / S_rr)
