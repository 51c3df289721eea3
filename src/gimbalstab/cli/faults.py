"""The ``faults`` command: the fault-injection table, LQG and PI + notch, Python and C (docs/faults.md)."""

from __future__ import annotations

import math
from pathlib import Path

import typer

from gimbalstab.cli.app import app, check_out, check_run_length, option_keys, out_path, staged_output
from gimbalstab.cli.codegen import CONFIG_HELP, INPUT_FAULT_LIMIT_HELP, CodegenController, controller_form
from gimbalstab.codegen.sil import compiled_controller
from gimbalstab.config import load_faults, load_scenario
from gimbalstab.controllers.fixed_gain import FaultPolicy
from gimbalstab.errors import ConfigError
from gimbalstab.model.faults import check_faults
from gimbalstab.report.faults import LANGUAGES, fault_rows_json, fault_study, fault_table_markdown, standard_faults
from gimbalstab.report.jsonio import write_json
from gimbalstab.sim import sampled_plant


@app.command()
def faults(
    config: Path | None = typer.Option(None, "--config", help=CONFIG_HELP + " Its [[faults]] replace the standard set."),
    start: float = typer.Option(1.0, "--start", help="Start of each standard fault's window, s."),
    window: float = typer.Option(0.02, "--window", help="Length of each standard fault's window, s."),
    duration: float = typer.Option(2.5, "--duration", help="Length of every run, s."),
    input_fault_limit: int = typer.Option(FaultPolicy.input_fault_limit, "--input-fault-limit", help=INPUT_FAULT_LIMIT_HELP),
    c: bool = typer.Option(True, "--c/--no-c", help="Also run the generated C (needs a C compiler)."),
    out: Path | None = typer.Option(None, "--out", parser=out_path, metavar="<path>", help="Also write the rows as JSON here."),
) -> None:
    """Inject each fault into the LQG and the PI + notch loops and print the Markdown table of its effect."""
    for name, value in (("--start", start), ("--window", window)):
        if not (math.isfinite(value) and value >= 0.0) or (name == "--window" and value == 0.0):
            raise ConfigError(f"must be a finite number {'>' if name == '--window' else '>='} 0 s, found {value!r}",
                              key=name)
    with option_keys(input_fault_limit="--input-fault-limit"):
        policy = FaultPolicy(input_fault_limit=input_fault_limit)
    scenario = load_scenario(config)
    check_run_length(scenario, duration, option="--duration")
    T = scenario.sampling.period
    chosen = load_faults(config) or standard_faults(start=start, window=window, period=T)
    try:  # a config's [[faults]] are checked by load_faults; the standard ones take the options
        check_faults(chosen, period=T)
    except ConfigError as exc:
        raise ConfigError(exc.message, key="--start, --window") from None
    last = max(f.end for f in chosen)
    if duration < last + 0.5:
        raise ConfigError(f"must reach 0.5 s past the last fault's end ({last:g} s) to measure the recovery, "
                          f"found {duration:g} s", key="--duration")
    if out is not None:
        check_out(out, is_file=True)
    forms = {"LQG": controller_form(CodegenController.lqg, scenario)[:2],
             "PI + notch": controller_form(CodegenController.pi_notch, scenario)[:2]}
    if c:
        compiled_controller(forms["LQG"][0], faults=policy)  # no compiler, or one that fails: say so before the runs
    rows = fault_study(sampled_plant(scenario), forms, chosen, duration=duration, seed=scenario.simulation.seed,
                       discard=scenario.simulation.discard, languages=LANGUAGES if c else ("python",), policy=policy)
    typer.echo(fault_table_markdown(rows), nl=False)
    if out is not None:
        with staged_output(out.parent) as stage:
            write_json(stage / out.name, {"faults": fault_rows_json(rows)})
        typer.echo(f"wrote {out}")
