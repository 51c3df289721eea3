"""The substep loops of the compiled kernel: the general one and the default configuration's.

:func:`gimbalstab.sim.kernel.advance` calls one of them per sample: ``_substeps5`` for any
friction law, base-motion record or computation delay, ``_substeps_default`` for the default
configuration (smoothed Coulomb on the LOS rate, delay 0, eq. (17) base motion), which carries
no branch for the others. Both do the same operations in the same order.

A single run in the default configuration goes one better (``_base_block`` then
``_substeps_closed``). The base motion does not depend on the loop, so a sample's 64 base
rates are drawn first, in a loop of their own. Within one sample u is constant. While the
friction stays saturated at one sign, the smoothed Coulomb torque is constant too, so the
plant is linear, and its 64 substeps have a closed form: the state after them is
``Phi^m x + S_m Gamma d``. The kernel takes that closed form whenever the relative rate
stays beyond +-eps at all 64 substeps; that holds on about 94 % of the brassboard's
samples. It checks this with the LOS rate at each substep, ``(row 0 of Phi^j) x +
(row 0 of S_j Gamma) d``, a loop with no dependency between its iterations, so it
vectorises. Any other sample is stepped substep by substep, as before. The closed form
is exact: the results differ from stepping each substep by rounding only.

The kernel inlines this module's functions; :mod:`gimbalstab.sim.kernel_cache` drops numba's
cached kernel when any kernel module's source changes.
"""

from __future__ import annotations

import numba
import numpy as np

from gimbalstab.sim.kernel_friction import FRICTION_NONE, friction_torque
from gimbalstab.sim.kernel_layout import BASE_MODAL, BASE_RECORD, I_BMODE, I_FCODE, I_JS, I_LOS, I_M, I_REC_SUB, I_SPLIT, I_STICK, R_BSD, R_CG, R_H, R_KCKT, R_WA, R_WB
from gimbalstab.sim.kernel_rng import load_u64, pcg64_normal, standard_normal, store_u64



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
    k: int, u: float, u_prev: float, ints: np.ndarray, reals: np.ndarray, fp: tuple[float, ...], fs: float,
    b_u64: int, b_dbl: int, b_st: int,
    Phi: np.ndarray, Gamma: np.ndarray, Phi_s: np.ndarray, Gamma_s: np.ndarray, rel_rows: np.ndarray,
    x: np.ndarray, q: np.ndarray, base_c: np.ndarray, base_record: np.ndarray, sub: np.ndarray,
) -> tuple[float, float, float]:  # pragma: no cover - compiled
    """The substeps of one sample for a 5-state plant and a base filter of two mode pairs.

    Every state and gain lives in a register, and ``Phi x`` is summed as a tree (a shorter
    dependency chain than :func:`advance`'s generic loop; the results differ from it by
    rounding only). Substeps ``j < js`` see ``u_prev``; with ``split``, substep ``js`` is
    advanced in the two pieces of ``Phi_s``, ``Gamma_s``. Returns the friction and base
    rate at the first substep and the friction law's state.
    """
    m, fcode, bmode, rec_sub = ints[I_M], ints[I_FCODE], ints[I_BMODE], ints[I_REC_SUB]
    js, split = ints[I_JS], ints[I_SPLIT]
    los_row, sticks = ints[I_LOS], ints[I_STICK]
    rel_sub = rec_sub and sub.shape[0] > 1
    kckt, bsd, h = reals[R_KCKT], reals[R_BSD], reals[R_H]
    cg, wb, wa = reals[R_CG], reals[R_WB], reals[R_WA]
    P00, P01, P02, P03, P04 = Phi[0, 0], Phi[0, 1], Phi[0, 2], Phi[0, 3], Phi[0, 4]
    P10, P11, P12, P13, P14 = Phi[1, 0], Phi[1, 1], Phi[1, 2], Phi[1, 3], Phi[1, 4]
    P20, P21, P22, P23, P24 = Phi[2, 0], Phi[2, 1], Phi[2, 2], Phi[2, 3], Phi[2, 4]
    P30, P31, P32, P33, P34 = Phi[3, 0], Phi[3, 1], Phi[3, 2], Phi[3, 3], Phi[3, 4]
    P40, P41, P42, P43, P44 = Phi[4, 0], Phi[4, 1], Phi[4, 2], Phi[4, 3], Phi[4, 4]
    G0, G1, G2, G3, G4 = Gamma[0], Gamma[1], Gamma[2], Gamma[3], Gamma[4]
    c0, c1, c2, c3, c4 = rel_rows[0, 0], rel_rows[0, 1], rel_rows[0, 2], rel_rows[0, 3], rel_rows[0, 4]
    s0, s1, s2, s3, s4 = rel_rows[1, 0], rel_rows[1, 1], rel_rows[1, 2], rel_rows[1, 3], rel_rows[1, 4]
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
        tb, tb_next = 0.0, 0.0
        if modal:  # theta_dot_B = Re(sum_i cv_i q_i), cv_i doubled for a conjugate pair
            tb = (tb + (cr0 * qr0 - ci0 * qi0)) + (cr1 * qr1 - ci1 * qi1)
            # q <- lam q + beta w, as scipy.signal.lfilter evaluates it
            w = bsd * standard_normal(b_u64, b_dbl, b_st)
            nr0, ni0 = (lr0 * qr0 - li0 * qi0) + br0 * w, (lr0 * qi0 + li0 * qr0) + bi0 * w
            nr1, ni1 = (lr1 * qr1 - li1 * qi1) + br1 * w, (lr1 * qi1 + li1 * qr1) + bi1 * w
            if sticks:
                tb_next = (0.0 + (cr0 * nr0 - ci0 * ni0)) + (cr1 * nr1 - ci1 * ni1)
            qr0, qi0, qr1, qi1 = nr0, ni0, nr1, ni1
        elif bmode == BASE_RECORD:
            tb, tb_next = base_record[k * m + j], base_record[k * m + j + 1]
        tf = 0.0
        if fcode != FRICTION_NONE:
            if los_row:
                rel = x0 - tb
            else:
                rel = ((((c0 * x0 + c1 * x1) + c2 * x2) + c3 * x3) + c4 * x4) - tb
            stick = 0.0
            if sticks:
                drive = kckt * (wb * u_prev + wa * u) if split and j == js else kckt * (u if j >= js else u_prev)
                stick = drive + (((((s0 * x0 + s1 * x1) + s2 * x2) + s3 * x3) + s4 * x4) - tb_next) / cg
            tf, fs = friction_torque(fcode, fp, rel, fs, h, stick)
            if rel_sub:
                sub[1, k * m + j], sub[2, k * m + j] = rel, tf
        if j == 0:
            tf0, base0 = tf, tb
        if rec_sub:
            sub[0, k * m + j] = x0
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
    x[0], x[1], x[2], x[3], x[4] = x0, x1, x2, x3, x4
    if modal:
        q[0, 0], q[0, 1], q[1, 0], q[1, 1] = qr0, qr1, qi0, qi1
    return tf0, base0, fs


@numba.njit(cache=True)
def _substeps_default(  # noqa: PLR0913
    u: float, reals: np.ndarray, fp: tuple[float, ...], gen: np.ndarray,
    Phi: np.ndarray, Gamma: np.ndarray, x: np.ndarray, q: np.ndarray, base_c: np.ndarray, m: int, tb: np.ndarray,
) -> tuple[float, float]:  # pragma: no cover - compiled
    """:func:`_substeps5` for the default configuration only, with no branch for any other.

    Smoothed Coulomb friction on the LOS rate x1, no computation delay (every substep sees
    u), eq. (17) base motion with two mode pairs, the rigid pattern of zeros in Phi and no
    substep record. The base rates come first (:func:`_base_block`: the base motion does
    not depend on the loop), then the plant's substeps (:func:`_rigid_steps`); the
    operations and their order are those of :func:`_substeps5`, so the results are the
    same bit for bit. ``tb`` is scratch of length m. Returns the friction and base rate at
    the first substep.
    """
    _base_block(m, reals[R_BSD], base_c, q, gen, tb)
    return _rigid_steps(u, reals, fp, Phi, Gamma, x, tb, m), tb[0]


@numba.njit(cache=True, inline="always")
def _rigid_steps(
    u: float, reals: np.ndarray, fp: tuple[float, ...], Phi: np.ndarray, Gamma: np.ndarray, x: np.ndarray,
    tb: np.ndarray, m: int,
) -> float:  # pragma: no cover - compiled
    """m substeps of the rigid 5-state plant, smoothed Coulomb friction on ``x1 - tb[j]``; the first torque."""
    t_o, eps = fp[0], fp[1]
    drive = reals[R_KCKT] * u
    P00, P01, P02 = Phi[0, 0], Phi[0, 1], Phi[0, 2]
    P11, P12, P21, P22 = Phi[1, 1], Phi[1, 2], Phi[2, 1], Phi[2, 2]
    P30, P31, P32, P33, P34 = Phi[3, 0], Phi[3, 1], Phi[3, 2], Phi[3, 3], Phi[3, 4]
    P40, P41, P42, P43, P44 = Phi[4, 0], Phi[4, 1], Phi[4, 2], Phi[4, 3], Phi[4, 4]
    G0, G1, G2, G3, G4 = Gamma[0], Gamma[1], Gamma[2], Gamma[3], Gamma[4]
    x0, x1, x2, x3, x4 = x[0], x[1], x[2], x[3], x[4]
    tf0 = 0.0
    for j in range(m):
        s = (x0 - tb[j]) / eps
        tf = t_o * (1.0 if s > 1.0 else -1.0 if s < -1.0 else s)
        if j == 0:
            tf0 = tf
        d = drive - tf
        y0 = ((P00 * x0 + P01 * x1) + P02 * x2) + G0 * d
        y1 = (P11 * x1 + P12 * x2) + G1 * d
        y2 = (P21 * x1 + P22 * x2) + G2 * d
        y3 = ((P30 * x0 + P31 * x1) + (P32 * x2 + P33 * x3)) + (P34 * x4 + G3 * d)
        y4 = ((P40 * x0 + P41 * x1) + (P42 * x2 + P43 * x3)) + (P44 * x4 + G4 * d)
        x0, x1, x2, x3, x4 = y0, y1, y2, y3, y4
    x[0], x[1], x[2], x[3], x[4] = x0, x1, x2, x3, x4
    return tf0


@numba.njit(cache=True, inline="always")
def _base_block(
    m: int, bsd: float, base_c: np.ndarray, q: np.ndarray, gen: np.ndarray, tb: np.ndarray
) -> None:  # pragma: no cover - compiled
    """One sample's eq. (17) base rates ``tb[:m]``, and q advanced over it.

    The operations and the deviates of :func:`_substeps_default`'s base recursion, so the
    base rate is the same bit for bit. (Stepping it in blocks, ``z <- A^L z + ...``,
    would vectorise, but the filter's poles sit within 1e-4 of 1 at the substep rate,
    so the last-bit change of A^L moves the base rate by about 1e-12 of its peak.)
    ``gen`` is a row of the generator addresses; with a PCG64 (``gen[3] != 0``) the
    generator is stepped in registers here.
    """
    lr0, lr1, li0, li1, br0, br1 = base_c[0, 0], base_c[0, 1], base_c[1, 0], base_c[1, 1], base_c[2, 0], base_c[2, 1]
    bi0, bi1, cr0, cr1, ci0, ci1 = base_c[3, 0], base_c[3, 1], base_c[4, 0], base_c[4, 1], base_c[5, 0], base_c[5, 1]
    qr0, qr1, qi0, qi1 = q[0, 0], q[0, 1], q[1, 0], q[1, 1]
    pcg = gen[3]
    if pcg != 0:
        lo, hi, il, ih = load_u64(pcg), load_u64(pcg + 8), load_u64(pcg + 16), load_u64(pcg + 24)
        for j in range(m):
            tb[j] = (0.0 + (cr0 * qr0 - ci0 * qi0)) + (cr1 * qr1 - ci1 * qi1)
            g, hi, lo = pcg64_normal(hi, lo, ih, il)
            w = bsd * g
            nr0, ni0 = (lr0 * qr0 - li0 * qi0) + br0 * w, (lr0 * qi0 + li0 * qr0) + bi0 * w
            nr1, ni1 = (lr1 * qr1 - li1 * qi1) + br1 * w, (lr1 * qi1 + li1 * qr1) + bi1 * w
            qr0, qi0, qr1, qi1 = nr0, ni0, nr1, ni1
        store_u64(pcg, lo)
        store_u64(pcg + 8, hi)
    else:
        for j in range(m):
            tb[j] = (0.0 + (cr0 * qr0 - ci0 * qi0)) + (cr1 * qr1 - ci1 * qi1)
            w = bsd * standard_normal(gen[0], gen[1], gen[2])
            nr0, ni0 = (lr0 * qr0 - li0 * qi0) + br0 * w, (lr0 * qi0 + li0 * qr0) + bi0 * w
            nr1, ni1 = (lr1 * qr1 - li1 * qi1) + br1 * w, (lr1 * qi1 + li1 * qr1) + bi1 * w
            qr0, qi0, qr1, qi1 = nr0, ni0, nr1, ni1
    q[0, 0], q[0, 1], q[1, 0], q[1, 1] = qr0, qr1, qi0, qi1


@numba.njit(cache=True, inline="always")
def _substeps_closed(  # noqa: PLR0913
    u: float, reals: np.ndarray, fp: tuple[float, ...], Phi: np.ndarray, Gamma: np.ndarray, blk: np.ndarray,
    x: np.ndarray, tb: np.ndarray, m: int,
) -> tuple[float, float, bool]:  # pragma: no cover - compiled
    """The plant over one sample of the default configuration, given its base rates ``tb[:m]``.

    In closed form (``blk``, :func:`gimbalstab.sim.packing.closed_form_blocks`) when the
    relative rate stays beyond +-eps at every substep, else substep by substep
    (:func:`_rigid_steps`, :func:`_substeps_default`'s operations). Returns the friction and base rate at the
    first substep, and whether the closed form was taken.
    """
    t_o, eps = fp[0], fp[1]
    drive = reals[R_KCKT] * u
    x0, x1, x2, x3, x4 = x[0], x[1], x[2], x[3], x[4]
    rel = x0 - tb[0]
    sgn = 1.0 if rel > eps else -1.0 if rel < -eps else 0.0
    if sgn != 0.0:
        tf = sgn * t_o
        d = drive - tf
        bad = 0
        for j in range(1, m):  # the rigid pattern: row 0 of Phi^j has zeros in columns 3 and 4
            los_j = ((blk[0, j] * x0 + blk[1, j] * x1) + blk[2, j] * x2) + blk[5, j] * d
            bad |= int(sgn * (los_j - tb[j]) <= eps)
        if bad == 0:
            for r in range(5):
                c = m + r
                x[r] = ((((blk[0, c] * x0 + blk[1, c] * x1) + blk[2, c] * x2) + blk[3, c] * x3)
                        + blk[4, c] * x4) + blk[5, c] * d
            return tf, tb[0], True
    return _rigid_steps(u, reals, fp, Phi, Gamma, x, tb, m), tb[0], False
