"""The ``[selftune]`` table of a config file: the self-tuning LQG's design and its static-offset study.

The layout (every key optional; the rest of the file is an ordinary scenario config)::

    [selftune]
    frequency_range_hz = [107.9, 195.0]  # Hz; default 0.65 to 1.175 times the nominal mode
    grid_points = 16
    mode = 0                              # index into gimbal.modes
    forgetting_factor = 0.999             # (0, 1]
    change_forgetting_factor = 0.98       # (0, 1], the change detector's memory
    change_threshold = 50.0               # nats; inf disables the change detector
    check_points = 3
    max_spectral_radius = 0.995
    check_tolerance_hz = 2.0              # Hz
    max_rms_loss = 0.01

    [selftune.supervisor]
    rate_limit = 200.0                    # Hz/s
    innovation_limit = 2.0
    spread_limit = 2.0                    # Hz
    settle_tolerance = 2.0                # Hz
    min_excitation = 1e-8                 # V^2
    return_time = 0.1                     # s

    [selftune.fallback]
    control_weight = 1e-5                 # (rad/s)^2/V^2
    input_noise_psd = 1e-2                # (in-oz)^2/Hz

    [selftune.static_offsets]
    scales = [0.7, 0.75, 0.8, 0.85, 0.9, 0.95, 1.0, 1.05, 1.1, 1.15]
    seeds = [101, 102, 103, 104]
    duration = 20.0                       # s

    [selftune.drift]                      # `gimbalstab selftune --drift`
    seeds = [101, 102, 103, 104]

    [[selftune.drift.profiles]]           # none given: the four default scenarios
    name = "mode ramp"
    kind = "ramp"                         # "ramp" or "step"
    parameter = "gimbal.modes[0].frequency_hz"  # or "gimbal.inertia"
    start = 2.0                           # s
    end = 12.0                            # s, a ramp's end (a step has none)
    from = 166.0                          # default: the scenario's value
    to = 120.0
    run_time = 14.0                       # s
    levels = 101                          # a ramp's precomputed truth plants
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from pydantic import BaseModel, ConfigDict, Field, ValidationError

from gimbalstab.config.loader import _resolve_files, load_scenario, read_toml
from gimbalstab.config.schema import _first_error
from gimbalstab.errors import ConfigError
from gimbalstab.params import Scenario
from gimbalstab.selftune.drift import DriftProfile
from gimbalstab.selftune.drift_runs import DriftSpec, check_profiles
from gimbalstab.selftune.offsets import StaticOffsetSpec, check_run_length
from gimbalstab.selftune.schedule import check_range
from gimbalstab.selftune.spec import DEFAULT_RANGE_SCALES, FallbackSpec, SelfTuneSpec, SupervisorSpec


class _Table(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True, frozen=True, allow_inf_nan=True)


class _Supervisor(_Table):
    rate_limit: float | None = None
    innovation_limit: float | None = None
    spread_limit: float | None = None
    settle_tolerance: float | None = None
    min_excitation: float | None = None
    return_time: float | None = None


class _Fallback(_Table):
    control_weight: float | None = None
    input_noise_psd: float | None = None


class _StaticOffsets(_Table):
    scales: list[float] | None = None
    seeds: list[int] | None = None
    duration: float | None = None


class _Profile(_Table):
    model_config = ConfigDict(extra="forbid", strict=True, frozen=True, populate_by_name=False)
    name: str | None = None
    kind: str
    parameter: str = "gimbal.modes[0].frequency_hz"
    start: float
    end: float | None = None
    from_: float | None = Field(None, alias="from")
    to: float
    run_time: float
    levels: int | None = None


class _Drift(_Table):
    seeds: list[int] | None = None
    profiles: list[_Profile] | None = None


class _SelfTune(_Table):
    frequency_range_hz: list[float] | None = None
    grid_points: int | None = None
    mode: int | None = None
    forgetting_factor: float | None = None
    change_forgetting_factor: float | None = None
    change_threshold: float | None = None
    check_points: int | None = None
    max_spectral_radius: float | None = None
    check_tolerance_hz: float | None = None
    max_rms_loss: float | None = None
    supervisor: _Supervisor = _Supervisor()
    fallback: _Fallback = _Fallback()
    static_offsets: _StaticOffsets = _StaticOffsets()
    drift: _Drift = _Drift()


def _given(table: BaseModel) -> dict[str, Any]:
    """The keys a table sets, lists as tuples (the dataclasses' defaults stand for the others)."""
    return {k: tuple(v) if isinstance(v, list) else v for k, v in table.model_dump(exclude_none=True).items()
            if not isinstance(v, dict)}


def _parse(data: dict[str, Any]) -> _SelfTune:
    try:
        return _SelfTune.model_validate(data)
    except ValidationError as exc:
        raise _first_error(exc).with_prefix("selftune") from None


def drift_spec(data: dict[str, Any], scenario: Scenario) -> DriftSpec:
    """The validated ``[selftune.drift]`` table (as part of the ``[selftune]`` dict).

    Raises
    ------
    ConfigError
        Naming the key path, e.g. ``selftune.drift.profiles[0].end``.
    """
    doc = _parse(data).drift
    profiles = None
    if doc.profiles is not None:
        built = []
        for i, p in enumerate(doc.profiles):
            keys = {"end_value" if k == "to" else "start_value" if k == "from_" else k: v
                    for k, v in p.model_dump(exclude_none=True).items()}
            keys.setdefault("name", f"{p.kind} of {p.parameter}")
            try:
                built.append(DriftProfile(**keys))
            except ConfigError as exc:
                raise exc.with_prefix(f"selftune.drift.profiles[{i}]") from None
        profiles = tuple(built)
        if not profiles:
            raise ConfigError("must list at least one profile", key="selftune.drift.profiles")
    try:
        spec = DriftSpec(profiles=profiles, **({"seeds": tuple(doc.seeds)} if doc.seeds is not None else {}))
    except ConfigError as exc:
        raise exc.with_prefix("selftune.drift") from None
    check_profiles(scenario, spec.resolved(scenario))
    return spec


def selftune_specs(data: dict[str, Any], scenario: Scenario) -> tuple[SelfTuneSpec, StaticOffsetSpec]:
    """The validated ``[selftune]`` table (as a dict) with the scenario's defaults.

    Raises
    ------
    ConfigError
        Naming the key path, e.g. ``selftune.forgetting_factor``, or
        ``selftune.frequency_range_hz`` for a range without the nominal frequency.
    """
    if scenario.gimbal.lti is not None:
        raise ConfigError("self-tuning schedules designs over a mode's frequency (and drifts a mode or the inertia), "
                          "which a [gimbal.lti] model does not take as parameters: give the plant as gimbal.inertia "
                          "and [[gimbal.modes]]", key="gimbal.lti")
    doc = _parse(data)
    top = _given(doc)
    if "frequency_range_hz" not in top:
        modes, mode = scenario.gimbal.modes, top.get("mode", 0)
        if isinstance(mode, int) and 0 <= mode < len(modes):
            f0 = modes[mode].frequency_hz
            top["frequency_range_hz"] = (DEFAULT_RANGE_SCALES[0] * f0,
                                         min(DEFAULT_RANGE_SCALES[1] * f0, 0.99 * scenario.sampling.nyquist_hz))
        else:
            raise ConfigError(f"the gimbal has {len(modes)} modes, found {mode!r}", key="selftune.mode")
    where = "selftune"
    try:
        where = "selftune.supervisor"
        supervisor = SupervisorSpec(**_given(doc.supervisor))
        where = "selftune.fallback"
        fallback = FallbackSpec(**_given(doc.fallback))
        where = "selftune.static_offsets"
        offsets = StaticOffsetSpec(**_given(doc.static_offsets))
        where = "selftune"
        spec = SelfTuneSpec(**top, supervisor=supervisor, fallback=fallback)
    except ConfigError as exc:
        raise exc.with_prefix(where) from None
    check_range(scenario, spec)
    check_run_length(scenario, offsets)
    return spec, offsets


def load_drift_config(config: Path | None) -> tuple[Scenario, SelfTuneSpec, DriftSpec]:
    """As :func:`load_selftune_config`, with the ``[selftune.drift]`` table instead of the static offsets."""
    scenario, section = _read(config)
    spec, _ = selftune_specs(section, scenario)
    return scenario, spec, drift_spec(section, scenario)


def _read(config: Path | None) -> tuple[Scenario, dict[str, Any]]:
    """The scenario (the brassboard preset overlaid) and the raw ``[selftune]`` table."""
    doc = read_toml(Path(config)) if config is not None else {}
    section = doc.pop("selftune", {})
    if not isinstance(section, dict):
        raise ConfigError(f"must be a table, found {section!r}", key="selftune")
    scenario = load_scenario(overrides=_resolve_files(doc, Path(config).parent)) if config is not None and doc \
        else load_scenario()
    return scenario, section


def load_selftune_config(config: Path | None) -> tuple[Scenario, SelfTuneSpec, StaticOffsetSpec]:
    """A config file's scenario (the brassboard preset overlaid) and its ``[selftune]`` table.

    Examples
    --------
    >>> import warnings; warnings.simplefilter("ignore")
    >>> s, spec, offsets = load_selftune_config(None)
    >>> spec.forgetting_factor, offsets.duration, round(spec.frequency_range_hz[0], 1)
    (0.999, 20.0, 107.9)
    """
    scenario, section = _read(config)
    spec, offsets = selftune_specs(section, scenario)
    return scenario, spec, offsets
