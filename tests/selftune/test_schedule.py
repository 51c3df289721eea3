"""The gain schedule: interpolation of the designs, and the check that sets the grid."""

from __future__ import annotations

import dataclasses

import control  # the test-time oracle
import numpy as np
import pytest
import scipy.linalg

from gimbalstab.analysis.loop import fixed_gain_loop
from gimbalstab.errors import ConfigError
from gimbalstab.selftune import SelfTuneSpec, design_schedule, with_mode_frequency
from gimbalstab.selftune.check import check_schedule, gyro_noise_los_rms
from gimbalstab.selftune.schedule import design_at_frequency


def test_grid_points_are_the_designs_themselves(brassboard, narrow_schedule):
    f = float(narrow_schedule.grid_hz[2])
    exact = design_at_frequency(brassboard, mode=0, frequency_hz=f)
    at = narrow_schedule.design_at(f)
    for name in ("K", "G", "P", "S"):
        np.testing.assert_allclose(getattr(at, name), getattr(exact, name), rtol=1e-12, atol=0)
    np.testing.assert_allclose(at.plant.Ad, exact.plant.Ad, rtol=1e-12, atol=0)


def test_midpoint_is_the_mean_of_the_neighbours(narrow_schedule):
    a, b = narrow_schedule.designs[1], narrow_schedule.designs[2]
    mid = narrow_schedule.design_at(0.5 * (narrow_schedule.grid_hz[1] + narrow_schedule.grid_hz[2]))
    np.testing.assert_allclose(mid.K, 0.5 * (a.K + b.K), rtol=1e-12)
    np.testing.assert_allclose(mid.plant.Ad, 0.5 * (a.plant.Ad + b.plant.Ad), rtol=1e-12, atol=1e-15)
    assert mid.command_gain == pytest.approx(0.5 * (a.command_gain + b.command_gain), rel=1e-12)


def test_estimates_outside_the_range_are_clamped(narrow_schedule):
    lo, hi = narrow_schedule.range_hz
    np.testing.assert_array_equal(narrow_schedule.design_at(lo - 30.0).K, narrow_schedule.designs[0].K)
    np.testing.assert_array_equal(narrow_schedule.design_at(hi + 30.0).K, narrow_schedule.designs[-1].K)


def test_interpolation_error_is_second_order(brassboard):
    """Linear interpolation of smooth designs: halving the spacing quarters the midpoint error."""
    f = 166.0
    exact = design_at_frequency(brassboard, mode=0, frequency_hz=f).G
    errors = []
    for h in (8.0, 4.0, 2.0):
        a = design_at_frequency(brassboard, mode=0, frequency_hz=f - h)
        b = design_at_frequency(brassboard, mode=0, frequency_hz=f + h)
        errors.append(np.linalg.norm(0.5 * (a.G + b.G) - exact) / np.linalg.norm(exact))
    ratios = np.array(errors[:-1]) / np.array(errors[1:])
    np.testing.assert_allclose(ratios, 4.0, rtol=0.15)


def test_gyro_noise_rms_agrees_with_python_control(brassboard):
    """The Lyapunov solution on our loop against the same on python-control's own sampling and interconnection."""
    s = with_mode_frequency(brassboard, mode=0, frequency_hz=160.0)
    form = design_at_frequency(brassboard, mode=0, frequency_hz=166.0).controller()
    T = s.sampling.period
    noise = s.gyro_noise.psd / T
    ours = gyro_noise_los_rms(fixed_gain_loop(s, form), noise_variance=noise)

    from gimbalstab.model.plant import scenario_model

    m = scenario_model(s)
    P = control.sample_system(m.to_control(), T, method="zoh", name="P")  # u -> [los_rate, gyro_rate]
    gain = -m.error_gain * m.scale_factor
    Z = control.ss(np.zeros((0, 0)), np.zeros((0, 2)), np.zeros((1, 0)), [[gain, 1.0]], dt=T,
                   inputs=["gyro_rate", "v"], outputs=["z"], name="Z")  # z = -10 K_G gyro_rate + v
    Kd = form.to_control()
    K = control.ss(Kd.A, Kd.B[:, :1], Kd.C, Kd.D[:, :1], dt=T, inputs=["z"], outputs=["u"], name="K")  # cmd = 0
    H = control.interconnect([P, Z, K], inplist=["v"], outlist=["los_rate"])
    A, B, C, D = (np.asarray(x) for x in control.ssdata(H))
    X = scipy.linalg.solve_discrete_lyapunov(A, B @ B.T)
    oracle = np.sqrt(noise * (C @ X @ C.T + D @ D.T)[0, 0])
    assert ours == pytest.approx(oracle, rel=1e-6)  # the two ZOH computations agree to about 1e-7


def test_the_check_passes_a_fine_grid_and_reports_every_point(brassboard, narrow_schedule, narrow_spec):
    c = check_schedule(narrow_schedule, brassboard, check_points=2, max_spectral_radius=0.995,
                       check_tolerance_hz=2.0, max_rms_loss=0.05)
    assert len(c.frequency_hz) == 3 * (len(narrow_schedule.grid_hz) - 1) + 1
    assert np.all(np.diff(c.frequency_hz) > 0)
    assert c.worst_radius < 0.995
    at_grid = np.isin(c.frequency_hz, narrow_schedule.grid_hz)
    np.testing.assert_allclose(c.rms_loss[at_grid], 0.0, atol=1e-9)  # the exact design itself
    assert np.all(c.rms_loss[~at_grid] > 0.0)  # interpolation can only detune the optimum here


def test_a_coarse_grid_is_refused_naming_the_interval(brassboard):
    spec = SelfTuneSpec(frequency_range_hz=(108.0, 195.0), grid_points=3)
    schedule = design_schedule(brassboard, spec)
    with pytest.raises(ConfigError, match=r"selftune\.grid_points: the grid is too coarse: between 108 and 151\.5 Hz"):
        check_schedule(schedule, brassboard, check_points=3, max_spectral_radius=0.995, check_tolerance_hz=2.0,
                       max_rms_loss=0.01)


def test_an_unstable_interval_is_refused_for_its_spectral_radius(brassboard, narrow_schedule):
    with pytest.raises(ConfigError, match=r"between 150 and 158 Hz .*spectral radius .* above selftune\.max_spectral"):
        check_schedule(narrow_schedule, brassboard, check_points=1, max_spectral_radius=0.5, check_tolerance_hz=2.0,
                       max_rms_loss=0.05)


@pytest.mark.parametrize("low_high", [(100.0, 160.0), (170.0, 190.0)])
def test_a_range_without_the_nominal_is_refused(brassboard, low_high):
    with pytest.raises(ConfigError, match=r"selftune\.frequency_range_hz: must contain the nominal .* = 166 Hz"):
        design_schedule(brassboard, SelfTuneSpec(frequency_range_hz=low_high, grid_points=3))


def test_a_range_reaching_nyquist_is_refused(brassboard):
    with pytest.raises(ConfigError, match=r"selftune\.frequency_range_hz: must stay below the Nyquist frequency 200"):
        design_schedule(brassboard, SelfTuneSpec(frequency_range_hz=(150.0, 200.0), grid_points=3))


@pytest.mark.parametrize("lam", [0.0, -0.5, 1.0000001, float("nan")])
def test_a_forgetting_factor_outside_0_1_is_refused(lam):
    with pytest.raises(ConfigError, match=r"forgetting_factor: must lie in \(0, 1\]"):
        SelfTuneSpec(frequency_range_hz=(150.0, 180.0), forgetting_factor=lam)


def test_with_mode_frequency_changes_only_that_mode(brassboard):
    s = with_mode_frequency(brassboard, mode=0, frequency_hz=120.0)
    assert s.gimbal.modes[0].frequency_hz == 120.0
    assert dataclasses.replace(s.gimbal.modes[0], frequency_hz=166.0) == brassboard.gimbal.modes[0]
    assert s.gyro == brassboard.gyro and s.estimator == brassboard.estimator
