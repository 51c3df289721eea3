"""Loops with a delay beyond one sample (a transport delay of the measurement): the analysis sees all of it."""

from __future__ import annotations

import numpy as np
import pytest

from gimbalstab.analysis.loop import continuous_plant_model, delayed_plant_model, fixed_gain_loop
from gimbalstab.analysis.margins import loop_margins
from gimbalstab.design import design_scenario
from tests._helpers import error_lines, load, run_cli as run

FREQ = np.array([0.5, 5.0, 50.0, 120.0, 166.0, 190.0])  # Hz, below the 200 Hz Nyquist


@pytest.mark.parametrize(("lag", "rest"), [(1, 0.0), (2, 0.0), (1, 0.0007), (3, 0.0019)])
def test_whole_samples_of_delay_multiply_the_response_by_z_to_the_minus_lag(lag: int, rest: float) -> None:
    s = load()
    T = s.sampling.period
    cp = continuous_plant_model(s)
    long = delayed_plant_model(cp, period=T, delay=lag * T + rest)
    short = delayed_plant_model(cp, period=T, delay=rest)
    z = np.exp(2j * np.pi * FREQ * T)
    np.testing.assert_allclose(long.response_at(z)[:, 0, 0], short.response_at(z)[:, 0, 0] * z**-lag, rtol=1e-9)


def test_margins_count_the_transport_delay() -> None:
    """The loop delay is the computation delay plus the transport delay, and margins are taken there."""
    s = load({"sampling": {"delay": 0.001}, "gyro": {"transport_delay": 0.004}})
    assert s.loop_delay == pytest.approx(0.005)
    form = design_scenario(s, delay_aware=True).controller()
    at_loop = loop_margins(fixed_gain_loop(s, form, delay=s.loop_delay))
    at_computation = loop_margins(fixed_gain_loop(s, form, delay=s.sampling.delay))
    assert at_loop.stable
    # The same controller with 4 ms less delay than it was designed for is another loop.
    assert abs(at_loop.phase_margin_deg - at_computation.phase_margin_deg) > 1.0
    # The delay margin on top of 5 ms, checked against the loop's eigenvalues just inside and outside it.
    dm = at_loop.delay_margin_s
    loop = fixed_gain_loop(s, form, delay=s.loop_delay)
    inside = max(abs(np.linalg.eigvals(loop.delayed_closed_loop_matrix(0.97 * dm))))
    outside = max(abs(np.linalg.eigvals(loop.delayed_closed_loop_matrix(1.03 * dm))))
    assert inside < 1.0 < outside


def test_design_prints_the_margins_at_the_loop_delay(tmp_path, capsys) -> None:
    config = tmp_path / "late.toml"
    config.write_text("[sampling]\ndelay = 0.001\n[gyro]\ntransport_delay = 0.004\n", encoding="utf-8")
    code, out, err = run(["design", "--config", str(config), "--delay-aware"], capsys)
    assert code == 0, error_lines(err)
    s = load({"sampling": {"delay": 0.001}, "gyro": {"transport_delay": 0.004}})
    m = loop_margins(fixed_gain_loop(s, design_scenario(s, delay_aware=True).controller(), delay=s.loop_delay))
    assert f"{m.phase_margin_deg:.1f} deg" in out, out
