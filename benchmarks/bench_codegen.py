"""Cost of one generated C step: ns per call against the 2.5 ms sample budget, and flops per step.

The step is timed by a loop inside C (a generated bench main, -O2), so no ctypes or
Python overhead is counted; the Python FixedGainController is timed in the same run as
the baseline. The flop count comes from the sparsity of the form (gimbalstab.codegen.step_cost),
next to the count of a dense implementation, so that a user can size a DSP.

Not a test: it prints figures and never fails on a time.

    python benchmarks/bench_codegen.py [--json]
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

from gimbalstab.codegen import Provenance, config_hash, generate_c, step_cost
from gimbalstab.config import load_scenario, scenario_to_dict
from gimbalstab.controllers import FixedGainController
from gimbalstab.design import FixedGainForm, design_scenario, lqg_fixed_gain
from gimbalstab.errors import ConfigWarning

BENCH_MAIN = r"""
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <time.h>

#include "NAME.h"

#define NSAMPLES 4096
static NAME_real z[NSAMPLES], cmd[NSAMPLES];

static double now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

int main(void)
{
    NAME_state s;
    volatile NAME_real sink = 0;
    unsigned long seed = 12345ul, k;
    int rep, i;
    double best = 1e300;
    const unsigned long calls = CALLS;

    for (i = 0; i < NSAMPLES; ++i) { /* z in [-0.02, 0.02] V: both linear and saturated steps */
        seed = seed * 1103515245ul + 12345ul;
        z[i] = (NAME_real)(0.04 * ((double)((seed >> 16) & 0x7fff) / 32767.0 - 0.5));
        cmd[i] = (NAME_real)((i & 1024) ? 0.4365 : 0.0);
    }
    NAME_init(&s);
    for (rep = 0; rep < REPEATS; ++rep) {
        double t0 = now(), dt;
        for (k = 0; k < calls; ++k) {
            sink = NAME_step(&s, z[k % NSAMPLES], cmd[k % NSAMPLES]);
        }
        dt = now() - t0;
        if (dt < best) best = dt;
    }
    printf("%.6g %lu\n", 1e9 * best / (double)calls, s.n_faults);
    (void)sink;
    return 0;
}
"""


def _dense(form: FixedGainForm) -> FixedGainForm:
    """The same shapes with every gain non-zero: what a dense implementation computes."""
    return FixedGainForm(
        A_c=np.ones_like(form.A_c), B_c=np.ones_like(form.B_c), C_c=np.ones_like(form.C_c),
        D_c=np.ones_like(form.D_c), E_c=np.ones_like(form.E_c), saturation=form.saturation, period=form.period,
    )


def time_c(form: FixedGainForm, *, real: str, provenance: Provenance, workdir: Path,
           calls: int = 2_000_000, repeats: int = 5) -> float:
    """Best-of-``repeats`` ns per generated step, compiled with ``cc -O2``."""
    cc = os.environ.get("CC") or shutil.which("cc")
    if cc is None:
        raise SystemExit("bench_codegen: no C compiler (cc)")
    name = f"bench_{real}"
    d = workdir / real
    generate_c(form, name=name, real=real, provenance=provenance).write(d)
    main = BENCH_MAIN.replace("NAME", name).replace("CALLS", f"{calls}ul").replace("REPEATS", str(repeats))
    (d / "bench_main.c").write_text(main, encoding="utf-8")
    subprocess.run([cc, "-std=c99", "-O2", "-Wall", "-Wextra", "-pedantic", "bench_main.c", f"{name}.c",
                    "-o", "bench"], cwd=d, check=True)
    out = subprocess.run([str(d / "bench")], capture_output=True, text=True, check=True).stdout.split()
    if int(out[1]) != 0:  # a faulted step returns early: its time would mean nothing
        raise SystemExit(f"bench_codegen: the {real} controller faulted {out[1]} times; timing discarded")
    return float(out[0])


def time_python(form: FixedGainForm, *, steps: int = 20_000) -> float:
    """ns per FixedGainController.step, the baseline."""
    rng = np.random.default_rng(0)
    z = 0.02 * rng.standard_normal(steps)
    ctrl = FixedGainController(form)
    t0 = time.perf_counter()
    for zk in z:
        ctrl.step(float(zk), 0.0)
    return 1e9 * (time.perf_counter() - t0) / steps


def run() -> dict[str, Any]:
    """Measure the brassboard LQG; the figures as a dict (for benchmarks/run.py)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConfigWarning)
        scenario = load_scenario()
    form = lqg_fixed_gain(design_scenario(scenario))
    provenance = Provenance(controller="lqg", config_hash=config_hash(scenario_to_dict(scenario)))
    budget_ns = 1e9 * form.period
    cost, dense = step_cost(form), step_cost(_dense(form))
    with tempfile.TemporaryDirectory(prefix="gimbalstab_bench_") as tmp:
        c_ns = {real: time_c(form, real=real, provenance=provenance, workdir=Path(tmp)) for real in ("double", "float")}
    py_ns = time_python(form)
    return {
        "controller": "lqg (brassboard)",
        "order": form.order,
        "budget_ns": budget_ns,
        "c_ns_per_step": c_ns,
        "c_budget_fraction": {k: v / budget_ns for k, v in c_ns.items()},
        "python_ns_per_step": py_ns,
        "python_over_c_double": py_ns / c_ns["double"],
        "flops_per_step": cost.flops,
        "multiplications": cost.multiplications,
        "additions": cost.additions,
        "comparisons": cost.comparisons,
        "dense_flops_per_step": dense.flops,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print the figures as one JSON object")
    args = parser.parse_args()
    r = run()
    if args.json:
        print(json.dumps(r, indent=2))
        return
    print(f"{r['controller']}, order {r['order']}, budget T = {r['budget_ns'] / 1e6:g} ms")
    for real, ns in r["c_ns_per_step"].items():
        print(f"  C {real:6s} step: {ns:8.1f} ns  ({r['c_budget_fraction'][real]:.2e} of the budget)")
    print(f"  Python step:    {r['python_ns_per_step']:8.1f} ns  ({r['python_over_c_double']:.0f}x the C double step)")
    print(f"  per step: {r['flops_per_step']} flops ({r['multiplications']} mul, {r['additions']} add), "
          f"{r['comparisons']} comparisons; a dense step would be {r['dense_flops_per_step']} flops")


if __name__ == "__main__":
    main()
