"""Data files named in a config: two-column CSVs (PSD tables, base-rate records), a JSON table ([gimbal.lti]).

Format: one row per line, two numbers separated by a comma; blank lines and lines
starting with ``#`` are skipped, and the first remaining line may be a header.
The first column must be strictly increasing. Every error is a one-line
:class:`ConfigError` naming the TOML key of the file.
"""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

from typing import Any

from gimbalstab.errors import ConfigError


def _number(text: str) -> float | None:
    try:
        value = float(text)
    except ValueError:
        return None
    return value if math.isfinite(value) else None


def read_two_columns(path: str, *, key: str, columns: str) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """Read a two-column CSV.

    Parameters
    ----------
    path
        The file. The loader has already resolved a path relative to its config file.
    key
        The TOML key path that named the file, for errors.
    columns
        Human description of the two columns, for errors (e.g. ``"frequency (Hz), PSD"``).

    Returns
    -------
    first, second
        The two columns as tuples of floats.
    """
    if not path:
        raise ConfigError("no file given", key=key)
    file = Path(path)
    try:
        text = file.read_text(encoding="utf-8-sig")  # a spreadsheet's byte-order mark is dropped
    except FileNotFoundError:
        raise ConfigError(f"file not found: {file}", key=key) from None
    except (IsADirectoryError, PermissionError, UnicodeDecodeError) as exc:
        raise ConfigError(f"cannot read {file}: {exc.__class__.__name__}", key=key) from None
    first: list[float] = []
    second: list[float] = []
    header_allowed = True
    for lineno, row in enumerate(csv.reader(text.splitlines()), start=1):
        cells = [c.strip() for c in row]
        if not any(cells) or cells[0].startswith("#"):
            continue
        values = [_number(c) for c in cells]
        if header_allowed and len(cells) == 2 and all(v is None for v in values):
            header_allowed = False
            continue
        header_allowed = False
        if len(cells) != 2 or values[0] is None or values[1] is None:
            raise ConfigError(
                f"{file} line {lineno}: expected two finite numbers ({columns}), found {','.join(cells)!r}", key=key
            )
        if first and not values[0] > first[-1]:
            raise ConfigError(
                f"{file} line {lineno}: the first column ({columns.split(',')[0]}) must be strictly increasing, "
                f"found {values[0]:g} after {first[-1]:g}",
                key=key,
            )
        first.append(values[0])
        second.append(values[1])
    if len(first) < 2:
        raise ConfigError(f"{file} must hold at least 2 data rows ({columns}), found {len(first)}", key=key)
    return tuple(first), tuple(second)


def read_json_table(path: str, *, key: str) -> dict[str, Any]:
    """A JSON file holding one object (the keys of a TOML table); every error names ``key``."""
    try:
        data = json.loads(Path(path).read_text(encoding="utf-8-sig"))
    except FileNotFoundError:
        raise ConfigError(f"file not found: {path}", key=key) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"cannot read {path}: {exc.__class__.__name__}", key=key) from None
    except json.JSONDecodeError as exc:
        raise ConfigError(f"{path} is not valid JSON: {exc}", key=key) from None
    if not isinstance(data, dict):
        raise ConfigError(f"{path} must hold one JSON object, found {type(data).__name__}", key=key)
    return data
