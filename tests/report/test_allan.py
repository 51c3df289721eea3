"""The Allan-deviation figure: a Figure with one log-log line per record plus the slope guides."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from gimbalstab.model.gyro import allan_deviation, angle_random_walk
from gimbalstab.report.allan import allan_figure


def test_allan_figure_plots_each_record_on_log_axes(tmp_path):
    rng = np.random.default_rng(1)
    arw = allan_deviation(angle_random_walk(8192, coefficient=1e-4, period=0.0025, rng=rng), sample_period=0.0025)
    fig = allan_figure({"ARW": arw, "scaled": arw}, scale=2.0)
    assert isinstance(fig, Figure)
    ax = fig.axes[0]
    assert ax.get_xscale() == "log" and ax.get_yscale() == "log"
    lines = ax.get_lines()
    assert len(lines) == 2 + 3  # two records, three reference slopes
    np.testing.assert_array_equal(lines[0].get_xdata(), arw.tau)
    np.testing.assert_allclose(lines[1].get_ydata(), 2.0 * arw.deviation, rtol=1e-15)
    fig.savefig(tmp_path / "allan.png")
    assert (tmp_path / "allan.png").stat().st_size > 0


def test_allan_figure_without_guides():
    ad = allan_deviation(np.random.default_rng(0).standard_normal(1024), sample_period=0.01)
    assert len(allan_figure({"white": ad}, reference_slopes=False).axes[0].get_lines()) == 1
