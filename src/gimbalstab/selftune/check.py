"""The stability check of the interpolated gain schedule, which sets how fine its grid must be.

At the grid points and at ``check_points`` interior points f of every interval, the
interpolated design (:meth:`GainSchedule.design_at`) is closed on the truth plant, frictionless
and in its linear region, and must

1. be stable, with a spectral radius below ``max_spectral_radius``, on the truth at f and at
   f +- ``check_tolerance_hz`` (the estimate's error the loop must survive), truths kept in
   the range;
2. lose at most ``max_rms_loss`` of LOS-rate rms against the LQG designed exactly at f, both
   driven by the gyro noise alone (v_k of variance R/T at z; a stationary Lyapunov solution).
   This is the part that a coarse grid fails: interpolating two designs far apart detunes the
   mode-band gains long before it destabilises the loop (docs/selftune.md).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from gimbalstab.analysis.loop import Loop, fixed_gain_loop
from gimbalstab.design.fixed_gain import FixedGainForm
from gimbalstab.errors import ConfigError
from gimbalstab.params import Scenario
from gimbalstab.selftune.schedule import GainSchedule, design_at_frequency, with_mode_frequency

Array = np.ndarray


def gyro_noise_los_rms(loop: Loop, *, noise_variance: float) -> float:
    """Stationary LOS-rate rms (rad/s) of a stable loop driven by white noise of ``noise_variance`` (V^2) on z.

    With u = C_c x_c + D_c (C_p x + v), the noise enters the plant through B_p D_c and the
    controller through B_c; the LOS rate is the plant's state 0 (the model's ``los_rate``).
    """
    P, K = loop.plant, loop.controller
    M = loop.closed_loop_matrix()
    b = np.concatenate([P.B[:, 0] * float(K.D[0, 0]), K.B[:, 0]])
    X = scipy.linalg.solve_discrete_lyapunov(M, noise_variance * np.outer(b, b))  # X = M X M^T + b R b^T
    return float(np.sqrt(max(X[0, 0], 0.0)))


@dataclass(frozen=True)
class ScheduleCheck:
    """The stability check's figures at every checked frequency.

    Attributes
    ----------
    frequency_hz
        The checked frequencies, Hz: the grid points and the interior points, increasing.
    spectral_radius
        Largest closed-loop |pole| of the interpolated design over the truths f, f +- tolerance.
    rms_loss
        Its gyro-noise LOS-rate rms over that of the design exactly at f, less 1.
    """

    frequency_hz: Array
    spectral_radius: Array
    rms_loss: Array

    @property
    def worst_radius(self) -> float:
        return float(np.max(self.spectral_radius))

    @property
    def worst_rms_loss(self) -> float:
        return float(np.max(self.rms_loss))

    def to_dict(self) -> dict[str, object]:
        return {"frequency_hz": self.frequency_hz.tolist(), "spectral_radius": self.spectral_radius.tolist(),
                "rms_loss": self.rms_loss.tolist(), "worst_radius": self.worst_radius,
                "worst_rms_loss": self.worst_rms_loss}


def _radius(scenario: Scenario, schedule: GainSchedule, form: FixedGainForm, f: float, tolerance: float) -> float:
    lo, hi = schedule.range_hz
    truths = sorted({min(max(f + e, lo), hi) for e in (-tolerance, 0.0, tolerance)})
    return max(fixed_gain_loop(with_mode_frequency(scenario, mode=schedule.mode, frequency_hz=t), form)
               .spectral_radius() for t in truths)


def check_schedule(schedule: GainSchedule, scenario: Scenario, *, check_points: int, max_spectral_radius: float,
                   check_tolerance_hz: float, max_rms_loss: float) -> ScheduleCheck:
    """Check the interpolated schedule at the grid and ``check_points`` interior points per interval.

    Raises
    ------
    ConfigError
        Naming ``selftune.grid_points`` and the first interval [f_i, f_i+1] (Hz) where the
        loop's spectral radius reaches ``max_spectral_radius`` or its rms loss exceeds
        ``max_rms_loss``.
    """
    g, noise = schedule.grid_hz, scenario.gyro_noise.psd / scenario.sampling.period
    freqs, radii, losses = [], [], []
    for i in range(len(g) - 1):
        last = i == len(g) - 2
        for j in range(check_points + 2 if last else check_points + 1):
            f = float(g[i] + (g[i + 1] - g[i]) * j / (check_points + 1))
            form = schedule.design_at(f).controller()
            rho = _radius(scenario, schedule, form, f, check_tolerance_hz)
            problem = ""
            if not rho < max_spectral_radius:
                problem = (f"a closed-loop spectral radius {rho:.4f} (truth within {check_tolerance_hz:g} Hz), "
                           f"above selftune.max_spectral_radius = {max_spectral_radius:g}")
                loss = float("inf")
            else:
                truth = with_mode_frequency(scenario, mode=schedule.mode, frequency_hz=f)
                exact = design_at_frequency(scenario, mode=schedule.mode, frequency_hz=f).controller()
                loss = (gyro_noise_los_rms(fixed_gain_loop(truth, form), noise_variance=noise)
                        / gyro_noise_los_rms(fixed_gain_loop(truth, exact), noise_variance=noise) - 1.0)
                if loss > max_rms_loss:
                    problem = (f"{100 * loss:.2f} % more gyro-noise LOS-rate rms than the LQG designed there, "
                               f"above selftune.max_rms_loss = {100 * max_rms_loss:g} %")
            if problem:
                raise ConfigError(
                    f"the grid is too coarse: between {g[i]:.4g} and {g[i + 1]:.4g} Hz the interpolated LQG has, "
                    f"at {f:.4g} Hz, {problem}; use more grid points (found {len(g)})", key="selftune.grid_points")
            freqs.append(f)
            radii.append(rho)
            losses.append(loss)
    return ScheduleCheck(frequency_hz=np.array(freqs), spectral_radius=np.array(radii), rms_loss=np.array(losses))
