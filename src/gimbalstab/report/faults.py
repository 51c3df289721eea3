"""The fault-injection table: each fault, for each controller, in Python and in the generated C (docs/faults.md).

Every run is the reference loop on the same seeds: a fault-free run per controller and
language, then one run per fault. The C is the generated controller compiled as a
shared library (:mod:`gimbalstab.codegen.sil`), stepped by the same loop, so it sees
the z sequence that its own outputs produce.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from gimbalstab.analysis.faults import RECOVERY_HOLD, peak_during, recovery_time, recovery_tolerance
from gimbalstab.codegen.sil import compiled_controller
from gimbalstab.controllers import fixed_gain as _fixed_gain
from gimbalstab.controllers.fixed_gain import FaultPolicy, FixedGainController
from gimbalstab.controllers.monitor import InnovationMonitor
from gimbalstab.design.fixed_gain import FixedGainForm
from gimbalstab.model.faults import Fault
from gimbalstab.sim import SampledPlant, simulate

LANGUAGES = ("python", "c")
FLAG_NAMES = {v: k.removeprefix("FAULT_").lower() for k, v in vars(_fixed_gain).items()
              if k.startswith("FAULT_") and isinstance(v, int)}


def standard_faults(*, start: float, window: float, period: float) -> tuple[Fault, ...]:
    """One fault of each kind over ``[start, start + window)``; the lost computation is one sample.

    Examples
    --------
    >>> [f.kind for f in standard_faults(start=1.0, window=0.02, period=0.0025)][:3]
    ['dropout', 'dropout', 'stuck']
    """
    end = start + window
    return (
        Fault(kind="dropout", start=start, end=end),
        Fault(kind="dropout", start=start, end=end, hold=True),
        Fault(kind="stuck", start=start, end=end, value=2.0),
        Fault(kind="spike", start=start, end=end, value=3.0, every=4),
        Fault(kind="spike", start=start, end=end, value=1e6, every=4),
        Fault(kind="nan", start=start, end=end),
        Fault(kind="saturation", start=start, end=end, value=1.0),
        Fault(kind="skip", start=start, end=start + period),
    )


def flag_names(bits: int) -> str:
    """``"input"``, ``"input+state"``, or ``"none"`` for the bits of a controller's ``fault``."""
    names = [name for bit, name in sorted(FLAG_NAMES.items()) if bits & bit]
    unknown = bits & ~sum(FLAG_NAMES)
    return "+".join(names + ([f"0x{unknown:x}"] if unknown else [])) or "none"


class Recorder:
    """A controller that records the u, the fault bits and the acceptance of each sample of the controller it wraps."""

    def __init__(self, inner: Any) -> None:
        self.inner = inner
        self.period = float(inner.period)
        self.u: list[float] = []
        self.bits: list[int] = []
        self.accepted: list[bool] = []

    def reset(self) -> None:
        self.inner.reset()
        self.u.clear()
        self.bits.clear()
        self.accepted.clear()

    def step(self, z: float, cmd: float) -> float:
        u = self.inner.step(z, cmd)
        self.u.append(u)
        self.bits.append(int(self.inner.fault))
        self.accepted.append(self.inner.outage == 0)  # a rejected sample leaves the outage run >= 1
        return float(u)


def reacquired_after(accepted: Sequence[bool], *, end: int, period: float) -> float | None:
    """Time from sample ``end`` until the controller accepts every later sample, s; None if it does not.

    As for the recovery time, at least :data:`~gimbalstab.analysis.faults.RECOVERY_HOLD` s of
    accepted samples must remain; 0 when no sample after ``end`` is rejected.

    Examples
    --------
    >>> reacquired_after([True] * 10 + [False] * 3 + [True] * 200, end=10, period=0.0025)
    0.0075
    """
    rejected = np.nonzero(~np.asarray(accepted[end:], dtype=bool))[0]
    first = int(rejected[-1]) + 1 if rejected.size else 0
    if (len(accepted) - end - first) * period < RECOVERY_HOLD - 1e-12:
        return None
    return first * period


def _rms_at_end(los_rate: np.ndarray, period: float) -> float:
    tail = los_rate[-max(round(RECOVERY_HOLD / period), 1):]
    return float(np.sqrt(np.mean(np.square(tail))))


@dataclass(frozen=True, kw_only=True)
class FaultRow:
    """One fault on one controller in one language.

    Attributes
    ----------
    fault, controller, language
        :meth:`Fault.describe`, the controller's name, ``"python"`` or ``"c"``.
    flags
        The fault bits raised in the run (the fault-free run raises none).
    rejected
        Samples the controller rejected in the run.
    peak_los_rate
        max |LOS rate| during the window, rad/s.
    recovery
        s after the window until the run rejoins the fault-free one; None if it does not.
    reacquired
        s after the window until the controller accepts every later sample
        (:func:`reacquired_after`); None if it does not.
    los_rms_end, nominal_los_rms_end
        LOS-rate rms over the last 0.5 s of the run and of the fault-free run, rad/s: a
        loop that has re-acquired without rejoining the fault-free run shows its quality here.
    u_finite
        Whether every u of the run was finite.
    """

    fault: str
    controller: str
    language: str
    flags: str
    rejected: int
    peak_los_rate: float
    recovery: float | None
    reacquired: float | None
    los_rms_end: float
    nominal_los_rms_end: float
    u_finite: bool


def fault_study(
    plant: SampledPlant,
    forms: dict[str, tuple[FixedGainForm, InnovationMonitor | None]],
    faults: Sequence[Fault],
    *,
    duration: float,
    seed: int,
    discard: float,
    languages: Sequence[str] = LANGUAGES,
    policy: FaultPolicy = FaultPolicy(),
    progress: Callable[[str], None] | None = None,
) -> list[FaultRow]:
    """Run every fault on every controller (its form and innovation monitor) in every language; one :class:`FaultRow` each.

    ``policy`` is the controllers' fault policy, in Python and in C alike.
    """
    rows = []
    for name, (form, monitor) in forms.items():
        for language in languages:
            def run(fault: Fault | None, form: FixedGainForm = form, language: str = language,
                    monitor: InnovationMonitor | None = monitor) -> tuple[Any, Recorder]:
                ctl = (FixedGainController(form, faults=policy, monitor=monitor) if language == "python"
                       else compiled_controller(form, faults=policy, monitor=monitor))
                rec = Recorder(ctl)
                res = simulate(plant, rec, duration=duration, rng=np.random.default_rng(seed),
                               engine="reference", faults=(fault,) if fault else ())
                return res, rec

            nominal, _ = run(None)
            tol = recovery_tolerance(nominal, discard=discard)
            for fault in faults:
                if progress is not None:
                    progress(f"{name} ({language}): {fault.describe()}")
                res, rec = run(fault)
                window = fault.samples(plant.period)
                rows.append(FaultRow(
                    fault=fault.describe(), controller=name, language=language,
                    flags=flag_names(rec.bits[-1]),  # sticky: every bit raised in the run
                    rejected=int(rec.inner.n_faults),
                    peak_los_rate=peak_during(res, fault),
                    recovery=recovery_time(res.los_rate, nominal.los_rate, end=window.stop,
                                           period=plant.period, tolerance=tol),
                    reacquired=reacquired_after(rec.accepted, end=window.stop, period=plant.period),
                    los_rms_end=_rms_at_end(res.los_rate, plant.period),
                    nominal_los_rms_end=_rms_at_end(nominal.los_rate, plant.period),
                    u_finite=bool(np.all(np.isfinite(rec.u))),
                ))
    return rows


def _pair(rows: dict[str, FaultRow], show: Callable[[FaultRow], str]) -> str:
    values = [show(rows[lang]) for lang in LANGUAGES if lang in rows]
    return values[0] if len(set(values)) == 1 else " / ".join(values)


def _recovery(row: FaultRow) -> str:
    return "not recovered" if row.recovery is None else f"{row.recovery:.3f}"


def _reacquired(row: FaultRow) -> str:
    return "never" if row.reacquired is None else f"{row.reacquired:.3f}"


def _peak(row: FaultRow) -> str:
    return "diverged" if math.isnan(row.peak_los_rate) else f"{1e3 * row.peak_los_rate:.1f}"


def fault_table_markdown(rows: Sequence[FaultRow]) -> str:
    """The table as Markdown: one line per fault and controller; "a / b" where Python and C differ."""
    groups: dict[tuple[str, str], dict[str, FaultRow]] = {}
    for r in rows:
        groups.setdefault((r.fault, r.controller), {})[r.language] = r
    lines = [
        "| fault | controller | flags raised | rejected samples | max \\|LOS rate\\| during, mrad/s | "
        "inputs trusted again after, s | recovery after, s | u finite |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for (fault, controller), g in groups.items():
        lines.append(
            f"| {fault} | {controller} | {_pair(g, lambda r: r.flags)} | {_pair(g, lambda r: str(r.rejected))} | "
            f"{_pair(g, _peak)} | {_pair(g, _reacquired)} | {_pair(g, _recovery)} | "
            f"{_pair(g, lambda r: 'yes' if r.u_finite else 'NO')} |"
        )
    return "\n".join(lines) + "\n"


def fault_rows_json(rows: Sequence[FaultRow]) -> list[dict[str, Any]]:
    """The rows as JSON-ready dicts (the peak in rad/s, the recovery in s or null)."""
    return [asdict(r) for r in rows]
