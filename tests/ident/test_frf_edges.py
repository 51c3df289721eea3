"""The FRF estimate at its edges: the high-pass and its transient, the log-length and coherence
boundaries from both sides, the errors' keys, and an open loop where every spectrum ratio is exact.

With u = r (no feedback) and z = g r, every estimate has a closed form whatever r is, periodic
or not: S_ru = S_rr and S_rz = g S_rr over the same segments, so the response and the direct
estimate are g, the sensitivity S_ru / S_rr is 1, the loop gain 0, and the coherence 1.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
import scipy.signal

from gimbalstab.errors import ConfigError
from gimbalstab.ident import estimate_frf
from gimbalstab.ident.frf import MIN_COHERENT_FRACTION, highpass

EPS = np.finfo(float).eps
T = 1e-3  # s
P = 200  # samples per period: lines every 5 Hz


def settle_s(low_hz: float) -> float:
    """16 time constants of the second-order Butterworth at low / 2: 16 / (zeta w_c), zeta = 1 / sqrt(2)."""
    return 16.0 / (np.sqrt(0.5) * 2.0 * np.pi * 0.5 * low_hz)


# -- the high-pass -------------------------------------------------------------------------------


def test_highpass_is_a_second_order_butterworth_at_half_the_bands_low_edge() -> None:
    # Bilinear Butterworth with pre-warping: |H(f)|^2 = 1 / (1 + (tan(pi fc T) / tan(pi f T))^(2 N)), N = 2.
    low = 5.0
    sos, _ = highpass(low_hz=low, period=T, samples_per_period=P)
    assert sos.shape == (1, 6)  # one second-order section
    fc = 0.5 * low
    f = np.array([0.5 * fc, fc, 2.0 * fc, 10.0 * fc, 400.0])
    _, h = scipy.signal.sosfreqz(sos, worN=f, fs=1.0 / T)
    expected = 1.0 / np.sqrt(1.0 + (np.tan(np.pi * fc * T) / np.tan(np.pi * f * T)) ** 4)
    # The numerator (1 - z^-1)^2 cancels to |1 - e^{-j 2 pi f T}|^2 of its terms: its rounding is
    # about 4 eps / (2 pi f T)^2, 1.5e-11 at fc / 2, and smaller above.
    assert np.allclose(np.abs(h), expected, rtol=1e-10, atol=0.0)
    assert abs(h[1]) == pytest.approx(np.sqrt(0.5), rel=1e-10)  # -3 dB at the corner


@pytest.mark.parametrize("samples_per_period, drop", [(1000, 1), (999, 2), (501, 2), (500, 2), (499, 3)])
def test_the_transient_drop_is_the_fewest_whole_periods_covering_16_time_constants(samples_per_period: int,
                                                                                  drop: int) -> None:
    # low is chosen so that 16 time constants are 1 s: a period of 1000 samples of 1 ms covers them
    # exactly (one period, not two); 999 samples fall short by 1 ms, so two are needed; 500 cover
    # exactly half, so two; 499, three.
    low = 2.0 * 16.0 / (np.sqrt(0.5) * 2.0 * np.pi)
    assert settle_s(low) == pytest.approx(1.0, rel=4 * EPS)
    _, d = highpass(low_hz=low, period=T, samples_per_period=samples_per_period)
    assert d == drop


def test_a_short_transient_still_drops_one_period() -> None:
    # 16 time constants at a 200 Hz low edge are 36 ms, far less than a 1 s period: one is dropped.
    assert settle_s(200.0) < 0.04
    assert highpass(low_hz=200.0, period=T, samples_per_period=1000)[1] == 1


# -- the log's length, both sides of each boundary ------------------------------------------------


def test_a_log_of_exactly_two_periods_of_the_low_edge_is_not_called_shorter() -> None:
    # T = 2^-10 s and a 4 Hz low edge: two periods are 0.5 s = 512 samples, exactly in floating point.
    period, low = 2.0**-10, 4.0
    x = np.random.default_rng(0).standard_normal(512)
    with pytest.raises(ConfigError, match=r"^log: the log lasts 0\.499 s, shorter than two periods \(0\.5 s\) of "
                                          r"the band's lowest frequency 4 Hz$") as short:
        estimate_frf(r=x[:511], u=x[:511], z=x[:511], period=period, samples_per_period=64, band_hz=(low, 40.0))
    assert short.value.key == "log"
    # 512 samples pass that check and fail the next, the periods' count (29 transient + 3 needed).
    with pytest.raises(ConfigError, match=r"the log holds 8 excitation periods of 0\.0625 s; at least 32 are needed"):
        estimate_frf(r=x, u=x, z=x, period=period, samples_per_period=64, band_hz=(low, 40.0))


def cosines(lines: np.ndarray, periods: int, seed: int) -> np.ndarray:
    """Unit cosines on the given lines (multiples of 1 / (P T)), random phases, ``periods`` periods: one row each."""
    n = np.arange(periods * P)
    phase = np.random.default_rng(seed).uniform(0.0, 2.0 * np.pi, len(lines))
    return np.cos(2.0 * np.pi * np.outer(lines, n) / P + phase[:, None])


def multisine(lines: np.ndarray, periods: int, seed: int) -> np.ndarray:
    """The sum of :func:`cosines`."""
    return np.sum(cosines(lines, periods, seed), axis=0)


def test_three_averaged_periods_after_the_transient_are_enough_two_are_not() -> None:
    # low = 5 Hz, P T = 0.2 s: 16 time constants are 1.44 s, so 8 periods are dropped.
    assert highpass(low_hz=5.0, period=T, samples_per_period=P)[1] == 8
    r = multisine(np.arange(1, 21), 11, seed=1)
    est = estimate_frf(r=r, u=r, z=2.0 * r, period=T, samples_per_period=P, band_hz=(5.0, 100.0))
    assert est.averages == 3
    assert np.allclose(est.response, 2.0, rtol=1e-12)
    with pytest.raises(ConfigError, match=r"^log: the log holds 10\.5 excitation periods of 0\.2 s; at least 11 are "
                                          r"needed \(8 transient, three averaged\)$") as few:
        n = 2100
        estimate_frf(r=r[:n], u=r[:n], z=r[:n], period=T, samples_per_period=P, band_hz=(5.0, 100.0))
    assert few.value.key == "log"


def test_a_band_without_excitation_names_the_band() -> None:
    r = multisine(np.arange(1, 21), 12, seed=2)  # 5 to 100 Hz
    with pytest.raises(ConfigError, match=r"no power in the band \[150, 300\] Hz") as info:
        estimate_frf(r=r, u=r, z=r, period=T, samples_per_period=P, band_hz=(150.0, 300.0))
    assert info.value.key == "band_hz"


# -- the open loop: closed forms for any r -------------------------------------------------------


@pytest.mark.parametrize("gain", [3.0, -0.7])
def test_open_loop_with_a_random_excitation_gives_the_exact_ratios(gain: float) -> None:
    # A random (not periodic) r: the ratios are exact only if every spectrum averages the same
    # segments. The one high-pass on r and z = g r leaves z_ = g r_ up to the filter's rounding,
    # some eps times its gain's growth over the record, well below 1e-12.
    r = np.random.default_rng(5).standard_normal(20 * P)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a clean log gives no warning (a deprecation is a future error)
        est = estimate_frf(r=r, u=r, z=gain * r, period=T, samples_per_period=P, band_hz=(5.0, 400.0))
    assert len(est.frequency_hz) == 80
    assert est.sensitivity.shape == est.loop_gain.shape == (80,)
    assert est.period == T
    assert est.averages == 20 - 8
    assert np.allclose(est.response, gain, rtol=1e-12, atol=0.0)
    assert np.allclose(est.direct, gain, rtol=1e-12, atol=0.0)
    assert np.allclose(est.sensitivity, 1.0, rtol=0.0, atol=1e-12)
    assert np.allclose(est.loop_gain, 0.0, rtol=0.0, atol=1e-12)
    # |S_rz|^2 / (S_rr S_zz) is 1 by Cauchy-Schwarz with equality; its rounding may exceed 1 by a few
    # eps, and the documented range is [0, 1].
    assert np.all(est.coherence <= 1.0)
    assert np.allclose(est.coherence, 1.0, rtol=0.0, atol=1e-12)


# -- the coherence check's boundary --------------------------------------------------------------


def partly_coherent(lines: int, coherent: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """r on ``lines`` lines from 5 Hz; z carries r's first ``coherent`` lines plus white noise.

    Per line, over n_d = 20 averages: r's cosine has S = 1/2 against the noise's 2 sigma^2 / P = 0.01,
    so the coherent lines reach about 0.98; the others hold noise alone, whose squared coherence
    with r exceeds 0.5 with probability 2^-(n_d - 1) = 2e-6 per line.
    """
    periods = 8 + 20
    c = cosines(np.arange(1, lines + 1), periods, seed)
    r = np.sum(c, axis=0)
    z = np.sum(c[:coherent], axis=0) + np.random.default_rng(seed + 1).standard_normal(periods * P)
    return r, z


@pytest.mark.parametrize("lines, coherent", [(20, 2), (40, 4)])
def test_a_tenth_of_the_lines_coherent_is_enough(lines: int, coherent: int) -> None:
    r, z = partly_coherent(lines, coherent, seed=10)
    est = estimate_frf(r=r, u=r, z=z, period=T, samples_per_period=P, band_hz=(5.0, 5.0 * lines))
    assert len(est.frequency_hz) == lines
    assert np.sum(est.coherence >= 0.5) == coherent  # exactly MIN_COHERENT_FRACTION of them
    assert coherent / lines == MIN_COHERENT_FRACTION


@pytest.mark.parametrize("lines, coherent, percent", [(21, 2, 10), (31, 2, 6)])
def test_fewer_than_a_tenth_is_an_error_that_says_how_many(lines: int, coherent: int, percent: int) -> None:
    # 2 / 21 = 9.5 % and 2 / 31 = 6.45 % of the lines reach 0.5: printed as 10 % and 6 %.
    r, z = partly_coherent(lines, coherent, seed=10)
    message = rf"\[5, {5 * lines}\] Hz \({percent} % of its lines reach it, median"
    with pytest.raises(ConfigError, match=message) as info:
        estimate_frf(r=r, u=r, z=z, period=T, samples_per_period=P, band_hz=(5.0, 5.0 * lines))
    assert info.value.key == "coherence"
    est = estimate_frf(r=r, u=r, z=z, period=T, samples_per_period=P, band_hz=(5.0, 5.0 * lines),
                       check_coherence=False)
    assert np.sum(est.coherence >= 0.5) == coherent
