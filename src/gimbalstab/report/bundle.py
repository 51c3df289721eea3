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

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from gimbalstab.analysis.margins import fixed_gain_loop
from gimbalstab.design import lqg_fixed_gain
from gimbalstab.errors import ReportError
from gimbalstab.report.files import (
    LoopResponse,
    loop_response,
    read_json,
    read_loop_response,
    read_png,
    read_provenance,
    read_run,
    write_loop_response,
    write_provenance,
)
from gimbalstab.report.pipeline import Reproduction
from gimbalstab.sim import SimResult

RUNS = ("lqg", "no_control", "step")
#: Matplotlib counterparts of the paper's figures, embedded as the print fallback.
FIGURE_STEMS = (
    "fig3_los_rate", "fig4_control", "fig5_with_without_control", "fig6_friction_estimate", "fig7_friction", "fig8_step",
)
SUMMARY_KEYS = ("lqg", "no_control", "friction_estimate", "step", "paper", "settings", "margins")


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
    missing_png: list[str]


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
    s = rep.scenario
    loop = fixed_gain_loop(s, lqg_fixed_gain(rep.design), delay=s.loop_delay)
    written.append(write_loop_response(loop_response(loop), out / "loop_response.csv"))
    seed = s.simulation.seed
    return written + write_provenance(out, command=command, seeds={n: seed for n in RUNS}, config_toml=config_toml)


def load_reproduction_bundle(directory: Path) -> ReproductionBundle:
    """Read what :func:`write_reproduction_data` and ``write_reproduction`` wrote.

    Raises
    ------
    ReportError
        Naming the first missing or malformed file.
    """
    if not directory.is_dir():
        raise ReportError(f"{directory}: not a directory")
    summary = read_json(directory / "summary.json", required=SUMMARY_KEYS)
    provenance, config_toml = read_provenance(directory)
    runs = {name: read_run(directory / "runs" / name) for name in RUNS}
    png, missing = read_png(directory, FIGURE_STEMS)
    return ReproductionBundle(
        directory=directory,
        summary=summary,
        provenance=provenance,
        config_toml=config_toml,
        runs=runs,
        loop=read_loop_response(directory / "loop_response.csv"),
        png=png,
        missing_png=missing,
    )
