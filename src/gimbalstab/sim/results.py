"""The simulation result container, saved to CSV (signals) plus JSON (metadata)."""

from __future__ import annotations

import json
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np

from gimbalstab.errors import GimbalstabError

Array = np.ndarray

SIGNALS = (
    "time",
    "los_rate",
    "base_rate",
    "control",
    "friction",
    "friction_estimate",
    "command",
    "measurement",
    "gyro_output",
)


@dataclass(frozen=True)
class SimResult:
    """Per-sample signals of one closed-loop run, each of shape (N,).

    Attributes
    ----------
    time
        t_k = k T, s.
    los_rate
        x1 at t_k, rad/s.
    base_rate
        theta_dot_B at t_k, rad/s (0 without base motion).
    control
        u_k as the controller returned it at t_k (saturated), V; it reaches the plant at
        t_k + delta, with delta the plant's computation delay.
    friction
        Actual friction torque at t_k, in-oz.
    friction_estimate
        The controller's T_f hat after the update at t_k, in-oz (NaN if it has none).
    command
        cmd_k, V (gyro volts).
    measurement
        z_k, V.
    gyro_output
        The gyro's output as read, K_G x4 plus gyro noise (cmd - z_k / 10), V.
    substep_time, substep_los_rate
        x1 at every substep (shape (N * substeps,)), only when asked for; else empty.
    substep_relative_rate, substep_friction
        The friction law's relative rate (rad/s) and its torque (in-oz), held over each
        substep, when substeps were asked for and the plant has friction; else empty.
    diverged_at
        Time (s) at which the state left the finite range, or None.
    meta
        Free-form JSON-serialisable settings of the run.
    """

    time: Array
    los_rate: Array
    base_rate: Array
    control: Array
    friction: Array
    friction_estimate: Array
    command: Array
    measurement: Array
    gyro_output: Array
    substep_time: Array = field(default_factory=lambda: np.empty(0))
    substep_los_rate: Array = field(default_factory=lambda: np.empty(0))
    substep_relative_rate: Array = field(default_factory=lambda: np.empty(0))
    substep_friction: Array = field(default_factory=lambda: np.empty(0))
    diverged_at: float | None = None
    meta: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        n = len(self.time)
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name in SIGNALS and np.shape(value) != (n,):
                raise GimbalstabError(f"SimResult.{f.name} must have shape ({n},), found {np.shape(value)}")

    def save(self, directory: Path) -> None:
        """Write ``signals.csv`` (and ``substeps.csv`` if kept) and ``run.json`` into ``directory``."""
        directory.mkdir(parents=True, exist_ok=True)
        data = np.column_stack([getattr(self, s) for s in SIGNALS])
        np.savetxt(directory / "signals.csv", data, delimiter=",", header=",".join(SIGNALS), comments="", fmt="%.17g")
        if len(self.substep_time):
            n = len(self.substep_time)
            rel = self.substep_relative_rate if len(self.substep_relative_rate) == n else np.full(n, np.nan)
            fric = self.substep_friction if len(self.substep_friction) == n else np.full(n, np.nan)
            sub = np.column_stack([self.substep_time, self.substep_los_rate, rel, fric])
            np.savetxt(directory / "substeps.csv", sub, delimiter=",", header="time,los_rate,relative_rate,friction",
                       comments="", fmt="%.17g")
        (directory / "run.json").write_text(
            json.dumps({"diverged_at": self.diverged_at, "meta": self.meta}, indent=2), encoding="utf-8"
        )

    @classmethod
    def load(cls, directory: Path) -> SimResult:
        """Read a result written by :meth:`save`."""
        try:
            info = json.loads((directory / "run.json").read_text(encoding="utf-8"))
            data = np.loadtxt(directory / "signals.csv", delimiter=",", skiprows=1, ndmin=2)
        except (OSError, ValueError) as exc:
            raise GimbalstabError(f"cannot load a simulation result from {directory}: {exc}") from None
        sub_path = directory / "substeps.csv"
        sub = np.loadtxt(sub_path, delimiter=",", skiprows=1, ndmin=2) if sub_path.exists() else np.empty((0, 4))
        rel, fric = (sub[:, 2].copy(), sub[:, 3].copy()) if sub.shape[1] >= 4 else (np.empty(0), np.empty(0))
        if np.all(np.isnan(rel)) and np.all(np.isnan(fric)):
            rel, fric = np.empty(0), np.empty(0)
        signals = {name: data[:, i].copy() for i, name in enumerate(SIGNALS)}
        return cls(
            **signals,
            substep_time=sub[:, 0].copy(),
            substep_los_rate=sub[:, 1].copy(),
            substep_relative_rate=rel,
            substep_friction=fric,
            diverged_at=info["diverged_at"],
            meta=info["meta"],
        )
