"""The physical plant structure the fit adjusts, and its sampled frequency response.

The response from the motor command u (V) to the gyro-error reading z (V) of the sampled
loop is the ZOH discretization (with the computation delay delta) of

    z/u = -10 K_G G_g(s) (b_0 / s + sum_i a_i s / (s^2 + 2 zeta_i w_i s + w_i^2)),

with b_0 = K_c K_T / J the rigid-body gain and a_i = K_c K_T alpha_i the modal gains per volt,
closed optionally through a viscous friction b (in-oz s/rad) on the friction's relative rate:
torque = K_c K_T u - b c.x. Friction dithered by the base motion acts on a small excitation as
such a damping (for a Coulomb level T_o and a Gaussian relative rate of density p(0) at zero,
b = 2 T_o p(0)); on the LOS rate it takes damping from a non-collocated mode, so a fit without
it finds the mode's damping too low.
The gyro G_g, the error gain 10, the scale factor K_G and the torque gain K_c K_T are taken
from the config; the fit adjusts b_0, every (f_i, zeta_i, a_i) and optionally delta. It is
the same model that the design and the simulator build (:func:`gimbalstab.model.plant.build_model`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gimbalstab.errors import ConfigError
from gimbalstab.model.lti import ContinuousSS, DiscreteSS, delayed_zoh
from gimbalstab.model.plant import build_model
from gimbalstab.params import GimbalParams, ModeParams, Scenario

Array = np.ndarray


@dataclass(frozen=True, kw_only=True)
class PlantStructure:
    """What the fit holds fixed: the gyro, gains and sampling of the config, and the model order.

    Attributes
    ----------
    scenario
        The config the experiment ran with (gyro, actuator, estimator, sampling).
    modes
        N, the number of flexible modes.
    fit_delay
        Whether the computation delay delta is a parameter (else the config's is used).
    friction_damping
        Whether the viscous friction b on the relative rate of ``[friction] relative_rate`` is a parameter.
    """

    scenario: Scenario
    modes: int
    fit_delay: bool = False
    friction_damping: bool = True

    @property
    def torque_gain(self) -> float:
        """K_c K_T, in-oz/V."""
        return self.scenario.actuator.torque_gain

    @property
    def names(self) -> tuple[str, ...]:
        """Names of the parameter vector theta, in order."""
        out = ["rigid_body_gain"]
        for i in range(self.modes):
            out += [f"modes[{i}].frequency_hz", f"modes[{i}].damping", f"modes[{i}].gain_per_volt"]
        out += ["friction_damping"] if self.friction_damping else []
        return tuple(out + (["delay"] if self.fit_delay else []))

    def split(self, theta: Array) -> tuple[float, Array, float]:
        """theta as (b_0, an (N, 3) array of (f_i Hz, zeta_i, a_i), delta s)."""
        n = 1 + 3 * self.modes + int(self.friction_damping)
        delay = float(theta[n]) if self.fit_delay else self.scenario.sampling.delay
        return float(theta[0]), np.asarray(theta[1 : 1 + 3 * self.modes], dtype=float).reshape(self.modes, 3), delay

    def damping_of(self, theta: Array) -> float:
        """b, the viscous friction on the relative rate, in-oz s/rad (0 when not fitted)."""
        return float(theta[1 + 3 * self.modes]) if self.friction_damping else 0.0

    def gimbal(self, theta: Array) -> GimbalParams:
        """The physical gimbal of theta: J = K_c K_T / b_0, alpha_i = a_i / (K_c K_T)."""
        b0, modes, _ = self.split(theta)
        kckt = self.torque_gain
        return GimbalParams(
            inertia=kckt / b0,
            modes=tuple(ModeParams(frequency_hz=float(f), damping=float(max(zeta, 0.0)), modal_gain=float(a) / kckt)
                        for f, zeta, a in modes),
        )

    def theta_of(self, gimbal: GimbalParams, *, friction_damping: float = 0.0) -> Array:
        """The parameter vector of a physical gimbal (the inverse of :meth:`gimbal`), with the config's delay.

        Raises
        ------
        ConfigError
            ``gimbal`` has another number of modes than this structure.
        """
        if len(gimbal.modes) != self.modes:
            raise ConfigError(f"the structure has {self.modes} modes, found {len(gimbal.modes)}", key="gimbal.modes")
        kckt = self.torque_gain
        theta = [kckt / gimbal.inertia]
        for m in gimbal.modes:
            theta += [m.frequency_hz, m.damping, m.modal_gain * kckt]
        theta += [friction_damping] if self.friction_damping else []
        theta += [self.scenario.sampling.delay] if self.fit_delay else []
        return np.asarray(theta, dtype=float)

    def response(self, theta: Array, frequency_hz: Array) -> Array:
        """z/u of the sampled loop at each frequency, V/V, complex shape (L,).

        Examples
        --------
        >>> import numpy as np
        >>> from gimbalstab.config import load_scenario
        >>> s = load_scenario(overrides={"gyro": {"model": "ideal"}, "gimbal": {"modes": []}})
        >>> st = PlantStructure(scenario=s, modes=0, friction_damping=False)
        >>> b0, T = 0.5, s.sampling.period
        >>> g = st.response(np.array([b0]), np.array([10.0]))
        >>> zi = np.exp(2j * np.pi * 10.0 * T)
        >>> bool(np.isclose(g[0], -s.gyro.error_gain * s.gyro.scale_factor * b0 * T / (zi - 1.0)))
        True
        """
        s = self.scenario
        model = build_model(gimbal=self.gimbal(theta), gyro=s.gyro, actuator=s.actuator, estimator=s.estimator)
        t = model.truth
        c = model.states.relative_rate(s.friction.relative_rate)
        A = t.A - self.damping_of(theta) * np.outer(model.bearing_torque, c)  # bearing torque -b c.x
        plant = ContinuousSS(A=A, B=t.B * model.torque_gain, C=t.C, D=t.D)
        _, _, delay = self.split(theta)
        Phi, B0, B1 = delayed_zoh(plant, period=s.sampling.period, delay=min(max(delay, 0.0), s.sampling.period))
        C = -model.error_gain * model.scale_factor * plant.C[1:2]
        zc = np.exp(2j * np.pi * np.asarray(frequency_hz, dtype=float) * s.sampling.period)
        d = np.zeros((1, 1))
        out = DiscreteSS(A=Phi, B=B0, C=C, D=d, dt=s.sampling.period).response_at(zc)[:, 0, 0]
        if np.any(B1):
            out = out + DiscreteSS(A=Phi, B=B1, C=C, D=d, dt=s.sampling.period).response_at(zc)[:, 0, 0] / zc
        return np.asarray(out)

    def known_poles(self) -> Array:
        """The discrete poles the config fixes: the rigid body's z = 1 and the second-order gyro's pair."""
        poles = [1.0 + 0j]
        g = self.scenario.gyro
        if g.model == "second_order":
            w, zeta = g.frequency, g.damping
            lam = np.roots([1.0, 2.0 * zeta * w, w * w])
            poles += list(np.exp(lam * self.scenario.sampling.period))
        return np.asarray(poles, dtype=complex)
