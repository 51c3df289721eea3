"""The core commands: ``design``, ``simulate`` and ``reproduce``."""

from __future__ import annotations

import json
from enum import Enum
from pathlib import Path
from typing import Any

import numpy as np
import typer

from gimbalstab.cli.app import app, progress_display
from gimbalstab.config import load_scenario
from gimbalstab.controllers import NoControl, PaperLQG
from gimbalstab.design import LQGDesign, design_scenario
from gimbalstab.params import Scenario
from gimbalstab.report import reproduce as run_reproduction
from gimbalstab.report import write_reproduction
from gimbalstab.report.pipeline import run_summary
from gimbalstab.report.tables import claims_table, format_table
from gimbalstab.sim import sampled_plant, simulate as run_simulation

CONFIG_HELP = "TOML file overriding any subset of the brassboard preset."


class ControllerName(str, Enum):
    lqg = "lqg"
    none = "none"


def _scenario(config: Path | None, *, duration: float | None = None, seed: int | None = None) -> Scenario:
    overrides: dict[str, Any] = {}
    if duration is not None:
        overrides.setdefault("simulation", {})["duration"] = duration
    if seed is not None:
        overrides.setdefault("simulation", {})["seed"] = seed
    return load_scenario(config, overrides=overrides)


def _poles(values: np.ndarray) -> list[list[float]]:
    return [[float(p.real), float(p.imag)] for p in values]


def design_json(design: LQGDesign) -> dict[str, Any]:
    """The ``design --json`` contract: Ad, Bd, C, K, G, command_gain and the poles."""
    p = design.plant
    return {
        "Ad": p.Ad.tolist(),
        "Bd": p.Bd.tolist(),
        "C": p.C.tolist(),
        "K": design.K.tolist(),
        "G": design.G.tolist(),
        "command_gain": design.command_gain,
        "estimator_poles": _poles(design.estimator_poles),
        "regulator_poles": _poles(design.regulator_poles),
    }


@app.command()
def design(
    config: Path | None = typer.Option(None, "--config", help=CONFIG_HELP),
    as_json: bool = typer.Option(False, "--json", help="Print the design as one JSON object."),
) -> None:
    """Design the paper's LQG: Kalman filter and LQR with friction cancellation (eq 16)."""
    d = design_scenario(_scenario(config))
    if as_json:
        typer.echo(json.dumps(design_json(d)))
        return
    names = ["x1 LOS rate", "x2 mode", "x3 mode", "x4 gyro", "x5 gyro", "x6 friction"]
    rows = [[n, f"{k:+.6e}", f"{g:+.6e}"] for n, k, g in zip(names, d.K, d.G)]
    typer.echo(format_table(["state", "K (current form)", "G"], rows))
    typer.echo(f"command gain g1/K_G = {d.command_gain:.6g}")
    est = max(abs(d.estimator_poles))
    reg = max(abs(d.regulator_poles))
    typer.echo(f"largest |pole|: estimator {est:.6f}, regulator {reg:.6f}")


@app.command()
def simulate(
    config: Path | None = typer.Option(None, "--config", help=CONFIG_HELP),
    controller: ControllerName = typer.Option(ControllerName.lqg, "--controller", help="Controller to run."),
    duration: float | None = typer.Option(None, "--duration", help="Simulated time, s (default from the config)."),
    seed: int | None = typer.Option(None, "--seed", help="Seed of every random stream."),
    out: Path | None = typer.Option(None, "--out", help="Directory for signals.csv, run.json and metrics.json."),
) -> None:
    """Simulate the closed loop under base motion, friction and gyro noise."""
    s = _scenario(config, duration=duration, seed=seed)
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)  # fail before the run, not after it
    plant = sampled_plant(s)
    ctrl = PaperLQG(design_scenario(s)) if controller is ControllerName.lqg else NoControl(period=plant.period)
    with progress_display() as bar:
        result = run_simulation(
            plant,
            ctrl,
            duration=s.simulation.duration,
            rng=np.random.default_rng(s.simulation.seed),
            progress=lambda f: bar(controller.value, f),
        )
    metrics = run_summary(result, s)
    if out is not None:
        result.save(out)
        (out / "metrics.json").write_text(json.dumps(metrics, indent=2) + "\n", encoding="utf-8")
    rows = [[k, f"{v:.6g}" if isinstance(v, float) else str(v)] for k, v in metrics.items()]
    typer.echo(format_table(["metric", controller.value], rows))


@app.command()
def reproduce(
    config: Path | None = typer.Option(None, "--config", help=CONFIG_HELP),
    out: Path = typer.Option(Path("results"), "--out", help="Directory for the figures and summary.json."),
    duration: float | None = typer.Option(None, "--duration", help="Simulated time, s (default 20)."),
    seed: int | None = typer.Option(None, "--seed", help="Seed of every random stream (default 1)."),
) -> None:
    """Reproduce the paper's simulations (Figs 3-8), with summary.json and a table of its claims."""
    s = _scenario(config, duration=duration, seed=seed)
    out.mkdir(parents=True, exist_ok=True)  # fail before the runs, not after them
    with progress_display() as bar:
        rep = run_reproduction(s, progress=bar)
    written = write_reproduction(rep, out)
    typer.echo(claims_table(rep.summary))
    typer.echo(f"\nwrote {len(written)} files to {out}/")
