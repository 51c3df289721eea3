"""Which plant each run tests: key paths, per-run random streams and parameter draws.

Run ``i`` draws from ``SeedSequence(entropy, spawn_key=(i,))``, which is exactly the
``i``-th child of ``SeedSequence(entropy).spawn(n)``; so its numbers do not depend on
which worker runs it, in which chunk, or in what order.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import typing
from typing import Any

import numpy as np

from gimbalstab.errors import ConfigError
from gimbalstab.params import Scenario, mode_key
from gimbalstab.sweep.spec import Choice, Grid, LogUniform, Normal, Parameter, SweepSpec, Tolerance, Uniform


def sweepable_keys(scenario: Scenario) -> dict[str, float]:
    """Every float parameter of a scenario by key path, with its value.

    Examples
    --------
    >>> from gimbalstab.config import load_scenario
    >>> sweepable_keys(load_scenario())["gimbal.inertia"]
    7.34
    """
    out: dict[str, float] = {}
    for table in dataclasses.fields(scenario):
        obj = getattr(scenario, table.name)
        out.update(_float_fields(obj, table.name))
    for i, mode in enumerate(scenario.gimbal.modes):
        out.update(_float_fields(mode, f"gimbal.modes[{i}]"))
    if scenario.gimbal.lti is not None:  # they are the LTI model's modal form, not parameters of their own
        out = {k: v for k, v in out.items() if not is_modal_form_key(k)}
    return out


def is_modal_form_key(key: str) -> bool:
    """Whether ``key`` is ``gimbal.inertia`` or a mode's key: what a [gimbal.lti] plant derives, not takes.

    Examples
    --------
    >>> is_modal_form_key("gimbal.modes[1].frequency_hz"), is_modal_form_key("gyro.damping")
    (True, False)
    """
    return key == "gimbal.inertia" or mode_key(key) is not None


def _float_fields(obj: Any, prefix: str) -> dict[str, float]:
    hints = typing.get_type_hints(type(obj))
    return {f"{prefix}.{f.name}": float(getattr(obj, f.name)) for f in dataclasses.fields(obj) if hints[f.name] is float}



#: The unit of each sweepable key path (a mode's as ``gimbal.modes[].name``), as in :mod:`gimbalstab.params`.
PARAMETER_UNITS = {
    "gimbal.inertia": "in-oz-s^2",
    "gimbal.modes[].frequency_hz": "Hz",
    "gimbal.modes[].damping": "-",
    "gimbal.modes[].modal_gain": "(rad/s)/(in-oz s)",
    "gyro.frequency_hz": "Hz",
    "gyro.damping": "-",
    "gyro.scale_factor": "V/(rad/s)",
    "gyro.error_gain": "V/V",
    "actuator.amplifier_gain": "A/V",
    "actuator.torque_constant": "in-oz/A",
    "actuator.saturation": "V",
    "friction.coulomb_torque": "in-oz",
    "friction.smoothing_rate": "rad/s",
    "base_motion.gain": "rad/s per unit drive",
    "base_motion.lead_time_constant": "s",
    "base_motion.frequency1_hz": "Hz",
    "base_motion.damping1": "-",
    "base_motion.frequency2_hz": "Hz",
    "base_motion.damping2": "-",
    "base_motion.drive_psd": "1/Hz",
    "gyro_noise.psd": "V^2/Hz",
    "estimator.process_noise_psd": "(in-oz)^2/s",
    "estimator.measurement_noise_psd": "V^2/Hz",
    "estimator.friction_time_constant": "s",
    "regulator.control_weight": "(rad/s)^2/V^2",
    "sampling.period": "s",
    "sampling.delay": "s",
    "simulation.duration": "s",
    "simulation.discard": "s",
    "simulation.step_rate": "rad/s",
    "simulation.step_duration": "s",
}


def parameter_unit(key: str) -> str:
    """The unit of a sweepable key path, "" if not known (a friction law's own parameters, say).

    Examples
    --------
    >>> parameter_unit("gimbal.modes[1].frequency_hz"), parameter_unit("friction.coulomb_torque")
    ('Hz', 'in-oz')
    """
    hit = mode_key(key)
    return PARAMETER_UNITS.get(key if hit is None else f"gimbal.modes[].{hit[1]}", "")


def run_streams(entropy: int, run: int) -> tuple[np.random.Generator, int]:
    """The parameter generator of run ``run`` and the seed of its simulation.

    The simulation of a run is ``simulate(..., rng=np.random.default_rng(seed))``; the
    seed is the one recorded in the results table.
    """
    child = np.random.SeedSequence(entropy, spawn_key=(run,))
    params_ss, sim_ss = child.spawn(2)
    seed = int(sim_ss.generate_state(1, np.uint64)[0])
    return np.random.default_rng(params_ss), seed


def _draw(p: Parameter, rng: np.random.Generator) -> float:
    d = p.distribution
    if isinstance(d, Uniform):
        return float(rng.uniform(d.low, d.high))
    if isinstance(d, Normal):
        return float(rng.normal(d.mean, d.std))
    if isinstance(d, LogUniform):
        return float(math.exp(rng.uniform(math.log(d.low), math.log(d.high))))
    if isinstance(d, Tolerance):
        return float(p.nominal * (1.0 + rng.uniform(-d.percent, d.percent) / 100.0))
    if isinstance(d, Choice):
        return d.values[int(rng.integers(len(d.values)))]
    raise ConfigError(f"cannot draw from a {type(d).__name__}", key=p.key)


def run_values(spec: SweepSpec, entropy: int, run: int) -> tuple[dict[str, float], int]:
    """The parameter values (by key path) and the simulation seed of run ``run``.

    Runs are numbered grid point major: run ``i`` is sample ``i % samples`` of grid
    point ``i // samples`` (C order over the grid axes, in key order).
    """
    if not 0 <= run < spec.n_runs:
        raise ConfigError(f"run {run} is outside 0..{spec.n_runs - 1}", key="samples")
    rng, seed = run_streams(entropy, run)
    values: dict[str, float] = {}
    if spec.grid:
        coords = np.unravel_index(run // spec.samples, spec.grid_shape)
        for p, c in zip(spec.grid, coords):
            if isinstance(p.distribution, Grid):
                values[p.key] = p.distribution.values[int(c)]
    for p in spec.random:
        values[p.key] = _draw(p, rng)
    return values, seed


def _plain(value: Any) -> Any:
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: _plain(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, (tuple, list)):
        return [_plain(v) for v in value]
    if isinstance(value, np.ndarray):  # a design file's gains
        return _plain(value.tolist())
    if isinstance(value, float) and not math.isfinite(value):
        return repr(value)
    return value


def spec_document(spec: SweepSpec) -> dict[str, Any]:
    """The spec as plain JSON data: what the hash covers and the manifest records.

    ``max_saturation_fraction`` is left out: it judges the results, it does not make them.
    """
    doc: dict[str, Any] = _plain(spec)
    doc.pop("max_saturation_fraction", None)
    return doc


def spec_hash(spec: SweepSpec) -> str:
    """SHA-256 of the canonical JSON of the spec (sorted keys, shortest float repr).

    Examples
    --------
    >>> from gimbalstab.config import load_scenario
    >>> s = load_scenario()
    >>> a = SweepSpec(base=s, parameters=(), samples=2, duration=1.0, seed=1)
    >>> spec_hash(a) == spec_hash(SweepSpec(base=s, parameters=(), samples=3, duration=1.0, seed=1))
    False
    """
    text = json.dumps(spec_document(spec), sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()
