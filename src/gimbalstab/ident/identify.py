"""``identify``: from an experiment log or a measured FRF to a gimbal plant with its uncertainty.

The result carries the physical plant (a :class:`~gimbalstab.params.GimbalParams` that every
command loads), the covariance of the fitted parameters, the fit report, and the FRF it was
fitted to; it writes ``plant.toml`` (a config overlay) and a strict-JSON report.
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from gimbalstab.errors import ConfigError, DesignError, GimbalstabError
from gimbalstab.ident.experiment import ExperimentLog
from gimbalstab.ident.fit import FitResult, fit_structure
from gimbalstab.ident.frf import FRFEstimate, estimate_frf
from gimbalstab.ident.model import PlantStructure
from gimbalstab.model.lti import DiscreteSS, zoh
from gimbalstab.model.plant import build_model
from gimbalstab.params import GimbalParams, Scenario

Array = np.ndarray

#: The largest model order ``modes="auto"`` tries.
MAX_AUTO_MODES = 4

#: The most flexible modes a fit takes, so that a typo (``--modes 100``) is refused before a fit
#: of 300 parameters starts. Each mode adds three; a bench FRF up to Nyquist seldom resolves more
#: than a few (``modes="auto"`` stops at MAX_AUTO_MODES).
MAX_MODES = 8


def check_modes(modes: object) -> int | Literal["auto"]:
    """``modes`` if it is ``"auto"`` or a whole number of modes in [0, :data:`MAX_MODES`].

    Raises
    ------
    ConfigError
        Keyed ``modes``, for anything else (a bool, a float, a string, 100).
    """
    if modes == "auto":
        return "auto"
    if isinstance(modes, bool) or not isinstance(modes, int) or not 0 <= modes <= MAX_MODES:
        raise ConfigError(f"must be an integer in [0, {MAX_MODES}] or 'auto', found {modes!r} (each mode adds three "
                          "parameters to the fit; a bench FRF seldom resolves more than a few)", key="modes")
    return modes


@dataclass(frozen=True, kw_only=True)
class Identification:
    """The identified plant, its uncertainty and the evidence.

    Attributes
    ----------
    gimbal
        The physical plant: J (in-oz-s^2) = K_c K_T / b_0 and every mode (Hz, -, (rad/s)/(in-oz s)).
    fit
        The fitted parameter vector (per volt: b_0 (rad/s^2)/V, f_i Hz, zeta_i, a_i (rad/s^2)/V,
        the friction damping b in-oz s/rad, the delay s), its standard errors and covariance.
    frf
        The FRF the fit used.
    scenario
        The config the fit held fixed (gyro, actuator, sampling), with the identified gimbal in it.
    candidates
        For ``modes="auto"``: (N, BIC) of every order tried; else empty.
    """

    gimbal: GimbalParams
    fit: FitResult
    frf: FRFEstimate
    scenario: Scenario
    candidates: tuple[tuple[int, float], ...] = ()

    def parameter(self, name: str) -> tuple[float, float]:
        """(value, standard error) of a fitted parameter by its name in ``fit.structure.names``."""
        names = self.fit.structure.names
        if name not in names:
            raise ConfigError(f"unknown parameter; expected one of {', '.join(names)}", key=name)
        i = names.index(name)
        return float(self.fit.theta[i]), float(self.fit.standard_errors[i])

    @property
    def rigid_body_gain(self) -> tuple[float, float]:
        """K_c K_T / J and its standard error, (rad/s^2)/V."""
        return self.parameter("rigid_body_gain")

    def response(self, frequency_hz: Array) -> Array:
        """The identified model's u-to-z response of the sampled loop, V/V, complex shape (L,)."""
        return self.fit.structure.response(self.fit.theta, np.asarray(frequency_hz, dtype=float))

    def response_band(self, frequency_hz: Array) -> Array:
        """Standard deviation of :meth:`response` from cov(theta) (first order), V/V, shape (L,)."""
        f = np.asarray(frequency_hz, dtype=float)
        theta, st = self.fit.theta, self.fit.structure
        G0 = st.response(theta, f)
        J = np.empty((len(f), len(theta)), dtype=complex)
        for k in range(len(theta)):
            h = 1e-6 * max(abs(theta[k]), 1e-9)
            t = theta.copy()
            t[k] += h
            J[:, k] = (st.response(t, f) - G0) / h
        var = np.real(np.einsum("lk,kj,lj->l", J.conj(), self.fit.covariance, J))
        return np.asarray(np.sqrt(np.clip(var, 0.0, None)))

    def sampled_plant(self) -> DiscreteSS:
        """The identified frictionless plant u (V) -> [LOS rate, gyro rate] (rad/s), ZOH at the loop's period."""
        s = self.scenario
        m = build_model(gimbal=self.gimbal, gyro=s.gyro, actuator=s.actuator, estimator=s.estimator)
        return zoh(m.plant(), s.sampling.period)

    def to_frd(self) -> Any:
        """The measured FRF (u to z) as a python-control ``FrequencyResponseData`` (omega in rad/s)."""
        try:
            import control
        except ImportError:
            raise GimbalstabError("to_frd() needs python-control; install it with: pip install "
                                  "'gimbalstab[control]'") from None
        return control.frd(self.frf.response, 2.0 * np.pi * self.frf.frequency_hz, dt=self.frf.period)

    def to_ss(self) -> Any:
        """The identified plant as a python-control ``StateSpace`` (continuous, u -> [LOS rate, gyro rate])."""
        s = self.scenario
        return build_model(gimbal=self.gimbal, gyro=s.gyro, actuator=s.actuator, estimator=s.estimator).to_control()

    def report(self) -> dict[str, Any]:
        """The fit report as strict-JSON data: every parameter with its standard error, and the fit's figures."""
        st = self.fit.structure
        kckt = st.torque_gain
        b0, b0_se = self.rigid_body_gain
        physical: dict[str, Any] = {"inertia": {"value": kckt / b0, "standard_error": kckt * b0_se / b0**2,
                                                "unit": "in-oz-s^2"}, "modes": []}
        for i, mode in enumerate(self.gimbal.modes):
            f_se = self.parameter(f"modes[{i}].frequency_hz")[1]
            z_se = self.parameter(f"modes[{i}].damping")[1]
            a_se = self.parameter(f"modes[{i}].gain_per_volt")[1]
            physical["modes"].append({
                "frequency_hz": {"value": mode.frequency_hz, "standard_error": f_se, "unit": "Hz"},
                "damping": {"value": mode.damping, "standard_error": z_se, "unit": "1"},
                "modal_gain": {"value": mode.modal_gain, "standard_error": a_se / kckt, "unit": "(rad/s)/(in-oz s)"},
            })
        return _finite({
            "parameters": {n: {"value": float(v), "standard_error": float(e)}
                           for n, v, e in zip(st.names, self.fit.theta, self.fit.standard_errors)},
            "covariance": self.fit.covariance.tolist(),
            "start": self.fit.start.tolist(),
            "physical": physical,
            "modes": st.modes,
            "chi2_reduced": self.fit.chi2_reduced,
            "fit_percent": self.fit.fit_percent,
            "bic": self.fit.bic,
            "lines": int(len(self.frf.frequency_hz)),
            "averages": self.frf.averages,
            "band_hz": [float(self.frf.frequency_hz[0]), float(self.frf.frequency_hz[-1])],
            "coherence_median": float(np.nanmedian(self.frf.coherence)) if np.any(np.isfinite(self.frf.coherence))
            else None,
            "candidates": [{"modes": n, "bic": b} for n, b in self.candidates],
        })


def _finite(obj: Any) -> Any:
    """``obj`` with every non-finite float replaced by None, for strict JSON."""
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_finite(v) for v in obj]
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def frf_of_log(log: ExperimentLog, *, band_hz: tuple[float, float] | None = None,
               check_coherence: bool = True) -> FRFEstimate:
    """The indirect FRF of a log, over its sidecar's band (or ``band_hz``), one excitation period per segment."""
    exc = log.meta.get("excitation", {})
    band = band_hz if band_hz is not None else (float(exc["band_hz"][0]), float(exc["band_hz"][1]))
    P = int(round(float(exc["period_s"]) / log.period))
    return estimate_frf(r=log.r, u=log.u, z=log.z, period=log.period, samples_per_period=P, band_hz=band,
                        check_coherence=check_coherence)


def identify(
    data: ExperimentLog | FRFEstimate,
    *,
    scenario: Scenario,
    modes: int | Literal["auto"],
    fit_delay: bool = False,
    friction_damping: bool = True,
    band_hz: tuple[float, float] | None = None,
) -> Identification:
    """Fit the gimbal's physical structure to a closed-loop experiment log or a measured FRF.

    Parameters
    ----------
    data
        A log from :func:`~gimbalstab.ident.run_experiment` or
        :func:`~gimbalstab.ident.logfile.load_log`, or an FRF (u to z, V/V).
    scenario
        The config: its gyro, actuator gains and sampling are held fixed.
    modes
        N, the number of flexible modes, or ``"auto"``: among the N in 0..4 whose every mode's
        damping and gain exceed their standard errors, the one of least BIC (chi^2 + p ln(2 L), chi^2
        weighted by the FRF's own standard deviations, L lines, p parameters).
    fit_delay
        Fit the computation delay in [0, T] instead of taking the config's.
    friction_damping
        Fit the viscous damping that friction dithered by base motion adds (see
        :mod:`gimbalstab.ident.model`); it is reported, and not written to the plant.
    band_hz
        (low, high), Hz, the lines to use (default: the excitation's band).

    Examples
    --------
    >>> import numpy as np
    >>> from gimbalstab.config import load_scenario
    >>> from gimbalstab.ident import ExcitationSpec, design_excitation, run_experiment
    >>> s = load_scenario(overrides={"sampling": {"substeps": 4}})
    >>> e = design_excitation(ExcitationSpec(band_low_hz=5.0, band_high_hz=190.0, rms=2.0, period_s=1.0,
    ...                                      periods=6, sample_period=s.sampling.period))
    >>> result = identify(run_experiment(s, e, rng=np.random.default_rng(1)), scenario=s, modes=1)
    >>> bool(abs(result.gimbal.modes[0].frequency_hz - 166.0) < 1.0)
    True
    """
    modes = check_modes(modes)  # before the FRF is estimated
    frf = frf_of_log(data, band_hz=band_hz) if isinstance(data, ExperimentLog) else data
    if modes == "auto":
        candidates: list[tuple[int, float]] = []
        best: FitResult | None = None
        for n in range(MAX_AUTO_MODES + 1):
            try:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    trial = fit_structure(frf, PlantStructure(scenario=scenario, modes=n, fit_delay=fit_delay,
                                                              friction_damping=friction_damping))
            except ConfigError:
                continue
            candidates.append((n, trial.bic))
            if trial.resolved and (best is None or trial.bic < best.bic):
                best = trial
        if best is None:
            raise DesignError("no model order from 0 to 4 modes fits this FRF")
        fit = fit_structure(frf, best.structure)  # again, so that its warnings reach the caller
    else:
        candidates = []
        fit = fit_structure(frf, PlantStructure(scenario=scenario, modes=modes, fit_delay=fit_delay,
                                                friction_damping=friction_damping))
    gimbal = fit.structure.gimbal(fit.theta)
    sampling = scenario.sampling
    if fit_delay:
        sampling = dataclasses.replace(sampling, delay=fit.structure.split(fit.theta)[2])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the identified plant repeats the config's Nyquist warnings
        identified = dataclasses.replace(scenario, gimbal=gimbal, sampling=sampling)
    return Identification(gimbal=gimbal, fit=fit, frf=frf, scenario=identified, candidates=tuple(candidates))


def plant_toml(result: Identification, *, source: str = "") -> str:
    """``plant.toml``: the identified [gimbal] and the [gyro], [actuator] and [sampling] it assumed.

    It is a config overlay: ``gimbalstab design --config plant.toml`` (and every other command)
    loads it over the preset. Each fitted value carries its standard error in a comment.
    """
    rep = result.report()
    phys = rep["physical"]
    s = result.scenario
    lines = [
        f"# Identified by gimbalstab identify{' from ' + source if source else ''}: {rep['modes']} mode(s), "
        f"FRF fit {rep['fit_percent']:.1f} %, reduced chi-square {rep['chi2_reduced']:.3g}.",
        "# Each fitted value is followed by its standard error. Tables not given come from the preset.",
    ]
    if result.fit.structure.friction_damping:
        b, b_se = result.parameter("friction_damping")
        lines.append(f"# The friction acted on the excitation as a viscous damping b = {b:.4g} +- {b_se:.2g} in-oz s/rad "
                     "(not part of the plant).")
    lines += ["", "[gimbal]",
              f"inertia = {phys['inertia']['value']!r}  # J, in-oz-s^2, +- {phys['inertia']['standard_error']:.3g}"]
    for m in phys["modes"]:
        lines += ["", "[[gimbal.modes]]",
                  f"frequency_hz = {m['frequency_hz']['value']!r}  # Hz, +- {m['frequency_hz']['standard_error']:.3g}",
                  f"damping = {m['damping']['value']!r}  # +- {m['damping']['standard_error']:.3g}",
                  f"modal_gain = {m['modal_gain']['value']!r}  # (rad/s)/(in-oz s), "
                  f"+- {m['modal_gain']['standard_error']:.3g}"]
    if not phys["modes"]:
        lines += ["modes = []"]
    g, a, p = s.gyro, s.actuator, s.sampling
    lines += ["", "[gyro]  # held fixed by the fit", f'model = "{g.model}"', f"frequency_hz = {g.frequency_hz!r}",
              f"damping = {g.damping!r}", f"scale_factor = {g.scale_factor!r}", f"error_gain = {g.error_gain!r}",
              "", "[actuator]  # held fixed by the fit", f"amplifier_gain = {a.amplifier_gain!r}",
              f"torque_constant = {a.torque_constant!r}", f"saturation = {a.saturation!r}",
              "", "[sampling]", f"period = {p.period!r}", f"substeps = {p.substeps!r}",
              f"delay = {p.delay!r}" + ("  # fitted" if result.fit.structure.fit_delay else ""), ""]
    return "\n".join(lines)
