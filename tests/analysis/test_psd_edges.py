"""The PSD's integrals on a density whose integrals are known in closed form, the band table,
the comparison's bands, and the record checks from both sides.

On a density linear in f, p(f) = f, linear interpolation and the trapezoid are exact, so
the integral over [a, b] is (b^2 - a^2) / 2 up to rounding: a few eps per term over at most
401 terms, below 1e-13 relative.
"""

from __future__ import annotations

import numpy as np
import pytest

from gimbalstab.analysis.psd import DEFAULT_BANDS_HZ, PSD, band_table, psd_bands, welch_psd
from gimbalstab.errors import GimbalstabError

NYQUIST = 200.0  # Hz
F = np.linspace(0.0, NYQUIST, 401)  # 0.5 Hz apart
RTOL = 1e-12  # 401 terms of a few eps each, with margin


def rising() -> PSD:
    return PSD(frequency_hz=F, density=F.copy(), unit="mV")


def falling() -> PSD:
    return PSD(frequency_hz=F, density=NYQUIST - F, unit="mV")


def test_the_brassboards_bands_cover_zero_to_nyquist_with_the_modes_band() -> None:
    assert psd_bands([166.0], 200.0) == ((0.0, 1.0), (1.0, 5.0), (5.0, 20.0), (20.0, 60.0), (60.0, 120.0),
                                         (120.0, 150.0), (150.0, 182.0), (182.0, 200.0))
    assert DEFAULT_BANDS_HZ == psd_bands([166.0], 200.0)


def test_edges_past_nyquist_are_dropped_and_the_first_band_starts_at_zero() -> None:
    # Nyquist 100 Hz: the 120 Hz edge goes; a mode at 95 Hz keeps 86.8 Hz and loses 104.2 Hz.
    assert psd_bands([], 100.0) == ((0.0, 1.0), (1.0, 5.0), (5.0, 20.0), (20.0, 60.0), (60.0, 100.0))
    low = 95.0 * (1 - 16 / 166)
    bands = psd_bands([95.0], 100.0)
    assert bands[0] == (0.0, 1.0)
    assert bands[-2:] == ((60.0, pytest.approx(low, rel=1e-15)), (pytest.approx(low, rel=1e-15), 100.0))


@pytest.mark.parametrize("low, high", [(0.0, 200.0), (0.0, 0.5), (199.5, 200.0), (0.25, 0.75), (3.3, 187.1),
                                       (150.0, 182.0)])
def test_band_mean_square_of_a_linear_density_is_its_integral(low: float, high: float) -> None:
    # The first and the last 0.5 Hz interval included: (0, 0.5) holds 1/8, (199.5, 200) 99.875.
    assert rising().band_mean_square(low, high) == pytest.approx((high**2 - low**2) / 2.0, rel=RTOL)


def test_band_mean_square_clamps_to_the_psds_range_and_is_zero_outside_it() -> None:
    p = rising()
    assert p.band_mean_square(-10.0, 1e3) == pytest.approx(NYQUIST**2 / 2.0, rel=RTOL)
    assert p.band_mean_square(0.0, NYQUIST) == pytest.approx(p.mean_square, rel=RTOL)
    assert p.band_mean_square(250.0, 300.0) == 0.0  # above Nyquist
    assert p.band_mean_square(5.0, 1.0) == 0.0  # an empty band
    assert p.band_mean_square(7.0, 7.0) == 0.0


def test_cumulative_rms_squared_is_the_integral_from_zero() -> None:
    c = rising().cumulative_rms()
    assert c.shape == F.shape
    assert c[0] == 0.0  # nothing below the first line
    assert np.allclose(c**2, F**2 / 2.0, rtol=RTOL, atol=0.0)
    assert c[-1] == pytest.approx(rising().rms, rel=RTOL)


def test_band_table_gives_each_bands_mean_squares_and_the_lowest() -> None:
    # p = f and p = 200 - f: the rising one is lower below 100 Hz, the falling one above.
    psds = {"lqg": rising(), "pi_notch": falling()}
    rows = band_table(psds, [(0.0, 1.0), (60.0, 120.0), (150.0, 182.0)])
    assert [row["band_hz"] for row in rows] == [[0.0, 1.0], [60.0, 120.0], [150.0, 182.0]]
    assert [row["lowest"] for row in rows] == ["lqg", "lqg", "pi_notch"]
    for row in rows:
        lo, hi = row["band_hz"]
        up = (hi**2 - lo**2) / 2.0
        assert row["mean_square"] == {"lqg": pytest.approx(up, rel=RTOL),
                                      "pi_notch": pytest.approx(NYQUIST * (hi - lo) - up, rel=RTOL)}
        assert set(row) == {"band_hz", "mean_square", "lowest"}


def test_band_table_defaults_to_the_brassboards_bands() -> None:
    rows = band_table({"lqg": rising(), "pi_notch": falling()})
    assert [tuple(row["band_hz"]) for row in rows] == list(DEFAULT_BANDS_HZ)
    assert [row["lowest"] for row in rows] == ["lqg"] * 5 + ["pi_notch"] * 3  # below 120 Hz, above


# -- welch_psd's record checks -------------------------------------------------------------------


def test_sixteen_samples_are_enough_fifteen_are_not() -> None:
    x = np.cos(np.arange(16))
    p = welch_psd(x, period=1e-3, unit="V")
    assert p.frequency_hz.shape == (9,)  # one segment of 16 samples
    short = r"^a PSD needs a 1-D record of at least 16 samples, found shape \(15,\)$"
    with pytest.raises(GimbalstabError, match=short):
        welch_psd(x[:15], period=1e-3, unit="V")


def test_a_two_dimensional_record_is_refused_however_long() -> None:
    message = r"^a PSD needs a 1-D record of at least 16 samples, found shape \(100, 2\)$"
    with pytest.raises(GimbalstabError, match=message):
        welch_psd(np.ones((100, 2)), period=1e-3, unit="V")


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_a_diverged_record_is_a_named_error(bad: float) -> None:
    x = np.ones(64)
    x[40] = bad
    with pytest.raises(GimbalstabError) as info:
        welch_psd(x, period=1e-3, unit="V")
    assert str(info.value) == "a PSD needs a finite record (did the run diverge?)"


def test_the_mean_is_removed_and_the_unit_kept() -> None:
    # A sine on a segment's line plus an offset of 5 V: each segment's mean is the offset (the sine
    # has whole cycles), so the PSD is the sine's alone, A^2 / 2 in all (exact, as in test_psd.py;
    # the offset adds rounding of eps times 5 / 3 relative).
    n, segment = 16 * 1024, 1024
    x = 5.0 + 3.0 * np.sin(2 * np.pi * 37 * np.arange(n) / segment + 0.3)
    p = welch_psd(x, period=1e-3, unit="mV", scale=1e3)
    assert p.unit == "mV"
    assert p.mean_square == pytest.approx((3e3) ** 2 / 2.0, rel=1e-12)
    assert p.density[0] < 1e-20 * p.density.max()


def test_a_float32_record_is_analysed_in_double_precision() -> None:
    # float32 to float64 is exact, so the PSD is that of the same numbers in double, bit for bit.
    x32 = np.random.default_rng(4).standard_normal(4096).astype(np.float32)
    p32 = welch_psd(x32, period=1e-3, unit="V", scale=1e3)
    p64 = welch_psd(x32.astype(np.float64), period=1e-3, unit="V", scale=1e3)
    assert p32.density.dtype == np.float64
    assert np.array_equal(p32.density, p64.density)
