"""How fine the self-tuning LQG's schedule grid must be: the interpolation check at several grid sizes.

Run with ``python docs/selftune_grid.py``; it writes docs/selftune_grid.json. For each number
of grid points over the default range (0.65 to 1.175 times the 166 Hz mode), the check of
:mod:`gimbalstab.selftune.check` is run with its bounds opened, so that it reports instead of
refusing: the worst closed-loop spectral radius (truth within 2 Hz of the schedule) and the
worst gyro-noise LOS-rate rms loss against the design made exactly at each checked frequency.
"""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import numpy as np

from gimbalstab.config.selftune import load_selftune_config
from gimbalstab.errors import ConfigWarning
from gimbalstab.selftune import design_schedule
from gimbalstab.selftune.check import check_schedule

GRID_POINTS = (3, 5, 8, 12, 16, 24, 32)


def main() -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConfigWarning)
        s, spec, _ = load_selftune_config(None)
    rows = []
    for n in GRID_POINTS:
        schedule = design_schedule(s, type(spec)(frequency_range_hz=spec.frequency_range_hz, grid_points=n))
        c = check_schedule(schedule, s, check_points=spec.check_points, max_spectral_radius=0.9999,
                           check_tolerance_hz=spec.check_tolerance_hz, max_rms_loss=np.inf)
        worst = int(np.argmax(c.rms_loss))
        rows.append({"grid_points": n, "spacing_hz": float(schedule.grid_hz[1] - schedule.grid_hz[0]),
                     "worst_spectral_radius": c.worst_radius, "worst_rms_loss": c.worst_rms_loss,
                     "worst_rms_loss_at_hz": float(c.frequency_hz[worst])})
        print(f"{n:3d} points, {rows[-1]['spacing_hz']:5.2f} Hz apart: radius {c.worst_radius:.4f}, "
              f"rms loss {100 * c.worst_rms_loss:.2f} % at {c.frequency_hz[worst]:.1f} Hz")
    out = Path(__file__).with_suffix(".json")
    out.write_text(json.dumps({"range_hz": list(spec.frequency_range_hz), "rows": rows}, indent=2) + "\n")


if __name__ == "__main__":
    main()
