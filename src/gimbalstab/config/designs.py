"""PI + notch designs as TOML files: written by ``gimbalstab tune``, read by ``gimbalstab compare``.

The layout::

    [pi_notch]
    kp = 4.0                   # V/V
    integral_corner_hz = 12.0  # Hz
    period = 0.0025            # s
    saturation = 10.0          # V
    tracking_time = 0.05       # s, optional (default 1 / w_i)

    [[pi_notch.notches]]
    frequency_hz = 166.0
    radius = 0.99

    [tuning]                   # optional, informative only: how the design was found
    ...
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path
from typing import Any

from gimbalstab.design.pi_notch import Notch, PINotchSpec
from gimbalstab.config.dump import dumps_toml
from gimbalstab.config.loader import read_toml
from gimbalstab.errors import ConfigError

_SPEC_KEYS = {"kp", "integral_corner_hz", "period", "saturation", "tracking_time", "notches"}
_NOTCH_KEYS = {"frequency_hz", "radius"}


def default_pi_design_path() -> Path:
    """The shipped PI + notch design, tuned on the brassboard preset by ``gimbalstab tune``."""
    return Path(str(resources.files("gimbalstab.config") / "presets" / "pi_notch.toml"))


def _without_none(table: dict[str, Any]) -> dict[str, Any]:
    """``table`` without its None values (no TOML value), its sub-tables likewise."""
    return {k: _without_none(v) if isinstance(v, dict) else v for k, v in table.items() if v is not None}


def dumps_pi_design(spec: PINotchSpec, *, tuning: dict[str, Any] | None = None, comment: str = "") -> str:
    """The TOML text of a design (the ``[tuning]`` table holds scalars, lists and sub-tables)."""
    head = "".join(f"# {line}\n" for line in comment.splitlines()) if comment else ""
    body = {"kp": spec.kp, "integral_corner_hz": spec.integral_corner_hz, "period": spec.period,
            "saturation": spec.saturation, "tracking_time": spec.tracking_time,
            "notches": [{"frequency_hz": float(n.frequency_hz), "radius": float(n.radius)} for n in spec.notches]}
    doc = {"pi_notch": _without_none(body), **({"tuning": _without_none(tuning)} if tuning else {})}
    return head + dumps_toml(doc)


def save_pi_design(path: Path, spec: PINotchSpec, *, tuning: dict[str, Any] | None = None, comment: str = "") -> Path:
    """Write a design to ``path``; returns it."""
    path = Path(path)
    path.write_text(dumps_pi_design(spec, tuning=tuning, comment=comment), encoding="utf-8")
    return path


def required_number(table: dict[str, Any], key: str, where: str) -> float:
    """``table[key]`` as a float; a missing or non-numeric value is a ConfigError naming ``where.key``."""
    if key not in table:
        raise ConfigError("required key is missing", key=f"{where}.{key}")
    v = table[key]
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise ConfigError(f"must be a number, found {v!r}", key=f"{where}.{key}")
    return float(v)


def pi_design_from_dict(data: dict[str, Any]) -> PINotchSpec:
    """Validate a parsed design document; errors name the TOML key path."""
    if "pi_notch" not in data or not isinstance(data["pi_notch"], dict):
        raise ConfigError("required table is missing", key="pi_notch")
    unknown = set(data) - {"pi_notch", "tuning", "design", "controller"}  # the last two: a design file's (config/design_file.py)
    if unknown:
        raise ConfigError("unknown key", key=sorted(unknown)[0])
    t = data["pi_notch"]
    for k in t:
        if k not in _SPEC_KEYS:
            raise ConfigError("unknown key", key=f"pi_notch.{k}")
    raw = t.get("notches", [])
    if not isinstance(raw, list):
        raise ConfigError("must be an array of tables [[pi_notch.notches]]", key="pi_notch.notches")
    notches = []
    for i, n in enumerate(raw):
        where = f"pi_notch.notches[{i}]"
        if not isinstance(n, dict):
            raise ConfigError("must be a table", key=where)
        for k in n:
            if k not in _NOTCH_KEYS:
                raise ConfigError("unknown key", key=f"{where}.{k}")
        try:
            notches.append(Notch(frequency_hz=required_number(n, "frequency_hz", where), radius=required_number(n, "radius", where)))
        except ConfigError as exc:
            raise (exc if exc.key and exc.key.startswith(where) else exc.with_prefix(where)) from None
    tracking = required_number(t, "tracking_time", "pi_notch") if "tracking_time" in t else None
    try:
        return PINotchSpec(
            kp=required_number(t, "kp", "pi_notch"),
            integral_corner_hz=required_number(t, "integral_corner_hz", "pi_notch"),
            notches=tuple(notches),
            period=required_number(t, "period", "pi_notch"),
            saturation=required_number(t, "saturation", "pi_notch"),
            tracking_time=tracking,
        )
    except ConfigError as exc:
        raise (exc if exc.key and exc.key.startswith("pi_notch") else exc.with_prefix("pi_notch")) from None


def load_pi_design(path: Path | None = None) -> PINotchSpec:
    """Read a design written by :func:`save_pi_design` (default: the shipped one).

    Examples
    --------
    >>> spec = load_pi_design()
    >>> spec.notches[0].frequency_hz
    166.0
    """
    path = default_pi_design_path() if path is None else Path(path)
    return pi_design_from_dict(read_toml(path, what="design file"))


def load_tuning_metadata(path: Path | None = None) -> dict[str, Any]:
    """The ``[tuning]`` table of a design file ({} if it has none)."""
    path = default_pi_design_path() if path is None else Path(path)
    data = read_toml(path, what="design file")
    tuning = data.get("tuning", {})
    return tuning if isinstance(tuning, dict) else {}
