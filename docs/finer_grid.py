"""The tuner's full-size check: does a finer grid over (Kp, f_i, r) beat the tuned PI + notch by more than 5 %?

Run with ``python docs/finer_grid.py``; it writes docs/finer_grid.json. The tuned design is
the shipped one (`gimbalstab tune` at its defaults). The finer grid is screened by the same
margins (GM >= 6 dB both ways, PM >= 40 deg), simulated on the training seed, and its five
best points are run on the same 8 test seeds at 20 s as the tuned design.
"""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import numpy as np

from gimbalstab.config import load_scenario
from gimbalstab.config.designs import load_pi_design
from gimbalstab.design.pi_notch import pi_notch_fixed_gain
from gimbalstab.errors import ConfigWarning
from gimbalstab.tuning import TuningSpec, evaluate_seeds, grid_search, make_spec


def main() -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConfigWarning)
        s = load_scenario()
    t = TuningSpec()
    tuned = evaluate_seeds(pi_notch_fixed_gain(load_pi_design()), scenario=s, duration=20.0, training_seed=1)
    kp = np.geomspace(2.0, 7.0, 15)
    fi = np.geomspace(4.0, 24.0, 11)
    r = (0.9, 0.95, 0.98, 0.99, 0.995, 0.998, 0.999)
    _, cands = grid_search(s, t, kp=kp, corner_hz=fi, radius=r)
    feasible = sorted((c for c in cands if c.feasible and np.isfinite(c.rms)), key=lambda c: c.rms)
    rows = []
    for c in feasible[:5]:
        form = pi_notch_fixed_gain(make_spec(s, t, kp=c.kp, corner_hz=c.corner_hz, radius=c.radius))
        ev = evaluate_seeds(form, scenario=s, duration=20.0, training_seed=1)
        rows.append({"kp": c.kp, "integral_corner_hz": c.corner_hz, "radius": c.radius,
                     "training_rms": c.rms, "test_mean": ev.mean, "test_std": ev.std})
    best = min(rows, key=lambda row: row["test_mean"])
    doc = {
        "grid_points": len(cands),
        "feasible": len(feasible),
        "tuned_test_mean": tuned.mean,
        "tuned_test_std": tuned.std,
        "finer_best": best,
        "finer_top5": rows,
        "improvement_of_finer_over_tuned": 1.0 - best["test_mean"] / tuned.mean,
    }
    Path(__file__).with_name("finer_grid.json").write_text(json.dumps(doc, indent=2) + "\n", encoding="utf-8")
    print(json.dumps(doc, indent=2))


if __name__ == "__main__":
    main()
