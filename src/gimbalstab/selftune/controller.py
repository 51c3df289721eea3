"""The self-tuning LQG: certainty-equivalence gains from the schedule, under the supervisor.

Each sample (docs/selftune.md):

1. the estimator's bank takes z_k, cmd_k and the applied u_{k-1}, and updates the estimate;
2. the scheduled LQG, at the frequency the supervisor chose last sample, and the robust
   fallback LQG both run eqs. (10), (11), (16) on z_k and cmd_k;
3. the supervisor rate-limits the estimate and decides which of the two acts;
4. the acting one's u_k is applied, and both predict with it next sample, so a switch is
   bumpless (each is a filter of the plant driven by the applied control).

Every gain used is one of the schedule's designs or a linear interpolation of two
neighbours, and the fallback is fixed: nothing is designed online.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gimbalstab.controllers.lqg import PaperLQG
from gimbalstab.design.lqg import LQGDesign
from gimbalstab.errors import ConfigError
from gimbalstab.selftune.estimator import ModeFrequencyEstimator
from gimbalstab.selftune.schedule import GainSchedule
from gimbalstab.selftune.spec import SelfTuneSpec
from gimbalstab.selftune.supervisor import SCHEDULED, Supervisor, Switch

Array = np.ndarray


@dataclass(frozen=True)
class SelfTuneTrace:
    """What the self-tuning LQG did at every sample since its reset.

    Attributes
    ----------
    time
        t_k, s, shape (N,).
    estimate_hz
        The estimator's raw estimate, Hz.
    spread_hz
        Its spread, Hz (inf while the likelihoods are flat).
    scheduled_hz
        The clamped, rate-limited frequency the scheduled LQG used at t_k, Hz.
    scheduled
        True where the scheduled LQG acted, False where the fallback did.
    innovation_ratio
        The watchdog's innovation power over its design value.
    switches
        The supervisor's log.
    """

    time: Array
    estimate_hz: Array
    spread_hz: Array
    scheduled_hz: Array
    scheduled: Array
    innovation_ratio: Array
    switches: tuple[Switch, ...]


class SelfTuningLQG:
    """The Controller of the self-tuning LQG: ``reset()``, ``step(z, cmd) -> u``, ``period``, ``friction_estimate``.

    Parameters
    ----------
    schedule
        The gain schedule (:func:`~gimbalstab.selftune.schedule.design_schedule`).
    fallback
        The robust fixed LQG (:func:`~gimbalstab.selftune.build.fallback_design`).
    spec
        Forgetting factor and supervisor limits.

    Attributes
    ----------
    switches
        The supervisor's log since the last reset (also in :meth:`trace`).
    """

    def __init__(self, schedule: GainSchedule, fallback: LQGDesign, spec: SelfTuneSpec) -> None:
        period = schedule.designs[0].plant.period
        if abs(fallback.plant.period - period) > 1e-12 * period:
            raise ConfigError(f"the fallback's period {fallback.plant.period} s differs from the schedule's {period} s",
                              key="selftune.fallback")
        self.period = period
        self.schedule = schedule
        self.estimator = ModeFrequencyEstimator(schedule, forgetting_factor=spec.forgetting_factor,
                                                change_forgetting_factor=spec.change_forgetting_factor,
                                                change_threshold=spec.change_threshold)
        self.supervisor = Supervisor(spec.supervisor, schedule=schedule, period=period)
        self.scheduled_lqg = PaperLQG(schedule.design_at(schedule.nominal_hz))
        self.fallback_lqg = PaperLQG(fallback)
        self.reset()

    def reset(self) -> None:
        """Every part back to its initial state: the fallback acts, the schedule at the nominal."""
        self.estimator.reset()
        self.supervisor.reset()
        self.scheduled_lqg.reset()
        self.fallback_lqg.reset()
        self.u = 0.0
        self.acting = self.fallback_lqg
        self._log: list[tuple[float, float, float, bool, float]] = []

    @property
    def switches(self) -> list[Switch]:
        return self.supervisor.switches

    @property
    def friction_estimate(self) -> float:
        """T_f hat of the acting LQG, in-oz."""
        return self.acting.friction_estimate

    def step(self, z: float, cmd: float) -> float:
        """One sample: see the module."""
        est, sup = self.estimator, self.supervisor
        est.step(z, cmd, self.u)
        f = sup.frequency_hz
        self.scheduled_lqg.design = self.schedule.design_at(f)
        u_scheduled = self.scheduled_lqg.step(z, cmd)
        u_fallback = self.fallback_lqg.step(z, cmd)
        mode = sup.update(estimate_hz=est.estimate_hz, spread_hz=est.spread_hz, excitation=est.excitation,
                          innovation=self.scheduled_lqg.innovation, reference_innovation=est.best_innovation)
        self.acting = self.scheduled_lqg if mode == SCHEDULED else self.fallback_lqg
        self.u = u_scheduled if mode == SCHEDULED else u_fallback
        self.scheduled_lqg.u = self.fallback_lqg.u = self.u  # both predict with the applied control
        self._log.append((est.estimate_hz, est.spread_hz, f, mode == SCHEDULED, sup.innovation_ratio))
        return self.u

    def trace(self) -> SelfTuneTrace:
        """The per-sample record since the last reset."""
        a = np.array(self._log, dtype=float).reshape(-1, 5)
        return SelfTuneTrace(time=np.arange(len(a)) * self.period, estimate_hz=a[:, 0], spread_hz=a[:, 1],
                             scheduled_hz=a[:, 2], scheduled=a[:, 3] > 0.5, innovation_ratio=a[:, 4],
                             switches=tuple(self.switches))
