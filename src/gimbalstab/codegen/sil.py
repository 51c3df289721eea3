"""Software in the loop: the generated C, compiled and loaded, behind the Python controller protocol.

:func:`compiled_controller` writes the sources of :func:`~gimbalstab.codegen.generate_c`
with a small shim into a fresh temporary directory, compiles them as a shared library
with the system's C compiler (``$CC`` or ``cc``) and loads it with :mod:`ctypes`. The
shim holds one ``<name>_state`` and reads its ``fault`` bits, so this module needs no
copy of the state's layout.
"""

from __future__ import annotations

import ctypes
import os
import shutil
import subprocess
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import TypeVar

from gimbalstab.codegen.emit import CSources, Provenance, generate_c
from gimbalstab.controllers.fixed_gain import FaultPolicy
from gimbalstab.controllers.monitor import InnovationMonitor
from gimbalstab.design.fixed_gain import FixedGainForm
from gimbalstab.errors import GimbalstabError

SHIM = """#include "{name}.h"
static {name}_state s;
void sil_init(void) {{ {name}_init(&s); }}
void sil_reset(void) {{ {name}_reset(&s); }}
double sil_step(double z, double cmd) {{ return (double){name}_step(&s, ({name}_real)z, ({name}_real)cmd); }}
unsigned int sil_fault(void) {{ return s.fault; }}
unsigned long sil_n_faults(void) {{ return s.n_faults; }}
unsigned int sil_outage(void) {{ return s.outage; }}
unsigned long sil_n_outages(void) {{ return s.n_outages; }}
"""


T = TypeVar("T")


class SILError(GimbalstabError, RuntimeError):
    """The generated C could not be compiled or loaded (no compiler, a compiler error)."""


class CompiledController:
    """A generated controller in a shared library: ``reset()``, ``step(z, cmd) -> u``, ``fault``, ``n_faults``,
    ``outage`` and ``n_outages``, as :class:`~gimbalstab.controllers.FixedGainController` names them."""

    def __init__(self, library: Path, *, period: float) -> None:
        self.lib = ctypes.CDLL(str(library))
        self.period = period
        self.lib.sil_step.restype = ctypes.c_double
        self.lib.sil_step.argtypes = [ctypes.c_double, ctypes.c_double]
        self.lib.sil_fault.restype = ctypes.c_uint
        self.lib.sil_n_faults.restype = ctypes.c_ulong
        self.lib.sil_outage.restype = ctypes.c_uint
        self.lib.sil_n_outages.restype = ctypes.c_ulong
        self.lib.sil_init()

    def reset(self) -> None:
        self.lib.sil_reset()

    def step(self, z: float, cmd: float) -> float:
        return float(self.lib.sil_step(z, cmd))

    @property
    def fault(self) -> int:
        """The ``<name>_state.fault`` bits, sticky until reset."""
        return int(self.lib.sil_fault())

    @property
    def n_faults(self) -> int:
        return int(self.lib.sil_n_faults())

    @property
    def outage(self) -> int:
        """Rejected samples in a row, up to the input-fault limit."""
        return int(self.lib.sil_outage())

    @property
    def n_outages(self) -> int:
        return int(self.lib.sil_n_outages())


def compiled_controller(
    form: FixedGainForm, *, name: str = "gs_sil", real: str = "double", faults: FaultPolicy | None = None,
    monitor: InnovationMonitor | None = None,
) -> CompiledController:
    """Generate, compile and load the C of ``form`` (``-std=c99 -O2``), a fresh library per call.

    Raises
    ------
    SILError
        When there is no C compiler or it fails; the message says which and why.
    """
    sources: CSources = generate_c(
        form, name=name, real=real, provenance=Provenance(controller="sil", config_hash="0" * 64), faults=faults,
        monitor=monitor,
    )
    return compile_and_load(sources, shim=SHIM.format(name=name),
                            load=lambda library: CompiledController(library, period=form.period))


def compile_and_load(sources: CSources, *, shim: str, load: Callable[[Path], T], libraries: tuple[str, ...] = ()) -> T:
    """Compile ``sources`` and ``shim`` into a shared library in a fresh temporary directory and return ``load(it)``.

    ``libraries`` are linked after the objects (e.g. ``("-lm",)``).

    Raises
    ------
    SILError
        When there is no C compiler or it fails; the message says which and why.
    """
    cc = os.environ.get("CC") or shutil.which("cc")
    if not cc:
        raise SILError("no C compiler found for the C runs: install cc or set $CC")
    directory = Path(tempfile.mkdtemp(prefix="gimbalstab-sil-"))
    try:  # the loaded library stays mapped once its file is gone
        sources.write(directory)
        (directory / "sil_shim.c").write_text(shim, encoding="utf-8")
        library = directory / f"lib{sources.name}.so"
        _compile([cc, "-std=c99", "-O2", "-fPIC", "-shared", f"{sources.name}.c", "sil_shim.c", "-o", library.name,
                  *libraries], directory)
        return load(library)
    finally:
        shutil.rmtree(directory, ignore_errors=True)


def _compile(cmd: list[str], directory: Path) -> None:
    try:
        proc = subprocess.run(cmd, cwd=directory, capture_output=True, text=True, timeout=120)
    except (OSError, subprocess.TimeoutExpired) as exc:
        raise SILError(f"cannot run the C compiler {cmd[0]}: {exc.__class__.__name__}") from None
    if proc.returncode != 0:
        first = (proc.stderr.strip().splitlines() or ["no message"])[0]
        raise SILError(f"the C compiler {cmd[0]} failed on the generated controller: {first}")
