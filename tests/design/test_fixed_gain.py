"""The LQG's fixed-gain form: which entries are zero is the design's structure, not the CPU's rounding."""

from __future__ import annotations

import dataclasses
import warnings

import numpy as np
import pytest

from gimbalstab.codegen import step_cost
from gimbalstab.config import load_scenario
from gimbalstab.design import LQGDesign, design_scenario, lqg_fixed_gain
from gimbalstab.design.fixed_gain import ROUNDOFF_ZERO, without_roundoff
from gimbalstab.errors import ConfigWarning
from gimbalstab.params import Scenario
from tests._helpers import load
from tests._plants import TWO_MODE, two_mode

LTI_EXAMPLE = TWO_MODE.parent / "lti_plant.toml"

#: How far another CPU's BLAS moves the design's gains, relative: measured between OpenBLAS's Haswell,
#: SkylakeX, Sandybridge and Prescott kernels on the brassboard, K and G differed by up to 1.7e-14.
ANOTHER_CPU = 1e-14
MATRICES = ("A_c", "B_c", "C_c", "D_c", "E_c", "F_c", "F_d")


def designs() -> dict[str, LQGDesign]:
    """Designs whose forms hold cancellations: the friction column of each (eq. 16)."""
    return {
        "brassboard": design_scenario(load()),
        "two modes at 1 kHz": design_scenario(two_mode()),
        "LTI plant": design_scenario(_lti_example()),
    }


def _lti_example() -> Scenario:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConfigWarning)  # its mode near Nyquist, as the brassboard's
        return load_scenario(config=LTI_EXAMPLE)


def raw_A_c(d: LQGDesign) -> np.ndarray:
    """A_c of an undelayed design as computed, before the rounding is told from the zeros."""
    p, I_KC = d.plant, np.eye(len(d.K)) - np.outer(d.K, d.plant.C)
    return p.Ad @ I_KC + np.outer(p.B0, -d.G @ I_KC)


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
        jd = jittered(d, rng)
        other = lqg_fixed_gain(jd, friction_estimate=True)
        # The jitter breaks the cancellations as another CPU's rounding does: some entries computed
        # nonzero are zeros of the form.
        assert np.any((raw_A_c(jd) != 0) & (other.A_c == 0)), name
        for m in MATRICES:
            np.testing.assert_array_equal(getattr(other, m) == 0, getattr(form, m) == 0, err_msg=f"{name}: {m}")
        assert step_cost(other) == step_cost(form)


def test_the_friction_cancellation_is_exact_in_the_form() -> None:
    # Eq. (16): u cancels T_f where both enter, so the prior's friction column is e_f: x_bar's
    # friction is the estimate's, whatever the other states are. Computed, the column holds
    # rounding (up to 1.4e-14 here, 0 on some CPUs); the form holds it as exactly zero.
    d = designs()["brassboard"]
    A = lqg_fixed_gain(d).A_c
    f = d.plant.states.friction
    assert np.flatnonzero(A[:, f]).tolist() == [f] and A[f, f] == 1.0
    raw = raw_A_c(d)[:, f]
    assert np.max(np.abs(np.delete(raw, f))) < 1e3 * np.finfo(float).eps * np.max(np.abs(d.plant.Ad))  # rounding


def test_an_entry_is_zero_below_the_threshold_and_kept_above_it() -> None:
    magnitude = np.full(4, 82.8)
    value = np.array([0.99, 1.01, -0.99, -1.01]) * ROUNDOFF_ZERO * magnitude
    assert (without_roundoff(value, magnitude) != 0).tolist() == [False, True, False, True]
    assert without_roundoff(np.array([0.0, 1e-300]), np.array([0.0, 0.0])).tolist() == [0.0, 1e-300]
