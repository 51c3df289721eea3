"""The loop with a computation delay built into the plant: consistency with the exact delay margin."""

from __future__ import annotations

import numpy as np
import pytest

from gimbalstab.analysis.loop import continuous_plant_model, delayed_plant_model, fixed_gain_loop
from gimbalstab.analysis.margins import loop_margins
from gimbalstab.design import design_scenario, lqg_fixed_gain
from gimbalstab.errors import ConfigError
from tests.conftest import quiet_scenario

T = 0.0025


@pytest.fixture(scope="module")
def setup():
    s = quiet_scenario()
    return s, lqg_fixed_gain(design_scenario(s))


def test_zero_delay_model_is_the_plain_zoh(setup):
    s, _ = setup
    cp = continuous_plant_model(s)
    d = delayed_plant_model(cp, period=T, delay=0.0)
    assert d.A.shape == (5, 5)


@pytest.mark.parametrize("f_hz", [0.5, 37.0, 166.0, 199.0])
def test_full_sample_delay_is_exactly_z_inverse(setup, f_hz):
    s, _ = setup
    cp = continuous_plant_model(s)
    plain, late = delayed_plant_model(cp, period=T, delay=0.0), delayed_plant_model(cp, period=T, delay=T)
    z = np.exp(2j * np.pi * f_hz * T)

    def resp(d):
        return (d.C @ np.linalg.solve(z * np.eye(d.A.shape[0]) - d.A, d.B))[0, 0]

    np.testing.assert_allclose(resp(late), resp(plain) / z, rtol=1e-9)


def test_built_in_delay_shifts_the_delay_margin(setup):
    s, core = setup
    m0 = loop_margins(fixed_gain_loop(s, core), points=3000)
    m1 = loop_margins(fixed_gain_loop(s, core, delay=0.5e-3), points=3000)
    assert m0.delay_margin_s == pytest.approx(1.137e-3, rel=2e-3)  # under one sample: the paper's LQG is fragile
    np.testing.assert_allclose(m1.delay_margin_s, m0.delay_margin_s - 0.5e-3, rtol=1e-6)


def test_one_sample_of_delay_destabilises_the_paper_design(setup):
    s, core = setup
    loop = fixed_gain_loop(s, core, delay=T)
    assert loop.spectral_radius() > 1.2
    # The built-in delay and the extra-delay matrix agree.
    np.testing.assert_allclose(
        max(abs(np.linalg.eigvals(fixed_gain_loop(s, core).delayed_closed_loop_matrix(T)))),
        loop.spectral_radius(),
        rtol=1e-9,
    )


@pytest.mark.parametrize("delay", [-1e-6, float("inf"), float("nan")])
def test_a_negative_or_infinite_delay_is_rejected(setup, delay):
    s, core = setup  # a delay beyond the sample is a loop too (tests/analysis/test_long_delay.py)
    with pytest.raises(ConfigError, match=r"delay: must be >= 0 and finite"):
        fixed_gain_loop(s, core, delay=delay)
