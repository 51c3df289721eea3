"""The ``[[faults]]`` tables of a config file: fault injection for simulated runs (docs/faults.md)."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict

from gimbalstab.errors import ConfigError
from gimbalstab.model.faults import Fault, check_faults


class FaultTable(BaseModel):
    """One ``[[faults]]`` table; :class:`~gimbalstab.model.faults.Fault` checks the values."""

    model_config = ConfigDict(extra="forbid", strict=True, frozen=True)

    kind: str
    start: float  # s
    end: float  # s
    value: float = 0.0  # V
    hold: bool = False
    every: int = 1  # samples


def build_faults(tables: list[FaultTable], *, period: float) -> tuple[Fault, ...]:
    """The faults of validated tables, each error naming ``faults[i].<key>``.

    Examples
    --------
    >>> build_faults([FaultTable(kind="nan", start=1.0, end=1.0)], period=0.0025)
    Traceback (most recent call last):
    ...
    gimbalstab.errors.ConfigError: faults[0].end: must be > start = 1 s, found 1.0
    """
    faults = []
    for i, table in enumerate(tables):
        try:
            faults.append(Fault(**table.model_dump()))  # Fault checks kind against FAULT_KINDS
        except ConfigError as exc:
            raise exc.with_prefix(f"faults[{i}]") from None
    check_faults(faults, period=period)
    return tuple(faults)
