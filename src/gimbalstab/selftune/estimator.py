"""The online estimate of the mode frequency: a bank of the schedule's Kalman filters, scored by likelihood.

Each design i of the gain schedule carries the steady-state Kalman filter of the plant with
the mode at f_i. All of them run on the loop's own signals, predicting with the control that
was applied (eqs. 10-11, the same for every filter):

    x_bar_i = A_d,i x_hat_i + B_0,i u_{k-1}
    nu_i    = z_k - C_i x_bar_i - 10 cmd_k
    x_hat_i = x_bar_i + K_i nu_i

and each filter's Gaussian log-likelihood is accumulated with forgetting lambda,

    L_i <- lambda L_i - (nu_i^2 / S_i + log S_i) / 2,    S_i = C_i P_i C_i^T + R_d.

A change detector keeps a second set of likelihoods F_i, forgotten with a faster factor
lambda_f. When max_i F_i - F_b > ``change_threshold`` (b the filter the L_i prefer), the data
of the last 1/(1 - lambda_f) samples reject the slow memory's choice, and the L_i restart
from the F_i: the plant has changed, and the old data would hold the estimate back.

The estimate is the peak of the parabola through the best L_i and its two neighbours (within
one grid step of the best), and its spread the standard deviation that the parabola's
curvature gives, sqrt(-1 / L''). The mean square of the applied control's sample-to-sample
change, forgotten alike, measures the excitation. Every matrix is one of the schedule's, so
the bank is static: n filters of the design's order (docs/selftune.md).
"""

from __future__ import annotations

import math

import numpy as np

from gimbalstab.errors import ConfigError
from gimbalstab.selftune.schedule import GainSchedule

Array = np.ndarray


class ModeFrequencyEstimator:
    """The mode frequency from (u, z, cmd), on the schedule's grid.

    Parameters
    ----------
    schedule
        The gain schedule; its designs are the bank's models.
    forgetting_factor
        lambda in (0, 1]: the likelihoods remember about 1/(1 - lambda) samples.
    change_forgetting_factor, change_threshold
        lambda_f and the threshold (nats) of the change detector; ``inf`` disables it.

    Attributes
    ----------
    estimate_hz
        The current estimate, Hz (the nominal until the first sample).
    spread_hz
        Its spread (one standard deviation), Hz; inf while the likelihoods are flat.
    excitation
        Forgotten mean square of u_{k-1} - u_{k-2}, V^2.
    changes
        Samples (since the reset) at which the change detector restarted the likelihoods.

    Examples
    --------
    >>> from gimbalstab.config import load_scenario
    >>> from gimbalstab.selftune.schedule import design_schedule
    >>> from gimbalstab.selftune.spec import SelfTuneSpec
    >>> import warnings; warnings.simplefilter("ignore")
    >>> e = ModeFrequencyEstimator(design_schedule(load_scenario(), SelfTuneSpec(frequency_range_hz=(150.0, 180.0),
    ...                            grid_points=4)), forgetting_factor=0.999)
    >>> e.estimate_hz, e.spread_hz
    (166.0, inf)
    """

    def __init__(self, schedule: GainSchedule, *, forgetting_factor: float, change_forgetting_factor: float = 0.98,
                 change_threshold: float = math.inf) -> None:
        for key, lam in (("forgetting_factor", forgetting_factor), ("change_forgetting_factor",
                                                                    change_forgetting_factor)):
            if not (isinstance(lam, (int, float)) and 0.0 < lam <= 1.0):
                raise ConfigError(f"must lie in (0, 1], found {lam!r}", key=key)
        self.lam_fast, self.change_threshold = float(change_forgetting_factor), float(change_threshold)
        ds = schedule.designs
        if any(d.plant.delayed for d in ds):
            raise ConfigError("the bank's filters model no computation delay; design the schedule at delay 0",
                              key="sampling.delay")
        self.schedule = schedule
        self.lam = float(forgetting_factor)
        self.grid = schedule.grid_hz
        self.A_d = np.stack([d.plant.Ad for d in ds])  # (n, m, m)
        self.B_0 = np.stack([d.plant.B0 for d in ds])  # (n, m)
        self.C = np.stack([d.plant.C for d in ds])  # (n, m)
        self.K = np.stack([d.K for d in ds])  # (n, m)
        self.S = schedule.innovation_variances  # (n,)
        self.log_S = np.log(self.S)
        self.error_gain = ds[0].error_gain
        self.reset()

    def reset(self) -> None:
        """Zero the filters' states and the likelihoods; the estimate returns to the nominal."""
        self.x_hat = np.zeros(self.K.shape)
        self.L = np.zeros(len(self.grid))
        self.F = np.zeros(len(self.grid))
        self.changes: list[int] = []
        self.k = 0
        self.innovations = np.zeros(len(self.grid))
        self.u_prev = 0.0
        self.excitation = 0.0
        self.estimate_hz = self.schedule.nominal_hz
        self.spread_hz = math.inf

    def step(self, z: float, cmd: float, previous_control: float) -> float:
        """One sample: the measurement z_k (V), the command cmd_k (V) and the applied u_{k-1} (V) in; the estimate (Hz) out."""
        x_bar = np.einsum("ijk,ik->ij", self.A_d, self.x_hat) + self.B_0 * previous_control  # eq. (11)
        nu = z - np.einsum("ij,ij->i", self.C, x_bar) - self.error_gain * cmd  # z_k - C x_bar_k - 10 cmd_k
        self.x_hat = x_bar + self.K * nu[:, None]  # eq. (10)
        self.innovations = nu  # V, every filter's
        score = -0.5 * (nu * nu / self.S + self.log_S)
        self.L = self.lam * self.L + score
        self.F = self.lam_fast * self.F + score
        if self.F.max() - self.F[int(np.argmax(self.L))] > self.change_threshold:
            self.L = self.F.copy()
            self.changes.append(self.k)
        self.k += 1
        du = previous_control - self.u_prev
        self.u_prev = previous_control
        self.excitation = self.lam * self.excitation + (1.0 - self.lam) * du * du
        self._refine()
        return self.estimate_hz

    @property
    def best_innovation(self) -> float:
        """This sample's innovation of the most likely filter, V."""
        return float(self.innovations[int(np.argmax(self.L))])

    def _refine(self) -> None:
        """The parabola's peak through the best likelihood and its neighbours, and the curvature's spread."""
        L, g = self.L, self.grid
        best = int(np.argmax(L))
        i = min(max(best, 1), len(L) - 2)
        h_lo, h_hi = g[i] - g[i - 1], g[i + 1] - g[i]
        # the parabola through (g[i-1], L[i-1]), (g[i], L[i]), (g[i+1], L[i+1]): L' at g[i] and L''
        slope_lo, slope_hi = (L[i] - L[i - 1]) / h_lo, (L[i + 1] - L[i]) / h_hi
        curvature = 2.0 * (slope_hi - slope_lo) / (h_lo + h_hi)
        slope = (slope_lo * h_hi + slope_hi * h_lo) / (h_lo + h_hi)
        if curvature < 0.0:
            peak = g[i] - slope / curvature
            self.estimate_hz = float(min(max(peak, g[best] - h_lo if best > 0 else g[0]),
                                         g[best] + h_hi if best < len(g) - 1 else g[-1]))
            self.spread_hz = float(math.sqrt(-1.0 / curvature))
        else:
            self.estimate_hz = float(g[best])
            self.spread_hz = math.inf
