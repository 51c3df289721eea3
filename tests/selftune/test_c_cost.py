"""The operation count of the self-tuning C step is what the C executes.

The generated source is compiled as C++ with its real type replaced by one whose arithmetic,
comparisons, ``isfinite`` and ``sqrt`` count themselves, and stepped on the z and cmd of a
closed-loop run (the start on the fallback, the hand-over, the scheduled LQG). The largest
count of each kind over the steps must equal :func:`~gimbalstab.selftune.c_cost.selftune_step_cost`,
which is derived from the dimensions alone; no step may exceed it.
"""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from gimbalstab.codegen import Provenance
from gimbalstab.selftune import SelfTuneSpec, design_selftune
from gimbalstab.selftune.c_cost import selftune_step_cost
from gimbalstab.selftune.c_emit import generate_selftune_c
from gimbalstab.sim import sampled_plant, simulate

COUNTED = r"""
#include <cmath>
extern "C++" { /* the header includes this inside its extern "C" block */
struct Counts { unsigned long mul, add, div, sqrt, cmp, finite; };
extern Counts ops;
struct R {
    double v;
    R() : v(0.0) {}
    R(double x) : v(x) {}
    explicit operator double() const { return v; }
};
inline R operator+(R a, R b) { ops.add++; return R(a.v + b.v); }
inline R operator-(R a, R b) { ops.add++; return R(a.v - b.v); }
inline R operator*(R a, R b) { ops.mul++; return R(a.v * b.v); }
inline R operator/(R a, R b) { ops.div++; return R(a.v / b.v); }
inline R operator-(R a) { return R(-a.v); }
inline R &operator+=(R &a, R b) { ops.add++; a.v += b.v; return a; }
inline bool operator<(R a, R b) { ops.cmp++; return a.v < b.v; }
inline bool operator>(R a, R b) { ops.cmp++; return a.v > b.v; }
inline bool operator<=(R a, R b) { ops.cmp++; return a.v <= b.v; }
inline bool operator>=(R a, R b) { ops.cmp++; return a.v >= b.v; }
inline bool operator!=(R a, R b) { ops.cmp++; return a.v != b.v; }
inline bool isfinite(R a) { ops.finite++; return std::isfinite(a.v); }
inline R sqrt(R a) { ops.sqrt++; return R(std::sqrt(a.v)); }
inline R fabs(R a) { return R(std::fabs(a.v)); }
}
"""

DRIVER = r"""
#include <cstdio>
#include "NAME.h"
Counts ops;
int main()
{
    NAME_state s;
    double z, cmd;
    NAME_init(&s);
    while (std::scanf("%lf %lf", &z, &cmd) == 2) {
        ops = Counts();
        NAME_step(&s, R(z), R(cmd));
        std::printf("%lu %lu %lu %lu %lu %lu %u\n", ops.mul, ops.add, ops.div, ops.sqrt, ops.cmp, ops.finite,
                    s.scheduled);
    }
    return 0;
}
"""


def test_the_count_is_what_the_c_executes(brassboard, tmp_path: Path):
    cxx = shutil.which("c++") or shutil.which("g++")
    if cxx is None:
        pytest.fail("no C++ compiler (c++ or g++) for the counting build")
    design = design_selftune(brassboard, SelfTuneSpec(frequency_range_hz=(108.0, 180.0), grid_points=8,
                                                      max_rms_loss=0.05))
    name = "gs_count"
    src = generate_selftune_c(design, name=name, provenance=Provenance(controller="test", config_hash="0" * 64))
    src.write(tmp_path)
    header = tmp_path / f"{name}.h"
    text = header.read_text()
    assert f"typedef double {name}_real;" in text
    header.write_text(text.replace(f"typedef double {name}_real;", f'#include "counted.hpp"\ntypedef R {name}_real;'))
    (tmp_path / "counted.hpp").write_text(COUNTED)
    (tmp_path / "driver.cpp").write_text(DRIVER.replace("NAME", name))
    proc = subprocess.run([cxx, "-O1", "-x", "c++", f"{name}.c", "driver.cpp", "-o", "count"], cwd=tmp_path,
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr

    class Rec:
        def __init__(self) -> None:
            self.inner, self.inputs = design.controller(), []
            self.period, self.friction_estimate = self.inner.period, 0.0

        def reset(self) -> None:
            self.inner.reset()

        def step(self, z: float, cmd: float) -> float:
            self.inputs.append(f"{z!r} {cmd!r}")
            return self.inner.step(z, cmd)

    rec = Rec()
    simulate(sampled_plant(brassboard), rec, duration=1.0, rng=np.random.default_rng(5), engine="reference")
    out = subprocess.run([str(tmp_path / "count")], input="\n".join(rec.inputs) + "\n", capture_output=True,
                         text=True, timeout=60).stdout
    counts = np.array([line.split() for line in out.splitlines()], dtype=int)
    assert len(counts) == 400 and counts[:, 6].any() and not counts[:, 6].all()  # both modes were run
    cost = selftune_step_cost(grid=8, order=6, scalar_varies=(False, True))
    assert src.cost == cost
    expected = [cost.multiplications, cost.additions, cost.divisions, cost.square_roots, cost.comparisons,
                cost.finiteness_tests]
    np.testing.assert_array_equal(counts[:, :6].max(axis=0), expected)
