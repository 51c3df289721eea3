"""The fit's start, bounds, statistics and verdicts, each on a small FRF whose answer is known in closed form.

Every FRF here is computed from the structure itself (a few lines, noise-free or with noise that is
known exactly), so each fit takes milliseconds and what it must return follows from the model.
"""

from __future__ import annotations

import dataclasses
import warnings
from pathlib import Path

import numpy as np
import pytest

from gimbalstab.errors import ConfigError, ConfigWarning
from gimbalstab.ident import FRFEstimate, PlantStructure
from gimbalstab.ident.fit import DAMPING_BOUNDS, UNRESOLVED_DAMPING, FitResult, fit_percent, fit_structure
from tests._helpers import load
from tests._plants import two_mode



def frf_of(st: PlantStructure, response: np.ndarray, f: np.ndarray, *, sigma: np.ndarray,
           averages: int = 29) -> FRFEstimate:
    """An FRF of ``response`` at the lines ``f`` with standard deviation ``sigma``."""
    return FRFEstimate(frequency_hz=np.asarray(f, dtype=float), response=response, direct=np.full(len(f), np.nan),
                       sigma=sigma, coherence=np.ones(len(f)), averages=averages, period=st.scenario.sampling.period)


def exact(st: PlantStructure, theta: np.ndarray, f: np.ndarray, *, rel_sigma: float = 0.01) -> FRFEstimate:
    """The noise-free FRF of ``theta``, its sigma ``rel_sigma`` of |G| at every line."""
    G = st.response(theta, f)
    return frf_of(st, G, f, sigma=rel_sigma * np.abs(G))


def quiet_fit(frf: FRFEstimate, st: PlantStructure) -> FitResult:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConfigWarning)
        return fit_structure(frf, st)


def chi2_of(fit: FitResult, frf: FRFEstimate) -> float:
    """sum |G(theta) - G_hat|^2 / (sigma^2 / 2): each of the real and imaginary parts has variance sigma^2 / 2."""
    e = (fit.structure.response(fit.theta, frf.frequency_hz) - frf.response) / frf.sigma
    return float(2.0 * np.sum(np.abs(e) ** 2))


def with_modes(*modes: tuple[float, float, float], **overrides: dict) -> PlantStructure:
    """The brassboard (T = 2.5 ms, Nyquist 200 Hz, no delay) with these (f Hz, zeta, alpha) modes, no damper."""
    s = load({"gimbal": {"modes": [{"frequency_hz": f, "damping": z, "modal_gain": a} for f, z, a in modes]},
              **overrides})
    return PlantStructure(scenario=s, modes=len(modes), friction_damping=False)


# --- errors that name what was wrong -------------------------------------------------------------------


def test_fit_percent_of_arrays_of_different_shapes_is_an_error_naming_the_model() -> None:
    with pytest.raises(ConfigError, match=r"measured and model must have the same shape, found \(3,\) and \(4,\)") as e:
        fit_percent(np.ones(3), np.ones(4))
    assert e.value.key == "model"


def test_the_lines_must_outnumber_the_parameters_from_both_sides_of_the_boundary() -> None:
    """p = 4 (b_0 and one mode, no damper) needs 2 L > 4 real values: 2 lines are refused, 3 are fitted."""
    st = with_modes((166.0, 0.01, -0.16))
    theta = st.theta_of(st.scenario.gimbal)
    frf = exact(st, theta, np.array([40.0, 150.0, 180.0]))
    two = dataclasses.replace(frf, frequency_hz=frf.frequency_hz[:2], response=frf.response[:2],
                              direct=frf.direct[:2], sigma=frf.sigma[:2], coherence=frf.coherence[:2])
    with pytest.raises(ConfigError, match="1 modes need more than 2 lines; the FRF has 2") as e:
        fit_structure(two, st)
    assert e.value.key == "modes"
    fit = quiet_fit(frf, st)  # 2 L = 6 > 4
    assert fit.theta.shape == fit.start.shape == fit.standard_errors.shape == (4,)
    assert fit.covariance.shape == (4, 4)


# --- the statistics, in closed form ------------------------------------------------------------------


@pytest.mark.parametrize(("averages", "c"), [(29, 0.5), (29, 2.0), (0, 0.5), (0, 2.0)])
def test_a_linear_fit_of_known_residual_gives_chi2_bic_and_the_scaled_fisher_error(averages: int, c: float) -> None:
    """No modes, no damper: G = b_0 g(f), linear in b_0, on two lines.

    The data are b_0 g + n with n = j c (sigma / sqrt 2) g / |g|, orthogonal to g in the real inner
    product, so the least-squares b_0 is the truth and the residual is n: each line contributes
    |n|^2 / (sigma^2 / 2) = c^2, so chi^2 = L c^2 exactly. With p = 1 the reduced
    chi-square is s^2 = chi^2 / (2 L - 1), the BIC chi^2 + ln(2 L), and the standard error
    (scale / F)^(1/2) with F = sum 2 |g|^2 / sigma^2 and scale max(1, s^2), or s^2 when the FRF's
    averages are unknown (0). c = 0.5 gives s^2 = 1/6 and c = 2 gives 8/3, on either side of 1.
    The Jacobian of a linear model is exact up to the finite difference's roundoff, a few sqrt(eps)
    relative at most, hence rel=1e-6 on the standard error; chi^2 is a sum of two squares, rel=1e-9.
    """
    s = load({"gimbal": {"modes": []}})
    st = PlantStructure(scenario=s, modes=0, friction_damping=False)
    b0 = s.actuator.torque_gain / s.gimbal.inertia
    f = np.array([20.0, 90.0])
    g = st.response(np.array([1.0]), f)
    sigma = 0.02 * np.abs(g) * b0
    n = 1j * c * sigma / np.sqrt(2.0) * g / np.abs(g)
    frf = frf_of(st, b0 * g + n, f, sigma=sigma, averages=averages)
    fit = fit_structure(frf, st)
    L, p = 2, 1
    chi2 = L * c**2
    s2 = chi2 / (2 * L - p)
    assert fit.theta[0] == pytest.approx(b0, rel=1e-9)
    assert chi2_of(fit, frf) == pytest.approx(chi2, rel=1e-9)
    assert fit.chi2_reduced == pytest.approx(s2, rel=1e-9)
    assert fit.bic == pytest.approx(chi2 + p * np.log(2 * L), rel=1e-9)
    fisher = np.sum(2.0 * np.abs(g) ** 2 / sigma**2)
    scale = s2 if averages == 0 else max(1.0, s2)
    assert fit.standard_errors[0] == pytest.approx(np.sqrt(scale / fisher), rel=1e-6)
    assert fit.covariance[0, 0] == pytest.approx(fit.standard_errors[0] ** 2, rel=1e-12)


def test_the_reduced_chi_square_divides_by_2l_minus_p_at_one_degree_of_freedom() -> None:
    """One mode and the damper (p = 5) on three lines: 2 L - p = 1, so chi2_reduced is chi^2 itself."""
    s = load()
    st = PlantStructure(scenario=s, modes=1, friction_damping=True)
    theta = st.theta_of(s.gimbal, friction_damping=40.0)
    f = np.array([60.0, 150.0, 180.0])
    G = st.response(theta, f)
    sigma = 0.05 * np.abs(G)
    rng = np.random.default_rng(5)
    frf = frf_of(st, G + sigma / np.sqrt(2.0) * (rng.standard_normal(3) + 1j * rng.standard_normal(3)), f,
                 sigma=sigma)
    fit = quiet_fit(frf, st)
    chi2 = chi2_of(fit, frf)
    assert chi2 > 1e-6  # six values, five parameters: a residual is left
    assert fit.chi2_reduced == pytest.approx(chi2 / 1.0, rel=1e-9)
    assert fit.bic == pytest.approx(chi2 + 5 * np.log(6.0), rel=1e-9)


# --- the linear start ------------------------------------------------------------------------------------


def assert_start_is_exact(fit: FitResult, theta: np.ndarray) -> None:
    """The start from a noise-free FRF of a rational model with the config's poles: roundoff only.

    With no delay and no damper, z/u is B(z) / (A_known(z) A_m(z)) with deg B = deg A - 1 exactly, so
    the Sanathanan-Koerner problem and the gains' problem have zero-residual solutions, which two
    least-squares solves return to eps times their condition number (41 and 906 for the first
    Sanathanan-Koerner matrix of the one- and two-mode cases here: 1e-14 and 2e-13). 1e-9 relative
    leaves three decades for the roots' and the gains' own conditioning.
    """
    np.testing.assert_allclose(fit.start, theta, rtol=1e-9, atol=0.0)


def test_a_noise_free_frf_of_one_mode_starts_and_ends_at_the_truth() -> None:
    st = with_modes((166.0, 0.01, -0.16))
    theta = st.theta_of(st.scenario.gimbal)
    frf = exact(st, theta, np.linspace(5.0, 190.0, 12))
    fit = quiet_fit(frf, st)
    assert_start_is_exact(fit, theta)
    np.testing.assert_allclose(fit.theta, theta, rtol=1e-9, atol=0.0)
    # The residuals are roundoff of |G| (1e-12 of it) over sigma = 1e-2 of it, 1e-10 each; chi^2 ~ 1e-18.
    assert 0.0 <= fit.chi2_reduced < 1e-15
    # ||G - G_hat|| / ||G_hat - mean G_hat|| is the same roundoff, 1e-12, against 1.
    assert fit.fit_percent == pytest.approx(100.0, abs=1e-8)
    np.testing.assert_array_equal(fit.standard_errors, np.sqrt(np.diag(fit.covariance)))
    assert fit.resolved is True


def test_a_noise_free_frf_of_two_modes_starts_at_both() -> None:
    """Both pairs of the two-mode gimbal (166 and 420 Hz at T = 1 ms) come out of the linear fit."""
    s = two_mode()
    st = PlantStructure(scenario=s, modes=2, friction_damping=False)
    theta = st.theta_of(s.gimbal)
    fit = quiet_fit(exact(st, theta, np.arange(5.0, 475.0, 10.0)), st)
    assert_start_is_exact(fit, theta)


def test_the_start_holds_the_damper_at_zero_and_is_exact_for_a_plant_without_one() -> None:
    """The linear fit does not place the damper b: it holds b = 0 and fits the gains; with b = 0 true it is exact."""
    s = load()
    st = PlantStructure(scenario=s, modes=1, friction_damping=True)
    theta = st.theta_of(s.gimbal, friction_damping=0.0)
    fit = quiet_fit(exact(st, theta, np.linspace(5.0, 190.0, 12)), st)
    assert fit.start[-1] == 0.0
    assert_start_is_exact(fit, theta)


def test_an_undamped_mode_starts_inside_the_damping_bounds() -> None:
    """zeta = 0: the linear fit finds |zeta| at roundoff, which the start clips to the bound 1e-5 (the optimiser's x0)."""
    st = with_modes((166.0, 0.01, -0.16))
    theta = st.theta_of(st.scenario.gimbal)
    theta[2] = 0.0
    fit = quiet_fit(exact(st, theta, np.linspace(5.0, 190.0, 12)), st)
    assert DAMPING_BOUNDS[0] <= fit.start[2] <= DAMPING_BOUNDS[1]
    assert fit.start[2] == DAMPING_BOUNDS[0]


def test_a_negative_rigid_body_gain_starts_from_the_lowest_lines_magnitude() -> None:
    """A plant wired with the opposite sign: the linear b_0 is negative, so the start is |G_hat(f_0)| / |g(f_0)|.

    With G_hat = -b g that is b exactly (the first line's magnitude over the unit model's), and the
    fit then stops at its lower bound 1e-12, since no positive b_0 fits a negative plant better.
    """
    s = load({"gimbal": {"modes": []}})
    st = PlantStructure(scenario=s, modes=0, friction_damping=False)
    f = np.array([5.0, 40.0, 120.0])
    g = st.response(np.array([1.0]), f)
    frf = frf_of(st, -0.5 * g, f, sigma=0.01 * 0.5 * np.abs(g))
    fit = quiet_fit(frf, st)
    assert fit.start[0] == pytest.approx(0.5, rel=1e-12)
    assert fit.theta[0] == pytest.approx(1e-12, rel=1e-6)


def test_a_start_below_the_bounds_is_moved_inside_them_before_the_optimiser() -> None:
    """A rigid-body gain of 1e-13, below the fit's bound 1e-12: the linear start finds it, the fit starts and stops at the bound.

    The optimiser refuses an x0 outside its bounds; the start is reported as the linear fit found it.
    """
    s = load({"gimbal": {"modes": []}})
    st = PlantStructure(scenario=s, modes=0, friction_damping=False)
    f = np.array([5.0, 40.0, 120.0])
    g = st.response(np.array([1.0]), f)
    fit = quiet_fit(frf_of(st, 1e-13 * g, f, sigma=0.01 * 1e-13 * np.abs(g)), st)
    assert fit.start[0] == pytest.approx(1e-13, rel=1e-9)
    assert fit.theta[0] == pytest.approx(1e-12, rel=1e-6)


def test_a_mode_the_linear_fit_misses_starts_where_the_others_miss_most() -> None:
    """An overdamped mode (60 Hz, zeta 1.5) is two real poles: the linear fit finds only the 166 Hz pair.

    The missing mode must start at the line where the one-mode model (its gains by weighted least
    squares, the 166 Hz pair held) misses the FRF most in units of sigma, away from 5 % of 166 Hz,
    with damping UNRESOLVED_DAMPING; the start's gains are then the weighted least squares with both
    pairs held. From there the optimiser must find the true plant, its modes in increasing frequency.
    """
    st = with_modes((166.0, 0.01, -0.16), (60.0, 1.5, -0.3))
    theta = st.theta_of(st.scenario.gimbal)
    f = np.arange(5.0, 191.0, 5.0)
    frf = exact(st, theta, f)
    fit = quiet_fit(frf, st)

    def weighted_gains(modes: list[tuple[float, float]]) -> tuple[np.ndarray, np.ndarray]:
        """(b_0, a_i) by weighted least squares with the poles held, and the model's response."""
        part = dataclasses.replace(st, modes=len(modes))

        def at(b0: float, gains: list[float]) -> np.ndarray:
            return part.response(np.array([b0, *[v for (fm, z), a in zip(modes, gains) for v in (fm, z, a)]]), f)

        cols = [at(1.0, [0.0] * len(modes))]
        cols += [at(1.0, [1.0 if j == i else 0.0 for j in range(len(modes))]) - cols[0] for i in range(len(modes))]
        M = np.column_stack(cols) / frf.sigma[:, None]
        rhs = frf.response / frf.sigma
        x = np.linalg.lstsq(np.vstack([M.real, M.imag]), np.concatenate([rhs.real, rhs.imag]), rcond=None)[0]
        return x, np.column_stack(cols) @ x

    _, one = weighted_gains([(166.0, 0.01)])
    miss = np.abs(one - frf.response) / frf.sigma
    away = np.abs(f - 166.0) >= 0.05 * 166.0
    line = f[away][np.argmax(miss[away])]
    # The line is not decided by roundoff: the runner-up misses 0.4 % less, the misses' roundoff is ~1e-10.
    assert np.sort(miss[away])[-2] < (1.0 - 1e-6) * miss[away].max()
    assert fit.start[1:3].tolist() == [line, UNRESOLVED_DAMPING]
    assert fit.start[4:6] == pytest.approx([166.0, 0.01], rel=1e-9)  # the pair found, modes in frequency order
    x, _ = weighted_gains([(line, UNRESOLVED_DAMPING), (166.0, 0.01)])
    assert fit.start[[0, 3, 6]] == pytest.approx(x, rel=1e-9)
    # From that start the optimiser recovers the plant; the modes are reported in increasing frequency.
    # Noise-free data: the optimum is the truth, reached to the optimiser's xtol 1e-12 relative step
    # (the relative step below 1e-12 ||theta||, ~2e-10 absolute here) and the residuals' roundoff;
    # 1e-8 ||theta|| leaves a factor of 50.
    want = theta[[0, 4, 5, 6, 1, 2, 3]]
    assert np.linalg.norm(fit.theta - want) < 1e-8 * np.linalg.norm(want)
    assert fit.theta[1] < fit.theta[4]


def test_a_weak_mode_the_linear_fit_misses_starts_outside_the_found_modes_band() -> None:
    """As above with the missing mode below the noise: the model with one mode misses by < 1 sigma everywhere.

    The lines within 5 % of the found 166 Hz pair are never where a missing mode starts, however
    small the misses elsewhere are; sigma is 1e-4 of |G| within that band, so that the miss there is
    the largest if it were not excluded.
    """
    st = with_modes((166.0, 0.01, -0.16), (60.0, 1.5, -0.3))
    theta = st.theta_of(st.scenario.gimbal)
    theta[6] *= 1e-4  # the overdamped mode's gain: far below 1 % of |G|
    f = np.arange(5.0, 191.0, 5.0)
    G = st.response(theta, f)
    near = np.abs(f - 166.0) < 0.05 * 166.0
    sigma = np.where(near, 1e-4, 1e-2) * np.abs(G)
    fit = quiet_fit(frf_of(st, G, f, sigma=sigma), st)
    modes = fit.start[1:7].reshape(2, 3)
    placed = modes[np.argmin(np.abs(modes[:, 0] - 166.0) < 1.0)]
    assert placed[1] == UNRESOLVED_DAMPING
    assert abs(placed[0] - 166.0) >= 0.05 * 166.0


def test_the_start_holds_a_fitted_delay_at_half_a_sample_and_the_fit_finds_it() -> None:
    """With fit_delay the start's delay is T / 2, the middle of its range [0, T]; the optimiser then finds 0.8 ms.

    The plant (166 Hz and an overdamped 60 Hz mode, delay 0.8 ms) makes the linear fit miss a mode, so
    the missing one is placed by the partial model, which holds the config's delay (0 here).
    """
    truth = with_modes((166.0, 0.01, -0.16), (60.0, 1.5, -0.3), sampling={"delay": 0.0008})
    truth = dataclasses.replace(truth, fit_delay=True)
    theta = truth.theta_of(truth.scenario.gimbal)
    f = np.arange(5.0, 191.0, 5.0)
    frf = exact(truth, theta, f)
    st = dataclasses.replace(truth, scenario=load())  # the config's delay is 0
    fit = quiet_fit(frf, st)
    T = st.scenario.sampling.period
    assert fit.start[-1] == T / 2
    want = theta[[0, 4, 5, 6, 1, 2, 3, 7]]
    assert np.linalg.norm(fit.theta - want) < 1e-8 * np.linalg.norm(want)


# --- the bounds ----------------------------------------------------------------------------------------


def test_a_mode_above_nyquist_is_fitted_at_nyquist() -> None:
    """A 220 Hz mode (zeta 0.5, damped frequency 190 Hz) at T = 2.5 ms: the start finds 220 Hz, the fit stops at 200.

    A sampled FRF cannot place a mode above Nyquist; the fit's frequency bound is 0.5 / T.
    """
    st = with_modes((166.0, 0.01, -0.16))
    theta = st.theta_of(st.scenario.gimbal)
    theta[1:3] = [220.0, 0.5]
    fit = quiet_fit(exact(st, theta, np.linspace(5.0, 190.0, 12)), st)
    assert fit.start[1] == pytest.approx(220.0, rel=1e-9)
    assert fit.theta[1] == pytest.approx(0.5 / st.scenario.sampling.period, rel=1e-9)


def test_a_slow_mode_is_recovered() -> None:
    """A 0.15 Hz mode (damped frequency 0.94 rad/s): the frequency bound is 0, and the linear fit keeps the pair."""
    st = with_modes((166.0, 0.01, -0.16))
    theta = st.theta_of(st.scenario.gimbal)
    theta[1:3] = [0.15, 0.05]
    fit = quiet_fit(exact(st, theta, np.array([0.05, 0.1, 0.14, 0.16, 0.2, 0.3, 1.0, 5.0])), st)
    assert_start_is_exact(fit, theta)  # a rational model with the config's poles, as in the tests above
    np.testing.assert_allclose(fit.theta, theta, rtol=1e-9)


# --- the verdict on each mode ----------------------------------------------------------------------------


@pytest.mark.parametrize(("rel_sigma", "what"), [(0.175, "gain"), (0.30, "damping")])
def test_an_unresolved_mode_is_named_with_the_parameter_that_fails(rel_sigma: float, what: str) -> None:
    """166 Hz (zeta 0.01) and 199 Hz (zeta 1.5, alpha -0.5), noise-free, sigma a fraction of |G|.

    The fit is exact, chi^2 ~ 0, so the scale is 1 and every standard error is proportional to sigma.
    At sigma = 1 % the 199 Hz mode's relative errors are 0.046 (damping) and 0.069 (gain), the 166 Hz
    mode's below 0.008: at 17.5 % the gain's (1.2) exceeds its value and the damping's (0.8) does not;
    at 30 % both do (1.4, 2.1), and the damping, checked first, is named. The 166 Hz mode passes both.
    """
    st = with_modes((166.0, 0.01, -0.16), (199.0, 1.5, -0.5))
    theta = st.theta_of(st.scenario.gimbal)
    f = np.arange(5.0, 191.0, 5.0)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        fit = fit_structure(exact(st, theta, f, rel_sigma=rel_sigma), st)
    messages = [str(w.message) for w in caught if issubclass(w.category, ConfigWarning) and "resolve" in str(w.message)]
    se, th = fit.standard_errors, fit.theta
    rel = se / np.abs(th)
    assert rel[2] < 0.5 and rel[3] < 0.5  # 166 Hz resolved
    k = {"damping": 5, "gain": 6}[what]
    assert rel[k] > 1.0 and (what == "damping" or rel[5] < 1.0)
    assert messages == [f"gimbal.modes[1] ({th[4]:.4g} Hz): its {what}'s standard error {se[k]:.3g} exceeds its "
                        f"value {abs(th[k]):.3g}; the data do not resolve 2 modes"]
    assert "(199 Hz)" in messages[0]
    assert fit.resolved is False
    # The warning points at the caller of fit_structure, not at a line inside ident/fit.py. (Not "== this
    # file": under mutation testing a trampoline frame sits between the two.)
    assert not any(Path(w.filename).match("gimbalstab/ident/fit.py") for w in caught)


# --- the linear start, against an independent Sanathanan-Koerner iteration -------------------------------


def sanathanan_koerner(frf: FRFEstimate, st: PlantStructure) -> np.ndarray:
    """The modes (f Hz, zeta) of the module docstring's iteration, run to its fixed point.

    B(z) / (A_known(z) A_m(z)), deg B = deg(A_known A_m) - 1 and A_m monic of degree 2 N, fitted
    by linear least squares weighted by 1 / (sigma |A_known A_m,prev|), from A_m,prev = 1, until
    A_m stops changing to 1e-14 of its coefficients.
    """
    T, N = frf.period, st.modes
    z = np.exp(2j * np.pi * frf.frequency_hz * T)
    A_known = np.polyval(np.poly(st.known_poles()), z)
    n_b = len(st.known_poles()) + 2 * N
    a = np.zeros(2 * N)  # A_m(z) = z^2N + a_(2N-1) z^(2N-1) + ... + a_0
    A_prev = np.ones(len(z))
    for _ in range(200):
        w = 1.0 / (frf.sigma * np.abs(A_known * A_prev))
        # B(z) - G A_known (A_m(z) - z^2N) = G A_known z^2N, in the unknowns (b_0..b_(n_b-1), a_0..a_(2N-1)).
        V_b = np.vander(z, n_b, increasing=True)
        V_a = np.vander(z, 2 * N, increasing=True) * (-frf.response * A_known)[:, None]
        M = np.hstack([V_b, V_a]) * w[:, None]
        rhs = frf.response * A_known * z ** (2 * N) * w
        x = np.linalg.lstsq(np.vstack([M.real, M.imag]), np.concatenate([rhs.real, rhs.imag]), rcond=None)[0]
        a_new = x[n_b:]
        A_prev = np.polyval(np.concatenate([[1.0], a_new[::-1]]), z)
        done = np.max(np.abs(a_new - a)) <= 1e-14 * np.max(np.abs(a_new))
        a = a_new
        if done:
            break
    s = np.log(np.roots(np.concatenate([[1.0], a[::-1]])).astype(complex)) / T
    s = s[s.imag > 0]
    return np.array(sorted((abs(v) / (2 * np.pi), -v.real / abs(v)) for v in s))


def test_the_start_on_a_noisy_frf_is_the_sanathanan_koerner_fixed_point() -> None:
    """Two modes with 5 % noise: the start's modes are those of the iteration run to its fixed point.

    The module stops when the coefficients of A_m change by less than 1e-10 of themselves; for an
    iteration contracting at a rate below 1/2 the start's coefficients are then within 1e-10 of the
    fixed point's. The roots here are simple and well separated: a relative change of the
    coefficients moves s = ln z / T by at most 0.6 of it relative to |s| (sum |c_k| |z|^k / |z A_m'(z) ln z|),
    so f = |s| / 2 pi moves by 6e-11 and zeta = -Re s / |s| by 6e-11 / zeta = 3e-9 at zeta = 0.02:
    rtol 1e-9 on f and 5e-9 on zeta.
    """
    s = two_mode()
    st = PlantStructure(scenario=s, modes=2, friction_damping=False)
    theta = st.theta_of(s.gimbal)
    f = np.arange(5.0, 475.0, 10.0)
    G = st.response(theta, f)
    sigma = 0.05 * np.abs(G)
    rng = np.random.default_rng(3)
    frf = frf_of(st, G + sigma / np.sqrt(2.0) * (rng.standard_normal(len(f)) + 1j * rng.standard_normal(len(f))), f,
                 sigma=sigma)
    fit = quiet_fit(frf, st)
    want = sanathanan_koerner(frf, st)
    got = fit.start[1:7].reshape(2, 3)
    np.testing.assert_allclose(got[:, 0], want[:, 0], rtol=1e-9)
    np.testing.assert_allclose(got[:, 1], want[:, 1], rtol=5e-9)

