"""Write a scenario back as TOML: the config of record that a report shows and a run can reload."""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path
from typing import Any

from gimbalstab import params
from gimbalstab.config.schema import FILE_KEYS
from gimbalstab.errors import ConfigError
from gimbalstab.params_gimbal import written_fields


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
    doc = _plain(scenario)
    for *tables, key in FILE_KEYS:
        table = doc
        for name in tables:
            table = table[name]
        if table.get(key):
            table[key] = str(Path(table[key]).resolve())
    return dumps_toml(doc)


def _plain(value: Any) -> Any:
    """Dataclasses as dicts (without the fields read from a file), tuples as lists; floats kept."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        out: dict[str, Any] = {}
        for f in written_fields(value):
            if f.metadata.get("law_tables"):  # FrictionParams.tables: each (name, table) as its own sub-table
                out.update({name: _plain(sub) for name, sub in getattr(value, f.name)})
            else:
                out[f.name] = _plain(getattr(value, f.name))
        return out
    if isinstance(value, tuple | list):
        return [_plain(v) for v in value]
    return value


def dumps_toml(doc: dict[str, Any]) -> str:
    """A nested dict of tables, arrays of tables and values as a TOML document.

    Values may be bools, ints, floats (inf and NaN included), strings and lists of them; a
    non-empty list of dicts becomes an array of tables (``[[a.b]]``).

    Raises
    ------
    ConfigError
        Keyed by the path of a value TOML cannot hold.

    Examples
    --------
    >>> print(dumps_toml({"a": {"x": 1.5, "modes": [{"f": 2.0}, {"f": 3.0}]}}), end="")
    [a]
    x = 1.5
    <BLANKLINE>
    [[a.modes]]
    f = 2.0
    <BLANKLINE>
    [[a.modes]]
    f = 3.0
    """
    lines: list[str] = []
    _body(doc, [], lines)
    return "\n".join(lines).strip() + "\n"


def _is_table_array(v: Any) -> bool:
    return isinstance(v, list) and bool(v) and all(isinstance(e, dict) for e in v)


def _body(table: dict[str, Any], path: list[str], lines: list[str]) -> None:
    """The key = value lines of ``table``, then its sub-tables and arrays of tables."""
    lines += [f"{k} = {_value(v, '.'.join([*path, k]))}" for k, v in table.items()
              if not isinstance(v, dict) and not _is_table_array(v)]
    for k, v in table.items():
        where = [*path, k]
        if isinstance(v, dict):
            if any(not isinstance(x, dict) and not _is_table_array(x) for x in v.values()) or not v:
                lines += ["", f"[{'.'.join(where)}]"]
            _body(v, where, lines)
        elif _is_table_array(v):
            for item in v:
                lines += ["", f"[[{'.'.join(where)}]]"]
                _body(item, where, lines)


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
