"""The compiled closed loop (numba): the fast path of :mod:`gimbalstab.sim.loop`, for any plant.

It runs the reference loop's sampled-data loop (docs/model.md), with the same random
numbers, for any controller in the fixed-gain form of docs/architecture.md and any truth
plant that :func:`gimbalstab.sim.sampled_plant` builds (any number of modes, any state
the gyro reads, any relative-rate row). Per sample t_k, in :func:`advance`:

* the sample's base rates at its ``m`` substep boundaries (and the next sample's first),
  from :mod:`gimbalstab.sim.kernel_base` for eq. (17) or from a record drawn by the model;
* ``z = error_gain (cmd - K_G reading) + v_k``;
* the controller: ``u_lin = C_c x_c + D_c [z, cmd]``, ``u = clip(u_lin + u_ff)`` (u_ff: a base gyro's
  friction feed-forward, :mod:`gimbalstab.model.basegyro`, 0 without one), the diagnostic ``F_c x_c + F_d [z, cmd]``,
  ``x_c <- A_c x_c + B_c [z, cmd] + E_c (u - u_ff - u_lin)``; or ``u = clip(step(z, cmd))``, a C step (:mod:`.kernel_extern`);
* the plant over the sample. A sample whose smoothed-Coulomb friction stays saturated at
  one sign at every substep (or that has no friction), with no delay, is one closed-form
  step: the plant is then linear over the sample, ``x <- Phi^m x + S_m Gamma d``. Any other
  is stepped (:func:`_substeps`): ``m`` exact ZOH steps ``x <- Phi x + Gamma (K_c K_T u - T_f)``
  (plus ``Gamma_amp K_c K_T u`` behind an amplifier's electrical pole, where u has a column of its own),
  the friction law (:mod:`gimbalstab.sim.kernel_friction`) stepped on the relative rate
  ``c . x - theta_dot_B`` and held over each substep; with a computation delay the substeps
  before t_k + delta see the previous sample's u and the substep that holds t_k + delta is
  advanced in two pieces; L whole samples more of delay run the controls through an
  L-sample FIFO (``State.hold``): the plant then sees u_{k-L-1} and u_{k-L} in their place;
* the run's statistics (the :data:`N_ACC` accumulators) and the divergence test.

A run's inputs are records: :class:`Settings` (scalars), :class:`PlantArrays`,
:class:`FormArrays` and :class:`Streams`, together a :class:`Run`; its state is a
:class:`State`, so a long run can be advanced in chunks with results identical to one
call. A batch (:func:`advance_batch`) runs the same function on each run, in parallel.
The per-sample steps are written out in :func:`advance`'s loop (see there why).

Adding a friction law: its entry in :mod:`gimbalstab.model.friction.registry` gives it a code
and a compiled step (docs/architecture.md); the packing reads ``law.code`` and ``law.params``.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numba
import numpy as np

from gimbalstab.model.basegyro import feedforward_torque
from gimbalstab.sim.kernel_base import base_block_pcg64
from gimbalstab.sim.kernel_extern import call_step
from gimbalstab.sim.kernel_friction import (  # noqa: F401 - the codes are part of this module's interface
    FRICTION_CODES,
    FRICTION_NONE,
    FRICTION_NPARAM,
    FRICTION_SMOOTHED_COULOMB,
    friction_torque,
)
from gimbalstab.sim.kernel_ops import _add, _dot, _row_dot, _step
from gimbalstab.sim.kernel_rng import fill_scaled_normal

DIVERGENCE_RATE = 1e3  # rad/s, as in the reference loop

BASE_NONE, BASE_MODAL, BASE_RECORD = 0, 1, 2  # theta_dot_B = 0; eq. (17) in the kernel; a record
GYRO_DRAW, GYRO_RECORD = 0, 1  # v drawn in the kernel; (voltage, rate error) from a record

# The per-run statistics accumulators (over t >= discard, before divergence).
ACC_N, ACC_LOS2, ACC_LOSMAX, ACC_GY2, ACC_U2, ACC_SAT = 0, 1, 2, 3, 4, 5
ACC_E2, ACC_FH, ACC_F, ACC_FH2, ACC_F2, ACC_FHF = 6, 7, 8, 9, 10, 11
ACC_CLOSED = 12  # samples taken in closed form (over the whole run)
N_ACC = 13


class Settings(NamedTuple):
    """A run's scalars: what to compute and the loop's gains (see :func:`gimbalstab.sim.packing.pack`)."""

    substeps: int
    friction_code: int
    base_mode: int
    gyro_mode: int
    gyro_state: int  # the truth state the gyro reads
    lag: int  # L: whole samples of loop delay, run through the FIFO State.hold
    switch_substep: int  # substeps j < j_s see the previous sample's u
    split: bool  # substep j_s is advanced in two pieces
    los_row: bool  # the relative rate is x1 - theta_dot_B
    sticks: bool  # the friction law reads the stick torque
    amp: bool  # u also enters through Gamma_amp (an electrical pole)
    closed_form: bool  # saturated samples may be taken in closed form
    has_diag: bool
    record: bool
    record_base: bool
    record_substeps: bool
    period: float
    torque_gain: float  # K_c K_T
    error_gain: float
    scale_factor: float  # K_G
    saturation: float  # u_max
    cmd_amplitude: float
    cmd_start: float
    discard: float
    base_sd: float  # sd of the eq. (17) drive per substep
    noise_sd: float  # sd of the white gyro noise per sample (V)
    gyro_gain: float  # (1 + s) of an inertial gyro
    gyro_quantum: float  # rad/s, 0 for none
    c_gamma: float  # c . Gamma, for the stick torque
    w_stick: float  # weight of u in the stick drive of an unsplit substep (1 without an electrical pole)
    w_before: float  # weights of u_{k-1}, u_k in the stick drive of a split substep
    w_after: float
    base_pcg: int  # address of the base stream's PCG64 words
    noise_pcg: int  # ... and of the gyro noise's
    zig_rest: int  # :func:`gimbalstab.sim.kernel_base.ziggurat_rest_address`
    step_fn: int  # 0: the fixed-gain form; else a C step's address (:mod:`gimbalstab.sim.kernel_extern`) ...
    step_ctx: int  # ... and its state's
    friction: np.ndarray  # the law's FRICTION_NPARAM parameters
    feedforward: bool  # a base gyro's friction feed-forward (docs/base-sensor.md)
    ff_params: np.ndarray  # its FF_NPARAM constants (gimbalstab.model.basegyro)


def settings(**values: object) -> Settings:
    """A :class:`Settings` from keywords, each converted to its field's type (so every run compiles alike)."""
    kinds: dict[str, Any] = {"int": int, "bool": bool, "float": float}
    return Settings(**{k: kinds[t](v) if (t := Settings.__annotations__[k]) in kinds else v  # type: ignore[arg-type]
                       for k, v in values.items()})


class PlantArrays(NamedTuple):
    """The truth plant over one substep, and its closed form over one sample."""

    Phi: np.ndarray  # (n, n)
    Gamma: np.ndarray  # (n,)
    Phi_s: np.ndarray  # (2, n, n): the split substep's pieces, before and after t_k + delta
    Gamma_s: np.ndarray  # (2, n)
    rel_rows: np.ndarray  # (2, n): c and c Phi
    blk: np.ndarray  # (n + 1, m): c Phi^j and c S_j Gamma (:func:`gimbalstab.sim.packing.closed_form_blocks`)
    active: np.ndarray  # the states i whose row blk[i] is not all zero (int64)
    Phi_m: np.ndarray  # (n, n): Phi^m, the plant over a sample under a constant drive ...
    Gamma_m: np.ndarray  # (n,): ... and S_m Gamma
    Gamma_a: np.ndarray  # (n,): Gamma_amp, u's own column behind an electrical pole (zeros without one)
    Gamma_as: np.ndarray  # (2, n): the split substep's pieces' Gamma_amp
    blk_a: np.ndarray  # (m,): c S_j Gamma_amp
    Gamma_ma: np.ndarray  # (n,): S_m Gamma_amp


class FormArrays(NamedTuple):
    """The controller's fixed-gain form and its diagnostic row (zeros without one)."""

    A_c: np.ndarray
    B_c: np.ndarray
    C_c: np.ndarray
    D_c: np.ndarray
    E_c: np.ndarray
    F_c: np.ndarray
    F_d: np.ndarray


class Streams(NamedTuple):
    """The random inputs: eq. (17)'s modal coefficients, or the records the models drew."""

    coef: np.ndarray  # (16,): :func:`gimbalstab.sim.packing.modal_coefficients`
    base_record: np.ndarray  # theta_dot_B at every substep boundary (N m + 1), for BASE_RECORD
    gyro_record: np.ndarray  # (2, N): voltage (V) and rate error (rad/s), for GYRO_RECORD
    ff_noise: np.ndarray  # (N,): the base gyro's noise n_k, rad/s, with a feed-forward; else (0,)


class Run(NamedTuple):
    settings: Settings
    plant: PlantArrays
    form: FormArrays
    streams: Streams


class State(NamedTuple):
    """A run's state, updated in place: plant, controller, eq. (17) modal state (Re, Im), friction."""

    x: np.ndarray
    x_c: np.ndarray
    q: np.ndarray  # (2, 2)
    fric_s: np.ndarray  # (1,)
    hold: np.ndarray  # [u_{k-1}, ..., u_{k-1-L}], L = Settings.lag
    status: np.ndarray  # [sample + 1 at which it diverged, 0 if not] (int64)
    acc: np.ndarray  # (N_ACC,)
    reading: np.ndarray  # (1,): the base gyro's last reading, rad/s (NaN before the first)


class Record(NamedTuple):
    out: np.ndarray  # (6, N) los_rate, control, friction, friction estimate, z, base rate; or (6, 0)
    sub: np.ndarray  # (1 or 3, N m): x1, and the relative rate and friction if 3 rows; or (., 0)


@numba.njit(cache=True)
def _substeps(  # noqa: PLR0913
    s: Settings, Phi: np.ndarray, Gamma: np.ndarray, Phi_s: np.ndarray, Gamma_s: np.ndarray, rows: np.ndarray,
    fp: tuple[float, ...], x: np.ndarray, u: float, u_prev: float, tb: np.ndarray, fs: float, sub: np.ndarray,
    k: int, xn: np.ndarray, Gamma_a: np.ndarray, Gamma_as: np.ndarray,
) -> tuple[float, float]:  # pragma: no cover - compiled
    """The plant over one sample, substep by substep: (friction at the first substep, law state)."""
    m, js, kckt, code, cg, n = s.substeps, s.switch_substep, s.torque_gain, s.friction_code, s.c_gamma, x.shape[0]
    split, los_row, sticks, rec_sub, amp = s.split, s.los_row, s.sticks, s.record_substeps, s.amp
    h = s.period / m
    rel_sub = rec_sub and sub.shape[0] > 1
    u_split = s.w_before * u_prev + s.w_after * u  # the stick drive's u over a split substep
    tf0 = 0.0
    for j in range(m):
        u_j = u if j >= js else u_prev
        tf = 0.0
        if code != FRICTION_NONE:
            rel = (x[0] if los_row else _row_dot(rows, 0, x)) - tb[j]
            stick = 0.0
            if sticks:  # the torque that would hold the relative rate at zero over this substep
                stick = kckt * (u_split if split and j == js else s.w_stick * u_j) + (_row_dot(rows, 1, x) - tb[j + 1]) / cg
            tf, fs = friction_torque(code, fp, rel, fs, h, stick)
            if rel_sub:
                sub[1, k * m + j], sub[2, k * m + j] = rel, tf
        if j == 0:
            tf0 = tf
        if rec_sub:
            sub[0, k * m + j] = x[0]
        if split and j == js:  # u_{k-1} before t_k + delta, u_k after
            _step(Phi_s[0], Gamma_s[0], x, kckt * u_prev - tf, xn)
            if amp:
                _add(x, Gamma_as[0], kckt * u_prev)
            _step(Phi_s[1], Gamma_s[1], x, kckt * u - tf, xn)
            if amp:
                _add(x, Gamma_as[1], kckt * u)
            continue
        d = kckt * u_j - tf  # x <- Phi x + Gamma d, written out: the loop's hot spot
        for i in range(n):
            xn[i] = _row_dot(Phi, i, x) + Gamma[i] * d
        for i in range(n):
            x[i] = xn[i]
        if amp:  # ... + Gamma_amp K_c K_T u behind an electrical pole
            _add(x, Gamma_a, kckt * u_j)
    return tf0, fs


@numba.njit(cache=True, error_model="numpy")
def advance(k0: int, k1: int, run: Run, st: State, rec: Record) -> None:  # pragma: no cover - compiled
    """Advance one run over samples ``k0 <= k < k1``, updating ``st`` and ``rec`` in place.

    After divergence only the base-rate record goes on (when recorded), as in the reference.
    Every array is taken out of its record once, here: a record's field read in the loop, or
    an array passed into an inlined helper, would cost reference counting at each sample.
    """
    s = run.settings
    Phi, Gamma, Phi_s, Gamma_s, rows, blk, active, Phi_m, Gamma_m, Gamma_a, Gamma_as, blk_a, Gamma_ma = run.plant
    A_c, B_c, C_c, D_c, E_c, F_c, F_d = run.form
    coef, base_record, gyro_record, ff_noise = run.streams
    x, x_c, q, fric_s, hold, status, acc, reading_b = st
    out, sub = rec
    fr = s.friction
    fp = (fr[0], fr[1], fr[2], fr[3], fr[4], fr[5], fr[6], fr[7])
    m, T, n, umax, has_diag, fs, u_prev = s.substeps, s.period, x.shape[0], s.saturation, s.has_diag, fric_s[0], hold[0]
    closed = (s.closed_form and not s.sticks and s.switch_substep == 0 and not s.split and not s.record_substeps
              and (s.friction_code == FRICTION_NONE or s.friction_code == FRICTION_SMOOTHED_COULOMB))
    tb, xn, xcn, rel = np.zeros(m + 1), np.empty(n), np.empty(x_c.shape[0]), np.empty(m)
    draw = s.gyro_mode == GYRO_DRAW and s.noise_sd != 0.0 and k1 > k0
    v = np.zeros(k1 - k0 if draw else 0)  # the white gyro noise of these samples, as the reference draws it
    if draw:
        fill_scaled_normal(s.noise_pcg, s.noise_sd, v)
    bmode, gmode, gi, eg, kg = s.base_mode, s.gyro_mode, s.gyro_state, s.error_gain, s.scale_factor
    kckt, eps, coulomb, amp = s.torque_gain, fp[1], s.friction_code == FRICTION_SMOOTHED_COULOMB, s.amp
    nc, lag, has_ff, fq, zb_prev = x_c.shape[0], s.lag, s.feedforward, s.ff_params, reading_b[0]
    ffp = (fq[0], fq[1], fq[2], fq[3], fq[4]) if has_ff else (0.0, 1.0, 0.0, 0.0, 0.0)
    for k in range(k0, k1):
        diverged = status[0] != 0
        if diverged and not s.record_base:
            break
        # theta_dot_B at the sample's substep boundaries j = 0 .. m (m: the next sample's first)
        if bmode == BASE_MODAL:
            base_block_pcg64(m, s.base_sd, coef, q, s.base_pcg, s.zig_rest, tb)
            c = coef  # theta_dot_B = Re(cv_0 q_0 + cv_1 q_1), as the loop forms it
            tb[m] = (0.0 + (c[12] * q[0, 0] + c[13] * q[1, 0])) + (c[14] * q[0, 1] + c[15] * q[1, 1])
        elif bmode == BASE_RECORD:
            for j in range(m + 1):
                tb[j] = base_record[k * m + j]
        if s.record_base:
            out[5, k] = tb[0]
        if diverged:
            continue
        t = k * T
        cmd = s.cmd_amplitude if t >= s.cmd_start else 0.0
        if gmode == GYRO_RECORD:  # the gyro's reading Q((1 + s) x_g + rate error), plus the record's voltage
            reading = s.gyro_gain * x[gi] + gyro_record[1, k]
            if s.gyro_quantum != 0.0:
                reading = s.gyro_quantum * np.rint(reading / s.gyro_quantum)
            z = eg * (cmd - kg * reading) + gyro_record[0, k]
        else:
            z = eg * (cmd - kg * x[gi]) + (v[k - k0] if draw else 0.0)
        u_ff, t_ff = 0.0, 0.0
        if has_ff:  # the base gyro's friction feed-forward, added in the residual form (docs/base-sensor.md)
            zb = tb[0] + ff_noise[k]
            t_ff = feedforward_torque(ffp, cmd, zb, zb_prev)
            u_ff, zb_prev = t_ff / kckt, zb
        if s.step_fn != 0:  # a controller's own C step
            u, fhat = min(max(call_step(s.step_fn, s.step_ctx, z, cmd), -umax), umax), np.nan
        else:  # the form: u_lin = C_c x_c + D_c e; u = clip(u_lin + u_ff); x_c <- A_c x_c + B_c e + E_c (u - u_ff - u_lin)
            u_lin = _dot(C_c, x_c) + (D_c[0] * z + D_c[1] * cmd)
            u = min(max(u_lin + u_ff, -umax), umax)
            # the total: + T_ff,k, not a delayed plant's held T_ff (the reference loop says why)
            fhat = (_dot(F_c, x_c) + (F_d[0] * z + F_d[1] * cmd) if has_diag else np.nan) + t_ff
            for i in range(nc):
                xcn[i] = _row_dot(A_c, i, x_c) + (B_c[i, 0] * z + B_c[i, 1] * cmd) + E_c[i] * (u - u_ff - u_lin)
            for i in range(nc):
                x_c[i] = xcn[i]
        los = x[0]
        ua, ub = u, u_prev  # the plant sees u_{k-L} (and u_{k-L-1} before the switch); L = 0: u_k, u_{k-1}
        if lag > 0:
            ua, ub = hold[lag - 1], hold[lag]
            for i in range(lag, 0, -1):
                hold[i] = hold[i - 1]
            hold[0] = u
        # the plant over the sample: in closed form while the friction torque stays constant
        # (no friction, or smoothed Coulomb saturated at one sign at every substep; see
        # closed_form_blocks), else substep by substep
        taken, tf0 = False, 0.0
        if closed:
            rel0 = (x[0] if s.los_row else _row_dot(rows, 0, x)) - tb[0]
            sgn = 1.0 if rel0 > eps else -1.0 if rel0 < -eps else 0.0
            if coulomb and sgn != 0.0:
                tf0 = sgn * fp[0]
                d = kckt * ua - tf0
                for j in range(m):  # rel_j = (c Phi^j) x + (c S_j Gamma) d - theta_dot_B; j inner: it vectorises
                    rel[j] = blk[n, j] * d - tb[j]
                if amp:  # ... + (c S_j Gamma_amp) K_c K_T u
                    du = kckt * ua
                    for j in range(m):
                        rel[j] = rel[j] + blk_a[j] * du
                for a in range(active.shape[0]):  # the states that reach the relative rate: others add exact zeros
                    i = active[a]
                    xi = x[i]
                    for j in range(m):
                        rel[j] = rel[j] + blk[i, j] * xi
                bad = 0
                for j in range(1, m):
                    bad |= int(sgn * rel[j] <= eps)
                taken = bad == 0
            elif not coulomb:
                d, taken = kckt * ua, True
            if taken:
                acc[ACC_CLOSED] += 1.0
                for i in range(n):  # x <- Phi^m x + S_m Gamma d
                    xn[i] = _row_dot(Phi_m, i, x) + Gamma_m[i] * d
                for i in range(n):
                    x[i] = xn[i]
                if amp:  # ... + S_m Gamma_amp K_c K_T u
                    _add(x, Gamma_ma, kckt * ua)
        if not taken:
            tf0, fs = _substeps(s, Phi, Gamma, Phi_s, Gamma_s, rows, fp, x, ua, ub, tb, fs, sub, k, xn,
                                Gamma_a, Gamma_as)
        u_prev = u
        if s.record:
            out[0, k], out[1, k], out[2, k], out[3, k], out[4, k] = los, u, tf0, fhat, z
        if t >= s.discard - 1e-12:  # the run's statistics
            gy, e = cmd - z / eg, fhat - tf0
            acc[ACC_N] += 1.0
            acc[ACC_LOS2] += los * los
            acc[ACC_LOSMAX] = max(acc[ACC_LOSMAX], abs(los))
            acc[ACC_GY2] += gy * gy
            acc[ACC_U2] += u * u
            if abs(u) >= umax * (1.0 - 1e-12):
                acc[ACC_SAT] += 1.0
            acc[ACC_E2] += e * e
            acc[ACC_FH] += fhat
            acc[ACC_F] += tf0
            acc[ACC_FH2] += fhat * fhat
            acc[ACC_F2] += tf0 * tf0
            acc[ACC_FHF] += fhat * tf0
        finite = True
        for i in range(n):
            finite = finite and np.isfinite(x[i])
        if not (finite and abs(x[0]) < DIVERGENCE_RATE):
            status[0] = k + 1
    fric_s[0], reading_b[0] = fs, zb_prev
    if lag == 0:
        hold[0] = u_prev


@numba.njit(cache=True, parallel=True)
def advance_batch(k0: int, k1: int, runs: list[Run], states: list[State], recs: list[Record]) -> None:  # pragma: no cover
    """:func:`advance` for every run of a batch (numba typed lists), in parallel."""
    for r in numba.prange(len(runs)):
        i = np.int64(r)  # prange's index is unsigned; the lists take a signed one
        advance(k0, k1, runs[i], states[i], recs[i])
