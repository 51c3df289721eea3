"""Loop analysis of any fixed-gain controller, with the loop broken at the plant input.

The loop ``L(z) = -K(z) P(z)`` is built in :mod:`gimbalstab.analysis.loop`; the closed loop
is stable when ``1 + L`` has no zeros outside the unit circle.

The routine of record (docs/robustness.md) is a dense frequency grid, with every crossing refined by
root finding, and an eigenvalue check of the closed loop over the gain range: the stable gain
interval is found from the closed-loop spectral radius, not from the Nyquist plot.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import scipy.optimize

from gimbalstab.analysis.loop import (
    Loop,
    continuous_plant_model,
    controller_loop_model,
    delayed_plant_model,
    fixed_gain_loop,
    plant_loop_model,
)
from gimbalstab.errors import ConfigError

Array = np.ndarray

__all__ = [  # the loop model is re-exported: callers import it from here
    "Crossover",
    "MarginDemand",
    "Loop",
    "LoopMargins",
    "continuous_plant_model",
    "controller_loop_model",
    "delayed_plant_model",
    "exact_delay_margin",
    "fixed_gain_loop",
    "frequency_grid",
    "loop_margins",
    "plant_loop_model",
    "stable_gain_interval",
]


@dataclass(frozen=True)
class Crossover:
    """One crossing of the loop's frequency response.

    Attributes
    ----------
    frequency_hz
        Where, Hz.
    value
        For a gain crossover (|L| = 1): the phase margin, deg, 180 + angle L wrapped to (-180, 180].
        For a phase crossover (L real negative): the gain margin 1/|L| in dB (positive: the gain
        may rise that much; negative: it may fall that much).
    """

    frequency_hz: float
    value: float


@dataclass(frozen=True)
class LoopMargins:
    """Stability margins of a loop broken at the plant input.

    Attributes
    ----------
    stable
        Whether the nominal closed loop is stable (all poles strictly inside the unit circle).
    gain_margin_upper_db, gain_margin_lower_db
        The stable gain interval around 1 from the eigenvalue check, dB: the loop stays stable for
        gains in (10^(lower/20), 10^(upper/20)). ``inf`` or ``-inf`` when unbounded within the
        search range; NaN when the nominal loop is unstable.
    gain_crossovers
        Every |L| = 1 crossing with its phase margin, deg.
    phase_crossovers
        Every L real-negative crossing with its gain margin, dB.
    phase_margin_deg
        The smallest |phase margin| over the gain crossovers, deg (inf if there are none): with
        unstable controller poles a crossover can have a negative margin, which phase lead
        (rather than lag) would use up.
    delay_margin_s
        The smallest input delay that destabilises the loop, s. Exact (closed-loop eigenvalues
        of the sampled-data loop with the delay) when the loop knows its continuous plant;
        otherwise the frequency-domain value below.
    delay_margin_freq_s
        min over crossovers of (PM mod 360) / w_c, s: the usual estimate, which ignores that a
        delay inside the sample also changes the sampled plant.
    delay_margin_exact
        Whether ``delay_margin_s`` is the exact value.
    min_return_difference, min_return_difference_hz
        min |1 + L| over the grid and where it occurs.
    closed_loop_poles
        Nominal closed-loop poles (z-plane).
    controller_poles
        Poles of the controller K (z-plane).
    """

    stable: bool
    gain_margin_upper_db: float
    gain_margin_lower_db: float
    gain_crossovers: tuple[Crossover, ...]
    phase_crossovers: tuple[Crossover, ...]
    phase_margin_deg: float
    delay_margin_s: float
    delay_margin_freq_s: float
    delay_margin_exact: bool
    min_return_difference: float
    min_return_difference_hz: float
    closed_loop_poles: Array
    controller_poles: Array

    @property
    def crossovers_hz(self) -> list[float]:
        """Gain-crossover frequencies, Hz."""
        return [c.frequency_hz for c in self.gain_crossovers]

    def to_dict(self) -> dict[str, object]:
        """JSON-ready summary; infinities become the strings ``"inf"``/``"-inf"``, NaN None."""

        def num(x: float) -> float | str | None:
            if math.isnan(x):
                return None
            return x if math.isfinite(x) else ("inf" if x > 0 else "-inf")

        return {
            "stable": self.stable,
            "gain_margin_upper_db": num(self.gain_margin_upper_db),
            "gain_margin_lower_db": num(self.gain_margin_lower_db),
            "phase_margin_deg": num(self.phase_margin_deg),
            "delay_margin_s": num(self.delay_margin_s),
            "delay_margin_freq_s": num(self.delay_margin_freq_s),
            "crossovers_hz": self.crossovers_hz,
            "phase_margins_deg": [c.value for c in self.gain_crossovers],
            "phase_crossovers_hz": [c.frequency_hz for c in self.phase_crossovers],
            "phase_crossover_gain_margins_db": [c.value for c in self.phase_crossovers],
            "min_return_difference": self.min_return_difference,
            "min_return_difference_hz": self.min_return_difference_hz,
            "closed_loop_poles": [[float(p.real), float(p.imag)] for p in self.closed_loop_poles],
            "controller_poles": [[float(p.real), float(p.imag)] for p in self.controller_poles],
            "max_controller_pole_radius": float(max(abs(self.controller_poles), default=0.0)),
        }


@dataclass(frozen=True, kw_only=True)
class MarginDemand:
    """What a designed loop must hold to: GM >= ``gain_margin_db`` both ways and PM >= ``phase_margin_deg``.

    Examples
    --------
    >>> MarginDemand(gain_margin_db=6.0, phase_margin_deg=40.0).met_by(
    ...     stable=True, gain_margin_upper_db=6.1, gain_margin_lower_db=-math.inf, phase_margin_deg=41.0)
    True
    """

    gain_margin_db: float = 6.0  # dB
    phase_margin_deg: float = 40.0  # deg

    def __post_init__(self) -> None:
        if not (math.isfinite(self.gain_margin_db) and self.gain_margin_db >= 0):
            raise ConfigError(f"must be a finite number >= 0 dB, found {self.gain_margin_db!r}", key="min_gain_margin_db")
        if not 0 <= self.phase_margin_deg < 180:
            raise ConfigError(
                f"must lie in [0, 180) deg (no loop has more phase margin), found {self.phase_margin_deg!r}",
                key="min_phase_margin_deg",
            )

    def met_by(
        self, *, stable: bool, gain_margin_upper_db: float, gain_margin_lower_db: float, phase_margin_deg: float
    ) -> bool:
        """Whether a loop with these margins meets the demand (an unstable loop never does)."""
        return (
            stable
            and gain_margin_upper_db >= self.gain_margin_db
            and gain_margin_lower_db <= -self.gain_margin_db
            and phase_margin_deg >= self.phase_margin_deg
        )

    def met_by_margins(self, m: LoopMargins) -> bool:
        """:meth:`met_by` for a loop's :class:`LoopMargins`."""
        return self.met_by(stable=m.stable, gain_margin_upper_db=m.gain_margin_upper_db,
                           gain_margin_lower_db=m.gain_margin_lower_db, phase_margin_deg=m.phase_margin_deg)


def frequency_grid(period: float, *, points: int = 20000, low_hz: float = 1e-3) -> Array:
    """A log-spaced grid from ``low_hz`` to just below Nyquist, Hz."""
    nyq = 0.5 / period
    return np.logspace(math.log10(low_hz), math.log10(nyq * (1 - 1e-9)), points)


def _refine(fun: Callable[[float], float], f: Array, idx: Array) -> list[float]:
    out = []
    for i in idx:
        a, b = float(f[i]), float(f[i + 1])
        try:
            out.append(float(scipy.optimize.brentq(fun, a, b, xtol=1e-12 * b, rtol=1e-12)))
        except ValueError:
            out.append(0.5 * (a + b))
    return out


def _gain_boundary(loop: Loop, lo: float, hi: float, *, iters: int = 80) -> float:
    """Bisect (in log gain) between a stable gain ``lo`` and an unstable gain ``hi``."""
    a, b = math.log(lo), math.log(hi)
    for _ in range(iters):
        mid = 0.5 * (a + b)
        if loop.spectral_radius(math.exp(mid)) < 1.0:
            a = mid
        else:
            b = mid
        if abs(b - a) < 1e-12:
            break
    return math.exp(0.5 * (a + b))


def stable_gain_interval(loop: Loop, *, span_db: float = 120.0, points: int = 241) -> tuple[float, float]:
    """(lower, upper) gain margins in dB from the closed-loop eigenvalues at gains around 1.

    Scans gains 10^(g/20) for g in [-span_db, span_db], keeps the connected stable interval
    containing 0 dB, and bisects its ends. Returns (nan, nan) if the nominal loop is unstable.
    """
    if loop.spectral_radius(1.0) >= 1.0:
        return math.nan, math.nan
    up = np.linspace(0.0, span_db, points // 2 + 1)[1:]
    upper = math.inf
    prev = 0.0
    for g in up:
        if loop.spectral_radius(10 ** (g / 20)) >= 1.0:
            upper = 20 * math.log10(_gain_boundary(loop, 10 ** (prev / 20), 10 ** (g / 20)))
            break
        prev = g
    lower = -math.inf
    prev = 0.0
    for g in -up:
        if loop.spectral_radius(10 ** (g / 20)) >= 1.0:
            lower = 20 * math.log10(_gain_boundary(loop, 10 ** (prev / 20), 10 ** (g / 20)))
            break
        prev = g
    return lower, upper


def exact_delay_margin(loop: Loop, *, max_samples: float = 20.0, steps_per_sample: int = 20) -> float:
    """The smallest input delay (s) that destabilises the sampled-data loop, from eigenvalues.

    Scans delays from 0 to ``max_samples`` sample periods and bisects the first unstable
    one; ``inf`` if none is found, NaN if the undelayed loop is unstable.
    """

    def stable(tau: float) -> bool:
        return bool(max(abs(np.linalg.eigvals(loop.delayed_closed_loop_matrix(tau)))) < 1.0)

    if not stable(0.0):
        return math.nan
    T = loop.period
    grid = np.arange(1, int(max_samples * steps_per_sample) + 1) * (T / steps_per_sample)
    lo = 0.0
    for tau in grid:
        if not stable(float(tau)):
            a, b = lo, float(tau)
            while b - a > 1e-9 * T:
                mid = 0.5 * (a + b)
                a, b = (mid, b) if stable(mid) else (a, mid)
            return 0.5 * (a + b)
        lo = float(tau)
    return math.inf


def loop_margins(
    loop: Loop, *, points: int = 20000, exact_delay: bool = True, gain_span_db: float = 120.0
) -> LoopMargins:
    """Every crossover, the stable gain interval, phase, delay and modulus margins, and the poles.

    Parameters
    ----------
    loop
        From :func:`fixed_gain_loop`.
    points
        Size of the log-spaced frequency grid up to Nyquist.
    exact_delay
        Compute the exact delay margin when the loop knows its continuous plant (a few hundred
        eigenvalue problems); False keeps the frequency-domain estimate, for fast screening.
    gain_span_db
        The eigenvalue scan covers gains within ± this many dB (1 dB steps); margins beyond it
        are reported as ±inf. A tuner that only asks "is GM >= 6 dB?" can scan ±7 dB.

    Examples
    --------
    >>> import numpy as np
    >>> from gimbalstab.model.lti import DiscreteSS
    >>> P = DiscreteSS(A=[[1.0]], B=[[1.0]], C=[[-1.0]], D=[[0.0]], dt=0.01)  # -1/(z-1)
    >>> K = DiscreteSS(A=np.zeros((0, 0)), B=np.zeros((0, 1)), C=np.zeros((1, 0)), D=[[0.5]], dt=0.01)
    >>> m = loop_margins(Loop(plant=P, controller=K))
    >>> round(m.gain_margin_upper_db, 6)  # the pole 1 - 0.5 k leaves at k = 4
    12.0412
    """
    f = frequency_grid(loop.period, points=points)
    L = loop.response(f)
    mag = np.abs(L)

    def logmag(x: float) -> float:
        return float(np.log(np.abs(loop.response(np.array([x]))[0])))

    def imag(x: float) -> float:
        return float(loop.response(np.array([x]))[0].imag)

    gidx = np.nonzero(np.diff(np.sign(np.log(mag))) != 0)[0]
    gains = []
    for fc in _refine(logmag, f, gidx):
        Lc = loop.response(np.array([fc]))[0]
        pm = (math.degrees(np.angle(Lc)) + 180.0 + 180.0) % 360.0 - 180.0  # 180 + angle, in [-180, 180)
        gains.append(Crossover(frequency_hz=fc, value=float(pm)))
    pidx = np.nonzero((np.diff(np.sign(L.imag)) != 0) & (L.real[:-1] + L.real[1:] < 0))[0]
    phases = []
    for fp in _refine(imag, f, pidx):
        Lp = loop.response(np.array([fp]))[0]
        if Lp.real < 0:
            phases.append(Crossover(frequency_hz=fp, value=float(-20 * math.log10(abs(Lp)))))
    nyq = loop.response(np.array([0.5 / loop.period]))[0]
    if nyq.real < 0 and abs(nyq.imag) < 1e-9 * max(1.0, abs(nyq)):
        phases.append(Crossover(frequency_hz=0.5 / loop.period, value=float(-20 * math.log10(abs(nyq)))))

    pm_min = min((abs(c.value) for c in gains), default=math.inf)
    # A delay only adds phase lag: at a crossover it needs (PM mod 360) deg of it.
    delays = [math.radians(c.value % 360.0) / (2 * math.pi * c.frequency_hz) for c in gains]
    delay_freq = float(min(delays, default=math.inf))
    exact = exact_delay and loop.continuous_plant is not None
    lower, upper = stable_gain_interval(loop, span_db=gain_span_db, points=2 * int(math.ceil(gain_span_db)) + 1)
    rd = np.abs(1.0 + L)
    i = int(np.argmin(rd))
    poles = np.linalg.eigvals(loop.closed_loop_matrix(1.0))
    kpoles = np.linalg.eigvals(loop.controller.A) if loop.controller.A.size else np.empty(0, dtype=complex)
    return LoopMargins(
        stable=bool(max(abs(poles)) < 1.0),
        gain_margin_upper_db=upper,
        gain_margin_lower_db=lower,
        gain_crossovers=tuple(gains),
        phase_crossovers=tuple(phases),
        phase_margin_deg=float(pm_min),
        delay_margin_s=exact_delay_margin(loop) if exact else delay_freq,
        delay_margin_freq_s=delay_freq,
        delay_margin_exact=exact,
        min_return_difference=float(rd[i]),
        min_return_difference_hz=float(f[i]),
        closed_loop_poles=poles,
        controller_poles=np.asarray(kpoles, dtype=complex),
    )
