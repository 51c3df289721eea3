"""The compiled closed loop (numba): the fast path of :mod:`gimbalstab.sim.loop`.

It runs the same sampled-data loop as the NumPy reference, with the same conventions
(docs/model.md) and the same random numbers, for any controller in the fixed-gain form
of docs/architecture.md:

* at t_k: ``z = error_gain (cmd - K_G measure(x_g)) + v_k``, with x_g the state the gyro
  reads (``I_GYRO``) and the gyro's reading ``measure(x_g) = x_g`` (white gyro: v_k drawn in the kernel) or
  ``Q((1 + s) x_g + rate_error_k)`` (inertial gyro: v_k and rate_error_k drawn up front by
  the model, Q rounding to the rate quantum); ``u_lin = C_c x_c + D_c [z, cmd]``;
  ``u = clip(u_lin)``; the diagnostic ``F_c x_c + F_d [z, cmd]``; then
  ``x_c <- A_c x_c + B_c [z, cmd] + E_c (u - u_lin)``;
* ``substeps`` exact ZOH steps ``x <- Phi x + Gamma (K_c K_T u - T_f)``, with the friction
  law (:mod:`gimbalstab.sim.kernel_friction`) stepped on the relative rate
  ``c . x - theta_dot_B`` and its torque held over each substep (Karnopp reads the stick
  torque of :func:`gimbalstab.model.friction.stick_torque`); with a computation delay
  delta, the substeps before t_k + delta see the previous sample's u, and a substep that
  contains t_k + delta is advanced in two exact ZOH pieces (``Phi_s``, ``Gamma_s``);
* the base rate theta_dot_B from eq. (17) in the modal coordinates of
  :meth:`gimbalstab.model.basemotion.ShapedBaseMotion.generate`, one complex
  first-order recursion per eigenvalue (one per conjugate pair, its output doubled), or
  any other base-motion model's record, given per substep boundary;
* the normal deviates drawn inside the kernel from the very bit generators that the
  reference would use (:mod:`gimbalstab.sim.kernel_rng`), so both paths see the same numbers.

The default configuration (smoothed Coulomb friction on the LOS rate, no computation
delay, eq. (17) base motion, white gyro noise, the rigid 5-state plant) runs a substep
loop of its own, :func:`~gimbalstab.sim.kernel_substeps._substeps_default`, selected once per call, so it carries no
branch for the other laws or the split substep: its one dependency chain per substep
(relative rate, the division by eps, the torque, the next LOS rate) then sets the pace.
A single run (``I_CLOSED``, set by :func:`gimbalstab.sim.batch.simulate_compiled`) goes
further: each sample's base rates come first, from :mod:`gimbalstab.sim.kernel_base` (bit
for bit the same), and a sample whose friction stays saturated is one closed-form step
(:func:`~gimbalstab.sim.kernel_substeps._substeps_closed`); batches step every substep.

A run is resumable: its whole state lives in arrays (see :data:`N_ACC`), so a long run
can be advanced in chunks (for progress reports) with results identical to one call.

Adding a friction law
---------------------
A law is an integer code plus a float parameter vector plus an optional scalar state
(for laws with internal state, e.g. Dahl or LuGre). To add one:

1. give it a code in :mod:`gimbalstab.sim.kernel_friction` (``FRICTION_*`` and
   ``FRICTION_CODES``), the ``code`` of its class in :mod:`gimbalstab.model.friction`,
   whose docstring tables the parameter layouts;
2. add its branch to :func:`~gimbalstab.sim.kernel_friction.friction_torque`, which
   returns the torque (in-oz) held over the next substep of length ``h`` and the state;
3. add it to the kernel-versus-reference tests (the packing reads ``law.code`` and
   ``law.params``, :func:`gimbalstab.sim.packing.friction_arrays`).
"""

from __future__ import annotations

import numba
import numpy as np

from gimbalstab.sim.kernel_friction import (  # noqa: F401 - the codes are part of this module's interface
    FRICTION_CODES,
    FRICTION_NONE,
    FRICTION_NPARAM,
    FRICTION_SMOOTHED_COULOMB,
    friction_torque,
)
from gimbalstab.sim.kernel_rng import fill_normal, fill_scaled_normal, standard_normal  # noqa: F401

from gimbalstab.sim.kernel_layout import (  # noqa: F401 - the layout is part of this module's interface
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
    BASE_NONE,
    BASE_RECORD,
    GYRO_DRAW,
    GYRO_RECORD,
    I_BMODE,
    I_CLOSED,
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
    N_ACC,
    N_INTS,
    N_REALS,
    R_AMP,
    R_BSD,
    R_CG,
    R_DISCARD,
    R_EG,
    R_GGAIN,
    R_GQUANT,
    R_H,
    R_KCKT,
    R_KG,
    R_NSD,
    R_START,
    R_T,
    R_UMAX,
    R_WA,
    R_WB,
)
from gimbalstab.sim.kernel_base import base_block_pcg64, modal_coefficients
from gimbalstab.sim.kernel_substeps import _base_block, _split_step, _substeps5, _substeps_closed, _substeps_default

DIVERGENCE_RATE = 1e3  # rad/s, as in the reference loop


@numba.njit(cache=True)
def advance(  # noqa: PLR0913, PLR0915 - one flat signature keeps the kernel compiled once
    k0: int, k1: int, ints: np.ndarray, reals: np.ndarray,
    Phi: np.ndarray, Gamma: np.ndarray, Phi_s: np.ndarray, Gamma_s: np.ndarray, rel_rows: np.ndarray,
    blk: np.ndarray, fric_p: np.ndarray,
    A_c: np.ndarray, B_c: np.ndarray, C_c: np.ndarray, D_c: np.ndarray, E_c: np.ndarray,
    F_c: np.ndarray, F_d: np.ndarray,
    base_c: np.ndarray, base_record: np.ndarray, gyro_record: np.ndarray, gens: np.ndarray,
    x: np.ndarray, x_c: np.ndarray, q: np.ndarray, fric_s: np.ndarray, hold: np.ndarray,
    status: np.ndarray, acc: np.ndarray, out: np.ndarray, sub: np.ndarray,
) -> None:  # pragma: no cover - compiled
    """Advance one run over samples ``k0 <= k < k1``, updating its state arrays in place.

    Parameters
    ----------
    ints
        :data:`N_INTS` flags (``I_*``): substeps, friction code, base mode, has diagnostic,
        record outputs, record base, record substeps, switch substep j_s (substeps
        ``j < j_s`` see the previous sample's u), split (substep j_s is advanced in two
        pieces), gyro mode, relative rate is x1, friction reads the stick torque, closed-form
        samples allowed (default configuration only), the state the gyro reads.
    reals
        :data:`N_REALS` values (``R_*``): T, K_c K_T, error_gain, K_G, u_max, cmd amplitude (V),
        cmd start (s), discard (s), base drive sd, gyro noise sd (V), substep h (s), gyro
        scale (1 + s), gyro rate quantum (rad/s), c . Gamma, and the stick drive's weights
        of u_{k-1} and u_k over a split substep.
    Phi, Gamma
        Substep ZOH of the truth plant, (n_x, n_x) and (n_x,).
    Phi_s, Gamma_s
        (2, n_x, n_x) and (2, n_x): ZOH over the two pieces of the split substep (before
        and after t_k + delta); zeros when there is none.
    rel_rows
        (2, n_x): the relative-rate row c and c Phi (for the stick torque).
    blk
        (n_x + 1, substeps + n_x): a sample's closed form under a constant drive
        (:func:`gimbalstab.sim.packing.closed_form_blocks`), used when ``I_CLOSED`` is set.
    fric_p
        Friction law parameters, zero-padded to :data:`FRICTION_NPARAM`.
    A_c, B_c, C_c, D_c, E_c, F_c, F_d
        The fixed-gain form and its diagnostic row (F_c, F_d zero-length if none).
    base_c
        (6, n_b): Re/Im of the modal eigenvalues lam, input gains beta and output gains cv.
    base_record
        theta_dot_B at every substep boundary for ``BASE_RECORD`` (N substeps + 1; else empty).
    gyro_record
        (2, N) voltage (V) and rate error (rad/s) per sample for ``GYRO_RECORD``, else (2, 0).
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
        (1 or 3, N substeps): x1, and the friction's relative rate and torque if 3 rows, at
        every substep; or (., 0).
    """
    m, fcode, bmode, has_diag = ints[I_M], ints[I_FCODE], ints[I_BMODE], ints[I_DIAG]
    rec, rec_base, rec_sub, js, split = ints[I_REC], ints[I_REC_BASE], ints[I_REC_SUB], ints[I_JS], ints[I_SPLIT]
    gmode, los_row, sticks, gi = ints[I_GMODE], ints[I_LOS], ints[I_STICK], ints[I_GYRO]
    T, kckt, eg, kg, umax = reals[R_T], reals[R_KCKT], reals[R_EG], reals[R_KG], reals[R_UMAX]
    amp, start, discard = reals[R_AMP], reals[R_START], reals[R_DISCARD]
    bsd, nsd, h = reals[R_BSD], reals[R_NSD], reals[R_H]
    ggain, gquant, cg, wb, wa = reals[R_GGAIN], reals[R_GQUANT], reals[R_CG], reals[R_WB], reals[R_WA]
    nx, nc, nb = x.shape[0], x_c.shape[0], q.shape[1]
    fp = (fric_p[0], fric_p[1], fric_p[2], fric_p[3], fric_p[4], fric_p[5], fric_p[6], fric_p[7])
    fs = fric_s[0]
    lr, li, br, bi, cr, ci = base_c[0], base_c[1], base_c[2], base_c[3], base_c[4], base_c[5]
    qr, qi = q[0], q[1]
    b_u64, b_dbl, b_st = gens[0, 0], gens[0, 1], gens[0, 2]
    rel_sub = rec_sub and sub.shape[0] > 1
    xn = np.empty(nx)
    xm = np.empty(nx)
    xcn = np.empty(nc)
    u_prev = hold[0]
    closed = ints[I_CLOSED] != 0
    tbuf = np.empty(m)
    # the white gyro noise of these samples, drawn up front as the reference draws it (nsd * N(0, 1))
    vbuf = np.empty(k1 - k0 if gmode == GYRO_DRAW and nsd != 0.0 and k1 > k0 else 0)
    if vbuf.shape[0] > 0:
        fill_scaled_normal(gens[1], nsd, vbuf)
    coef = modal_coefficients(base_c)  # for the IR base loop
    fast = nx == 5 and (bmode != BASE_MODAL or nb == 2)
    default = (fast and gi == 3 and fcode == FRICTION_SMOOTHED_COULOMB and los_row and not sticks and bmode == BASE_MODAL
               and js == 0 and not split and not rec_sub and Phi[0, 3] == 0.0 and Phi[0, 4] == 0.0
               and Phi[1, 0] == 0.0 and Phi[1, 3] == 0.0 and Phi[1, 4] == 0.0 and Phi[2, 0] == 0.0
               and Phi[2, 3] == 0.0 and Phi[2, 4] == 0.0)
    for k in range(k0, k1):
        t = k * T
        diverged = status[0] != 0
        cmd, z, u, u_lin, fhat, los, tf0, base0 = 0.0, 0.0, 0.0, 0.0, np.nan, 0.0, 0.0, 0.0
        if not diverged:
            cmd = amp if t >= start else 0.0
            if gmode == GYRO_RECORD:  # the gyro's reading Q((1 + s) x4 + rate error), plus v on z
                reading = ggain * x[gi] + gyro_record[1, k]
                if gquant != 0.0:
                    reading = gquant * np.rint(reading / gquant)
                z = eg * (cmd - kg * reading) + gyro_record[0, k]
            else:
                v = vbuf[k - k0] if nsd != 0.0 else 0.0
                z = eg * (cmd - kg * x[gi]) + v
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
        if default and closed and not diverged:
            if gens[0, 3] != 0:
                base_block_pcg64(m, bsd, coef, q, gens[0, 3], gens[0, 4], tbuf)
            else:
                _base_block(m, bsd, base_c, q, gens[0], tbuf)
            tf0, base0, _ = _substeps_closed(u, reals, fp, Phi, Gamma, blk, x, tbuf, m)
        elif default and not diverged:
            tf0, base0 = _substeps_default(u, reals, fp, gens[0], Phi, Gamma, x, q, base_c, m, tbuf)
        elif fast and not diverged:
            tf0, base0, fs = _substeps5(k, u, u_prev, ints, reals, fp, fs, b_u64, b_dbl, b_st,
                                        Phi, Gamma, Phi_s, Gamma_s, rel_rows, x, q, base_c, base_record, sub)
        for j in range(0 if fast and not diverged else m):
            # base rate: theta_dot_B = Re(sum_i cv_i q_i), in the reference's order
            tb, tb_next = 0.0, 0.0
            if bmode == BASE_MODAL:
                for i in range(nb):
                    tb = tb + (cr[i] * qr[i] - ci[i] * qi[i])
                w = bsd * standard_normal(b_u64, b_dbl, b_st)
                for i in range(nb):  # q <- lam q + beta w, as scipy.signal.lfilter evaluates it
                    zr = lr[i] * qr[i] - li[i] * qi[i]
                    zi = lr[i] * qi[i] + li[i] * qr[i]
                    qr[i] = zr + br[i] * w
                    qi[i] = zi + bi[i] * w
                if sticks:
                    for i in range(nb):
                        tb_next = tb_next + (cr[i] * qr[i] - ci[i] * qi[i])
            elif bmode == BASE_RECORD:
                tb, tb_next = base_record[k * m + j], base_record[k * m + j + 1]
            if j == 0:
                base0 = tb
            if diverged:
                if bmode != BASE_MODAL:
                    break
                continue
            tf = 0.0
            if fcode != FRICTION_NONE:
                if los_row:
                    rel = x[0] - tb
                else:
                    rel = 0.0
                    for i in range(nx):
                        rel += rel_rows[0, i] * x[i]
                    rel = rel - tb
                stick = 0.0
                if sticks:
                    if split and j == js:
                        drive = kckt * (wb * u_prev + wa * u)
                    else:
                        drive = kckt * (u if j >= js else u_prev)
                    cpx = 0.0
                    for i in range(nx):
                        cpx += rel_rows[1, i] * x[i]
                    stick = drive + (cpx - tb_next) / cg
                tf, fs = friction_torque(fcode, fp, rel, fs, h, stick)
                if rel_sub:
                    sub[1, k * m + j], sub[2, k * m + j] = rel, tf
            if j == 0:
                tf0 = tf
            if rec_sub:
                sub[0, k * m + j] = x[0]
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
    Phi: np.ndarray, Gamma: np.ndarray, Phi_s: np.ndarray, Gamma_s: np.ndarray, rel_rows: np.ndarray,
    blk: np.ndarray, fric_p: np.ndarray,
    A_c: np.ndarray, B_c: np.ndarray, C_c: np.ndarray, D_c: np.ndarray, E_c: np.ndarray,
    F_c: np.ndarray, F_d: np.ndarray,
    base_c: np.ndarray, base_record: np.ndarray, gyro_record: np.ndarray, gens: np.ndarray,
    x: np.ndarray, x_c: np.ndarray, q: np.ndarray, fric_s: np.ndarray, hold: np.ndarray,
    status: np.ndarray, acc: np.ndarray, out: np.ndarray, sub: np.ndarray,
) -> None:  # pragma: no cover - compiled
    """:func:`advance` for every run r of a batch, in parallel; each argument gains a leading run axis."""
    for r in numba.prange(x.shape[0]):
        advance(
            k0, k1, ints[r], reals[r], Phi[r], Gamma[r], Phi_s[r], Gamma_s[r], rel_rows[r], blk[r], fric_p[r],
            A_c[r], B_c[r], C_c[r], D_c[r], E_c[r], F_c[r], F_d[r],
            base_c[r], base_record[r], gyro_record[r], gens[r],
            x[r], x_c[r], q[r], fric_s[r], hold[r], status[r], acc[r], out[r], sub[r],
        )
