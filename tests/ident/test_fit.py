"""The fit on FRFs computed from the structure itself: exact recovery from no guess, order selection."""

from __future__ import annotations

import dataclasses
import warnings

import numpy as np
import pytest

from gimbalstab.errors import ConfigError, ConfigWarning
from gimbalstab.ident import FRFEstimate, PlantStructure, identify
from tests._helpers import load
from tests._plants import two_mode
from tests.ident._data import true_theta


def synthetic(structure: PlantStructure, theta: np.ndarray, *, rel_noise: float, seed: int = 0) -> FRFEstimate:
    T = structure.scenario.sampling.period
    f = np.arange(5.0, 0.95 * 0.5 / T, 1.0)
    G = structure.response(theta, f)
    sigma = np.maximum(rel_noise, 1e-9) * np.abs(G)
    rng = np.random.default_rng(seed)
    noise = sigma / np.sqrt(2.0) * (rng.standard_normal(len(f)) + 1j * rng.standard_normal(len(f)))
    return FRFEstimate(frequency_hz=f, response=G + (noise if rel_noise > 0 else 0.0), direct=np.full(len(f), np.nan),
                       sigma=sigma, coherence=np.ones(len(f)), averages=29, period=T)


@pytest.mark.parametrize("which", ["brassboard", "two_mode"])
def test_noise_free_frf_gives_the_true_plant_without_a_guess(which: str) -> None:
    s = load() if which == "brassboard" else two_mode()
    st = PlantStructure(scenario=s, modes=len(s.gimbal.modes), friction_damping=True)
    truth = true_theta(s, friction_damping=40.0)
    theta = np.array([truth[n] for n in st.names])
    result = identify(synthetic(st, theta, rel_noise=0.0), scenario=s, modes=len(s.gimbal.modes))
    assert result.fit.theta == pytest.approx(theta, rel=1e-6)
    assert result.gimbal.inertia == pytest.approx(s.gimbal.inertia, rel=1e-6)
    for got, want in zip(result.gimbal.modes, s.gimbal.modes):
        assert got.modal_gain == pytest.approx(want.modal_gain, rel=1e-6)


def test_the_delay_is_fitted_when_asked() -> None:
    s = load({"sampling": {"delay": 0.0008}})
    st = PlantStructure(scenario=s, modes=1, fit_delay=True)
    truth = true_theta(s, friction_damping=40.0)
    theta = np.array([*(truth[n] for n in st.names[:-1]), 0.0008])
    frf = synthetic(st, theta, rel_noise=0.0)
    result = identify(frf, scenario=load(), modes=1, fit_delay=True)  # the config's delay (0) is not used
    assert result.parameter("delay")[0] == pytest.approx(0.0008, rel=1e-5)
    assert result.scenario.sampling.delay == pytest.approx(0.0008, rel=1e-5)


def test_standard_errors_cover_the_truth_on_noisy_data() -> None:
    s = two_mode()
    st = PlantStructure(scenario=s, modes=2)
    truth = true_theta(s, friction_damping=40.0)
    theta = np.array([truth[n] for n in st.names])
    z = []
    for seed in range(6):
        result = identify(synthetic(st, theta, rel_noise=0.05, seed=seed), scenario=s, modes=2)
        z.append((result.fit.theta - theta) / result.fit.standard_errors)
    z_all = np.concatenate(z)
    assert np.all(np.abs(z_all) < 4.0)
    assert 0.5 < np.sqrt(np.mean(z_all**2)) < 1.5  # standard errors of the right size, not merely large


def test_auto_picks_the_true_number_of_modes() -> None:
    s = two_mode()
    st = PlantStructure(scenario=s, modes=2)
    truth = true_theta(s, friction_damping=40.0)
    frf = synthetic(st, np.array([truth[n] for n in st.names]), rel_noise=0.05, seed=1)
    result = identify(frf, scenario=s, modes="auto")
    assert result.fit.structure.modes == 2
    bic = dict(result.candidates)
    assert bic[2] == min(bic[n] for n in bic if n <= 2) and bic[1] > bic[2] + 10.0


def test_a_mode_the_data_cannot_resolve_is_named_in_a_warning() -> None:
    s = load()
    st = PlantStructure(scenario=s, modes=1)
    truth = true_theta(s, friction_damping=40.0)
    frf = synthetic(st, np.array([truth[n] for n in st.names]), rel_noise=0.05, seed=2)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        identify(frf, scenario=s, modes=3)
    messages = [str(w.message) for w in caught if issubclass(w.category, ConfigWarning) and "resolve" in str(w.message)]
    assert messages and all("gimbal.modes[" in m and "standard error" in m for m in messages)


def test_more_parameters_than_lines_is_an_error() -> None:
    s = load()
    st = PlantStructure(scenario=s, modes=1)
    truth = true_theta(s, friction_damping=40.0)
    frf = synthetic(st, np.array([truth[n] for n in st.names]), rel_noise=0.0)
    few = FRFEstimate(frequency_hz=frf.frequency_hz[:2], response=frf.response[:2], direct=frf.direct[:2],
                      sigma=frf.sigma[:2], coherence=frf.coherence[:2], averages=29, period=frf.period)
    with pytest.raises(ConfigError, match="1 modes need more than 2 lines"):
        identify(few, scenario=s, modes=1)


def test_the_fit_model_puts_the_friction_damper_at_the_bearing_behind_an_electrical_pole() -> None:
    """With an amplifier pole, the damper b acts on the torque sum after the motor's lag, not inside it."""
    import control

    from tests._helpers import model_of

    f = np.array([1.0, 10.0, 60.0, 150.0, 180.0])
    pole_hz, b = 80.0, 20.0
    lagged = load({"actuator": {"electrical_pole_hz": pole_hz}})
    st = PlantStructure(scenario=lagged, modes=1, friction_damping=True)
    theta = st.theta_of(lagged.gimbal, friction_damping=b)
    # The oracle, from python-control blocks: the lag K w_e / (s + w_e) in series with the damped body.
    m = model_of(load())  # the same gimbal without the pole: its torque input is the bearing's
    t = m.truth
    damped = control.ss(t.A - b * np.outer(t.B[:, 0], np.eye(t.A.shape[0])[0]), t.B, t.C[1:2], [[0.0]])
    w_e = 2 * np.pi * pole_hz
    lag = control.tf([m.torque_gain * w_e], [1.0, w_e])
    sampled = control.sample_system(control.series(lag, damped), lagged.sampling.period, method="zoh")
    z = np.squeeze(control.frequency_response(sampled, 2 * np.pi * f).complex) * (-m.error_gain * m.scale_factor)
    np.testing.assert_allclose(st.response(theta, f), z, rtol=1e-8)


def test_a_linear_fit_reports_the_inverse_fisher_information() -> None:
    """With no modes and no damper the model is b_0 g(f), linear in b_0: its variance is 1 / F exactly.

    The FRF's noise is complex with E |n|^2 = sigma^2, so each of its parts has variance sigma^2 / 2 and
    the Fisher information of b_0 is F = sum 2 |g|^2 / sigma^2. On noise-free data chi^2 = 0 and the
    fit's scale is 1, so its standard error must be F^(-1/2); on noisy data the spread of b_0 over
    draws must be too, within the spread of a standard deviation estimated from 400 draws (1 / sqrt(800)).
    """
    s = load()
    st = PlantStructure(scenario=s, modes=0, friction_damping=False)
    b0 = s.actuator.torque_gain / s.gimbal.inertia
    clean = synthetic(st, np.array([b0]), rel_noise=0.0)
    sigma = 0.02 * np.abs(clean.response)  # 2 % of |G| at every line
    clean = dataclasses.replace(clean, sigma=sigma)
    g = st.response(np.array([1.0]), clean.frequency_hz)
    fisher_se = 1.0 / np.sqrt(np.sum(2.0 * np.abs(g) ** 2 / sigma**2))
    fit = identify(clean, scenario=s, modes=0, friction_damping=False).fit
    assert fit.theta[0] == pytest.approx(b0, rel=1e-9)
    assert fit.standard_errors[0] == pytest.approx(fisher_se, rel=1e-6)
    rng = np.random.default_rng(11)
    draws, errors = 400, []
    for _ in range(draws):
        noise = sigma / np.sqrt(2.0) * (rng.standard_normal(len(g)) + 1j * rng.standard_normal(len(g)))
        f = identify(dataclasses.replace(clean, response=clean.response + noise), scenario=s, modes=0,
                     friction_damping=False).fit
        errors.append((f.theta[0] - b0, f.standard_errors[0]))
    e, se = np.array(errors).T
    assert np.std(e) / fisher_se == pytest.approx(1.0, abs=4.0 / np.sqrt(2 * draws))
    # The scale is max(1, chi^2 / dof): never below 1 / F, to the finite-difference Jacobian's accuracy.
    assert np.all(se >= fisher_se * (1 - 1e-6))
    assert np.mean((e / se) ** 2) == pytest.approx(1.0, abs=4.0 * np.sqrt(2.0 / draws))
