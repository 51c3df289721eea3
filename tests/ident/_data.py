"""Shared data of the identification tests: scenarios at reduced substeps, true parameter vectors."""

from __future__ import annotations

import numpy as np

from gimbalstab.ident import ExcitationSpec, design_excitation, run_experiment
from gimbalstab.ident.experiment import ExperimentLog
from gimbalstab.params import Scenario

#: Plant substeps per sample in these tests (the preset's 64 resolve the friction's switching
#: more finely than the identification needs; 16 keep a 30 s experiment near one second).
SUBSTEPS = 16


def true_theta(s: Scenario, *, friction_damping: float | None = None) -> dict[str, float]:
    """The fit's parameters of a scenario's true plant, by name (per volt)."""
    kckt = s.actuator.torque_gain
    out = {"rigid_body_gain": kckt / s.gimbal.inertia}
    for i, m in enumerate(s.gimbal.modes):
        out[f"modes[{i}].frequency_hz"] = m.frequency_hz
        out[f"modes[{i}].damping"] = m.damping
        out[f"modes[{i}].gain_per_volt"] = m.modal_gain * kckt
    if friction_damping is not None:
        out["friction_damping"] = friction_damping
    return out


def experiment(s: Scenario, *, seconds: int, seed: int, rms: float = 2.0, low: float = 5.0) -> ExperimentLog:
    """A multisine experiment of ``seconds`` one-second periods over [low, 95 % Nyquist] Hz."""
    T = s.sampling.period
    e = design_excitation(ExcitationSpec(band_low_hz=low, band_high_hz=0.95 * 0.5 / T, rms=rms, period_s=1.0,
                                         periods=seconds, sample_period=T))
    return run_experiment(s, e, rng=np.random.default_rng(seed))
