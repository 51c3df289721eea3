"""Read a sweep spec TOML file into a :class:`gimbalstab.sweep.spec.SweepSpec`.

pydantic checks the structure (known keys, types, one of the distribution names); the
frozen dataclasses of :mod:`gimbalstab.sweep.spec` check the values. Every error names
its TOML key path, e.g. ``parameters."gimbal.inertia".std``.
"""

from __future__ import annotations

import copy
import difflib
import warnings
from pathlib import Path
from typing import Annotated, Any, Literal, Union

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from gimbalstab.config.design_file import default_pi_design, load_design
from gimbalstab.config.designs import load_pi_design
from gimbalstab.config.loader import SINGLE_MODE_KEYS, load_scenario, read_toml
from gimbalstab.design.pi_notch import PINotchSpec
from gimbalstab.errors import ConfigError, ConfigWarning
from gimbalstab.params import Scenario
from gimbalstab.sweep.sampling import is_modal_form_key, sweepable_keys
from gimbalstab.sweep.spec import (
    DEFAULT_MAX_SATURATION,
    DEFAULT_METRICS,
    Choice,
    Distribution,
    Grid,
    MAX_RUNS,
    LogUniform,
    Normal,
    Parameter,
    SweepSpec,
    Tolerance,
    Uniform,
)


class _Table(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True, frozen=True)


class _Uniform(_Table):
    distribution: Literal["uniform"]
    low: float
    high: float


class _Normal(_Table):
    distribution: Literal["normal"]
    mean: float | None = None  # default: the nominal value
    std: float


class _LogUniform(_Table):
    distribution: Literal["log-uniform"]
    low: float
    high: float


class _Tolerance(_Table):
    distribution: Literal["tolerance"]
    percent: float


class _List(_Table):
    distribution: Literal["list"]
    values: list[float]


class _Grid(_Table):
    distribution: Literal["grid"]
    values: list[float] | None = None
    start: float | None = None
    stop: float | None = None
    num: int | None = None


_Dist = Annotated[
    Union[_Uniform, _Normal, _LogUniform, _Tolerance, _List, _Grid], Field(discriminator="distribution")
]


class _ScenarioRef(_Table):
    preset: str = "brassboard"
    config: str | None = None
    overrides: dict[str, dict[str, Any]] = Field(default_factory=dict)


class _SpecFile(_Table):
    samples: int
    seed: int | None = None
    mode: Literal["nominal", "redesign"] = "nominal"
    controllers: list[str] = Field(default_factory=lambda: ["lqg"])
    pi_notch_design: str | None = None
    design: str | None = None
    max_saturation_fraction: float = DEFAULT_MAX_SATURATION
    metrics: list[str] = Field(default_factory=lambda: list(DEFAULT_METRICS))
    duration: float | None = None
    scenario: _ScenarioRef = Field(default_factory=_ScenarioRef)
    parameters: dict[str, _Dist] = Field(default_factory=dict)


_TAGS = {"uniform", "normal", "log-uniform", "tolerance", "list", "grid"}


def _key(parts: list[str]) -> str:
    return ".".join(f'"{p}"' if "." in p or " " in p else p for p in parts)


def _first_error(exc: ValidationError) -> ConfigError:
    errors = exc.errors()
    # a misspelt key also leaves the right one missing: name the misspelling
    err = next((e for e in errors if e["type"] == "extra_forbidden"), errors[0])
    loc = [str(part) for part in err["loc"]]
    if len(loc) >= 3 and loc[0] == "parameters" and loc[2] in _TAGS:
        del loc[2]  # the discriminated-union branch is not part of the TOML path
    key = _key(loc)
    kind = err["type"]
    if kind == "extra_forbidden":
        return ConfigError("unknown key", key=key)
    if kind == "missing":
        return ConfigError("required key is missing", key=key)
    if kind in ("union_tag_invalid", "union_tag_not_found"):
        return ConfigError(f"distribution must be one of {', '.join(sorted(_TAGS))}", key=key)
    return ConfigError(f"{err['msg']}, found {err.get('input')!r}", key=key)


def _merge(base: dict[str, Any], override: dict[str, Any]) -> dict[str, Any]:
    out = copy.deepcopy(base)
    for key, value in override.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = _merge(out[key], value)
        else:
            out[key] = value
    return out


def _scenario(ref: _ScenarioRef, *, folder: Path) -> Scenario:
    config = None if ref.config is None else folder / ref.config
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConfigWarning)  # warned once below, for the nominal plant
        load_scenario(config, preset=ref.preset)
    try:
        return load_scenario(config, preset=ref.preset, overrides=ref.overrides or None)
    except ConfigError as exc:
        raise exc.with_prefix("scenario.overrides") from None


def _grid(d: _Grid, key: str) -> Grid:
    has_values = d.values is not None
    has_range = any(v is not None for v in (d.start, d.stop, d.num))
    if has_values == has_range:
        raise ConfigError("a grid needs either values, or start, stop and num", key=key)
    if d.values is not None:
        return Grid(values=tuple(d.values))
    if d.start is None or d.stop is None or d.num is None:
        raise ConfigError("a grid range needs start, stop and num", key=key)
    if d.num < 1:
        raise ConfigError(f"empty grid: num must be >= 1, found {d.num}", key=f"{key}.num")
    if d.num > MAX_RUNS:  # refused before its values are made (1e8 of them took 5 GB)
        raise ConfigError(f"must be at most {MAX_RUNS:,}, a sweep's runs per controller, found {d.num:,}", key=f"{key}.num")
    if d.num > 1 and not d.stop > d.start:
        raise ConfigError(f"empty range: need start < stop, found start = {d.start}, stop = {d.stop}", key=f"{key}.stop")
    return Grid(values=tuple(float(v) for v in np.linspace(d.start, d.stop, d.num)))


def _distribution(d: Any, *, nominal: float, key: str) -> Distribution:
    if isinstance(d, _Uniform):
        return Uniform(low=d.low, high=d.high)
    if isinstance(d, _Normal):
        return Normal(mean=nominal if d.mean is None else d.mean, std=d.std)
    if isinstance(d, _LogUniform):
        return LogUniform(low=d.low, high=d.high)
    if isinstance(d, _Tolerance):
        return Tolerance(percent=d.percent)
    if isinstance(d, _List):
        return Choice(values=tuple(d.values))
    return _grid(d, key)


def _parameter(key: str, d: Any, known: dict[str, float]) -> Parameter:
    where = f'parameters."{key}"'
    if key not in known:
        table, _, name = key.partition(".")
        if table == "gimbal" and name in SINGLE_MODE_KEYS and f"gimbal.modes[0].{SINGLE_MODE_KEYS[name]}" in known:
            new = f"gimbal.modes[0].{SINGLE_MODE_KEYS[name]}"
            raise ConfigError(f"unknown key path {key!r}; the modes are swept by index, as {new!r}", key=where)
        close = difflib.get_close_matches(key, list(known), n=1)
        hint = f"; did you mean {close[0]!r}?" if close else f"; expected a float key of the scenario such as {next(iter(known))!r}"
        raise ConfigError(f"unknown key path {key!r}{hint}", key=where)
    try:
        dist = _distribution(d, nominal=known[key], key=where)
    except ConfigError as exc:
        if exc.key is not None and exc.key.startswith(where):
            raise
        raise exc.with_prefix(where) from None
    return Parameter(key=key, nominal=known[key], distribution=dist)


def load_sweep_spec(path: Path, *, overrides: dict[str, Any] | None = None) -> SweepSpec:
    """Read and validate a sweep spec.

    Parameters
    ----------
    path
        The spec TOML file. A ``scenario.config`` in it is read relative to its folder.
    overrides
        Values merged over the file's, by the same key paths (the CLI's ``--samples``
        and ``--duration``). They are part of the spec, so they change its hash.

    Raises
    ------
    ConfigError
        Naming the TOML key path of the first bad value: an unknown key path, a
        negative standard deviation, an empty range, ...

    Examples
    --------
    >>> from gimbalstab.sweep import example_path
    >>> spec = load_sweep_spec(example_path(), overrides={"samples": 4})
    >>> spec.n_runs, [p.key for p in spec.parameters][:2]
    (4, ['friction.coulomb_torque', 'gimbal.inertia'])
    """
    path = Path(path)
    data = read_toml(path, what="sweep spec")
    if overrides:
        data = _merge(data, overrides)
    try:
        doc = _SpecFile.model_validate(data)
    except ValidationError as exc:
        raise _first_error(exc) from None
    base = _scenario(doc.scenario, folder=path.parent)
    known = sweepable_keys(base)
    chosen = None if doc.design is None else load_design(path.parent / doc.design, option="design")
    if chosen is not None:
        chosen.check(base, option="design")
        if chosen.family == "pi-notch" and doc.pi_notch_design is not None:
            raise ConfigError("names a PI + notch design, and so does pi_notch_design: give one", key="design")
    if chosen is not None and chosen.pi_spec is not None:
        pi_notch: PINotchSpec | None = chosen.pi_spec
    else:
        pi_notch = _pi_design(doc.pi_notch_design, base, folder=path.parent) if "pi-notch" in doc.controllers else None
    if base.gimbal.lti is not None:
        fixed = next((key for key in doc.parameters if is_modal_form_key(key)), None)
        if fixed is not None:
            raise ConfigError(f"cannot vary {fixed!r}: the plant is given as [gimbal.lti], whose inertia and modes "
                              "are that model's modal form; vary the other tables, or give the plant as "
                              "gimbal.inertia and [[gimbal.modes]]", key=f'parameters."{fixed}"')
    parameters = tuple(_parameter(key, d, known) for key, d in doc.parameters.items())
    return SweepSpec(
        base=base,
        parameters=parameters,
        samples=doc.samples,
        controllers=tuple(doc.controllers),
        mode=doc.mode,
        metrics=tuple(doc.metrics),
        duration=base.simulation.duration if doc.duration is None else doc.duration,
        seed=doc.seed,
        pi_notch=pi_notch,
        lqg_form=chosen.form if chosen is not None and chosen.family == "lqg" else None,
        max_saturation_fraction=doc.max_saturation_fraction,
    )


def _pi_design(ref: str | None, base: Scenario, *, folder: Path) -> PINotchSpec:
    """The PI + notch design a spec names (relative to the spec's folder), or one designed for its scenario."""
    if ref is None:
        return default_pi_design(base)
    try:
        return load_pi_design(folder / ref)
    except ConfigError as exc:
        raise ConfigError(exc.message if exc.key is None else str(exc), key="pi_notch_design") from None
