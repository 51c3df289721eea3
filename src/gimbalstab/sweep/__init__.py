"""Robustness sweeps: parameter distributions, Monte Carlo runs on Dask, resumable results.

The config layer reads a spec (:func:`gimbalstab.config.load_sweep_spec`); this layer
runs it (:func:`run_sweep`) and summarises its table (:func:`summarise`). The spec
types load eagerly; the engine, the store and the summary (numerics, pyarrow) load on
first use, so reading a spec stays cheap.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from gimbalstab.params import with_values
from gimbalstab.sweep.sampling import run_values, spec_hash, sweepable_keys
from gimbalstab.sweep.spec import (
    CONTROLLERS,
    METRICS,
    Choice,
    Grid,
    LogUniform,
    Normal,
    Parameter,
    SweepSpec,
    Tolerance,
    Uniform,
    example_path,
)

if TYPE_CHECKING:
    from gimbalstab.sweep.execute import Engine, SweepOutcome, auto_chunk_size, run_sweep
    from gimbalstab.sweep.runner import run_chunk
    from gimbalstab.sweep.store import open_store, read_results
    from gimbalstab.sweep.summary import ControllerSummary, summarise

_LAZY = {
    "Engine": "execute",
    "SweepOutcome": "execute",
    "auto_chunk_size": "execute",
    "run_sweep": "execute",
    "run_chunk": "runner",
    "open_store": "store",
    "read_results": "store",
    "ControllerSummary": "summary",
    "summarise": "summary",
}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        return getattr(importlib.import_module(f"gimbalstab.sweep.{_LAZY[name]}"), name)
    raise AttributeError(f"module 'gimbalstab.sweep' has no attribute {name!r}")


__all__ = [
    "CONTROLLERS",
    "METRICS",
    "Choice",
    "ControllerSummary",
    "Engine",
    "Grid",
    "LogUniform",
    "Normal",
    "Parameter",
    "SweepOutcome",
    "SweepSpec",
    "Tolerance",
    "Uniform",
    "auto_chunk_size",
    "example_path",
    "open_store",
    "read_results",
    "run_chunk",
    "run_sweep",
    "run_values",
    "spec_hash",
    "summarise",
    "sweepable_keys",
    "with_values",
]
