"""Reduce a long trace for display without losing its extremes: a min/max envelope per bin.

Plain decimation (every n-th sample) drops a one-sample spike with probability 1 - 1/n; a
plot of the decimated trace then shows a loop quieter than it was. Keeping, in each pixel
bin, the samples where the trace is lowest and highest draws the same outline the full
trace would at that width. The full-resolution data stay in the CSV files.
"""

from __future__ import annotations

import numpy as np

from gimbalstab.errors import GimbalstabError

Array = np.ndarray


def minmax_envelope(x: Array, y: Array, *, bins: int) -> tuple[Array, Array]:
    """The samples at the minimum and the maximum of ``y`` in each of ``bins`` equal-count bins.

    Within a bin the two samples are kept in their order in ``x``, so the reduced trace is
    still a function of ``x`` and a line through it passes through every extreme. A trace of
    at most ``2 * bins`` samples is returned unchanged (as copies).

    Parameters
    ----------
    x
        Abscissae, shape (N,), non-decreasing (e.g. time, s).
    y
        Ordinates, shape (N,), any unit; NaN samples are never chosen while a bin has a finite one.
    bins
        Number of bins, about the plot's width in pixels; at least 1.

    Returns
    -------
    x_reduced, y_reduced
        Shape (M,) each, M <= 2 * bins, a subsequence of the input samples.

    Examples
    --------
    >>> import numpy as np
    >>> t = np.arange(10_000) * 2.5e-3
    >>> y = np.zeros_like(t)
    >>> y[4321] = 10e-3  # one sample, 10 mrad/s
    >>> tr, yr = minmax_envelope(t, y, bins=500)
    >>> len(yr) <= 1000, float(yr.max()), float(tr[yr.argmax()]) == float(t[4321])
    (True, 0.01, True)
    """
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    if x.ndim != 1 or x.shape != y.shape:
        raise GimbalstabError(f"minmax_envelope: x and y must have one shape (N,), found {x.shape} and {y.shape}")
    if bins < 1:
        raise GimbalstabError(f"minmax_envelope: bins must be >= 1, found {bins}")
    n = len(y)
    if n <= 2 * bins:
        return x.copy(), y.copy()
    edges = np.linspace(0, n, bins + 1).astype(np.int64)  # bin b holds samples [edges[b], edges[b + 1])
    finite = np.isfinite(y)
    low = np.where(finite, y, np.inf)
    high = np.where(finite, y, -np.inf)
    keep = np.empty(2 * bins, dtype=np.int64)
    for b in range(bins):
        a, e = edges[b], edges[b + 1]
        i_min = a + int(np.argmin(low[a:e]))
        i_max = a + int(np.argmax(high[a:e]))
        keep[2 * b], keep[2 * b + 1] = min(i_min, i_max), max(i_min, i_max)
    keep = np.unique(keep)  # sorted; a flat bin keeps one sample
    return x[keep], y[keep]
