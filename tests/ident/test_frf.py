"""The FRF estimate on a synthetic closed loop whose plant is known in closed form.

y_k = a y_{k-1} + b u_{k-1}, measured with white noise v, under u_k = -k_c (y_k + v_k) + r_k:
P(e^{jwT}) = b e^{-jwT} / (1 - a e^{-jwT}). The noise reaches u through the feedback, so the
direct estimate leans towards -1/k_c; the indirect one does not.
"""

from __future__ import annotations

import numpy as np
import pytest

from gimbalstab.errors import ConfigError
from gimbalstab.ident import ExcitationSpec, design_excitation, estimate_frf

T, A, B, KC = 0.001, 0.95, 0.1, 2.0


def closed_loop(*, periods: int, noise: float, seed: int, rms: float = 1.0) -> tuple[np.ndarray, ...]:
    e = design_excitation(ExcitationSpec(band_low_hz=5.0, band_high_hz=400.0, rms=rms, period_s=0.2,
                                         periods=periods, sample_period=T))
    v = noise * np.random.default_rng(seed).standard_normal(len(e.r))
    y, u_prev = 0.0, 0.0
    u, z = np.empty(len(e.r)), np.empty(len(e.r))
    for k, r in enumerate(e.r):
        y = A * y + B * u_prev
        z[k] = y + v[k]
        u[k] = -KC * z[k] + r
        u_prev = u[k]
    return e.r, u, z


def true_response(f: np.ndarray) -> np.ndarray:
    q = np.exp(-2j * np.pi * f * T)
    return B * q / (1.0 - A * q)


def test_indirect_estimate_is_unbiased_and_its_sigma_calibrated_the_direct_one_is_biased() -> None:
    r, u, z = closed_loop(periods=200, noise=0.5, seed=3)
    est = estimate_frf(r=r, u=u, z=z, period=T, samples_per_period=200, band_hz=(5.0, 400.0), check_coherence=False)
    G = true_response(est.frequency_hz)
    assert est.averages == 200 - 8  # 8 periods of 0.2 s cover the high-pass's transient and len(est.frequency_hz) == 80
    err_i = np.abs(est.response - G) / np.abs(G)
    err_d = np.abs(est.direct - G) / np.abs(G)
    ratio = np.abs(est.response - G) ** 2 / est.sigma**2  # E = 1 when sigma is right
    assert 0.7 < ratio.mean() < 1.4, ratio.mean()
    # the direct estimate's error is a bias, many standard deviations wide; the indirect one's is noise
    assert np.median(np.abs(est.direct - G) / est.sigma) > 4.0
    assert np.median(np.abs(est.response - G) / est.sigma) < 1.2
    assert np.median(err_d) > 1.5 * np.median(err_i)
    assert np.all((est.coherence >= 0.0) & (est.coherence <= 1.0))


def test_noise_free_loop_gives_the_exact_response() -> None:
    r, u, z = closed_loop(periods=12, noise=0.0, seed=0)
    est = estimate_frf(r=r, u=u, z=z, period=T, samples_per_period=200, band_hz=(5.0, 400.0))
    assert np.allclose(est.response, true_response(est.frequency_hz), rtol=1e-6)
    assert np.allclose(est.coherence, 1.0, atol=1e-6)


@pytest.mark.parametrize(
    "n, band, zero_r, message",
    [
        (300, (5.0, 400.0), False, "shorter than two periods"),
        (2100, (5.0, 400.0), False, "at least 11 are needed"),
        (2000, (450.0, 490.0), False, "no power in the band"),
        (2400, (5.0, 400.0), True, "no power in the band"),
    ],
)
def test_bad_logs_are_named_errors(n: int, band: tuple[float, float], zero_r: bool, message: str) -> None:
    r, u, z = closed_loop(periods=12, noise=0.1, seed=1)
    r = np.zeros_like(r) if zero_r else r
    with pytest.raises(ConfigError, match=message):
        estimate_frf(r=r[:n], u=u[:n], z=z[:n], period=T, samples_per_period=200, band_hz=band)


def test_an_excitation_lost_in_noise_is_an_error() -> None:
    r, u, z = closed_loop(periods=30, noise=50.0, seed=2, rms=0.01)
    with pytest.raises(ConfigError, match="coherence of z with the excitation is below 0.5") as info:
        estimate_frf(r=r, u=u, z=z, period=T, samples_per_period=200, band_hz=(5.0, 400.0))
    assert info.value.key == "coherence"
