"""Size and first-render time of a sweep's report.html, for 1,000 and 10,000 runs per controller.

Not a test: it prints figures, writes ``benchmarks/sweep_report.json`` and never fails on a time.
The targets are a page under 10 MB that draws in headless Chromium in under 3 s.

The sweep is, by default, the shipped tolerance example (±10 % on J, w_r, zeta_r, alpha, T_o)
with both controllers, the LQG and the PI + notch, run for real by ``gimbalstab sweep --serial``
(``--duration`` s per run, 20 s as shipped). With ``--synthetic`` no run is simulated: the manifest
and parts are written by the sweep store for the same spec, each run's parameters are the ones that
run would draw, and its metrics come from a smooth model with noise and some unstable runs;
``gimbalstab sweep`` then finds every run on disk and only consolidates, summarises, draws the PNGs
and writes the page. The page's size and drawing depend on the number of runs and parameters, not on
how the metrics were made.

Render time: from ``page.goto`` to every figure drawn (``.js-plotly-plot`` on each figure), in a
new page of a fresh headless Chromium (the system's, network blocked), the best and the first of
``--repeat`` loads; the baseline is a page with plotly's JavaScript and one two-point figure,
timed the same way in the same run.

    python benchmarks/bench_sweep_report.py [--runs 1000,10000] [--duration 20] [--synthetic] [--repeat 3] [--keep DIR]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import shutil
import tempfile
import time
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import plotly.offline

from gimbalstab.cli import main as gimbalstab
from gimbalstab.config import load_sweep_spec
from gimbalstab.errors import ConfigWarning
from gimbalstab.sweep import example_path, open_store, run_values

HERE = Path(__file__).resolve().parent
CHROMIUM = "/usr/bin/chromium"
MB = 1e6
SHIPPED_CONTROLLERS = 'controllers = ["lqg"]'


def spec_text() -> str:
    """The shipped tolerance example, with the PI + notch next to the LQG."""
    text = example_path("tolerance").read_text(encoding="utf-8")
    if SHIPPED_CONTROLLERS not in text:
        raise RuntimeError(f"{example_path('tolerance')}: no line {SHIPPED_CONTROLLERS!r} to extend")
    return text.replace(SHIPPED_CONTROLLERS, 'controllers = ["lqg", "pi-notch"]')


def synthetic_rows(spec: Any, run: int, rng: np.random.Generator) -> list[dict[str, Any]]:
    """The rows of one run: its drawn parameters, and metrics from a smooth model with noise."""
    values, seed = run_values(spec, spec.seed, run)
    d = {p.key: values[p.key] / p.nominal - 1.0 for p in spec.parameters}  # relative deviations, about ±0.1
    rows = []
    for name, scale, sens in (("lqg", 0.28e-3, 1.0), ("pi-notch", 0.55e-3, 1.6)):
        z = rng.normal(size=3)
        row: dict[str, Any] = {"run": run, "controller": name, "seed": seed, **values}
        log_rms = sens * (1.5 * d["gimbal.inertia"] - 2.0 * d["gimbal.modes[0].frequency_hz"]
                          + 0.8 * d["friction.coulomb_torque"] - 1.2 * d["gimbal.modes[0].damping"]) + 0.15 * z[0]
        margin = 0.1 + d["gimbal.modes[0].frequency_hz"] + 0.6 * d["gimbal.modes[0].damping"] - 0.5 * d["gimbal.modes[0].modal_gain"] * sens
        radius = 0.985 + 0.02 * max(0.0, -margin) * 50 / sens if margin < 0 else 0.97 + 0.01 * rng.random()
        unstable = margin < -0.018 * sens
        row.update(stable=not unstable, closed_loop_radius=radius, failure="")
        if unstable:
            row["failure"] = (f"linear closed loop unstable: spectral radius {1.0 + 0.2 * -margin:.6g}" if rng.random() < 0.8
                              else f"diverged at {0.05 + 0.5 * rng.random():.6g} s")
            row.update(los_rate_rms=math.nan, los_rate_peak=math.nan, control_rms=math.nan, saturation_fraction=math.nan)
        else:
            rms = scale * math.exp(log_rms)
            row.update(los_rate_rms=rms, los_rate_peak=rms * (3.2 + 0.4 * abs(z[1])),
                       control_rms=0.9 * math.exp(0.3 * d["friction.coulomb_torque"] + 0.05 * z[2]),
                       saturation_fraction=max(0.0, 0.002 * z[1]))
        rows.append(row)
    return rows


def make_directory(out: Path, *, runs: int, duration: float, synthetic: bool) -> tuple[Path, float]:
    """The sweep directory of ``runs`` runs per controller, with its page; (directory, seconds of ``gimbalstab sweep``)."""
    out.mkdir(parents=True)
    spec_path = out / "tolerance.toml"
    spec_path.write_text(spec_text(), encoding="utf-8")
    sweep_dir = out / "sweep"
    overrides = ["--samples", str(runs), "--duration", f"{duration:g}"]
    if synthetic:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ConfigWarning)
            spec = load_sweep_spec(spec_path, overrides={"samples": runs, "duration": duration})
        store = open_store(spec, sweep_dir)
        rng = np.random.default_rng(1)
        for start in range(0, runs, 1000):
            store.write_part([row for r in range(start, min(start + 1000, runs)) for row in synthetic_rows(store.spec, r, rng)])
    argv = ["sweep", str(spec_path), "--out", str(sweep_dir), "--serial", *overrides]
    t0 = time.perf_counter()
    try:
        gimbalstab(argv)
    except SystemExit as exc:
        if exc.code:
            raise
    return sweep_dir, time.perf_counter() - t0


def render_times(browser: Any, path: Path, *, figures: int, repeat: int) -> list[float]:
    """Seconds from navigation to every figure drawn, for ``repeat`` fresh pages."""
    times = []
    for _ in range(repeat):
        context = browser.new_context(viewport={"width": 1280, "height": 900})
        page = context.new_page()
        errors: list[str] = []
        page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
        page.on("pageerror", lambda e: errors.append(str(e)))
        page.route("**/*", lambda r: r.continue_() if r.request.url.startswith("file://") else r.abort())
        t0 = time.perf_counter()
        page.goto(path.as_uri())
        page.wait_for_function(f"document.querySelectorAll('.js-plotly-plot').length === {figures}", timeout=120_000)
        times.append(time.perf_counter() - t0)
        if errors:
            raise RuntimeError(f"{path}: console errors {errors}")
        context.close()
    return times


def baseline_page(folder: Path) -> Path:
    """A page with plotly's JavaScript and one two-point figure: what any page costs."""
    path = folder / "baseline.html"
    path.write_text(
        "<!DOCTYPE html><html><head><meta charset='utf-8'><script>" + plotly.offline.get_plotlyjs() + "</script></head>"
        "<body><div id='a' class='plotly-graph-div'></div><script>Plotly.newPlot('a', [{x: [1, 2], y: [1, 2]}]);</script>"
        "</body></html>", encoding="utf-8")
    return path


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", default="1000,10000", help="Runs per controller, comma-separated.")
    ap.add_argument("--duration", type=float, default=20.0, help="Simulated time of each run, s (as shipped: 20).")
    ap.add_argument("--synthetic", action="store_true", help="Write a synthetic table instead of simulating the runs.")
    ap.add_argument("--repeat", type=int, default=3, help="Page loads per page.")
    ap.add_argument("--keep", type=Path, default=None, help="Keep the directories here instead of a temporary folder.")
    args = ap.parse_args()
    from playwright.sync_api import sync_playwright

    root = args.keep or Path(tempfile.mkdtemp(prefix="bench-sweep-report-"))
    root.mkdir(parents=True, exist_ok=True)
    results: dict[str, Any] = {
        "machine": {"cpu": platform.processor() or platform.machine(), "cores": os.cpu_count(),
                    "python": platform.python_version(), "load_average_at_start": list(os.getloadavg())},
        "source": ("synthetic table in the sweep's format (no simulation)" if args.synthetic
                   else f"the shipped tolerance sweep with the LQG and the PI + notch, {args.duration:g} s runs, serial"),
        "targets": {"size_mb": 10.0, "first_render_s": 3.0},
        "pages": {},
    }
    try:
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path=CHROMIUM, headless=True, args=["--no-sandbox"])
            baseline = baseline_page(root)
            base = render_times(browser, baseline, figures=1, repeat=args.repeat)
            results["baseline_plotly_only"] = {"size_mb": baseline.stat().st_size / MB,
                                               "first_s": base[0], "best_s": min(base)}
            for runs in (int(r) for r in args.runs.split(",")):
                sweep_dir, build = make_directory(root / f"runs-{runs}", runs=runs, duration=args.duration,
                                                  synthetic=args.synthetic)
                page = sweep_dir / "report.html"
                html = page.read_text(encoding="utf-8")
                n_fig = html.count('class="plotly-graph-div"')
                times = render_times(browser, page, figures=n_fig, repeat=args.repeat)
                results["pages"][str(runs)] = {
                    "runs_per_controller": runs, "rows": 2 * runs, "figures": n_fig,
                    "size_mb": page.stat().st_size / MB, "size_without_plotly_mb": (len(html) - len(plotly.offline.get_plotlyjs())) / MB,
                    "first_render_s": times[0], "best_render_s": min(times),
                    "render_over_baseline": min(times) / min(base), "sweep_command_s": build,
                }
            browser.close()
    finally:
        if args.keep is None:
            shutil.rmtree(root, ignore_errors=True)
    (HERE / "sweep_report.json").write_text(json.dumps(results, indent=2) + "\n", encoding="utf-8")
    print(f"source: {results['source']}; load average at the start {results['machine']['load_average_at_start'][0]:.2f}")
    print(f"baseline (plotly.js, one figure): {results['baseline_plotly_only']['size_mb']:.2f} MB, "
          f"first {base[0]:.2f} s, best {min(base):.2f} s")
    for runs, r in results["pages"].items():
        verdict = "under" if r["size_mb"] < 10 and r["first_render_s"] < 3 else "NOT under"
        print(f"{runs:>6} runs x 2 controllers: {r['size_mb']:.2f} MB ({r['size_without_plotly_mb']:.2f} MB besides plotly.js), "
              f"{r['figures']} figures, first render {r['first_render_s']:.2f} s, best {r['best_render_s']:.2f} s "
              f"({r['render_over_baseline']:.1f} x baseline); `gimbalstab sweep` {r['sweep_command_s']:.1f} s; "
              f"{verdict} the 10 MB / 3 s targets")
    print(f"wrote {HERE / 'sweep_report.json'}")


if __name__ == "__main__":
    main()
