"""The ``[selftune]`` table of a config file: the self-tuning LQG's design and its static-offset study.

The layout (every key optional; the rest of the file is an ordinary scenario config)::

    [selftune]
    frequency_range_hz = [107.9, 195.0]  # Hz; default 0.65 to 1.175 times the nominal mode
    grid_points = 16
    mode = 0                              # index into gimbal.modes
    forgetting_factor = 0.999             # (0, 1]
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
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from pydantic import BaseModel, ConfigDict, ValidationError

from gimbalstab.config.loader import _resolve_files, load_scenario, read_toml
from gimbalstab.config.schema import _first_error
from gimbalstab.errors import ConfigError
from gimbalstab.params import Scenario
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


class _SelfTune(_Table):
    frequency_range_hz: list[float] | None = None
    grid_points: int | None = None
    mode: int | None = None
    forgetting_factor: float | None = None
    check_points: int | None = None
    max_spectral_radius: float | None = None
    check_tolerance_hz: float | None = None
    max_rms_loss: float | None = None
    supervisor: _Supervisor = _Supervisor()
    fallback: _Fallback = _Fallback()
    static_offsets: _StaticOffsets = _StaticOffsets()


def _given(table: BaseModel) -> dict[str, Any]:
    """The keys a table sets, lists as tuples (the dataclasses' defaults stand for the others)."""
    return {k: tuple(v) if isinstance(v, list) else v for k, v in table.model_dump(exclude_none=True).items()
            if not isinstance(v, dict)}


def selftune_specs(data: dict[str, Any], scenario: Scenario) -> tuple[SelfTuneSpec, StaticOffsetSpec]:
    """The validated ``[selftune]`` table (as a dict) with the scenario's defaults.

    Raises
    ------
    ConfigError
        Naming the key path, e.g. ``selftune.forgetting_factor``, or
        ``selftune.frequency_range_hz`` for a range without the nominal frequency.
    """
    try:
        doc = _SelfTune.model_validate(data)
    except ValidationError as exc:
        raise _first_error(exc).with_prefix("selftune") from None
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


def load_selftune_config(config: Path | None) -> tuple[Scenario, SelfTuneSpec, StaticOffsetSpec]:
    """A config file's scenario (the brassboard preset overlaid) and its ``[selftune]`` table.

    Examples
    --------
    >>> import warnings; warnings.simplefilter("ignore")
    >>> s, spec, offsets = load_selftune_config(None)
    >>> spec.forgetting_factor, offsets.duration, round(spec.frequency_range_hz[0], 1)
    (0.999, 20.0, 107.9)
    """
    doc = read_toml(Path(config)) if config is not None else {}
    section = doc.pop("selftune", {})
    if not isinstance(section, dict):
        raise ConfigError(f"must be a table, found {section!r}", key="selftune")
    scenario = load_scenario(overrides=_resolve_files(doc, Path(config).parent)) if config is not None and doc \
        else load_scenario()
    spec, offsets = selftune_specs(section, scenario)
    return scenario, spec, offsets
