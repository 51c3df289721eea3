"""The PSD against closed forms: Parseval for a sine and for white noise, and a sine's power at its line."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.signal

from gimbalstab.analysis.psd import welch_psd

PERIOD = 1e-3
SEGMENT = 1024


def sine(amplitude: float, line: int, n: int, phase: float) -> np.ndarray:
    """A sine on the ``line``-th frequency of a Welch segment, f = line / (SEGMENT T)."""
    t = np.arange(n) * PERIOD
    return amplitude * np.sin(2 * np.pi * line / (SEGMENT * PERIOD) * t + phase)


@pytest.mark.parametrize("line, phase", [(37, 0.3), (100, 2.0), (400, -1.1)])
def test_a_sines_mean_square_is_half_its_amplitude_squared(line, phase):
    # Exact, not statistical: on a line of the segment the sine has whole cycles (its segment mean is
    # 0), and sum w^2 sin^2 = sum w^2 / 2 because w^2 (Hann squared) has no component at 2 line > 2
    # lines, so every segment's windowed energy is A^2 / 2 times sum w^2. Its leakage reaches only the
    # next line each side, so the densities at 0 and at Nyquist, where the trapezoid halves, are 0.
    p = welch_psd(sine(3.0, line, 64 * SEGMENT, phase), period=PERIOD, unit="V")
    assert p.mean_square == pytest.approx(3.0**2 / 2, rel=1e-12)
    assert p.rms == pytest.approx(3.0 / math.sqrt(2), rel=1e-12)


@pytest.mark.parametrize("line", [37, 400])
def test_a_sines_power_lies_at_its_frequency(line):
    p = welch_psd(sine(2.0, line, 32 * SEGMENT, 0.7), period=PERIOD, unit="V")
    df = 1.0 / (SEGMENT * PERIOD)
    f0 = line * df
    assert p.frequency_hz[int(np.argmax(p.density))] == pytest.approx(f0, rel=1e-12)
    assert p.band_mean_square(f0 - 2 * df, f0 + 2 * df) == pytest.approx(2.0, rel=1e-12)  # all of A^2 / 2
    assert p.band_mean_square(0.0, f0 - 2 * df) + p.band_mean_square(f0 + 2 * df, 0.5 / PERIOD) < 1e-20
    assert p.cumulative_rms()[-1] == pytest.approx(math.sqrt(2.0), rel=1e-12)


def welch_mean_sd(n: int) -> float:
    """Standard deviation of Welch's mean square of unit white Gaussian noise, relative.

    One segment's windowed energy sum w_n^2 x_n^2 / sum w^2 has variance 2 sum w^4 / (sum w^2)^2;
    segments that overlap by half are correlated by (sum_n w_n^2 w_(n+S/2)^2 / sum w^4)^2 (Isserlis),
    farther ones not at all.
    """
    w = scipy.signal.get_window("hann", SEGMENT)
    w2 = w**2
    var1 = 2 * np.sum(w2**2) / np.sum(w2) ** 2
    rho = (np.sum(w2[SEGMENT // 2:] * w2[:SEGMENT // 2]) / np.sum(w2**2)) ** 2
    m = (n - SEGMENT) // (SEGMENT // 2) + 1
    return math.sqrt(var1 * (m + 2 * (m - 1) * rho) / m**2)


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_white_noise_integrates_to_its_variance(seed):
    # Parseval: a white record's PSD integrates to its variance, with no window bias (a flat spectrum
    # leaks into itself). The spread is the estimate's own, derived above: 0.17 % here.
    n = 2**18
    sd = welch_mean_sd(n)
    assert 0.001 < sd < 0.003
    x = np.random.default_rng(seed).standard_normal(n) * 0.02
    p = welch_psd(x, period=PERIOD, unit="V", scale=1e3)  # in mV: 20 mV rms
    # Each segment's mean removed (the DC line) and the trapezoid's half weight on the Nyquist line
    # take at most 1/S of it: a bias small against the spread.
    assert p.mean_square / 20.0**2 == pytest.approx(1.0, abs=4 * sd + 1.0 / SEGMENT)
