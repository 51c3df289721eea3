"""Every verdict of the analysis at its boundary, from both sides, on loops built to sit there.

A verdict that moved (a radius compared with 1.001 instead of 1, a demand met at 5.99 dB) passes
every test of a loop far from its boundary; these loops are within 1e-6 of it.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from gimbalstab.analysis.margins import Loop, MarginDemand, exact_delay_margin, loop_margins, stable_gain_interval
from gimbalstab.model.lti import ContinuousSS, DiscreteSS

T = 0.0025
NEAR = 1e-6  # how close to the boundary: far above the eigenvalue's rounding (1e-16 for a 1 x 1 loop)


def static(k: float) -> DiscreteSS:
    return DiscreteSS(A=np.zeros((0, 0)), B=np.zeros((0, 1)), C=np.zeros((1, 0)), D=[[k]], dt=T)


def loop_with_pole(pole: float) -> Loop:
    """P = -1/(z - a), K = 0.5: the closed loop's one pole is a - 0.5, placed at ``pole``."""
    a = pole + 0.5
    return Loop(plant=DiscreteSS(A=[[a]], B=[[1.0]], C=[[-1.0]], D=[[0.0]], dt=T), controller=static(0.5))


@pytest.mark.parametrize("radius, stable", [(1 - NEAR, True), (1.0, False), (1 + NEAR, False)])
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_a_loop_is_stable_only_with_every_pole_strictly_inside_the_unit_circle(radius, stable, sign):
    L = loop_with_pole(sign * radius)
    assert loop_margins(L, points=200, exact_delay=False).stable is stable
    assert (L.spectral_radius(1.0) < 1.0) is stable
    assert math.isnan(stable_gain_interval(L, span_db=20.0, points=41)[0]) is not stable  # an unstable loop has none


@pytest.mark.parametrize("kb", [0.5, 1.0])
def test_the_gain_interval_ends_where_the_pole_reaches_minus_one(kb):
    # P = -1/(z - 1), K = kb: the pole 1 - g kb reaches -1 at g = 2 / kb; no lower end (g -> 0 leaves it at 1-).
    L = Loop(plant=DiscreteSS(A=[[1.0]], B=[[1.0]], C=[[-1.0]], D=[[0.0]], dt=T), controller=static(kb))
    lower, upper = stable_gain_interval(L, span_db=40.0, points=81)
    assert lower == -math.inf
    assert upper == pytest.approx(20 * math.log10(2 / kb), abs=1e-9)
    g = 10 ** (upper / 20)
    assert L.spectral_radius(g * (1 - NEAR)) < 1.0 < L.spectral_radius(g * (1 + NEAR))


DEMAND = MarginDemand(gain_margin_db=6.0, phase_margin_deg=40.0)


@pytest.mark.parametrize(
    "upper, lower, pm, met",
    [
        (6.0, -6.0, 40.0, True),  # exactly at the demand: met (>=)
        (6.01, -math.inf, 40.1, True),
        (5.99, -math.inf, 40.1, False),
        (6.01, -5.99, 40.1, False),
        (6.01, -6.01, 39.9, False),
        (math.inf, -math.inf, 179.0, True),
    ],
)
def test_a_demand_is_met_at_and_above_it_and_not_below(upper, lower, pm, met):
    assert DEMAND.met_by(stable=True, gain_margin_upper_db=upper, gain_margin_lower_db=lower, phase_margin_deg=pm) is met
    assert DEMAND.met_by(stable=False, gain_margin_upper_db=upper, gain_margin_lower_db=lower, phase_margin_deg=pm) is False


def integrator_loop(g: float, period: float) -> Loop:
    """x' = g u / kb sampled, K = kb: with a delay d the poles solve z^2 + (g (T - d) - 1) z + g d = 0."""
    kb = 2.0
    cp = ContinuousSS(A=[[0.0]], B=[[g / kb]], C=[[-1.0]], D=[[0.0]])
    P = DiscreteSS(A=[[1.0]], B=[[g / kb * period]], C=[[-1.0]], D=[[0.0]], dt=period)
    return Loop(plant=P, controller=DiscreteSS(A=np.zeros((0, 0)), B=np.zeros((0, 1)), C=np.zeros((1, 0)), D=[[kb]],
                                               dt=period), continuous_plant=cp)


def test_the_delay_margin_is_where_the_poles_reach_the_unit_circle():
    # The product of the two roots is g d: they leave the unit circle as a complex pair at d = 1 / g
    # (for g T = 1.5 the undelayed pole is 1 - g T = -0.5, and z = +-1 are never roots).
    g, period = 150.0, 0.01
    L = integrator_loop(g, period)
    d = exact_delay_margin(L)
    assert d == pytest.approx(1.0 / g, rel=1e-8)
    inside = max(abs(np.linalg.eigvals(L.delayed_closed_loop_matrix(d * (1 - NEAR)))))
    outside = max(abs(np.linalg.eigvals(L.delayed_closed_loop_matrix(d * (1 + NEAR)))))
    assert inside < 1.0 < outside
