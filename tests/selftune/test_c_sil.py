"""The generated C of the self-tuning LQG computes what the Python controller computes.

Each controller runs its own closed loop on the same seed and the same truth: the mode steps
by -20 % at 2 s, the watchdog falls back to the robust LQG and returns once the estimate has
followed. A double build is held to |u_C - u_Py| <= 1e-12 (|u_Py| + u_max) at every sample.
The two are not compared by replaying one z sequence into both: with its own u fed back, the
controller alone is not a stable system (its supervisor, gains and filters form a loop of
their own), so a replay amplifies the rounding differences of the sums (NumPy's BLAS against
the C's left-to-right order) by about 3 % a sample; the closed loop, stable, does not.
Short replays (a few hundred samples) test the fault gate.
"""

from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np
import pytest

from gimbalstab.codegen import Provenance
from gimbalstab.config.selftune import load_selftune_config
from gimbalstab.selftune import DriftProfile, design_selftune, truth_schedule
from gimbalstab.selftune.c_emit import generate_selftune_c
from gimbalstab.selftune.c_sil import CompiledSelfTune, compiled_selftune
from gimbalstab.selftune.supervisor import SCHEDULED
from gimbalstab.sim import sampled_plant, simulate
from tests.codegen._sil import DRIVER, SANITIZE, STRICT, compile_c, compiler, run_driver

RTOL = 1e-12  # relative, per sample, to |u| + u_max
U_MAX = 10.0
DURATION, STEP_AT = 5.0, 2.0  # s: 2000 samples, the mode steps at sample 800
FAULT_INPUT, FAULT_OUTAGE = 1, 8


@pytest.fixture(scope="module")
def design(brassboard):
    """The design ``gimbalstab codegen --controller selftune`` emits for the brassboard: 16 designs."""
    return design_selftune(brassboard, load_selftune_config(None)[1])


@pytest.fixture(scope="module")
def compiled(design) -> CompiledSelfTune:
    return compiled_selftune(design)


class Recorder:
    """A controller that keeps (z, cmd) and, for the C, its telemetry after every step."""

    def __init__(self, inner, *, fields: tuple[str, ...] = ()) -> None:
        self.inner, self.period, self.fields = inner, inner.period, fields
        self.inputs: list[tuple[float, float]] = []
        self.telemetry: list[tuple[float, ...]] = []

    def reset(self) -> None:
        self.inner.reset()

    @property
    def friction_estimate(self) -> float:
        return self.inner.friction_estimate

    def step(self, z: float, cmd: float) -> float:
        u = self.inner.step(z, cmd)
        self.inputs.append((z, cmd))
        self.telemetry.append(tuple(float(self.inner.field(f)) for f in self.fields))
        return u


@pytest.fixture(scope="module")
def runs(brassboard, design, compiled):
    profile = DriftProfile(name="step", kind="step", parameter="gimbal.modes[0].frequency_hz", start=STEP_AT,
                           end_value=0.8 * 166.0, run_time=DURATION)
    truth = truth_schedule(brassboard, profile, duration=DURATION)
    plant = sampled_plant(brassboard)
    py = design.controller()
    compiled.lib.sil_init()
    c = Recorder(compiled, fields=("estimate_hz", "frequency_hz", "scheduled", "n_switches", "n_fallbacks"))
    r_py = simulate(plant, py, duration=DURATION, rng=np.random.default_rng(3), engine="reference", truth_at=truth)
    r_c = simulate(plant, c, duration=DURATION, rng=np.random.default_rng(3), engine="reference", truth_at=truth)
    return py, r_py, c, r_c


def test_the_run_steps_the_mode_and_falls_back(runs):
    py, _, _, _ = runs
    to_fallback = [s for s in py.switches if s.to != SCHEDULED]
    assert py.switches[0].to == SCHEDULED and py.switches[0].time < STEP_AT
    assert any(s.time > STEP_AT for s in to_fallback)  # the watchdog, after the step
    assert py.switches[-1].to == SCHEDULED  # and back, at the new frequency
    assert abs(py.supervisor.frequency_hz - 0.8 * 166.0) < 0.05 * 0.8 * 166.0


def test_c_equals_python_at_every_sample(runs):
    _, r_py, _, r_c = runs
    assert len(r_py.control) == len(r_c.control) == round(DURATION / 0.0025)
    bound = RTOL * (np.abs(r_py.control) + U_MAX)
    worst = int(np.argmax(np.abs(r_c.control - r_py.control) / bound))
    assert np.all(np.abs(r_c.control - r_py.control) <= bound), f"sample {worst}"
    assert np.max(np.abs(r_py.control)) > 0.1  # the loop was driven


def test_the_supervisor_in_c_follows_the_python_one(runs):
    py, _, c, _ = runs
    tr = py.trace()
    tel = np.array(c.telemetry)
    np.testing.assert_allclose(tel[:, 0], tr.estimate_hz, rtol=0, atol=1e-9)
    np.testing.assert_allclose(tel[:, 1][:-1], tr.scheduled_hz[1:], rtol=0, atol=1e-9)  # the next sample's
    np.testing.assert_array_equal(tel[:, 2] > 0.5, tr.scheduled)
    assert tel[-1, 3] == len(py.switches) and tel[-1, 4] == sum(s.to != SCHEDULED for s in py.switches)
    assert c.inner.field("switch_k") == round(py.switches[-1].time / 0.0025)


def _replay(ctrl, inputs) -> np.ndarray:
    return np.array([ctrl.step(z, cmd) for z, cmd in inputs])


def test_a_rejected_sample_is_skipped(runs, design, compiled):
    """A NaN sample holds the last u and leaves the state alone: the C is the Python without that sample."""
    _, _, c, _ = runs
    inputs, k = c.inputs[:300], 150
    u_py = _replay(design.controller(), inputs)
    compiled.lib.sil_init()
    u_c = _replay(compiled, inputs[:k] + [(float("nan"), 0.0)] + inputs[k:])
    assert u_c[k] == u_c[k - 1] and compiled.field("fault") == FAULT_INPUT and compiled.field("n_faults") == 1
    np.testing.assert_allclose(np.delete(u_c, k), u_py, rtol=0, atol=RTOL * (np.max(np.abs(u_py)) + U_MAX))


def test_an_outage_gives_the_safe_output_and_restarts_from_rest(runs, design, compiled):
    _, _, c, _ = runs
    inputs, k = c.inputs[:400], 200
    compiled.lib.sil_init()
    u_c = _replay(compiled, inputs[:k] + [(20.0, 0.0)] * 4 + inputs[k:])  # |z| beyond its span
    assert np.all(u_c[k + 3:k + 4] == 0.0) and compiled.field("n_outages") == 1
    assert compiled.field("fault") == FAULT_INPUT | FAULT_OUTAGE
    fresh = design.controller()
    u_fresh = _replay(fresh, inputs[k:])  # restarted from rest
    np.testing.assert_allclose(u_c[k + 4:], u_fresh, rtol=0, atol=RTOL * (np.max(np.abs(u_fresh)) + U_MAX))
    assert fresh.switches and compiled.field("switch_k") == round(fresh.switches[-1].time / 0.0025)  # k from 0


def test_the_sources_compile_cleanly_and_the_example_runs(design, tmp_path: Path):
    src = generate_selftune_c(design, name="gs_selftune", provenance=Provenance(controller="selftune",
                                                                              config_hash="0" * 64))
    src.write(tmp_path)
    compile_c([*STRICT, "-O2", "-c", "gs_selftune.c"], cwd=tmp_path)
    build = next(line for line in src.example.splitlines() if line.startswith(" *   cc "))[len(" *   "):]
    proc = subprocess.run(build.replace("cc ", f"{compiler()} ", 1), shell=True, cwd=tmp_path, capture_output=True,
                          text=True, timeout=120)  # the command the example's comment gives, as given
    assert proc.returncode == 0, proc.stderr
    out = proc.stdout
    assert out.count("u = ") == 10 and "fault 0x1 at sample 5" in out
    assert "#define GS_SELFTUNE_GRID 16" in src.header and "#define GS_SELFTUNE_ORDER 6" in src.header
    assert "malloc" not in src.source and "static const gs_selftune_real AD[16][36]" in src.source


def test_it_runs_clean_under_the_sanitizers(runs, design, compiled, tmp_path: Path):
    """AddressSanitizer and UBSan on the closed-loop inputs, a NaN, an outage and a reset; the same u as -O2."""
    _, _, c, _ = runs
    name = "gs_selftune_asan"
    generate_selftune_c(design, name=name, provenance=Provenance(controller="test", config_hash="0" * 64)) \
        .write(tmp_path)
    (tmp_path / "driver.c").write_text(DRIVER.replace("NAME", name), encoding="utf-8")
    compile_c([*STRICT, *SANITIZE, "driver.c", f"{name}.c", "-o", "driver", "-lm"], cwd=tmp_path)
    inputs = c.inputs[:300] + [(float("nan"), 0.0)] + [(20.0, 0.0)] * 4 + c.inputs[300:600]
    lines = [f"{z!r} {cmd!r}" for z, cmd in inputs]
    u, fault, n_faults, n_outages = run_driver(tmp_path / "driver", lines[:450] + ["reset"] + lines[450:])
    assert n_faults[-1] == 5 and n_outages[-1] == 1 and fault[-1] == 0  # the reset cleared the bits
    compiled.lib.sil_init()
    u_o2 = _replay(compiled, inputs[:450])
    np.testing.assert_allclose(u[:450], u_o2, rtol=0, atol=RTOL * (np.max(np.abs(u_o2)) + U_MAX))
