"""Base motion of eq. (17): the shaping filter driven by white noise (the default)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg
import scipy.signal

from gimbalstab.model.lti import ContinuousSS, DiscreteSS, zoh
from gimbalstab.params import BaseMotionParams

Array = np.ndarray


def shaping_filter(p: BaseMotionParams) -> ContinuousSS:
    """Eq. (17) as a state space: white drive w_b to base rate theta_dot_B (rad/s)."""
    w1, w2 = 2 * np.pi * p.frequency1_hz, 2 * np.pi * p.frequency2_hz
    num = p.gain * np.polymul([1.0, 0.0, 0.0], [p.lead_time_constant, 1.0])
    den = np.polymul([1 / w1**2, 2 * p.damping1 / w1, 1.0], [1 / w2**2, 2 * p.damping2 / w2, 1.0])
    A, B, C, D = scipy.signal.tf2ss(num, den)
    return ContinuousSS(A=A, B=B, C=C, D=D)


@dataclass(frozen=True)
class ShapedBaseMotion:
    """Base-rate generator: eq. (17) driven by white noise of two-sided PSD ``drive_psd``.

    The drive is held over each plant substep of length ``h``, so its variance there
    is ``drive_psd / h`` (docs/model.md), and the filter starts from its stationary
    distribution.
    """

    filter: DiscreteSS
    drive_variance: float  # per substep, (1/Hz)/s
    stationary_cov: Array

    @classmethod
    def build(cls, p: BaseMotionParams, *, substep: float) -> ShapedBaseMotion:
        d = zoh(shaping_filter(p), substep)
        var = p.drive_psd / substep
        gamma = d.B[:, 0]
        P = scipy.linalg.solve_discrete_lyapunov(d.A, var * np.outer(gamma, gamma))
        return cls(filter=d, drive_variance=var, stationary_cov=0.5 * (P + P.T))

    @property
    def stationary_rms(self) -> float:
        """Stationary rms of the base rate, rad/s."""
        c = self.filter.C[0]
        return float(np.sqrt(c @ self.stationary_cov @ c))

    def generate(self, n: int, rng: np.random.Generator) -> Array:
        """Base rate (rad/s) at the start of each of ``n`` substeps.

        The filter is run in modal coordinates, one first-order recursion per
        eigenvalue, so the whole record is produced by ``scipy.signal.lfilter``.
        """
        Phi, gamma, c = self.filter.A, self.filter.B[:, 0], self.filter.C[0]
        nx = Phi.shape[0]
        x0 = draw_stationary(self.stationary_cov, rng)
        w = np.sqrt(self.drive_variance) * rng.standard_normal(n)
        lam, V = np.linalg.eig(Phi)
        if np.linalg.cond(V) > 1e8:  # defective: fall back to the plain recursion
            return _plain(Phi, gamma, c, x0, w)
        Vinv = np.linalg.inv(V)
        q0, beta, cv = Vinv @ x0, Vinv @ gamma, c @ V
        y = np.zeros(n, dtype=complex)
        for i in range(nx):
            r = scipy.signal.lfilter([beta[i]], [1.0, -lam[i]], w, zi=[lam[i] * q0[i]])[0]
            q = np.empty(n, dtype=complex)
            q[0] = q0[i]
            q[1:] = r[:-1]
            y += cv[i] * q
        return y.real.copy()


def draw_stationary(cov: Array, rng: np.random.Generator) -> Array:
    """One draw of N(0, cov) for a symmetric positive semi-definite ``cov``, by its eigendecomposition.

    It draws ``len(cov)`` standard normals from ``rng``; :meth:`ShapedBaseMotion.generate`
    starts the filter with it, and a compiled simulator that runs the same filter must too.
    """
    vals, vecs = np.linalg.eigh(cov)
    return np.asarray(vecs @ (np.sqrt(np.clip(vals, 0.0, None)) * rng.standard_normal(len(vals))))


_draw = draw_stationary  # the private name the simulator and its tests used before


def _plain(Phi: Array, gamma: Array, c: Array, x0: Array, w: Array) -> Array:
    x = x0.copy()
    y = np.empty(len(w))
    for j in range(len(w)):
        y[j] = c @ x
        x = Phi @ x + gamma * w[j]
    return y
