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
from gimbalstab.config.faults import build_faults
from gimbalstab.config.schema import FILE_KEYS, ScenarioFile, build_scenario, with_law_tables
from gimbalstab.model.faults import Fault
from gimbalstab.errors import ConfigError, check_readable
from gimbalstab.params_gimbal import written_fields

PRESETS = ("brassboard",)


def preset_path(name: str = "brassboard") -> Path:
    """Path of a built-in preset TOML file."""
    if name not in PRESETS:
        raise ConfigError(f"unknown preset {name!r}; expected one of {', '.join(PRESETS)}")
    return Path(str(resources.files("gimbalstab.config") / "presets" / f"{name}.toml"))


def read_toml(path: Path, *, what: str = "config file") -> dict[str, Any]:
    """A TOML file as a dict; a missing, unreadable or malformed file is a one-line ConfigError.

    A UTF-8 byte-order mark, as some Windows editors write one, is accepted and dropped.
    """
    check_readable(path, what=what)
    try:
        text = path.read_text(encoding="utf-8-sig")
    except FileNotFoundError:
        raise ConfigError(f"{what} not found: {path}") from None
    except (IsADirectoryError, PermissionError, UnicodeDecodeError) as exc:
        raise ConfigError(f"cannot read {what} {path}: {exc.__class__.__name__}") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path} is not valid TOML: {exc}") from None


#: The JSON file of a [gimbal.lti] table; read once, its arrays are what a dump of the scenario writes.
LTI_FILE_KEY = ("gimbal", "lti", "file")


def _resolve_files(doc: dict[str, Any], base: Path) -> dict[str, Any]:
    """Make the data-file paths of a config file relative to that file's directory."""
    for path in (*FILE_KEYS, LTI_FILE_KEY):
        table: Any = doc
        for part in path[:-1]:
            table = table.get(part) if isinstance(table, dict) else None
        if isinstance(table, dict) and isinstance(table.get(path[-1]), str) and table[path[-1]]:
            file = Path(table[path[-1]]).expanduser()
            table[path[-1]] = str(file if file.is_absolute() else base / file)
    return doc


#: Top-level tables the scenario carries unread, for the one command that reads and checks them.
OPAQUE_TABLES = ("selftune",)


def _overlay(base: dict[str, Any], override: dict[str, Any], path: str = "") -> dict[str, Any]:
    merged = copy.deepcopy(base)
    for key, value in override.items():
        where = f"{path}.{key}" if path else key
        if not path and key in OPAQUE_TABLES:
            if not isinstance(value, dict):
                raise ConfigError(f"must be a table, found {value!r}", key=where)
            merged[key] = copy.deepcopy(value)
            continue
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


#: The single-mode keys of ``[gimbal]`` that earlier files use, and the mode key each sets.
SINGLE_MODE_KEYS = {"mode_frequency_hz": "frequency_hz", "mode_damping": "damping", "mode_gain": "modal_gain"}


def _split_single_mode(doc: dict[str, Any]) -> tuple[dict[str, Any], dict[str, Any]]:
    """``doc`` without the single-mode ``[gimbal]`` keys, and those keys as mode keys."""
    gimbal = doc.get("gimbal")
    if not isinstance(gimbal, dict) or not SINGLE_MODE_KEYS.keys() & gimbal.keys():
        return doc, {}
    if "modes" in gimbal:
        old = next(k for k in SINGLE_MODE_KEYS if k in gimbal)
        raise ConfigError(f"give the modes as [[gimbal.modes]] or the single-mode key gimbal.{old}, not both",
                          key="gimbal.modes")
    rest = {k: v for k, v in gimbal.items() if k not in SINGLE_MODE_KEYS}
    mode = {SINGLE_MODE_KEYS[k]: v for k, v in gimbal.items() if k in SINGLE_MODE_KEYS}
    return {**doc, "gimbal": rest}, mode


#: The ``[gimbal]`` keys that describe the path as blocks; ``[gimbal.lti]`` replaces them all.
BLOCK_KEYS = ("inertia", "modes", *SINGLE_MODE_KEYS)


def _split_lti(base: dict[str, Any], override: dict[str, Any]) -> tuple[dict[str, Any], Any]:
    """``override`` without its ``[gimbal.lti]`` table, and that table (None if it has none).

    The blocks and the LTI model are two descriptions of one path: a file gives one of them.
    """
    gimbal = override.get("gimbal")
    if not isinstance(gimbal, dict):
        return override, None
    blocks = [k for k in BLOCK_KEYS if k in gimbal]
    if "lti" not in gimbal:
        if blocks and isinstance(base.get("gimbal"), dict) and "lti" in base["gimbal"]:
            raise ConfigError("the plant is given as [gimbal.lti], whose modal form is its inertia and modes; "
                              "change gimbal.lti instead", key=f"gimbal.{blocks[0]}")
        return override, None
    if blocks:
        raise ConfigError(f"give the plant as [gimbal.lti] or as gimbal.inertia and [[gimbal.modes]], not both; "
                          f"found gimbal.{blocks[0]} too", key="gimbal.lti")
    if not isinstance(gimbal["lti"], dict):
        raise ConfigError(f"must be a table, found {gimbal['lti']!r}", key="gimbal.lti")
    rest = {k: v for k, v in gimbal.items() if k != "lti"}
    return {**override, "gimbal": rest}, copy.deepcopy(gimbal["lti"])


def _overlay_doc(base: dict[str, Any], override: dict[str, Any]) -> dict[str, Any]:
    """:func:`_overlay`, with single-mode ``[gimbal]`` keys applied to the one mode of ``base``.

    A ``[gimbal.lti]`` table in ``override`` replaces the base's plant, blocks or LTI model.
    """
    override, lti = _split_lti(base, override)
    override, mode = _split_single_mode(override)
    merged = _overlay(base, override)
    if lti is not None:
        merged["gimbal"] = {k: v for k, v in merged["gimbal"].items() if k not in BLOCK_KEYS}
        merged["gimbal"]["lti"] = lti
    if mode:
        modes = merged["gimbal"]["modes"]
        if len(modes) != 1:
            key = f"gimbal.{next(k for k, v in SINGLE_MODE_KEYS.items() if v in mode)}"
            raise ConfigError(f"a single-mode key needs exactly one [[gimbal.modes]] entry, found {len(modes)}",
                              key=key)
        modes[0] = _overlay(modes[0], mode, "gimbal.modes[0]")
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
        A TOML file whose keys override any subset of the preset's. A relative data-file
        path in it (``base_motion.psd_table.file``, ``base_motion.recorded.file``)
        resolves against the directory of this file; in ``overrides``, against the
        working directory.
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
    >>> s = load_scenario(overrides={"gimbal": {"modes": [{"frequency_hz": 150.0, "damping": 0.01,
    ...                                                      "modal_gain": -0.16}]}})
    >>> s.gimbal.modes[0].frequency_hz
    150.0
    """
    return build_scenario(_document(config, preset=preset, overrides=overrides))


def _document(config: Path | None, *, preset: str, overrides: dict[str, Any] | None) -> dict[str, Any]:
    data = with_law_tables(read_toml(preset_path(preset)))  # a registered law's table may be set too
    if config is not None:
        data = _overlay_doc(data, _resolve_files(read_toml(Path(config)), Path(config).parent))
    if overrides:
        data = _overlay_doc(data, overrides)
    return data


def load_faults(
    config: Path | None = None,
    *,
    preset: str = "brassboard",
    overrides: dict[str, Any] | None = None,
) -> tuple[Fault, ...]:
    """The ``[[faults]]`` tables of a config, as :func:`load_scenario` reads and checks them (docs/faults.md).

    Examples
    --------
    >>> load_faults(overrides={"faults": [{"kind": "nan", "start": 1.0, "end": 1.05}]})[0].describe()
    'nan, 1-1.05 s'
    """
    data = _document(config, preset=preset, overrides=overrides)
    scenario = build_scenario(data)
    return build_faults(ScenarioFile.model_validate(data).faults, period=scenario.sampling.period)


def scenario_to_dict(scenario: params.Scenario) -> dict[str, Any]:
    """The scenario as nested TOML-shaped tables (inf kept as the string ``"inf"`` for JSON).

    Data read from a CSV file (a PSD table, a base-rate record) are left out: the table's
    ``file`` key stands for them. So are a gimbal's inertia and modes when it has
    ``[gimbal.lti]``: that model is the plant, and they are its modal form.
    """
    return {f.name: _table_to_dict(getattr(scenario, f.name)) for f in dataclasses.fields(scenario)}


def _table_to_dict(table: Any) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for f in written_fields(table):
        v = getattr(table, f.name)
        if f.metadata.get("law_tables"):  # FrictionParams.tables: each (name, table) as its own sub-table
            out.update({name: _table_to_dict(sub) for name, sub in v})
        elif dataclasses.is_dataclass(v):
            out[f.name] = _table_to_dict(v)
        elif isinstance(v, tuple):
            out[f.name] = [_table_to_dict(e) if dataclasses.is_dataclass(e) else e for e in v]
        else:
            out[f.name] = "inf" if isinstance(v, float) and math.isinf(v) else v
    return out
