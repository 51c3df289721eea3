"""The gain schedule: the paper's LQG designed offline on a grid of mode frequencies.

The certainty-equivalence controller uses the LQG of the current estimate f_hat. Every
gain it can use lies on the segment between two designs of the grid: the design at f_hat
is the linear interpolation, in frequency, of every matrix of the two designs around it
(A_d, B_0, C, K, G, ... of eqs. 8-16). The stability check closes the interpolated
controller on the truth plant at interior points of each interval; a grid too coarse for
it is refused, naming the interval (:mod:`gimbalstab.selftune.check`, docs/selftune.md).
"""

from __future__ import annotations

import dataclasses
import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np

from gimbalstab.design.lqg import LQGDesign, design_scenario
from gimbalstab.errors import ConfigError, ConfigWarning
from gimbalstab.params import Scenario, with_values
from gimbalstab.selftune.spec import SelfTuneSpec

Array = np.ndarray


def with_mode_frequency(scenario: Scenario, *, mode: int, frequency_hz: float) -> Scenario:
    """The scenario with mode ``mode`` at ``frequency_hz`` (Hz), everything else as it was.

    The warning for a mode within 20 % of Nyquist is expected over a schedule's range and
    is not repeated for each point, nor is the one for a mode exactly at Nyquist; a mode above
    Nyquist is still an error.

    Examples
    --------
    >>> import warnings; warnings.simplefilter("ignore")
    >>> from gimbalstab.config import load_scenario
    >>> with_mode_frequency(load_scenario(), mode=0, frequency_hz=120.0).gimbal.modes[0].frequency_hz
    120.0
    """
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConfigWarning)
        return with_values(scenario, {f"gimbal.modes[{mode}].frequency_hz": float(frequency_hz)})


def design_at_frequency(scenario: Scenario, *, mode: int, frequency_hz: float) -> LQGDesign:
    """The paper's LQG of the scenario with mode ``mode`` at ``frequency_hz`` (Hz): one grid point, or the oracle."""
    return design_scenario(with_mode_frequency(scenario, mode=mode, frequency_hz=frequency_hz))


def _lerp(a: Any, b: Any, t: float) -> Any:
    """(1 - t) a + t b for arrays and floats that differ; anything else (names, periods) from ``a``."""
    if isinstance(a, np.ndarray):
        return (1.0 - t) * a + t * b
    if isinstance(a, float) and not isinstance(a, bool) and a != b:
        return (1.0 - t) * a + t * b
    return a


def interpolate_designs(a: LQGDesign, b: LQGDesign, t: float) -> LQGDesign:
    """The design a fraction ``t`` in [0, 1] of the way from ``a`` to ``b``: every matrix interpolated linearly."""
    plant = dataclasses.replace(a.plant, **{
        f.name: _lerp(getattr(a.plant, f.name), getattr(b.plant, f.name), t) for f in dataclasses.fields(a.plant)
    })
    fields = {f.name: _lerp(getattr(a, f.name), getattr(b, f.name), t) for f in dataclasses.fields(a) if f.name != "plant"}
    return dataclasses.replace(a, plant=plant, **fields)


@dataclass(frozen=True)
class GainSchedule:
    """LQG designs on a grid of one mode's frequency.

    Attributes
    ----------
    grid_hz
        The design frequencies, Hz, increasing, shape (n,).
    designs
        The LQG at each.
    mode
        Index of the scheduled mode.
    nominal_hz
        The scenario's own frequency of that mode, Hz.
    """

    grid_hz: Array
    designs: tuple[LQGDesign, ...]
    mode: int
    nominal_hz: float

    @property
    def range_hz(self) -> tuple[float, float]:
        """(lowest, highest) scheduled frequency, Hz."""
        return float(self.grid_hz[0]), float(self.grid_hz[-1])

    def clamp(self, frequency_hz: float) -> float:
        """``frequency_hz`` clamped to the designed range, Hz."""
        lo, hi = self.range_hz
        return min(max(float(frequency_hz), lo), hi)

    def _bracket(self, frequency_hz: float) -> tuple[int, float]:
        f = self.clamp(frequency_hz)
        i = int(np.clip(np.searchsorted(self.grid_hz, f, side="right") - 1, 0, len(self.grid_hz) - 2))
        return i, (f - self.grid_hz[i]) / (self.grid_hz[i + 1] - self.grid_hz[i])

    def design_at(self, frequency_hz: float) -> LQGDesign:
        """The interpolated design at ``frequency_hz`` (Hz, clamped to the range)."""
        i, t = self._bracket(frequency_hz)
        return interpolate_designs(self.designs[i], self.designs[i + 1], t)

    @property
    def innovation_variances(self) -> Array:
        """Each design's steady-state innovation variance C P C^T + R_d, V^2, shape (n,)."""
        return np.array([d.plant.C @ d.P @ d.plant.C + d.plant.Rd for d in self.designs])


def check_range(scenario: Scenario, spec: SelfTuneSpec) -> float:
    """The nominal frequency of the scheduled mode, Hz, after checking the spec against the scenario.

    Raises
    ------
    ConfigError
        ``selftune.mode`` names no mode; ``selftune.frequency_range_hz`` does not contain the
        nominal frequency or reaches Nyquist.
    """
    modes = scenario.gimbal.modes
    if spec.mode >= len(modes):
        raise ConfigError(f"the gimbal has {len(modes)} modes (indices 0..{len(modes) - 1}), found {spec.mode}",
                          key="selftune.mode")
    nominal = modes[spec.mode].frequency_hz
    lo, hi = spec.frequency_range_hz
    if not lo <= nominal <= hi:
        raise ConfigError(
            f"must contain the nominal gimbal.modes[{spec.mode}].frequency_hz = {nominal:g} Hz, "
            f"found [{lo:g}, {hi:g}]", key="selftune.frequency_range_hz")
    nyquist = scenario.sampling.nyquist_hz
    if hi >= nyquist:
        raise ConfigError(f"must stay below the Nyquist frequency {nyquist:g} Hz, found [{lo:g}, {hi:g}]",
                          key="selftune.frequency_range_hz")
    return float(nominal)


def design_schedule(scenario: Scenario, spec: SelfTuneSpec) -> GainSchedule:
    """Design the paper's LQG at every grid frequency of ``spec`` (checked by :func:`check_range` first).

    Examples
    --------
    >>> import warnings; warnings.simplefilter("ignore")
    >>> from gimbalstab.config import load_scenario
    >>> s = design_schedule(load_scenario(), SelfTuneSpec(frequency_range_hz=(150.0, 180.0), grid_points=4))
    >>> s.grid_hz.tolist(), s.design_at(155.0).plant.Ad.shape
    ([150.0, 160.0, 170.0, 180.0], (6, 6))
    """
    nominal = check_range(scenario, spec)
    grid = np.array(spec.grid_hz)
    designs = tuple(design_at_frequency(scenario, mode=spec.mode, frequency_hz=f) for f in grid)
    return GainSchedule(grid_hz=grid, designs=designs, mode=spec.mode, nominal_hz=nominal)
