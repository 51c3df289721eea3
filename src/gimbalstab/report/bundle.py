"""What a reproduction directory holds for its HTML page, written by the run and read back.

The page is always built from files, so ``reproduce --html`` and ``gimbalstab report DIR``
produce the same page. A directory holds, next to the figures, ``summary.json`` and
``table.txt`` of :func:`gimbalstab.report.write_reproduction`:

- ``runs/lqg``, ``runs/no_control``, ``runs/step``: each run's ``signals.csv`` (full
  resolution) and ``run.json``, as :meth:`gimbalstab.sim.SimResult.save` writes them;
- ``loop_response.csv``: the loop broken at the plant input, frequency (Hz), magnitude (dB)
  and unwrapped phase (deg);
- ``provenance.json``: the command line, the seeds, the package versions and the time;
- ``config.toml``: the scenario of record, every key included.
"""

from __future__ import annotations

import datetime
import json
import platform
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np

from gimbalstab.analysis.margins import fixed_gain_loop, frequency_grid
from gimbalstab.design import lqg_fixed_gain
from gimbalstab.errors import GimbalstabError, ReportError
from gimbalstab.report.pipeline import Reproduction
from gimbalstab.sim import SimResult

Array = np.ndarray

RUNS = ("lqg", "no_control", "step")
#: Packages whose versions a report records.
PACKAGES = ("gimbalstab", "numpy", "scipy", "numba", "matplotlib", "plotly", "jinja2")
#: Matplotlib counterparts of the paper's figures, embedded as the print fallback.
FIGURE_STEMS = (
    "fig3_los_rate", "fig4_control", "fig5_with_without_control", "fig6_friction_estimate", "fig7_friction", "fig8_step",
)


@dataclass(frozen=True)
class LoopResponse:
    """Frequency response of the loop L broken at the plant input.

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


@dataclass(frozen=True)
class ReproductionBundle:
    """Everything the reproduction's page shows, as read from its directory."""

    directory: Path
    summary: dict[str, Any]
    provenance: dict[str, Any]
    config_toml: str
    runs: dict[str, SimResult]
    loop: LoopResponse
    png: dict[str, bytes]


def package_versions() -> dict[str, str]:
    """Versions of Python and of :data:`PACKAGES` (``"not installed"`` for a missing one)."""
    out = {"python": platform.python_version()}
    for name in PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = "not installed"
    return out


def loop_response(rep: Reproduction, *, points: int = 1500) -> LoopResponse:
    """The reproduction's loop (the paper's LQG at the config's delay) on a log grid."""
    s = rep.scenario
    loop = fixed_gain_loop(s, lqg_fixed_gain(rep.design), delay=s.sampling.delay)
    f = frequency_grid(s.sampling.period, points=points, low_hz=0.1)
    L = loop.response(f)
    return LoopResponse(
        frequency_hz=f, magnitude_db=20 * np.log10(np.abs(L)), phase_deg=np.degrees(np.unwrap(np.angle(L)))
    )


def write_reproduction_data(rep: Reproduction, out: Path, *, command: str, config_toml: str) -> list[Path]:
    """Write the runs, the loop response, ``provenance.json`` and ``config.toml`` into ``out``.

    Parameters
    ----------
    rep
        From :func:`gimbalstab.report.reproduce`.
    out
        The reproduction's directory.
    command
        The command line that made it, as a user would type it again.
    config_toml
        The scenario as TOML (:func:`gimbalstab.config.dump.scenario_to_toml`).
    """
    written: list[Path] = []
    for name, result in zip(RUNS, (rep.lqg, rep.no_control, rep.step)):
        result.save(out / "runs" / name)
        written += sorted((out / "runs" / name).iterdir())
    lr = loop_response(rep)
    path = out / "loop_response.csv"
    np.savetxt(path, np.column_stack([lr.frequency_hz, lr.magnitude_db, lr.phase_deg]), delimiter=",",
               header="frequency_hz,magnitude_db,phase_deg", comments="", fmt="%.17g")
    seed = rep.scenario.simulation.seed
    provenance = {
        "command": command,
        "created_utc": datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M:%S"),
        "seeds": {name: seed for name in RUNS},
        "versions": package_versions(),
    }
    (out / "provenance.json").write_text(json.dumps(provenance, indent=2, allow_nan=False) + "\n", encoding="utf-8")
    (out / "config.toml").write_text(config_toml, encoding="utf-8")
    return written + [path, out / "provenance.json", out / "config.toml"]


def _reject_constant(name: str) -> float:
    raise ValueError(f"non-standard JSON constant {name}")


def read_json(path: Path, *, required: tuple[str, ...] = ()) -> dict[str, Any]:
    """A strict JSON object from ``path`` (no NaN or Infinity), with its ``required`` keys.

    Raises
    ------
    ReportError
        Naming the file: missing, unreadable, not JSON, not an object, or lacking a key.
    """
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
    if not isinstance(data, dict):
        raise ReportError(f"{path}: expected a JSON object, found {type(data).__name__}")
    missing = [k for k in required if k not in data]
    if missing:
        raise ReportError(f"{path}: missing key {missing[0]!r}")
    return data


def _read_loop(path: Path) -> LoopResponse:
    try:
        data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    except (OSError, ValueError) as exc:
        raise ReportError(f"{path}: cannot read the loop response ({exc})") from None
    if data.shape[1] != 3 or len(data) < 2:
        raise ReportError(f"{path}: expected columns frequency_hz,magnitude_db,phase_deg, found shape {data.shape}")
    return LoopResponse(frequency_hz=data[:, 0], magnitude_db=data[:, 1], phase_deg=data[:, 2])


def load_reproduction_bundle(directory: Path) -> ReproductionBundle:
    """Read what :func:`write_reproduction_data` and ``write_reproduction`` wrote.

    Raises
    ------
    ReportError
        Naming the first missing or malformed file.
    """
    if not directory.is_dir():
        raise ReportError(f"{directory}: not a directory")
    summary = read_json(
        directory / "summary.json",
        required=("lqg", "no_control", "friction_estimate", "step", "paper", "settings", "margins"),
    )
    provenance = read_json(directory / "provenance.json", required=("command", "seeds", "versions"))
    runs: dict[str, SimResult] = {}
    for name in RUNS:
        run_dir = directory / "runs" / name
        read_json(run_dir / "run.json", required=("meta",))  # names the file if it is bad
        try:
            runs[name] = SimResult.load(run_dir)
        except GimbalstabError as exc:
            raise ReportError(f"{run_dir / 'signals.csv'}: {exc}") from None
    try:
        config_toml = (directory / "config.toml").read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ReportError(f"{directory / 'config.toml'}: cannot read it ({exc.__class__.__name__})") from None
    png: dict[str, bytes] = {}
    for stem in FIGURE_STEMS:
        path = directory / f"{stem}.png"
        if path.exists():  # the print fallback; the page says which are absent
            png[stem] = path.read_bytes()
    return ReproductionBundle(
        directory=directory,
        summary=summary,
        provenance=provenance,
        config_toml=config_toml,
        runs=runs,
        loop=_read_loop(directory / "loop_response.csv"),
        png=png,
    )
