"""Independent checks: two other fitters on the same FRF find the same mode frequencies within 1 %.

1. python-control's eigensystem realization. The FRF's lines (zero outside the excited band)
   are inverted to one period of impulse response; ERA realises it, and its most prominent
   lightly damped pole inside the band (largest |c_i b_i| / (1 - |lambda_i|)) is compared with
   identify's mode. The band edges make ERA add spurious poles, and it weights every line
   alike, so on the two-mode gimbal the 420 Hz mode, small in z behind the gyro, does not
   stand out of them.
2. Vector fitting (Gustavsen and Semlyen, 1999), written out here: a rational function in z
   with free poles, weighted by 1 / sigma, its poles relocated by the zeros of the sigma
   function. It knows nothing of the rigid body, the gyro or the modes' number, and it finds
   both of the two-mode gimbal's modes. (scikit-rf's ``VectorFitting`` does the same in s,
   for network parameters; it is not a dependency of the project.)
"""

from __future__ import annotations

import warnings

import control  # a test extra: the oracle runs, never skips
import numpy as np
import pytest

from gimbalstab.errors import ConfigWarning
from gimbalstab.ident import FRFEstimate, identify
from tests._helpers import load
from tests._plants import two_mode
from tests.ident._data import SUBSTEPS, experiment


def era_prominent_mode_hz(frf: FRFEstimate, *, order: int) -> float:
    T = frf.period
    P = int(round(1.0 / (T * (frf.frequency_hz[1] - frf.frequency_hz[0]))))
    G = np.zeros(P // 2 + 1, dtype=complex)
    G[np.rint(frf.frequency_hz * P * T).astype(int)] = frf.response
    h = np.fft.irfft(G, n=P)
    sysd, _ = control.eigensys_realization(h, r=order, m=P // 2 - 1, n=P // 2 - 1, dt=T)
    lam, V = np.linalg.eig(sysd.A)
    cb = (sysd.C @ V)[0] * np.linalg.solve(V, sysd.B)[:, 0]
    s = np.log(lam.astype(complex)) / T
    f, zeta = np.abs(s) / (2.0 * np.pi), -s.real / np.abs(s)
    ok = (s.imag > 0) & (f > frf.frequency_hz[0]) & (f < frf.frequency_hz[-1]) & (zeta > 0) & (zeta < 0.2)
    peak = np.where(ok, np.abs(cb) / np.maximum(1.0 - np.abs(lam), 1e-12), -1.0)
    return float(f[int(np.argmax(peak))])


@pytest.mark.slow
@pytest.mark.parametrize("seed", [1, 2])
def test_era_on_the_same_frf_finds_the_mode_within_one_percent(seed: int) -> None:
    s = load({"sampling": {"substeps": SUBSTEPS}})
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConfigWarning)
        result = identify(experiment(s, seconds=30, seed=seed), scenario=s, modes=1)
    ours = result.gimbal.modes[0].frequency_hz
    theirs = era_prominent_mode_hz(result.frf, order=10)
    assert theirs == pytest.approx(ours, rel=0.01)
    assert theirs == pytest.approx(166.0, rel=0.01)


def vector_fit_poles(frf: FRFEstimate, *, order: int, iterations: int = 30) -> np.ndarray:
    """The poles (z-plane) of a weighted vector fit of ``order`` poles to the FRF and its mirror at -f."""
    zk = np.exp(2j * np.pi * frf.frequency_hz * frf.period)
    z, g, w = (np.concatenate([x, np.conj(x)]) for x in (zk, frf.response, 1.0 / frf.sigma + 0j))
    angles = np.linspace(0.05, 0.95, order // 2) * np.pi
    a = np.concatenate([0.98 * np.exp(1j * angles), 0.98 * np.exp(-1j * angles)])  # starting poles over the band
    for _ in range(iterations):
        basis = 1.0 / (z[:, None] - a[None, :])
        # g sigma = sum r_n / (z - a_n) + d, sigma = 1 + sum c_n / (z - a_n): linear in (r, d, c)
        M = np.hstack([basis, np.ones((len(z), 1)), -g[:, None] * basis]) * w[:, None]
        c = np.linalg.lstsq(M, g * w, rcond=None)[0][order + 1 :]
        a = np.linalg.eigvals(np.diag(a) - np.outer(np.ones(order), c))  # the zeros of sigma
        a = np.where(np.abs(a) > 1.0, 1.0 / np.conj(a), a)  # reflect unstable poles
    return a


@pytest.mark.slow
@pytest.mark.parametrize("seed", [1, 2])
def test_vector_fitting_on_the_same_frf_finds_both_modes_of_the_two_mode_gimbal(seed: int) -> None:
    s = two_mode(sampling={"substeps": SUBSTEPS})
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConfigWarning)
        result = identify(experiment(s, seconds=30, seed=seed), scenario=s, modes=2)
    lam = vector_fit_poles(result.frf, order=8)
    sp = np.log(lam.astype(complex)) / result.frf.period
    theirs = np.abs(sp[sp.imag > 0]) / (2.0 * np.pi)
    for ours, true in zip(result.gimbal.modes, s.gimbal.modes):
        nearest = float(theirs[np.argmin(np.abs(theirs - ours.frequency_hz))])
        assert nearest == pytest.approx(ours.frequency_hz, rel=0.01)
        assert nearest == pytest.approx(true.frequency_hz, rel=0.01)
