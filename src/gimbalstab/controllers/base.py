"""The controller protocol that the simulator knows."""

from __future__ import annotations

import math

from typing import Protocol, runtime_checkable


@runtime_checkable
class Controller(Protocol):
    """A sampled controller: read the measurement, return the applied (saturated) control.

    ``step`` is called once per sample with the gyro-error measurement ``z`` (V) and
    the command ``cmd`` (V, gyro volts: the steady LOS rate is cmd / K_G).
    """

    period: float  # s

    def reset(self) -> None:
        """Return to the initial state."""

    def step(self, z: float, cmd: float) -> float:
        """One sample: measurement and command in, applied control u (V) out."""


class NoControl:
    """u = 0: the uncontrolled gimbal, dragged by friction (Fig. 5).

    ``period`` may be left out (it is then NaN): :func:`gimbalstab.sim.simulate` runs it at the
    plant's.
    """

    def __init__(self, *, period: float | None = None) -> None:
        self.period: float = math.nan if period is None else period

    def reset(self) -> None:
        """Nothing to reset."""

    def step(self, z: float, cmd: float) -> float:
        """Always 0 V."""
        return 0.0
