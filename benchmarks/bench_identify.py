"""Wall time of ``identify`` on a 30 s experiment log, against the 10 s target.

The log is the brassboard's default experiment (multisine 5-190 Hz, 2 V rms, thirty one-second
periods, 64 substeps, friction, base motion and gyro noise on). Timed: the FRF estimate alone
(the baseline, measured in the same run), the fit, and the whole ``identify`` call, each the
best of a few repeats; the ratio fit / FRF shows where the time goes.

Not a test: it prints figures and never fails on a time.

    python benchmarks/bench_identify.py [--json]
"""

from __future__ import annotations

import argparse
import json
import time
import warnings
from typing import Any

import numpy as np

from gimbalstab.config import load_scenario
from gimbalstab.ident import ExcitationSpec, PlantStructure, design_excitation, fit_structure, frf_of_log, identify
from gimbalstab.ident import run_experiment

TARGET = 10.0  # s


def best(fn: Any, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true", help="print the figures as one JSON object")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    warnings.simplefilter("ignore")  # the brassboard's near-Nyquist ConfigWarning
    s = load_scenario()
    e = design_excitation(ExcitationSpec(band_low_hz=5.0, band_high_hz=190.0, rms=2.0, period_s=1.0, periods=30,
                                         sample_period=s.sampling.period))
    t0 = time.perf_counter()
    log = run_experiment(s, e, rng=np.random.default_rng(1))
    t_exp = time.perf_counter() - t0
    frf = frf_of_log(log)
    t_frf = best(lambda: frf_of_log(log), args.repeat)
    t_fit = best(lambda: fit_structure(frf, PlantStructure(scenario=s, modes=1)), args.repeat)
    t_all = best(lambda: identify(log, scenario=s, modes=1), args.repeat)
    t_auto = best(lambda: identify(log, scenario=s, modes="auto"), 1)
    out = {
        "experiment_s": t_exp, "frf_s": t_frf, "fit_s": t_fit, "identify_s": t_all, "identify_auto_s": t_auto,
        "fit_over_frf": t_fit / t_frf, "identify_over_target": t_all / TARGET,
    }
    if args.json:
        print(json.dumps(out))
        return
    print(f"30 s log, {len(log.t)} samples, {len(frf.frequency_hz)} lines (experiment itself: {t_exp:.2f} s)")
    print(f"  FRF estimate        {t_frf * 1e3:8.1f} ms  (baseline)")
    print(f"  fit, 1 mode         {t_fit * 1e3:8.1f} ms  ({t_fit / t_frf:.1f} x the FRF)")
    print(f"  identify, 1 mode    {t_all * 1e3:8.1f} ms  ({t_all / TARGET:.3f} of the {TARGET:g} s target)")
    print(f"  identify, auto 0-4  {t_auto * 1e3:8.1f} ms  ({t_auto / TARGET:.3f} of the target)")


if __name__ == "__main__":
    main()
