"""The fit of the physical structure to a measured FRF: a linear start, then weighted least squares.

1. **Start** (no guess needed from the user). A Sanathanan-Koerner iteration fits
   B(z) / (A_known(z) A_m(z)) to the FRF, with A_known the poles the config fixes (the
   rigid body's z = 1 and the gyro's pair) and A_m of degree 2N the modes'; each iteration
   is a linear least-squares problem weighted by 1 / (sigma |A_known A_m,prev|). The modes'
   frequencies and dampings come from the roots of A_m (s = ln z / T); with the poles held,
   the model is linear in the gains, which a second linear least-squares problem gives.
2. **Fit.** :func:`scipy.optimize.least_squares` minimises sum |G(theta) - G_hat|^2 / sigma^2
   over the structure of :class:`~gimbalstab.ident.model.PlantStructure`; sigma is the
   FRF's standard deviation, which the coherence sets (for an open-loop estimate
   sigma^2 = |G|^2 (1 - gamma^2) / (n_d gamma^2)).
3. **Uncertainty.** cov(theta) = s^2 (J^T J)^-1 at the optimum, J the Jacobian of the
   weighted residuals and s^2 = max(1, chi^2 / (2 L - p)): the weights are the FRF's own
   standard deviations, so s^2 = 1 unless the model fits worse than the noise explains, when
   the excess is charged to the parameters. An FRF read from a file, whose number of averages
   is unknown, knows its sigma only up to a factor: then s^2 is the reduced chi-square.
"""

from __future__ import annotations

import dataclasses
import warnings
from dataclasses import dataclass

import numpy as np
import scipy.optimize

from gimbalstab.errors import ConfigError, ConfigWarning
from gimbalstab.ident.frf import FRFEstimate
from gimbalstab.ident.model import PlantStructure
from gimbalstab.threads import one_blas_thread

Array = np.ndarray

#: The damping a mode the linear fit cannot place starts from.
UNRESOLVED_DAMPING = 0.05

#: Damping ratio bounds of the fit.
DAMPING_BOUNDS = (1e-5, 2.0)


@dataclass(frozen=True, kw_only=True)
class FitResult:
    """The optimum, its uncertainty and how well it fits.

    Attributes
    ----------
    structure
        What was fitted.
    theta, standard_errors
        The parameters (names in ``structure.names``) and their standard errors, shape (p,).
    covariance
        cov(theta), shape (p, p).
    start
        The linear fit's parameters that the optimiser started from, shape (p,).
    chi2_reduced
        sum of squared weighted residuals / (2 L - p); near 1 when the model explains the FRF
        to within its noise.
    fit_percent
        100 (1 - ||G - G_hat|| / ||G_hat - mean G_hat||), the NRMSE fit on the FRF, %.
    bic
        chi^2 + p ln(2 L), the Bayesian information criterion ``modes="auto"`` minimises.
    resolved
        Whether every mode's damping and gain exceed their standard errors.
    """

    structure: PlantStructure
    theta: Array
    standard_errors: Array
    covariance: Array
    start: Array
    chi2_reduced: float
    fit_percent: float
    bic: float
    resolved: bool


def fit_percent(measured: Array, model: Array) -> float:
    """The NRMSE fit of MATLAB's ``compare``: 100 (1 - ||y - y_model|| / ||y - mean y||), %.

    100 % is a perfect fit, 0 % no better than the mean of the data; it is negative when the
    model is worse than that. ``measured`` and ``model`` have the same shape (real or complex).

    Examples
    --------
    >>> import numpy as np
    >>> y = np.array([1.0, 2.0, 3.0])
    >>> fit_percent(y, y), fit_percent(y, np.full(3, 2.0))
    (100.0, 0.0)
    """
    y, y_model = np.asarray(measured), np.asarray(model)
    if y.shape != y_model.shape:
        raise ConfigError(f"measured and model must have the same shape, found {y.shape} and {y_model.shape}",
                          key="model")
    return float(100.0 * (1.0 - np.linalg.norm(y - y_model) / np.linalg.norm(y - y.mean())))


def _sk_modes(frf: FRFEstimate, structure: PlantStructure, *, iterations: int = 30) -> Array:
    """(N, 2) array of (f_i Hz, zeta_i) from the Sanathanan-Koerner fit, sorted by frequency."""
    N = structure.modes
    if N == 0:
        return np.zeros((0, 2))
    T = frf.period
    zk = np.exp(2j * np.pi * frf.frequency_hz * T)
    known = structure.known_poles()
    A_known = np.prod(zk[:, None] - known[None, :], axis=1)
    n_num = len(known) + 2 * N  # strictly proper: numerator of degree n - 1
    G, w = frf.response, 1.0 / frf.sigma
    Zn = zk[:, None] ** np.arange(n_num)[None, :]
    Zd = zk[:, None] ** np.arange(2 * N)[None, :]
    c = np.zeros(2 * N)
    prev = np.ones(len(zk))
    for _ in range(iterations):
        weight = w / np.abs(A_known * prev)
        M = np.hstack([Zn, -(G * A_known)[:, None] * Zd]) * weight[:, None]
        rhs = G * A_known * zk ** (2 * N) * weight
        sol = np.linalg.lstsq(np.vstack([M.real, M.imag]), np.concatenate([rhs.real, rhs.imag]), rcond=None)[0]
        c_new = sol[n_num:]
        prev = zk ** (2 * N) + Zd @ c_new
        if np.allclose(c_new, c, rtol=1e-10, atol=0.0):
            break
        c = c_new
    roots = np.roots(np.concatenate([[1.0], c[::-1]]))
    s = np.log(roots.astype(complex)) / T
    pairs = s[s.imag > 0]
    pairs = pairs[np.argsort(-np.abs(pairs.real / np.abs(pairs)))][-N:]  # the N most lightly damped
    f = np.abs(pairs) / (2.0 * np.pi)
    zeta = np.clip(-pairs.real / np.abs(pairs), *DAMPING_BOUNDS)
    found = np.column_stack([f, zeta])
    while len(found) < N:  # real roots hold no mode: start the missing ones where the fit misses most
        partial = dataclasses.replace(structure, modes=len(found))
        theta = _gains(frf, partial, found, structure.scenario.sampling.delay)
        miss = np.abs(partial.response(theta, frf.frequency_hz) - frf.response) / frf.sigma
        for fm in found[:, 0]:
            miss[np.abs(frf.frequency_hz - fm) < 0.05 * fm] = -1.0
        found = np.vstack([found, [frf.frequency_hz[int(np.argmax(miss))], UNRESOLVED_DAMPING]])
    return found[np.argsort(found[:, 0])]


def _gains(frf: FRFEstimate, structure: PlantStructure, modes: Array, delay: float) -> Array:
    """b_0 and every a_i by linear least squares, the poles held (the model is linear in the gains)."""
    N = structure.modes
    tail = ([0.0] if structure.friction_damping else []) + ([delay] if structure.fit_delay else [])

    def theta_of(b0: float, gains: Array) -> Array:
        return np.array([b0, *np.column_stack([modes, gains]).ravel(), *tail]) if N else np.array([b0, *tail])

    rigid = structure.response(theta_of(1.0, np.zeros(N)), frf.frequency_hz)
    cols = [rigid]
    for i in range(N):
        e = np.zeros(N)
        e[i] = 1.0
        cols.append(structure.response(theta_of(1.0, e), frf.frequency_hz) - rigid)
    M = np.column_stack(cols) / frf.sigma[:, None]
    rhs = frf.response / frf.sigma
    x = np.linalg.lstsq(np.vstack([M.real, M.imag]), np.concatenate([rhs.real, rhs.imag]), rcond=None)[0]
    b0 = float(x[0])
    if not b0 > 0:  # poles too far from the data's (too few modes): start from the lowest line's magnitude
        b0 = float(np.abs(frf.response[0]) / np.abs(rigid[0]))
    return theta_of(b0, x[1:])


def _by_frequency(theta: Array, structure: PlantStructure) -> Array:
    """The permutation of theta that puts the modes in increasing frequency."""
    idx = np.arange(len(theta))
    modes = np.argsort(theta[1 : 1 + 3 * structure.modes : 3], kind="stable")
    idx[1 : 1 + 3 * structure.modes] = (1 + 3 * modes[:, None] + np.arange(3)[None, :]).ravel()
    return idx


def _residuals(theta: Array, frf: FRFEstimate, structure: PlantStructure) -> Array:
    e = (structure.response(theta, frf.frequency_hz) - frf.response) / (frf.sigma / np.sqrt(2.0))
    return np.concatenate([e.real, e.imag])


def fit_structure(frf: FRFEstimate, structure: PlantStructure) -> FitResult:
    """Fit ``structure`` to ``frf`` from the linear start; see the module docstring.

    The fit runs with the BLAS on one thread (:func:`gimbalstab.threads.one_blas_thread`):
    its matrix exponentials are of a few states, and on a busy 2-core machine a threaded
    BLAS made a fit 40 times slower.

    Parameters
    ----------
    frf
        The measured FRF with its standard deviation.
    structure
        The model order and what is fixed.

    A mode the linear fit does not find starts at the line the model with the others misses
    most; a mode whose damping's or gain's standard error exceeds its value gives a :class:`ConfigWarning`.

    Raises
    ------
    ConfigError
        More parameters than the FRF has real values.
    """
    T = frf.period
    p = len(structure.names)
    if 2 * len(frf.frequency_hz) <= p:
        raise ConfigError(f"{structure.modes} modes need more than {p // 2} lines; the FRF has "
                          f"{len(frf.frequency_hz)}", key="modes")
    with one_blas_thread():
        return _fit(frf, structure, T)


def _fit(frf: FRFEstimate, structure: PlantStructure, T: float) -> FitResult:
    p = len(structure.names)
    delay0 = T / 2.0 if structure.fit_delay else structure.scenario.sampling.delay
    start = _gains(frf, structure, _sk_modes(frf, structure), delay0)
    nyq = 0.5 / T
    fd = [-np.inf] if structure.friction_damping else []
    lo = [1e-12] + [0.0, DAMPING_BOUNDS[0], -np.inf] * structure.modes + fd + ([0.0] if structure.fit_delay else [])
    hi = [np.inf] + [nyq, DAMPING_BOUNDS[1], np.inf] * structure.modes + [-v for v in fd] + (
        [T] if structure.fit_delay else [])
    x0 = np.clip(start, np.array(lo) + 1e-12 * np.abs(start), hi)
    sol = scipy.optimize.least_squares(_residuals, x0, bounds=(lo, hi), x_scale="jac", args=(frf, structure),
                                       xtol=1e-12, ftol=1e-12, gtol=1e-12, max_nfev=200 * p)
    order = _by_frequency(sol.x, structure)
    theta, jac = sol.x[order], sol.jac[:, order]
    m = len(sol.fun)
    chi2 = float(sol.fun @ sol.fun)
    dof = max(m - p, 1)
    s2 = chi2 / dof
    JtJ = jac.T @ jac
    cov = np.linalg.pinv(JtJ) * (s2 if frf.averages == 0 else max(1.0, s2))  # 0: sigma known only in shape
    se = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    fit = fit_percent(frf.response, structure.response(theta, frf.frequency_hz))
    resolved = True
    for i in range(structure.modes):
        j = 1 + 3 * i
        for k, what in ((j + 1, "damping"), (j + 2, "gain")):  # the frequency's error is never that large
            if se[k] > abs(theta[k]):
                resolved = False
                warnings.warn(f"gimbal.modes[{i}] ({theta[j]:.4g} Hz): its {what}'s standard error {se[k]:.3g} "
                              f"exceeds its value {abs(theta[k]):.3g}; the data do not resolve {structure.modes} modes",
                              ConfigWarning, stacklevel=3)
                break
    return FitResult(structure=structure, theta=theta, standard_errors=se, covariance=cov, start=start,
                     chi2_reduced=s2, fit_percent=fit, bic=chi2 + p * np.log(m),
                     resolved=resolved)
