"""The display reduction keeps every extreme that plain decimation would lose."""

from __future__ import annotations

import numpy as np
import pytest

from gimbalstab.errors import GimbalstabError
from gimbalstab.report.envelope import minmax_envelope

PERIOD = 2.5e-3  # s, the brassboard's sample period


def test_single_sample_10_mrad_s_spike_survives():
    t = np.arange(8000) * PERIOD  # the 20 s reproduction
    y = 1e-4 * np.sin(2 * np.pi * 3.0 * t)  # a 0.1 mrad/s background
    y[5003] = 10e-3  # one sample at 10 mrad/s
    tr, yr = minmax_envelope(t, y, bins=1000)
    assert len(yr) <= 2000
    assert yr.max() == 10e-3 and tr[np.argmax(yr)] == t[5003]
    # Plain decimation to the same count loses it: this is what the envelope is for.
    assert y[::4].max() < 1e-3


def test_negative_spike_and_order_within_bins():
    t = np.arange(1000) * PERIOD
    y = np.zeros(1000)
    y[10], y[12] = -7e-3, 3e-3  # one bin (samples 0..19 at 50 bins), min before max
    tr, yr = minmax_envelope(t, y, bins=50)
    assert yr.min() == -7e-3 and yr.max() == 3e-3
    assert np.all(np.diff(tr) > 0)  # still a function of time
    i_min, i_max = int(np.argmin(yr)), int(np.argmax(yr))
    assert i_min < i_max and tr[i_min] == t[10] and tr[i_max] == t[12]


def test_every_bin_extreme_is_kept():
    rng = np.random.default_rng(0)
    y = rng.standard_normal(10_000)
    x = np.arange(10_000, dtype=float)
    _, yr = minmax_envelope(x, y, bins=100)
    edges = np.linspace(0, 10_000, 101).astype(int)
    for a, e in zip(edges[:-1], edges[1:]):
        assert y[a:e].max() in yr and y[a:e].min() in yr


def test_short_trace_is_returned_unchanged_and_nan_is_not_chosen():
    x, y = np.arange(10.0), np.arange(10.0) ** 2
    xr, yr = minmax_envelope(x, y, bins=5)
    np.testing.assert_array_equal(xr, x)
    np.testing.assert_array_equal(yr, y)
    y = np.ones(100)
    y[3] = np.nan
    _, yr = minmax_envelope(np.arange(100.0), y, bins=10)
    assert np.all(np.isfinite(yr))


@pytest.mark.parametrize(
    ("x", "y", "bins", "match"),
    [
        (np.arange(5.0), np.arange(4.0), 2, r"one shape"),
        (np.arange(5.0), np.arange(5.0), 0, r"bins must be >= 1"),
    ],
)
def test_bad_arguments_name_themselves(x, y, bins, match):
    with pytest.raises(GimbalstabError, match=match):
        minmax_envelope(x, y, bins=bins)
