"""Batches of default-configuration runs, :data:`LANES` at a time, vectorised across runs.

A batch run in the default configuration (the one :func:`gimbalstab.sim.kernel_substeps._substeps_default`
serves: smoothed Coulomb friction on the LOS rate, no computation delay, eq. (17) base
motion with two mode pairs, white gyro noise, the rigid 5-state plant, no substep
record) is advanced here together with :data:`LANES` - 1 others: their states and
coefficients sit side by side (one row per quantity, one column per run), so the
compiler can step all of them with one vector instruction per operation. Each lane does
exactly the operations of :func:`gimbalstab.sim.kernel.advance` in the same order, so
every run's result is the same bit for bit; only the normal deviates are drawn one run
at a time, from each run's own bit generator.

A block stops at the first sample after which one of its runs has diverged; its runs then
finish on :func:`~gimbalstab.sim.kernel.advance` (a run's whole state lives in its arrays).
Runs that are not in the default configuration, and the last fewer than :data:`LANES`,
run on :func:`~gimbalstab.sim.kernel.advance` from the start.
"""

from __future__ import annotations

import numba
import numpy as np

from gimbalstab.sim.kernel import (
    ACC_E2,
    ACC_F,
    ACC_F2,
    ACC_FH,
    ACC_FH2,
    ACC_FHF,
    ACC_GY2,
    ACC_LOS2,
    ACC_LOSMAX,
    ACC_N,
    ACC_SAT,
    ACC_U2,
    BASE_MODAL,
    DIVERGENCE_RATE,
    FRICTION_SMOOTHED_COULOMB,
    GYRO_DRAW,
    I_BMODE,
    I_DIAG,
    I_FCODE,
    I_GMODE,
    I_GYRO,
    I_JS,
    I_LOS,
    I_M,
    I_REC,
    I_REC_BASE,
    I_REC_SUB,
    I_SPLIT,
    I_STICK,
    R_AMP,
    R_BSD,
    R_DISCARD,
    R_EG,
    R_KCKT,
    R_KG,
    R_NSD,
    R_START,
    R_T,
    R_UMAX,
    advance,
)
from gimbalstab.sim.kernel_rng import fill_scaled_normal, standard_normal

LANES = 16  # runs per block: enough for the loop vectoriser (four AVX2 registers of doubles)

# Offsets of the rows of a block's flat coefficient table (one column per lane).
_P00, _P01, _P02, _P11, _P12, _P21, _P22 = (LANES * i for i in range(7))
_P30, _P31, _P32, _P33, _P34, _P40, _P41, _P42, _P43, _P44 = (LANES * i for i in range(7, 17))
_G0, _G1, _G2, _G3, _G4 = (LANES * i for i in range(17, 22))
_LR0, _LR1, _LI0, _LI1, _BR0, _BR1, _BI0, _BI1, _CR0, _CR1, _CI0, _CI1 = (LANES * i for i in range(22, 34))
_BSD, _TO, _EPS = (LANES * i for i in range(34, 37))
_NCOEF = 37
# ... and of its state table: x1..x5, Re q1, Re q2, Im q1, Im q2; and of the first substep's friction, base rate.
_X0, _X1, _X2, _X3, _X4, _QR0, _QR1, _QI0, _QI1 = (LANES * i for i in range(9))
_NSTATE = 9
_TF0, _TB0 = 0, LANES


@numba.njit(cache=True)
def in_default_case(ints: np.ndarray, Phi: np.ndarray, fric_p: np.ndarray, nb: int) -> bool:  # pragma: no cover
    """Whether one run is in the configuration a block serves (see the module docstring)."""
    return (Phi.shape[0] == 5 and nb == 2 and ints[I_FCODE] == FRICTION_SMOOTHED_COULOMB and ints[I_LOS] != 0
            and ints[I_STICK] == 0 and ints[I_BMODE] == BASE_MODAL and ints[I_JS] == 0 and ints[I_SPLIT] == 0
            and ints[I_REC_SUB] == 0 and ints[I_GMODE] == GYRO_DRAW and ints[I_GYRO] == 3 and fric_p[1] > 0.0
            and Phi[0, 3] == 0.0 and Phi[0, 4] == 0.0 and Phi[1, 0] == 0.0 and Phi[1, 3] == 0.0
            and Phi[1, 4] == 0.0 and Phi[2, 0] == 0.0 and Phi[2, 3] == 0.0 and Phi[2, 4] == 0.0)


@numba.njit(cache=True, error_model="numpy")
def _substeps_block(m: int, cf: np.ndarray, drive: np.ndarray, st: np.ndarray, w: np.ndarray,
                    first: np.ndarray) -> None:  # pragma: no cover - compiled
    """The ``m`` substeps of one sample for every lane: ``_substeps_default``'s operations, lane by lane.

    Flat row-major tables, one row per quantity and :data:`LANES` columns (flat, so the
    vectoriser sees the rows cannot overlap): ``cf`` the coefficients (``_P00`` ...),
    ``st`` the state (x1..x5, Re q1, Re q2, Im q1, Im q2), ``first`` the friction and base
    rate at the first substep; ``w`` (m, LANES) is the scaled base drive.
    """
    for r in range(LANES):  # substep 0's friction and base rate, before the state moves
        tb = ((0.0 + (cf[_CR0 + r] * st[_QR0 + r] - cf[_CI0 + r] * st[_QI0 + r]))
              + (cf[_CR1 + r] * st[_QR1 + r] - cf[_CI1 + r] * st[_QI1 + r]))
        s = (st[_X0 + r] - tb) / cf[_EPS + r]
        first[_TF0 + r] = cf[_TO + r] * (1.0 if s > 1.0 else -1.0 if s < -1.0 else s)
        first[_TB0 + r] = tb
    for j in range(m):
        for r in range(LANES):
            qr0, qr1, qi0, qi1 = st[_QR0 + r], st[_QR1 + r], st[_QI0 + r], st[_QI1 + r]
            x0, x1, x2, x3, x4 = st[_X0 + r], st[_X1 + r], st[_X2 + r], st[_X3 + r], st[_X4 + r]
            lr0, lr1, li0, li1 = cf[_LR0 + r], cf[_LR1 + r], cf[_LI0 + r], cf[_LI1 + r]
            br0, br1, bi0, bi1 = cf[_BR0 + r], cf[_BR1 + r], cf[_BI0 + r], cf[_BI1 + r]
            cr0, cr1, ci0, ci1 = cf[_CR0 + r], cf[_CR1 + r], cf[_CI0 + r], cf[_CI1 + r]
            P00, P01, P02, P11, P12, P21, P22 = (cf[_P00 + r], cf[_P01 + r], cf[_P02 + r], cf[_P11 + r], cf[_P12 + r],
                                                 cf[_P21 + r], cf[_P22 + r])
            P30, P31, P32, P33, P34 = cf[_P30 + r], cf[_P31 + r], cf[_P32 + r], cf[_P33 + r], cf[_P34 + r]
            P40, P41, P42, P43, P44 = cf[_P40 + r], cf[_P41 + r], cf[_P42 + r], cf[_P43 + r], cf[_P44 + r]
            G0, G1, G2, G3, G4 = cf[_G0 + r], cf[_G1 + r], cf[_G2 + r], cf[_G3 + r], cf[_G4 + r]
            t_o, eps, dr, wj = cf[_TO + r], cf[_EPS + r], drive[r], w[j, r]
            tb = (0.0 + (cr0 * qr0 - ci0 * qi0)) + (cr1 * qr1 - ci1 * qi1)
            nr0, ni0 = (lr0 * qr0 - li0 * qi0) + br0 * wj, (lr0 * qi0 + li0 * qr0) + bi0 * wj
            nr1, ni1 = (lr1 * qr1 - li1 * qi1) + br1 * wj, (lr1 * qi1 + li1 * qr1) + bi1 * wj
            s = (x0 - tb) / eps
            tf = t_o * (1.0 if s > 1.0 else -1.0 if s < -1.0 else s)
            d = dr - tf
            y0 = ((P00 * x0 + P01 * x1) + P02 * x2) + G0 * d
            y1 = (P11 * x1 + P12 * x2) + G1 * d
            y2 = (P21 * x1 + P22 * x2) + G2 * d
            y3 = ((P30 * x0 + P31 * x1) + (P32 * x2 + P33 * x3)) + (P34 * x4 + G3 * d)
            y4 = ((P40 * x0 + P41 * x1) + (P42 * x2 + P43 * x3)) + (P44 * x4 + G4 * d)
            st[_X0 + r], st[_X1 + r], st[_X2 + r], st[_X3 + r], st[_X4 + r] = y0, y1, y2, y3, y4
            st[_QR0 + r], st[_QR1 + r], st[_QI0 + r], st[_QI1 + r] = nr0, nr1, ni0, ni1


@numba.njit(cache=True)
def _advance_block(  # noqa: PLR0913, PLR0915
    k0: int, k1: int, rs: np.ndarray, ints: np.ndarray, reals: np.ndarray, Phi: np.ndarray, Gamma: np.ndarray,
    fric_p: np.ndarray, A_c: np.ndarray, B_c: np.ndarray, C_c: np.ndarray, D_c: np.ndarray, E_c: np.ndarray,
    F_c: np.ndarray, F_d: np.ndarray, base_c: np.ndarray, gens: np.ndarray,
    x: np.ndarray, x_c: np.ndarray, q: np.ndarray, hold: np.ndarray, status: np.ndarray, acc: np.ndarray,
    out: np.ndarray,
) -> int:  # pragma: no cover - compiled
    """Advance the :data:`LANES` runs ``rs`` over samples ``k0 <= k < k1`` as :func:`advance` would.

    Returns the sample reached: ``k1``, or the sample after the first one at whose end a
    run had diverged (the caller finishes the block's runs from there one by one).
    """
    m = ints[rs[0], I_M]
    nc = x_c.shape[1]
    cf = np.empty(_NCOEF * LANES)
    st = np.empty(_NSTATE * LANES)
    for r in range(LANES):
        i, P, G, bc = rs[r], Phi[rs[r]], Gamma[rs[r]], base_c[rs[r]]
        cf[_P00 + r], cf[_P01 + r], cf[_P02 + r] = P[0, 0], P[0, 1], P[0, 2]
        cf[_P11 + r], cf[_P12 + r], cf[_P21 + r], cf[_P22 + r] = P[1, 1], P[1, 2], P[2, 1], P[2, 2]
        cf[_P30 + r], cf[_P31 + r], cf[_P32 + r] = P[3, 0], P[3, 1], P[3, 2]
        cf[_P33 + r], cf[_P34 + r], cf[_P40 + r] = P[3, 3], P[3, 4], P[4, 0]
        cf[_P41 + r], cf[_P42 + r], cf[_P43 + r], cf[_P44 + r] = P[4, 1], P[4, 2], P[4, 3], P[4, 4]
        cf[_G0 + r], cf[_G1 + r], cf[_G2 + r], cf[_G3 + r], cf[_G4 + r] = G[0], G[1], G[2], G[3], G[4]
        cf[_LR0 + r], cf[_LR1 + r], cf[_LI0 + r], cf[_LI1 + r] = bc[0, 0], bc[0, 1], bc[1, 0], bc[1, 1]
        cf[_BR0 + r], cf[_BR1 + r], cf[_BI0 + r], cf[_BI1 + r] = bc[2, 0], bc[2, 1], bc[3, 0], bc[3, 1]
        cf[_CR0 + r], cf[_CR1 + r], cf[_CI0 + r], cf[_CI1 + r] = bc[4, 0], bc[4, 1], bc[5, 0], bc[5, 1]
        cf[_BSD + r], cf[_TO + r], cf[_EPS + r] = reals[i, R_BSD], fric_p[i, 0], fric_p[i, 1]
        for s in range(5):
            st[LANES * s + r] = x[i, s]
        st[_QR0 + r], st[_QR1 + r], st[_QI0 + r], st[_QI1 + r] = q[i, 0, 0], q[i, 0, 1], q[i, 1, 0], q[i, 1, 1]
    w = np.empty((m, LANES))
    first = np.zeros(2 * LANES)
    drive = np.empty(LANES)
    us, cmds, zs, fhats, loss = np.empty(LANES), np.empty(LANES), np.empty(LANES), np.empty(LANES), np.empty(LANES)
    xcn = np.empty(nc)
    k_end = k1
    for k in range(k0, k1):
        for r in range(LANES):  # the sample instant t_k, as advance computes it
            i = rs[r]
            T, eg, kg, umax = reals[i, R_T], reals[i, R_EG], reals[i, R_KG], reals[i, R_UMAX]
            t = k * T
            cmd = reals[i, R_AMP] if t >= reals[i, R_START] else 0.0
            nsd = reals[i, R_NSD]
            v = nsd * standard_normal(gens[i, 1, 0], gens[i, 1, 1], gens[i, 1, 2]) if nsd != 0.0 else 0.0
            z = eg * (cmd - kg * st[_X3 + r]) + v
            u_lin = 0.0
            for c in range(nc):
                u_lin += C_c[i, c] * x_c[i, c]
            u_lin = u_lin + (D_c[i, 0] * z + D_c[i, 1] * cmd)
            u = min(max(u_lin, -umax), umax)
            fhat = np.nan
            if ints[i, I_DIAG]:
                fhat = 0.0
                for c in range(nc):
                    fhat += F_c[i, c] * x_c[i, c]
                fhat = fhat + (F_d[i, 0] * z + F_d[i, 1] * cmd)
            for a in range(nc):
                acc_a = 0.0
                for c in range(nc):
                    acc_a += A_c[i, a, c] * x_c[i, c]
                xcn[a] = acc_a + (B_c[i, a, 0] * z + B_c[i, a, 1] * cmd) + E_c[i, a] * (u - u_lin)
            for a in range(nc):
                x_c[i, a] = xcn[a]
            us[r], cmds[r], zs[r], fhats[r], loss[r] = u, cmd, z, fhat, st[_X0 + r]
            drive[r] = reals[i, R_KCKT] * u
            fill_scaled_normal(gens[i, 0], cf[_BSD + r], w[:, r])
        _substeps_block(m, cf, drive, st, w, first)
        diverged = False
        for r in range(LANES):  # the end of the sample, as advance records it
            i = rs[r]
            u, cmd, z, fhat, los, tf0 = us[r], cmds[r], zs[r], fhats[r], loss[r], first[_TF0 + r]
            t = k * reals[i, R_T]
            if ints[i, I_REC_BASE]:
                out[i, 5, k] = first[_TB0 + r]
            if ints[i, I_REC]:
                out[i, 0, k], out[i, 1, k], out[i, 2, k], out[i, 3, k], out[i, 4, k] = los, u, tf0, fhat, z
            if t >= reals[i, R_DISCARD] - 1e-12:
                a = acc[i]
                gy = cmd - z / reals[i, R_EG]
                a[ACC_N] += 1.0
                a[ACC_LOS2] += los * los
                a[ACC_LOSMAX] = max(a[ACC_LOSMAX], abs(los))
                a[ACC_GY2] += gy * gy
                a[ACC_U2] += u * u
                if abs(u) >= reals[i, R_UMAX] * (1.0 - 1e-12):
                    a[ACC_SAT] += 1.0
                e = fhat - tf0
                a[ACC_E2] += e * e
                a[ACC_FH] += fhat
                a[ACC_F] += tf0
                a[ACC_FH2] += fhat * fhat
                a[ACC_F2] += tf0 * tf0
                a[ACC_FHF] += fhat * tf0
            finite = True
            for s in range(5):
                if not np.isfinite(st[LANES * s + r]):
                    finite = False
            if not (finite and abs(st[_X0 + r]) < DIVERGENCE_RATE):
                status[i, 0] = k + 1
                diverged = True
        if diverged:
            k_end = k + 1
            break
    for r in range(LANES):
        i = rs[r]
        for s in range(5):
            x[i, s] = st[LANES * s + r]
        q[i, 0, 0], q[i, 0, 1], q[i, 1, 0], q[i, 1, 1] = st[_QR0 + r], st[_QR1 + r], st[_QI0 + r], st[_QI1 + r]
        if k_end > k0:
            hold[i, 0] = us[r]
    return k_end


@numba.njit(cache=True, parallel=True)
def advance_batch(  # noqa: PLR0913
    k0: int, k1: int, ints: np.ndarray, reals: np.ndarray,
    Phi: np.ndarray, Gamma: np.ndarray, Phi_s: np.ndarray, Gamma_s: np.ndarray, rel_rows: np.ndarray,
    blk: np.ndarray, fric_p: np.ndarray,
    A_c: np.ndarray, B_c: np.ndarray, C_c: np.ndarray, D_c: np.ndarray, E_c: np.ndarray,
    F_c: np.ndarray, F_d: np.ndarray,
    base_c: np.ndarray, base_record: np.ndarray, gyro_record: np.ndarray, gens: np.ndarray,
    x: np.ndarray, x_c: np.ndarray, q: np.ndarray, fric_s: np.ndarray, hold: np.ndarray,
    status: np.ndarray, acc: np.ndarray, out: np.ndarray, sub: np.ndarray,
) -> None:  # pragma: no cover - compiled
    """:func:`gimbalstab.sim.kernel.advance_batch`, with default-configuration runs in blocks of :data:`LANES`."""
    R = x.shape[0]
    nb = q.shape[2]
    blocked = np.zeros(R, dtype=np.bool_)
    members = np.empty(R, dtype=np.int64)
    n = 0
    for r in range(R):
        if status[r, 0] == 0 and in_default_case(ints[r], Phi[r], fric_p[r], nb) and ints[r, I_M] == ints[0, I_M]:
            members[n] = r
            n += 1
    nblocks = n // LANES
    for b in range(nblocks * LANES):
        blocked[members[b]] = True
    singles = np.empty(R - nblocks * LANES, dtype=np.int64)
    s = 0
    for r in range(R):
        if not blocked[r]:
            singles[s] = r
            s += 1
    for item in numba.prange(nblocks + singles.shape[0]):
        if item < nblocks:
            rs = members[item * LANES:(item + 1) * LANES]
            kk = _advance_block(k0, k1, rs, ints, reals, Phi, Gamma, fric_p, A_c, B_c, C_c, D_c, E_c, F_c, F_d,
                                base_c, gens, x, x_c, q, hold, status, acc, out)
            todo = rs if kk < k1 else rs[:0]
        else:
            kk = k0
            todo = singles[item - nblocks:item - nblocks + 1]
        for r in todo:
            advance(
                kk, k1, ints[r], reals[r], Phi[r], Gamma[r], Phi_s[r], Gamma_s[r], rel_rows[r], blk[r], fric_p[r],
                A_c[r], B_c[r], C_c[r], D_c[r], E_c[r], F_c[r], F_d[r],
                base_c[r], base_record[r], gyro_record[r], gens[r],
                x[r], x_c[r], q[r], fric_s[r], hold[r], status[r], acc[r], out[r], sub[r],
            )
