"""The sampled-data closed loop: the readable NumPy reference path (DESIGN.md 1.8).

At each sample t_k the gyro is read, ``z_k = 10 (cmd_k - K_G x4) + v_k``; the
controller returns u_k, which reaches the plant at t_k + delta (the plant's computation
delay, 0 by default) and is held until t_{k+1} + delta; before t_k + delta the plant
still sees u_{k-1} (u_{-1} = 0). The plant advances by ``substeps`` exact ZOH steps,
with the friction evaluated at the start of each substep and held over it. A switch
t_k + delta inside a substep cuts that substep into two exact ZOH pieces
(:class:`gimbalstab.sim.plant.DelaySplit`), with the friction still held over both.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

import numpy as np

from gimbalstab.controllers.base import Controller
from gimbalstab.controllers.fixed_gain import fixed_gain_form_of
from gimbalstab.errors import SimulationError
from gimbalstab.sim.plant import SampledPlant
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
        """A step to ``rate`` rad/s, i.e. cmd = K_G rate (DESIGN.md 1.5)."""
        return cls(amplitude=rate * scale_factor, start=start)

    def sample(self, time: np.ndarray) -> np.ndarray:
        return np.where(time >= self.start, self.amplitude, 0.0)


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
) -> SimResult:
    """Run the closed loop for ``duration`` seconds.

    A controller with a fixed-gain form (:func:`~gimbalstab.controllers.fixed_gain_form_of`)
    on a plant whose friction law the kernel knows runs on the compiled kernel of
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
        Keep x1 at every substep as well.
    progress
        Called with the fraction done, about a hundred times per run.
    engine
        ``"auto"`` (compiled when possible), ``"compiled"`` (an error when not possible)
        or ``"reference"`` (this module's readable NumPy loop).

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
    if abs(controller.period - plant.period) > 1e-12 * plant.period:
        raise SimulationError(
            f"controller period {controller.period} s differs from the plant's sample period {plant.period} s"
        )
    if engine not in ("auto", "compiled", "reference"):
        raise SimulationError(f"engine must be 'auto', 'compiled' or 'reference', found {engine!r}")
    if engine != "reference":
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
    base_rng, noise_rng = rng.spawn(2)
    base = plant.base_motion.generate(N * m, base_rng) if plant.base_motion else np.zeros(N * m)
    noise = plant.gyro_noise.generate(N, T, noise_rng) if plant.gyro_noise else np.zeros(N)
    time = np.arange(N) * T
    cmd = command.sample(time)

    los = np.full(N, np.nan)
    ctrl = np.full(N, np.nan)
    fric = np.full(N, np.nan)
    fhat = np.full(N, np.nan)
    meas = np.full(N, np.nan)
    sub = np.full(N * m if record_substeps else 0, np.nan)

    Phi, Gamma, kckt = plant.Phi, plant.Gamma, plant.torque_gain
    law = plant.friction
    js, split = plant.switch_substep, plant.split
    x = np.zeros(5)
    u_prev = 0.0  # u_{k-1}, applied until t_k + delta
    controller.reset()
    diverged_at = None
    tick = max(1, N // 100)
    for k in range(N):
        z = plant.error_gain * (cmd[k] - plant.scale_factor * x[3]) + noise[k]
        u = controller.step(float(z), float(cmd[k]))
        los[k], ctrl[k], meas[k] = x[0], u, z
        fhat[k] = getattr(controller, "friction_estimate", np.nan)
        j0 = k * m
        for j in range(m):
            tf = law.torque(x[0] - base[j0 + j]) if law else 0.0
            if j == 0:
                fric[k] = tf
            if record_substeps:
                sub[j0 + j] = x[0]
            if split is not None and j == split.index:  # u_{k-1} for r s, then u_k for h - r s
                x_mid = split.Phi_before @ x + split.Gamma_before * (kckt * u_prev - tf)
                x = split.Phi_after @ x_mid + split.Gamma_after * (kckt * u - tf)
            else:
                x = Phi @ x + Gamma * (kckt * (u if j >= js else u_prev) - tf)
        u_prev = u
        if not (np.all(np.isfinite(x)) and abs(x[0]) < DIVERGENCE_RATE):
            diverged_at = float((k + 1) * T)
            break
        if progress is not None and (k + 1) % tick == 0:
            progress((k + 1) / N)
    return SimResult(
        time=time,
        los_rate=los,
        base_rate=base[::m].copy(),
        control=ctrl,
        friction=fric,
        friction_estimate=fhat,
        command=cmd,
        measurement=meas,
        gyro_output=cmd - meas / plant.error_gain,
        substep_time=np.arange(len(sub)) * (T / m),
        substep_los_rate=sub,
        diverged_at=diverged_at,
        meta={"duration": float(N * T), "substeps": m, "period": T, "delay": plant.delay},
    )
