"""Cost of one generated self-tuning LQG step: ns per call against the 2.5 ms budget, and flops per step.

The step is timed by a loop inside C (bench_codegen's bench main: clock_gettime around
2,000,000 calls, best of 5, ``cc -O2``), so no ctypes or Python overhead is counted; the
Python SelfTuningLQG.step is timed in the same run as the baseline. The design is the one
``gimbalstab codegen --controller selftune`` emits for the config (default: the brassboard,
16 designs). The flop count is that of the longest path (gimbalstab.selftune.c_cost), which
tests/selftune/test_c_cost.py checks against a counting build of the C.

Not a test: it prints figures and never fails on a time.

    python benchmarks/bench_selftune_c.py [--config F] [--json]
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import tempfile
import time
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from bench_codegen import BENCH_MAIN
from run import machine
from gimbalstab.codegen import Provenance
from gimbalstab.config.selftune import load_selftune_config
from gimbalstab.errors import ConfigWarning
from gimbalstab.selftune.build import SelfTuneDesign, design_selftune
from gimbalstab.selftune.c_emit import generate_selftune_c


def time_c(design: SelfTuneDesign, *, workdir: Path, calls: int = 2_000_000, repeats: int = 5) -> float:
    """Best-of-``repeats`` ns per generated step, compiled with ``cc -O2``."""
    cc = os.environ.get("CC") or shutil.which("cc")
    if cc is None:
        raise SystemExit("bench_selftune_c: no C compiler (cc)")
    name = "bench_selftune"
    generate_selftune_c(design, name=name, provenance=Provenance(controller="selftune", config_hash="0" * 64)) \
        .write(workdir)
    main = BENCH_MAIN.replace("NAME", name).replace("CALLS", f"{calls}ul").replace("REPEATS", str(repeats))
    (workdir / "bench_main.c").write_text(main, encoding="utf-8")
    subprocess.run([cc, "-std=c99", "-O2", "-Wall", "-Wextra", "-pedantic", "bench_main.c", f"{name}.c",
                    "-o", "bench", "-lm"], cwd=workdir, check=True)
    out = subprocess.run([str(workdir / "bench")], capture_output=True, text=True, check=True).stdout.split()
    if int(out[1]) != 0:  # a faulted step returns early: its time would mean nothing
        raise SystemExit(f"bench_selftune_c: the controller faulted {out[1]} times; timing discarded")
    return float(out[0])


def time_python(design: SelfTuneDesign, *, steps: int = 4_000) -> float:
    """ns per SelfTuningLQG.step, the baseline."""
    z = 0.02 * np.random.default_rng(0).standard_normal(steps)
    ctrl = design.controller()
    t0 = time.perf_counter()
    for zk in z:
        ctrl.step(float(zk), 0.0)
    return 1e9 * (time.perf_counter() - t0) / steps


def compiler() -> str:
    """The C compiler's first line of ``--version``."""
    cc = os.environ.get("CC") or shutil.which("cc") or "cc"
    first = subprocess.run([cc, "--version"], capture_output=True, text=True).stdout.splitlines()[:1]
    return first[0] if first else cc


def run(config: Path | None = None) -> dict[str, Any]:
    """Measure the self-tuning LQG of ``config``; the figures as a dict."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConfigWarning)
        scenario, spec, _ = load_selftune_config(config)
        design = design_selftune(scenario, spec)
    sources = generate_selftune_c(design, name="gs_selftune", provenance=Provenance(controller="selftune",
                                                                                  config_hash="0" * 64))
    cost, budget_ns = sources.cost, 1e9 * scenario.sampling.period
    with tempfile.TemporaryDirectory(prefix="gimbalstab_bench_") as tmp:
        c_ns = time_c(design, workdir=Path(tmp))
    py_ns = time_python(design)
    return {
        "controller": "selftune", "grid": len(design.schedule.grid_hz), "order": int(design.fallback.K.size),
        "budget_ns": budget_ns, "c_ns_per_step": c_ns, "c_budget_fraction": c_ns / budget_ns,
        "python_ns_per_step": py_ns, "python_over_c": py_ns / c_ns, "flops_per_step": cost.flops,
        "multiplications": cost.multiplications, "additions": cost.additions, "divisions": cost.divisions,
        "square_roots": cost.square_roots, "comparisons": cost.comparisons,
        "flops_per_second": cost.flops / scenario.sampling.period, "machine": machine(), "compiler": compiler(),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", type=Path, default=None, help="TOML file with an optional [selftune] table")
    parser.add_argument("--json", action="store_true", help="print the figures as one JSON object")
    args = parser.parse_args()
    r = run(args.config)
    if args.json:
        print(json.dumps(r, indent=2))
        return
    print(f"self-tuning LQG, {r['grid']} filters of order {r['order']}, budget T = {r['budget_ns'] / 1e6:g} ms")
    m = r["machine"]
    print(f"  machine: {m['cpu']}, {m['cores']} CPUs, {r['compiler']}, load {m['load_average'][0]:.2f}")
    print(f"  C double step: {r['c_ns_per_step']:9.1f} ns  ({r['c_budget_fraction']:.2e} of the budget)")
    print(f"  Python step:   {r['python_ns_per_step']:9.1f} ns  ({r['python_over_c']:.0f}x the C step)")
    print(f"  per step: {r['flops_per_step']} flops ({r['multiplications']} mul, {r['additions']} add, "
          f"{r['divisions']} div, {r['square_roots']} sqrt), {r['comparisons']} comparisons; "
          f"{r['flops_per_second'] / 1e6:.2f} Mflop/s at this rate")


if __name__ == "__main__":
    main()
