"""Allan-deviation plot of gyro records (the gyro module's figure).

Takes :class:`~gimbalstab.model.gyro.AllanDeviation` results and returns a
:class:`matplotlib.figure.Figure`; nothing here shows a window.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from matplotlib.figure import Figure

from gimbalstab.model.gyro import AllanDeviation

# Standard IEEE 952 asymptotes: rate white noise (ARW), bias instability, rate random walk.
_SLOPES = {-0.5: "ARW, slope -1/2", 0.0: "bias instability, 0", 0.5: "rate random walk, +1/2"}


def allan_figure(
    curves: Mapping[str, AllanDeviation],
    *,
    units: str = "rad/s",
    scale: float = 1.0,
    reference_slopes: bool = True,
    title: str = "Allan deviation",
) -> Figure:
    """Log-log Allan deviation against averaging time, one line per record.

    Parameters
    ----------
    curves
        Label -> Allan deviation (from :func:`gimbalstab.model.gyro.allan_deviation`).
    units
        Units of the deviation after ``scale``, for the axis label.
    scale
        Factor applied to every deviation (e.g. 180/pi * 3600 for deg/h).
    reference_slopes
        Draw dotted -1/2, 0 and +1/2 guides through the first curve's middle point.
    title
        Axes title.

    Examples
    --------
    >>> import numpy as np
    >>> from gimbalstab.model.gyro import allan_deviation
    >>> ad = allan_deviation(np.random.default_rng(0).standard_normal(4096), sample_period=0.01)
    >>> allan_figure({"white": ad}).axes[0].get_xscale()
    'log'
    """
    fig = Figure(figsize=(7.0, 4.8), layout="constrained")
    ax = fig.subplots()
    for label, ad in curves.items():
        ax.loglog(ad.tau, scale * ad.deviation, marker="o", ms=3, lw=1.2, label=label)
    if reference_slopes and curves:
        first = next(iter(curves.values()))
        i = len(first.tau) // 2
        t0, d0 = first.tau[i], scale * first.deviation[i]
        span = np.array([first.tau[0], first.tau[-1]])
        for slope, label in _SLOPES.items():
            ax.loglog(span, d0 * (span / t0) ** slope, ":", color="0.5", lw=0.9, label=label)
    ax.set(xlabel="averaging time tau (s)", ylabel=f"Allan deviation ({units})", title=title)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    return fig
