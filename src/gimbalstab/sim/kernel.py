"""The compiled closed loop (numba): the fast path of :mod:`gimbalstab.sim.loop`.

It runs the same sampled-data loop as the NumPy reference, with the same conventions
(DESIGN.md 1.8) and the same random numbers, for any controller in the fixed-gain form
of DESIGN.md 2:

* at t_k: ``z = error_gain (cmd - K_G x4) + v_k``; ``u_lin = C_c x_c + D_c [z, cmd]``;
  ``u = clip(u_lin)``; the diagnostic ``F_c x_c + F_d [z, cmd]``; then
  ``x_c <- A_c x_c + B_c [z, cmd] + E_c (u - u_lin)``;
* ``substeps`` exact ZOH steps ``x <- Phi x + Gamma (K_c K_T u - T_f)``, with the friction
  evaluated from ``x1 - theta_dot_B`` and held over each substep; with a computation delay
  delta, the substeps before t_k + delta see the previous sample's u, and a substep that
  contains t_k + delta is advanced in two exact ZOH pieces (``Phi_s``, ``Gamma_s``);
* the base rate theta_dot_B from eq. (17) in the modal coordinates of
  :meth:`gimbalstab.model.basemotion.ShapedBaseMotion.generate`, one complex
  first-order recursion per eigenvalue (one per conjugate pair, its output doubled);
* the normal deviates drawn inside the kernel from the very bit generators (PCG64 or
  any other NumPy BitGenerator) that the reference would use, by NumPy's ziggurat
  algorithm, so both paths see the same numbers.

A run is resumable: its whole state lives in arrays (see :data:`N_ACC`), so a long run
can be advanced in chunks (for progress reports) with results identical to one call.

Adding a friction law
---------------------
A law is an integer code plus a float parameter vector plus an optional state vector
(for laws with internal state, e.g. Dahl or LuGre). To add one:

1. give it a code below (``FRICTION_*``), the ``code`` of its class in
   :mod:`gimbalstab.model.friction`, whose docstring tables the parameter layouts;
2. add its branch to :func:`friction_torque`, which returns the torque (in-oz) held over
   the next substep of length ``h`` and may update its state ``s`` in place;
3. accept its class in :func:`gimbalstab.sim.batch.friction_arrays` (which packs
   ``law.params``), and add it to the kernel-versus-reference tests.
"""

from __future__ import annotations

from typing import Any

import numba
import numpy as np
from llvmlite import ir
from numba import types
from numba.extending import intrinsic
from numba.np.random import _constants as zc

# Codes are those of the model library (gimbalstab.model.friction, each law's ``code``).
FRICTION_NONE = -1  # T_f = 0
FRICTION_SMOOTHED_COULOMB = 0  # params (T_o in-oz, eps rad/s): T_f = T_o clip(dtheta / eps, -1, 1)
FRICTION_NPARAM = 8  # length of every law's (zero-padded) parameter vector

BASE_NONE = 0  # theta_dot_B = 0
BASE_MODAL = 1  # eq. (17) recursion in the kernel
BASE_RECORD = 2  # a given record of theta_dot_B per substep

# Layout of the per-run accumulator row (statistics over t >= discard, t < diverged_at).
ACC_N, ACC_LOS2, ACC_LOSMAX, ACC_GY2, ACC_U2, ACC_SAT = 0, 1, 2, 3, 4, 5
ACC_E2, ACC_FH, ACC_F, ACC_FH2, ACC_F2, ACC_FHF = 6, 7, 8, 9, 10, 11
N_ACC = 12

DIVERGENCE_RATE = 1e3  # rad/s, as in the reference loop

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


@numba.njit(cache=True, inline="always")
def friction_torque(
    code: int, p: tuple[float, ...], rel: float, s: float, h: float
) -> tuple[float, float]:  # pragma: no cover - compiled
    """Friction torque (in-oz) held over the next substep, and the law's next state.

    ``p`` holds the law's :data:`FRICTION_NPARAM` parameters, ``rel`` is the relative
    rate x1 - theta_dot_B (rad/s), ``s`` the law's scalar state (for Dahl or LuGre; the
    others pass it through) and ``h`` the substep length (s). See the module docstring
    for how to add a law.
    """
    if code == FRICTION_SMOOTHED_COULOMB:
        q = rel / p[1]
        return p[0] * (1.0 if q > 1.0 else -1.0 if q < -1.0 else q), s
    return 0.0, s


@numba.njit(cache=True, inline="always")
def _split_step(
    Phi_s: np.ndarray, Gamma_s: np.ndarray, x: np.ndarray, d_before: float, d_after: float, xm: np.ndarray
) -> None:  # pragma: no cover - compiled
    """One split substep in place: x <- Phi_a (Phi_b x + Gamma_b d_before) + Gamma_a d_after."""
    nx = x.shape[0]
    for i in range(nx):
        acc_i = 0.0
        for jj in range(nx):
            acc_i += Phi_s[0, i, jj] * x[jj]
        xm[i] = acc_i + Gamma_s[0, i] * d_before
    for i in range(nx):
        acc_i = 0.0
        for jj in range(nx):
            acc_i += Phi_s[1, i, jj] * xm[jj]
        x[i] = acc_i + Gamma_s[1, i] * d_after


@numba.njit(cache=True)
def _substeps5(  # noqa: PLR0913, PLR0915
    k: int, m: int, u: float, u_prev: float, js: int, split: int, kckt: float,
    fcode: int, fp: tuple[float, ...], fs: float, h: float,
    bmode: int, bsd: float, b_u64: int, b_dbl: int, b_st: int,
    Phi: np.ndarray, Gamma: np.ndarray, Phi_s: np.ndarray, Gamma_s: np.ndarray,
    x: np.ndarray, q: np.ndarray, base_c: np.ndarray,
    base_record: np.ndarray, rec_sub: int, sub: np.ndarray,
) -> tuple[float, float, float]:  # pragma: no cover - compiled
    """The substeps of one sample for a 5-state plant and a base filter of two mode pairs.

    Every state and gain lives in a register, and ``Phi x`` is summed as a tree (a shorter
    dependency chain than :func:`advance`'s generic loop; the results differ from it by
    rounding only). Substeps ``j < js`` see ``u_prev``; with ``split``, substep ``js`` is
    advanced in the two pieces of ``Phi_s``, ``Gamma_s``. Returns the friction and base
    rate at the first substep and the friction law's state.
    """
    P00, P01, P02, P03, P04 = Phi[0, 0], Phi[0, 1], Phi[0, 2], Phi[0, 3], Phi[0, 4]
    P10, P11, P12, P13, P14 = Phi[1, 0], Phi[1, 1], Phi[1, 2], Phi[1, 3], Phi[1, 4]
    P20, P21, P22, P23, P24 = Phi[2, 0], Phi[2, 1], Phi[2, 2], Phi[2, 3], Phi[2, 4]
    P30, P31, P32, P33, P34 = Phi[3, 0], Phi[3, 1], Phi[3, 2], Phi[3, 3], Phi[3, 4]
    P40, P41, P42, P43, P44 = Phi[4, 0], Phi[4, 1], Phi[4, 2], Phi[4, 3], Phi[4, 4]
    G0, G1, G2, G3, G4 = Gamma[0], Gamma[1], Gamma[2], Gamma[3], Gamma[4]
    x0, x1, x2, x3, x4 = x[0], x[1], x[2], x[3], x[4]
    rigid = (P03 == 0.0 and P04 == 0.0 and P13 == 0.0 and P14 == 0.0 and P23 == 0.0 and P24 == 0.0
             and P10 == 0.0 and P20 == 0.0)
    modal = bmode == BASE_MODAL
    c = np.zeros((6, 2))
    qq = np.zeros((2, 2))
    if modal:
        c[:, :] = base_c
        qq[:, :] = q
    lr0, lr1, li0, li1, br0, br1 = c[0, 0], c[0, 1], c[1, 0], c[1, 1], c[2, 0], c[2, 1]
    bi0, bi1, cr0, cr1, ci0, ci1 = c[3, 0], c[3, 1], c[4, 0], c[4, 1], c[5, 0], c[5, 1]
    qr0, qr1, qi0, qi1 = qq[0, 0], qq[0, 1], qq[1, 0], qq[1, 1]
    tf0, base0 = 0.0, 0.0
    xs, xm = np.empty(5), np.empty(5)
    for j in range(m):
        tb = 0.0
        if modal:  # theta_dot_B = Re(sum_i cv_i q_i), cv_i doubled for a conjugate pair
            tb = (tb + (cr0 * qr0 - ci0 * qi0)) + (cr1 * qr1 - ci1 * qi1)
        elif bmode == BASE_RECORD:
            tb = base_record[k * m + j]
        tf, fs = friction_torque(fcode, fp, x0 - tb, fs, h)
        if j == 0:
            tf0, base0 = tf, tb
        if rec_sub:
            sub[k * m + j] = x0
        d = kckt * (u if j >= js else u_prev) - tf
        if split and j == js:  # u_prev over the first piece, u over the second
            xs[0], xs[1], xs[2], xs[3], xs[4] = x0, x1, x2, x3, x4
            _split_step(Phi_s, Gamma_s, xs, kckt * u_prev - tf, kckt * u - tf, xm)
            y0, y1, y2, y3, y4 = xs[0], xs[1], xs[2], xs[3], xs[4]
        elif rigid:  # the gyro does not act on the body, and x1 does not drive the mode: skip exact zeros
            y0 = ((P00 * x0 + P01 * x1) + P02 * x2) + G0 * d
            y1 = (P11 * x1 + P12 * x2) + G1 * d
            y2 = (P21 * x1 + P22 * x2) + G2 * d
        else:
            y0 = ((P00 * x0 + P01 * x1) + (P02 * x2 + P03 * x3)) + (P04 * x4 + G0 * d)
            y1 = ((P10 * x0 + P11 * x1) + (P12 * x2 + P13 * x3)) + (P14 * x4 + G1 * d)
            y2 = ((P20 * x0 + P21 * x1) + (P22 * x2 + P23 * x3)) + (P24 * x4 + G2 * d)
        if not (split and j == js):
            y3 = ((P30 * x0 + P31 * x1) + (P32 * x2 + P33 * x3)) + (P34 * x4 + G3 * d)
            y4 = ((P40 * x0 + P41 * x1) + (P42 * x2 + P43 * x3)) + (P44 * x4 + G4 * d)
        x0, x1, x2, x3, x4 = y0, y1, y2, y3, y4
        if modal:  # q <- lam q + beta w, as scipy.signal.lfilter evaluates it
            w = bsd * standard_normal(b_u64, b_dbl, b_st)
            qr0, qi0 = (lr0 * qr0 - li0 * qi0) + br0 * w, (lr0 * qi0 + li0 * qr0) + bi0 * w
            qr1, qi1 = (lr1 * qr1 - li1 * qi1) + br1 * w, (lr1 * qi1 + li1 * qr1) + bi1 * w
    x[0], x[1], x[2], x[3], x[4] = x0, x1, x2, x3, x4
    if modal:
        q[0, 0], q[0, 1], q[1, 0], q[1, 1] = qr0, qr1, qi0, qi1
    return tf0, base0, fs


@numba.njit(cache=True)
def advance(  # noqa: PLR0913 - one flat signature keeps the kernel compiled once
    k0: int, k1: int, ints: np.ndarray, reals: np.ndarray,
    Phi: np.ndarray, Gamma: np.ndarray, Phi_s: np.ndarray, Gamma_s: np.ndarray, fric_p: np.ndarray,
    A_c: np.ndarray, B_c: np.ndarray, C_c: np.ndarray, D_c: np.ndarray, E_c: np.ndarray,
    F_c: np.ndarray, F_d: np.ndarray,
    base_c: np.ndarray, base_record: np.ndarray, gens: np.ndarray,
    x: np.ndarray, x_c: np.ndarray, q: np.ndarray, fric_s: np.ndarray, hold: np.ndarray,
    status: np.ndarray, acc: np.ndarray, out: np.ndarray, sub: np.ndarray,
) -> None:  # pragma: no cover - compiled
    """Advance one run over samples ``k0 <= k < k1``, updating its state arrays in place.

    Parameters
    ----------
    ints
        ``[substeps, friction code, base mode, has diagnostic, record outputs, record base,
        record substeps, switch substep j_s, split]``: substeps ``j < j_s`` see the previous
        sample's u; with ``split`` != 0, substep j_s is advanced in two pieces.
    reals
        ``[T, K_c K_T, error_gain, K_G, u_max, cmd amplitude (V), cmd start (s), discard (s),
        base drive sd, gyro noise sd (V), substep h (s)]``.
    Phi, Gamma
        Substep ZOH of the truth plant, (n_x, n_x) and (n_x,).
    Phi_s, Gamma_s
        (2, n_x, n_x) and (2, n_x): ZOH over the two pieces of the split substep (before
        and after t_k + delta); zeros when there is none.
    fric_p
        Friction law parameters, zero-padded to :data:`FRICTION_NPARAM`.
    A_c, B_c, C_c, D_c, E_c, F_c, F_d
        The fixed-gain form and its diagnostic row (F_c, F_d zero-length if none).
    base_c
        (6, n_b): Re/Im of the modal eigenvalues lam, input gains beta and output gains cv.
    base_record
        theta_dot_B per substep for ``BASE_RECORD`` (else empty).
    gens
        (2, 3) int: function and state addresses of the base and gyro-noise bit generators.
    x, x_c, q, fric_s
        Plant, controller, modal base (2, n_b: Re, Im) and friction (1,) states.
    hold
        ``[u_{k-1}]``: the control still applied until t_k + delta.
    status
        ``[diverged_at sample + 1 (0 if not)]``.
    acc
        The :data:`N_ACC` statistics accumulators.
    out
        (6, N) per-sample los_rate, control, friction, friction estimate, z, base rate; or
        (6, 0) when not recorded.
    sub
        x1 at every substep, or empty.
    """
    m, fcode, bmode, has_diag = ints[0], ints[1], ints[2], ints[3]
    rec, rec_base, rec_sub, js, split = ints[4], ints[5], ints[6], ints[7], ints[8]
    T, kckt, eg, kg, umax = reals[0], reals[1], reals[2], reals[3], reals[4]
    amp, start, discard, bsd, nsd, h = reals[5], reals[6], reals[7], reals[8], reals[9], reals[10]
    nx, nc, nb = x.shape[0], x_c.shape[0], q.shape[1]
    fp = (fric_p[0], fric_p[1], fric_p[2], fric_p[3], fric_p[4], fric_p[5], fric_p[6], fric_p[7])
    fs = fric_s[0]
    lr, li, br, bi, cr, ci = base_c[0], base_c[1], base_c[2], base_c[3], base_c[4], base_c[5]
    qr, qi = q[0], q[1]
    b_u64, b_dbl, b_st = gens[0, 0], gens[0, 1], gens[0, 2]
    n_u64, n_dbl, n_st = gens[1, 0], gens[1, 1], gens[1, 2]
    xn = np.empty(nx)
    xm = np.empty(nx)
    xcn = np.empty(nc)
    u_prev = hold[0]
    fast = nx == 5 and (bmode != BASE_MODAL or nb == 2)
    for k in range(k0, k1):
        t = k * T
        diverged = status[0] != 0
        cmd, z, u, u_lin, fhat, los, tf0, base0 = 0.0, 0.0, 0.0, 0.0, np.nan, 0.0, 0.0, 0.0
        if not diverged:
            cmd = amp if t >= start else 0.0
            v = nsd * standard_normal(n_u64, n_dbl, n_st) if nsd != 0.0 else 0.0
            z = eg * (cmd - kg * x[3]) + v
            # controller: u_lin = C_c x_c + D_c e; u = clip; x_c <- A_c x_c + B_c e + E_c (u - u_lin)
            for i in range(nc):
                u_lin += C_c[i] * x_c[i]
            u_lin = u_lin + (D_c[0] * z + D_c[1] * cmd)
            u = min(max(u_lin, -umax), umax)
            if has_diag:
                fhat = 0.0
                for i in range(nc):
                    fhat += F_c[i] * x_c[i]
                fhat = fhat + (F_d[0] * z + F_d[1] * cmd)
            for i in range(nc):
                acc_i = 0.0
                for j in range(nc):
                    acc_i += A_c[i, j] * x_c[j]
                xcn[i] = acc_i + (B_c[i, 0] * z + B_c[i, 1] * cmd) + E_c[i] * (u - u_lin)
            for i in range(nc):
                x_c[i] = xcn[i]
            los = x[0]
        if fast and not diverged:
            tf0, base0, fs = _substeps5(k, m, u, u_prev, js, split, kckt, fcode, fp, fs, h,
                                        bmode, bsd, b_u64, b_dbl, b_st, Phi, Gamma, Phi_s, Gamma_s,
                                        x, q, base_c, base_record, rec_sub, sub)
        for j in range(0 if fast and not diverged else m):
            # base rate: theta_dot_B = Re(sum_i cv_i q_i), in the reference's order
            tb = 0.0
            if bmode == BASE_MODAL:
                for i in range(nb):
                    tb = tb + (cr[i] * qr[i] - ci[i] * qi[i])
            elif bmode == BASE_RECORD:
                tb = base_record[k * m + j]
            if j == 0:
                base0 = tb
            if not diverged:
                tf, fs = friction_torque(fcode, fp, x[0] - tb, fs, h)
                if j == 0:
                    tf0 = tf
                if rec_sub:
                    sub[k * m + j] = x[0]
                if split and j == js:
                    _split_step(Phi_s, Gamma_s, x, kckt * u_prev - tf, kckt * u - tf, xm)
                else:
                    drive = kckt * (u if j >= js else u_prev) - tf
                    for i in range(nx):  # x <- Phi x + Gamma (K_c K_T u - T_f)
                        acc_i = 0.0
                        for jj in range(nx):
                            acc_i += Phi[i, jj] * x[jj]
                        xn[i] = acc_i + Gamma[i] * drive
                    for i in range(nx):
                        x[i] = xn[i]
            if bmode == BASE_MODAL:  # q <- lam q + beta w, as scipy.signal.lfilter evaluates it
                w = bsd * standard_normal(b_u64, b_dbl, b_st)
                for i in range(nb):
                    zr = lr[i] * qr[i] - li[i] * qi[i]
                    zi = lr[i] * qi[i] + li[i] * qr[i]
                    qr[i] = zr + br[i] * w
                    qi[i] = zi + bi[i] * w
            elif diverged:
                break
        if rec_base:
            out[5, k] = base0
        if not diverged:
            u_prev = u
        if diverged:
            if not rec_base or bmode == BASE_NONE:
                break
            continue
        if rec:
            out[0, k], out[1, k], out[2, k], out[3, k], out[4, k] = los, u, tf0, fhat, z
        if t >= discard - 1e-12:
            gy = cmd - z / eg
            acc[ACC_N] += 1.0
            acc[ACC_LOS2] += los * los
            acc[ACC_LOSMAX] = max(acc[ACC_LOSMAX], abs(los))
            acc[ACC_GY2] += gy * gy
            acc[ACC_U2] += u * u
            if abs(u) >= umax * (1.0 - 1e-12):
                acc[ACC_SAT] += 1.0
            e = fhat - tf0
            acc[ACC_E2] += e * e
            acc[ACC_FH] += fhat
            acc[ACC_F] += tf0
            acc[ACC_FH2] += fhat * fhat
            acc[ACC_F2] += tf0 * tf0
            acc[ACC_FHF] += fhat * tf0
        finite = True
        for i in range(nx):
            if not np.isfinite(x[i]):
                finite = False
        if not (finite and abs(x[0]) < DIVERGENCE_RATE):
            status[0] = k + 1
    fric_s[0] = fs
    hold[0] = u_prev


@numba.njit(cache=True, parallel=True)
def advance_batch(  # noqa: PLR0913
    k0: int, k1: int, ints: np.ndarray, reals: np.ndarray,
    Phi: np.ndarray, Gamma: np.ndarray, Phi_s: np.ndarray, Gamma_s: np.ndarray, fric_p: np.ndarray,
    A_c: np.ndarray, B_c: np.ndarray, C_c: np.ndarray, D_c: np.ndarray, E_c: np.ndarray,
    F_c: np.ndarray, F_d: np.ndarray,
    base_c: np.ndarray, base_record: np.ndarray, gens: np.ndarray,
    x: np.ndarray, x_c: np.ndarray, q: np.ndarray, fric_s: np.ndarray, hold: np.ndarray,
    status: np.ndarray, acc: np.ndarray, out: np.ndarray, sub: np.ndarray,
) -> None:  # pragma: no cover - compiled
    """:func:`advance` for every run r of a batch, in parallel; each argument gains a leading run axis."""
    for r in numba.prange(x.shape[0]):
        advance(
            k0, k1, ints[r], reals[r], Phi[r], Gamma[r], Phi_s[r], Gamma_s[r], fric_p[r],
            A_c[r], B_c[r], C_c[r], D_c[r], E_c[r], F_c[r], F_d[r],
            base_c[r], base_record[r], gens[r],
            x[r], x_c[r], q[r], fric_s[r], hold[r], status[r], acc[r], out[r], sub[r],
        )
