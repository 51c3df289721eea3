"""Write a scenario back as TOML: the config of record that a report shows and a run can reload."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from gimbalstab import params
from gimbalstab.config.loader import scenario_to_dict
from gimbalstab.config.schema import FILE_KEYS
from gimbalstab.errors import ConfigError


def scenario_to_toml(scenario: params.Scenario) -> str:
    """The scenario as a TOML document that :func:`gimbalstab.config.load_scenario` reads back.

    Every table and key of the scenario is written, the defaults included, so the text says
    exactly what a run used. Data read from a CSV file are represented by their ``file`` key,
    made absolute (against the working directory, as the loader left it), so the document reads
    back the same data from any directory.

    Examples
    --------
    >>> import tomllib, warnings
    >>> from gimbalstab.config import load_scenario
    >>> with warnings.catch_warnings():
    ...     warnings.simplefilter("ignore")
    ...     s = load_scenario()
    >>> tomllib.loads(scenario_to_toml(s))["gimbal"]["inertia"]
    7.34
    """
    doc = scenario_to_dict(scenario, inf_as_string=False)
    for *tables, key in FILE_KEYS:
        table = doc
        for name in tables:
            table = table[name]
        if table.get(key):
            table[key] = str(Path(table[key]).resolve())
    lines: list[str] = []
    _table(doc, [], lines)
    return "\n".join(lines).strip() + "\n"


def _table(table: dict[str, Any], path: list[str], lines: list[str]) -> None:
    scalars = {k: v for k, v in table.items() if not isinstance(v, dict)}
    if path and (scalars or not table):
        lines += ["", f"[{'.'.join(path)}]"]
    lines += [f"{k} = {_value(v, '.'.join([*path, k]))}" for k, v in scalars.items()]
    for k, v in table.items():
        if isinstance(v, dict):
            _table(v, [*path, k], lines)


def _value(v: Any, key: str) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        return ("inf" if v > 0 else "-inf") if math.isinf(v) else repr(v)
    if isinstance(v, str):
        return json.dumps(v)  # a JSON string is a TOML basic string
    if isinstance(v, list):
        return "[" + ", ".join(_value(x, key) for x in v) + "]"
    raise ConfigError(f"cannot be written as TOML: {type(v).__name__}", key=key)
