"""Small sweep specs for the tests: a few short runs, written as TOML into a folder."""

from __future__ import annotations

import warnings
from pathlib import Path

from gimbalstab.config import load_sweep_spec
from gimbalstab.errors import ConfigWarning
from gimbalstab.sweep import SweepSpec

#: Six 0.6 s runs (0.1 s of statistics after the 0.5 s discard): ~50 ms each.
SMALL = """
samples = 6
seed = 7
duration = 0.6
metrics = ["los_rate_rms", "los_rate_peak", "control_rms", "saturation_fraction"]

[parameters."gimbal.modes[0].frequency_hz"]
distribution = "uniform"
low = 120.0
high = 190.0

[parameters."friction.coulomb_torque"]
distribution = "tolerance"
percent = 10.0
"""


def write_spec(folder: Path, text: str = SMALL, name: str = "spec.toml") -> Path:
    """Write ``text`` as a spec file in ``folder`` and return its path."""
    path = folder / name
    path.write_text(text, encoding="utf-8")
    return path


def load(folder: Path, text: str = SMALL) -> SweepSpec:
    """The spec of ``text``, its nominal plant's near-Nyquist warning silenced."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConfigWarning)
        return load_sweep_spec(write_spec(folder, text))
