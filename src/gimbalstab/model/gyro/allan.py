"""Overlapping Allan deviation of a rate record."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gimbalstab.errors import ConfigError

Array = np.ndarray


@dataclass(frozen=True, eq=False)
class AllanDeviation:
    """Allan deviation against averaging time.

    Attributes
    ----------
    tau
        Averaging times m T, s, shape (k,).
    deviation
        Overlapping Allan deviation, in the record's units (rad/s for a rate), shape (k,).
    count
        Number of overlapping second differences behind each value, shape (k,).
    """

    tau: Array
    deviation: Array
    count: Array

    def slope(self, *, tau_min: float, tau_max: float) -> float:
        """Least-squares slope of log deviation against log tau over [tau_min, tau_max]."""
        sel = (self.tau >= tau_min) & (self.tau <= tau_max)
        if sel.sum() < 2:
            raise ConfigError(f"need at least 2 averaging times in [{tau_min}, {tau_max}] s, found {sel.sum()}")
        return float(np.polyfit(np.log(self.tau[sel]), np.log(self.deviation[sel]), 1)[0])


def allan_deviation(rate: Array, *, sample_period: float, cluster_sizes: Array | None = None) -> AllanDeviation:
    """Overlapping Allan deviation of a rate record sampled every ``sample_period`` s.

    With the integrated angle theta_j = T sum_{i<j} rate_i (j = 0..N) and tau = m T,

        sigma^2(tau) = sum_{j=0}^{N-2m} (theta_{j+2m} - 2 theta_{j+m} + theta_j)^2 / (2 tau^2 (N - 2m + 1)).

    Parameters
    ----------
    rate
        The record, shape (N,), in any units (rad/s for a gyro).
    sample_period
        T, s.
    cluster_sizes
        The m to evaluate, each in 1..(N-1)//2; default octaves 1, 2, 4, ...

    Examples
    --------
    >>> import numpy as np
    >>> ad = allan_deviation(np.arange(64.0), sample_period=1.0)  # a rate ramp of slope 1: sigma = tau / sqrt(2)
    >>> np.allclose(ad.deviation, ad.tau / np.sqrt(2))
    True
    """
    y = np.asarray(rate, dtype=float)
    if y.ndim != 1 or len(y) < 3:
        raise ConfigError(f"rate must be 1-D with at least 3 samples, found shape {y.shape}", key="rate")
    N = len(y)
    m_max = (N - 1) // 2
    if cluster_sizes is None:
        m = 2 ** np.arange(int(np.floor(np.log2(m_max))) + 1)
    else:
        m = np.unique(np.asarray(cluster_sizes, dtype=int))
        if m.size == 0 or m[0] < 1 or m[-1] > m_max:
            raise ConfigError(f"cluster sizes must lie in 1..{m_max}, found {m.tolist()}", key="cluster_sizes")
    theta = np.concatenate([[0.0], np.cumsum(y)]) * sample_period
    dev = np.empty(len(m))
    count = np.empty(len(m), dtype=int)
    for i, mi in enumerate(m):
        d = theta[2 * mi :] - 2.0 * theta[mi:-mi] + theta[: -2 * mi]
        tau = mi * sample_period
        dev[i] = np.sqrt(np.mean(d * d) / (2.0 * tau * tau))
        count[i] = len(d)
    return AllanDeviation(tau=m * sample_period, deviation=dev, count=count)
