"""The base gyro and its friction feed-forward (docs/base-sensor.md): the law, the noise, the
residual form, the two simulators' agreement, the off path, and the loop it leaves alone."""

from __future__ import annotations

import dataclasses
import math
import warnings

import numpy as np
import pytest

from gimbalstab.analysis.margins import fixed_gain_loop, loop_margins
from gimbalstab.config import load_scenario
from gimbalstab.controllers import FixedGainController
from gimbalstab.design import design_scenario, lqg_fixed_gain
from gimbalstab.design.fixed_gain import FixedGainForm
from gimbalstab.errors import ConfigError
from gimbalstab.model.basegyro import BaseGyroFeedforward
from gimbalstab.params import Scenario
from gimbalstab.sim import sampled_plant, simulate
from gimbalstab.sim.batch import simulate_batch
from tests._helpers import model_of
from tests.sim.test_delay import delay_aware_form
from tests.sim.test_kernel import assert_close

SIGNALS = ("los_rate", "control", "friction", "friction_estimate", "measurement")


def _scenario(**base_gyro: object) -> Scenario:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the brassboard's near-Nyquist mode
        extra = {k: base_gyro.pop(k) for k in ("sampling", "gyro", "friction") if k in base_gyro}
        return load_scenario(overrides={"base_gyro": {"enabled": True, **base_gyro}, **extra})


def _form(s: Scenario) -> FixedGainForm:
    return lqg_fixed_gain(design_scenario(s), friction_estimate=True)


def _rms(x: np.ndarray, skip: int = 200) -> float:
    return float(np.sqrt(np.mean(x[skip:] ** 2)))


def test_the_feedforward_is_the_smoothed_coulomb_law_at_the_predicted_relative_rate() -> None:
    ff = BaseGyroFeedforward(noise_sd=0.0, coulomb_torque=4.0, smoothing_rate=2e-3, viscous_coefficient=0.5,
                             lead_time=0.005, period=0.0025, scale_factor=8.0, torque_gain=3.8)
    rng = np.random.default_rng(5)
    for cmd, now, before in rng.normal(0.0, [0.02, 0.004, 0.004], size=(200, 3)):
        ahead = now + (0.005 / 0.0025) * (now - before)  # linear extrapolation over the lead time
        rel = cmd / 8.0 - ahead
        expected = 4.0 * np.clip(rel / 2e-3, -1.0, 1.0) + 0.5 * rel
        assert ff.torque(cmd=cmd, reading=now, previous=before) == pytest.approx(expected, rel=1e-12, abs=1e-15)
        # no last reading (the first sample): no extrapolation
        first = 4.0 * np.clip((cmd / 8.0 - now) / 2e-3, -1, 1) + 0.5 * (cmd / 8.0 - now)
        assert ff.torque(cmd=cmd, reading=now, previous=math.nan) == pytest.approx(first, rel=1e-12, abs=1e-15)


def test_the_noise_is_the_los_gyros_psd_through_the_scale_factor() -> None:
    s = _scenario()
    ff = sampled_plant(s).base_gyro
    assert ff is not None
    expected = math.sqrt(5e-7 / 0.0025) / s.gyro.scale_factor  # about 1.6 mrad/s
    assert ff.noise_sd == pytest.approx(expected, rel=1e-14)
    n = 40_000
    sd = float(np.std(ff.noise(n, np.random.default_rng(2))))
    assert abs(sd - expected) < 5 * expected / math.sqrt(2 * n)  # 5 standard errors of a sample sd


def test_the_levels_default_to_the_frictions_and_bad_values_name_their_key() -> None:
    s = _scenario()
    ff = sampled_plant(s).base_gyro
    assert ff is not None and (ff.coulomb_torque, ff.smoothing_rate) == (4.47, 1e-3)
    t = _scenario(coulomb_torque=3.0, friction={"coulomb_torque": 5.0})
    ff2 = sampled_plant(t).base_gyro
    assert ff2 is not None and ff2.coulomb_torque == 3.0 and ff2.smoothing_rate == 1e-3
    assert sampled_plant(_scenario(enabled=False)).base_gyro is None
    for key, value in (("psd", -1.0), ("smoothing_rate", 0.0), ("lead_time", -0.001), ("coulomb_torque", -1.0),
                       ("viscous_coefficient", math.inf)):
        with pytest.raises(ConfigError, match=rf"^base_gyro\.{key}: "):
            _scenario(**{key: value})


def test_with_no_feedforward_level_the_run_is_the_sensorless_run_bit_for_bit() -> None:
    # Its noise comes from a third stream, and u_ff = 0 is today's step: nothing else may move.
    off = _scenario(enabled=False)
    zero = _scenario(coulomb_torque=0.0)
    form = _form(off)
    for engine in ("compiled", "reference"):
        a = simulate(sampled_plant(off), FixedGainController(form, faults=None), duration=1.0,
                     rng=np.random.default_rng(7), engine=engine)  # type: ignore[arg-type]
        b = simulate(sampled_plant(zero), FixedGainController(form, faults=None), duration=1.0,
                     rng=np.random.default_rng(7), engine=engine)  # type: ignore[arg-type]
        for k in (*SIGNALS, "base_rate"):
            np.testing.assert_array_equal(getattr(a, k), getattr(b, k), err_msg=f"{engine} {k}")


@pytest.mark.parametrize(("delay", "transport", "lead"), [(0.0, 0.0, 0.0), (0.0015, 0.0, 0.0015), (0.0025, 0.002, 0.0045)])
def test_the_kernel_and_the_reference_agree_with_the_sensor_on(delay: float, transport: float, lead: float) -> None:
    s = _scenario(lead_time=lead, viscous_coefficient=0.2, sampling={"delay": delay}, gyro={"transport_delay": transport})
    p = sampled_plant(s)
    assert p.base_gyro is not None and p.delay == pytest.approx(delay + transport)
    form = delay_aware_form(s, model_of(s), p.delay)  # as the sensorless delay tests run
    a = simulate(p, FixedGainController(form, faults=None), duration=1.5, rng=np.random.default_rng(4), engine="compiled")
    b = simulate(p, FixedGainController(form, faults=None), duration=1.5, rng=np.random.default_rng(4),
                 engine="reference")
    assert a.diverged_at is None and b.diverged_at is None
    assert_close(a, b, names=tuple(k for k in SIGNALS if k != "friction_estimate"),
                 friction_slope=s.friction.coulomb_torque / s.friction.smoothing_rate)  # 1e-12 of each peak
    off = simulate(sampled_plant(s, base_gyro=False), FixedGainController(form, faults=None), duration=1.5,
                   rng=np.random.default_rng(4))
    assert np.max(np.abs(a.control - off.control)) > 0.1  # the feed-forward did act


def test_the_kernel_and_the_reference_agree_on_the_total_friction_estimate() -> None:
    s = _scenario(lead_time=0.002)
    p = sampled_plant(s)
    a = simulate(p, FixedGainController(_form(s), faults=None), duration=1.5, rng=np.random.default_rng(8), engine="compiled")
    b = simulate(p, FixedGainController(_form(s), faults=None), duration=1.5, rng=np.random.default_rng(8),
                 engine="reference")
    assert_close(a, b, friction_slope=s.friction.coulomb_torque / s.friction.smoothing_rate)


def test_a_batch_run_is_the_single_run() -> None:
    s = _scenario(lead_time=0.001)
    p, form = sampled_plant(s), _form(s)
    batch = simulate_batch([p], [form], duration=1.0, rngs=[np.random.default_rng(k) for k in (1, 2)], discard=0.5,
                           signals=("los_rate", "friction_estimate"))
    for r, seed in enumerate((1, 2)):
        one = simulate(p, FixedGainController(form, faults=None), duration=1.0, rng=np.random.default_rng(seed))
        np.testing.assert_array_equal(batch.signals["los_rate"][r], one.los_rate)
        np.testing.assert_array_equal(batch.signals["friction_estimate"][r], one.friction_estimate)


class _NaiveFeedforward(FixedGainController):
    """The feed-forward with the estimator fed the total u: x_c <- ... + E_c (u - u_lin)."""

    def step(self, z: float, cmd: float, feedforward: float = 0.0) -> float:
        f, e = self.form, np.array([z, cmd])
        u_lin = float(f.C_c @ self.x_c + f.D_c @ e)
        u = min(max(u_lin + feedforward, -f.saturation), f.saturation)
        if f.F_c is not None and f.F_d is not None:
            self.diagnostic = float(f.F_c @ self.x_c + f.F_d @ e)
        self.x_c = f.A_c @ self.x_c + f.B_c @ e + f.E_c * (u - u_lin)
        return u


def test_the_residual_form_beats_an_estimator_that_sees_the_total_control() -> None:
    # The naive LQG estimates the whole friction and cancels it on top of the feed-forward:
    # twice. Measured on the reference loop (the compiled one runs the residual form only).
    s = _scenario()
    p, form = sampled_plant(s), _form(s)
    residual, naive = [], []
    for seed in (11, 12):
        for cls, out in ((FixedGainController, residual), (_NaiveFeedforward, naive)):
            r = simulate(p, cls(form, faults=None), duration=3.0, rng=np.random.default_rng(seed), engine="reference")
            out.append(_rms(r.los_rate) if r.diverged_at is None else math.inf)
    assert max(residual) < 0.7 * min(naive)


class _Recording(FixedGainController):
    """Keeps the feed-forward u_ff,k each step is given."""

    def reset(self) -> None:
        super().reset()
        self.u_ff: list[float] = []

    def step(self, z: float, cmd: float, feedforward: float = 0.0) -> float:
        self.u_ff.append(feedforward)
        return super().step(z, cmd, feedforward)


@pytest.mark.parametrize("delay", [0.0, 0.0025, 0.0015])  # none, one sample, a split (0.6 T)
def test_the_friction_estimate_is_the_total_and_tracks_the_true_friction(delay: float) -> None:
    s = _scenario(sampling={"delay": delay})
    p = sampled_plant(s)
    assert p.base_gyro is not None
    form = _form(s) if delay == 0.0 else delay_aware_form(s, model_of(s), p.delay, friction_estimate=True)
    ctl = _Recording(form, faults=None)
    r = simulate(p, ctl, duration=3.0, rng=np.random.default_rng(3), engine="reference")
    fast = simulate(p, FixedGainController(form, faults=None), duration=3.0, rng=np.random.default_rng(3),
                    engine="compiled")
    assert r.diverged_at is None
    assert_close(fast, r, friction_slope=s.friction.coulomb_torque / s.friction.smoothing_rate)  # estimate included
    err, level = _rms(r.friction_estimate - r.friction), _rms(r.friction)
    assert err < 0.5 * level  # the residual's estimate alone would miss T_ff: an error near the friction's rms
    if delay > 0.0:
        # At t_k this plant still holds u_{k-1} and its T_ff,k-1, but the residual's estimate plus
        # T_ff,k (the freshest prediction of T_f(t_k)) tracks T_f better than plus the held T_ff,k-1:
        # measured 1.08 against 1.67 in-oz at delay T, 0.97 against 1.64 at 0.6 T.
        t_ff = np.asarray(ctl.u_ff) * p.base_gyro.torque_gain
        held = r.friction_estimate - t_ff + np.concatenate([[0.0], t_ff[:-1]])
        assert err < 0.8 * _rms(held - r.friction)


class _Disturbed(FixedGainController):
    """Adds a known input disturbance d_k at the plant input, unseen by the controller."""

    def __init__(self, form: FixedGainForm, d: np.ndarray) -> None:
        super().__init__(form, faults=None)
        self.d, self.k = d, 0

    def reset(self) -> None:
        super().reset()
        self.k = 0

    def step(self, z: float, cmd: float, feedforward: float = 0.0) -> float:
        u = super().step(z, cmd, feedforward) + float(self.d[self.k])
        self.k += 1
        return u


def test_the_loop_from_u_to_z_is_the_same_with_the_feedforward_superposition() -> None:
    # A frictionless truth is linear: the disturbance's response must not depend on u_ff
    # (which reads only the base gyro and the command), as long as u stays unsaturated.
    s = _scenario(coulomb_torque=4.47, viscous_coefficient=0.3)
    form = _form(_scenario(enabled=False))
    d = 0.5 * np.random.default_rng(9).standard_normal(800)
    runs = {}
    for ff in (True, False):
        p = sampled_plant(s, friction=False, base_gyro=ff)
        for name, dist in (("d", d), ("0", np.zeros(800))):
            r = simulate(p, _Disturbed(form, dist), duration=2.0, rng=np.random.default_rng(6), engine="reference")
            assert np.max(np.abs(r.control)) < 0.9 * form.saturation  # unsaturated
            runs[ff, name] = r
    assert np.max(np.abs(runs[True, "d"].control - runs[False, "d"].control)) > 0.5  # the feed-forward acts
    for k in ("los_rate", "measurement", "control"):
        with_ff = getattr(runs[True, "d"], k) - getattr(runs[True, "0"], k)
        without = getattr(runs[False, "d"], k) - getattr(runs[False, "0"], k)
        scale = np.max(np.abs(without))
        assert scale > 0 and np.max(np.abs(with_ff - without)) < 1e-10 * max(scale, 1.0), k


def test_the_margins_do_not_see_the_sensor() -> None:
    off, on = _scenario(enabled=False), _scenario()
    form = _form(off)
    a = loop_margins(fixed_gain_loop(off, form, delay=off.loop_delay)).to_dict()
    b = loop_margins(fixed_gain_loop(on, form, delay=on.loop_delay)).to_dict()
    assert repr(a) == repr(b)  # the same numbers (NaN included)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        assert dataclasses.replace(on, base_gyro=off.base_gyro) == off


def test_the_tradeoffs_screening_is_the_same_with_the_sensor() -> None:
    # The LQG family's objective at a few points: the same forms and margins, a different (training) rms.
    from gimbalstab.tuning.lqg_space import LQGObjective, LQGSearchBox
    from gimbalstab.tuning.multistart import space_filling

    box = LQGSearchBox()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        off, on = (LQGObjective(_scenario(enabled=e), box, training_seed=1, duration=1.0, gain_span_db=16.0)
                   for e in (False, True))
    designed = 0
    for x in space_filling(box.lower, box.upper, n=4, seed=1):
        a, b = off.screen(x), on.screen(x)
        assert (a.form is None) == (b.form is None)
        if a.form is not None and b.form is not None:
            designed += 1
            np.testing.assert_array_equal(a.form.C_c, b.form.C_c)
            assert repr(a.margins) == repr(b.margins)
    assert designed > 0
