"""One run's inputs and state as the compiled kernel takes them (:mod:`gimbalstab.sim.kernel`).

:func:`pack` turns a :class:`~gimbalstab.sim.plant.SampledPlant`, a fixed-gain form and a
root generator into the kernel's records, drawing the same random streams in the same
order as the reference loop: base motion and gyro noise from two children of the root.
With PCG64 streams (NumPy's default) the kernel draws eq. (17)'s drive and the white gyro
noise itself; with any other bit generator, or another base-motion model, the models'
own NumPy code draws the run's records here.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gimbalstab.design.fixed_gain import FixedGainForm
from gimbalstab.errors import SimulationError
from gimbalstab.model.basegyro import FF_NPARAM
from gimbalstab.model.basemotion import ShapedBaseMotion, draw_stationary
from gimbalstab.model.gyro import InertialGyro
from gimbalstab.model.noise import WhiteGyroNoise
from gimbalstab.sim import kernel as K
from gimbalstab.sim.kernel_base import ziggurat_rest_address
from gimbalstab.sim.kernel_rng import pcg64_address
from gimbalstab.sim.plant import SampledPlant, split_drive_weights, stick_drive_weight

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


def supported(plant: SampledPlant) -> bool:
    """Whether the kernel knows the plant's friction law and gyro model (every base-motion model runs)."""
    gyro_known = plant.gyro_noise is None or type(plant.gyro_noise) in (WhiteGyroNoise, InertialGyro)
    return friction_arrays(plant) is not None and gyro_known


def closed_form_blocks(Phi: Array, Gamma: Array, c: Array, m: int) -> tuple[Array, Array, Array]:
    """The constants of one sample's closed-form step under a constant drive d.

    ``blk`` (n + 1, m): column j holds ``c Phi^j`` (rows 0 .. n-1) and ``c S_j Gamma`` (row n),
    with ``S_j = I + Phi + ... + Phi^(j-1)``: the relative rate's plant part at substep j is
    ``blk[:n, j] . x + blk[n, j] d``. ``Phi^m`` and ``S_m Gamma``: the state at the end of the
    sample is ``Phi^m x + S_m Gamma d``.
    """
    key = (Phi.tobytes(), Gamma.tobytes(), c.tobytes(), m)  # a batch's runs mostly share one plant
    hit = _BLOCK_CACHE.get(key)
    if hit is None:
        n = Phi.shape[0]
        blk = np.zeros((n + 1, m))
        P, g = np.eye(n), np.zeros(n)
        for j in range(m):
            blk[:n, j], blk[n, j] = c @ P, c @ g
            P, g = Phi @ P, Phi @ g + Gamma
        hit = (blk, np.ascontiguousarray(P), g)
        if len(_BLOCK_CACHE) > 64:
            _BLOCK_CACHE.clear()
        _BLOCK_CACHE[key] = hit
    return hit


_BLOCK_CACHE: dict[tuple[bytes, bytes, bytes, int], tuple[Array, Array, Array]] = {}


def modal_coefficients(lam: Array, beta: Array, cv: Array) -> Array:
    """The IR base loop's ``coef`` for two modal recursions (:mod:`gimbalstab.sim.kernel_base`).

    a1 = (lr0, lr0, lr1, lr1), a2 = (-li0, li0, -li1, li1), b = (br0, bi0, br1, bi1) and
    c = (cr0, -ci0, cr1, -ci1), in the order of z = (Re q0, Im q0, Re q1, Im q1).
    """
    return np.concatenate([
        np.repeat(lam.real, 2), np.ravel(np.column_stack([-lam.imag, lam.imag])),
        np.ravel(np.column_stack([beta.real, beta.imag])), np.ravel(np.column_stack([cv.real, -cv.imag])),
    ])


@dataclass
class Packed:
    """A run as the kernel takes it, its initial state, and the generators it draws from (kept alive)."""

    run: K.Run
    state: K.State
    keep: tuple[object, ...]  # what the kernel reads through addresses: the generators, an external state


@dataclass(frozen=True)
class ExternalStep:
    """A controller that the kernel calls through its C step (:mod:`gimbalstab.sim.kernel_extern`).

    Attributes
    ----------
    address
        Of its ``double step(void *state, double z, double cmd)``.
    state
        Its state, initialised, in a buffer of this run's own (its address is passed; updated in place).
    saturation
        u_max, V: the kernel clips u to it and counts the samples at it.
    period
        Its sample period, s.
    """

    address: int
    state: Array
    saturation: float
    period: float


def _base_streams(plant: SampledPlant, N: int, base_rng: np.random.Generator) -> tuple[int, float, Array, Array, Array]:
    """(mode, drive sd, coef, q, record) of the base motion: eq. (17) in the kernel, or the model's record."""
    m, bm = plant.substeps, plant.base_motion
    if bm is None:
        return K.BASE_NONE, 0.0, np.zeros(16), np.zeros((2, 2)), np.zeros(0)
    modal = _modal(bm) if isinstance(bm, ShapedBaseMotion) else None
    if isinstance(bm, ShapedBaseMotion) and modal is not None and pcg64_address(base_rng) != 0:
        lam, Vinv, beta, cv, keep = modal  # ShapedBaseMotion.generate in modal coordinates, stepped in the kernel
        q0 = (Vinv @ draw_stationary(bm.stationary_cov, base_rng))[keep]
        return (K.BASE_MODAL, float(np.sqrt(bm.drive_variance)), modal_coefficients(lam, beta, cv),
                np.array([q0.real, q0.imag]), np.zeros(0))
    return K.BASE_RECORD, 0.0, np.zeros(16), np.zeros((2, 2)), np.asarray(bm.generate(N * m + 1, base_rng), dtype=float)


def pack(  # noqa: PLR0913
    plant: SampledPlant,
    form: FixedGainForm | ExternalStep,
    *,
    N: int,
    rng: np.random.Generator,
    command: tuple[float, float],
    discard: float,
    record: bool,
    record_substeps: bool,
    closed_form: bool = True,
) -> Packed:
    """The kernel's inputs for ``N`` samples of ``plant`` under ``form``, with the reference's streams.

    An :class:`ExternalStep` runs in the kernel through its C step, with an empty form.

    ``closed_form`` lets a sample whose friction torque stays constant be stepped in one
    piece (:func:`~gimbalstab.sim.kernel._closed_sample`); without it every substep is stepped.
    """
    T, m, nx = plant.period, plant.substeps, plant.Phi.shape[0]
    ff = plant.base_gyro  # a base gyro's feed-forward draws from a third child, as in the reference
    base_rng, noise_rng, *ff_rng = rng.spawn(2 if ff is None else 3)  # the reference's stream layout
    bmode, bsd, coef, q, base_record = _base_streams(plant, N, base_rng)
    gyro, gmode, nsd, gyro_record, gparams = plant.gyro_noise, K.GYRO_DRAW, 0.0, np.zeros((2, 0)), (1.0, 0.0)
    if gyro is not None and not isinstance(gyro, (InertialGyro, WhiteGyroNoise)):
        raise SimulationError(f"the compiled kernel has no gyro model {type(gyro).__name__}")
    if isinstance(gyro, WhiteGyroNoise) and pcg64_address(noise_rng) != 0:  # drawn in the kernel, as generate draws it
        nsd = float(np.sqrt(gyro.psd / T))
    elif gyro is not None:  # drawn up front, as the model draws it
        g = gyro.sample(N, T, noise_rng)
        gmode, gyro_record = K.GYRO_RECORD, np.array([g.voltage, g.rate_error])
        if isinstance(gyro, InertialGyro):
            gparams = (float(gyro.measure_params[0]), float(gyro.measure_params[1]))
    law = friction_arrays(plant)
    if law is None:
        raise SimulationError(f"the compiled kernel has no friction law {type(plant.friction).__name__}")
    c = np.asarray(plant.relative_rate, dtype=float)
    sticks = plant.friction is not None and bool(plant.friction.needs_external_torque)
    cg = float(c @ plant.Gamma)
    if sticks and not cg > 0.0:
        raise SimulationError(
            f"the relative rate responds to bearing torque with gain c.Gamma = {cg:.3g} <= 0 over a "
            "substep, so no friction torque can stick it; use relative_rate = 'bearing'"
        )
    wb, wa = split_drive_weights(plant) if plant.split is not None else (0.0, 1.0)
    ext = form if isinstance(form, ExternalStep) else None
    if ff is not None and ext is not None:
        raise SimulationError("a base gyro's feed-forward runs with a fixed-gain form, not a controller's C step")
    ff_noise = ff.noise(N, ff_rng[0]) if ff is not None else np.zeros(0)
    has_diag = isinstance(form, FixedGainForm) and form.F_c is not None and form.F_d is not None
    n = form.order if isinstance(form, FixedGainForm) else 0
    settings = K.settings(
        substeps=m, friction_code=law[0], base_mode=bmode, gyro_mode=gmode, gyro_state=plant.gyro_rate,
        lag=plant.lag, switch_substep=plant.switch_substep, split=plant.split is not None, los_row=plant.relative_rate_is_los,
        sticks=sticks, amp=plant.has_electrical_pole, closed_form=closed_form, has_diag=has_diag, record=record,
        record_base=record and bmode != K.BASE_NONE, record_substeps=record_substeps, period=T,
        torque_gain=plant.torque_gain, error_gain=plant.error_gain, scale_factor=plant.scale_factor,
        saturation=form.saturation, cmd_amplitude=command[0], cmd_start=command[1], discard=discard, base_sd=bsd,
        noise_sd=nsd, gyro_gain=gparams[0], gyro_quantum=gparams[1], c_gamma=cg, w_stick=stick_drive_weight(plant), w_before=wb, w_after=wa,
        base_pcg=pcg64_address(base_rng) if bmode == K.BASE_MODAL else 0,
        noise_pcg=pcg64_address(noise_rng) if nsd != 0.0 else 0, zig_rest=ziggurat_rest_address(), friction=law[1],
        step_fn=ext.address if ext else 0, step_ctx=ext.state.ctypes.data if ext else 0,
        feedforward=ff is not None, ff_params=ff.params if ff is not None else np.zeros(FF_NPARAM),
    )
    Phi_s, Gamma_s, Gamma_as = np.zeros((2, nx, nx)), np.zeros((2, nx)), np.zeros((2, nx))
    if plant.split is not None:
        Phi_s[0], Phi_s[1] = plant.split.Phi_before, plant.split.Phi_after
        Gamma_s[0], Gamma_s[1] = plant.split.Gamma_before, plant.split.Gamma_after
        Gamma_as[0], Gamma_as[1] = plant.split.Gamma_amp_before, plant.split.Gamma_amp_after
    Phi, Gamma = np.ascontiguousarray(plant.Phi, dtype=float), np.ascontiguousarray(plant.Gamma, dtype=float)
    Gamma_a = np.ascontiguousarray(plant.Gamma_amp, dtype=float)
    blk, Phi_m, Gamma_m = closed_form_blocks(Phi, Gamma, c, m) if closed_form else (
        np.zeros((nx + 1, m)), np.zeros((nx, nx)), np.zeros(nx))
    blk_a, Gamma_ma = np.zeros(m), np.zeros(nx)
    if closed_form and plant.has_electrical_pole:  # the same blocks for u's own column
        amp_blk, _, Gamma_ma = closed_form_blocks(Phi, Gamma_a, c, m)
        blk_a = np.ascontiguousarray(amp_blk[nx])
    active = np.flatnonzero(np.any(blk[:nx] != 0.0, axis=1)).astype(np.int64)
    plant_arrays = K.PlantArrays(Phi, Gamma, Phi_s, Gamma_s, np.array([c, c @ Phi]), blk, active, Phi_m, Gamma_m,
                                 Gamma_a, Gamma_as, blk_a, Gamma_ma)

    def vec(a: object, size: int) -> Array:
        return np.ascontiguousarray(np.asarray(a, dtype=float).reshape(size))

    if isinstance(form, ExternalStep):
        form_arrays = K.FormArrays(np.zeros((0, 0)), np.zeros((0, 2)), *(np.zeros(k) for k in (0, 2, 0, 0, 2)))
    else:
        form_arrays = K.FormArrays(
            np.ascontiguousarray(np.asarray(form.A_c, dtype=float).reshape(n, n)),
            np.ascontiguousarray(np.asarray(form.B_c, dtype=float).reshape(n, 2)),
            vec(form.C_c, n), vec(form.D_c, 2), vec(form.E_c, n),
            vec(form.F_c, n) if has_diag else np.zeros(n), vec(form.F_d, 2) if has_diag else np.zeros(2),
        )
    fric_s = np.zeros(1)
    if plant.friction is not None and plant.friction.state_size:
        fric_s[:] = plant.friction.initial_state()
    run = K.Run(settings, plant_arrays, form_arrays, K.Streams(coef, base_record, gyro_record, ff_noise))
    state = K.State(np.zeros(nx), np.zeros(n), q, fric_s, np.zeros(plant.lag + 1), np.zeros(1, dtype=np.int64),
                    np.zeros(K.N_ACC), np.full(1, np.nan))
    return Packed(run, state, keep=(base_rng, noise_rng, *((ext.state,) if ext else ())))


def _modal(bm: ShapedBaseMotion) -> tuple[Array, Array, Array, Array, Array] | None:
    """eq. (17) in the modal coordinates of ShapedBaseMotion.generate, one recursion per conjugate pair.

    Returns (lam, V^-1, beta, cv, kept modes) for a filter of two conjugate pairs with
    well-conditioned eigenvectors, the case the kernel's loop serves; else None (the model's
    record is used). Cached per filter.
    """
    key = id(bm)
    hit = _MODAL_CACHE.get(key)
    if hit is not None and hit[0] is bm:
        return hit[1]
    Phi_b, gamma, c = bm.filter.A, bm.filter.B[:, 0], bm.filter.C[0]
    lam, V = np.linalg.eig(Phi_b)
    out: tuple[Array, Array, Array, Array, Array] | None = None
    upper = np.flatnonzero(lam.imag > 0)
    if np.linalg.cond(V) <= 1e8 and len(lam) == 4 and len(upper) == 2 and np.sum(lam.imag < 0) == 2:
        Vinv = np.linalg.inv(V)  # one recursion per pair, its output doubled: 2 Re(cv q)
        out = (lam[upper], Vinv, (Vinv @ gamma)[upper], (c @ V)[upper] * 2.0, upper)
    if len(_MODAL_CACHE) > 64:
        _MODAL_CACHE.clear()
    _MODAL_CACHE[key] = (bm, out)
    return out


_MODAL_CACHE: dict[int, tuple[ShapedBaseMotion, tuple[Array, Array, Array, Array, Array] | None]] = {}
