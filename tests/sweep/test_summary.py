"""The sweep summary on a table of known values, against a computation written out in plain Python."""

from __future__ import annotations

import math

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pytest

from gimbalstab.sweep.summary import LISTED, PERCENTILES, failure_criteria, failure_flags, summarise

LIMIT = 0.05
N = 200


def _table(seed: int = 3) -> pa.Table:
    """LQG and no control on N runs: some LQG runs unstable (NaN metrics), some saturating, some worse than none."""
    rng = np.random.default_rng(seed)
    rows = []
    for run in range(N):
        inertia = float(rng.uniform(6.6, 8.1))
        none_rms = float(rng.uniform(0.02, 0.06))
        kind = rng.integers(10)
        radius = float(rng.uniform(0.7, 0.99))
        stable, failure = True, ""
        rms = float(rng.lognormal(math.log(1e-3), 0.8))
        saturation = float(rng.uniform(0.0, 0.02))
        if kind == 0:  # unstable: a radius above 1, or none at all (a failed design)
            stable, rms, saturation = False, math.nan, math.nan
            radius = float(rng.uniform(1.0, 1.3)) if rng.random() < 0.8 else math.nan
            failure = "linear closed loop unstable" if math.isfinite(radius) else "design failed"
        elif kind == 1:
            saturation = float(rng.uniform(0.05, 0.9))  # above the limit, mostly
        elif kind == 2:
            rms = none_rms * float(rng.uniform(0.9, 2.0))  # worse than no control, mostly
        common = {"run": run, "seed": 1000 + run, "gimbal.inertia": inertia}
        rows.append({**common, "controller": "lqg", "stable": stable, "failure": failure, "closed_loop_radius": radius,
                     "los_rate_rms": rms, "saturation_fraction": saturation})
        rows.append({**common, "controller": "none", "stable": True, "failure": "", "closed_loop_radius": 1.0,
                     "los_rate_rms": none_rms, "saturation_fraction": 0.0})
    return pa.Table.from_pylist(rows)


def _sample_percentile(values: list[float], q: int) -> float:
    """The smallest value v with at least q % of the values <= v (the inverted empirical CDF)."""
    ordered = sorted(values)
    return ordered[math.ceil(q / 100 * len(ordered)) - 1]


def test_worst_case_percentiles_and_failure_flags_match_a_plain_computation():
    table = _table()
    rows = table.to_pylist()
    lqg, none = (s for s in summarise(table, metrics=("los_rate_rms", "saturation_fraction"), max_saturation_fraction=LIMIT))
    mine = [r for r in rows if r["controller"] == "lqg"]
    uncontrolled = {r["run"]: r["los_rate_rms"] for r in rows if r["controller"] == "none"}

    stable = [r for r in mine if r["stable"]]
    assert 0 < len(stable) < N
    assert lqg.runs == N and lqg.stable_fraction == len(stable) / N
    for q in PERCENTILES:
        assert lqg.los_rate_rms[q] == _sample_percentile([r["los_rate_rms"] for r in stable], q)
    worst = max(stable, key=lambda r: r["los_rate_rms"])
    assert lqg.worst_run == worst["run"] and lqg.worst_rms == worst["los_rate_rms"]
    assert lqg.worst_parameters == {"gimbal.inertia": worst["gimbal.inertia"]}

    failed = {r["run"] for r in stable if r["saturation_fraction"] > LIMIT or r["los_rate_rms"] > uncontrolled[r["run"]]}
    assert 0 < len(failed) < len(stable)
    assert lqg.failed == len(failed) and lqg.failed_fraction == len(failed) / N
    largest = sorted((r for r in stable if r["run"] in failed), key=lambda r: -r["los_rate_rms"])[:LISTED]
    assert [f.run for f in lqg.failed_runs] == [r["run"] for r in largest]
    assert lqg.worst_flags == (failure_flags(table, max_saturation_fraction=LIMIT)[rows.index(worst)])
    assert (lqg.worst_flags != "") == (worst["run"] in failed)

    unstable = [r for r in mine if not r["stable"]]
    ranked = sorted(unstable, key=lambda r: (0, -r["closed_loop_radius"], r["run"]) if math.isfinite(r["closed_loop_radius"])
                    else (1, 0.0, r["run"]))
    assert lqg.unstable == len(unstable)
    assert [u.run for u in lqg.unstable_runs] == [r["run"] for r in ranked[:LISTED]]
    assert all(u.value > 1.0 for u in lqg.unstable_runs[:3])

    # no control is judged by its saturation only, and never against itself
    assert none.failed == 0 and none.stable_fraction == 1.0
    assert none.los_rate_rms[50] == _sample_percentile(list(uncontrolled.values()), 50)


def test_each_flag_says_why_and_needs_its_column():
    table = _table()
    flags = failure_flags(table, max_saturation_fraction=LIMIT)
    for r, flag in zip(table.to_pylist(), flags):
        if not r["stable"] or r["controller"] == "none":
            assert flag == "" if not r["stable"] else "above no control" not in flag
            continue
        assert ("saturated" in flag) == (r["saturation_fraction"] > LIMIT)
    assert failure_flags(table.drop_columns(["saturation_fraction"]), max_saturation_fraction=LIMIT) == [
        f.split("; ")[-1] if "above no control" in f else "" for f in flags]
    only_lqg = table.filter(pc.equal(table.column("controller"), "lqg"))
    assert all("above no control" not in f for f in failure_flags(only_lqg, max_saturation_fraction=LIMIT))
    # the summary says which tests it applied
    assert failure_criteria(table, max_saturation_fraction=LIMIT) == (
        "saturated on more than 5 % of its samples", "an rms above no control's on the same run")
    assert failure_criteria(only_lqg.drop_columns(["saturation_fraction"]), max_saturation_fraction=LIMIT) == ()


def test_a_controller_with_no_stable_run_has_no_worst_case_and_no_percentiles():
    table = _table().filter(pc.invert(_table().column("stable")))
    (s,) = summarise(table, metrics=("los_rate_rms", "saturation_fraction"), max_saturation_fraction=LIMIT)
    assert s.worst_run == -1 and math.isnan(s.worst_rms) and s.stable_fraction == 0.0
    assert all(math.isnan(v) for v in s.los_rate_rms.values())


def test_the_saturation_limit_is_a_fraction(tmp_path):
    from gimbalstab.errors import ConfigError
    from tests.sweep._specs import SMALL, load

    assert load(tmp_path, SMALL).max_saturation_fraction == 0.05
    with pytest.raises(ConfigError, match=r"max_saturation_fraction: must be a fraction in \[0, 1\], found 5"):
        load(tmp_path, "max_saturation_fraction = 5.0\n" + SMALL)
