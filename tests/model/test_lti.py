"""The one discretization function against python-control and scipy, and its error paths."""

from __future__ import annotations

import control
import numpy as np
import pytest
import scipy.integrate
import scipy.linalg
import scipy.signal

from gimbalstab.design import discretize_model
from gimbalstab.errors import ConfigError
from gimbalstab.model import ContinuousSS, DiscreteSS, GimbalModel, zoh
from gimbalstab.params import Scenario

T = 0.0025  # s


def assert_matrix_close(got: np.ndarray, expected: np.ndarray) -> None:
    """rtol 1e-10 entrywise, atol 1e-12 of the matrix's largest entry (for structural zeros)."""
    expected = np.asarray(expected)
    np.testing.assert_allclose(got, expected, rtol=1e-10, atol=1e-12 * np.max(np.abs(expected)))


def test_zoh_matches_python_control(model: GimbalModel) -> None:
    c = model.design
    d = zoh(c, T)
    ref = control.sample_system(control.ss(c.A, c.B, c.C, c.D), T, method="zoh")
    assert isinstance(d, DiscreteSS) and d.dt == T
    assert_matrix_close(d.A, ref.A)
    assert_matrix_close(d.B, ref.B)
    np.testing.assert_array_equal(d.C, ref.C)
    np.testing.assert_array_equal(d.D, ref.D)


def test_zoh_matches_scipy_cont2discrete(model: GimbalModel) -> None:
    c = model.design
    d = zoh(c, T)
    Ad, Bd, Cd, Dd, dt = scipy.signal.cont2discrete((c.A, c.B, c.C, c.D), T, method="zoh")
    assert dt == T
    assert_matrix_close(d.A, Ad)
    assert_matrix_close(d.B, Bd)
    np.testing.assert_array_equal(d.C, Cd)
    np.testing.assert_array_equal(d.D, Dd)


def test_zoh_of_truth_plant_at_substep_matches_python_control(model: GimbalModel) -> None:
    c, h = model.truth, T / 64
    d = zoh(c, h)
    ref = control.sample_system(control.ss(c.A, c.B, c.C, c.D), h, method="zoh")
    assert_matrix_close(d.A, ref.A)
    assert_matrix_close(d.B, ref.B)


def test_zoh_of_integrator_is_exact() -> None:
    d = zoh(ContinuousSS(A=[[0.0, 1.0], [0.0, 0.0]], B=[[0.0], [1.0]], C=[[1.0, 0.0]], D=[[0.0]]), 0.5)
    np.testing.assert_allclose(d.A, [[1.0, 0.5], [0.0, 1.0]], rtol=1e-15, atol=1e-15)
    np.testing.assert_allclose(d.B, [[0.125], [0.5]], rtol=1e-15, atol=1e-15)


def test_friction_noise_column_Dd(scenario: Scenario, model: GimbalModel) -> None:
    # D_d = int_0^T expm(A s) ds e6: the ZOH of D = e6, for w held over the sample (docs/model.md).
    A = model.design.A
    e6 = np.eye(6)[5]
    integral, _ = scipy.integrate.quad_vec(lambda s: scipy.linalg.expm(A * s) @ e6, 0.0, T, epsabs=0, epsrel=1e-12)
    p = discretize_model(model, scenario.estimator, period=T)
    np.testing.assert_allclose(p.Dd, integral, rtol=1e-9, atol=1e-12 * np.max(np.abs(integral)))
    assert p.Dd[5] == pytest.approx(T, rel=1e-12)  # the random walk integrates w exactly
    np.testing.assert_allclose(p.Dd, zoh(model.design, T).B[:, 1], rtol=0, atol=0)
    # Noise covariances: Q_d = D_d (Q/T) D_d^T, R_d = R/T.
    Q, R = scenario.estimator.process_noise_psd, scenario.estimator.measurement_noise_psd
    np.testing.assert_allclose(p.Qd, np.outer(integral, integral) * Q / T, rtol=1e-9, atol=1e-12 * np.max(p.Qd))
    assert p.Rd == pytest.approx(R / T, rel=1e-12)
    assert p.Rd == pytest.approx(2e-4, rel=1e-12)


@pytest.mark.parametrize("dt", [0.0, -1e-3, float("inf"), float("nan")])
def test_zoh_rejects_nonpositive_or_nonfinite_period(model: GimbalModel, dt: float) -> None:
    with pytest.raises(ConfigError, match="sample period must be positive and finite") as info:
        zoh(model.design, dt)
    assert info.value.key == "dt"


def test_continuous_ss_rejects_misshaped_B() -> None:
    A = np.zeros((3, 3))
    with pytest.raises(ConfigError, match=r"B must have shape \(3, 2\), found \(2, 2\)") as info:
        ContinuousSS(A=A, B=np.zeros((2, 2)), C=np.zeros((1, 3)), D=np.zeros((1, 2)))
    assert info.value.key == "B"
    assert str(info.value).startswith("B: ")


def test_continuous_ss_rejects_1d_B() -> None:
    with pytest.raises(ConfigError, match="B and C must be 2-D"):
        ContinuousSS(A=np.zeros((3, 3)), B=np.zeros(3), C=np.zeros((1, 3)), D=np.zeros((1, 1)))


@pytest.mark.parametrize(
    ("name", "kwargs", "message"),
    [
        ("A", {"A": np.zeros((3, 2))}, r"A must be square, found shape \(3, 2\)"),
        ("C", {"C": np.zeros((1, 4))}, r"C must have shape \(1, 3\), found \(1, 4\)"),
        ("D", {"D": np.zeros((2, 1))}, r"D must have shape \(1, 1\), found \(2, 1\)"),
        ("A", {"A": np.full((3, 3), np.nan)}, "A must be finite"),
    ],
)
def test_continuous_ss_names_the_bad_matrix(name: str, kwargs: dict[str, np.ndarray], message: str) -> None:
    good = {"A": np.zeros((3, 3)), "B": np.zeros((3, 1)), "C": np.zeros((1, 3)), "D": np.zeros((1, 1))}
    with pytest.raises(ConfigError, match=message) as info:
        ContinuousSS(**{**good, **kwargs})
    assert info.value.key == name


@pytest.mark.parametrize("dt", [0.0, -1.0, float("inf"), float("nan"), True, "0.1"])
def test_discrete_ss_requires_positive_period(dt: object) -> None:
    with pytest.raises(ConfigError, match="dt must be a positive, finite sample period"):
        DiscreteSS(A=[[1.0]], B=[[1.0]], C=[[1.0]], D=[[0.0]], dt=dt)  # type: ignore[arg-type]


def test_discrete_ss_takes_an_integer_period_as_float() -> None:
    d = DiscreteSS(A=[[1.0]], B=[[1.0]], C=[[1.0]], D=[[0.0]], dt=1)
    assert isinstance(d.dt, float) and d.dt == 1.0


def test_matrices_are_read_only(model: GimbalModel) -> None:
    with pytest.raises(ValueError, match="read-only"):
        model.design.A[0, 0] = 1.0
