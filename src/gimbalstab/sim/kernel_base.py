"""The eq. (17) base-rate loop of one sample, written in LLVM IR: PCG64, ziggurat and modal filter fused.

This is the kernel's one implementation of the eq. (17) recursion, for a PCG64 stream (any
other bit generator, or a filter of another shape, runs on the model's own record). Per substep it draws one deviate from the
run's PCG64 (its 128-bit state in a register; the ziggurat's fast path inline, its rare
branches in :func:`_ziggurat_rest`, a C callback), and steps the two modal recursions
``q_i <- lam_i q_i + beta_i w``, ``theta_dot_B = Re(cv_0 q_0 + cv_1 q_1)``.

The modal state is held as one vector z = (Re q_0, Im q_0, Re q_1, Im q_1), so the step is
``(a1 * z + a2 * swap(z)) + b * w`` with ``swap`` exchanging each (Re, Im) pair: three vector
multiplies and two adds instead of twelve and eight. Each element is the very expression the
scalar loop evaluates (``lr*qr - li*qi`` is ``lr*qr + (-li)*qi`` in IEEE arithmetic, and no
multiply-add is fused), so the base rates, the deviates and the final state are the same bit
for bit; the tests hold them so. numba compiles its own code with its own settings; it cannot
keep a 4-vector in a register across loop iterations, which is why this loop is IR.

The kernel inlines this module's functions; :mod:`gimbalstab.sim.kernel_cache` drops numba's
cached kernel when any kernel module's source changes.
"""

from __future__ import annotations

from typing import Any

import numba
import numpy as np
from llvmlite import ir
from numba import types
from numba.extending import intrinsic

from gimbalstab.sim.kernel_rng import _KI, _PCG_MULT, _WI, _pcg64_normal_slow, load_u64, store_u64


@numba.cfunc(types.float64(types.uint64, types.uint64, types.float64, types.intp), cache=True)
def _ziggurat_rest(idx: Any, rabs: Any, x: float, addr: int) -> float:  # pragma: no cover - compiled
    """The ziggurat after its fast path failed, for the PCG64 whose state words are at ``addr``."""
    lo, hi, il, ih = load_u64(addr), load_u64(addr + 8), load_u64(addr + 16), load_u64(addr + 24)
    g, hi, lo = _pcg64_normal_slow(idx, rabs, x, hi, lo, ih, il)
    store_u64(addr, lo)
    store_u64(addr + 8, hi)
    return g


def ziggurat_rest_address() -> int:
    """Address of :func:`_ziggurat_rest`, passed to the kernel at run time (never baked into cached code)."""
    address: Any = _ziggurat_rest.address
    return int(address)


@intrinsic
def _base_loop_intrinsic(typingctx, m, bsd, coef, q, pcg, tb, ki, wi, rest):  # type: ignore[no-untyped-def]
    """The loop; see the module docstring. ``coef``: a1, a2, b, c (4 each, in the order of z)."""
    sig = types.void(m, bsd, coef, q, pcg, tb, ki, wi, rest)

    def codegen(context, builder, signature, args):  # type: ignore[no-untyped-def]
        i32, i64, i128, f64 = ir.IntType(32), ir.IntType(64), ir.IntType(128), ir.DoubleType()
        v4 = ir.VectorType(f64, 4)
        m_, bsd_, coef_, q_, pcg_, tb_, ki_, wi_, rest_ = args
        data = [context.make_array(signature.args[i])(context, builder, args[i]).data for i in (2, 3, 5, 6, 7)]
        coef_p, q_p, tb_p, ki_p, wi_p = data

        def c64(v: int) -> ir.Constant:
            return ir.Constant(i64, v)

        def vload(ptr: Any, offset: int, order: tuple[int, ...] = (0, 1, 2, 3)) -> Any:
            v = ir.Constant(v4, ir.Undefined)
            for lane, k in enumerate(order):
                v = builder.insert_element(v, builder.load(builder.gep(ptr, [c64(offset + k)])), ir.Constant(i32, lane))
            return v

        swap = ir.Constant(ir.VectorType(i32, 4), [1, 0, 3, 2])
        a1, a2, b, c = (vload(coef_p, 4 * k) for k in range(4))
        # q is (2, 2): [Re q0, Re q1, Im q0, Im q1] in memory; z is (Re q0, Im q0, Re q1, Im q1)
        z0 = vload(q_p, 0, (0, 2, 1, 3))
        w_ptr = builder.inttoptr(pcg_, i64.as_pointer())

        def load_state() -> Any:
            lo = builder.zext(builder.load(w_ptr), i128)
            hi = builder.zext(builder.load(builder.gep(w_ptr, [c64(1)])), i128)
            return builder.or_(builder.shl(hi, ir.Constant(i128, 64)), lo)

        def store_state(s: Any) -> None:
            builder.store(builder.trunc(s, i64), w_ptr)
            builder.store(builder.trunc(builder.lshr(s, ir.Constant(i128, 64)), i64), builder.gep(w_ptr, [c64(1)]))

        s0 = load_state()
        inc_lo = builder.zext(builder.load(builder.gep(w_ptr, [c64(2)])), i128)
        inc_hi = builder.zext(builder.load(builder.gep(w_ptr, [c64(3)])), i128)
        inc = builder.or_(builder.shl(inc_hi, ir.Constant(i128, 64)), inc_lo)
        rest_ty = ir.FunctionType(f64, [i64, i64, f64, i64])
        rest_fn = builder.inttoptr(rest_, rest_ty.as_pointer())

        entry = builder.block
        loop = builder.append_basic_block("base.loop")
        slow = builder.append_basic_block("base.slow")
        join = builder.append_basic_block("base.join")
        done = builder.append_basic_block("base.done")
        builder.cbranch(builder.icmp_signed(">", m_, c64(0)), loop, done)

        builder.position_at_end(loop)
        j = builder.phi(i64)
        z = builder.phi(v4)
        s = builder.phi(i128)
        # theta_dot_B = (0 + (cr0 qr0 - ci0 qi0)) + (cr1 qr1 - ci1 qi1)
        p = builder.fmul(c, z)
        t = builder.fadd(p, builder.shuffle_vector(p, p, swap))
        t0 = builder.extract_element(t, ir.Constant(i32, 0))
        t1 = builder.extract_element(t, ir.Constant(i32, 2))
        builder.store(builder.fadd(builder.fadd(ir.Constant(f64, 0.0), t0), t1), builder.gep(tb_p, [j]))
        # PCG64: s <- s MULT + inc; output XSL-RR
        s1 = builder.add(builder.mul(s, ir.Constant(i128, _PCG_MULT)), inc)
        hi = builder.trunc(builder.lshr(s1, ir.Constant(i128, 64)), i64)
        x = builder.xor(hi, builder.trunc(s1, i64))
        rot = builder.lshr(hi, c64(58))
        r = builder.or_(builder.lshr(x, rot), builder.shl(x, builder.and_(builder.sub(c64(64), rot), c64(63))))
        # ziggurat, NumPy's fast path
        idx = builder.and_(r, c64(0xFF))
        r8 = builder.lshr(r, c64(8))
        rabs = builder.and_(builder.lshr(r8, c64(1)), c64(0x000FFFFFFFFFFFFF))
        xf = builder.fmul(builder.uitofp(rabs, f64), builder.load(builder.gep(wi_p, [idx])))
        neg = builder.icmp_unsigned("!=", builder.and_(r8, c64(1)), c64(0))
        xs = builder.select(neg, builder.fneg(xf), xf)
        fast = builder.icmp_unsigned("<", rabs, builder.load(builder.gep(ki_p, [idx])))
        builder.cbranch(fast, join, slow)

        builder.position_at_end(slow)
        store_state(s1)
        g_slow = builder.call(rest_fn, [idx, rabs, xs, pcg_])
        s_slow = load_state()
        builder.branch(join)

        builder.position_at_end(join)
        g = builder.phi(f64)
        g.add_incoming(xs, loop)
        g.add_incoming(g_slow, slow)
        s2 = builder.phi(i128)
        s2.add_incoming(s1, loop)
        s2.add_incoming(s_slow, slow)
        wv = ir.Constant(v4, ir.Undefined)
        w = builder.fmul(bsd_, g)
        for lane in range(4):
            wv = builder.insert_element(wv, w, ir.Constant(i32, lane))
        zn = builder.fadd(builder.fadd(builder.fmul(a1, z), builder.fmul(a2, builder.shuffle_vector(z, z, swap))),
                          builder.fmul(b, wv))
        j1 = builder.add(j, c64(1))
        builder.cbranch(builder.icmp_signed("<", j1, m_), loop, done)
        j.add_incoming(c64(0), entry)
        j.add_incoming(j1, join)
        z.add_incoming(z0, entry)
        z.add_incoming(zn, join)
        s.add_incoming(s0, entry)
        s.add_incoming(s2, join)

        builder.position_at_end(done)
        zf = builder.phi(v4)
        zf.add_incoming(z0, entry)
        zf.add_incoming(zn, join)
        sf = builder.phi(i128)
        sf.add_incoming(s0, entry)
        sf.add_incoming(s2, join)
        store_state(sf)
        for lane, k in enumerate((0, 2, 1, 3)):
            builder.store(builder.extract_element(zf, ir.Constant(i32, lane)), builder.gep(q_p, [c64(k)]))
        return context.get_dummy_value()

    return sig, codegen


_base_loop: Any = _base_loop_intrinsic


@numba.njit(cache=True, inline="always")
def base_block_pcg64(
    m: int, bsd: float, coef: np.ndarray, q: np.ndarray, pcg: int, rest: int, tb: np.ndarray
) -> None:  # pragma: no cover - compiled
    """One sample's base rates ``tb[:m]`` and q advanced over it, for the PCG64 at ``pcg``.

    ``rest`` is :func:`ziggurat_rest_address`; ``coef`` is :func:`gimbalstab.sim.packing.modal_coefficients`.
    """
    _base_loop(m, bsd, coef, q, pcg, tb, _KI, _WI, rest)
