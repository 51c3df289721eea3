"""The identification experiment: a known excitation injected at the motor command in closed loop.

A gimbal's rigid body is a free integrator, so it drifts open loop; the experiment runs
under a stabilising low-gain PI, with the excitation r added to its command. The PI also
holds a constant rate command, the rate bias: the gimbal turns steadily, so that the
friction's relative rate never reverses and the Coulomb friction is a constant torque, which
the PI's integrator carries and the FRF does not see. What a DSP logger would keep is kept:
``t, r, u, z`` at the loop rate, with u the command applied after saturation and z the
gyro-error reading of eq. (3), 10 (cmd - K_G gyro rate) + v, cmd = K_G times the rate bias.
"""

from __future__ import annotations

import csv
import dataclasses
import json
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from gimbalstab.controllers import FixedGainController, InjectionController
from gimbalstab.design.pi_notch import PINotchSpec
from gimbalstab.errors import ConfigError, ConfigWarning, SimulationError
from gimbalstab.ident.excitation import Excitation
from gimbalstab.ident.frf import highpass
from gimbalstab.ident.ratebias import (
    RATE_RAMP_S, RateBias, RateCommand, default_rate, loop_settle_s, relative_rate_check,
)
from gimbalstab.params import Scenario
from gimbalstab.sim import SampledPlant, SimResult, sampled_plant, simulate

Array = np.ndarray

#: The stabilising PI's defaults: Kp (V/V) and its integral corner (Hz). On the brassboard the
#: loop crosses over near 2 Hz and stays below |L| = 0.55 at the 166 Hz mode without a notch.
#: A loop this stiff holds the LOS against the friction, so the friction's relative rate follows
#: the base motion and the friction acts on the excitation nearly as a linear damping; with
#: Kp = 0.05 the gimbal is dragged and the mode's damping comes out up to 30 % high.
DEFAULT_KP = 0.3
DEFAULT_INTEGRAL_CORNER_HZ = 1.0

#: Columns of the log, in file order, and their units.
COLUMNS = {"t": "s", "r": "V", "u": "V", "z": "V"}


@dataclass(frozen=True, kw_only=True)
class ExperimentLog:
    """The logged experiment: every signal has shape (N,).

    Attributes
    ----------
    t
        Sample instants, s.
    r
        The injected excitation, V at the motor command.
    u
        The command applied after saturation, V.
    z
        The gyro-error reading 10 (cmd - K_G gyro rate) + v, V (cmd = 0 here).
    period
        T, the loop's sample period, s.
    meta
        The sidecar: excitation (signal, band, rms, period, periods, lines), the
        stabilising controller, the rate bias (rate rad/s, ramp s, lead-in s, travel rad, and the
        friction's relative rate after the dropped periods: its least value in the bias's
        direction, rad/s, and its reversals), the config hash; plain JSON data.
    """

    t: Array
    r: Array
    u: Array
    z: Array
    period: float  # s
    meta: dict[str, Any]

    def save(self, directory: Path, *, stem: str = "experiment") -> list[Path]:
        """Write ``stem.csv`` (t, r, u, z) and ``stem.json`` (strict JSON) into ``directory``."""
        directory.mkdir(parents=True, exist_ok=True)
        data, side = directory / f"{stem}.csv", directory / f"{stem}.json"
        with data.open("w", newline="", encoding="utf-8") as fh:
            w = csv.writer(fh)
            w.writerow(list(COLUMNS))
            for row in zip(self.t, self.r, self.u, self.z):
                w.writerow([repr(float(v)) for v in row])
        sidecar = {"period": self.period, "samples": int(len(self.t)), "units": COLUMNS, **self.meta}
        side.write_text(json.dumps(sidecar, indent=2, allow_nan=False) + "\n", encoding="utf-8")
        return [data, side]


def experiment_controller(scenario: Scenario, *, kp: float, integral_corner_hz: float) -> FixedGainController:
    """The stabilising low-gain PI (no notch), V of u per V of z."""
    spec = PINotchSpec(kp=kp, integral_corner_hz=integral_corner_hz, period=scenario.sampling.period,
                       saturation=scenario.actuator.saturation)
    return FixedGainController(spec.controller())


def injected_loop(
    scenario: Scenario,
    plant: SampledPlant,
    r: Array,
    *,
    rng: np.random.Generator,
    kp: float,
    integral_corner_hz: float,
    rate_bias: RateBias | None = None,
    record_substeps: bool = False,
    progress: Callable[[float], None] | None = None,
) -> SimResult:
    """``plant`` under the stabilising PI with ``r`` (V, shape (N,)) added to its command, for N samples.

    With a ``rate_bias``, the PI tracks it as a rate command (:class:`~gimbalstab.ident.ratebias.RateCommand`)
    from rest, over its lead-in first (no excitation); the result holds the N samples after the
    lead-in, from t = 0, and its ``measurement`` is the rate error the PI read,
    10 (K_G w_k - K_G gyro rate) + v.

    Raises
    ------
    SimulationError
        The loop diverged, or the rate bias drove the PI's input out of its range.
    """
    T = plant.period
    lead = 0 if rate_bias is None else rate_bias.lead_in_samples(T)
    w = np.zeros(lead + len(r)) if rate_bias is None else rate_bias.profile(samples=len(r), period=T)
    offset = scenario.gyro.error_gain * scenario.gyro.scale_factor * w
    inner = experiment_controller(scenario, kp=kp, integral_corner_hz=integral_corner_hz)
    ctrl = InjectionController(RateCommand(inner, offset=offset), excitation=np.concatenate([np.zeros(lead), r]),
                               saturation=scenario.actuator.saturation)
    res = simulate(plant, ctrl, duration=(lead + len(r)) * T, rng=rng, progress=progress, engine="reference",
                   record_substeps=record_substeps)
    if res.diverged_at is not None:
        raise SimulationError(f"the experiment's loop diverged at t = {res.diverged_at - lead * T:.4g} s; lower kp "
                              "or the excitation's rms")
    if inner.n_faults > 0 and np.any(w != 0.0):
        raise SimulationError(f"under the rate bias the PI's rate error left its input range on {inner.n_faults} "
                              "samples; lower the rate bias")
    res = dataclasses.replace(res, measurement=res.measurement + offset[: len(res.measurement)])
    return _after(res, lead * T, samples=lead, substeps=lead * plant.substeps)


def _after(res: SimResult, t0: float, *, samples: int, substeps: int) -> SimResult:
    """``res`` from sample ``samples`` (substep ``substeps``) on, its clocks starting at t0 = 0."""
    if samples == 0:
        return res
    per_sample = {f.name: getattr(res, f.name)[samples:] for f in dataclasses.fields(res)
                  if isinstance(getattr(res, f.name), np.ndarray) and not f.name.startswith("substep")}
    per_substep = {f.name: getattr(res, f.name)[substeps:] for f in dataclasses.fields(res)
                   if f.name.startswith("substep") and len(getattr(res, f.name))}
    per_sample["time"] = per_sample["time"] - t0
    if "substep_time" in per_substep:
        per_substep["substep_time"] = per_substep["substep_time"] - t0
    return dataclasses.replace(res, **per_sample, **per_substep)


def run_experiment(
    scenario: Scenario,
    excitation: Excitation,
    *,
    rng: np.random.Generator,
    kp: float = DEFAULT_KP,
    integral_corner_hz: float = DEFAULT_INTEGRAL_CORNER_HZ,
    rate_bias: float | None = None,
    config_hash: str = "",
    progress: Callable[[float], None] | None = None,
) -> ExperimentLog:
    """Run the experiment on the simulator: friction, base motion and gyro noise as configured.

    A base gyro's friction feed-forward (``[base_gyro]``, docs/base-sensor.md) is left off,
    whatever ``base_gyro.enabled`` says: it is a torque at the plant input that the log's u
    would not hold, and an injection experiment measures the plant from u alone.

    Parameters
    ----------
    scenario
        The gimbal to be measured (its sampling period must be the excitation's).
    excitation
        From :func:`gimbalstab.ident.design_excitation`.
    rng
        Root of the base-motion and gyro-noise streams.
    kp, integral_corner_hz
        The stabilising PI: Kp (V/V) and w_i / 2 pi (Hz).
    rate_bias
        w_0, rad/s: the constant rate the PI holds (:mod:`gimbalstab.ident.ratebias`), reached
        from rest over :data:`~gimbalstab.ident.ratebias.RATE_RAMP_S` and settled before the log
        starts. None (default): :func:`~gimbalstab.ident.ratebias.default_rate`; 0: none.
        The gimbal turns through about w_0 times the experiment's length.
    config_hash
        Recorded in the sidecar (the CLI passes the hash of the loaded config).
    progress
        Called with the fraction done.

    Warns
    -----
    ConfigWarning
        The friction's relative rate reversed after the periods the FRF drops, and the friction
        has a Coulomb part: raise the rate bias.

    Raises
    ------
    ConfigError
        The excitation's sample period is not the config's, or the rate bias is not finite.
    SimulationError
        The loop diverged, or the rate bias's ramp drove the PI's input out of its range.

    Examples
    --------
    >>> import numpy as np
    >>> from gimbalstab.config import load_scenario
    >>> from gimbalstab.ident import ExcitationSpec, design_excitation
    >>> s = load_scenario(overrides={"sampling": {"substeps": 4}})
    >>> e = design_excitation(ExcitationSpec(band_low_hz=5.0, band_high_hz=150.0, rms=0.5, period_s=0.25,
    ...                                      periods=2, sample_period=s.sampling.period))
    >>> run_experiment(s, e, rng=np.random.default_rng(1)).u.shape
    (200,)
    """
    T = scenario.sampling.period
    if abs(excitation.spec.sample_period - T) > 1e-12 * T:
        raise ConfigError(f"the excitation's sample period {excitation.spec.sample_period} s differs from the "
                          f"config's {T} s", key="sampling.period")
    spec = excitation.spec
    rate = default_rate(scenario, excitation) if rate_bias is None else rate_bias
    if isinstance(rate, bool) or not isinstance(rate, (int, float)) or not np.isfinite(rate):
        raise ConfigError(f"must be a finite rate, rad/s, found {rate_bias!r}", key="rate_bias")
    bias = RateBias(rate=float(rate), ramp_s=RATE_RAMP_S if rate else 0.0,
                    lead_in_s=RATE_RAMP_S + loop_settle_s(scenario, kp=kp, integral_corner_hz=integral_corner_hz)
                    if rate else 0.0)
    res = injected_loop(scenario, sampled_plant(scenario, base_gyro=False), excitation.r, rng=rng, kp=kp,
                        integral_corner_hz=integral_corner_hz, rate_bias=bias, record_substeps=True,
                        progress=progress)
    n = len(res.time)
    u_max = scenario.actuator.saturation
    saturated = float(np.mean(np.abs(res.control) >= u_max))
    P = spec.samples_per_period
    drop = highpass(low_hz=spec.band_low_hz, period=T, samples_per_period=P)[1]
    least, reversals = relative_rate_check(res, rate=bias.rate, kept_from=drop * P * T)
    if reversals and scenario.friction.coulomb_torque > 0:
        warnings.warn(f"the friction's relative rate reversed {reversals} times after the first {drop} periods "
                      f"(least {least:.3g} rad/s in the rate bias's direction); the fitted damping then carries the "
                      f"Coulomb friction's; raise the rate bias above {bias.rate:.3g} rad/s", ConfigWarning,
                      stacklevel=2)
    meta = {
        "excitation": {
            "signal": spec.signal, "band_hz": [spec.band_low_hz, spec.band_high_hz], "rms": spec.rms,
            "period_s": spec.period_s, "periods": spec.periods, "lines": int(len(excitation.lines_hz)),
        },
        "controller": {"kind": "pi", "kp": kp, "integral_corner_hz": integral_corner_hz},
        "rate_bias": {**bias.to_meta(), "travel_rad": bias.travel_rad(n * T), "relative_rate_least": least,
                      "relative_rate_reversals": reversals},
        "saturated_fraction": saturated,
        "config_hash": config_hash,
    }
    return ExperimentLog(t=res.time, r=excitation.r[:n].copy(), u=res.control, z=res.measurement, period=T, meta=meta)
