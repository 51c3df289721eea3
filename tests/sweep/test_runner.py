"""One chunk of runs: determinism, and unstable or invalid plants as rows, not crashes."""

from __future__ import annotations

import math

import control
import numpy as np
import pytest
from scipy.signal import cont2discrete

from gimbalstab.errors import SweepError
from gimbalstab.model import build_model
from gimbalstab.sim import sampled_plant
from gimbalstab.sweep import run_chunk
from gimbalstab.sweep.controllers import closed_loop_radius, design_function
from tests.conftest import quiet_scenario
from tests.sweep._specs import SMALL, load

GRID = """
samples = 1
seed = 5
duration = 0.6
metrics = ["los_rate_rms", "friction_estimate_rms_error"]
[parameters."gimbal.modes[0].frequency_hz"]
distribution = "list"
values = [166.0]
[parameters."gimbal.modes[0].damping"]
distribution = "grid"
values = [0.01, -0.01]
[parameters."gimbal.inertia"]
distribution = "grid"
values = [7.34, 3.0]
"""


def same_rows(a: list[dict], b: list[dict]) -> bool:
    def key(row: dict) -> dict:
        return {k: ("nan" if isinstance(v, float) and math.isnan(v) else v) for k, v in row.items()}

    return [key(r) for r in a] == [key(r) for r in b]


def test_rows_do_not_depend_on_the_chunk(tmp_path):
    from tests.sweep._specs import SMALL

    spec = load(tmp_path, SMALL)
    whole = run_chunk(spec, [0, 1, 2, 3])
    assert same_rows(run_chunk(spec, [3, 1]), [whole[3], whole[1]])
    assert [r["run"] for r in whole] == [0, 1, 2, 3]
    assert all(r["controller"] == "lqg" for r in whole)


def test_invalid_and_unstable_plants_are_flagged_rows(tmp_path):
    spec = load(tmp_path, GRID)
    rows = {(r["gimbal.inertia"], r["gimbal.modes[0].damping"]): r for r in run_chunk(spec, range(spec.n_runs))}
    ok = rows[(7.34, 0.01)]
    assert ok["stable"] and ok["failure"] == "" and 0 < ok["los_rate_rms"] < 5e-3
    assert ok["closed_loop_radius"] < 1 and 0 < ok["friction_estimate_rms_error"] < 4.47
    bad = rows[(7.34, -0.01)]
    assert not bad["stable"] and bad["failure"].startswith("invalid plant: gimbal.modes[0].damping: must be >= 0")
    assert math.isnan(bad["los_rate_rms"])
    light = rows[(3.0, 0.01)]  # J far below the design's: the loop gain is 2.4x too high
    assert not light["stable"] and light["failure"].startswith("linear closed loop unstable: spectral radius")
    assert light["closed_loop_radius"] >= 1 and math.isnan(light["los_rate_rms"])


def test_redesign_mode_designs_on_the_sampled_plant(tmp_path):
    text = GRID.replace("values = [0.01, -0.01]", "values = [0.01]")
    nominal = {r["gimbal.inertia"]: r for r in run_chunk(load(tmp_path, text), [0, 1])}
    redesign = {r["gimbal.inertia"]: r for r in run_chunk(load(tmp_path, 'mode = "redesign"\n' + text), [0, 1])}
    assert same_rows([nominal[7.34]], [redesign[7.34]])  # the nominal plant: the same design
    assert not nominal[3.0]["stable"] and redesign[3.0]["stable"]


def test_closed_loop_radius_matches_python_control(brassboard):
    """Against a one-step ZOH of the continuous truth plant and control.feedback."""
    ctrl = design_function("lqg")(brassboard)
    plant = sampled_plant(brassboard)
    m = build_model(gimbal=brassboard.gimbal, gyro=brassboard.gyro, actuator=brassboard.actuator, estimator=brassboard.estimator)
    T = brassboard.sampling.period
    n = m.truth.A.shape[0]
    Cz = np.zeros((1, n))
    Cz[0, 3] = -plant.error_gain * plant.scale_factor
    Ad, Bd, Cd, Dd, _ = cont2discrete((m.truth.A, m.truth.B[:, :1] * m.torque_gain, Cz, np.zeros((1, 1))), T)
    P = control.ss(Ad, Bd, Cd, Dd, T)
    f = ctrl.form
    K = control.ss(f.A_c, f.B_c[:, :1], f.C_c[None, :], f.D_c[:1][None, :], T)
    poles = control.poles(control.feedback(P, K, sign=+1))
    np.testing.assert_allclose(closed_loop_radius(brassboard, f), np.max(np.abs(poles)), rtol=1e-9)


def test_pi_notch_without_a_design_is_a_clear_error():
    with pytest.raises(SweepError, match=r"'pi-notch' needs a PI \+ notch design"):
        design_function("pi-notch")


def test_pi_notch_runs_the_shipped_design_unchanged_on_every_plant(brassboard):
    from gimbalstab.config.designs import load_pi_design
    from gimbalstab.design.pi_notch import pi_notch_fixed_gain

    spec = load_pi_design()
    fn = design_function("pi-notch", pi_notch=spec)
    other = quiet_scenario(gimbal={"mode_frequency_hz": 150.0})
    a, b = fn(brassboard).form, fn(other).form
    np.testing.assert_array_equal(a.A_c, pi_notch_fixed_gain(spec).A_c)
    np.testing.assert_array_equal(a.A_c, b.A_c)
    assert closed_loop_radius(brassboard, a) < 1.0



PI_SPEC = 'controllers = ["lqg", "pi-notch"]\n'


def test_pi_notch_rows_come_from_the_shipped_tuned_design(tmp_path):
    from gimbalstab.config.designs import load_pi_design

    spec = load(tmp_path, PI_SPEC + SMALL)
    assert spec.pi_notch == load_pi_design()
    rows = run_chunk(spec, [0, 1])
    assert [r["controller"] for r in rows] == ["lqg", "pi-notch", "lqg", "pi-notch"]
    pi = [r for r in rows if r["controller"] == "pi-notch"]
    assert all(r["stable"] for r in pi) and all(0 < r["los_rate_rms"] < 0.05 for r in pi)
    assert pi[0]["los_rate_rms"] != rows[0]["los_rate_rms"]


def test_a_spec_without_a_pi_design_tunes_one_for_its_scenario(tmp_path):
    """The shipped PI + notch is the brassboard's; at T = 1 ms the spec's PI is tuned for its scenario."""
    import warnings

    from gimbalstab.errors import ConfigWarning

    from gimbalstab.config import load_sweep_spec
    from tests.sweep._specs import write_spec

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        spec = load_sweep_spec(write_spec(tmp_path, PI_SPEC + SMALL + "[scenario.overrides.sampling]\nperiod = 0.001\n"))
    assert spec.pi_notch is not None and spec.pi_notch.period == 0.001
    assert any("tuning one for this config" in str(w.message) for w in caught if issubclass(w.category, ConfigWarning))


def test_pi_notch_design_file_is_read_relative_to_the_spec(tmp_path):
    (tmp_path / "pi.toml").write_text(
        "[pi_notch]\nkp = 2.5\nintegral_corner_hz = 8.0\nperiod = 0.0025\nsaturation = 10.0\n", encoding="utf-8"
    )
    spec = load(tmp_path, PI_SPEC + 'pi_notch_design = "pi.toml"\n' + SMALL)
    assert spec.pi_notch is not None and spec.pi_notch.kp == 2.5 and spec.pi_notch.notches == ()


@pytest.mark.parametrize(
    ("extra", "match"),
    [
        ('pi_notch_design = "absent.toml"\n', r"^pi_notch_design: design file not found: .*absent\.toml"),
        ('mode = "redesign"\n', r"^mode: mode 'redesign' re-designs .* use mode = 'nominal'"),
    ],
)
def test_bad_pi_notch_specs_name_their_key(tmp_path, extra, match):
    from gimbalstab.errors import ConfigError

    with pytest.raises(ConfigError, match=match):
        load(tmp_path, PI_SPEC + extra + SMALL)


def test_a_pi_design_of_another_period_names_its_key(tmp_path):
    from gimbalstab.config.designs import default_pi_design_path
    from gimbalstab.errors import ConfigError

    (tmp_path / "shipped.toml").write_text(default_pi_design_path().read_text(), encoding="utf-8")
    text = PI_SPEC + 'pi_notch_design = "shipped.toml"\n' + SMALL + "[scenario.overrides.sampling]\nperiod = 0.001\n"
    with pytest.raises(ConfigError, match=r"^pi_notch_design: the PI design's period 0\.0025 s"):
        load(tmp_path, text)


def test_closed_loop_radius_sees_the_computation_delay():
    late = quiet_scenario(sampling={"delay": 0.0025})
    ctrl = design_function("lqg")(late)
    assert closed_loop_radius(late, ctrl.form) > 1.2  # the paper's design does not survive a sample of delay


def test_none_rows_are_the_uncontrolled_gimbal_of_the_reference_simulator(tmp_path):
    """Each "none" row is simulate(plant, NoControl) with the run's seed, through the reference loop."""
    from gimbalstab.analysis import run_metrics
    from gimbalstab.controllers import NoControl
    from gimbalstab.sim import simulate
    from gimbalstab.params import with_values

    spec = load(tmp_path, 'controllers = ["lqg", "none"]\n' + SMALL)
    rows = run_chunk(spec, [0, 1])
    assert [r["controller"] for r in rows] == ["lqg", "none", "lqg", "none"]
    for row in rows[1::2]:
        values = {p.key: row[p.key] for p in spec.parameters}
        scenario = with_values(spec.base, values)
        result = simulate(sampled_plant(scenario), NoControl(period=scenario.sampling.period), duration=spec.duration,
                          rng=np.random.default_rng(row["seed"]))
        expected = run_metrics(result, discard=scenario.simulation.discard, saturation=scenario.actuator.saturation)
        assert row["stable"] and row["failure"] == "" and row["closed_loop_radius"] == pytest.approx(1.0, abs=1e-9)
        assert row["los_rate_rms"] == pytest.approx(expected.los_rate_rms, rel=1e-9)
        assert row["saturation_fraction"] == 0.0
    stable = [(r, n) for r, n in zip(rows[::2], rows[1::2]) if r["stable"]]
    assert stable and all(r["los_rate_rms"] < n["los_rate_rms"] for r, n in stable)  # control helps
