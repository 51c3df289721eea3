"""The kernel's fast paths: PCG64 in registers, the IR base loop, and closed-form samples."""

from __future__ import annotations

import numba
import numpy as np
import pytest

from gimbalstab.controllers import NoControl, fixed_gain_form_of
from gimbalstab.design import LQGDesign, design_scenario, lqg_fixed_gain
from gimbalstab.params import Scenario
from gimbalstab.sim import kernel, sampled_plant
from gimbalstab.sim.batch import simulate_compiled
from gimbalstab.sim.kernel_base import base_block_pcg64, ziggurat_rest_address
from gimbalstab.sim.kernel_rng import fill_scaled_normal, pcg64_address
from gimbalstab.sim.packing import _modal, closed_form_blocks, pack
from tests._helpers import load
from tests._plants import two_mode
from tests.sim.test_kernel import SIGNALS, SLOPE, assert_close


def _pack(scenario: Scenario, design: LQGDesign, seed: int = 3):  # type: ignore[no-untyped-def]
    return pack(sampled_plant(scenario), lqg_fixed_gain(design), N=10, rng=np.random.default_rng(seed),
                command=(0.0, 0.0), discard=0.0, record=False, record_substeps=False)


@pytest.mark.parametrize("scale", [1.0, 0.25])
def test_pcg64_in_registers_is_numpys_stream_bit_for_bit(scale: float) -> None:
    for seed in (0, 123):
        g = np.random.default_rng(seed)
        out = np.empty((300_000, 2))
        fill_scaled_normal(pcg64_address(g), scale, out[:, 1])  # a strided column
        ref = np.random.default_rng(seed)
        np.testing.assert_array_equal(out[:, 1], scale * ref.standard_normal(out.shape[0]))
        assert np.max(np.abs(out[:, 1])) > 3.6 * scale  # the ziggurat's tail was taken
        assert g.random() == ref.random()  # the generator's own state was advanced in place


def test_only_a_pcg64_whose_layout_checks_out_is_stepped_in_registers() -> None:
    assert pcg64_address(np.random.default_rng(1)) != 0
    assert pcg64_address(np.random.Generator(np.random.MT19937(1))) == 0
    assert pcg64_address(np.random.Generator(np.random.PCG64DXSM(1))) == 0


@numba.njit(cache=False)
def _run_ir(n, m, bsd, coef, q, pcg, rest, out):  # type: ignore[no-untyped-def]
    tb = np.empty(m + 1)
    for k in range(n):
        base_block_pcg64(m, bsd, coef, q, pcg, rest, tb)
        out[k * m:(k + 1) * m] = tb[:m]


@pytest.mark.parametrize("m", [1, 7, 64])
def test_ir_base_loop_is_the_modal_recursion(scenario: Scenario, design: LQGDesign, m: int) -> None:
    """Against complex NumPy arithmetic: q <- lam q + beta w, theta_dot_B = Re(sum cv q)."""
    packed = _pack(scenario, design)
    s = packed.run.settings
    n = 4000 // m
    g, ref = np.random.default_rng(8), np.random.default_rng(8)
    q = packed.state.q.copy()
    out = np.empty(n * m)
    _run_ir(n, m, s.base_sd, packed.run.streams.coef, q, pcg64_address(g), ziggurat_rest_address(), out)
    bm = sampled_plant(scenario).base_motion
    lam, _, beta, cv, _ = _modal(bm)  # type: ignore[arg-type, misc]
    z = packed.state.q[0] + 1j * packed.state.q[1]
    expected = np.empty(n * m)
    for j, w in enumerate(s.base_sd * ref.standard_normal(n * m)):
        expected[j] = float(np.sum(cv * z).real)
        z = lam * z + beta * w
    np.testing.assert_allclose(out, expected, rtol=0.0, atol=1e-12 * np.max(np.abs(expected)))
    np.testing.assert_allclose(q[0] + 1j * q[1], z, rtol=1e-12)
    assert g.random() == ref.random() and np.std(out) > 1e-2


def test_closed_form_blocks_are_the_matrix_powers() -> None:
    rng = np.random.default_rng(0)
    Phi, Gamma, c = np.eye(5) + 0.01 * rng.standard_normal((5, 5)), rng.standard_normal(5), rng.standard_normal(5)
    m = 64
    blk, Phi_m, Gamma_m = closed_form_blocks(Phi, Gamma, c, m)
    for j in (0, 1, 17, 63):
        P = np.linalg.matrix_power(Phi, j)
        S = sum((np.linalg.matrix_power(Phi, i) for i in range(j)), np.zeros((5, 5)))
        np.testing.assert_allclose(blk[:5, j], c @ P, rtol=1e-12, atol=1e-13)
        np.testing.assert_allclose(blk[5, j], c @ S @ Gamma, rtol=1e-12, atol=1e-13)
    P = np.linalg.matrix_power(Phi, m)
    S = sum((np.linalg.matrix_power(Phi, i) for i in range(m)), np.zeros((5, 5)))
    np.testing.assert_allclose(Phi_m, P, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(Gamma_m, S @ Gamma, rtol=1e-12, atol=1e-13)


def _closed_and_stepped(scenario: Scenario, seed: int, make=np.random.default_rng,  # type: ignore[no-untyped-def]
                        friction: bool = True):
    plant = sampled_plant(scenario, friction=friction)
    form = lqg_fixed_gain(design_scenario(scenario), friction_estimate=True)
    seen: list[float] = []
    closed = simulate_compiled(plant, form, duration=5.0, rng=make(seed), progress=seen.append)  # in chunks
    stepped = simulate_compiled(plant, form, duration=5.0, rng=make(seed), closed_form=False)
    assert len(seen) == 100
    return closed, stepped


@pytest.mark.parametrize("substeps", [7, 64])
def test_closed_form_run_is_the_stepped_run_to_rounding(substeps: int) -> None:
    for make in (np.random.default_rng, lambda s: np.random.Generator(np.random.MT19937(s))):
        closed, stepped = _closed_and_stepped(load({"sampling": {"substeps": substeps}}), 7, make)
        np.testing.assert_array_equal(closed.base_rate, stepped.base_rate)  # the same draws, the same filter
        assert_close(closed, stepped, names=SIGNALS, friction_slope=SLOPE)
        rms = [float(np.sqrt(np.mean(r.los_rate[500:] ** 2))) for r in (closed, stepped)]
        assert rms[0] == pytest.approx(rms[1], rel=1e-12) and rms[0] > 1e-4
        assert not np.array_equal(closed.los_rate, stepped.los_rate)  # the closed form was taken


@pytest.mark.parametrize("which", ["bearing", "two_mode", "no_friction"])
def test_closed_form_serves_any_structure(which: str) -> None:
    """A relative-rate row other than x1, two modes at T = 1 ms, and no friction at all."""
    scenario = {"bearing": lambda: load({"friction": {"relative_rate": "bearing"}}), "two_mode": two_mode,
                "no_friction": load}[which]()
    closed, stepped = _closed_and_stepped(scenario, 4, friction=which != "no_friction")
    names = SIGNALS if which != "no_friction" else tuple(n for n in SIGNALS if n != "friction")
    assert_close(closed, stepped, names=names, friction_slope=SLOPE)
    assert not np.array_equal(closed.los_rate, stepped.los_rate)  # the closed form was taken


def test_most_samples_are_closed_form(scenario: Scenario, design: LQGDesign) -> None:
    plant, n = sampled_plant(scenario), 4000
    for form, low, high in [  # no control: the relative rate is the base rate, which crosses +-eps a few times a second
            (fixed_gain_form_of(NoControl(period=plant.period)), 0.5, 0.99), (lqg_fixed_gain(design), 0.8, 0.99)]:
        packed = pack(plant, form, N=n, rng=np.random.default_rng(3), command=(0.0, 0.0), discard=np.inf,  # type: ignore[arg-type]
                      record=False, record_substeps=False)
        kernel.advance(0, n, packed.run, packed.state, kernel.Record(np.zeros((6, 0)), np.zeros((1, 0))))
        assert low < packed.state.acc[kernel.ACC_CLOSED] / n < high
        stepped = pack(plant, form, N=n, rng=np.random.default_rng(3), command=(0.0, 0.0), discard=np.inf,  # type: ignore[arg-type]
                       record=False, record_substeps=False, closed_form=False)
        kernel.advance(0, n, stepped.run, stepped.state, kernel.Record(np.zeros((6, 0)), np.zeros((1, 0))))
        assert stepped.state.acc[kernel.ACC_CLOSED] == 0.0
        np.testing.assert_allclose(packed.state.x, stepped.state.x, rtol=0.0, atol=1e-12 * np.max(np.abs(stepped.state.x)))
