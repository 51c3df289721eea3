"""The sweep spec: the shipped example, and one named error per kind of bad input."""

from __future__ import annotations

import warnings

import pytest

from gimbalstab.config import load_sweep_spec
from gimbalstab.errors import ConfigError, ConfigWarning
from gimbalstab.sweep import Grid, Normal, Tolerance, example_path, spec_hash
from tests.sweep._specs import SMALL, load


def test_shipped_example_is_the_issue_tolerance_study():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConfigWarning)
        spec = load_sweep_spec(example_path())
    assert spec.n_runs == 10_000 and spec.duration == 20.0 and spec.mode == "nominal"
    assert spec.controllers == ("lqg",)
    keys = {p.key: p for p in spec.parameters}
    assert set(keys) == {
        "gimbal.inertia",
        "gimbal.modes[0].frequency_hz",
        "gimbal.modes[0].damping",
        "gimbal.modes[0].modal_gain",
        "friction.coulomb_torque",
    }
    assert all(p.distribution == Tolerance(percent=10.0) for p in spec.parameters)
    assert keys["gimbal.inertia"].nominal == 7.34 and keys["friction.coulomb_torque"].nominal == 4.47


def test_normal_mean_defaults_to_nominal_and_grid_ranges_expand(tmp_path):
    spec = load(
        tmp_path,
        """
samples = 2
seed = 1
[parameters."gimbal.modes[0].damping"]
distribution = "normal"
std = 0.002
[parameters."gimbal.modes[0].frequency_hz"]
distribution = "grid"
start = 150.0
stop = 180.0
num = 4
""",
    )
    p = {q.key: q for q in spec.parameters}
    assert p["gimbal.modes[0].damping"].distribution == Normal(mean=0.01, std=0.002)
    assert p["gimbal.modes[0].frequency_hz"].distribution == Grid(values=(150.0, 160.0, 170.0, 180.0))
    assert spec.n_runs == 8 and spec.duration == spec.base.simulation.duration


def test_hash_ignores_key_order_and_follows_values(tmp_path):
    a = load(tmp_path, SMALL)
    reordered = SMALL.replace("low = 120.0\nhigh = 190.0", "high = 190.0\nlow = 120.0")
    assert reordered != SMALL
    assert spec_hash(load(tmp_path, reordered)) == spec_hash(a)
    assert spec_hash(load(tmp_path, SMALL.replace("high = 190.0", "high = 191.0"))) != spec_hash(a)


BAD = [
    ('[parameters."gimbal.inertai"]\ndistribution = "tolerance"\npercent = 5.0',
     r'parameters\."gimbal\.inertai": unknown key path .*did you mean \'gimbal\.inertia\''),
    ('[parameters."gimbal.inertia"]\ndistribution = "normal"\nstd = -0.1',
     r'parameters\."gimbal\.inertia"\.std: standard deviation must be > 0, found -0\.1'),
    ('[parameters."gimbal.inertia"]\ndistribution = "uniform"\nlow = 8.0\nhigh = 7.0',
     r'parameters\."gimbal\.inertia"\.high: empty range: need low < high'),
    ('[parameters."gimbal.inertia"]\ndistribution = "grid"\nstart = 8.0\nstop = 7.0\nnum = 3',
     r'parameters\."gimbal\.inertia"\.stop: empty range'),
    ('[parameters."gimbal.inertia"]\ndistribution = "list"\nvalues = []',
     r'parameters\."gimbal\.inertia"\.values: empty list'),
    ('[parameters."gimbal.inertia"]\ndistribution = "log-uniform"\nlow = 0.0\nhigh = 7.0',
     r'parameters\."gimbal\.inertia"\.low: must be > 0 for a log-uniform'),
    ('[parameters."gimbal.inertia"]\ndistribution = "gaussian"\nstd = 1.0',
     r'parameters\."gimbal\.inertia": distribution must be one of'),
    ('[parameters."gimbal.inertia"]\ndistribution = "normal"\nsigma = 1.0',
     r'parameters\."gimbal\.inertia"\.sigma: unknown key'),
    ('[parameters."sampling.substeps"]\ndistribution = "list"\nvalues = [32.0]',
     r'parameters\."sampling\.substeps": unknown key path'),
    ('[scenario.overrides.gimbal]\ninertia = -1.0',
     r"scenario\.overrides\.gimbal\.inertia: must be > 0"),
]


@pytest.mark.parametrize("extra, match", BAD)
def test_bad_spec_names_its_key_path(tmp_path, extra, match):
    with pytest.raises(ConfigError, match=match):
        load(tmp_path, "samples = 2\nseed = 1\n" + extra + "\n")


@pytest.mark.parametrize(
    "head, match",
    [
        ("samples = 0", r"samples: must be an integer >= 1"),
        ("samples = 2\nmode = 'robust'", r"mode: Input should be 'nominal' or 'redesign'"),
        ("samples = 2\ncontrollers = ['h-infinity']", r"controllers: unknown name 'h-infinity'"),
        ("samples = 2\nmetrics = []", r"metrics: empty list"),
        ("samples = 2\nduration = 0.4", r"duration: must be longer than simulation\.discard = 0\.5 s"),
        ("samples = 2\nsamplez = 3", r"samplez: unknown key"),
    ],
)
def test_bad_top_level_values(tmp_path, head, match):
    with pytest.raises(ConfigError, match=match):
        load(tmp_path, head + "\n")


def test_three_grid_axes_are_refused(tmp_path):
    grids = "".join(
        f'[parameters."{k}"]\ndistribution = "grid"\nvalues = [1.0, 2.0]\n'
        for k in ("gimbal.inertia", "gimbal.modes[0].modal_gain", "friction.coulomb_torque")
    )
    with pytest.raises(ConfigError, match=r"parameters: at most two grid parameters"):
        load(tmp_path, "samples = 1\n" + grids)


GRID_RANGE = '[parameters."gimbal.inertia"]\ndistribution = "grid"\nstart = 5.0\nstop = 9.0\nnum = {num}\n'


def test_the_run_cap_counts_the_grid_and_holds_at_its_value(tmp_path):
    from gimbalstab.sweep.spec import MAX_RUNS

    at_cap = load(tmp_path, f"samples = {MAX_RUNS // 1000}\nduration = 1.0\n" + GRID_RANGE.format(num=1000))
    assert at_cap.n_runs == MAX_RUNS
    with pytest.raises(ConfigError, match=r"^samples: times the grid's 1,001 points gives 10,010,000 runs"):
        load(tmp_path, f"samples = {MAX_RUNS // 1000}\nduration = 1.0\n" + GRID_RANGE.format(num=1001))
    assert load(tmp_path, "samples = 1\nduration = 1.0\n" + GRID_RANGE.format(num=2)).n_runs == 2
    with pytest.raises(ConfigError, match=r'^parameters\."gimbal\.inertia"\.num: must be at most 10,000,000'):
        load(tmp_path, "samples = 1\nduration = 1.0\n" + GRID_RANGE.format(num=MAX_RUNS + 1))
