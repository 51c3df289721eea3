"""Substep convergence study: where the default of 64 plant substeps per sample sits.

Writes ``docs/substeps.png`` and ``docs/substeps.json``; see ``docs/substeps.md``.

    python docs/substeps.py

Two views, both on the brassboard LQG:

* stochastic: the LOS-rate rms under base motion, friction and gyro noise, averaged over
  many seeds (the base-motion drive is drawn per substep, so each substep count sees
  its own realisation; the seed average separates the discretisation effect from that
  noise);
* deterministic: the 0.05 rad/s step of Fig. 8 with friction and no noise, as the
  largest per-sample LOS-rate error against a 1024-substep solution.
"""

from __future__ import annotations

import dataclasses
import json
import warnings
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from gimbalstab.config import load_scenario  # noqa: E402
from gimbalstab.controllers import PaperLQG  # noqa: E402
from gimbalstab.design import design_scenario, lqg_fixed_gain  # noqa: E402
from gimbalstab.sim import Command, sampled_plant, simulate  # noqa: E402
from gimbalstab.sim.batch import simulate_batch  # noqa: E402

HERE = Path(__file__).resolve().parent
COUNTS = [1, 2, 4, 8, 16, 32, 64, 128, 256]
SEEDS, DURATION, DISCARD = 64, 10.0, 0.5


def main() -> None:
    warnings.simplefilter("ignore")
    base = load_scenario()
    design = design_scenario(base)
    form = lqg_fixed_gain(design, friction_estimate=True)
    step = Command.rate_step(base.simulation.step_rate, scale_factor=base.gyro.scale_factor)

    def scenario(m: int):  # type: ignore[no-untyped-def]
        return dataclasses.replace(base, sampling=dataclasses.replace(base.sampling, substeps=m))

    def step_run(m: int) -> np.ndarray:
        quiet = sampled_plant(scenario(m), base_motion=False, gyro_noise=False)
        r = simulate(quiet, PaperLQG(design), duration=base.simulation.step_duration, rng=np.random.default_rng(1),
                     command=step)
        return r.los_rate

    truth = step_run(1024)
    rows = []
    for m in COUNTS:
        b = simulate_batch([sampled_plant(scenario(m))], [form], duration=DURATION,
                           rngs=np.random.default_rng(2024).spawn(SEEDS), discard=DISCARD)
        rms = b.los_rate_rms
        rows.append({
            "substeps": m,
            "los_rate_rms_mean": float(np.mean(rms)),
            "los_rate_rms_sem": float(np.std(rms, ddof=1) / np.sqrt(SEEDS)),
            "diverged": int(b.diverged.sum()),
            "step_max_error": float(np.max(np.abs(step_run(m) - truth))),
        })
        print(rows[-1], flush=True)

    ms = np.array([r["substeps"] for r in rows])
    mean = np.array([r["los_rate_rms_mean"] for r in rows])
    sem = np.array([r["los_rate_rms_sem"] for r in rows])
    err = np.array([r["step_max_error"] for r in rows])
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 4), constrained_layout=True)
    ax1.errorbar(ms, 1e3 * mean, yerr=2e3 * sem, fmt="o-", capsize=3)
    ax1.axvline(64, color="0.6", ls="--", lw=1)
    ax1.set_xscale("log", base=2)
    ax1.set_xlabel("plant substeps per sample")
    ax1.set_ylabel("LOS-rate rms, mrad/s")
    ax1.set_title(f"Base motion + friction + gyro noise\nmean of {SEEDS} seeds x {DURATION:g} s, ±2 s.e.")
    ax2.loglog(ms, 1e3 * err, "o-")
    ax2.axvline(64, color="0.6", ls="--", lw=1)
    ax2.set_xscale("log", base=2)
    ax2.set_xlabel("plant substeps per sample")
    ax2.set_ylabel("max |LOS-rate error|, mrad/s")
    ax2.set_title("0.05 rad/s step with friction, no noise\nerror against 1024 substeps")
    fig.savefig(HERE / "substeps.png", dpi=120)
    (HERE / "substeps.json").write_text(json.dumps(
        {"seeds": SEEDS, "duration_s": DURATION, "discard_s": DISCARD, "rows": rows}, indent=2) + "\n")


if __name__ == "__main__":
    main()
