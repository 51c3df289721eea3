"""What a fault does to a run: the peak LOS rate during it, and the recovery time after it (docs/faults.md)."""

from __future__ import annotations

import numpy as np

from gimbalstab.analysis.metrics import window_rms
from gimbalstab.model.faults import Fault
from gimbalstab.sim.results import SimResult

RECOVERY_FRACTION = 0.25  # the tolerance, as a fraction of the fault-free run's LOS rms
RECOVERY_HOLD = 0.5  # s: the faulted run must stay within the tolerance this long, to the end of the run


def peak_during(result: SimResult, fault: Fault) -> float:
    """max |LOS rate| over the samples of the fault's window, rad/s (NaN once the run diverged)."""
    k = fault.samples(result.meta["period"])
    window = result.los_rate[k.start : k.stop]
    return float(np.max(np.abs(window))) if np.all(np.isfinite(window)) else float("nan")


def recovery_tolerance(nominal: SimResult, *, discard: float) -> float:
    """:data:`RECOVERY_FRACTION` times the fault-free run's LOS rms after ``discard`` s, rad/s."""
    return RECOVERY_FRACTION * window_rms(nominal.los_rate, nominal, discard)


def recovery_time(
    los_rate: np.ndarray, nominal_los_rate: np.ndarray, *, end: int, period: float, tolerance: float
) -> float | None:
    """Time from sample ``end`` (the first after the fault) until the run rejoins the fault-free run for good, s.

    The run has rejoined at t_r when ``|los_rate - nominal_los_rate| <= tolerance`` from
    t_r to the last sample, and at least :data:`RECOVERY_HOLD` s remain after t_r; None if
    it never does (a NaN, from a diverged run, counts as outside).

    Examples
    --------
    >>> import numpy as np
    >>> t = np.arange(400) * 0.005
    >>> nominal = np.zeros(400); faulted = np.where(t >= 0.5, np.exp(-(t - 0.5) / 0.1), 0.0)
    >>> round(recovery_time(faulted, nominal, end=100, period=0.005, tolerance=np.exp(-3.02)), 3)  # 3.02 time constants, to the next sample
    0.305
    """
    off = ~(np.abs(los_rate[end:] - nominal_los_rate[end:]) <= tolerance)
    last = int(np.nonzero(off)[0][-1]) + 1 if np.any(off) else 0
    if (len(off) - last) * period < RECOVERY_HOLD - 1e-12:
        return None
    return last * period
