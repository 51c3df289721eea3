"""Normal deviates inside compiled code, bit for bit NumPy's ``Generator.standard_normal``.

The kernel steps a PCG64 generator (NumPy's default) itself: the 128-bit state lives in two
registers, the LCG step is one 128-bit multiply-add, and the output is PCG64's XSL-RR,
exactly as NumPy's C code does it; NumPy's ziggurat turns the bits into N(0, 1) deviates.
Both rest on details that are not NumPy's public API: the layout of the generator's state
in memory, and the ziggurat's tables (numba's copy of NumPy's). :func:`pcg64_address`
checks the layout against the generator's own account of its state, and returns 0 when it
differs or the generator is not a PCG64; the packing then draws the run's records with the
models' own NumPy code instead (:func:`gimbalstab.sim.packing.pack`). The tests hold the
deviates equal to NumPy's bit for bit, which also guards the tables.

The kernel inlines this module's functions; :mod:`gimbalstab.sim.kernel_cache` drops numba's
cached kernel when any kernel module's source changes.
"""

from __future__ import annotations

import ctypes
from typing import Any

import numba

from gimbalstab.sim import kernel_cache  # noqa: F401 - first: drops a cache built from other kernel sources
import numpy as np
from llvmlite import ir
from numba import types
from numba.extending import intrinsic
from numba.np.random import _constants as zc

_KI = zc.ki_double
_WI = zc.wi_double
_FI = zc.fi_double
_ZIG_R = zc.ziggurat_nor_r
_ZIG_INV_R = zc.ziggurat_nor_inv_r


@numba.njit(cache=True, inline="always")
def _ziggurat_box(r: Any) -> tuple[Any, Any, float]:  # pragma: no cover - compiled
    """The ziggurat's box index, the mantissa bits and the candidate deviate of one uint64."""
    idx = r & np.uint64(0xFF)
    r = r >> np.uint64(8)
    rabs = (r >> np.uint64(1)) & np.uint64(0x000FFFFFFFFFFFFF)
    x = float(rabs) * _WI[idx]
    if r & np.uint64(1):
        x = -x
    return idx, rabs, x


# PCG64 (NumPy's pcg64.h): state <- state * MULT + inc (mod 2^128); output XSL-RR of the new state.
_PCG_MULT = (2549297995355413924 << 64) + 4865540595714422341
_TO_DOUBLE = 1.0 / 9007199254740992.0  # next_double = (next_uint64 >> 11) * 2^-53


@intrinsic
def _pcg_step_intrinsic(typingctx, hi, lo, inc_hi, inc_lo):  # type: ignore[no-untyped-def]
    """(hi, lo) of ``state * MULT + inc`` in 128-bit arithmetic (LLVM i128: three multiplies)."""
    u64 = types.uint64
    sig = types.UniTuple(u64, 2)(u64, u64, u64, u64)

    def codegen(context, builder, signature, args):  # type: ignore[no-untyped-def]
        i128, i64 = ir.IntType(128), ir.IntType(64)

        def join(h, l):  # type: ignore[no-untyped-def]
            return builder.or_(builder.shl(builder.zext(h, i128), ir.Constant(i128, 64)), builder.zext(l, i128))

        s = builder.add(builder.mul(join(args[0], args[1]), ir.Constant(i128, _PCG_MULT)), join(args[2], args[3]))
        hi_ = builder.trunc(builder.lshr(s, ir.Constant(i128, 64)), i64)
        return context.make_tuple(builder, signature.return_type, [hi_, builder.trunc(s, i64)])

    return sig, codegen


@intrinsic
def _load_u64_intrinsic(typingctx, addr):  # type: ignore[no-untyped-def]
    """The uint64 at address ``addr``."""
    sig = types.uint64(types.intp)

    def codegen(context, builder, signature, args):  # type: ignore[no-untyped-def]
        return builder.load(builder.inttoptr(args[0], ir.IntType(64).as_pointer()))

    return sig, codegen


@intrinsic
def _store_u64_intrinsic(typingctx, addr, value):  # type: ignore[no-untyped-def]
    """Store the uint64 ``value`` at address ``addr``."""
    sig = types.void(types.intp, types.uint64)

    def codegen(context, builder, signature, args):  # type: ignore[no-untyped-def]
        builder.store(args[1], builder.inttoptr(args[0], ir.IntType(64).as_pointer()))
        return context.get_dummy_value()

    return sig, codegen


_pcg_step: Any = _pcg_step_intrinsic
load_u64: Any = _load_u64_intrinsic
store_u64: Any = _store_u64_intrinsic


def pcg64_address(rng: np.random.Generator) -> int:
    """Address of the (state lo, state hi, inc lo, inc hi) words of a PCG64 generator, else 0.

    0 (use the function pointers) for any other bit generator, or if the words at that
    address are not the state the generator reports (a NumPy built another way).
    """
    bg = rng.bit_generator
    if type(bg) is not np.random.PCG64:
        return 0
    addr = ctypes.c_void_p.from_address(bg.ctypes.state_address).value  # pcg64_state.pcg_state
    if not addr:
        return 0
    words = [ctypes.c_uint64.from_address(addr + 8 * i).value for i in range(4)]
    st = bg.state["state"]
    mask = (1 << 64) - 1
    expected = [st["state"] & mask, st["state"] >> 64, st["inc"] & mask, st["inc"] >> 64]
    return int(addr) if words == expected else 0


@numba.njit(cache=True, inline="always")
def _pcg_next(hi: Any, lo: Any, ih: Any, il: Any) -> tuple[Any, Any, Any]:  # pragma: no cover - compiled
    """PCG64's next_uint64, and the new state (hi, lo)."""
    hi, lo = _pcg_step(hi, lo, ih, il)
    x = hi ^ lo
    r = hi >> np.uint64(58)
    return (x >> r) | (x << ((np.uint64(64) - r) & np.uint64(63))), hi, lo


@numba.njit(cache=True)
def _pcg64_normal_slow(idx: Any, rabs: Any, x: float, hi: Any, lo: Any, ih: Any, il: Any
                       ) -> tuple[float, Any, Any]:  # pragma: no cover - compiled
    """The ziggurat's rare branches (tail, wedge, and the retries after a rejection).

    Kept out of line so that the hot loop has no call in it but this one, on a cold path.
    """
    while True:
        if idx == 0:
            while True:
                r1, hi, lo = _pcg_next(hi, lo, ih, il)
                xx = -_ZIG_INV_R * np.log1p(-(float(r1 >> np.uint64(11)) * _TO_DOUBLE))
                r2, hi, lo = _pcg_next(hi, lo, ih, il)
                yy = -np.log1p(-(float(r2 >> np.uint64(11)) * _TO_DOUBLE))
                if yy + yy > xx * xx:
                    if (rabs >> np.uint64(8)) & np.uint64(1):
                        return -(_ZIG_R + xx), hi, lo
                    return _ZIG_R + xx, hi, lo
        r1, hi, lo = _pcg_next(hi, lo, ih, il)
        if (_FI[idx - 1] - _FI[idx]) * (float(r1 >> np.uint64(11)) * _TO_DOUBLE) + _FI[idx] < np.exp(-0.5 * x * x):
            return x, hi, lo
        r, hi, lo = _pcg_next(hi, lo, ih, il)  # rejected: start again
        idx, rabs, x = _ziggurat_box(r)
        if rabs < _KI[idx]:
            return x, hi, lo


@numba.njit(cache=True, inline="always")
def pcg64_normal(hi: Any, lo: Any, ih: Any, il: Any) -> tuple[float, Any, Any]:  # pragma: no cover - compiled
    """One N(0, 1) deviate of a PCG64 held in registers: (deviate, new state hi, lo).

    ``ih``, ``il`` are the generator's increment. NumPy's ziggurat, so NumPy's deviates, bit for bit.
    """
    r, hi, lo = _pcg_next(hi, lo, ih, il)
    idx, rabs, x = _ziggurat_box(r)
    if rabs < _KI[idx]:
        return x, hi, lo
    return _pcg64_normal_slow(idx, rabs, x, hi, lo, ih, il)


@numba.njit(cache=True, inline="always")
def fill_scaled_normal(pcg: int, scale: float, out: np.ndarray) -> None:  # pragma: no cover - compiled
    """``out[j] = scale * N(0, 1)`` in turn, from the PCG64 whose words are at ``pcg`` (:func:`pcg64_address`).

    The deviates are NumPy's ``standard_normal``, bit for bit, and the generator's state is advanced in place.
    """
    lo, hi, il, ih = load_u64(pcg), load_u64(pcg + 8), load_u64(pcg + 16), load_u64(pcg + 24)
    for j in range(out.shape[0]):
        g, hi, lo = pcg64_normal(hi, lo, ih, il)
        out[j] = scale * g
    store_u64(pcg, lo)
    store_u64(pcg + 8, hi)
