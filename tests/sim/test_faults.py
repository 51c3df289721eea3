"""Fault injection: what each fault does to z and u, and the brassboard loop through each one.

The oracles: the faulted z and u written out from the fault's definition (docs/faults.md),
the fault-free run with the same seeds (identical up to the window), and the controller's
fault bits, which only a rejected sample may set.
"""

from __future__ import annotations

import numpy as np
import pytest

from gimbalstab.analysis.faults import peak_during, recovery_time, recovery_tolerance
from gimbalstab.config.designs import load_pi_design
from gimbalstab.controllers import FixedGainController, PaperLQG
from gimbalstab.controllers.fixed_gain import FAULT_INPUT, FAULT_OUTAGE, FaultPolicy
from gimbalstab.design import LQGDesign, lqg_fixed_gain, pi_notch_fixed_gain
from gimbalstab.errors import ConfigError, SimulationError
from gimbalstab.model.faults import Fault, FaultInjector
from gimbalstab.params import Scenario
from gimbalstab.report.faults import Recorder, standard_faults
from gimbalstab.sim import SampledPlant, sampled_plant, simulate

T = 0.0025
START, WINDOW, DURATION, SEED = 0.6, 0.02, 1.6, 7
#: The recovery time the docs state for the standard faults over a 20 ms window, s.
STATED_RECOVERY = 0.1


def faulted(kind: str, **kw: object) -> list[float]:
    inj = FaultInjector([Fault(kind=kind, start=0.01, end=0.03, **kw)], period=0.005)  # type: ignore[arg-type]
    return [inj.measurement(k, 1.0 + k) for k in range(8)]


def test_measurement_faults_act_on_the_window_only() -> None:
    # the window [0.01, 0.03) s at T = 5 ms holds samples 2, 3, 4, 5
    assert faulted("dropout") == [1, 2, 0, 0, 0, 0, 7, 8]
    assert faulted("dropout", hold=True) == [1, 2, 2, 2, 2, 2, 7, 8]
    assert faulted("stuck", value=-3.0) == [1, 2, -3, -3, -3, -3, 7, 8]
    assert faulted("spike", value=100.0, every=3) == [1, 2, 103, 4, 5, 106, 7, 8]
    z = faulted("nan", every=2)
    assert np.array_equal(np.isnan(z), [False, False, True, False, True, False, False, False])


def test_control_faults_clip_or_hold_u() -> None:
    inj = FaultInjector([Fault(kind="saturation", start=0.01, end=0.02, value=2.0),
                         Fault(kind="skip", start=0.025, end=0.035, every=2)], period=0.005)
    u = [inj.control(k, v) for k, v in enumerate([5.0, -5.0, 5.0, -5.0, 1.0, 4.0, 6.0, 8.0])]
    assert u == [5.0, -5.0, 2.0, -2.0, 1.0, 1.0, 6.0, 8.0]  # k = 2, 3 clipped; k = 5 holds u_4


@pytest.mark.parametrize(
    ("fault", "message"),
    [
        (dict(kind="frozen", start=1.0, end=2.0), r"^kind: unknown fault kind 'frozen'"),
        (dict(kind="nan", start=1.0, end=1.0), r"^end: must be > start = 1 s, found 1.0"),
        (dict(kind="nan", start=-1.0, end=1.0), r"^start: must be >= 0 s"),
        (dict(kind="nan", start=1.0, end=float("inf")), r"^end: must be a finite number"),
        (dict(kind="saturation", start=1.0, end=2.0, value=-1.0), r"^value: the lowered motor limit must be >= 0"),
        (dict(kind="spike", start=1.0, end=2.0, every=0), r"^every: must be an integer >= 1"),
        (dict(kind="nan", start=1.0, end=2.0, hold=True), r"^hold: applies to kind = 'dropout' only"),
    ],
)
def test_bad_faults_name_their_key(fault: dict, message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        Fault(**fault)


def test_a_window_without_a_sample_is_refused() -> None:
    with pytest.raises(ConfigError, match=r"^faults\[1\]\.end: the window \[1.0005, 1.001\) s holds no sample"):
        FaultInjector([Fault(kind="nan", start=0.5, end=1.0), Fault(kind="nan", start=1.0005, end=1.001)], period=T)


def test_recovery_time_of_an_exponential_decay() -> None:
    t = np.arange(1000) * T
    nominal = np.sin(7.0 * t)
    tau, start = 0.05, 400  # a disturbance decaying from the first sample after the fault
    bump = np.where(t >= t[start], np.exp(-(t - t[start]) / tau), 0.0)
    got = recovery_time(nominal + bump, nominal, end=start, period=T, tolerance=np.exp(-4.0))
    assert got == pytest.approx(4 * tau, abs=1.5 * T)  # 4 time constants; the sample at 4 tau sits on the line
    assert recovery_time(nominal + bump, nominal, end=start, period=T, tolerance=1e-9) is None  # never within


@pytest.fixture(scope="module")
def plant(scenario: Scenario) -> SampledPlant:
    return sampled_plant(scenario)


@pytest.fixture(scope="module", params=["lqg", "pi-notch"])
def form(request: pytest.FixtureRequest, design: LQGDesign):  # type: ignore[no-untyped-def]
    return lqg_fixed_gain(design) if request.param == "lqg" else pi_notch_fixed_gain(load_pi_design())


def run(plant: SampledPlant, form, fault: Fault | None):  # type: ignore[no-untyped-def]
    rec = Recorder(FixedGainController(form))
    res = simulate(plant, rec, duration=DURATION, rng=np.random.default_rng(SEED), faults=(fault,) if fault else ())
    return res, rec


@pytest.fixture(scope="module")
def runs(plant: SampledPlant, form):  # type: ignore[no-untyped-def]
    nominal = run(plant, form, None)
    return nominal, {f: run(plant, form, f) for f in standard_faults(start=START, window=WINDOW, period=T)}


def test_every_fault_leaves_u_finite_and_the_run_equal_before_it(runs) -> None:  # type: ignore[no-untyped-def]
    (nominal, nominal_rec), faulted_runs = runs
    assert set(nominal_rec.bits) == {0}
    for fault, (res, rec) in faulted_runs.items():
        k0 = fault.samples(T).start
        assert np.all(np.isfinite(rec.u)) and np.all(np.isfinite(res.control)), fault
        assert np.array_equal(res.los_rate[: k0 + 1], nominal.los_rate[: k0 + 1]), fault  # x at t_k0 precedes u_k0
        assert np.array_equal(rec.u[:k0], nominal_rec.u[:k0]), fault


def test_flags_are_raised_by_rejected_samples_only(runs) -> None:  # type: ignore[no-untyped-def]
    for fault, (res, rec) in runs[1].items():
        window = fault.samples(T)
        bits = np.array(rec.bits)
        seen = res.measurement
        rejected = ~(np.abs(seen) <= 10.0)  # the default FaultPolicy: |z| > 10 V or NaN
        assert np.all(bits[: window.start] == 0), fault
        first = int(np.argmax(rejected)) if rejected.any() else None
        if first is None:
            assert np.all(bits == 0), fault
        else:
            assert np.all(bits[:first] == 0) and np.all(bits[first:] & FAULT_INPUT), fault
        assert rec.inner.n_faults == int(rejected.sum()), fault
        if fault.kind in ("nan",) or (fault.kind == "spike" and fault.value > 10.0):
            assert first == window.start, fault


def test_the_controller_sees_the_faulted_z_and_the_plant_gets_the_faulted_u(runs) -> None:  # type: ignore[no-untyped-def]
    for fault, (res, rec) in runs[1].items():
        k = fault.samples(T)
        z, u = res.measurement[k.start : k.stop], res.control[k.start : k.stop]
        if fault.kind == "dropout":
            assert np.all(z == (res.measurement[k.start - 1] if fault.hold else 0.0))
        elif fault.kind == "stuck":
            assert np.all(z == fault.value)
        elif fault.kind == "nan":
            assert np.all(np.isnan(z))
        elif fault.kind == "saturation":
            assert np.max(np.abs(u)) <= fault.value and np.max(np.abs(rec.u[k.start : k.stop])) > fault.value
        elif fault.kind == "skip":
            assert u[0] == res.control[k.start - 1] and rec.u[k.start] != u[0]


def test_the_loop_recovers_within_the_stated_time(runs, scenario: Scenario) -> None:  # type: ignore[no-untyped-def]
    (nominal, _), faulted_runs = runs
    tol = recovery_tolerance(nominal, discard=scenario.simulation.discard)
    for fault, (res, _) in faulted_runs.items():
        got = recovery_time(res.los_rate, nominal.los_rate, end=fault.samples(T).stop, period=T, tolerance=tol)
        assert got is not None and got < STATED_RECOVERY, (fault, got)
        assert peak_during(res, fault) > 0.0


def test_a_fault_that_changes_nothing_leaves_the_run_identical(plant: SampledPlant, form) -> None:  # type: ignore[no-untyped-def]
    nominal, _ = run(plant, form, None)
    for noop in (Fault(kind="saturation", start=0.5, end=1.0, value=10.0), Fault(kind="spike", start=0.5, end=1.0)):
        res, _ = run(plant, form, noop)
        assert np.array_equal(res.los_rate, nominal.los_rate) and np.array_equal(res.control, nominal.control)


def test_faults_run_on_the_reference_engine(plant: SampledPlant, design: LQGDesign) -> None:
    fault = (Fault(kind="nan", start=0.05, end=0.06),)
    with pytest.raises(SimulationError, match="compiled engine runs no faults"):
        simulate(plant, PaperLQG(design), duration=0.1, rng=np.random.default_rng(1), engine="compiled", faults=fault)
    ctrl = FixedGainController(lqg_fixed_gain(design))
    auto = simulate(plant, ctrl, duration=0.1, rng=np.random.default_rng(1), faults=fault)
    ref = simulate(plant, ctrl, duration=0.1, rng=np.random.default_rng(1), engine="reference", faults=fault)
    assert np.array_equal(auto.los_rate, ref.los_rate) and np.isnan(auto.measurement[20:24]).all()


# A longer outage: the held dropout and the stuck gyro over 50 and 200 ms, on a seed and start where
# both drive the gimbal out of the +-10 V span of z (beyond 0.115 rad/s). Holding the last output
# then kept every later sample out of the span (the loop latched); the default FaultPolicy sends the
# output to 0 V after 4 rejected samples in a row, friction slows the gimbal back into the span, and
# the controller restarts from x_c = 0 there. Stated in docs/faults.md: z is trusted again within
# 0.5 s of a 50 ms fault's end and within 2 s of a 200 ms one's.
LONG_START, LONG_SEED = 1.0, 1
STATED_REACQUIRE = {0.05: 0.5, 0.2: 2.0}  # s


@pytest.fixture(scope="module")
def long_runs(plant: SampledPlant, form):  # type: ignore[no-untyped-def]
    duration = LONG_START + 0.2 + STATED_REACQUIRE[0.2] + 0.5
    def run_long(fault: Fault | None):  # type: ignore[no-untyped-def]
        rec = Recorder(FixedGainController(form))
        res = simulate(plant, rec, duration=duration, rng=np.random.default_rng(LONG_SEED),
                       faults=(fault,) if fault else ())
        return res, rec
    faults = [Fault(kind=kind, start=LONG_START, end=LONG_START + w, **kw)  # type: ignore[arg-type]
              for w in STATED_REACQUIRE for kind, kw in (("dropout", {"hold": True}), ("stuck", {"value": 2.0}))]
    return run_long(None), {f: run_long(f) for f in faults}


def test_a_long_outage_fails_safe_and_the_loop_reacquires(long_runs) -> None:  # type: ignore[no-untyped-def]
    (nominal, _), faulted_runs = long_runs
    tail = round(0.5 / T)
    nominal_rms = float(np.sqrt(np.mean(nominal.los_rate[-tail:] ** 2)))
    for fault, (res, rec) in faulted_runs.items():
        end = fault.samples(T).stop
        accepted = np.array(rec.accepted)
        assert np.all(np.isfinite(rec.u)), fault
        assert not np.all(accepted[end:]) and rec.bits[-1] & FAULT_OUTAGE, fault  # z did leave its span
        last_rejected = int(np.nonzero(~accepted)[0][-1])
        assert (last_rejected + 1 - end) * T < STATED_REACQUIRE[round(fault.end - fault.start, 3)], fault
        rms = float(np.sqrt(np.mean(res.los_rate[-tail:] ** 2)))
        # within 2x the fault-free rms (the PI + notch is still settling 0.5 s after re-acquiring at
        # 1.5x); a latched loop is at hundreds of mrad/s, 1000x
        assert rms < 2.0 * nominal_rms, (fault, rms, nominal_rms)


def test_an_outage_gives_the_safe_output_then_restarts_from_a_zero_state(long_runs, form) -> None:  # type: ignore[no-untyped-def]
    policy = FaultPolicy()
    for fault, (res, rec) in long_runs[1].items():
        in_a_row, outages, restarts = 0, 0, 0
        for k, ok in enumerate(rec.accepted):
            if not ok:
                in_a_row += 1
                outages += in_a_row == policy.input_fault_limit
                want = policy.safe_output if in_a_row >= policy.input_fault_limit else rec.u[k - 1]
                assert rec.u[k] == want, (fault, k)
                continue
            if in_a_row >= policy.input_fault_limit:  # x_c = 0: u = clip(D_c [z, cmd])
                u_lin = float(form.D_c @ np.array([res.measurement[k], res.command[k]]))
                assert rec.u[k] == pytest.approx(np.clip(u_lin, -form.saturation, form.saturation), rel=1e-12), fault
                restarts += 1
            in_a_row = 0
        assert outages == restarts == rec.inner.n_outages >= 1, fault
