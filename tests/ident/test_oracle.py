"""An independent check: python-control's eigensystem realization on the same FRF finds the same mode.

The FRF's lines (zero outside the excited band) are inverted to one period of impulse
response; ERA realises it, and its most prominent lightly damped pole inside the band
(largest |c_i b_i| / (1 - |lambda_i|)) is compared with identify's mode. The band edges make
ERA add spurious poles, so only the most prominent one is compared: on the two-mode gimbal
the 420 Hz mode does not stand out of them, and it is not checked here.
"""

from __future__ import annotations

import warnings

import control  # a test extra: the oracle runs, never skips
import numpy as np
import pytest

from gimbalstab.errors import ConfigWarning
from gimbalstab.ident import FRFEstimate, identify
from tests._helpers import load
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
