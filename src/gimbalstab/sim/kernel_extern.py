"""A controller outside the kernel: its C step, called through its address from the compiled loop.

A controller without a fixed-gain form (the self-tuning LQG's generated C, say) runs in
:func:`gimbalstab.sim.kernel.advance` through a function ``double step(void *state, double z,
double cmd)`` and the address of its state, both passed at run time in the run's
:class:`~gimbalstab.sim.kernel.Settings` (never baked into cached code, as
:func:`gimbalstab.sim.kernel_base.ziggurat_rest_address` is not). Each run holds its own state,
so the runs of a batch may call one library in parallel.
"""

from __future__ import annotations

from typing import Any

import numba

from gimbalstab.sim import kernel_cache  # noqa: F401 - first: drops a cache built from other kernel sources
from llvmlite import ir
from numba import types
from numba.extending import intrinsic


@intrinsic
def _call_step_intrinsic(typingctx, fn, ctx, z, cmd):  # type: ignore[no-untyped-def]
    """``((double (*)(void *, double, double)) fn)((void *) ctx, z, cmd)``."""
    sig = types.float64(fn, ctx, z, cmd)

    def codegen(context, builder, signature, args):  # type: ignore[no-untyped-def]
        f64, ptr = ir.DoubleType(), ir.IntType(8).as_pointer()
        fn_, ctx_, z_, cmd_ = args
        step = builder.inttoptr(fn_, ir.FunctionType(f64, [ptr, f64, f64]).as_pointer())
        return builder.call(step, [builder.inttoptr(ctx_, ptr), z_, cmd_])

    return sig, codegen


_call_step: Any = _call_step_intrinsic


@numba.njit(cache=True, inline="always")
def call_step(fn: int, ctx: int, z: float, cmd: float) -> float:  # pragma: no cover - compiled
    """u = step(state, z, cmd) of the controller whose C step is at ``fn`` and state at ``ctx``."""
    return _call_step(fn, ctx, z, cmd)
