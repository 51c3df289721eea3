"""The sampled-data closed loop: the readable NumPy reference path (docs/model.md).

At each sample t_k the gyro is read, ``z_k = 10 (cmd_k - K_G gyro_rate) + v_k``; the
controller returns u_k, which reaches the plant at t_k + delta (the plant's loop delay:
the computation delay plus the measurement's transport delay, 0 by default) and is held
until t_{k+1} + delta; before t_k + delta the plant still sees the previous control
(u_{k<0} = 0). A delay of L T + r, L whole samples (docs/model.md), runs the controls
through an L-sample FIFO. The plant advances by ``substeps`` exact ZOH steps,
with the friction law stepped at the start of each substep, on the relative rate
``c . x - theta_dot_B`` of that instant, and its torque held over the substep. A switch
t_k + delta inside a substep cuts that substep into two exact ZOH pieces
(:class:`gimbalstab.sim.plant.DelaySplit`), with the friction still held over both.
A base gyro (``plant.base_gyro``) reads theta_dot_B(t_k) plus its own noise, and its friction
feed-forward u_ff enters the controller's step in the residual form (docs/base-sensor.md).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

import numpy as np

from gimbalstab.controllers.base import Controller, NoControl
from gimbalstab.controllers.fixed_gain import FixedGainController, fixed_gain_form_of
from gimbalstab.errors import SimulationError
from gimbalstab.model.faults import Fault, FaultInjector
from gimbalstab.model.friction import stick_torque
from gimbalstab.model.noise import GyroSamples
from gimbalstab.sim.plant import SampledPlant, split_drive_weights, stick_drive_weight
from gimbalstab.sim.results import SimResult

DIVERGENCE_RATE = 1e3  # rad/s: a LOS rate past this means the loop has gone unstable


@dataclass(frozen=True, kw_only=True)
class Command:
    """A command profile: 0 before ``start``, ``amplitude`` (V, gyro volts) from then on.

    The steady LOS rate of a step is amplitude / K_G; :meth:`rate_step` builds one
    from a rate.
    """

    amplitude: float = 0.0  # V
    start: float = 0.0  # s

    @classmethod
    def zero(cls) -> Command:
        return cls()

    @classmethod
    def rate_step(cls, rate: float, *, scale_factor: float, start: float = 0.0) -> Command:
        """A step to ``rate`` rad/s, i.e. cmd = K_G rate (docs/model.md)."""
        return cls(amplitude=rate * scale_factor, start=start)

    def sample(self, time: np.ndarray) -> np.ndarray:
        return np.where(time >= self.start, self.amplitude, 0.0)


def _feedforward_controller(controller: Controller) -> FixedGainController:
    """The controller as one that takes u_ff: itself, or its fixed-gain form's bare runtime."""
    if isinstance(controller, FixedGainController):
        return controller
    form = fixed_gain_form_of(controller)
    if form is None:
        raise SimulationError(f"a base gyro's feed-forward runs with a fixed-gain controller, found {type(controller).__name__}")
    ctl = FixedGainController(form, faults=None)
    ctl.reset()
    return ctl


def simulate(
    plant: SampledPlant,
    controller: Controller,
    *,
    duration: float,
    rng: np.random.Generator,
    command: Command = Command(),
    record_substeps: bool = False,
    progress: Callable[[float], None] | None = None,
    engine: Literal["auto", "compiled", "reference"] = "auto",
    faults: tuple[Fault, ...] = (),
    truth_at: Callable[[int], SampledPlant] | None = None,
) -> SimResult:
    """Run the closed loop for ``duration`` seconds.

    A controller with a fixed-gain form (:func:`~gimbalstab.controllers.fixed_gain_form_of`)
    on a plant whose models the kernel knows runs on the compiled kernel of
    :mod:`gimbalstab.sim.kernel`; the result equals the reference loop's to rounding
    (about 1e-14 relative). The compiled path leaves the controller object untouched.

    Parameters
    ----------
    plant
        From :func:`gimbalstab.sim.sampled_plant`.
    controller
        Anything with ``reset()`` and ``step(z, cmd) -> u``; it is reset first.
    duration
        Simulated time, s.
    rng
        Root of the random streams: the base motion and the gyro noise draw from two
        children spawned from it, so switching the controller leaves them unchanged.
    command
        The command profile.
    record_substeps
        Keep x1, the friction's relative rate and its torque at every substep as well.
    progress
        Called with the fraction done, about a hundred times per run.
    engine
        ``"auto"`` (compiled when possible), ``"compiled"`` (an error when not possible)
        or ``"reference"`` (this module's readable NumPy loop).
    faults
        Applied to z before the controller and to u after it (:mod:`gimbalstab.model.faults`);
        ``measurement`` and ``control`` then hold the faulted values. Runs the reference loop.
    truth_at
        A time-varying truth: sample k advances with ``truth_at(k)``'s Phi, Gamma and split
        (its disturbances and gains are ``plant``'s). Runs the reference loop.

    Examples
    --------
    >>> import numpy as np
    >>> from gimbalstab.config import load_scenario
    >>> from gimbalstab.controllers import NoControl
    >>> from gimbalstab.sim import sampled_plant
    >>> p = sampled_plant(load_scenario())
    >>> r = simulate(p, NoControl(period=p.period), duration=0.1, rng=np.random.default_rng(1))
    >>> r.los_rate.shape
    (40,)
    """
    if not duration > 0:
        raise SimulationError(f"duration must be > 0 s, found {duration}")
    if isinstance(controller, NoControl) and math.isnan(controller.period):  # u = 0 at any rate: the plant's
        controller = NoControl(period=plant.period)
    if not abs(controller.period - plant.period) <= 1e-12 * plant.period:  # a NaN period is refused too
        raise SimulationError(
            f"controller period {controller.period} s differs from the plant's sample period {plant.period} s"
        )
    if engine not in ("auto", "compiled", "reference"):
        raise SimulationError(f"engine must be 'auto', 'compiled' or 'reference', found {engine!r}")
    if (faults or truth_at is not None) and engine == "compiled":
        raise SimulationError("the compiled engine runs no faults and no truth schedule; use engine='reference'")
    inject = FaultInjector(faults, period=plant.period) if faults else None
    if engine != "reference" and inject is None and truth_at is None:
        from gimbalstab.sim import batch  # numba is imported on first use

        form = fixed_gain_form_of(controller)
        if form is not None and batch.supported(plant):
            return batch.simulate_compiled(
                plant,
                form,
                duration=duration,
                rng=rng,
                command=(command.amplitude, command.start),
                record_substeps=record_substeps,
                progress=progress,
            )
        if engine == "compiled":
            raise SimulationError(
                f"the compiled engine runs fixed-gain controllers on known friction laws; "
                f"found {type(controller).__name__} with {type(plant.friction).__name__}"
            )
    T, m = plant.period, plant.substeps
    N = int(round(duration / T))
    ff = plant.base_gyro  # a base gyro's friction feed-forward (docs/base-sensor.md), on its own third stream
    base_rng, noise_rng, *ff_rng = rng.spawn(2 if ff is None else 3)
    # the base rate at every substep boundary, the run's end included (a stick torque needs the next one)
    base = plant.base_motion.generate(N * m + 1, base_rng) if plant.base_motion else np.zeros(N * m + 1)
    gyro = plant.gyro_noise
    noise = gyro.sample(N, T, noise_rng) if gyro else GyroSamples(voltage=np.zeros(N), rate_error=np.zeros(N))
    time = np.arange(N) * T
    cmd = command.sample(time)
    ff_noise = ff.noise(N, ff_rng[0]) if ff is not None else np.zeros(0)
    ff_controller = _feedforward_controller(controller) if ff is not None else None
    reading_prev = math.nan

    los = np.full(N, np.nan)
    ctrl = np.full(N, np.nan)
    fric = np.full(N, np.nan)
    fhat = np.full(N, np.nan)
    meas = np.full(N, np.nan)
    sub = np.full(N * m if record_substeps else 0, np.nan)
    sub_rel = np.full(N * m if record_substeps and plant.friction is not None else 0, np.nan)
    sub_fric = np.full(len(sub_rel), np.nan)

    Phi, Gamma, Gamma_amp, kckt = plant.Phi, plant.Gamma, plant.Gamma_amp, plant.torque_gain
    amp = plant.has_electrical_pole  # u also enters through Gamma_amp (an electrical pole)
    law = plant.friction
    state = law.initial_state() if law else np.zeros(0)
    c, los_row = plant.relative_rate, plant.relative_rate_is_los
    sticks = law is not None and law.needs_external_torque
    h = T / m
    js, split = plant.switch_substep, plant.split
    w_before, w_after = split_drive_weights(plant) if split is not None else (0.0, 1.0)
    w_stick = stick_drive_weight(plant)
    x = np.zeros(Phi.shape[0])
    gi = plant.gyro_rate
    lag = plant.lag
    past = [0.0] * (lag + 1)  # u_{k-1}, ..., u_{k-1-L}: the FIFO of a delay of L whole samples
    controller.reset()
    diverged_at = None
    tick = max(1, N // 100)
    for k in range(N):
        if truth_at is not None and (now := truth_at(k)).Phi is not Phi:
            Phi, Gamma, Gamma_amp, split = now.Phi, now.Gamma, now.Gamma_amp, now.split
            c, los_row = now.relative_rate, now.relative_rate_is_los  # a bearing's row moves with the modes
            amp = now.has_electrical_pole
            w_before, w_after = split_drive_weights(now) if split is not None else (0.0, 1.0)
            w_stick = stick_drive_weight(now)
        reading = gyro.measure(x[gi], noise.rate_error[k]) if gyro else x[gi]
        z = plant.error_gain * (cmd[k] - plant.scale_factor * reading) + noise.voltage[k]
        z = inject.measurement(k, float(z)) if inject else z
        if ff_controller is not None and ff is not None:  # u = clip(u_lin + u_ff), the residual form
            reading = base[k * m] + ff_noise[k]
            t_ff = ff.torque(cmd=float(cmd[k]), reading=reading, previous=reading_prev)
            reading_prev = reading
            u = ff_controller.step(float(z), float(cmd[k]), t_ff / ff.torque_gain)
            # the residual's estimate plus T_ff,k: the total. T_ff,k even when a delayed plant still holds an
            # earlier T_ff: it is the freshest prediction of T_f(t_k), and tracks it better (test_base_gyro.py)
            fhat[k] = ff_controller.friction_estimate + t_ff
        else:
            u = controller.step(float(z), float(cmd[k]))
            fhat[k] = getattr(controller, "friction_estimate", np.nan)
        u = inject.control(k, u) if inject else u
        los[k], ctrl[k], meas[k] = x[0], u, z
        u_new, u_prev = (u if lag == 0 else past[lag - 1]), past[lag]  # u_{k-L} after the switch, u_{k-L-1} before
        past = [u, *past[:-1]]
        j0 = k * m
        for j in range(m):
            tf = 0.0
            if law is not None:
                rel = (x[0] if los_row else float(c @ x)) - base[j0 + j]
                stick = 0.0
                if sticks:  # the torque that would hold the relative rate at zero over this substep
                    if split is not None and j == split.index:
                        drive = kckt * (w_before * u_prev + w_after * u_new)
                    else:
                        drive = kckt * (w_stick * (u_new if j >= js else u_prev))
                    stick = stick_torque(c=c, Phi=Phi, Gamma=Gamma, x=x, drive_torque=drive,
                                         next_base_rate=base[j0 + j + 1])
                tf, state = law.step(state, rel, h, stick)
                if record_substeps:
                    sub_rel[j0 + j], sub_fric[j0 + j] = rel, tf
            if j == 0:
                fric[k] = tf
            if record_substeps:
                sub[j0 + j] = x[0]
            if split is not None and j == split.index:  # u_{k-1} for r s, then u_k for h - r s
                x_mid = split.Phi_before @ x + split.Gamma_before * (kckt * u_prev - tf)
                if amp:
                    x_mid = x_mid + split.Gamma_amp_before * (kckt * u_prev)
                x = split.Phi_after @ x_mid + split.Gamma_after * (kckt * u_new - tf)
                if amp:
                    x = x + split.Gamma_amp_after * (kckt * u_new)
            else:
                u_j = u_new if j >= js else u_prev
                x = Phi @ x + Gamma * (kckt * u_j - tf)
                if amp:  # the commanded torque's own column: x' = Phi x + Gamma (b u - T_f) + Gamma_amp b u
                    x = x + Gamma_amp * (kckt * u_j)
        if not (np.all(np.isfinite(x)) and abs(x[0]) < DIVERGENCE_RATE):
            diverged_at = float((k + 1) * T)
            break
        if progress is not None and (k + 1) % tick == 0:
            progress((k + 1) / N)
    return SimResult(
        time=time,
        los_rate=los,
        base_rate=base[: N * m : m].copy(),
        control=ctrl,
        friction=fric,
        friction_estimate=fhat,
        command=cmd,
        measurement=meas,
        gyro_output=cmd - meas / plant.error_gain,
        substep_time=np.arange(len(sub)) * (T / m),
        substep_los_rate=sub,
        substep_relative_rate=sub_rel,
        substep_friction=sub_fric,
        diverged_at=diverged_at,
        meta={"duration": float(N * T), "substeps": m, "period": T, "delay": plant.delay},
    )
