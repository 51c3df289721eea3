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
    G = true_response(est.frequency_hz)
    assert np.allclose(est.response, G, rtol=1e-6)
    assert np.allclose(est.coherence, 1.0, atol=1e-6)
    # u = r / (1 + L) with L = k_c G: the measured sensitivity and loop gain are the loop's own.
    # (The 1e-6 covers the high-pass's transient, e^-16 = 1.1e-7 of the input's scale where the kept
    # record starts; the loop's own pole, A - B k_c = 0.75, has long settled.)
    assert est.sensitivity.shape == est.frequency_hz.shape
    assert np.allclose(est.sensitivity, 1.0 / (1.0 + KC * G), rtol=1e-6)
    assert np.allclose(est.loop_gain, KC * np.abs(G), rtol=1e-6)
    assert est.period == T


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


def test_sigma_is_calibrated_with_few_averages() -> None:
    """E |G_hat - G|^2 / sigma^2 = 1 exactly, for any number of averages n_d (here 5).

    The error is complex Gaussian of variance s^2 (chi^2_2 / 2 of it), and S_ee is s^2 n_d times a
    chi^2 of 2 (n_d - 1) degrees of freedom over 2 n_d, independent of it; with n_d - 2 in sigma,
    the ratio is F-distributed with mean 2 (n_d - 2) / (2 (n_d - 1) - 2) = 1 and variance
    E[X^2] E[(2 (n_d - 2) / chi^2)^2] - 1 = 2 * 36 / 24 - 1 = 2 at n_d = 5. Over 20 seeds of 80
    lines the mean is 1 to within 4 standard errors, 4 sqrt(2 / 1600) = 0.14: n_d - 1 in sigma
    (mean 0.75) or n_d (0.6) is far outside.

    This holds where the noise in u is small against the excitation (coherence 0.99 here). Under
    feedback u carries the noise too, and the indirect estimate's error then grows with |U_bar / U_0|^2:
    at this loop's noise of 0.5 (coherence 0.22) and 5 averages the mean is 1.36, at 0.2 (0.39) 1.08.
    """
    ratios = []
    for seed in range(20):
        r, u, z = closed_loop(periods=13, noise=0.01, seed=100 + seed)  # 8 periods of transient, 5 averaged
        est = estimate_frf(r=r, u=u, z=z, period=T, samples_per_period=200, band_hz=(5.0, 400.0), check_coherence=False)
        assert est.averages == 5
        ratios.append(np.abs(est.response - true_response(est.frequency_hz)) ** 2 / est.sigma**2)
    ratio = np.concatenate(ratios)
    assert len(ratio) == 1600
    assert abs(ratio.mean() - 1.0) < 4.0 * np.sqrt(2.0 / len(ratio)), ratio.mean()
