"""Speed of the compiled closed loop against python-control and the NumPy reference.

Not a test: it prints figures, writes ``benchmarks/results.json`` and never fails on a time.
Every ratio is against a baseline measured in the same run, on the same machine.

    make bench                      # or: python benchmarks/run.py [--quick]

(a) compiled single run, ms per simulated second, 64 substeps (brassboard LQG, full disturbances),
    as ``simulate`` runs it (saturated samples in closed form), and with every substep stepped
(b) python-control nlsys + input_output_response of the same loop, fed the same base rate
    and gyro noise, checked to agree with (a) in LOS-rate rms; ratio (b)/(a)
(c) the NumPy reference loop; ratio (c)/(a)
(d) batched throughput, simulated s per wall s, 2 workers, 64 and 1024 runs of 20 s
(e) one controller step: compiled (timed inside a compiled loop, and called from Python),
    and the Python FixedGainController, against the 2.5 ms sample budget
(f) peak memory of a 1024-run, 20 s, metrics-only batch (fresh subprocess)
(g) (a) and (d) for the two-mode gimbal of examples/two_mode.toml (T = 1 ms, 64 substeps, 7 plant
    states): ms per simulated s, and simulated s per wall s

(a), (d) and (g) are also given in CPU time (``cpu_*``), which a shared machine's load moves far
less than the wall time.
"""

from __future__ import annotations

import argparse
import json
import platform
import subprocess
import sys
import time
import warnings
from importlib.metadata import version
from pathlib import Path
from typing import Any

import numpy as np

warnings.simplefilter("ignore")  # the brassboard's near-Nyquist ConfigWarning

from gimbalstab.config import load_scenario  # noqa: E402
from gimbalstab.controllers import FixedGainController, PaperLQG  # noqa: E402
from gimbalstab.design import design_scenario, lqg_fixed_gain  # noqa: E402
from gimbalstab.sim import sampled_plant, simulate  # noqa: E402
from gimbalstab.sim.batch import simulate_batch, simulate_compiled  # noqa: E402

HERE = Path(__file__).resolve().parent
BUDGET = 2.5e-3  # s, one sample at 400 Hz


CPU_TIMES: list[float] = []  # the process CPU time of each call timed by `best`, s (the last call's last)


def best(fn: Any, repeat: int) -> tuple[float, float]:
    """(min, median) wall time of ``fn()`` over ``repeat`` calls, s; their CPU times go to CPU_TIMES.

    On a shared machine the wall time of a run grows with the load, its CPU time much less:
    every figure is given both ways, the CPU time as ``cpu_*``.
    """
    times = []
    CPU_TIMES.clear()
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        fn()
        times.append(time.perf_counter() - t0)
        CPU_TIMES.append(time.process_time() - c0)
    return min(times), float(np.median(times))


def setup() -> tuple[Any, Any, Any]:
    s = load_scenario()
    return s, sampled_plant(s), design_scenario(s)


TWO_MODE = HERE.parent / "examples" / "two_mode.toml"


def setup_two_mode() -> tuple[Any, Any]:
    s = load_scenario(TWO_MODE)
    return sampled_plant(s), design_scenario(s)


def bench_single(plant: Any, design: Any, *, duration: float, repeat: int) -> dict[str, float]:
    """``simulate`` as every caller runs it, and the same run with every substep stepped (no closed form)."""
    form = lqg_fixed_gain(design, friction_estimate=True)
    stepped = lambda: simulate_compiled(plant, form, duration=duration, rng=np.random.default_rng(1),  # noqa: E731
                                        closed_form=False)
    simulate(plant, PaperLQG(design), duration=0.1, rng=np.random.default_rng(0))  # load the compile cache
    stepped()
    lo, med = best(lambda: simulate(plant, PaperLQG(design), duration=duration, rng=np.random.default_rng(1)), repeat)
    cpu = min(CPU_TIMES)
    lo_s, _ = best(stepped, repeat)
    return {"ms_per_sim_s_min": 1e3 * lo / duration, "ms_per_sim_s_median": 1e3 * med / duration,
            "ms_per_sim_s_min_every_substep_stepped": 1e3 * lo_s / duration, "duration_s": duration,
            "cpu_ms_per_sim_s_min": 1e3 * cpu / duration,
            "cpu_ms_per_sim_s_min_every_substep_stepped": 1e3 * min(CPU_TIMES) / duration}


def python_control_loop(plant: Any, design: Any, *, duration: float, seed: int) -> tuple[float, float]:
    """The same sampled-data loop as a discrete nlsys at the substep rate; (wall s, LOS-rate rms)."""
    import control

    T, m = plant.period, plant.substeps
    h = T / m
    N = int(round(duration / T))
    base_rng, noise_rng = np.random.default_rng(seed).spawn(2)  # the simulator's stream layout
    base = plant.base_motion.generate(N * m, base_rng)
    noise = np.repeat(plant.gyro_noise.generate(N, T, noise_rng), m)
    f = lqg_fixed_gain(design)
    Phi, Gamma, kckt, law = plant.Phi, plant.Gamma, plant.torque_gain, plant.friction
    nx, nc = Phi.shape[0], f.order

    def update(t: float, x: np.ndarray, u_in: np.ndarray, params: dict) -> np.ndarray:
        xp, xc, u = x[:nx], x[nx : nx + nc], x[-1]
        if int(round(t / h)) % m == 0:  # a controller sample: read z, compute and hold u
            z = plant.error_gain * (0.0 - plant.scale_factor * xp[3]) + u_in[1]
            e = np.array([z, 0.0])
            u_lin = float(f.C_c @ xc + f.D_c @ e)
            u = min(max(u_lin, -f.saturation), f.saturation)
            xc = f.A_c @ xc + f.B_c @ e + f.E_c * (u - u_lin)
        tf = law.torque(xp[0] - u_in[0])
        return np.concatenate([Phi @ xp + Gamma * (kckt * u - tf), xc, [u]])

    sys_ = control.nlsys(update, lambda t, x, u, params: x[:1], dt=h, states=nx + nc + 1, inputs=2, outputs=1)
    t = np.arange(N * m) * h
    t0 = time.perf_counter()
    resp = control.input_output_response(sys_, t, np.vstack([base, noise]), np.zeros(nx + nc + 1))
    wall = time.perf_counter() - t0
    los = np.asarray(resp.outputs).reshape(-1)[::m]  # x1 at the sample instants
    keep = np.arange(N) * T >= 0.25 * duration - 1e-12
    return wall, float(np.sqrt(np.mean(los[keep] ** 2)))


def bench_python_control(plant: Any, design: Any, *, duration: float, repeat: int) -> dict[str, float]:
    walls, rms_pc = [], 0.0
    for _ in range(repeat):  # the best of a few, as for (a)
        wall, rms_pc = python_control_loop(plant, design, duration=duration, seed=3)
        walls.append(wall)
    wall = min(walls)
    ours = simulate(plant, PaperLQG(design), duration=duration, rng=np.random.default_rng(3))
    keep = ours.time >= 0.25 * duration - 1e-12
    rms_ours = float(np.sqrt(np.mean(ours.los_rate[keep] ** 2)))
    return {
        "ms_per_sim_s": 1e3 * wall / duration,
        "duration_s": duration,
        "los_rate_rms_python_control": rms_pc,
        "los_rate_rms_gimbalstab": rms_ours,
        "los_rate_rms_relative_difference": abs(rms_pc - rms_ours) / rms_ours,
    }


def bench_reference(plant: Any, design: Any, *, duration: float) -> dict[str, float]:
    run = lambda: simulate(plant, PaperLQG(design), duration=duration, rng=np.random.default_rng(1), engine="reference")  # noqa: E731
    lo, _ = best(run, 2)
    return {"ms_per_sim_s": 1e3 * lo / duration, "duration_s": duration}


def bench_batch(plant: Any, design: Any, *, runs: int, duration: float, repeat: int) -> dict[str, float]:
    form = lqg_fixed_gain(design, friction_estimate=True)
    go = lambda: simulate_batch(  # noqa: E731
        [plant], [form], duration=duration, rngs=np.random.default_rng(9).spawn(runs), discard=0.5, workers=2
    )
    simulate_batch([plant], [form], duration=0.1, rngs=np.random.default_rng(0).spawn(2), discard=0.0)
    lo, med = best(go, repeat)
    return {
        "runs": runs,
        "duration_s": duration,
        "sim_s_per_wall_s_best": runs * duration / lo,
        "sim_s_per_wall_s_median": runs * duration / med,
        "cpu_sim_s_per_2_cpu_s_best": runs * duration / (min(CPU_TIMES) / 2),  # 2 workers busy for the CPU time / 2
    }


def bench_step(design: Any) -> dict[str, float]:
    import numba

    f = lqg_fixed_gain(design)

    @numba.njit(cache=False)
    def step(x_c, A_c, B_c, C_c, D_c, E_c, umax, z, cmd):  # type: ignore[no-untyped-def]
        """The kernel's controller step: u_lin = C_c x_c + D_c e; clip; x_c <- A_c x_c + B_c e + E_c (u - u_lin)."""
        n = x_c.shape[0]
        u_lin = 0.0
        for i in range(n):
            u_lin += C_c[i] * x_c[i]
        u_lin += D_c[0] * z + D_c[1] * cmd
        u = min(max(u_lin, -umax), umax)
        new = np.empty(n)
        for i in range(n):
            s = 0.0
            for j in range(n):
                s += A_c[i, j] * x_c[j]
            new[i] = s + B_c[i, 0] * z + B_c[i, 1] * cmd + E_c[i] * (u - u_lin)
        x_c[:] = new
        return u

    @numba.njit(cache=False)
    def many(n, x_c, A_c, B_c, C_c, D_c, E_c, umax):  # type: ignore[no-untyped-def]
        s = 0.0
        for k in range(n):
            s += step(x_c, A_c, B_c, C_c, D_c, E_c, umax, 1e-3 * ((k % 7) - 3), 0.0)
        return s

    args = (np.zeros(f.order), f.A_c, f.B_c, f.C_c, f.D_c, f.E_c, f.saturation)
    step(*args, 0.0, 0.0)
    many(10, *args)
    n = 200_000
    inside, _ = best(lambda: many(n, *args), 3)
    calls = 20_000
    called, _ = best(lambda: [step(*args, 1e-3, 0.0) for _ in range(calls)], 3)
    ctrl = FixedGainController(f)
    python, _ = best(lambda: [ctrl.step(1e-3, 0.0) for _ in range(calls)], 3)
    return {
        "compiled_in_loop_ns": 1e9 * inside / n,
        "compiled_called_from_python_ns": 1e9 * called / calls,
        "python_fixed_gain_controller_ns": 1e9 * python / calls,
        "budget_ns": 1e9 * BUDGET,
        "budget_over_compiled_called_from_python": BUDGET / (called / calls),
    }


MEMORY_CHILD = """
import resource, sys, warnings, numpy as np
warnings.simplefilter("ignore")
from gimbalstab.config import load_scenario
from gimbalstab.design import design_scenario, lqg_fixed_gain
from gimbalstab.sim import sampled_plant
from gimbalstab.sim.batch import simulate_batch
s = load_scenario(); p = sampled_plant(s); f = lqg_fixed_gain(design_scenario(s), friction_estimate=True)
simulate_batch([p], [f], duration=0.1, rngs=np.random.default_rng(0).spawn(2), discard=0.0)
before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
b = simulate_batch([p], [f], duration=float(sys.argv[2]), rngs=np.random.default_rng(9).spawn(int(sys.argv[1])),
                   discard=0.5, workers=2)
after = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
print(before, after, int(b.diverged.sum()))
"""


def bench_memory(*, runs: int, duration: float) -> dict[str, float]:
    out = subprocess.run(
        [sys.executable, "-c", MEMORY_CHILD, str(runs), str(duration)], check=True, capture_output=True, text=True
    ).stdout.split()
    before, after = int(out[0]) / 2**20, int(out[1]) / 2**20  # ru_maxrss is in KiB on Linux
    return {"runs": runs, "duration_s": duration, "peak_rss_gib": after, "peak_rss_before_batch_gib": before,
            "diverged_runs": int(out[2])}


def machine() -> dict[str, Any]:
    cpu = platform.processor()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    pkgs = {p: version(p) for p in ("numpy", "scipy", "numba", "llvmlite", "control", "gimbalstab")}
    import os

    return {"cpu": cpu, "cores": os.cpu_count(), "python": platform.python_version(), "packages": pkgs,
            "load_average": list(os.getloadavg())}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="shorter runs (a rough look, not the figures of record)")
    ap.add_argument("--out", type=Path, default=HERE / "results.json")
    args = ap.parse_args()
    q = args.quick
    _, plant, design = setup()
    res: dict[str, Any] = {"machine": machine()}
    # (a) before and after (b), so that a passing disturbance of this shared machine spoils neither
    a = bench_single(plant, design, duration=20.0, repeat=5 if q else 15)
    res["b_python_control"] = b = bench_python_control(plant, design, duration=0.1 if q else 0.25,
                                                       repeat=1 if q else 3)
    a2 = bench_single(plant, design, duration=20.0, repeat=5 if q else 15)
    res["a_single_run"] = a = {
        "ms_per_sim_s_min": min(a["ms_per_sim_s_min"], a2["ms_per_sim_s_min"]),
        "cpu_ms_per_sim_s_min": min(a["cpu_ms_per_sim_s_min"], a2["cpu_ms_per_sim_s_min"]),
        "ms_per_sim_s_median": float(np.median([a["ms_per_sim_s_median"], a2["ms_per_sim_s_median"]])),
        "ms_per_sim_s_min_every_substep_stepped": min(a["ms_per_sim_s_min_every_substep_stepped"],
                                                      a2["ms_per_sim_s_min_every_substep_stepped"]),
        "duration_s": a["duration_s"], "rounds": [a, a2],
    }
    print(f"(a) compiled single run: {a['ms_per_sim_s_min']:.3f} ms per simulated s "
          f"(median {a['ms_per_sim_s_median']:.3f}; CPU {a['cpu_ms_per_sim_s_min']:.3f}), 64 substeps; "
          f"every substep stepped: {a['ms_per_sim_s_min_every_substep_stepped']:.3f}", flush=True)
    b["ratio_b_over_a"] = b["ms_per_sim_s"] / a["ms_per_sim_s_min"]
    print(f"(b) python-control nlsys + input_output_response: {b['ms_per_sim_s']:.1f} ms per simulated s; "
          f"LOS-rate rms differs by {b['los_rate_rms_relative_difference']:.1e} (relative); "
          f"(b)/(a) = {b['ratio_b_over_a']:.0f}", flush=True)
    res["c_numpy_reference"] = c = bench_reference(plant, design, duration=0.5 if q else 2.0)
    c["ratio_c_over_a"] = c["ms_per_sim_s"] / a["ms_per_sim_s_min"]
    print(f"(c) NumPy reference loop: {c['ms_per_sim_s']:.1f} ms per simulated s; (c)/(a) = {c['ratio_c_over_a']:.0f}",
          flush=True)
    res["d_batch"] = []
    for runs in (64, 1024):
        d = bench_batch(plant, design, runs=runs, duration=20.0 if not q or runs == 64 else 2.0, repeat=2 if q else 3)
        res["d_batch"].append(d)
        print(f"(d) batch of {runs} x {d['duration_s']:g} s, 2 workers: {d['sim_s_per_wall_s_best']:.0f} simulated s "
              f"per wall s (median {d['sim_s_per_wall_s_median']:.0f}; per 2 CPU s {d['cpu_sim_s_per_2_cpu_s_best']:.0f})",
              flush=True)
    res["e_controller_step"] = e = bench_step(design)
    print(f"(e) one controller step: {e['compiled_in_loop_ns']:.0f} ns compiled in a loop, "
          f"{e['compiled_called_from_python_ns']:.0f} ns compiled called from Python, "
          f"{e['python_fixed_gain_controller_ns']:.0f} ns Python; budget {e['budget_ns']:.0f} ns "
          f"({e['budget_over_compiled_called_from_python']:.0f}x headroom)", flush=True)
    res["f_memory"] = f = bench_memory(runs=1024, duration=2.0 if q else 20.0)
    print(f"(f) 1024 x {f['duration_s']:g} s metrics-only batch: peak RSS {f['peak_rss_gib']:.3f} GiB "
          f"({f['peak_rss_before_batch_gib']:.3f} GiB before the batch)", flush=True)
    plant2, design2 = setup_two_mode()
    g_a = bench_single(plant2, design2, duration=20.0, repeat=3 if q else 7)
    g_d = bench_batch(plant2, design2, runs=1024, duration=2.0 if q else 20.0, repeat=2 if q else 3)
    res["g_two_mode"] = {"a_single_run": g_a, "d_batch_1024": g_d,
                         "a_ratio_to_default": g_a["ms_per_sim_s_min"] / a["ms_per_sim_s_min"],
                         "d_ratio_to_default": g_d["sim_s_per_wall_s_best"] / res["d_batch"][1]["sim_s_per_wall_s_best"]}
    print(f"(g) two-mode gimbal, T = 1 ms: single run {g_a['ms_per_sim_s_min']:.3f} ms per simulated s "
          f"({res['g_two_mode']['a_ratio_to_default']:.1f}x the default's); batch of 1024 x {g_d['duration_s']:g} s: "
          f"{g_d['sim_s_per_wall_s_best']:.0f} simulated s per wall s", flush=True)
    res["quick"] = q
    args.out.write_text(json.dumps(res, indent=2) + "\n", encoding="utf-8")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
