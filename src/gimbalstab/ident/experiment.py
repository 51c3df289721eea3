"""The identification experiment: a known excitation injected at the motor command in closed loop.

A gimbal's rigid body is a free integrator, so it drifts open loop; the experiment runs
under a stabilising low-gain PI, with the excitation r added to its command. What a DSP
logger would keep is kept: ``t, r, u, z`` at the loop rate, with u the command applied
after saturation and z the gyro-error reading of eq. (3).
"""

from __future__ import annotations

import csv
import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from gimbalstab.controllers import FixedGainController, InjectionController
from gimbalstab.design.pi_notch import PINotchSpec
from gimbalstab.errors import ConfigError, SimulationError
from gimbalstab.ident.excitation import Excitation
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
        stabilising controller, the config hash; plain JSON data.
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
    progress: Callable[[float], None] | None = None,
) -> SimResult:
    """``plant`` under the stabilising PI with ``r`` (V, shape (N,)) added to its command, for N samples.

    Raises
    ------
    SimulationError
        The loop diverged.
    """
    inner = experiment_controller(scenario, kp=kp, integral_corner_hz=integral_corner_hz)
    ctrl = InjectionController(inner, excitation=r, saturation=scenario.actuator.saturation)
    res = simulate(plant, ctrl, duration=len(r) * plant.period, rng=rng, progress=progress, engine="reference")
    if res.diverged_at is not None:
        raise SimulationError(f"the experiment's loop diverged at t = {res.diverged_at:.4g} s; lower kp or the "
                              "excitation's rms")
    return res


def run_experiment(
    scenario: Scenario,
    excitation: Excitation,
    *,
    rng: np.random.Generator,
    kp: float = DEFAULT_KP,
    integral_corner_hz: float = DEFAULT_INTEGRAL_CORNER_HZ,
    config_hash: str = "",
    progress: Callable[[float], None] | None = None,
) -> ExperimentLog:
    """Run the experiment on the simulator: friction, base motion and gyro noise as configured.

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
    config_hash
        Recorded in the sidecar (the CLI passes the hash of the loaded config).
    progress
        Called with the fraction done.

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
    res = injected_loop(scenario, sampled_plant(scenario), excitation.r, rng=rng, kp=kp,
                        integral_corner_hz=integral_corner_hz, progress=progress)
    n = len(res.time)
    u_max = scenario.actuator.saturation
    saturated = float(np.mean(np.abs(res.control) >= u_max))
    spec = excitation.spec
    meta = {
        "excitation": {
            "signal": spec.signal, "band_hz": [spec.band_low_hz, spec.band_high_hz], "rms": spec.rms,
            "period_s": spec.period_s, "periods": spec.periods, "lines": int(len(excitation.lines_hz)),
        },
        "controller": {"kind": "pi", "kp": kp, "integral_corner_hz": integral_corner_hz},
        "saturated_fraction": saturated,
        "config_hash": config_hash,
    }
    return ExperimentLog(t=res.time, r=excitation.r[:n].copy(), u=res.control, z=res.measurement, period=T, meta=meta)
