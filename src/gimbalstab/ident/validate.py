"""``validate``: the identified plant simulated on the logged excitation, and how well it fits the log.

The plant runs on the simulator in the experiment's closed loop (the stabilising PI of the
log's sidecar with its rate bias, the logged excitation r added to its command, the same saturation), without
friction, base motion or gyro noise, and optionally with the viscous friction damping the fit
found. Its gyro-error reading is compared with the logged z by the NRMSE fit of MATLAB's
``compare`` (:func:`~gimbalstab.ident.fit.fit_percent`) three ways:

- **time domain**: z over the whole log after the transient;
- **period average**: z averaged over the excitation's periods, so the gyro noise and the
  base motion, which do not repeat from period to period, average out;
- **FRF**: the plant's u-to-z response against the indirect estimate of the log.

Both z pass the FRF estimate's high-pass first (:func:`~gimbalstab.ident.frf.highpass`):
the drift of the LOS rate below the band is the base motion's, which no plant model holds.
No model can fit better than the noise lets it; each figure has a noise limit, the fit a
model that is exactly right would reach on average (first order in the noise):

- time domain: the period average itself, the best any model of the repeating response does;
- period average: 100 (1 - ||e|| / ||z_bar - mean z_bar||), with e = (z_bar,1 - z_bar,2) sqrt(n_1 n_2) / n
  the noise left in the average, z_bar,1 and z_bar,2 the averages of the first n_1 and the last n_2
  of the n periods (not the period-to-period scatter: the leakage of the drift below the band
  nearly cancels between adjacent periods, and the scatter overstates what is left in the mean);
- FRF: the same with G_hat,1 - G_hat,2, the indirect estimates of the two halves (for a periodic
  excitation S_rz / S_ru is the ratio of the period averages' spectra, Z_bar / U_bar).

These are expectations: a fit can pass its limit by chance.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.signal

from gimbalstab.errors import ConfigError
from gimbalstab.ident.experiment import ExperimentLog, injected_loop
from gimbalstab.ident.fit import fit_percent
from gimbalstab.ident.frf import FRFEstimate, highpass
from gimbalstab.ident.identify import frf_of_log
from gimbalstab.ident.model import PlantStructure
from gimbalstab.ident.ratebias import RateBias
from gimbalstab.params import Scenario
from gimbalstab.params_library import ViscousFrictionParams
from gimbalstab.sim import sampled_plant

Array = np.ndarray


@dataclass(frozen=True, kw_only=True)
class ModelComparison:
    """One simulated model against the log.

    Attributes
    ----------
    label
        What was simulated.
    time_percent, period_percent, frf_percent
        NRMSE fits, %: time domain, period average, FRF.
    period_response
        The simulated z averaged over the periods (high-passed), V, shape (P,).
    frequency_response
        The model's u-to-z response at the FRF's lines, V/V, complex shape (L,).
    """

    label: str
    time_percent: float
    period_percent: float
    frf_percent: float
    period_response: Array
    frequency_response: Array


@dataclass(frozen=True, kw_only=True)
class Validation:
    """The identified plant against the log that it was (or was not) fitted to.

    Attributes
    ----------
    models
        The plant alone, then (when given a positive one) the plant with the fitted friction damping.
    noise_limit
        (time, period average, FRF): the fit an exact model would reach on average, %.
    time
        Instants within one period, s, shape (P,).
    measured_period
        The logged z averaged over the periods (high-passed), V, shape (P,).
    frf
        The log's indirect FRF estimate.
    averages
        Periods averaged (after the transient).
    notes
        What was not simulated, and why.
    """

    models: tuple[ModelComparison, ...]
    noise_limit: tuple[float, float, float]
    time: Array
    measured_period: Array
    frf: FRFEstimate
    averages: int
    notes: tuple[str, ...] = ()

    def report(self) -> dict[str, Any]:
        """The fits as plain JSON data, %."""
        return {
            "definition": "fit = 100 (1 - ||y - y_model|| / ||y - mean y||), %, as MATLAB's compare",
            "models": [{"label": m.label, "time_fit_percent": m.time_percent, "period_fit_percent": m.period_percent,
                        "frf_fit_percent": m.frf_percent} for m in self.models],
            "noise_limit": dict(zip(("time_fit_percent", "period_fit_percent", "frf_fit_percent"), self.noise_limit)),
            "periods_averaged": self.averages,
            "lines": int(len(self.frf.frequency_hz)),
            "notes": list(self.notes),
        }


def _controller(meta: dict[str, Any]) -> tuple[float, float]:
    c = meta.get("controller")
    if not isinstance(c, dict) or c.get("kind") != "pi":
        raise ConfigError('needs the stabilising controller as {"kind": "pi", "kp": ..., "integral_corner_hz": ...}, '
                          f"found {c!r}", key="controller")
    kp, corner = c.get("kp"), c.get("integral_corner_hz")
    if not (isinstance(kp, (int, float)) and isinstance(corner, (int, float)) and kp > 0 and corner > 0):
        raise ConfigError(f"needs kp > 0 and integral_corner_hz > 0, found {kp!r}, {corner!r}", key="controller")
    return float(kp), float(corner)


def validate(
    log: ExperimentLog,
    *,
    scenario: Scenario,
    friction_damping: float | None = None,
    progress: Callable[[float], None] | None = None,
) -> Validation:
    """Simulate ``scenario``'s plant on the log's excitation, in its closed loop, and fit it to the log.

    Parameters
    ----------
    log
        An experiment log (its sidecar gives the excitation's band and period and the PI).
    scenario
        The plant to validate, e.g. ``plant.toml`` loaded as a config; its sampling period must be the log's.
    friction_damping
        b, in-oz s/rad: the viscous friction the fit found (``plant.json``'s
        ``parameters.friction_damping``); when positive, the plant is also simulated with it,
        on the config's relative rate.
    progress
        Called with the fraction of the simulations done.

    The simulations leave a base gyro's feed-forward (``[base_gyro]``) off, as
    :func:`~gimbalstab.ident.experiment.run_experiment` does: the log holds none.

    Raises
    ------
    ConfigError
        The periods differ (``sampling.period``), the sidecar has no PI (``controller``), or
        the log is too short or holds no excitation in its band (as for ``identify``).

    Examples
    --------
    A frictionless gimbal with a noiseless gyro is fitted exactly by its own plant:

    >>> import numpy as np
    >>> from gimbalstab.config import load_scenario
    >>> from gimbalstab.ident import ExcitationSpec, design_excitation, run_experiment
    >>> quiet = load_scenario(overrides={"sampling": {"substeps": 4}, "friction": {"coulomb_torque": 0.0},
    ...                                  "gyro_noise": {"psd": 0.0}})
    >>> spec = ExcitationSpec(band_low_hz=10.0, band_high_hz=150.0, rms=1.0, period_s=0.5, periods=8,
    ...                       sample_period=quiet.sampling.period)
    >>> log = run_experiment(quiet, design_excitation(spec), rng=np.random.default_rng(0))
    >>> [round(m.period_percent, 3) for m in validate(log, scenario=quiet).models]
    [100.0]
    """
    T = scenario.sampling.period
    if abs(T - log.period) > 1e-9 * log.period:
        raise ConfigError(f"is {T!r} s, but the log was sampled at {log.period!r} s (its sidecar's period)",
                          key="sampling.period")
    kp, corner = _controller(log.meta)
    bias = RateBias.from_meta(log.meta)
    frf = frf_of_log(log)
    exc = log.meta["excitation"]
    P = int(round(float(exc["period_s"]) / T))
    sos, drop = highpass(low_hz=float(exc["band_hz"][0]), period=T, samples_per_period=P)
    n = len(log.z) // P

    def periods_of(z: Array) -> Array:
        return np.asarray(scipy.signal.sosfilt(sos, z)[drop * P : n * P]).reshape(n - drop, P)

    measured = periods_of(log.z)
    z_bar = measured.mean(axis=0)
    n_d = n - drop
    # the noise left in an average, from the first half of the periods against the second
    n_1 = n_d // 2
    scale = np.sqrt(n_1 * (n_d - n_1)) / n_d
    halves = [measured[:n_1].mean(axis=0), measured[n_1:].mean(axis=0)]
    lines = np.rint(frf.frequency_hz * P * T).astype(int)
    u_periods = periods_of(log.u)
    G_half = [np.fft.rfft(z_h)[lines] / np.fft.rfft(u_periods[sl].mean(axis=0))[lines]  # S_rz / S_ru of each half
              for z_h, sl in zip(halves, (slice(0, n_1), slice(n_1, None)))]
    noise_limit = (
        fit_percent(measured.ravel(), np.tile(z_bar, n_d)),
        float(100.0 * (1.0 - scale * np.linalg.norm(halves[0] - halves[1]) / np.linalg.norm(z_bar - z_bar.mean()))),
        float(100.0 * (1.0 - scale * np.linalg.norm(G_half[0] - G_half[1])
                       / np.linalg.norm(frf.response - frf.response.mean()))),
    )
    runs: list[tuple[str, Scenario, float]] = [("plant", scenario, 0.0)]
    notes: list[str] = []
    if friction_damping is not None and friction_damping > 0:
        viscous = dataclasses.replace(scenario.friction, law="coulomb_viscous", coulomb_torque=0.0,
                                      coulomb_viscous=ViscousFrictionParams(viscous_coefficient=friction_damping))
        runs.append((f"plant + friction damping b = {friction_damping:.4g} in-oz s/rad",
                     dataclasses.replace(scenario, friction=viscous), friction_damping))
    elif friction_damping is not None:
        notes.append(f"the fitted friction damping b = {friction_damping:.4g} in-oz s/rad is not positive; "
                     "the plant was simulated without it")
    models = []
    for i, (label, s, b) in enumerate(runs):

        def part(f: float, i: int = i) -> None:
            if progress is not None:
                progress((i + f) / len(runs))

        plant = sampled_plant(s, friction=b > 0, base_motion=False, gyro_noise=False, base_gyro=False)  # as logged
        res = injected_loop(s, plant, log.r, rng=np.random.default_rng(0), kp=kp, integral_corner_hz=corner,
                            rate_bias=bias, progress=part)
        simulated = periods_of(res.measurement)
        structure = PlantStructure(scenario=s, modes=len(s.gimbal.modes), friction_damping=True)
        G = structure.response(structure.theta_of(s.gimbal, friction_damping=b), frf.frequency_hz)
        models.append(ModelComparison(
            label=label, time_percent=fit_percent(measured.ravel(), simulated.ravel()),
            period_percent=fit_percent(z_bar, simulated.mean(axis=0)), frf_percent=fit_percent(frf.response, G),
            period_response=simulated.mean(axis=0), frequency_response=G))
    return Validation(models=tuple(models), noise_limit=noise_limit, time=np.arange(P) * T, measured_period=z_bar,
                      frf=frf, averages=n_d, notes=tuple(notes))


#: The loop gains |L| that count as "near the crossover" in :func:`closed_loop_bias`.
CROSSOVER_BAND = (1.0 / 3.0, 3.0)


def linear_truth(scenario: Scenario, frequency_hz: Array) -> Array:
    """The u-to-z response of a config's plant as the simulator has it, without its Coulomb friction, V/V, shape (L,).

    The friction's viscous part (``[friction.coulomb_viscous] viscous_coefficient`` when the law is
    ``coulomb_viscous``) is linear and is kept; any other friction is left out. With a
    Coulomb-free viscous law this is the exact response of the simulated loop's plant.
    """
    f = scenario.friction
    b = f.coulomb_viscous.viscous_coefficient if f.law == "coulomb_viscous" else 0.0
    structure = PlantStructure(scenario=scenario, modes=len(scenario.gimbal.modes), friction_damping=True)
    return structure.response(structure.theta_of(scenario.gimbal, friction_damping=b), np.asarray(frequency_hz))


def closed_loop_bias(frf: FRFEstimate, truth: Array) -> dict[str, Any]:
    """The errors of the indirect and the direct estimate against a known response.

    Over the lines near the experiment's crossover (|L| within :data:`CROSSOVER_BAND`, from the
    band's lowest line up to where |L| first drops below its lower end; a mode's resonance
    further up, where |L| rises again, is not the crossover) and over
    the whole band: the rms relative error sqrt(mean |G_hat - G|^2 / |G|^2) of each estimate,
    and the mean of |G_hat - G|^2 / sigma^2 (about 1 for an unbiased estimate, sigma the
    indirect estimate's standard deviation).

    Raises
    ------
    ConfigError
        The FRF has no measured loop gain (it was read from a file).
    """
    if len(frf.sensitivity) != len(frf.frequency_hz):
        raise ConfigError("needs an FRF estimated from a log (its loop gain is measured)", key="frf")
    L = frf.loop_gain
    above = np.logical_and.accumulate(L >= CROSSOVER_BAND[0])  # from the band's start to where |L| first drops
    near = above & (L <= CROSSOVER_BAND[1])
    out: dict[str, Any] = {"crossover_loop_gain": list(CROSSOVER_BAND)}
    for name, keep in (("near_crossover", near), ("band", np.ones(len(L), dtype=bool))):
        G, s = truth[keep], frf.sigma[keep]
        entry: dict[str, Any] = {"lines": int(np.sum(keep)),
                                 "frequency_hz": [float(x) for x in frf.frequency_hz[keep][[0, -1]]] if np.any(keep)
                                 else []}
        for est, values in (("indirect", frf.response[keep]), ("direct", frf.direct[keep])):
            e2 = np.abs(values - G) ** 2
            entry[est] = {"rms_relative_error": float(np.sqrt(np.mean(e2 / np.abs(G) ** 2))) if np.any(keep) else None,
                          "mean_error_over_sigma_squared": float(np.mean(e2 / s**2)) if np.any(keep) else None}
        out[name] = entry
    return out
