"""One run's inputs and state as the compiled kernel takes them (:mod:`gimbalstab.sim.kernel`).

:func:`pack` turns a :class:`~gimbalstab.sim.plant.SampledPlant`, a fixed-gain form and a
root generator into the kernel's flat arrays, drawing the same random streams in the
same order as the reference loop: base motion and gyro noise from two children of the
root, the eq. (17) filter stepped in the kernel, every other model's record drawn here.
"""

from __future__ import annotations

import ctypes
from dataclasses import dataclass, field

import numpy as np

from gimbalstab.design.fixed_gain import FixedGainForm
from gimbalstab.errors import SimulationError
from gimbalstab.model.basemotion import ShapedBaseMotion, draw_stationary
from gimbalstab.model.gyro import InertialGyro
from gimbalstab.model.noise import WhiteGyroNoise
from gimbalstab.sim import kernel as K
from gimbalstab.sim.kernel_base import ziggurat_rest_address
from gimbalstab.sim.kernel_rng import pcg64_address
from gimbalstab.sim.plant import SampledPlant, split_drive_weights

Array = np.ndarray


def friction_arrays(plant: SampledPlant) -> tuple[int, Array] | None:
    """The kernel's code and parameter vector of the plant's friction law; None if unknown.

    A law is known when its ``code`` is one of :data:`~gimbalstab.sim.kernel_friction.FRICTION_CODES`,
    its parameters fit :data:`~gimbalstab.sim.kernel.FRICTION_NPARAM` and its state one scalar.
    """
    law = plant.friction
    p = np.zeros(K.FRICTION_NPARAM)
    if law is None:
        return K.FRICTION_NONE, p
    code = getattr(law, "code", None)
    if code not in K.FRICTION_CODES or getattr(law, "state_size", 2) > 1:
        return None
    params = np.asarray(law.params, dtype=float)
    if params.shape[0] > K.FRICTION_NPARAM:
        return None
    p[: params.shape[0]] = params
    return int(code), p


def _gyro_known(plant: SampledPlant) -> bool:
    return plant.gyro_noise is None or type(plant.gyro_noise) in (WhiteGyroNoise, InertialGyro)


def supported(plant: SampledPlant) -> bool:
    """Whether the kernel knows the plant's friction law and gyro model (every base-motion model runs)."""
    return friction_arrays(plant) is not None and _gyro_known(plant)


def generator_addresses(rng: np.random.Generator) -> Array:
    """``[next_uint64, next_double, state, PCG64 words, ziggurat rest]`` addresses for the kernel.

    The first three are the bit generator's; the fourth is
    :func:`~gimbalstab.sim.kernel_rng.pcg64_address` (0 unless PCG64), the fifth
    :func:`~gimbalstab.sim.kernel_base.ziggurat_rest_address` (used with the fourth).
    """
    c = rng.bit_generator.ctypes
    fn_u64 = ctypes.cast(c.next_uint64, ctypes.c_void_p).value
    fn_dbl = ctypes.cast(c.next_double, ctypes.c_void_p).value
    return np.array([fn_u64, fn_dbl, c.state_address, pcg64_address(rng), ziggurat_rest_address()], dtype=np.intp)


def closed_form_blocks(Phi: Array, Gamma: Array, m: int) -> Array:
    """The constants of one sample's closed-form step under a constant drive d: (n_x + 1, m + n_x).

    Column j < m holds row 0 of ``Phi^j`` (rows 0-4) and of ``S_j Gamma`` (row 5), with
    ``S_j = I + Phi + ... + Phi^(j-1)``: the LOS rate at substep j is
    ``blk[:5, j] . x + blk[5, j] d``. Column m + r holds row r of ``Phi^m`` and of
    ``S_m Gamma``: the state at the end of the sample is ``blk[:5, m:].T x + blk[5, m:] d``.
    """
    key = (Phi.tobytes(), Gamma.tobytes(), m)
    hit = _BLOCK_CACHE.get(key)
    if hit is not None:
        return hit
    nx = Phi.shape[0]
    blk = np.zeros((nx + 1, m + nx))
    P, g = np.eye(nx), np.zeros(nx)
    for j in range(m):
        blk[:nx, j], blk[nx, j] = P[0], g[0]
        P, g = Phi @ P, Phi @ g + Gamma
    blk[:nx, m:], blk[nx, m:] = P.T, g
    if len(_BLOCK_CACHE) > 64:
        _BLOCK_CACHE.clear()
    _BLOCK_CACHE[key] = blk
    return blk


_BLOCK_CACHE: dict[tuple[bytes, bytes, int], Array] = {}


@dataclass
class Run:
    """One run's inputs, as the kernel takes them (see :func:`gimbalstab.sim.kernel.advance`)."""

    ints: Array
    reals: Array
    Phi: Array
    Gamma: Array
    Phi_s: Array
    Gamma_s: Array
    rel_rows: Array
    blk: Array
    fric_p: Array
    form: tuple[Array, ...]
    base_c: Array
    q: Array
    record: Array
    gyro_record: Array
    gens: Array
    fric_s: Array
    keep: tuple[np.random.Generator, ...] = field(default=())


def pack(  # noqa: PLR0913
    plant: SampledPlant,
    form: FixedGainForm,
    *,
    N: int,
    rng: np.random.Generator,
    command: tuple[float, float],
    discard: float,
    record: bool,
    record_substeps: bool,
    closed_form: bool = True,
) -> Run:
    """The kernel's inputs for ``N`` samples of ``plant`` under ``form``, with the reference's streams.

    ``closed_form`` lets the default configuration step a sample whose friction stays
    saturated in one piece (:func:`~gimbalstab.sim.kernel_substeps._substeps_closed`);
    without it every substep is stepped, with the reference's operations.
    """
    T, m = plant.period, plant.substeps
    base_rng, noise_rng = rng.spawn(2)  # the reference's stream layout
    mode, base_c, q, rec = K.BASE_NONE, np.zeros((6, 0)), np.zeros((2, 0)), np.zeros(0)
    bsd = 0.0
    bm = plant.base_motion
    if bm is not None:
        modal = _modal(bm) if isinstance(bm, ShapedBaseMotion) else None
        if modal is None or not isinstance(bm, ShapedBaseMotion):  # another model, or a defective filter:
            # the reference's own record
            mode, rec = K.BASE_RECORD, np.asarray(bm.generate(N * m + 1, base_rng), dtype=float)
        else:  # ShapedBaseMotion.generate in modal coordinates, step by step in the kernel
            lam, Vinv, beta, cv, keep = modal
            x0 = draw_stationary(bm.stationary_cov, base_rng)
            q0 = (Vinv @ x0)[keep]
            mode, bsd = K.BASE_MODAL, float(np.sqrt(bm.drive_variance))
            base_c = np.array([lam.real, lam.imag, beta.real, beta.imag, cv.real, cv.imag])
            q = np.array([q0.real, q0.imag])
    gyro, gmode, nsd, gyro_record, gparams = plant.gyro_noise, K.GYRO_DRAW, 0.0, np.zeros((2, 0)), (1.0, 0.0)
    if isinstance(gyro, InertialGyro):  # drawn up front, as the model draws it
        g = gyro.sample(N, T, noise_rng)
        gmode, gyro_record = K.GYRO_RECORD, np.array([g.voltage, g.rate_error])
        gparams = (float(gyro.measure_params[0]), float(gyro.measure_params[1]))
    elif isinstance(gyro, WhiteGyroNoise):  # drawn in the kernel, as WhiteGyroNoise.generate draws it
        nsd = float(np.sqrt(gyro.psd / T))
    elif gyro is not None:
        raise SimulationError(f"the compiled kernel has no gyro model {type(gyro).__name__}")
    law = friction_arrays(plant)
    if law is None:
        raise SimulationError(f"the compiled kernel has no friction law {type(plant.friction).__name__}")
    code, fric_p = law
    c = np.asarray(plant.relative_rate, dtype=float)
    sticks = plant.friction is not None and bool(plant.friction.needs_external_torque)
    cg = float(c @ plant.Gamma)
    if sticks and not cg > 0.0:
        raise SimulationError(
            f"the relative rate responds to bearing torque with gain c.Gamma = {cg:.3g} <= 0 over a "
            "substep, so no friction torque can stick it; use relative_rate = 'bearing'"
        )
    wb, wa = split_drive_weights(plant) if plant.split is not None else (0.0, 1.0)
    has_diag = form.F_c is not None and form.F_d is not None
    n = form.order
    F_c = np.asarray(form.F_c, dtype=float) if has_diag else np.zeros(n)
    F_d = np.asarray(form.F_d, dtype=float) if has_diag else np.zeros(2)
    ints = np.array([m, code, mode, int(has_diag), int(record), int(record and mode != K.BASE_NONE),
                     int(record_substeps), plant.switch_substep, int(plant.split is not None), gmode,
                     int(plant.relative_rate_is_los), int(sticks), int(closed_form), plant.gyro_rate], dtype=np.int64)
    reals = np.array([T, plant.torque_gain, plant.error_gain, plant.scale_factor, form.saturation,
                      command[0], command[1], discard, bsd, nsd, T / m, gparams[0], gparams[1], cg, wb, wa])
    nx = plant.Phi.shape[0]
    Phi_s, Gamma_s = np.zeros((2, nx, nx)), np.zeros((2, nx))
    if plant.split is not None:
        Phi_s[0], Phi_s[1] = plant.split.Phi_before, plant.split.Phi_after
        Gamma_s[0], Gamma_s[1] = plant.split.Gamma_before, plant.split.Gamma_after
    mats = (
        np.ascontiguousarray(form.A_c, dtype=float).reshape(n, n),
        np.ascontiguousarray(form.B_c, dtype=float).reshape(n, 2),
        np.asarray(form.C_c, dtype=float).reshape(n), np.asarray(form.D_c, dtype=float).reshape(2),
        np.asarray(form.E_c, dtype=float).reshape(n), F_c.reshape(n), F_d.reshape(2),
    )
    fric_s = np.zeros(1)
    if plant.friction is not None and plant.friction.state_size:
        fric_s[:] = plant.friction.initial_state()
    gens = np.stack([generator_addresses(base_rng), generator_addresses(noise_rng)])
    blk = closed_form_blocks(plant.Phi, plant.Gamma, m) if closed_form else np.zeros((nx + 1, m + nx))
    return Run(ints, reals, np.ascontiguousarray(plant.Phi), np.ascontiguousarray(plant.Gamma), Phi_s, Gamma_s,
               np.array([c, c @ plant.Phi]), blk, fric_p, mats, base_c, q, rec, gyro_record, gens, fric_s,
               keep=(base_rng, noise_rng))


def _modal(bm: ShapedBaseMotion) -> tuple[Array, Array, Array, Array, Array] | None:
    """eq. (17) in the modal coordinates of ShapedBaseMotion.generate, one mode per conjugate pair.

    Returns (lam, V^-1, beta, cv, kept modes), or None when the eigenvectors are
    ill-conditioned (the reference then runs the plain recursion). Cached per filter.
    """
    key = id(bm)
    hit = _MODAL_CACHE.get(key)
    if hit is not None and hit[0] is bm:
        return hit[1]
    Phi_b, gamma, c = bm.filter.A, bm.filter.B[:, 0], bm.filter.C[0]
    lam, V = np.linalg.eig(Phi_b)
    out: tuple[Array, Array, Array, Array, Array] | None = None
    if np.linalg.cond(V) <= 1e8:
        Vinv = np.linalg.inv(V)
        keep, weight = _conjugate_pairs(lam)  # one recursion per pair: 2 Re(cv q)
        out = (lam[keep], Vinv, (Vinv @ gamma)[keep], (c @ V)[keep] * weight, keep)
    if len(_MODAL_CACHE) > 64:
        _MODAL_CACHE.clear()
    _MODAL_CACHE[key] = (bm, out)
    return out


_MODAL_CACHE: dict[int, tuple[ShapedBaseMotion, tuple[Array, Array, Array, Array, Array] | None]] = {}


def _conjugate_pairs(lam: Array) -> tuple[Array, Array]:
    """Indices of the eigenvalues to keep (real ones, and the upper member of each pair) and their weights."""
    upper, lower, real = lam.imag > 0, lam.imag < 0, lam.imag == 0
    if upper.sum() != lower.sum():
        return np.arange(len(lam)), np.ones(len(lam))
    keep = np.flatnonzero(upper | real)
    return keep, np.where(upper[keep], 2.0, 1.0)
