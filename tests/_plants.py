"""Gimbals other than the brassboard, shared by the tests of the general plant."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from gimbalstab.params import Scenario
from tests._helpers import load

TWO_MODE = Path(__file__).resolve().parents[1] / "examples" / "two_mode.toml"


def modes(*specs: tuple[float, float, float]) -> list[dict[str, float]]:
    """``[[gimbal.modes]]`` tables from (frequency Hz, damping, modal gain) triples."""
    return [{"frequency_hz": f, "damping": z, "modal_gain": a} for f, z, a in specs]


def two_mode(**overrides: Any) -> Scenario:
    """The two-mode gimbal of ``examples/two_mode.toml``: 166 Hz and 420 Hz, T = 1 ms."""
    from gimbalstab.config.loader import read_toml

    doc = read_toml(TWO_MODE)
    for table, values in overrides.items():
        doc.setdefault(table, {}).update(values)
    return load(doc)


def rigid(**overrides: Any) -> Scenario:
    """A rigid-body gimbal (no modes) with the brassboard's other blocks."""
    return load({"gimbal": {"modes": []}, **overrides})


def three_mode(**overrides: Any) -> Scenario:
    """Three modes at 1 kHz sampling: 120, 166 and 300 Hz."""
    doc: dict[str, Any] = {
        "gimbal": {"modes": modes((120.0, 0.02, -0.05), (166.0, 0.01, -0.16), (300.0, 0.02, -0.04))},
        "sampling": {"period": 0.001},
    }
    doc.update(overrides)
    return load(doc)
