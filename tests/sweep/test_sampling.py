"""Per-run streams, parameter draws, grids and key-path replacement."""

from __future__ import annotations

import numpy as np
import pytest

from gimbalstab.errors import ConfigError
from gimbalstab.sweep import run_values, sweepable_keys, with_values
from gimbalstab.sweep.sampling import run_streams
from tests.sweep._specs import load

DRAWS = """
samples = 400
seed = 11
[parameters."gimbal.inertia"]
distribution = "tolerance"
percent = 10.0
[parameters."gimbal.modes[0].modal_gain"]
distribution = "uniform"
low = -0.2
high = -0.1
[parameters."estimator.process_noise_psd"]
distribution = "log-uniform"
low = 10.0
high = 1000.0
[parameters."friction.coulomb_torque"]
distribution = "list"
values = [2.0, 4.47, 9.0]
[parameters."gimbal.modes[0].damping"]
distribution = "normal"
mean = 0.01
std = 0.001
"""


def test_run_streams_are_the_spawned_children():
    children = np.random.SeedSequence(1234).spawn(50)
    for run in (0, 7, 49):
        rng, seed = run_streams(1234, run)
        params_ss, sim_ss = children[run].spawn(2)
        assert rng.random() == np.random.default_rng(params_ss).random()
        assert seed == int(sim_ss.generate_state(1, np.uint64)[0])


def test_a_run_does_not_depend_on_which_runs_came_before(tmp_path):
    spec = load(tmp_path, DRAWS)
    in_order = [run_values(spec, 11, i) for i in range(20)]
    backwards = [run_values(spec, 11, i) for i in reversed(range(20))][::-1]
    assert in_order == backwards
    assert len({seed for _, seed in in_order}) == 20
    assert run_values(spec, 12, 3) != in_order[3]


def test_draws_follow_their_distributions(tmp_path):
    spec = load(tmp_path, DRAWS)
    draws = [run_values(spec, 11, i)[0] for i in range(spec.n_runs)]
    col = {k: np.array([d[k] for d in draws]) for k in draws[0]}
    j = col["gimbal.inertia"]
    assert np.all(np.abs(j / 7.34 - 1.0) <= 0.1) and np.ptp(j) > 0.15 * 7.34
    a = col["gimbal.modes[0].modal_gain"]
    assert np.all((a >= -0.2) & (a < -0.1))
    n = len(j)
    # Sample means within 5 standard errors: sigma / sqrt(n) for a mean, sigma / sqrt(2 n) for a
    # normal sample's standard deviation, and the uniform's sigma = width / sqrt(12).
    q = np.log10(col["estimator.process_noise_psd"])
    assert np.all((q >= 1.0) & (q < 3.0))
    assert abs(np.mean(q) - 2.0) < 5 * (2.0 / np.sqrt(12)) / np.sqrt(n)  # uniform in log: mean of log10 is 2
    assert abs(np.mean(a) + 0.15) < 5 * (0.1 / np.sqrt(12)) / np.sqrt(n)
    assert set(col["friction.coulomb_torque"]) == {2.0, 4.47, 9.0}
    z = col["gimbal.modes[0].damping"]
    assert abs(np.mean(z) - 0.01) < 5 * 0.001 / np.sqrt(n)
    assert abs(np.std(z, ddof=1) - 0.001) < 5 * 0.001 / np.sqrt(2 * n)


def test_grid_runs_are_grid_point_major_in_key_order(tmp_path):
    spec = load(
        tmp_path,
        """
samples = 2
seed = 3
[parameters."gimbal.modes[0].frequency_hz"]
distribution = "grid"
values = [150.0, 170.0]
[parameters."gimbal.inertia"]
distribution = "grid"
values = [7.0, 7.5, 8.0]
""",
    )
    assert spec.grid_shape == (3, 2) and spec.n_runs == 12
    points = [run_values(spec, 3, i)[0] for i in range(spec.n_runs)]
    expected = [
        {"gimbal.inertia": j, "gimbal.modes[0].frequency_hz": f} for j in (7.0, 7.5, 8.0) for f in (150.0, 170.0) for _ in range(2)
    ]
    assert points == expected


@pytest.mark.filterwarnings("ignore::gimbalstab.errors.ConfigWarning")
def test_with_values_replaces_and_revalidates(brassboard):
    s = with_values(brassboard, {"gimbal.inertia": 8.0, "friction.coulomb_torque": 1.0})
    assert s.gimbal.inertia == 8.0 and s.friction.coulomb_torque == 1.0
    assert s.gimbal.modes[0].modal_gain == brassboard.gimbal.modes[0].modal_gain
    with pytest.raises(ConfigError, match=r"gimbal\.modes\[0\]\.damping: must be >= 0"):
        with_values(brassboard, {"gimbal.modes[0].damping": -0.01})
    with pytest.raises(ConfigError, match=r"sampling\.period: Nyquist frequency"):
        with_values(brassboard, {"gimbal.modes[0].frequency_hz": 250.0})


def test_sweepable_keys_are_the_float_parameters(brassboard):
    keys = sweepable_keys(brassboard)
    assert keys["gimbal.modes[0].frequency_hz"] == 166.0 and keys["estimator.friction_time_constant"] == np.inf
    assert "sampling.substeps" not in keys and "simulation.seed" not in keys
