"""Faults injected into the sampled loop: the gyro error z before the controller, the control u after it.

Each :class:`Fault` acts on the samples ``k`` with ``start <= k T < end`` (docs/faults.md):

==============  ================================================================================
kind            what the loop does during the window
==============  ================================================================================
``dropout``     the gyro reads nothing: z' = 0, or (``hold = true``) the last z before the window
``stuck``       the gyro is stuck: z' = ``value`` V, whatever the gimbal does
``spike``       z' = z + ``value`` V on every ``every``-th sample of the window, from its first
``nan``         z' = NaN on every ``every``-th sample of the window
``saturation``  the motor saturates at a lower limit: u' = clip(u, -``value``, ``value``) V
``skip``        a sample's computation is lost: the amplifier keeps u_{k-1} on every ``every``-th
                sample (the controller has stepped, its result misses the output)
==============  ================================================================================

:class:`FaultInjector` applies a list of faults, in order, one sample at a time; it is
what :func:`gimbalstab.sim.simulate` calls when given ``faults``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal, get_args

from gimbalstab.errors import ConfigError

FaultKind = Literal["dropout", "stuck", "spike", "nan", "saturation", "skip"]
FAULT_KINDS: tuple[str, ...] = get_args(FaultKind)
MEASUREMENT_FAULTS = ("dropout", "stuck", "spike", "nan")  # act on z, before the controller
CONTROL_FAULTS = ("saturation", "skip")  # act on u, after the controller


@dataclass(frozen=True, kw_only=True)
class Fault:
    """One fault over the time window ``[start, end)``.

    Attributes
    ----------
    kind
        One of :data:`FAULT_KINDS` (see the module).
    start, end
        The window, s from the start of the run; ``0 <= start < end``.
    value
        ``stuck``: the reading z', V. ``spike``: the amplitude added to z, V.
        ``saturation``: the lowered motor limit, V (>= 0). Unused by the others.
    hold
        ``dropout`` only: hold the last z before the window instead of reading 0.
    every
        ``spike``, ``nan``, ``skip``: act on every ``every``-th sample of the window (>= 1).

    Examples
    --------
    >>> Fault(kind="nan", start=1.0, end=1.1).describe()
    'nan, 1-1.1 s'
    >>> Fault(kind="skip", start=1.0, end=0.5)
    Traceback (most recent call last):
    ...
    gimbalstab.errors.ConfigError: end: must be > start = 1 s, found 0.5
    """

    kind: FaultKind
    start: float  # s
    end: float  # s
    value: float = 0.0  # V
    hold: bool = False
    every: int = 1  # samples

    def __post_init__(self) -> None:
        if self.kind not in FAULT_KINDS:
            raise ConfigError(f"unknown fault kind {self.kind!r}; expected one of {', '.join(FAULT_KINDS)}", key="kind")
        for name in ("start", "end", "value"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ConfigError(f"must be a finite number, found {v!r}", key=name)
        if self.start < 0:
            raise ConfigError(f"must be >= 0 s, found {self.start!r}", key="start")
        if not self.end > self.start:
            raise ConfigError(f"must be > start = {self.start:g} s, found {self.end!r}", key="end")
        if self.kind == "saturation" and self.value < 0:
            raise ConfigError(f"the lowered motor limit must be >= 0 V, found {self.value!r}", key="value")
        if isinstance(self.every, bool) or not isinstance(self.every, int) or self.every < 1:
            raise ConfigError(f"must be an integer >= 1, found {self.every!r}", key="every")
        if self.hold and self.kind != "dropout":
            raise ConfigError(f"applies to kind = 'dropout' only, found kind = {self.kind!r}", key="hold")

    def samples(self, period: float) -> range:
        """The sample indices ``k`` with ``start <= k T < end`` (to 1e-9 of a period)."""
        return range(math.ceil(self.start / period - 1e-9), math.ceil(self.end / period - 1e-9))

    def acts(self, k: int, period: float) -> bool:
        """Whether the fault changes sample ``k``."""
        window = self.samples(period)
        return k in window and (k - window.start) % self.every == 0

    def describe(self) -> str:
        """A short label: kind, its value and the window."""
        detail = {
            "dropout": " (held)" if self.hold else " (z = 0)",
            "stuck": f" at {self.value:g} V",
            "spike": f" {self.value:g} V" + (f" every {self.every}" if self.every > 1 else ""),
            "nan": f" every {self.every}" if self.every > 1 else "",
            "saturation": f" at {self.value:g} V",
            "skip": f" every {self.every}" if self.every > 1 else "",
        }[self.kind]
        return f"{self.kind}{detail}, {self.start:g}-{self.end:g} s"


def check_faults(faults: Sequence[Fault], *, period: float, key: str = "faults") -> None:
    """Refuse a window that holds no sample of ``period``, naming ``faults[i].end``."""
    for i, f in enumerate(faults):
        window = f.samples(period)
        if window.start >= window.stop:  # not len(): an end of 1e300 s is a window longer than ssize_t
            raise ConfigError(
                f"the window [{f.start:g}, {f.end:g}) s holds no sample of sampling.period = {period:g} s",
                key=f"{key}[{i}].end",
            )


class FaultInjector:
    """Applies faults to one run, sample by sample: :meth:`measurement` on z, :meth:`control` on u.

    It keeps the last z before each ``dropout (hold)`` window and the last u it passed
    (u_{-1} = 0, as the loop's), so the same calls in the same order give the same values.

    Examples
    --------
    >>> inj = FaultInjector([Fault(kind="dropout", start=0.01, end=0.02, hold=True)], period=0.005)
    >>> [inj.measurement(k, float(k)) for k in range(5)]
    [0.0, 1.0, 1.0, 1.0, 4.0]
    """

    def __init__(self, faults: Sequence[Fault], *, period: float) -> None:
        check_faults(faults, period=period)
        self.faults = tuple(faults)
        self.period = period
        self.reset()

    def reset(self) -> None:
        self._held = [0.0] * len(self.faults)
        self._u_prev = 0.0

    def measurement(self, k: int, z: float) -> float:
        """z' for sample ``k`` from the reading z, V."""
        for i, f in enumerate(self.faults):
            if f.kind not in MEASUREMENT_FAULTS:
                continue
            if not f.acts(k, self.period):
                if f.hold and k < f.samples(self.period).start:
                    self._held[i] = z
                continue
            if f.kind == "dropout":
                z = self._held[i] if f.hold else 0.0
            elif f.kind == "stuck":
                z = f.value
            elif f.kind == "spike":
                z = z + f.value
            else:
                z = math.nan
        return z

    def control(self, k: int, u: float) -> float:
        """u' that reaches the plant at sample ``k`` from the controller's u, V."""
        for f in self.faults:
            if f.kind in CONTROL_FAULTS and f.acts(k, self.period):
                u = self._u_prev if f.kind == "skip" else min(max(u, -f.value), f.value)
        self._u_prev = u
        return u

    def active(self, k: int) -> bool:
        """Whether any fault's window holds sample ``k``."""
        return any(k in f.samples(self.period) for f in self.faults)
