"""What a reader sees on the reproduction's and the comparison's static figures."""

from __future__ import annotations

import numpy as np
import pytest

from gimbalstab.report import compare_figures, figures
from gimbalstab.sim import SimResult


def _run(seed: int = 0, n: int = 800) -> SimResult:
    rng = np.random.default_rng(seed)
    t = np.arange(n) * 0.0025
    friction = 4.47 * np.sign(np.sin(2 * np.pi * 1.3 * t))
    estimate = friction + 0.4 * rng.standard_normal(n)
    los = 1e-3 * rng.standard_normal(n)
    z = np.zeros(n)
    return SimResult(t, los, z, 0.5 * rng.standard_normal(n), friction, estimate, z, z, 1e-3 * rng.standard_normal(n))


def test_the_bound_of_fig3_is_in_the_legend_not_over_the_trace() -> None:
    fig = figures.los_rate_figure(_run(), bound=5e-3)
    (ax,) = fig.axes
    assert not ax.texts  # a label on the plot sat under the trace's spikes
    assert any("±5 mrad/s" in t.get_text() for t in ax.get_legend().get_texts())


@pytest.mark.parametrize("make", [
    lambda r: figures.comparison_figure(r, _run(1), discard=0.5),
    lambda r: figures.friction_estimate_figure(r),
])
def test_every_panel_of_figs_5_and_6_says_its_time_axis(make) -> None:  # type: ignore[no-untyped-def]
    for ax in make(_run()).axes:
        assert ax.get_xlabel() == "time (s)"


def test_fig6_draws_the_actual_friction_over_the_estimate() -> None:
    top = figures.friction_estimate_figure(_run()).axes[0]
    labels = [line.get_label() for line in top.get_lines()]
    assert labels.index("actual T_f") > labels.index("LQG's estimate")  # drawn later, so on top
    estimate = top.get_lines()[labels.index("LQG's estimate")]
    assert estimate.get_alpha() is not None and estimate.get_alpha() < 0.6


def test_titles_stand_without_the_paper() -> None:
    r = _run()
    for fig in (figures.los_rate_figure(r, bound=5e-3), figures.control_figure(r, saturation=10.0),
                figures.comparison_figure(r, _run(1), discard=0.5), figures.friction_estimate_figure(r)):
        title = fig.axes[0].get_title()
        assert not title.startswith("Fig.") and "(the paper's Fig." in title, title


def test_the_start_up_band_of_the_time_histories_is_explained() -> None:
    fig = compare_figures.time_histories_figure({"LQG": _run(), "PI + notch": _run(1)}, discard=0.5)
    texts = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert any("left out of the rms" in t and "0.5 s" in t for t in texts)


def _diverged(seed: int = 2, at: float = 1.5) -> SimResult:
    """A run whose LOS rate blew up at ``at`` s: NaN from there on, as the simulator leaves it."""
    import dataclasses

    r = _run(seed)
    los = np.where(r.time >= at, np.nan, r.los_rate)
    return dataclasses.replace(r, los_rate=los, diverged_at=at)


def test_a_figures_rms_is_the_metric_of_the_same_run_a_diverged_one_too() -> None:
    """Every figure's rms label is taken over the metrics' window: after the discard, before a divergence."""
    from gimbalstab.analysis import run_metrics

    lqg, none = _run(), _diverged()
    want = {name: run_metrics(r, discard=0.5, saturation=10.0).los_rate_rms * 1e3 for name, r in
            (("LQG", lqg), ("no control", none))}
    assert np.isfinite(want["no control"])
    labels = [line.get_label() for line in figures.comparison_figure(lqg, none, discard=0.5).axes[0].get_lines()]
    assert labels == [f"no control (rms {want['no control']:.3g})", f"LQG (rms {want['LQG']:.3g})"]
    titles = [ax.get_title() for ax in compare_figures.time_histories_figure({"LQG": lqg, "PI + notch": none},
                                                                             discard=0.5).axes[:2]]
    assert titles == [f"LQG: LOS rate rms {want['LQG']:.3f} mrad/s", f"PI + notch: LOS rate rms {want['no control']:.3f} mrad/s"]
