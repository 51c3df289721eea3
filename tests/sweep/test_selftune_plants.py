"""The plant sweep of the self-tuning LQG: each run equals the run done on its own, by another path.

Oracles: the reference loop (NumPy) with the Python SelfTuningLQG, and ``simulate`` with the
fixed LQGs, on the truth and seed the sweep drew; plus the draws' own ranges.
"""

from __future__ import annotations

import json

import numpy as np
import pyarrow.parquet as pq
import pytest

from gimbalstab.analysis.metrics import run_metrics
from gimbalstab.config.selftune import load_selftune_config
from gimbalstab.controllers.lqg import PaperLQG
from gimbalstab.design.lqg import design_scenario
from gimbalstab.errors import ConfigError
from gimbalstab.selftune import design_selftune
from gimbalstab.sim import simulate
from gimbalstab.sweep.selftune_plants import PlantSweepSpec, draw_truth, sweep_plants, truth_plant
from tests._helpers import error_lines, run_cli

RUNS, DURATION, SEED = 20, 2.0, 1
F0 = 166.0


@pytest.fixture(scope="module")
def design(brassboard):
    return design_selftune(brassboard, load_selftune_config(None)[1])


@pytest.fixture(scope="module")
def sweep(brassboard, design):
    return sweep_plants(brassboard, design, PlantSweepSpec(runs=RUNS, duration=DURATION, seed=SEED))


def test_the_draws_cover_their_ranges_and_are_the_runs_own(brassboard, sweep):
    v = sweep.values
    for key, nominal in (("gimbal.inertia", 7.34), ("gimbal.modes[0].damping", 0.01),
                         ("gimbal.modes[0].modal_gain", -0.16)):
        ratio = v[key] / nominal
        assert np.all((ratio >= 0.7) & (ratio <= 1.3)) and np.ptp(ratio) > 0.3
    f = v["gimbal.modes[0].frequency_hz"] / F0
    assert np.all((f >= 0.7) & (f <= 1.15)) and np.ptp(f) > 0.2
    again, seed = draw_truth(brassboard, PlantSweepSpec(runs=RUNS, seed=SEED), 7, mode=0)
    assert seed == sweep.seeds[7] and all(again[k] == v[k][7] for k in again)
    other, _ = draw_truth(brassboard, PlantSweepSpec(runs=RUNS, seed=SEED + 1), 7, mode=0)
    assert other["gimbal.inertia"] != again["gimbal.inertia"]


def _metrics(brassboard, plant, controller, seed):
    r = simulate(plant, controller, duration=DURATION, rng=np.random.default_rng(int(seed)), engine="reference")
    return run_metrics(r, discard=brassboard.simulation.discard, saturation=brassboard.actuator.saturation)


def test_the_fixed_lqg_fails_on_low_modes_where_the_self_tuning_one_holds(sweep):
    f = sweep.values["gimbal.modes[0].frequency_hz"]
    lost = ~sweep.stable("fixed")
    assert np.all(sweep.stable("selftune")) and np.all(sweep.stable("robust"))
    assert lost.any() and np.all(f[lost] < 0.85 * F0)


def test_each_run_equals_the_run_done_on_its_own(brassboard, design, sweep):
    lost = np.flatnonzero(~sweep.stable("fixed"))
    kept = np.flatnonzero(sweep.stable("fixed"))
    for i in (int(lost[0]), int(kept[0])):
        values = {k: float(a[i]) for k, a in sweep.values.items()}
        plant = truth_plant(brassboard, values)
        st = _metrics(brassboard, plant, design.controller(), sweep.seeds[i])
        assert abs(sweep.rms["selftune"][i] - st.los_rate_rms) <= 1e-10 * st.los_rate_rms
        assert sweep.saturation_fraction["selftune"][i] == pytest.approx(st.saturation_fraction, abs=1e-12)
        for name, d in (("fixed", design_scenario(brassboard)), ("robust", design.fallback)):
            m = _metrics(brassboard, plant, PaperLQG(d), sweep.seeds[i])
            assert bool(sweep.stable(name)[i]) == (not m.diverged and not m.saturated)
            if not m.diverged:
                assert abs(sweep.rms[name][i] - m.los_rate_rms) <= 1e-10 * m.los_rate_rms


def test_the_summary_counts_the_unstable_runs_as_inf(sweep):
    s = sweep.summary(worst=3)
    fixed, lost = s["fixed"], ~sweep.stable("fixed")
    assert fixed["unstable_runs"] == int(np.sum(lost))
    assert fixed["stable_fraction"] == pytest.approx(1 - fixed["unstable_runs"] / RUNS)
    assert fixed["los_rate_rms_all"]["p99"] == np.inf and not fixed["first_unstable"][0]["stable"]
    f = sweep.values["gimbal.modes[0].frequency_hz"]
    assert fixed["unstable_range"]["gimbal.modes[0].frequency_hz"] == [f[lost].min(), f[lost].max()]
    ok = sweep.rms["selftune"]
    assert s["selftune"]["los_rate_rms_stable"]["p50"] in ok
    assert s["selftune"]["worst_stable"][0]["los_rate_rms"] == ok.max() and s["selftune"]["first_unstable"] == []
    assert s["selftune"]["unstable_range"]["gimbal.inertia"] is None


def test_bad_options_are_refused_in_one_line(tmp_path, capsys):
    for args, key in ((["--sweep", "0"], "--sweep"), (["--sweep", "3", "--duration", "0.4"], "--duration"),
                      (["--sweep", "3", "--drift"], "--sweep"), (["--sweep", "3", "--seed", "-1"], "--seed")):
        code, _, err = run_cli(["selftune", *args, "--out", str(tmp_path / "o")], capsys)
        lines = error_lines(err)
        assert code == 2 and len(lines) == 1 and key in lines[0], (args, err)
    assert not (tmp_path / "o").exists()
    with pytest.raises(ConfigError, match="duration"):
        PlantSweepSpec(duration=float("nan"))


def test_the_command_writes_the_sweep_it_ran(sweep, tmp_path, capsys):
    out = tmp_path / "o"
    code, text, _ = run_cli(["selftune", "--sweep", str(RUNS), "--duration", str(DURATION), "--seed", str(SEED),
                             "--out", str(out)], capsys)
    assert code == 0 and "selftune" in text
    table = pq.read_table(out / "selftune_sweep.parquet").to_pydict()
    for name, column in sweep.columns().items():
        np.testing.assert_array_equal(np.asarray(table[name]), column)
    record = json.loads((out / "selftune_sweep.json").read_text(encoding="utf-8"))
    assert record["runs"] == RUNS and record["controllers"]["fixed"]["los_rate_rms_all"]["p99"] == "inf"
