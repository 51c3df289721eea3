"""``gimbalstab sweep SPEC.toml --out DIR``: robustness sweeps on Dask, resumable."""

from __future__ import annotations

import math
import sys
import time
from pathlib import Path
from typing import Any, Literal

import typer

from gimbalstab.cli.app import app, check_out, command_line, option_keys, out_path
from gimbalstab.config import load_sweep_spec
from gimbalstab.errors import ConfigError
from gimbalstab.report.figures import save_figure
from gimbalstab.report.jsonio import write_json
from gimbalstab.report.sweep_figures import sweep_figures
from gimbalstab.report.sweep_html import write_sweep_data, write_sweep_report
from gimbalstab.report.sweep_summary import summary_document, summary_text
from gimbalstab.sweep import Engine, read_results, run_sweep, summarise


class SweepProgress:
    """``runs 120/10000 [#####.....]  1.2%  0:32 elapsed, ETA 4:20:00`` on a terminal; silent otherwise."""

    def __init__(self, *, enabled: bool | None = None) -> None:
        self.enabled = sys.stderr.isatty() if enabled is None else enabled
        self._start = time.monotonic()
        self._first: int | None = None
        self._width = 0

    @staticmethod
    def _clock(seconds: float) -> str:
        if not math.isfinite(seconds):
            return "--:--"
        s = int(round(seconds))
        return f"{s // 3600}:{s // 60 % 60:02d}:{s % 60:02d}" if s >= 3600 else f"{s // 60}:{s % 60:02d}"

    def __call__(self, done: int, total: int) -> None:
        if not self.enabled:
            return
        if self._first is None:
            self._first, self._start = done, time.monotonic()
        elapsed = time.monotonic() - self._start
        new = done - self._first
        eta = elapsed / new * (total - done) if new > 0 else math.inf
        filled = int(round(30 * done / total)) if total else 30
        text = (
            f"\rruns {done}/{total} [{'#' * filled}{'.' * (30 - filled)}] {done / max(total, 1):6.1%}  "
            f"{self._clock(elapsed)} elapsed, ETA {self._clock(eta)}"
        )
        self._width = max(self._width, len(text))
        sys.stderr.write(text.ljust(self._width))
        sys.stderr.flush()

    def close(self) -> None:
        if self.enabled and self._width:
            sys.stderr.write("\r" + " " * self._width + "\r")
            sys.stderr.flush()


@app.command()
def sweep(
    ctx: typer.Context,
    spec_file: Path = typer.Argument(..., metavar="SPEC.toml", help="The sweep spec (see the shipped example)."),
    out: Path = typer.Option(..., "--out", parser=out_path, metavar="<path>", help="Output directory; re-running on it resumes."),
    scheduler: str | None = typer.Option(None, "--scheduler", help="Address of a running Dask scheduler."),
    workers: int = typer.Option(2, "--workers", min=0, help="LocalCluster worker processes; 0 runs serially."),
    serial: bool = typer.Option(False, "--serial", help="Run in this process, without Dask."),
    connect_timeout: float = typer.Option(10.0, "--connect-timeout", help="Seconds to wait for --scheduler."),
    worker_timeout: float = typer.Option(
        60.0, "--worker-timeout", help="Seconds the cluster may have no worker before the sweep stops (it can resume)."
    ),
    chunk_size: int | None = typer.Option(None, "--chunk-size", min=1, help="Runs per chunk (default: automatic)."),
    samples: int | None = typer.Option(None, "--samples", help="Override the spec's samples (changes its hash)."),
    duration: float | None = typer.Option(None, "--duration", help="Override the spec's run length, s."),
    figures: bool = typer.Option(True, "--figures/--no-figures", help="Write the figures."),
    html: bool = typer.Option(True, "--html/--no-html", help="Also write provenance.json, spec.toml and report.html."),
) -> None:
    """Run a robustness sweep: sampled plants, Monte Carlo runs, a results table, figures, report.html."""
    if scheduler is not None and (serial or workers == 0):
        raise ConfigError(f"runs the sweep on a Dask scheduler, and {'--serial' if serial else '--workers 0'} runs it in "
                          "this process; give one of them", key="--scheduler")
    overrides: dict[str, Any] = {}
    if samples is not None:
        overrides["samples"] = samples
    if duration is not None:
        overrides["duration"] = duration
    spec = load_sweep_spec(spec_file, overrides=overrides or None)
    check_out(out)
    kind: Literal["serial", "local", "address"] = (
        "serial" if serial or workers == 0 else "address" if scheduler is not None else "local"
    )
    with option_keys(connect_timeout="--connect-timeout", worker_timeout="--worker-timeout"):
        engine = Engine(kind=kind, workers=max(workers, 1), address=scheduler or "", connect_timeout=connect_timeout,
                        worker_timeout=worker_timeout)
    bar = SweepProgress()
    try:
        outcome = run_sweep(spec, out, engine=engine, chunk_size=chunk_size, progress=bar)
    finally:
        bar.close()
    table = read_results(out)
    summaries = summarise(table, metrics=spec.metrics, max_saturation_fraction=spec.max_saturation_fraction)
    write_json(out / "summary.json", summary_document(summaries))
    text = summary_text(summaries)
    (out / "summary.txt").write_text(text + "\n", encoding="utf-8")
    if figures:
        (out / "figures").mkdir(exist_ok=True)
        for name, fig in sweep_figures(table, metrics=spec.metrics, grid=[p.key for p in spec.grid]).items():
            save_figure(fig, out / "figures" / name)
    if html:
        spec_toml = spec_file.read_text(encoding="utf-8")
        write_sweep_data(out, command=command_line(ctx), spec_toml=spec_toml, seed_entropy=outcome.store.spec.seed)
        write_sweep_report(out)
    typer.echo(text)
    per_run = f", {outcome.elapsed / outcome.computed:.3g} s per run" if outcome.computed else ""
    typer.echo(
        f"\n{outcome.computed} runs computed, {outcome.resumed} resumed from {out}/ "
        f"({outcome.elapsed:.1f} s{per_run}, chunks of {outcome.chunk_size}); results in {outcome.results}"
    )
    if html:
        typer.echo(f"open {out / 'report.html'} in a browser")
