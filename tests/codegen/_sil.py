"""Software-in-the-loop helpers: compile generated C, load it with ctypes, drive a sanitizer build.

Everything is compiled into pytest's tmp directories, never into the repository.
"""

from __future__ import annotations

import ctypes
import os
import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from gimbalstab.codegen import CSources, Provenance, generate_c
from gimbalstab.controllers import FaultPolicy, InnovationMonitor
from gimbalstab.design import FixedGainForm

STRICT = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-Wconversion", "-Wdouble-promotion"]
SANITIZE = ["-fsanitize=address,undefined", "-fno-sanitize-recover=all", "-fno-omit-frame-pointer", "-g", "-O1"]
SANITIZER_ENV = {"ASAN_OPTIONS": "detect_leaks=0:abort_on_error=0", "UBSAN_OPTIONS": "print_stacktrace=1"}
PROVENANCE = Provenance(controller="test", config_hash="0" * 64)

# The SIL driver: lines "z cmd" on stdin, "u fault n_faults n_outages" on stdout (u with %.17g); a line "reset" resets.
DRIVER = r"""
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "NAME.h"

int main(void)
{
    NAME_state s;
    char line[256];
    NAME_init(&s);
    while (fgets(line, sizeof line, stdin) != NULL) {
        char *end;
        double z, cmd;
        NAME_real u;
        if (strncmp(line, "reset", 5) == 0) {
            NAME_reset(&s);
            continue;
        }
        z = strtod(line, &end);
        cmd = strtod(end, NULL);
        u = NAME_step(&s, (NAME_real)z, (NAME_real)cmd);
        printf("%.17g %u %lu %lu\n", (double)u, s.fault, s.n_faults, s.n_outages);
    }
    return 0;
}
"""


def compiler() -> str:
    """The C compiler (``$CC`` or ``cc``); the test is skipped when there is none."""
    cc = os.environ.get("CC") or shutil.which("cc")
    if not cc:
        pytest.skip("no C compiler (cc); .ci/run installs gcc")
    return cc


def compile_c(args: list[str], *, cwd: Path) -> None:
    """Run the compiler; a warning is an error, and its text is the failure message."""
    proc = subprocess.run([compiler(), *args], cwd=cwd, capture_output=True, text=True, timeout=120)
    if proc.returncode != 0:
        pytest.fail(f"compilation failed: {' '.join(args)}\n{proc.stderr}")


def write_sources(
    form: FixedGainForm,
    directory: Path,
    *,
    name: str,
    real: str,
    faults: FaultPolicy | None = None,
    monitor: InnovationMonitor | None = None,
) -> CSources:
    src = generate_c(form, name=name, real=real, provenance=PROVENANCE, faults=faults, monitor=monitor)
    src.write(directory)
    return src


def state_type(name: str, order: int, real: type[ctypes._SimpleCData], *, window: int = 0) -> type[ctypes.Structure]:
    """ctypes mirror of ``<name>_state``, field for field as the header declares it (``window``: the monitor's W, 0 if none)."""
    fields = [
        ("x", real * max(order, 1)),
        ("u_last", real),
        ("fault", ctypes.c_uint),
        ("n_faults", ctypes.c_ulong),
        ("outage", ctypes.c_uint),
        ("n_outages", ctypes.c_ulong),
    ]
    if window:
        fields += [
            ("chi", real * window),
            ("head", ctypes.c_uint),
            ("run", ctypes.c_uint),
            ("n_violations", ctypes.c_ulong),
            ("n_reinits", ctypes.c_ulong),
        ]
    return type(f"{name}_state", (ctypes.Structure,), {"_fields_": fields})


class CController:
    """A compiled controller behind the Python controller protocol (``reset``, ``step``, ``period``)."""

    def __init__(self, library: Path, *, name: str, order: int, real: str, period: float, window: int = 0) -> None:
        self.lib = ctypes.CDLL(str(library))
        ctype = ctypes.c_double if real == "double" else ctypes.c_float
        self.State = state_type(name, order, ctype, window=window)
        self.state = self.State()
        self.period = period
        self.order = order
        self._step = getattr(self.lib, f"{name}_step")
        self._step.restype = ctype
        self._step.argtypes = [ctypes.POINTER(self.State), ctype, ctype]
        self._init = getattr(self.lib, f"{name}_init")
        self._reset = getattr(self.lib, f"{name}_reset")
        for fn in (self._init, self._reset):
            fn.restype = None
            fn.argtypes = [ctypes.POINTER(self.State)]
        self._init(ctypes.byref(self.state))

    def reset(self) -> None:
        self._reset(ctypes.byref(self.state))

    def step(self, z: float, cmd: float) -> float:
        return float(self._step(ctypes.byref(self.state), z, cmd))

    @property
    def x(self) -> np.ndarray:
        return np.array(self.state.x[: self.order], dtype=float)

    @property
    def fault(self) -> int:
        return int(self.state.fault)

    @property
    def n_faults(self) -> int:
        return int(self.state.n_faults)

    @property
    def outage(self) -> int:
        return int(self.state.outage)

    @property
    def n_outages(self) -> int:
        return int(self.state.n_outages)


@dataclass(frozen=True)
class Built:
    """A generated controller compiled as a shared library (-Werror) for ctypes."""

    directory: Path
    sources: CSources
    library: Path
    form: FixedGainForm
    monitor: InnovationMonitor | None = None

    def controller(self) -> CController:
        return CController(
            self.library,
            name=self.sources.name,
            order=self.form.order,
            real=self.sources.real,
            period=self.form.period,
            window=self.monitor.window if self.monitor is not None else 0,
        )


def build_shared(
    form: FixedGainForm,
    directory: Path,
    *,
    name: str,
    real: str,
    faults: FaultPolicy | None = None,
    monitor: InnovationMonitor | None = None,
) -> Built:
    directory.mkdir(parents=True, exist_ok=True)
    src = write_sources(form, directory, name=name, real=real, faults=faults, monitor=monitor)
    lib = directory / f"lib{name}.so"
    compile_c([*STRICT, "-O2", "-fPIC", "-shared", f"{name}.c", "-o", lib.name], cwd=directory)
    return Built(directory=directory, sources=src, library=lib, form=form, monitor=monitor)


def build_sanitized_driver(
    form: FixedGainForm, directory: Path, *, name: str, real: str, monitor: InnovationMonitor | None = None
) -> Path:
    """The standalone SIL executable, built with -Werror and AddressSanitizer + UBSan."""
    directory.mkdir(parents=True, exist_ok=True)
    write_sources(form, directory, name=name, real=real, monitor=monitor)
    (directory / "driver.c").write_text(DRIVER.replace("NAME", name), encoding="utf-8")
    exe = directory / "driver"
    compile_c([*STRICT, *SANITIZE, "driver.c", f"{name}.c", "-o", exe.name], cwd=directory)
    return exe


def run_driver(exe: Path, lines: list[str]) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Feed ``lines`` to the driver; return u, the fault bits, the fault count and the outage count per step."""
    env = {**os.environ, **SANITIZER_ENV}
    proc = subprocess.run(
        [str(exe)], input="\n".join(lines) + "\n", capture_output=True, text=True, env=env, timeout=120
    )
    if proc.returncode != 0 or "runtime error" in proc.stderr or "Sanitizer" in proc.stderr:
        pytest.fail(f"sanitized driver failed (exit {proc.returncode}):\n{proc.stderr[-4000:]}")
    rows = [line.split() for line in proc.stdout.splitlines()]
    u = np.array([float(r[0]) for r in rows])
    fault = np.array([int(r[1]) for r in rows])
    count = np.array([int(r[2]) for r in rows])
    outages = np.array([int(r[3]) for r in rows])
    return u, fault, count, outages


def sample_lines(z: np.ndarray, cmd: np.ndarray) -> list[str]:
    """``repr`` round-trips a double and prints nan/inf as strtod reads them."""
    return [f"{float(a)!r} {float(b)!r}" for a, b in zip(z, cmd)]
