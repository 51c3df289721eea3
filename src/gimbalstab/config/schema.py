"""pydantic models of the TOML layout: structure, types and finiteness.

Physical ranges live in :mod:`gimbalstab.params`, where the Python API checks them
too; this module only guarantees that every table and key is known and typed.
"""

from __future__ import annotations

import dataclasses
import functools
import typing
from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, ValidationError, create_model

from gimbalstab import params
from gimbalstab.config.datafiles import read_json_table, read_two_columns
from gimbalstab.config.faults import FaultTable, build_faults
from gimbalstab.errors import ConfigError
from gimbalstab.model import build_model, zoh
from gimbalstab.model.friction import registry
from gimbalstab.model.friction.registry import FrictionLawEntry


class _Table(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True, frozen=True, allow_inf_nan=True)


class Mode(_Table):
    frequency_hz: float
    damping: float
    modal_gain: float


class Lti(_Table):
    """[gimbal.lti]: arrays are checked (flat, rectangular, finite, SISO) by params.LtiBodyParams."""

    num: list[Any] = []
    den: list[Any] = []
    A: list[Any] = []
    B: list[Any] = []
    C: list[Any] = []
    D: list[Any] = []
    outputs: list[str] = []
    los_output: str = ""
    bearing_output: str = ""
    file: str = ""  # a JSON object with any of the keys above, relative to the config file


class Gimbal(_Table):
    inertia: float | None = None  # None only with lti (the loader drops the preset's)
    modes: list[Mode] | None = None
    lti: Lti | None = None


class Gyro(_Table):
    model: Literal["second_order", "ideal"] = "second_order"
    frequency_hz: float
    damping: float
    scale_factor: float
    error_gain: float
    transport_delay: float = 0.0


class Actuator(_Table):
    amplifier_gain: float
    torque_constant: float
    saturation: float
    electrical_pole_hz: float = 0.0


class PsdTable(_Table):
    file: str


class Sinusoids(_Table):
    amplitudes: list[float]
    frequencies_hz: list[float]
    phases_deg: list[float]
    random_phases: bool


class Recorded(_Table):
    file: str


class BaseMotion(_Table):
    gain: float
    lead_time_constant: float
    frequency1_hz: float
    damping1: float
    frequency2_hz: float
    damping2: float
    drive_psd: float
    model: Literal["shaped", "psd_table", "sinusoids", "recorded"]
    psd_table: PsdTable
    sinusoids: Sinusoids
    recorded: Recorded


class InertialGyro(_Table):
    angle_random_walk: float
    bias_sigmas: list[float]
    bias_time_constants: list[float]
    rate_quantum: float
    scale_factor_error: float


class GyroNoise(_Table):
    model: Literal["white", "inertial"]
    psd: float
    inertial: InertialGyro


class Estimator(_Table):
    process_noise_psd: float
    measurement_noise_psd: float
    friction_time_constant: float


class Regulator(_Table):
    control_weight: float
    mode_weight: float = 0.0
    control_lowpass_hz: float = 0.0


class Sampling(_Table):
    period: float
    substeps: int
    delay: float = 0.0
    near_nyquist_warning: bool = True


class Simulation(_Table):
    duration: float
    seed: int
    discard: float
    step_rate: float
    step_duration: float


class Monitor(_Table):
    window: int
    false_alarm: float
    variance_margin: float
    reset_after: int


class BaseGyro(_Table):
    enabled: bool
    psd: float
    coulomb_torque: float
    smoothing_rate: float
    viscous_coefficient: float
    lead_time: float


class ScenarioFile(_Table):
    gimbal: Gimbal
    gyro: Gyro
    actuator: Actuator
    friction: dict[str, Any]  # its layout comes from the friction-law registry: scenario_file_model()
    base_motion: BaseMotion
    gyro_noise: GyroNoise
    estimator: Estimator
    regulator: Regulator
    sampling: Sampling
    simulation: Simulation
    monitor: Monitor
    base_gyro: BaseGyro
    faults: list[FaultTable] = []
    selftune: dict[str, Any] = {}  # read and checked by `gimbalstab selftune` (config.selftune); others ignore it


def law_table_defaults(table: type) -> dict[str, Any]:
    """A law's ``[friction.<law>]`` table as its parameter dataclass's defaults (the registry gives every field one)."""
    return dataclasses.asdict(table())


def with_law_tables(doc: dict[str, Any]) -> dict[str, Any]:
    """``doc`` (a preset) with the default table of each registered law it lacks, so a config may set its keys."""
    friction = dict(doc.get("friction", {}))
    for e in registry.laws():
        if e.table is not None and e.name not in friction:
            friction[e.name] = law_table_defaults(e.table)
    return {**doc, "friction": friction}


def _law_table(table: type) -> tuple[type, Any]:
    """A ``[friction.<law>]`` model from the law's parameter dataclass: its fields, types and defaults."""
    hints = typing.get_type_hints(table)
    fields: dict[str, Any] = {name: (hints[name], v) for name, v in law_table_defaults(table).items()}
    model = create_model(table.__name__, __base__=_Table, **fields)
    return model, model()


@functools.cache
def _scenario_file_model(laws: tuple[FrictionLawEntry, ...]) -> type[ScenarioFile]:
    tables = {e.name: _law_table(e.table) for e in laws if e.table is not None}
    fields: dict[str, Any] = {
        "law": (Literal[tuple(e.name for e in laws)], ...),
        "relative_rate": (Literal["los", "bearing"], ...),
        "coulomb_torque": (float, ...),
        "smoothing_rate": (float, ...),
        **tables,
    }
    friction = create_model("Friction", __base__=_Table, **fields)
    return create_model("ScenarioFile", __base__=ScenarioFile, friction=(friction, ...))


def scenario_file_model() -> type[ScenarioFile]:
    """The TOML layout with ``[friction]`` derived from the friction-law registry as it is now.

    ``law`` is one of the registered names and each law's ``[friction.<law>]`` sub-table has
    its parameter dataclass's fields; a sub-table whose fields all have defaults may be left out.
    """
    return _scenario_file_model(registry.laws())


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
    "monitor": params.MonitorParams,
    "base_gyro": params.BaseGyroParams,
}


def key_path(loc: typing.Sequence[str | int]) -> str:
    """A TOML key path from its parts, with array indices as ``[i]``: ``gimbal.modes[1].damping``."""
    out = ""
    for part in loc:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out


def _first_error(exc: ValidationError) -> ConfigError:
    err = exc.errors()[0]
    key = key_path(err["loc"])
    kind = err["type"]
    if kind == "extra_forbidden":
        return ConfigError("unknown key", key=key)
    if kind == "missing":
        return ConfigError("required key is missing", key=key)
    return ConfigError(f"{err['msg']}, found {err.get('input')!r}", key=key)


def build_scenario(data: dict[str, Any]) -> params.Scenario:
    """Validate a merged TOML document and build the frozen :class:`~gimbalstab.params.Scenario`."""
    try:
        doc = scenario_file_model().model_validate(data)
    except ValidationError as exc:
        raise _first_error(exc) from None
    dumped = {name: getattr(doc, name).model_dump() for name in _TARGETS if name != "gimbal"}
    dumped["friction"] = _law_tables(dumped["friction"])
    tables: dict[str, Any] = {
        name: _gimbal(doc.gimbal) if name == "gimbal" else _construct(target, dumped[name], name)
        for name, target in _TARGETS.items()
    }
    scenario = params.Scenario(**tables)
    _check_sampled_plant(scenario)
    check_step_test(scenario)
    build_faults(doc.faults, period=scenario.sampling.period)  # checked here, built by load_faults
    return scenario


def _check_sampled_plant(scenario: params.Scenario) -> None:
    """Refuse a plant whose response over one sample overflows (``gimbal.inertia = 1e-300``), naming the gimbal key.

    Each value may be in its range and the product not: the sampled model is built from
    1/J, the modal gains and the period, and an inf in it is found here rather than as
    "A must be finite" in the first command that samples the plant.
    """
    g = scenario.gimbal
    try:
        with np.errstate(all="ignore"):
            zoh(build_model(gimbal=g, gyro=scenario.gyro, actuator=scenario.actuator,
                            estimator=scenario.estimator).design, scenario.sampling.period)
    except ConfigError as exc:
        if exc.key not in ("A", "B", "C", "D"):
            raise
        rigid, modal = 1.0 / g.inertia, sum(abs(m.modal_gain) for m in g.modes)
        key = "gimbal.lti" if g.lti is not None else "gimbal.inertia" if rigid >= modal else "gimbal.modes"
        raise ConfigError(
            f"the plant sampled at sampling.period = {scenario.sampling.period:g} s overflows (its response over one "
            f"sample is not finite): 1/J = {rigid:.3g} and the modes' |modal_gain| sum to {modal:.3g} "
            "(rad/s)/(in-oz s), far out of any gimbal's range", key=key) from None


def _gimbal(table: Gimbal) -> params.GimbalParams:
    """[gimbal]: the blocks (inertia and modes), or one LTI model ([gimbal.lti]) and its modal form."""
    if table.lti is None:
        if table.inertia is None:
            raise ConfigError("required key is missing (or give the plant as [gimbal.lti])", key="gimbal.inertia")
        return typing.cast(params.GimbalParams,
                           _construct(params.GimbalParams, table.model_dump(exclude_none=True), "gimbal"))
    values = table.lti.model_dump()
    file = values.pop("file")
    given = _lti_file(file, values) if file else {}
    try:
        return params.GimbalParams.from_lti(params.LtiBodyParams(**{**values, **given}))
    except ConfigError as exc:
        if exc.key in given:
            raise ConfigError(f"{file}: {exc}", key="gimbal.lti.file") from None
        raise exc.with_prefix("gimbal.lti") from None


def _lti_file(file: str, table: dict[str, Any]) -> dict[str, Any]:
    """The keys of ``[gimbal.lti]`` that its JSON ``file`` holds; a key in both is refused."""
    data = read_json_table(file, key="gimbal.lti.file")
    for name in data:
        if name not in table:
            raise ConfigError(f"{file}: unknown key {name!r}; expected some of {', '.join(table)}",
                              key="gimbal.lti.file")
        if table[name] not in ([], ""):
            raise ConfigError(f"is given in the table and in {file}: give it once", key=f"gimbal.lti.{name}")
    return data


#: The shortest step test (Fig. 8) that can show a rise and a settling, in sample periods.
MIN_STEP_SAMPLES = 20


def check_step_test(scenario: params.Scenario) -> None:
    """Refuse a step test (Fig. 8) that cannot be measured: a zero command, or too few samples.

    Raises
    ------
    ConfigError
        Naming ``simulation.step_rate`` or ``simulation.step_duration``.

    Examples
    --------
    >>> from gimbalstab.config import load_scenario
    >>> import warnings; warnings.simplefilter("ignore")
    >>> load_scenario(overrides={"simulation": {"step_rate": 0.0}})
    Traceback (most recent call last):
    ...
    gimbalstab.errors.ConfigError: simulation.step_rate: must be non-zero: the step test (Fig. 8) measures the response relative to it, found 0.0
    """
    sim, period = scenario.simulation, scenario.sampling.period
    if sim.step_rate == 0.0:
        raise ConfigError(
            f"must be non-zero: the step test (Fig. 8) measures the response relative to it, found {sim.step_rate!r}",
            key="simulation.step_rate",
        )
    shortest = MIN_STEP_SAMPLES * period
    if sim.step_duration < shortest * (1.0 - 1e-12):
        raise ConfigError(
            f"must cover at least {MIN_STEP_SAMPLES} samples of sampling.period = {period:g} s "
            f"({shortest:g} s) for the step test to show a rise and a settling, found {sim.step_duration:g} s",
            key="simulation.step_duration",
        )


# Sub-tables whose data come from a CSV file, read only when the parent's ``model`` selects them:
# (table, sub-table) -> (data fields, column description).
DATA_FILES: dict[tuple[str, str], tuple[tuple[str, str], str]] = {
    ("base_motion", "psd_table"): (("frequency_hz", "psd"), "frequency (Hz), one-sided PSD ((rad/s)^2/Hz)"),
    ("base_motion", "recorded"): (("time", "rate"), "time (s), base rate (rad/s)"),
}
FILE_KEYS = tuple((table, sub, "file") for table, sub in DATA_FILES)


def _construct(target: type, data: dict[str, Any], key: str) -> Any:
    """Build dataclass ``target`` from a validated table, recursing into sub-tables.

    A sub-table named in :data:`DATA_FILES` has its CSV read when its parent's ``model``
    selects it. Every ConfigError gets the TOML key path ``key`` put before it.
    """
    hints = typing.get_type_hints(target)
    kwargs: dict[str, Any] = {}
    for name, value in data.items():
        where = f"{key}.{name}"
        item = _tuple_item(hints[name])
        if isinstance(value, list) and item is not None:  # an array of tables, e.g. [[gimbal.modes]]
            kwargs[name] = tuple(_construct(item, dict(v), f"{where}[{i}]") for i, v in enumerate(value))
        elif isinstance(value, dict) and dataclasses.is_dataclass(hints[name]):
            value = dict(value)
            spec = DATA_FILES.get((key, name))
            if spec is not None and data.get("model") == name:
                (col1, col2), columns = spec
                value[col1], value[col2] = read_two_columns(value["file"], key=f"{where}.file", columns=columns)
            kwargs[name] = _construct(hints[name], value, where)
        else:
            kwargs[name] = value
    try:
        return target(**kwargs)
    except ConfigError as exc:
        raise _file_key(exc, target, kwargs).with_prefix(key) from None


def _law_tables(friction: dict[str, Any]) -> dict[str, Any]:
    """``[friction]`` with the sub-tables of laws beyond FRICTION_LAWS built and moved to ``tables``."""
    out, tables = dict(friction), []
    for e in registry.laws():
        if e.table is not None and e.name not in params.FRICTION_LAWS:
            tables.append((e.name, _construct(e.table, out.pop(e.name), f"friction.{e.name}")))
    if tables:
        out["tables"] = tuple(tables)
    return out


def _tuple_item(hint: Any) -> type | None:
    """The dataclass T of a ``tuple[T, ...]`` field, else None."""
    args = typing.get_args(hint)
    if typing.get_origin(hint) is tuple and len(args) == 2 and args[1] is Ellipsis and dataclasses.is_dataclass(args[0]):
        return typing.cast(type, args[0])
    return None


def _file_key(exc: ConfigError, target: type, kwargs: dict[str, Any]) -> ConfigError:
    """Name the file, not the data field it filled, when a table's CSV data are out of range."""
    meta = {f.name: f.metadata for f in dataclasses.fields(target)}
    if exc.key in meta and meta[exc.key].get("from_file"):
        return ConfigError(f"{kwargs.get('file')}: {exc.key} {exc.message}", key="file")
    return exc
