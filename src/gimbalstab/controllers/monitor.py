"""The innovation monitor: a chi-square gate on the normalized Kalman innovation.

On the design's model, the innovation of the current-form Kalman filter (eq. 10),
``nu_k = z_k - C x_bar_k - 10 cmd_k``, is white with variance ``S = C P C' + R_d``
(P the prior covariance). The monitor sums the normalized squares over a sliding
window of W samples::

    d_k = nu_k^2 / (m S)                   m: variance_margin
    q_k = d_{k-W+1} + ... + d_k            ~ chi-square(W) on innovations of variance m S
    violation  <=>  not (q_k <= chi2.isf(false_alarm, W))

A violation raises ``FAULT_INNOVATION`` and is counted; after ``reset_after``
consecutive violations the estimator's states are set to zero and the window is cleared.
The margin m is there because the brassboard's nominal innovation is not the design's:
the Coulomb friction's reversals are steps that the filter's random-walk friction model
follows only over many samples, so the nominal innovation variance is about 4 S, in
bursts of up to about 90 S (docs/testing.md gives the measured false-alarm rate).

:class:`~gimbalstab.controllers.FixedGainController` runs the monitor, and the generated
C (:mod:`gimbalstab.codegen`) runs it operation for operation.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.stats import chi2

from gimbalstab.design.lqg import LQGDesign
from gimbalstab.errors import ConfigError
from gimbalstab.params_library import MAX_MONITOR_WINDOW, MonitorParams

FAULT_INNOVATION = 4  # the windowed normalized innovation passed the gate; see the module

Array = np.ndarray


@dataclass(frozen=True, kw_only=True)
class InnovationMonitor:
    """A chi-square gate on the innovation ``nu = H_c x_c + H_d [z, cmd]`` of a fixed-gain form.

    Attributes
    ----------
    H_c, H_d
        The innovation row on the form's state (n,) and on ``[z, cmd]`` (2,), evaluated
        with the state before its update, V per state unit and V/V.
    variance
        S = C P C' + R_d, the design's innovation variance, V^2.
    weight
        1 / (variance_margin S), 1/V^2: d_k = nu_k^2 weight.
    window
        W, samples in the sliding sum.
    false_alarm
        The gate's tail probability.
    threshold
        The gate on q_k: chi2.isf(false_alarm, W).
    reset_after
        Consecutive violations after which the estimator is re-initialised.
    estimator_order
        The leading states of x_c that are the estimator's, zeroed on re-initialisation
        (a delayed design's last state, u_{k-1}, was applied and is kept).
    """

    H_c: Array
    H_d: Array
    variance: float
    weight: float
    window: int
    false_alarm: float
    threshold: float
    reset_after: int
    estimator_order: int

    def __post_init__(self) -> None:
        for name in ("H_c", "H_d"):  # real and read-only, whatever sequence they came as
            row = np.array(getattr(self, name), dtype=float)
            row.flags.writeable = False
            object.__setattr__(self, name, row)
        if not (np.ndim(self.H_c) == 1 and np.shape(self.H_d) == (2,)):
            raise ConfigError(f"must have shapes (n,) and (2,), found {np.shape(self.H_c)}, {np.shape(self.H_d)}", key="H_c, H_d")
        if not 0 <= self.estimator_order <= len(self.H_c):
            raise ConfigError(f"must lie in [0, {len(self.H_c)}], found {self.estimator_order}", key="estimator_order")
        if not np.all(np.isfinite(self.H_c)) or not np.all(np.isfinite(self.H_d)):
            raise ConfigError("must hold finite numbers only", key="H_c, H_d")
        for name in ("variance", "weight", "threshold"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise ConfigError(f"must be a finite number > 0, found {value!r}", key=name)
        if not 0.0 < self.false_alarm < 0.5:  # MonitorParams' bounds, which the config's [monitor] met
            raise ConfigError(f"must be a probability in (0, 0.5), found {self.false_alarm!r}", key="false_alarm")
        for name, top in (("window", MAX_MONITOR_WINDOW), ("reset_after", 10**9)):
            if not 1 <= getattr(self, name) <= top:
                raise ConfigError(f"must be a whole number of samples in [1, {top}], found {getattr(self, name)!r}", key=name)

    def check_form(self, order: int) -> None:
        """Refuse a monitor whose innovation row does not fit a form of ``order`` states."""
        if len(self.H_c) != order:
            raise ConfigError(f"has {len(self.H_c)} entries, the controller {order} states", key="monitor.H_c")


def lqg_innovation_monitor(design: LQGDesign, settings: MonitorParams) -> InnovationMonitor:
    """The monitor of an LQG design's fixed-gain form (:func:`gimbalstab.design.lqg_fixed_gain`).

    Its state x_c is the prior x_bar (with u_{k-1} appended when delayed), so
    ``nu = [-C, 0] x_c + [1, -10] [z, cmd]``.

    Examples
    --------
    >>> from gimbalstab.config import load_scenario
    >>> from gimbalstab.design import design_scenario
    >>> import warnings; warnings.simplefilter("ignore")
    >>> s = load_scenario()
    >>> m = lqg_innovation_monitor(design_scenario(s), s.monitor)
    >>> m.window, round(m.threshold, 2)
    (20, 65.42)
    """
    p = design.plant
    n = p.Ad.shape[0]
    m = n + 1 if p.delayed else n
    S = float(p.C @ design.P @ p.C + p.Rd)  # innovation covariance C P C' + R_d
    H_c = np.append(-p.C, 0.0)[:m].copy()
    return InnovationMonitor(
        H_c=H_c,
        H_d=np.array([1.0, -design.error_gain]),
        variance=S,
        weight=1.0 / (settings.variance_margin * S),
        window=settings.window,
        false_alarm=settings.false_alarm,
        threshold=float(chi2.isf(settings.false_alarm, settings.window)),
        reset_after=settings.reset_after,
        estimator_order=n,
    )


class MonitorState:
    """The running part of an :class:`InnovationMonitor`: the window, the run of violations, the counts.

    Attributes
    ----------
    n_violations
        Samples that passed the gate since construction (kept by :meth:`reset`).
    n_reinits
        Re-initialisations of the estimator since construction (kept by :meth:`reset`).
    """

    def __init__(self, monitor: InnovationMonitor) -> None:
        self.monitor = monitor
        self.n_violations = 0
        self.n_reinits = 0
        self.reset()

    def reset(self) -> None:
        """Clear the window and the run of consecutive violations."""
        self.window = [0.0] * self.monitor.window
        self.head = 0
        self.run = 0
        self.statistic = 0.0

    def observe(self, nu: float) -> bool:
        """Add one innovation (V); return whether this sample passed the gate.

        The sum runs over the window's slots in storage order, left to right, as the C does
        (Python's ``sum`` of floats is compensated since 3.12, so it is not used here).
        """
        m = self.monitor
        self.window[self.head] = nu * nu * m.weight
        self.head = (self.head + 1) % m.window
        q = 0.0
        for d in self.window:
            q += d
        self.statistic = q
        if q <= m.threshold:  # a NaN is a violation
            self.run = 0
            return False
        self.n_violations += 1
        self.run += 1
        return True

    def reinit_due(self) -> bool:
        """Whether the run of violations has reached ``reset_after``; if so, count it and start over."""
        if self.run < self.monitor.reset_after:
            return False
        self.n_reinits += 1
        self.reset()
        return True
