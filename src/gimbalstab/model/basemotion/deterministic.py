"""Base motion from a sum of sinusoids or from a recorded time series."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gimbalstab.errors import SimulationError
from gimbalstab.params_library import RecordedParams, SinusoidsParams

Array = np.ndarray


@dataclass(frozen=True, eq=False)
class SinusoidalBaseMotion:
    """Base rate sum_i a_i sin(2 pi f_i t + phi_i), rad/s, sampled at t_j = j h.

    Parameters
    ----------
    amplitudes
        a_i, rad/s.
    frequencies_hz
        f_i, Hz.
    phases
        phi_i, rad.
    random_phases
        If true, draw each phi_i uniformly on [0, 2 pi) from the generator instead.
    substep
        h, s.

    Examples
    --------
    >>> import numpy as np
    >>> m = SinusoidalBaseMotion(amplitudes=np.array([1.0]), frequencies_hz=np.array([1.0]),
    ...                          phases=np.array([np.pi / 2]), random_phases=False, substep=0.25)
    >>> np.round(m.generate(4, np.random.default_rng(0)), 12).tolist()
    [1.0, 0.0, -1.0, -0.0]
    """

    amplitudes: Array
    frequencies_hz: Array
    phases: Array
    random_phases: bool
    substep: float

    @classmethod
    def build(cls, p: SinusoidsParams, *, substep: float) -> SinusoidalBaseMotion:
        return cls(
            amplitudes=np.array(p.amplitudes),
            frequencies_hz=np.array(p.frequencies_hz),
            phases=np.deg2rad(np.array(p.phases_deg)),
            random_phases=p.random_phases,
            substep=substep,
        )

    def generate(self, n: int, rng: np.random.Generator) -> Array:
        """Base rate (rad/s) at the start of each of ``n`` substeps."""
        phases = rng.uniform(0.0, 2 * np.pi, len(self.amplitudes)) if self.random_phases else self.phases
        t = np.arange(n) * self.substep
        out = np.zeros(n)
        for a, f, phi in zip(self.amplitudes, self.frequencies_hz, phases):
            out += a * np.sin(2 * np.pi * f * t + phi)
        return out


@dataclass(frozen=True, eq=False)
class RecordedBaseMotion:
    """A recorded base rate, linearly interpolated onto the substep grid t_0 + j h.

    Linear interpolation suits a record sampled finer than the dynamics it excites; it
    adds no content of its own above the record's Nyquist frequency beyond the
    interpolation's images.

    Parameters
    ----------
    time
        Sample times, s, strictly increasing.
    rate
        Base rate at those times, rad/s.
    substep
        h, s.
    """

    time: Array
    rate: Array
    substep: float

    @classmethod
    def build(cls, p: RecordedParams, *, substep: float) -> RecordedBaseMotion:
        return cls(time=np.array(p.time), rate=np.array(p.rate), substep=substep)

    def generate(self, n: int, rng: np.random.Generator) -> Array:
        """Base rate (rad/s) at the start of each of ``n`` substeps; ``rng`` is unused.

        Raises
        ------
        SimulationError
            If the record is shorter than ``(n - 1) h``.
        """
        t = self.time[0] + np.arange(n) * self.substep
        if t[-1] > self.time[-1] * (1 + 1e-12) + 1e-12:
            raise SimulationError(
                f"the base-rate record spans {self.time[-1] - self.time[0]:.6g} s; the run needs {t[-1] - t[0]:.6g} s"
            )
        return np.interp(t, self.time, self.rate)
