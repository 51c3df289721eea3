"""pydantic models of the TOML layout: structure, types and finiteness.

Physical ranges live in :mod:`gimbalstab.params`, where the Python API checks them
too; this module only guarantees that every table and key is known and typed.
"""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel, ConfigDict, ValidationError

from gimbalstab import params
from gimbalstab.errors import ConfigError


class _Table(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True, frozen=True, allow_inf_nan=True)


class Gimbal(_Table):
    inertia: float
    mode_gain: float
    mode_frequency_hz: float
    mode_damping: float


class Gyro(_Table):
    frequency_hz: float
    damping: float
    scale_factor: float
    error_gain: float


class Actuator(_Table):
    amplifier_gain: float
    torque_constant: float
    saturation: float


class Friction(_Table):
    coulomb_torque: float
    smoothing_rate: float


class BaseMotion(_Table):
    gain: float
    lead_time_constant: float
    frequency1_hz: float
    damping1: float
    frequency2_hz: float
    damping2: float
    drive_psd: float


class GyroNoise(_Table):
    psd: float


class Estimator(_Table):
    process_noise_psd: float
    measurement_noise_psd: float
    friction_time_constant: float


class Regulator(_Table):
    control_weight: float


class Sampling(_Table):
    period: float
    substeps: int


class Simulation(_Table):
    duration: float
    seed: int
    discard: float
    step_rate: float
    step_duration: float


class ScenarioFile(_Table):
    gimbal: Gimbal
    gyro: Gyro
    actuator: Actuator
    friction: Friction
    base_motion: BaseMotion
    gyro_noise: GyroNoise
    estimator: Estimator
    regulator: Regulator
    sampling: Sampling
    simulation: Simulation


_TARGETS: dict[str, type] = {
    "gimbal": params.GimbalParams,
    "gyro": params.GyroParams,
    "actuator": params.ActuatorParams,
    "friction": params.FrictionParams,
    "base_motion": params.BaseMotionParams,
    "gyro_noise": params.GyroNoiseParams,
    "estimator": params.EstimatorParams,
    "regulator": params.RegulatorParams,
    "sampling": params.SamplingParams,
    "simulation": params.SimulationParams,
}


def _first_error(exc: ValidationError) -> ConfigError:
    err = exc.errors()[0]
    key = ".".join(str(part) for part in err["loc"])
    kind = err["type"]
    if kind == "extra_forbidden":
        return ConfigError("unknown key", key=key)
    if kind == "missing":
        return ConfigError("required key is missing", key=key)
    return ConfigError(f"{err['msg']}, found {err.get('input')!r}", key=key)


def build_scenario(data: dict[str, Any]) -> params.Scenario:
    """Validate a merged TOML document and build the frozen :class:`~gimbalstab.params.Scenario`."""
    try:
        doc = ScenarioFile.model_validate(data)
    except ValidationError as exc:
        raise _first_error(exc) from None
    tables = {}
    for name, target in _TARGETS.items():
        try:
            tables[name] = target(**getattr(doc, name).model_dump())
        except ConfigError as exc:
            raise exc.with_prefix(name) from None
    return params.Scenario(**tables)
