"""The single run's fast path: PCG64 in registers, the IR base loop, and closed-form saturated samples."""

from __future__ import annotations

import numba
import numpy as np
import pytest

from gimbalstab.design import LQGDesign, design_scenario, lqg_fixed_gain
from gimbalstab.params import Scenario
from gimbalstab.sim import sampled_plant
from gimbalstab.sim.batch import simulate_compiled
from gimbalstab.sim.kernel_base import base_block_pcg64, modal_coefficients, ziggurat_rest_address
from gimbalstab.sim.kernel_layout import R_BSD
from gimbalstab.sim.kernel_rng import fill_normal_pcg64, fill_scaled_normal, pcg64_address
from gimbalstab.sim.kernel_substeps import _base_block, _substeps_closed
from gimbalstab.sim.packing import closed_form_blocks, generator_addresses, pack
from tests._helpers import load
from tests.sim.test_kernel import SIGNALS, SLOPE, assert_close


def test_pcg64_in_registers_is_numpys_stream_bit_for_bit() -> None:
    for seed in (0, 123):
        g = np.random.default_rng(seed)
        out = np.empty(300_000)
        fill_normal_pcg64(pcg64_address(g), out)
        ref = np.random.default_rng(seed)
        np.testing.assert_array_equal(out, ref.standard_normal(out.size))
        assert np.max(np.abs(out)) > 3.6  # the ziggurat's tail was taken
        assert g.random() == ref.random()  # the generator's own state was advanced in place


def test_only_pcg64_is_stepped_in_registers() -> None:
    assert pcg64_address(np.random.default_rng(1)) != 0
    assert pcg64_address(np.random.Generator(np.random.MT19937(1))) == 0
    assert pcg64_address(np.random.Generator(np.random.PCG64DXSM(1))) == 0
    assert generator_addresses(np.random.Generator(np.random.Philox(1)))[3] == 0


@numba.njit(cache=False)
def _run_ir(n, m, bsd, coef, q, pcg, rest, tb, out):  # type: ignore[no-untyped-def]
    for k in range(n):
        base_block_pcg64(m, bsd, coef, q, pcg, rest, tb)
        out[k * m:(k + 1) * m] = tb[:m]


@numba.njit(cache=False)
def _run_numba(n, m, bsd, base_c, q, gen, tb, out):  # type: ignore[no-untyped-def]
    for k in range(n):
        _base_block(m, bsd, base_c, q, gen, tb)
        out[k * m:(k + 1) * m] = tb[:m]


@pytest.mark.parametrize("m", [1, 7, 64])
def test_ir_base_loop_is_the_numba_loop_bit_for_bit(scenario: Scenario, design: LQGDesign, m: int) -> None:
    run = pack(sampled_plant(scenario), lqg_fixed_gain(design), N=10, rng=np.random.default_rng(3),
               command=(0.0, 0.0), discard=0.0, record=False, record_substeps=False)
    bsd, n = float(run.reals[R_BSD]), 4000 // m
    a, b = np.random.default_rng(8), np.random.default_rng(8)
    qa, qb, ta, tb = run.q.copy(), run.q.copy(), np.empty(n * m), np.empty(n * m)
    _run_ir(n, m, bsd, modal_coefficients(run.base_c), qa, pcg64_address(a), ziggurat_rest_address(), np.empty(m), ta)
    gb = generator_addresses(b)
    gb[3] = 0  # the numba loop through NumPy's own function pointers, not PCG64 in registers
    _run_numba(n, m, bsd, run.base_c, qb, gb, np.empty(m), tb)
    np.testing.assert_array_equal(ta, tb)
    np.testing.assert_array_equal(qa, qb)
    assert a.random() == b.random()
    assert np.std(ta) > 1e-2  # a real base motion


def test_closed_form_blocks_are_the_matrix_powers() -> None:
    rng = np.random.default_rng(0)
    Phi, Gamma = np.eye(5) + 0.01 * rng.standard_normal((5, 5)), rng.standard_normal(5)
    m = 64
    blk = closed_form_blocks(Phi, Gamma, m)
    for j in (0, 1, 17, 63):
        P = np.linalg.matrix_power(Phi, j)
        S = sum((np.linalg.matrix_power(Phi, i) for i in range(j)), np.zeros((5, 5)))
        np.testing.assert_allclose(blk[:5, j], P[0], rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(blk[5, j], (S @ Gamma)[0], rtol=1e-12, atol=1e-14)
    P = np.linalg.matrix_power(Phi, m)
    S = sum((np.linalg.matrix_power(Phi, i) for i in range(m)), np.zeros((5, 5)))
    np.testing.assert_allclose(blk[:5, m:].T, P, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(blk[5, m:], S @ Gamma, rtol=1e-12, atol=1e-13)


def _stepped(u, reals, fp, Phi, Gamma, x, tb, m):  # type: ignore[no-untyped-def]
    """The m substeps of the default configuration, stepped in Python with the kernel's operations."""
    t_o, eps = fp[0], fp[1]
    drive = reals[1] * u
    x = x.copy()
    for j in range(m):
        s = (x[0] - tb[j]) / eps
        tf = t_o * min(max(s, -1.0), 1.0)
        d = drive - tf
        x = Phi @ x + Gamma * d
    return x


@numba.njit(cache=False)
def _closed(u, reals, fp, Phi, Gamma, blk, x, tb, m):  # type: ignore[no-untyped-def]
    return _substeps_closed(u, reals, fp, Phi, Gamma, blk, x, tb, m)


def test_a_saturated_sample_is_taken_in_closed_form_and_a_crossing_is_stepped(scenario: Scenario,
                                                                              design: LQGDesign) -> None:
    plant = sampled_plant(scenario)
    run = pack(plant, lqg_fixed_gain(design), N=10, rng=np.random.default_rng(3), command=(0.0, 0.0),
               discard=0.0, record=False, record_substeps=False)
    fp, m = tuple(float(v) for v in run.fric_p), plant.substeps
    x0 = np.array([1e-3, -2e-4, 3e-4, 1e-3, -5e-4])
    for tb, closed in [(np.linspace(0.05, 0.04, m), True), (np.linspace(2e-3, -2e-3, m), False)]:
        x = x0.copy()
        tf0, base0, taken = _closed(0.3, run.reals, fp, run.Phi, run.Gamma, run.blk, x, tb, m)
        assert taken == closed
        expected = _stepped(0.3, run.reals, fp, run.Phi, run.Gamma, x0, tb, m)
        np.testing.assert_allclose(x, expected, rtol=1e-13, atol=1e-13 * np.max(np.abs(expected)))
        assert base0 == tb[0] and abs(tf0) == pytest.approx(min(abs(x0[0] - tb[0]) / fp[1], 1.0) * fp[0])


@pytest.mark.parametrize("substeps", [7, 64])
def test_closed_form_run_is_the_stepped_run_to_rounding(substeps: int) -> None:
    scenario = load({"sampling": {"substeps": substeps}})
    plant = sampled_plant(scenario)
    form = lqg_fixed_gain(design_scenario(scenario), friction_estimate=True)
    for make in (np.random.default_rng, lambda s: np.random.Generator(np.random.MT19937(s))):
        seen: list[float] = []
        closed = simulate_compiled(plant, form, duration=5.0, rng=make(7), progress=seen.append)  # in chunks
        stepped = simulate_compiled(plant, form, duration=5.0, rng=make(7), closed_form=False)
        assert len(seen) == 100
        np.testing.assert_array_equal(closed.base_rate, stepped.base_rate)  # the same draws, the same filter
        assert_close(closed, stepped, names=SIGNALS, friction_slope=SLOPE)
        rms = [float(np.sqrt(np.mean(r.los_rate[500:] ** 2))) for r in (closed, stepped)]
        assert rms[0] == pytest.approx(rms[1], rel=1e-12) and rms[0] > 1e-4
        assert not np.array_equal(closed.los_rate, stepped.los_rate)  # the closed form was taken


@numba.njit(cache=False)
def _count_closed(n, m, bsd, base_c, q, gen, reals, fp, Phi, Gamma, blk, x):  # type: ignore[no-untyped-def]
    tb, taken = np.empty(m), 0
    for _ in range(n):
        _base_block(m, bsd, base_c, q, gen, tb)
        taken += _substeps_closed(0.0, reals, fp, Phi, Gamma, blk, x, tb, m)[2]
    return taken


def test_most_samples_of_an_open_loop_run_are_closed_form(scenario: Scenario, design: LQGDesign) -> None:
    plant = sampled_plant(scenario)
    run = pack(plant, lqg_fixed_gain(design), N=10, rng=np.random.default_rng(3), command=(0.0, 0.0),
               discard=0.0, record=False, record_substeps=False)
    n = 4000  # 10 s with no control: the relative rate is the base rate, which crosses +-eps a few times a second
    taken = _count_closed(n, plant.substeps, float(run.reals[R_BSD]), run.base_c, run.q.copy(), run.gens[0],
                          run.reals, tuple(float(v) for v in run.fric_p), run.Phi, run.Gamma, run.blk, np.zeros(5))
    assert 0.5 < taken / n < 1.0


@pytest.mark.parametrize("make", [np.random.default_rng, lambda s: np.random.Generator(np.random.MT19937(s))])
def test_scaled_normals_are_numpys_for_any_bit_generator(make) -> None:  # type: ignore[no-untyped-def]
    g, ref = make(5), make(5)
    out = np.empty((3000, 2))
    fill_scaled_normal(generator_addresses(g), 0.25, out[:, 1])  # a strided column, as a batch block fills it
    np.testing.assert_array_equal(out[:, 1], 0.25 * ref.standard_normal(3000))
    assert g.random() == ref.random()
