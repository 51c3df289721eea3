"""The innovation monitor: its variance is the design's, its gate has the stated false-alarm
rate on the design's own model, it counts and re-initialises as documented, and it stays
silent on the nominal brassboard run while it sees a gyro dropout."""

from __future__ import annotations

import control
import numpy as np
import pytest
from scipy.stats import chi2

from gimbalstab.config import load_scenario
from gimbalstab.controllers import FAULT_INNOVATION, FixedGainController, InnovationMonitor, MonitorState, lqg_innovation_monitor
from gimbalstab.design import LQGDesign, design_scenario, lqg_fixed_gain
from gimbalstab.errors import ConfigError
from gimbalstab.params import Scenario
from gimbalstab.params_library import MonitorParams
from gimbalstab.sim import sampled_plant, simulate
from tests.conftest import quiet_scenario


def test_the_variance_is_the_innovation_covariance_of_python_controls_filter(design: LQGDesign, scenario: Scenario) -> None:
    p = design.plant
    q = scenario.estimator.process_noise_psd / p.period
    _, P, _ = control.dlqe(p.Ad, (p.Dd * np.sqrt(q))[:, None], p.C[None, :], np.eye(1), np.array([[p.Rd]]))
    S = float(p.C @ np.asarray(P) @ p.C + p.Rd)  # C P C' + R_d with P the prior covariance
    monitor = lqg_innovation_monitor(design, scenario.monitor)
    assert monitor.variance == pytest.approx(S, rel=1e-8)
    assert monitor.weight == pytest.approx(1.0 / (scenario.monitor.variance_margin * S), rel=1e-8)
    assert monitor.threshold == pytest.approx(chi2.isf(scenario.monitor.false_alarm, scenario.monitor.window), rel=1e-12)


def _on_the_design_model(design: LQGDesign, settings: MonitorParams, n: int, seed: int) -> tuple[FixedGainController, np.ndarray]:
    """Run the LQG's fixed-gain form with a monitor against the linear model it was designed on.

    The plant's initial state is drawn from N(0, P) while the filter starts at x_bar = 0, so the
    innovations are stationary from the first sample: white, of variance C P C' + R_d. Returns
    the controller and the gate statistic q_k of every sample. The model's friction is a random
    walk that the saturated control cannot hold, so z leaves any ADC span: no input limits here.
    """
    p, rng = design.plant, np.random.default_rng(seed)
    ctrl = FixedGainController(lqg_fixed_gain(design), faults=None, monitor=lqg_innovation_monitor(design, settings))
    assert ctrl.monitor_state is not None
    vals, vecs = np.linalg.eigh(design.P)
    x = vecs @ (np.sqrt(np.clip(vals, 0.0, None)) * rng.standard_normal(len(vals)))
    vals, vecs = np.linalg.eigh(p.Qd)
    Q_half = vecs * np.sqrt(np.clip(vals, 0.0, None))
    stats = np.empty(n)
    for k in range(n):
        z = float(p.C @ x + np.sqrt(p.Rd) * rng.standard_normal())
        u = ctrl.step(z, 0.0)
        stats[k] = ctrl.monitor_state.statistic
        x = p.Ad @ x + p.B0 * u + Q_half @ rng.standard_normal(len(x))
    return ctrl, stats


def test_the_gate_fires_at_its_false_alarm_rate_on_the_design_model(design: LQGDesign) -> None:
    # W = 1: d_k = nu_k^2 / S are independent chi-square(1) draws, so the violations are binomial.
    n, alpha = 20000, 0.05
    settings = MonitorParams(window=1, false_alarm=alpha, variance_margin=1.0, reset_after=10**9)
    ctrl, _ = _on_the_design_model(design, settings, n, seed=4)
    assert ctrl.monitor_state is not None
    se = np.sqrt(n * alpha * (1 - alpha))
    assert abs(ctrl.monitor_state.n_violations - n * alpha) < 5 * se
    assert ctrl.monitor_state.n_reinits == 0 and ctrl.fault == FAULT_INNOVATION


def test_the_window_sum_has_the_chi_square_mean_on_the_design_model(design: LQGDesign) -> None:
    # q_k over W = 10 white normalized innovations has mean W; batch means over 56 disjoint
    # stretches of 142 samples (after the window first fills) give the standard error.
    settings = MonitorParams(window=10, false_alarm=1e-12, variance_margin=1.0, reset_after=10**9)
    _, stats = _on_the_design_model(design, settings, 8000, seed=5)
    means = stats[-56 * 142:].reshape(56, 142).mean(axis=1)
    assert abs(means.mean() - 10.0) < 5 * means.std(ddof=1) / np.sqrt(len(means))


def _synthetic(window: int, threshold: float, reset_after: int) -> InnovationMonitor:
    # false_alarm only labels the gate here: the threshold is set directly
    return InnovationMonitor(
        H_c=np.zeros(1), H_d=np.array([1.0, 0.0]), variance=1.0, weight=1.0, window=window,
        false_alarm=1e-6, threshold=threshold, reset_after=reset_after, estimator_order=1,
    )


def test_violations_are_counted_and_every_tenth_in_a_row_reinitialises() -> None:
    # 100 small innovations (d = 0.25), 30 large (d = 100 > 9 on its own), then small again.
    # Window 4: samples 100..109 violate, the 10th re-initialises and clears the window, and
    # so on: 3 re-initialisations at 109, 119, 129; after the last the window holds nothing
    # large, so 130 onwards pass. Without the clearing, 130..132 would still violate.
    watch = MonitorState(_synthetic(window=4, threshold=9.0, reset_after=10))
    flags, reinits = [], []
    for k in range(160):
        flags.append(watch.observe(10.0 if 100 <= k < 130 else 0.5))
        reinits.append(watch.reinit_due())
    assert np.nonzero(flags)[0].tolist() == list(range(100, 130))
    assert np.nonzero(reinits)[0].tolist() == [109, 119, 129]
    assert watch.n_violations == 30 and watch.n_reinits == 3
    assert watch.statistic == pytest.approx(4 * 0.25)  # the window of small innovations, full again


def test_a_nan_statistic_is_a_violation() -> None:
    watch = MonitorState(_synthetic(window=3, threshold=9.0, reset_after=100))
    assert watch.observe(float("nan")) and watch.observe(0.0) and watch.observe(0.0)
    assert not watch.observe(0.0)  # the NaN has left the window


def test_a_reinitialisation_zeroes_the_estimator_and_keeps_the_applied_control() -> None:
    s = quiet_scenario(sampling={"delay": 0.00125})  # delayed: x_c = [x_bar, u_{k-1}]
    d = design_scenario(s, delay_aware=True)
    n = d.plant.Ad.shape[0]
    settings = MonitorParams(window=1, false_alarm=1e-6, variance_margin=1.0, reset_after=3)
    ctrl = FixedGainController(lqg_fixed_gain(d), monitor=lqg_innovation_monitor(d, settings))
    assert ctrl.x_c.shape == (n + 1,)
    for _ in range(50):
        ctrl.step(0.0, 0.0)
    us = [ctrl.step(5.0, 0.0) for _ in range(3)]  # |nu| = 5 V, far beyond 4.9 sqrt(S) = 0.23 V
    assert ctrl.monitor_state is not None and ctrl.monitor_state.n_reinits == 1
    assert np.all(ctrl.x_c[:n] == 0.0)
    # u_{k-1}, which was applied, is kept: u_lin + (u - u_lin), to rounding
    assert us[-1] != 0.0 and ctrl.x_c[n] == pytest.approx(us[-1], rel=1e-12)
    assert ctrl.fault == FAULT_INNOVATION and ctrl.n_faults == 0  # no sample was rejected
    ctrl.reset()
    assert ctrl.fault == 0 and ctrl.monitor_state.n_reinits == 1 and ctrl.monitor_state.statistic == 0.0


def _closed_loop(scenario: Scenario, *, seed: int, dropout_at: int | None = None) -> tuple[FixedGainController, np.ndarray]:
    d = design_scenario(scenario)
    ctrl = FixedGainController(lqg_fixed_gain(d), monitor=lqg_innovation_monitor(d, scenario.monitor))
    reinit_samples: list[int] = []

    class Gyro:  # the controller behind a gyro that reads 0 V from ``dropout_at`` on
        period = ctrl.period
        k = 0

        def reset(self) -> None:
            ctrl.reset()

        def step(self, z: float, cmd: float) -> float:
            if dropout_at is not None and self.k >= dropout_at:
                z = 0.0
            before = ctrl.monitor_state.n_reinits  # type: ignore[union-attr]
            u = ctrl.step(z, cmd)
            if ctrl.monitor_state.n_reinits > before:  # type: ignore[union-attr]
                reinit_samples.append(self.k)
            self.k += 1
            return u

    simulate(sampled_plant(scenario), Gyro(), duration=3.0, rng=np.random.default_rng(seed), engine="reference")
    return ctrl, np.array(reinit_samples)


def test_the_nominal_brassboard_run_raises_no_innovation_fault(brassboard: Scenario) -> None:
    # docs/testing.md: no violation in 16 seeds x 20 s; the peak statistic stayed below 0.4 of the gate.
    ctrl, _ = _closed_loop(brassboard, seed=21)
    assert ctrl.monitor_state is not None and ctrl.monitor_state.n_violations == 0 and ctrl.fault == 0


def test_a_gyro_dropout_is_seen_and_reinitialises_the_estimator(brassboard: Scenario) -> None:
    # With z = 0 V the filter's prediction drifts from the measurement until the gate passes;
    # the run of violations then re-initialises it, within a second of the dropout.
    start = 400  # 1 s
    ctrl, reinits = _closed_loop(brassboard, seed=21, dropout_at=start)
    assert ctrl.fault & FAULT_INNOVATION
    assert ctrl.monitor_state is not None and ctrl.monitor_state.n_violations >= brassboard.monitor.reset_after
    assert len(reinits) >= 1 and reinits[0] - start < 400


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("window = 0", "monitor.window: must be a whole number of samples in [1, 1000], found 0"),
        ("window = 1001", "monitor.window: must be a whole number of samples in [1, 1000], found 1001"),
        ("reset_after = 0", "monitor.reset_after: must be a whole number of samples in [1, 1000000000], found 0"),
        ("false_alarm = 0.5", "monitor.false_alarm: must be a probability in (0, 0.5), found 0.5"),
        ("false_alarm = nan", "monitor.false_alarm: must be a probability in (0, 0.5), found nan"),
        ("variance_margin = 0.5", "monitor.variance_margin: must be a finite number >= 1, found 0.5"),
        ("gate = 3.0", "monitor.gate: unknown key"),
    ],
)
def test_bad_monitor_keys_are_named(tmp_path, text: str, message: str) -> None:
    path = tmp_path / "c.toml"
    path.write_text(f"[monitor]\n{text}\n", encoding="utf-8")
    with pytest.raises(ConfigError) as info:
        load_scenario(path)
    assert str(info.value) == message


def test_a_monitor_that_does_not_fit_the_form_is_refused(design: LQGDesign, scenario: Scenario) -> None:
    monitor = lqg_innovation_monitor(design, scenario.monitor)
    form = quiet_scenario(gimbal={"modes": []})
    with pytest.raises(ConfigError, match=r"^monitor\.H_c: has 6 entries, the controller 4 states$"):
        FixedGainController(lqg_fixed_gain(design_scenario(form)), monitor=monitor)


@pytest.mark.parametrize("nu, violates", [(3.0 * (1 - 1e-9), False), (3.0, False), (3.0 * (1 + 1e-9), True)])
def test_the_gate_passes_a_statistic_at_it_and_fires_just_above(nu: float, violates: bool) -> None:
    # One-sample window of unit weight: q = nu^2 against the gate 9; the gate is q <= threshold.
    watch = MonitorState(_synthetic(window=1, threshold=9.0, reset_after=1))
    assert watch.observe(nu) is violates
    assert watch.reinit_due() is violates  # reset_after = 1: the first violation re-initialises


def _monitor(**change) -> InnovationMonitor:
    base = dict(H_c=[0.0, 2.0], H_d=[1, -10], variance=1.0, weight=1.0, window=4, false_alarm=1e-6, threshold=9.0,
                reset_after=10, estimator_order=1)
    return InnovationMonitor(**{**base, **change})


@pytest.mark.parametrize(("name", "bad", "message"), [
    ("variance", 0.0, "must be a finite number > 0"), ("variance", float("nan"), "must be a finite number > 0"),
    ("weight", -1.0, "must be a finite number > 0"), ("threshold", float("inf"), "must be a finite number > 0"),
    ("threshold", 0.0, "must be a finite number > 0"),
    ("false_alarm", 0.0, "must be a probability in (0, 0.5)"), ("false_alarm", 0.5, "must be a probability in (0, 0.5)"),
    ("window", 0, "must be a whole number of samples in [1, 1000]"),
    ("window", 1001, "must be a whole number of samples in [1, 1000]"),
    ("reset_after", 0, "must be a whole number of samples in [1, 1000000000]"),
    ("H_c", [0.0, float("nan")], "must hold finite numbers only"),
    ("H_d", [float("inf"), 0.0], "must hold finite numbers only"),
])
def test_a_monitor_out_of_range_is_refused_naming_the_field(name, bad, message) -> None:
    with pytest.raises(ConfigError) as caught:
        _monitor(**{name: bad})
    assert caught.value.key in (name, "H_c, H_d") and caught.value.message.startswith(message)


def test_a_monitor_at_its_bounds_is_accepted_and_holds_real_read_only_rows() -> None:
    m = _monitor(window=1000, reset_after=1, false_alarm=0.4999, threshold=1e-300)
    assert m.H_d.dtype == float and m.H_d.tolist() == [1.0, -10.0] and not m.H_c.flags.writeable
    _monitor(window=1)
