"""Files a report is built from: strict JSON, loop responses as CSV, and the provenance record."""

from __future__ import annotations

import datetime
import json
import platform
from collections.abc import Mapping
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np

from gimbalstab.analysis.margins import Loop, frequency_grid
from gimbalstab.errors import GimbalstabError, ReportError
from gimbalstab.sim import SimResult

Array = np.ndarray

#: Packages whose versions a report records.
PACKAGES = ("gimbalstab", "numpy", "scipy", "numba", "matplotlib", "plotly", "jinja2", "pyarrow", "dask")


@dataclass(frozen=True)
class LoopResponse:
    """Frequency response of a loop L broken at the plant input.

    Attributes
    ----------
    frequency_hz
        Log-spaced frequencies up to just below Nyquist, Hz, shape (m,).
    magnitude_db
        20 log10 |L|, dB, shape (m,).
    phase_deg
        Unwrapped angle of L, deg, shape (m,).
    """

    frequency_hz: Array
    magnitude_db: Array
    phase_deg: Array


def loop_response(loop: Loop, *, points: int = 1500, low_hz: float = 0.1) -> LoopResponse:
    """The loop's response on a log grid from ``low_hz`` to just below Nyquist."""
    f = frequency_grid(loop.period, points=points, low_hz=low_hz)
    L = loop.response(f)
    return LoopResponse(
        frequency_hz=f, magnitude_db=20 * np.log10(np.abs(L)), phase_deg=np.degrees(np.unwrap(np.angle(L)))
    )


def write_loop_response(lr: LoopResponse, path: Path) -> Path:
    """Write ``frequency_hz,magnitude_db,phase_deg`` to a CSV file; returns its path."""
    np.savetxt(path, np.column_stack([lr.frequency_hz, lr.magnitude_db, lr.phase_deg]), delimiter=",",
               header="frequency_hz,magnitude_db,phase_deg", comments="", fmt="%.17g")
    return path


def read_loop_response(path: Path) -> LoopResponse:
    """Read :func:`write_loop_response`'s file; a missing or malformed one is a ReportError naming it."""
    try:
        data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    except (OSError, ValueError) as exc:
        raise ReportError(f"{path}: cannot read the loop response ({exc})") from None
    if data.shape[1] != 3 or len(data) < 2:
        raise ReportError(f"{path}: expected columns frequency_hz,magnitude_db,phase_deg, found shape {data.shape}")
    return LoopResponse(frequency_hz=data[:, 0], magnitude_db=data[:, 1], phase_deg=data[:, 2])


def package_versions() -> dict[str, str]:
    """Versions of Python and of :data:`PACKAGES` (``"not installed"`` for a missing one)."""
    out = {"python": platform.python_version()}
    for name in PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = "not installed"
    return out


def write_provenance(
    out: Path, *, command: str, seeds: Mapping[str, object], config_toml: str, config_name: str = "config.toml"
) -> list[Path]:
    """Write ``provenance.json`` (command, time, seeds, versions) and the config (``config_name``) into ``out``."""
    provenance = {
        "command": command,
        "created_utc": datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M:%S"),
        "seeds": dict(seeds),
        "versions": package_versions(),
    }
    paths = [out / "provenance.json", out / config_name]
    paths[0].write_text(json.dumps(provenance, indent=2, allow_nan=False) + "\n", encoding="utf-8")
    paths[1].write_text(config_toml, encoding="utf-8")
    return paths


def read_provenance(directory: Path, *, config_name: str = "config.toml") -> tuple[dict[str, Any], str]:
    """``provenance.json`` and the text of the config (``config_name``); a ReportError names a bad one."""
    provenance = read_json(directory / "provenance.json", required=("command", "created_utc", "seeds", "versions"))
    if not isinstance(provenance["seeds"], dict) or not isinstance(provenance["versions"], dict):
        raise ReportError(f"{directory / 'provenance.json'}: 'seeds' and 'versions' must be objects")
    try:
        config_toml = (directory / config_name).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ReportError(f"{directory / config_name}: cannot read it ({exc.__class__.__name__})") from None
    return provenance, config_toml


def _reject_constant(name: str) -> float:
    raise ValueError(f"non-standard JSON constant {name}")


def read_json(path: Path, *, required: tuple[str, ...] = ()) -> dict[str, Any]:
    """A strict JSON object from ``path`` (no NaN or Infinity), with its ``required`` keys.

    Raises
    ------
    ReportError
        Naming the file: missing, unreadable, not JSON, not an object, or lacking a key.
    """
    data = read_json_value(path)
    if not isinstance(data, dict):
        raise ReportError(f"{path}: expected a JSON object, found {type(data).__name__}")
    missing = [k for k in required if k not in data]
    if missing:
        raise ReportError(f"{path}: missing key {missing[0]!r}")
    return data


def read_json_value(path: Path) -> Any:
    """Any strict JSON value from ``path`` (no NaN or Infinity); a ReportError names a bad file."""
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ReportError(f"{path}: file not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ReportError(f"{path}: cannot read it ({exc.__class__.__name__})") from None
    try:
        data = json.loads(text, parse_constant=_reject_constant)
    except ValueError as exc:
        raise ReportError(f"{path}: not valid JSON ({exc})") from None
    return data


def read_png(directory: Path, stems: tuple[str, ...]) -> tuple[dict[str, bytes], list[str]]:
    """The PNGs of ``stems`` found in ``directory`` (in that order), and the stems not found."""
    found = {stem: (directory / f"{stem}.png").read_bytes() for stem in stems if (directory / f"{stem}.png").exists()}
    return found, [stem for stem in stems if stem not in found]


def read_run(run_dir: Path) -> SimResult:
    """A run written by :meth:`SimResult.save`; a ReportError names its bad file."""
    read_json(run_dir / "run.json", required=("meta",))  # names the file if it is bad
    try:
        return SimResult.load(run_dir)
    except GimbalstabError as exc:
        raise ReportError(f"{run_dir / 'signals.csv'}: {exc}") from None
