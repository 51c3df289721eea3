"""The reference loop (``simulate(..., engine="reference")``) on the paths its other tests leave
unpinned: its argument checks, the controller a base gyro's feed-forward runs, the random streams
it takes from ``rng``, the shape of its substep record, its progress calls and its truth schedule.

The oracles: the compiled kernel on the same inputs (which the reference must equal to rounding),
the documented behaviour (docs in :mod:`gimbalstab.sim.loop`), and runs that must be the same run.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from gimbalstab.controllers import FixedGainController, NoControl, PaperLQG, fixed_gain_form_of
from gimbalstab.design import LQGDesign, design_scenario
from gimbalstab.errors import SimulationError
from gimbalstab.model.faults import Fault
from gimbalstab.params import Scenario
from gimbalstab.sim import Command, SampledPlant, SimResult, sampled_plant, simulate
from tests._helpers import load
from tests.sim.test_kernel import SIGNALS, SLOPE, assert_close, both, friction_slope

T = 0.0025  # s, the brassboard's sample period


class _Custom:
    """A controller the kernel cannot run: no fixed-gain form (u = 0.1 z)."""

    def __init__(self, period: float = T) -> None:
        self.period = period

    def reset(self) -> None:
        pass

    def step(self, z: float, cmd: float) -> float:
        return 0.1 * z


def _quiet(substeps: int = 2) -> SampledPlant:
    """The brassboard with every disturbance off and few substeps: a cheap plant for the bookkeeping tests."""
    return sampled_plant(load({"sampling": {"substeps": substeps}}), friction=False, base_motion=False,
                         gyro_noise=False)


def _base_gyro_scenario(**extra: object) -> Scenario:
    return load({"base_gyro": {"enabled": True}, **extra})


# --- argument checks -------------------------------------------------------------------------------


def test_a_zero_duration_raises_on_the_reference_engine_too() -> None:
    plant = _quiet()
    with pytest.raises(SimulationError, match=r"^duration must be > 0 s, found 0\.0$"):
        simulate(plant, _Custom(), duration=0.0, rng=np.random.default_rng(0), engine="reference")


def test_the_period_check_allows_rounding_and_nothing_more() -> None:
    # 1e-12 relative is the documented slack; a period 1e-9 or 100 % off is another controller.
    plant = _quiet()
    for period in (T * (1 + 1e-9), T * (1 - 1e-9), 2 * T, math.nan):  # only NoControl() may have no period
        with pytest.raises(SimulationError, match=r"^controller period .* differs from the plant's sample period"):
            simulate(plant, _Custom(period), duration=0.01, rng=np.random.default_rng(0), engine="reference")
    r = simulate(plant, _Custom(T * (1 + 1e-14)), duration=0.01, rng=np.random.default_rng(0), engine="reference")
    assert r.time.shape == (4,)


def test_no_control_without_a_period_runs_at_the_plants() -> None:
    s = load({})
    plant = sampled_plant(s, gyro_noise=False)
    cmd = Command.rate_step(0.05, scale_factor=s.gyro.scale_factor, start=0.01)
    assert math.isnan(NoControl().period)
    for engine in ("reference", "auto"):
        a = simulate(plant, NoControl(), duration=0.05, rng=np.random.default_rng(1), command=cmd, engine=engine)  # type: ignore[arg-type]
        b = simulate(plant, NoControl(period=plant.period), duration=0.05, rng=np.random.default_rng(1), command=cmd,
                     engine=engine)  # type: ignore[arg-type]
        assert a.meta == b.meta and a.meta["period"] == plant.period
        for name in SIGNALS:
            np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=f"{engine} {name}")
        np.testing.assert_array_equal(a.control, np.zeros(20))


def test_the_engine_errors_name_what_the_compiled_engine_cannot_run() -> None:
    plant = _quiet()
    with pytest.raises(SimulationError, match=r"^the compiled engine runs no faults and no truth schedule; use engine='reference'$"):
        simulate(plant, NoControl(), duration=0.01, rng=np.random.default_rng(0), engine="compiled",
                 faults=(Fault(kind="nan", start=0.0, end=0.005),))
    fric = sampled_plant(load({}))
    with pytest.raises(SimulationError, match=rf"found _Custom with {type(fric.friction).__name__}$"):
        simulate(fric, _Custom(), duration=0.01, rng=np.random.default_rng(0), engine="compiled")


# --- the base gyro's feed-forward controller --------------------------------------------------------


def test_a_base_gyro_runs_any_fixed_gain_controller_as_its_bare_form() -> None:
    # PaperLQG is not a FixedGainController: the reference loop runs its fixed-gain form with no fault
    # policy, as the kernel does. The 0.2 rad/s step drives |z| to about 17 V, past the default
    # policy's 10 V span, so a policy would reject those samples and the engines would part.
    s = _base_gyro_scenario()
    plant, design = sampled_plant(s), design_scenario(load({}))
    cmd = Command.rate_step(0.2, scale_factor=s.gyro.scale_factor, start=0.01)
    kw = dict(duration=0.2, command=cmd)
    fast = simulate(plant, PaperLQG(design), engine="compiled", rng=np.random.default_rng(2), **kw)  # type: ignore[arg-type]
    ref = simulate(plant, PaperLQG(design), engine="reference", rng=np.random.default_rng(2), **kw)  # type: ignore[arg-type]
    assert np.max(np.abs(ref.measurement)) > 10.0
    assert ref.diverged_at is None
    assert_close(fast, ref, friction_slope=SLOPE)
    # and the feed-forward acted: without the base gyro the controls differ
    off = simulate(sampled_plant(s, base_gyro=False), PaperLQG(design), engine="reference",
                   rng=np.random.default_rng(2), **kw)  # type: ignore[arg-type]
    assert np.max(np.abs(off.control - ref.control)) > 0.1


def test_a_base_gyro_refuses_a_controller_without_a_fixed_gain_form() -> None:
    plant = sampled_plant(_base_gyro_scenario())
    assert fixed_gain_form_of(_Custom()) is None
    with pytest.raises(SimulationError, match=r"^a base gyro's feed-forward runs with a fixed-gain controller, found _Custom$"):
        simulate(plant, _Custom(), duration=0.01, rng=np.random.default_rng(0), engine="reference")


# --- the random streams ----------------------------------------------------------------------------


@pytest.mark.parametrize("base_gyro", [False, True])
def test_a_run_takes_the_documented_child_streams_on_either_engine(base_gyro: bool) -> None:
    # docs: base motion and gyro noise draw from two children of rng (a base gyro's noise from a third).
    # A root reused for the next run must then hand it the same streams whichever engine ran first.
    plant = sampled_plant(_base_gyro_scenario() if base_gyro else load({}))
    assert (plant.base_gyro is not None) == base_gyro
    nexts = {}
    for engine in ("reference", "compiled"):
        rng = np.random.default_rng(9)
        simulate(plant, NoControl(), duration=0.01, rng=rng, engine=engine)  # type: ignore[arg-type]
        assert rng.bit_generator.seed_seq.n_children_spawned == (3 if base_gyro else 2), engine
        nexts[engine] = simulate(plant, NoControl(), duration=0.05, rng=rng, engine="compiled")
    np.testing.assert_array_equal(nexts["reference"].base_rate, nexts["compiled"].base_rate)
    np.testing.assert_array_equal(nexts["reference"].measurement, nexts["compiled"].measurement)


# --- the substep record ----------------------------------------------------------------------------


def test_the_substep_record_is_empty_unless_asked_for_and_its_rates_need_friction() -> None:
    m, n = 4, 20
    with_friction = sampled_plant(load({"sampling": {"substeps": m}}))
    frictionless = sampled_plant(load({"sampling": {"substeps": m}}), friction=False)
    names = ("substep_time", "substep_los_rate", "substep_relative_rate", "substep_friction")
    for plant, record, want in [
        (with_friction, False, (0, 0, 0, 0)),
        (frictionless, False, (0, 0, 0, 0)),
        (frictionless, True, (n * m, n * m, 0, 0)),  # no friction: no relative rate or torque to keep
        (with_friction, True, (n * m, n * m, n * m, n * m)),
    ]:
        runs = [simulate(plant, NoControl(), duration=n * T, rng=np.random.default_rng(4), engine=e,  # type: ignore[arg-type]
                         record_substeps=record) for e in ("reference", "compiled")]
        for r in runs:
            assert tuple(getattr(r, k).shape[0] for k in names) == want, (plant.friction, record)
        ref, fast = runs
        if record:
            np.testing.assert_allclose(ref.substep_time, np.arange(n * m) * (T / m), rtol=1e-15, atol=0.0)
            np.testing.assert_array_equal(ref.substep_los_rate[::m], ref.los_rate)  # x1 at each sample
            kept = tuple(k for k in names[1:] if getattr(ref, k).size)
            assert_close(fast, ref, names=kept, friction_slope=SLOPE)


# --- progress ---------------------------------------------------------------------------------------


@pytest.mark.parametrize(("samples", "tick"), [(40, 1), (301, 3)])
def test_progress_is_called_as_the_compiled_engine_calls_it(samples: int, tick: int) -> None:
    # at most about a hundred calls, every max(1, N // 100) samples: each sample at N = 40,
    # every third one at N = 301 (3/301 ... 300/301), the same fractions on both engines
    plant = _quiet()
    calls: dict[str, list[float]] = {}
    for engine in ("reference", "compiled"):
        got: list[float] = []
        simulate(plant, NoControl(), duration=samples * T, rng=np.random.default_rng(0), engine=engine,  # type: ignore[arg-type]
                 progress=got.append)
        calls[engine] = got
    assert calls["reference"] == calls["compiled"]
    np.testing.assert_allclose(calls["reference"], np.arange(tick, samples + 1, tick) / samples, rtol=1e-15, atol=0.0)


# --- the truth schedule -----------------------------------------------------------------------------

# An electrical pole (Gamma_amp), a split substep (0.4 T) and Karnopp's stick torque (which uses the
# truth's Phi, Gamma and drive weights): every plant field the schedule swaps in is read.
_TRUTH = {"actuator": {"electrical_pole_hz": 300.0}, "sampling": {"delay": 0.001},
          "friction": {"law": "karnopp", "relative_rate": "bearing"}}


@pytest.fixture(scope="module")
def truth_case() -> tuple[Scenario, LQGDesign]:
    s = load(_TRUTH)
    return s, design_scenario(load({}))


def _sticking(s: Scenario) -> SampledPlant:
    """The plant with no base motion: at rest the bearing sticks, and the stick torque follows the control."""
    return sampled_plant(s, base_motion=False)


@pytest.mark.parametrize("delay", [0.0, 0.001])
def test_an_equal_truth_from_a_later_sample_changes_nothing(truth_case: tuple[Scenario, LQGDesign],
                                                            delay: float) -> None:
    _, design = truth_case
    s = load({**_TRUTH, "sampling": {"delay": delay}})
    plant, again = _sticking(s), _sticking(s)
    assert again.Phi is not plant.Phi and (plant.split is None) == (delay == 0.0) and plant.has_electrical_pole
    assert plant.friction is not None and plant.friction.needs_external_torque
    k0 = 30
    plain = simulate(plant, PaperLQG(design), duration=0.2, rng=np.random.default_rng(3), engine="reference")
    swapped = simulate(plant, PaperLQG(design), duration=0.2, rng=np.random.default_rng(3), engine="reference",
                       truth_at=lambda k: plant if k < k0 else again)
    assert plain.diverged_at is None and np.max(np.abs(plain.control[k0:])) > 0.0
    assert np.max(np.abs(plain.friction[k0:])) > 0.0  # the stick torque, which reads the drive weights
    for name in ("los_rate", "control", "friction", "measurement"):
        np.testing.assert_array_equal(getattr(swapped, name), getattr(plain, name), err_msg=name)


@pytest.mark.parametrize("switch", [0, 16])
def test_the_stick_torque_sees_the_control_the_plant_holds(switch: int) -> None:
    # Karnopp's stick torque at a delay on a substep boundary (no split): u_k from substep `switch`
    # on, u_{k-1} before. The bearing sticks (no base motion), so the friction is that torque.
    s = load({"friction": {"law": "karnopp", "relative_rate": "bearing"},
              "sampling": {"delay": switch * T / 64}})
    plant = _sticking(s)
    assert plant.split is None and plant.switch_substep == switch
    fast, ref = both(plant, PaperLQG(design_scenario(load({}))), duration=0.1, record_substeps=True)
    assert np.max(np.abs(ref.friction)) > 0.0 and np.max(np.abs(ref.control)) > 0.0
    assert_close(fast, ref, names=(*SIGNALS, "substep_friction"), friction_slope=friction_slope(plant))


@pytest.mark.parametrize("relative_rate", ["los", "bearing"])
@pytest.mark.parametrize("delay", [0.0, 0.001])
def test_a_truth_schedule_runs_each_sample_on_its_truth(truth_case: tuple[Scenario, LQGDesign], delay: float,
                                                        relative_rate: str) -> None:
    # A truth with the 166 Hz mode at 120 Hz (same gains and disturbances): scheduled from sample 0
    # it is the plain run on that truth; scheduled from sample k0 it is the plain run up to there.
    # The bearing's relative rate is read through a row that depends on the modes: the truth's row
    # must be used with the truth's state (the loop once kept the plant's).
    _, design = truth_case
    same = {"actuator": _TRUTH["actuator"], "sampling": {"delay": delay}, "friction": {"relative_rate": relative_rate}}
    mode = dataclasses.replace(load({}).gimbal.modes[0], frequency_hz=120.0)
    plant, truth = sampled_plant(load(same)), sampled_plant(load({**same, "gimbal": {"modes": [dataclasses.asdict(mode)]}}))
    assert (plant.split is None) == (delay == 0.0) and plant.torque_gain == truth.torque_gain
    assert np.array_equal(plant.relative_rate, truth.relative_rate) is (relative_rate == "los")
    assert not np.allclose(plant.Phi, truth.Phi)

    def run(p: SampledPlant, schedule=None) -> SimResult:  # type: ignore[no-untyped-def]
        return simulate(p, PaperLQG(design), duration=0.5, rng=np.random.default_rng(6), engine="reference",
                        truth_at=schedule)

    on_truth = run(truth)
    assert_close(run(plant, lambda k: truth), on_truth, names=("los_rate", "control", "friction", "measurement"),
                 friction_slope=friction_slope(truth))
    k0 = 30
    late = run(plant, lambda k: plant if k < k0 else truth)
    plain = run(plant)
    # x_k is the state at t_k: the switch at sample k0 first shows in x_{k0 + 1}
    np.testing.assert_array_equal(late.los_rate[: k0 + 1], plain.los_rate[: k0 + 1])
    assert np.max(np.abs(late.los_rate[k0 + 1:] - plain.los_rate[k0 + 1:])) > 1e-3 * np.max(np.abs(plain.los_rate))


# --- divergence -------------------------------------------------------------------------------------


def test_a_divergent_loop_stops_at_the_sample_the_hand_recursion_leaves_the_rate_bound() -> None:
    # A frictionless, noiseless plant under u = g z with g = 20 (20 times a stable gain) and no real
    # saturation: a linear loop whose sampled recursion x_{k+1} = A x_k + B b u_k (A = Phi^m,
    # B = sum_j Phi^(m-1-j) Gamma) grows by a factor a sample until |x1| passes DIVERGENCE_RATE.
    from gimbalstab.design.fixed_gain import FixedGainForm
    from gimbalstab.sim.loop import DIVERGENCE_RATE

    plant = _quiet(4)
    g, cmd = 20.0, Command(amplitude=0.01)
    form = FixedGainForm(A_c=np.zeros((1, 1)), B_c=np.zeros((1, 2)), C_c=np.zeros(1), D_c=np.array([g, 0.0]),
                         E_c=np.zeros(1), saturation=1e12, period=T)
    A, B = np.eye(5), np.zeros(5)
    for _ in range(plant.substeps):
        A, B = plant.Phi @ A, plant.Phi @ B + plant.Gamma
    x, hand = np.zeros(5), []
    while abs(x[0]) < DIVERGENCE_RATE:
        hand.append(x[0])
        u = g * plant.error_gain * (cmd.amplitude - plant.scale_factor * x[plant.gyro_rate])
        x = A @ x + B * (plant.torque_gain * u)
    n = len(hand)  # x_n is the first state past the bound: samples 0 .. n-1 are recorded
    assert 5 < n < 100 and abs(x[0]) > 1.1 * DIVERGENCE_RATE and abs(hand[-1]) < 0.9 * DIVERGENCE_RATE
    runs = [simulate(plant, FixedGainController(form, faults=None), duration=0.5, rng=np.random.default_rng(0),
                     command=cmd, engine=e, record_substeps=True) for e in ("reference", "compiled")]  # type: ignore[arg-type]
    ref, fast = runs
    assert ref.diverged_at == pytest.approx(n * T, rel=1e-12)
    assert ref.time.shape == (200,) and ref.meta["duration"] == pytest.approx(0.5, rel=1e-12)
    np.testing.assert_allclose(ref.los_rate[:n], hand, rtol=0.0, atol=1e-9 * max(abs(h) for h in hand))
    for name in ("los_rate", "control", "measurement", "friction"):
        x = getattr(ref, name)
        assert np.all(np.isfinite(x[:n])) and np.all(np.isnan(x[n:])), name
    m = plant.substeps
    assert np.all(np.isfinite(ref.substep_los_rate[: n * m])) and np.all(np.isnan(ref.substep_los_rate[n * m:]))
    assert np.all(np.isnan(ref.friction_estimate)) and np.all(np.isnan(fast.friction_estimate))  # no T_f hat row
    assert_close(fast, ref, names=(*(k for k in SIGNALS if k != "friction_estimate"), "substep_los_rate"))
