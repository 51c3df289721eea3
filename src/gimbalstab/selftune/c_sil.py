"""The generated C of the self-tuning LQG, compiled and loaded, behind the Python controller protocol.

As :mod:`gimbalstab.codegen.sil` does for the fixed-gain C: the sources and a shim that holds
one ``<name>_state`` and reads its fields are compiled into a fresh temporary directory with
the system's C compiler (``$CC`` or ``cc``, ``-std=c99 -O2``, linked with libm for ``sqrt``)
and loaded with :mod:`ctypes`.
"""

from __future__ import annotations

import ctypes
import math
from pathlib import Path
from typing import Any

import numpy as np

from gimbalstab.codegen import Provenance
from gimbalstab.codegen.sil import compile_and_load
from gimbalstab.controllers.fixed_gain import FaultPolicy
from gimbalstab.selftune.build import SelfTuneDesign
from gimbalstab.selftune.c_emit import generate_selftune_c
from gimbalstab.sim.packing import ExternalStep

#: The fields the shim reads, as (name, C type of ctypes).
FIELDS: tuple[tuple[str, type[ctypes._SimpleCData[Any]]], ...] = (
    ("estimate_hz", ctypes.c_double), ("spread_hz", ctypes.c_double), ("frequency_hz", ctypes.c_double),
    ("innovation_ratio", ctypes.c_double), ("scheduled", ctypes.c_uint), ("reason", ctypes.c_uint),
    ("switch_k", ctypes.c_ulong), ("n_switches", ctypes.c_ulong), ("n_fallbacks", ctypes.c_ulong),
    ("n_changes", ctypes.c_ulong), ("fault", ctypes.c_uint), ("n_faults", ctypes.c_ulong),
    ("outage", ctypes.c_uint), ("n_outages", ctypes.c_ulong),
)
_C_TYPES: dict[type[ctypes._SimpleCData[Any]], str] = {ctypes.c_double: "double", ctypes.c_uint: "unsigned int", ctypes.c_ulong: "unsigned long"}


def _shim(name: str) -> str:
    lines = [f'#include "{name}.h"', f"static {name}_state s;",
             f"void sil_init(void) {{ {name}_init(&s); }}", f"void sil_reset(void) {{ {name}_reset(&s); }}",
             f"double sil_step(double z, double cmd) {{ return {name}_step(&s, z, cmd); }}"]
    lines += [f"{_C_TYPES[t]} sil_{f}(void) {{ return s.{f}; }}" for f, t in FIELDS]
    lines += [f"unsigned long sil_state_size(void) {{ return (unsigned long)sizeof({name}_state); }}",  # a state per run
              f"void sil_init_at(void *p) {{ {name}_init(({name}_state *)p); }}",
              f"double sil_step_at(void *p, double z, double cmd) {{ return {name}_step(({name}_state *)p, z, cmd); }}"]
    return "\n".join(lines) + "\n"


class CompiledSelfTune:
    """A generated self-tuning LQG in a shared library: ``reset()``, ``step(z, cmd) -> u``, ``period``,
    and :meth:`field` for any of :data:`FIELDS`."""

    def __init__(self, library: Path, *, period: float) -> None:
        self.lib = ctypes.CDLL(str(library))
        self.period = period
        self.lib.sil_step.restype = ctypes.c_double
        self.lib.sil_step.argtypes = [ctypes.c_double, ctypes.c_double]
        for f, t in FIELDS:
            getattr(self.lib, f"sil_{f}").restype = t
        self.lib.sil_state_size.restype = ctypes.c_ulong
        self.lib.sil_init_at.argtypes = [ctypes.c_void_p]
        self.lib.sil_init()

    def reset(self) -> None:
        self.lib.sil_reset()

    def step(self, z: float, cmd: float) -> float:
        return float(self.lib.sil_step(z, cmd))

    def field(self, name: str) -> float:
        """The state's field ``name`` (one of :data:`FIELDS`) after the last step."""
        return float(getattr(self.lib, f"sil_{name}")())

    @property
    def friction_estimate(self) -> float:
        return math.nan  # the state's T_f hat is not read back

    def external_step(self, *, saturation: float) -> ExternalStep:
        """A fresh, initialised state of its own and the C step, for the compiled loop (:mod:`gimbalstab.sim.batch`).

        ``saturation`` is u_max, V, that the loop clips to and counts (the C clips to its own).
        """
        state = np.zeros(-(-int(self.lib.sil_state_size()) // 8))  # float64 words: aligned for any field
        self.lib.sil_init_at(ctypes.c_void_p(state.ctypes.data))
        address = ctypes.cast(self.lib.sil_step_at, ctypes.c_void_p).value
        return ExternalStep(address=int(address or 0), state=state, saturation=float(saturation), period=self.period)


def compiled_selftune(design: SelfTuneDesign, *, name: str = "gs_selftune_sil",
                      faults: FaultPolicy | None = None) -> CompiledSelfTune:
    """Generate, compile and load the C of ``design``, a fresh library per call.

    Raises
    ------
    gimbalstab.codegen.sil.SILError
        When there is no C compiler or it fails; the message says which and why.
    """
    sources = generate_selftune_c(design, name=name, faults=faults,
                                  provenance=Provenance(controller="sil", config_hash="0" * 64))
    period = float(design.controller().period)
    return compile_and_load(sources, shim=_shim(name), libraries=("-lm",),
                            load=lambda library: CompiledSelfTune(library, period=period))
