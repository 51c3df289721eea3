"""The LQG's fixed-gain form: which entries are zero is the design's structure, not the CPU's rounding."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from gimbalstab.design import LQGDesign, design_scenario, lqg_fixed_gain
from gimbalstab.design.fixed_gain import ROUNDOFF_ZERO, without_roundoff
from tests._helpers import load

#: How far another CPU's BLAS moves the design's gains, relative: measured between OpenBLAS's Haswell,
#: SkylakeX, Sandybridge and Prescott kernels on the brassboard, K and G differed by up to 1.7e-14.
ANOTHER_CPU = 1e-14
MATRICES = ("A_c", "B_c", "C_c", "D_c", "E_c", "F_c", "F_d")


def designs() -> dict[str, LQGDesign]:
    return {
        "brassboard": design_scenario(load()),
        "delay T, LTR 100": design_scenario(load({"sampling": {"delay": 0.0025}}), delay_aware=True, input_noise_psd=100.0),
        "two modes, friction decay 5/s": design_scenario(load({"gimbal": {"modes": [
            {"frequency_hz": 140.0, "damping": 0.01, "modal_gain": -0.02},
            {"frequency_hz": 330.0, "damping": 0.02, "modal_gain": 0.01}]}, "sampling": {"period": 0.001},
            "estimator": {"friction_time_constant": 0.2}})),
    }


def jittered(d: LQGDesign, rng: np.random.Generator) -> LQGDesign:
    """``d`` as another CPU might compute it: every gain and plant matrix off by rounding."""
    def j(a: np.ndarray) -> np.ndarray:
        return a * (1.0 + ANOTHER_CPU * rng.standard_normal(np.shape(a)))
    p = dataclasses.replace(d.plant, Ad=j(d.plant.Ad), B0=j(d.plant.B0), B1=j(d.plant.B1))
    return dataclasses.replace(d, plant=p, K=j(d.K), G=j(d.G), previous_control_gain=float(j(np.array(d.previous_control_gain))),
                               command_gain=float(j(np.array(d.command_gain))))


@pytest.mark.parametrize("name", list(designs()))
def test_the_zero_pattern_is_the_same_on_another_cpu(name: str) -> None:
    d = designs()[name]
    form = lqg_fixed_gain(d, friction_estimate=True)
    rng = np.random.default_rng(7)
    for _ in range(5):
        other = lqg_fixed_gain(jittered(d, rng), friction_estimate=True)
        for m in MATRICES:
            np.testing.assert_array_equal(getattr(other, m) == 0, getattr(form, m) == 0, err_msg=f"{name}: {m}")


def test_the_friction_cancellation_is_exact_in_the_form() -> None:
    # Eq. (16): u cancels T_f where both enter, so the prior's friction column is e_f: x_bar's
    # friction is the estimate's, whatever the other states are. Computed, the column holds
    # rounding (up to 1.4e-14 here, 0 on some CPUs); the form holds it as exactly zero.
    d = designs()["brassboard"]
    A = lqg_fixed_gain(d).A_c
    f = d.plant.states.friction
    assert np.flatnonzero(A[:, f]).tolist() == [f] and A[f, f] == 1.0
    p, I_KC = d.plant, np.eye(len(d.K)) - np.outer(d.K, d.plant.C)
    raw = (p.Ad @ I_KC + np.outer(p.B0, -d.G @ I_KC))[:, f]
    assert np.max(np.abs(np.delete(raw, f))) < 1e3 * np.finfo(float).eps * np.max(np.abs(p.Ad))  # rounding, not a gain


def test_an_entry_is_zero_below_the_threshold_and_kept_above_it() -> None:
    magnitude = np.full(4, 82.8)
    value = np.array([0.99, 1.01, -0.99, -1.01]) * ROUNDOFF_ZERO * magnitude
    assert (without_roundoff(value, magnitude) != 0).tolist() == [False, True, False, True]
    assert without_roundoff(np.array([0.0, 1e-300]), np.array([0.0, 0.0])).tolist() == [0.0, 1e-300]
