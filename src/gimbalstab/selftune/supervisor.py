"""The supervisor: clamp and rate-limit the estimate, and fall back to a robust LQG when it is not trusted.

Each sample it takes the estimator's raw estimate, its spread and the excitation, and the
scheduled LQG's innovation, and returns the frequency to schedule and which controller acts:

* the raw estimate is clamped to the schedule's range, and the scheduled frequency moves
  towards it by at most ``rate_limit * T`` per sample;
* the watchdog distrusts the estimate when its spread exceeds ``spread_limit``, the
  excitation falls below ``min_excitation``, the raw estimate lies at an end of the range
  (the plant may be outside it), or the scheduled LQG's innovation power exceeds
  ``innovation_limit`` times that of the bank's most likely filter (both forgotten over
  ``return_time``: a friction reversal, which every model misses alike, cancels out, a
  scheduled model that has fallen behind the plant does not); the fallback then acts at once;
* the scheduled LQG acts (again) once every check, and the rate limiter having caught up
  within ``settle_tolerance``, has held for ``return_time``. It starts in the fallback.

Every switch is logged as a :class:`Switch`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from gimbalstab.selftune.schedule import GainSchedule
from gimbalstab.selftune.spec import SupervisorSpec

SCHEDULED = "scheduled"
FALLBACK = "fallback"


@dataclass(frozen=True)
class Switch:
    """One change of the acting controller.

    Attributes
    ----------
    time
        t_k of the first sample under the new controller, s.
    to
        ``"scheduled"`` or ``"fallback"``.
    reason
        Which check failed (to the fallback), or ``"trusted"`` (to the scheduled LQG).
    frequency_hz
        The scheduled frequency at the switch, Hz.
    """

    time: float
    to: str
    reason: str
    frequency_hz: float

    def to_dict(self) -> dict[str, object]:
        return {"time": self.time, "to": self.to, "reason": self.reason, "frequency_hz": self.frequency_hz}


class Supervisor:
    """See the module. ``period`` is the sample period T, s."""

    def __init__(self, spec: SupervisorSpec, *, schedule: GainSchedule, period: float) -> None:
        self.spec = spec
        self.schedule = schedule
        self.period = period
        self.step_limit = spec.rate_limit * period  # Hz per sample
        self.lam = math.exp(-period / spec.return_time)  # the innovation watchdog's memory
        self.return_threshold = spec.return_time - 1e-12  # s: trusted_for reaches return_time despite rounding
        self.reset()

    def reset(self) -> None:
        """Back to the fallback, scheduled at the nominal frequency, with an empty log."""
        self.mode = FALLBACK
        self.frequency_hz = self.schedule.clamp(self.schedule.nominal_hz)
        self.innovation_ratio = 1.0
        self._power = 0.0  # forgotten scheduled innovation power, V^2
        self._reference = 0.0  # forgotten innovation power of the bank's best filter, V^2
        self.trusted_for = 0.0
        self.k = 0
        self.switches: list[Switch] = []

    def distrust(self, *, estimate_hz: float, spread_hz: float, excitation: float) -> str:
        """The first failed check, or '' when the estimate and the scheduled LQG are trusted."""
        s = self.spec
        lo, hi = self.schedule.range_hz
        if not self.innovation_ratio <= s.innovation_limit:
            return f"innovation {self.innovation_ratio:.3g} x the best model's"
        if not lo < estimate_hz < hi:
            return f"estimate {estimate_hz:.4g} Hz at the end of the range"
        if not spread_hz <= s.spread_limit:
            return f"spread {spread_hz:.3g} Hz"
        if not excitation >= s.min_excitation:
            return f"excitation {excitation:.3g} V^2"
        return ""

    def update(self, *, estimate_hz: float, spread_hz: float, excitation: float,
               innovation: float, reference_innovation: float) -> str:
        """One sample's decision: returns the acting controller; :attr:`frequency_hz` is the one to schedule next.

        ``innovation`` (V) is the scheduled LQG's this sample, ``reference_innovation`` (V) that of
        the estimator's most likely filter.
        """
        lam = self.lam
        self._power = lam * self._power + (1.0 - lam) * innovation ** 2
        self._reference = lam * self._reference + (1.0 - lam) * reference_innovation ** 2
        self.innovation_ratio = self._power / self._reference if self._reference > 0.0 else 1.0
        target = self.schedule.clamp(estimate_hz)
        self.frequency_hz += min(max(target - self.frequency_hz, -self.step_limit), self.step_limit)
        reason = self.distrust(estimate_hz=estimate_hz, spread_hz=spread_hz, excitation=excitation)
        time = self.k * self.period
        self.k += 1
        if self.mode == SCHEDULED:
            if reason:
                self._switch(FALLBACK, reason, time)
            return self.mode
        settled = abs(target - self.frequency_hz) <= self.spec.settle_tolerance
        self.trusted_for = self.trusted_for + self.period if not reason and settled else 0.0
        if self.trusted_for >= self.return_threshold:
            self._switch(SCHEDULED, "trusted", time)
        return self.mode

    def _switch(self, to: str, reason: str, time: float) -> None:
        self.mode = to
        self.trusted_for = 0.0
        self.switches.append(Switch(time=time, to=to, reason=reason, frequency_hz=self.frequency_hz))
