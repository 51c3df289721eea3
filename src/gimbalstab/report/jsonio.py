"""The one JSON writer of the outputs: strict JSON, with NaN as ``null`` and infinities as strings.

Python's :func:`json.dumps` writes a NaN as the bare token ``NaN``, which is not JSON and
which strict readers (``jq``, JavaScript, Go) refuse. Every ``*.json`` that gimbalstab
writes goes through :func:`dumps_json`.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any


def json_safe(value: Any) -> Any:
    """``value`` with every NaN as None and every infinity as ``"inf"`` or ``"-inf"``.

    Mappings and sequences are converted recursively (tuples become lists), as
    :meth:`gimbalstab.analysis.margins.LoopMargins.to_dict` does for its margins.

    Examples
    --------
    >>> json_safe({"a": float("nan"), "b": (1.0, float("-inf"))})
    {'a': None, 'b': [1.0, '-inf']}
    """
    if isinstance(value, dict):
        return {k: json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None if math.isnan(value) else ("inf" if value > 0 else "-inf")
    return value


def dumps_json(doc: Any) -> str:
    """``doc`` as indented strict JSON text, ending in a newline.

    Raises
    ------
    ValueError
        Never for a float; only if ``doc`` holds a non-finite number in a type that
        :func:`json_safe` does not know (a bug, not a user's error).

    Examples
    --------
    >>> dumps_json({"correlation": float("nan")})
    '{\\n  "correlation": null\\n}\\n'
    """
    return json.dumps(json_safe(doc), indent=2, allow_nan=False) + "\n"


def write_json(path: Path, doc: Any) -> Path:
    """Write :func:`dumps_json` of ``doc`` to ``path`` (UTF-8) and return the path."""
    path.write_text(dumps_json(doc), encoding="utf-8")
    return path
