"""Normal deviates inside compiled code, bit for bit NumPy's ``Generator.standard_normal``.

The kernel draws from the very bit generator (PCG64 or any other NumPy BitGenerator)
that the reference loop would use, through its C function pointers, and turns the bits
into N(0, 1) deviates by NumPy's ziggurat algorithm, so both paths see the same numbers.

numba caches each compiled function under its own file's time stamp only: after
editing this module, clear the cache of :mod:`gimbalstab.sim.kernel` (its
``__pycache__/*.nbi`` and ``*.nbc`` files) too, or it keeps the old code inlined.
"""

from __future__ import annotations

from typing import Any

import numba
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


@intrinsic
def _next_uint64_intrinsic(typingctx, fn_addr, state_addr):  # type: ignore[no-untyped-def]
    """Call a BitGenerator's ``next_uint64(void *state)`` through its C function pointer."""
    sig = types.uint64(types.intp, types.intp)

    def codegen(context, builder, signature, args):  # type: ignore[no-untyped-def]
        fnty = ir.FunctionType(ir.IntType(64), [ir.IntType(8).as_pointer()])
        fn = builder.inttoptr(args[0], fnty.as_pointer())
        return builder.call(fn, [builder.inttoptr(args[1], ir.IntType(8).as_pointer())])

    return sig, codegen


@intrinsic
def _next_double_intrinsic(typingctx, fn_addr, state_addr):  # type: ignore[no-untyped-def]
    """Call a BitGenerator's ``next_double(void *state)`` through its C function pointer."""
    sig = types.float64(types.intp, types.intp)

    def codegen(context, builder, signature, args):  # type: ignore[no-untyped-def]
        fnty = ir.FunctionType(ir.DoubleType(), [ir.IntType(8).as_pointer()])
        fn = builder.inttoptr(args[0], fnty.as_pointer())
        return builder.call(fn, [builder.inttoptr(args[1], ir.IntType(8).as_pointer())])

    return sig, codegen


# Typed as Any for mypy, which sees the intrinsics' typing signatures, not their call signatures.
_next_uint64: Any = _next_uint64_intrinsic
_next_double: Any = _next_double_intrinsic


@numba.njit(cache=True, inline="always")
def standard_normal(fn_u64: int, fn_dbl: int, state: int) -> float:  # pragma: no cover - compiled
    """One N(0, 1) deviate, bit for bit NumPy's ``Generator.standard_normal`` (ziggurat).

    The arguments are the addresses of the bit generator's ``next_uint64`` and
    ``next_double`` functions and of its state. (Scalars, not an array: array arguments
    cost reference counting on every call in the hot loop.)
    """
    while True:
        r = _next_uint64(fn_u64, state)
        idx = r & np.uint64(0xFF)
        r = r >> np.uint64(8)
        sign = r & np.uint64(1)
        rabs = (r >> np.uint64(1)) & np.uint64(0x000FFFFFFFFFFFFF)
        x = float(rabs) * _WI[idx]
        if sign == np.uint64(1):
            x = -x
        if rabs < _KI[idx]:
            return x
        if idx == 0:
            while True:
                xx = -_ZIG_INV_R * np.log1p(-_next_double(fn_dbl, state))
                yy = -np.log1p(-_next_double(fn_dbl, state))
                if yy + yy > xx * xx:
                    if (rabs >> np.uint64(8)) & np.uint64(1):
                        return -(_ZIG_R + xx)
                    return _ZIG_R + xx
        else:
            if (_FI[idx - 1] - _FI[idx]) * _next_double(fn_dbl, state) + _FI[idx] < np.exp(-0.5 * x * x):
                return x


@numba.njit(cache=True)
def fill_normal(gen: np.ndarray, out: np.ndarray) -> None:  # pragma: no cover - compiled
    """Fill ``out`` with deviates of :func:`standard_normal` (used by the tests)."""
    for i in range(out.shape[0]):
        out[i] = standard_normal(gen[0], gen[1], gen[2])
