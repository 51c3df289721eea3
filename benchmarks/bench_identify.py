"""Wall time of ``identify`` on a 30 s experiment log, against the 10 s target.

The log is the brassboard's default experiment (multisine 5-190 Hz, 2 V rms, thirty one-second
periods, 64 substeps, friction, base motion and gyro noise on). Timed: the FRF estimate alone
(the baseline, measured in the same run), the fit, and the whole ``identify`` call, each the
best of a few repeats; the ratio fit / FRF shows where the time goes. ``validate`` (the plant
and the plant with its friction damping, simulated on the log's excitation) is timed once.

Not a test: it prints figures and never fails on a time.

    python benchmarks/bench_identify.py [--json]

With ``--damping SUBSTEPS`` it measures instead how well the plant is recovered at that many
plant substeps, on seeds 1 to 5 (a few seconds a seed at 64): every parameter's error in % and
in standard errors, and the friction damping b the fit found. ``--gimbal brassboard|two_mode``
chooses the gimbal (``examples/two_mode.toml``), ``--friction coulomb|none|viscous`` the truth's
friction (the preset's Coulomb law; none; a linear damper of 70 in-oz s/rad), ``--seconds`` the
experiment's length, ``--rms`` the excitation's, and ``--rate-bias`` the experiment's rate bias
in rad/s (default: ``run_experiment``'s, 6 rms of the base rate; 0: none).

    python benchmarks/bench_identify.py --damping 64 [--gimbal brassboard|two_mode]
        [--friction coulomb|none|viscous] [--seconds 30] [--rms 2] [--rate-bias 0]
"""

from __future__ import annotations

import argparse
import json
import time
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from gimbalstab.config import load_scenario
from gimbalstab.config.loader import read_toml
from gimbalstab.ident import ExcitationSpec, PlantStructure, design_excitation, fit_structure, frf_of_log, identify
from gimbalstab.ident import run_experiment, validate

TARGET = 10.0  # s


def best(fn: Any, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


#: The truth's friction of ``--friction``.
FRICTION = {
    "coulomb": {},
    "none": {"coulomb_torque": 0.0},
    "viscous": {"law": "coulomb_viscous", "coulomb_torque": 0.0, "coulomb_viscous": {"viscous_coefficient": 70.0}},
}


TWO_MODE = Path(__file__).resolve().parents[1] / "examples" / "two_mode.toml"


def recovery(gimbal: str, substeps: int, friction: str, seeds: range, *, seconds: int = 30, rms: float = 2.0,
             rate_bias: float | None = None) -> list[dict[str, Any]]:
    """Per seed: every parameter's error (%, standard errors), the fitted b and the rate bias, at ``substeps``."""
    doc = read_toml(TWO_MODE) if gimbal == "two_mode" else {}
    doc["sampling"] = {**doc.get("sampling", {}), "substeps": substeps}
    doc["friction"] = FRICTION[friction]
    s = load_scenario(overrides=doc)
    T = s.sampling.period
    e = design_excitation(ExcitationSpec(band_low_hz=5.0, band_high_hz=0.95 * 0.5 / T, rms=rms, period_s=1.0,
                                         periods=seconds, sample_period=T))
    kckt = s.actuator.torque_gain
    truth = {"rigid_body_gain": kckt / s.gimbal.inertia}
    for i, m in enumerate(s.gimbal.modes):
        truth.update({f"modes[{i}].frequency_hz": m.frequency_hz, f"modes[{i}].damping": m.damping,
                      f"modes[{i}].gain_per_volt": m.modal_gain * kckt})
    rows = []
    for seed in seeds:
        log = run_experiment(s, e, rng=np.random.default_rng(seed), rate_bias=rate_bias)
        result = identify(log, scenario=s, modes=len(s.gimbal.modes))
        row: dict[str, Any] = {"seed": seed, "rate_bias": log.meta["rate_bias"]["rate"],
                               "reversals": log.meta["rate_bias"]["relative_rate_reversals"],
                               "least_relative_rate": log.meta["rate_bias"]["relative_rate_least"],
                               "friction_damping": result.parameter("friction_damping")[0],
                               "chi2_reduced": result.fit.chi2_reduced}
        for name, true in truth.items():
            value, se = result.parameter(name)
            row[name] = {"error_percent": 100.0 * (value - true) / true, "error_sigma": (value - true) / se}
        rows.append(row)
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true", help="print the figures as one JSON object")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--damping", type=int, metavar="SUBSTEPS", help="measure the damping's recovery instead")
    ap.add_argument("--friction", choices=sorted(FRICTION), default="coulomb")
    ap.add_argument("--seconds", type=int, default=30, help="length of the --damping experiments, s")
    ap.add_argument("--gimbal", choices=("brassboard", "two_mode"), default="brassboard")
    ap.add_argument("--rms", type=float, default=2.0, help="rms of the --damping experiments' excitation, V")
    ap.add_argument("--rate-bias", type=float, default=None, help="rate bias of the --damping experiments, rad/s")
    args = ap.parse_args()
    warnings.simplefilter("ignore")  # the brassboard's near-Nyquist ConfigWarning
    if args.damping is not None:
        rows = recovery(args.gimbal, args.damping, args.friction, range(1, 6), seconds=args.seconds, rms=args.rms,
                        rate_bias=args.rate_bias)
        if args.json:
            print(json.dumps(rows))
            return
        print(f"{args.gimbal}, {args.seconds} s, {args.rms:g} V rms, {args.damping} substeps, friction "
              f"{args.friction}, rate bias {rows[0]['rate_bias']:.3g} rad/s: error in % / in standard errors")
        names = [k for k in rows[0] if isinstance(rows[0][k], dict)]
        print("  seed  " + "  ".join(f"{n:>22}" for n in names) + "   b in-oz s/rad  reversals  least rate, rad/s")
        for r in rows:
            cells = "  ".join(f"{r[n]['error_percent']:+9.2f} % {r[n]['error_sigma']:+6.1f} s" for n in names)
            print(f"  {r['seed']:4d}  {cells}   {r['friction_damping']:13.1f}  {r['reversals']:9d}  "
                  f"{r['least_relative_rate']:+.3f}")
        return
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
    b = identify(log, scenario=s, modes=1).parameter("friction_damping")[0]
    t_val = best(lambda: validate(log, scenario=s, friction_damping=b), 1)
    out = {
        "experiment_s": t_exp, "frf_s": t_frf, "fit_s": t_fit, "identify_s": t_all, "identify_auto_s": t_auto,
        "validate_s": t_val, "fit_over_frf": t_fit / t_frf, "identify_over_target": t_all / TARGET,
    }
    if args.json:
        print(json.dumps(out))
        return
    print(f"30 s log, {len(log.t)} samples, {len(frf.frequency_hz)} lines (experiment itself: {t_exp:.2f} s)")
    print(f"  FRF estimate        {t_frf * 1e3:8.1f} ms  (baseline)")
    print(f"  fit, 1 mode         {t_fit * 1e3:8.1f} ms  ({t_fit / t_frf:.1f} x the FRF)")
    print(f"  identify, 1 mode    {t_all * 1e3:8.1f} ms  ({t_all / TARGET:.3f} of the {TARGET:g} s target)")
    print(f"  identify, auto 0-4  {t_auto * 1e3:8.1f} ms  ({t_auto / TARGET:.3f} of the target)")
    print(f"  validate            {t_val * 1e3:8.1f} ms  ({t_val / t_exp:.1f} x the experiment; b = {b:.3g})")


if __name__ == "__main__":
    main()
