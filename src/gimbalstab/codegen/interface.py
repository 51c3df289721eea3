"""The interface comment of a generated header: signals with units and signs, timing, faults, provenance.

A firmware engineer who has only the header must learn from it what z, cmd and u are, when
to call the step and apply its output, and what to do on each fault; this module writes that
text from the plant's constants and the design's record.
"""

from __future__ import annotations

from dataclasses import dataclass
from string import Template

from gimbalstab.codegen.literals import c_literal, c_table
from gimbalstab.design.lqg import DiscretePlantModel
from gimbalstab.errors import ConfigError

EXAMPLE_RATE = 0.005  # rad/s: the command of the examples, a small slew well inside the saturation

#: The signals and the call order (placeholders filled by :meth:`Interface.comment`).
INTERFACE_SIGNALS = """/*
 * INTERFACE
 *
 * Signals (all in volts, sampled once per period T = $period_ms ms):
 *   z    gyro error, the input to ${name}_step:
 *          z = $error_gain * (cmd - K_G * w_gyro) + v
 *        with w_gyro the gyro's measured LOS rate (rad/s), K_G = $scale_factor V/(rad/s) the
 *        gyro scale factor and v the ADC's noise: z > 0 when the LOS turns slower than
 *        commanded. (The gyro reads K_G * w_gyro volts; z is $error_gain times cmd minus that.)
 *   cmd  commanded LOS rate, in gyro volts: cmd = K_G * rate, so $example_rate rad/s is
 *        cmd = $example_cmd V; 0 holds the line of sight still in inertial space.
 *   u    amplifier command, the return value of ${name}_step, |u| <= $u_max V; the motor
 *        torque is $torque_per_volt in-oz per volt of u, and u > 0 accelerates the gimbal towards
 *        positive LOS rate (the direction in which the gyro reads positive).
 *
 * Call order, every T = $period_ms ms (a timer interrupt at $rate_hz Hz):
 *   1. sample the gyro and the command, form z;
 *   2. u = ${name}_step(&state, z, cmd);
 *   3. apply u to the amplifier $apply.
 *   Call ${name}_init once before the first sample. A late or missed call is not
 *   compensated: run ${name}_step at a fixed rate, from one context only.
 *
"""

#: The fault bits of a fixed-gain controller; another controller passes its own to :meth:`Interface.comment`.
FIXED_GAIN_FAULTS = """ * Faults (bits of state.fault, sticky until ${name}_reset; state.n_faults counts them):
 *   ${NAME}_FAULT_INPUT     z or cmd was not finite or outside |z| <= $z_limit V, |cmd| <= $cmd_limit V.
 *                           The sample was ignored and the last u returned again. One is harmless;
 *                           if they recur, check the gyro, the ADC and their wiring.
 *   ${NAME}_FAULT_OUTAGE    $input_fault_limit samples in a row were rejected: the held u is stale, so
 *                           the output is the safe value $safe V, and the next good sample restarts
 *                           the controller from rest. The gyro or the ADC is lost: stop the loop
 *                           and find why if it does not come back.
 *   ${NAME}_FAULT_STATE     the controller state overflowed (u_lin not finite): the output is the
 *                           safe value $safe V until ${name}_reset. The loop is not the designed
 *                           one (wrong plant, wrong period or sign); find why before resetting.
 *   ${NAME}_FAULT_INNOVATION (LQG only) the gyro disagrees with the model beyond the monitor's gate
 *                           (a disturbance or fault the design did not expect). The controller
 *                           re-initialises its estimator by itself after a run of violations
 *                           (state.n_reinits); if they recur, check the gimbal and the sensor.
 *
"""

INTERFACE_TAIL = """ * Design: $design
 * Margins at the plant input, with the modelled delay: $margins
 */"""

INTERFACE = Template(INTERFACE_SIGNALS + FIXED_GAIN_FAULTS + INTERFACE_TAIL)


@dataclass(frozen=True, kw_only=True)
class Interface:
    """The plant constants and the design record that a header explains its signals with.

    Attributes
    ----------
    scale_factor
        K_G, V/(rad/s): the gyro volts per rad/s of LOS rate.
    error_gain
        The gain of the gyro error on (cmd - gyro volts), V/V (10 on the brassboard).
    torque_per_volt
        K_c K_T, in-oz of motor torque per volt of u.
    delay
        The computation delay the loop was analysed at, s: u is applied this long after z is sampled.
    design
        One line: family and how it was made.
    margins
        One line: the loop's margins at that delay.
    plant
        The config's linear plant sampled with that delay (``x' = A_d x + B_0 u_k + B_1 u_{k-1}``,
        ``z = C x + error_gain cmd``): the stand-in gimbal of ``main_example.c``.
    """

    scale_factor: float  # V/(rad/s)
    error_gain: float  # V/V
    torque_per_volt: float  # in-oz/V
    delay: float  # s
    design: str
    margins: str
    plant: DiscretePlantModel

    def __post_init__(self) -> None:
        for key in ("scale_factor", "error_gain", "torque_per_volt"):
            if not getattr(self, key) > 0:
                raise ConfigError(f"must be > 0, found {getattr(self, key)!r}", key=key)
        if not self.delay >= 0:
            raise ConfigError(f"must be >= 0 s, found {self.delay!r}", key="delay")

    def comment(self, *, name: str, period: float, saturation: float, z_limit: float, cmd_limit: float,
                safe_output: float, input_fault_limit: int, faults: str = FIXED_GAIN_FAULTS) -> str:
        """The header's INTERFACE comment for controller ``name`` at ``period`` s.

        ``faults`` is the text of the fault bits, with the same placeholders as
        :data:`FIXED_GAIN_FAULTS` (``$$NAME``, ``$$z_limit``, ``$$safe``, ...).
        """
        rate = EXAMPLE_RATE
        apply = ("as soon as it is computed: the design assumes no delay" if self.delay == 0.0 else
                 f"{self.delay * 1e3:g} ms after sampling z in step 1 (the delay the design was made and checked for)")
        return Template(INTERFACE_SIGNALS + faults + INTERFACE_TAIL).substitute(
            name=name, NAME=name.upper(), period_ms=f"{period * 1e3:g}", rate_hz=f"{1.0 / period:g}",
            error_gain=f"{self.error_gain:g}", scale_factor=f"{self.scale_factor:g}", example_rate=f"{rate:g}",
            example_cmd=f"{rate * self.scale_factor:.6g}", u_max=f"{saturation:g}",
            torque_per_volt=f"{self.torque_per_volt:g}", apply=apply, z_limit=f"{z_limit:g}",
            cmd_limit=f"{cmd_limit:g}", safe=f"{safe_output:g}", input_fault_limit=str(input_fault_limit), design=self.design, margins=self.margins,
        )

    def example_values(self) -> dict[str, str]:
        """The stand-in gimbal's constants for ``main_example.c`` (:data:`EXAMPLE_LOOP`), as C literals."""
        p = self.plant
        tables = "".join(c_table(f"PLANT_{k}", v, real_t="double", real="double", comment=c) for k, v, c in (
            ("A", p.Ad, "plant state to next state"), ("B0", p.B0, "u of this sample to next state, per V"),
            ("B1", p.B1, "u of the sample before (acting until the delay has passed), per V"),
            ("C", p.C, "plant state to z, V per state unit")))
        return {
            "plant_order": str(p.Ad.shape[0]), "plant_tables": tables, "scale_factor": c_literal(self.scale_factor),
            "error_gain": c_literal(self.error_gain), "delay_ms": f"{self.delay * 1e3:g}", "rate": c_literal(EXAMPLE_RATE),
        }
