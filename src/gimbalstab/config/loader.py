"""Read the built-in preset, overlay a user's TOML file, and validate the result."""

from __future__ import annotations

import copy
import dataclasses
import math
import tomllib
from importlib import resources
from pathlib import Path
from typing import Any

from gimbalstab import params
from gimbalstab.config.schema import build_scenario
from gimbalstab.errors import ConfigError

PRESETS = ("brassboard",)


def preset_path(name: str = "brassboard") -> Path:
    """Path of a built-in preset TOML file."""
    if name not in PRESETS:
        raise ConfigError(f"unknown preset {name!r}; expected one of {', '.join(PRESETS)}")
    return Path(str(resources.files("gimbalstab.config") / "presets" / f"{name}.toml"))


def _read_toml(path: Path) -> dict[str, Any]:
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ConfigError(f"config file not found: {path}") from None
    except (IsADirectoryError, PermissionError, UnicodeDecodeError) as exc:
        raise ConfigError(f"cannot read config file {path}: {exc.__class__.__name__}") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path} is not valid TOML: {exc}") from None


def _overlay(base: dict[str, Any], override: dict[str, Any], path: str = "") -> dict[str, Any]:
    merged = copy.deepcopy(base)
    for key, value in override.items():
        where = f"{path}.{key}" if path else key
        if key not in merged:
            raise ConfigError("unknown key", key=where)
        if isinstance(merged[key], dict):
            if not isinstance(value, dict):
                raise ConfigError(f"must be a table, found {value!r}", key=where)
            merged[key] = _overlay(merged[key], value, where)
        else:
            if isinstance(value, dict):
                raise ConfigError("must be a value, found a table", key=where)
            merged[key] = value
    return merged


def load_scenario(
    config: Path | None = None,
    *,
    preset: str = "brassboard",
    overrides: dict[str, Any] | None = None,
) -> params.Scenario:
    """Build a validated scenario from a preset, a user TOML file and in-code overrides.

    Parameters
    ----------
    config
        A TOML file whose keys override any subset of the preset's.
    preset
        The built-in preset to start from.
    overrides
        Nested ``{table: {key: value}}`` applied after ``config`` (used by the CLI's
        ``--duration`` and ``--seed``).

    Raises
    ------
    ConfigError
        Naming the TOML key path of the first bad value.

    Examples
    --------
    >>> s = load_scenario(overrides={"gimbal": {"mode_frequency_hz": 150.0}})
    >>> s.gimbal.mode_frequency_hz
    150.0
    """
    data = _read_toml(preset_path(preset))
    if config is not None:
        data = _overlay(data, _read_toml(Path(config)))
    if overrides:
        data = _overlay(data, overrides)
    return build_scenario(data)


def scenario_to_dict(scenario: params.Scenario) -> dict[str, Any]:
    """The scenario as nested TOML-shaped tables (inf kept as the string ``"inf"`` for JSON)."""
    out: dict[str, Any] = {}
    for f in dataclasses.fields(scenario):
        table = dataclasses.asdict(getattr(scenario, f.name))
        out[f.name] = {k: ("inf" if isinstance(v, float) and math.isinf(v) else v) for k, v in table.items()}
    return out
