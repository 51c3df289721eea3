"""Runtime of the one fixed-gain form, failing safe on inputs and states it must not trust.

One step of the form (:mod:`gimbalstab.design.fixed_gain`), with e = [z, cmd]::

    u_lin = C_c x_c + D_c e
    u     = clip(u_lin, -u_max, u_max)
    x_c  <- A_c x_c + B_c e + E_c (u - u_lin)

(with a base gyro's friction feed-forward u_ff in the residual form of docs/base-sensor.md:
u = clip(u_lin + u_ff), x_c <- ... + E_c (u - u_ff - u_lin)), around which the controller
applies a :class:`FaultPolicy`: a sample whose z or cmd is not finite or lies outside its
span is rejected (input fault: the state is left as it was and the last output is held), a
run of ``input_fault_limit`` rejected samples in a row (an input outage) sets the output to
the safe value and restarts the state from zero at the next trusted sample, and a state that
has overflowed (u_lin not finite) sets the output to the policy's safe value until
:meth:`FixedGainController.reset`.
An :class:`~gimbalstab.controllers.monitor.InnovationMonitor`, when given, watches the
estimator's innovation of every accepted sample and re-initialises the estimator when it
stays implausible (:mod:`gimbalstab.controllers.monitor`).
The generated C (:mod:`gimbalstab.codegen`) does the same, operation for operation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from gimbalstab.controllers.monitor import FAULT_INNOVATION, InnovationMonitor, MonitorState
from gimbalstab.design.fixed_gain import FixedGainForm
from gimbalstab.errors import ConfigError

FAULT_INPUT = 1  # z or cmd was not finite or outside its span: the sample was rejected
FAULT_STATE = 2  # u_lin was not finite: x_c has overflowed; the output is the safe value until reset
FAULT_OUTAGE = 8  # input_fault_limit samples in a row were rejected: the safe output, then a restart from x_c = 0
#: The largest ``input_fault_limit``: the C counts the run in an ``unsigned int``, 16 bits on some targets.
INPUT_FAULT_LIMIT_MAX = 65535


@dataclass(frozen=True, kw_only=True)
class FaultPolicy:
    """Which inputs a fixed-gain controller rejects, and where its output goes on a state fault.

    Attributes
    ----------
    z_limit
        |z| above this is an input fault, V (default 10 V, an ADC's range). A finite but
        absurd gyro error (1e300) would otherwise throw the state far out and hold the
        output saturated for seconds.
    cmd_limit
        |cmd| above this is an input fault, V (default 10 V).
    safe_output
        The output after a state fault, V, until reset (default 0 V: the motor unpowered).
        Within ``[-u_max, u_max]`` of the controller it is used with.
    input_fault_limit
        Rejected samples in a row after which the output goes to ``safe_output`` instead
        of holding the last one (default 4, 10 ms at the brassboard's 2.5 ms; see
        docs/faults.md). The next accepted sample restarts the controller from x_c = 0,
        so the loop re-acquires instead of resuming from a state that is stale by the
        whole outage. 1 to :data:`INPUT_FAULT_LIMIT_MAX`.
    """

    z_limit: float = 10.0  # V
    cmd_limit: float = 10.0  # V
    safe_output: float = 0.0  # V
    input_fault_limit: int = 4  # samples

    def __post_init__(self) -> None:
        for name in ("z_limit", "cmd_limit"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ConfigError(f"must be a finite number > 0 V, found {value!r}", key=name)
        if not (isinstance(self.safe_output, (int, float)) and math.isfinite(self.safe_output)):
            raise ConfigError(f"must be a finite number of volts, found {self.safe_output!r}", key="safe_output")
        n = self.input_fault_limit
        if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= INPUT_FAULT_LIMIT_MAX:
            raise ConfigError(
                f"must be an integer number of samples from 1 to {INPUT_FAULT_LIMIT_MAX}, found {n!r}",
                key="input_fault_limit",
            )

    def check_output(self, saturation: float) -> None:
        """Refuse a safe output the amplifier cannot give (``|safe_output| > u_max``)."""
        if abs(self.safe_output) > saturation:
            raise ConfigError(
                f"must lie within the saturation [-{saturation:g}, {saturation:g}] V, found {self.safe_output!r}",
                key="safe_output",
            )

    def accepts(self, z: float, cmd: float) -> bool:
        """Whether a sample is trusted: both finite and within their spans (NaN fails every comparison)."""
        return abs(z) <= self.z_limit and abs(cmd) <= self.cmd_limit


class FixedGainController:
    """Simulates a :class:`~gimbalstab.design.FixedGainForm` one sample at a time, failing safe.

    Parameters
    ----------
    form
        The controller.
    faults
        What to reject and the output after a state fault (default :class:`FaultPolicy`).
        None runs the bare form, with no fault handling, as the compiled simulator does.
    monitor
        The innovation monitor of an estimator-based form (for the LQG,
        :func:`~gimbalstab.controllers.lqg_innovation_monitor`); None (default) for none.

    Attributes
    ----------
    fault
        ``FAULT_INPUT | FAULT_STATE | FAULT_INNOVATION | FAULT_OUTAGE`` bits raised since the last reset.
    n_faults
        Rejected samples since construction (kept by :meth:`reset`).
    outage
        Rejected samples in a row, counted up to the policy's ``input_fault_limit``.
    n_outages
        Input outages (runs that reached ``input_fault_limit``) since construction (kept by :meth:`reset`).
    monitor_state
        The monitor's window and counts (``n_violations``, ``n_reinits``), or None.

    Notes
    -----
    The compiled simulator runs the bare form (see :func:`fixed_gain_form_of`): the two
    differ only once a sample is rejected, the state overflows or the monitor re-initialises
    the estimator.

    Examples
    --------
    >>> import numpy as np
    >>> from gimbalstab.design import FixedGainForm
    >>> form = FixedGainForm(A_c=np.eye(1), B_c=np.array([[0.01, 0.0]]), C_c=np.ones(1),
    ...                      D_c=np.array([2.0, 0.0]), E_c=np.array([0.1]), saturation=10.0, period=0.0025)
    >>> c = FixedGainController(form)
    >>> c.step(0.5, 0.0), c.step(1e300, 0.0), c.fault == FAULT_INPUT
    (1.0, 1.0, True)
    """

    def __init__(
        self,
        form: FixedGainForm,
        *,
        faults: FaultPolicy | None = FaultPolicy(),
        monitor: InnovationMonitor | None = None,
    ) -> None:
        self.form = form
        self.period = form.period
        self.faults = faults
        if faults is not None:
            faults.check_output(form.saturation)
        if monitor is not None:
            monitor.check_form(form.order)
        self.monitor_state = MonitorState(monitor) if monitor is not None else None
        self.n_faults = 0
        self.n_outages = 0
        self.reset()

    def reset(self) -> None:
        """Zero the state, hold the safe output, clear the fault bits, the outage run and the monitor's window (counts are kept)."""
        self._restart()
        self.diagnostic = float("nan")
        self.u_last = self.faults.safe_output if self.faults is not None else 0.0
        self.fault = 0

    def _restart(self) -> None:
        """The clean state of a reset and of the first trusted sample after an outage."""
        self.x_c = np.zeros(self.form.order)
        if self.monitor_state is not None:
            self.monitor_state.reset()
        self.outage = 0

    @property
    def friction_estimate(self) -> float:
        """The form's diagnostic output at the last step (T_f hat for the LQG, in-oz); NaN if none."""
        return self.diagnostic

    def step(self, z: float, cmd: float, feedforward: float = 0.0) -> float:
        """One sample: the form's step, or the held / safe output on a fault (see the module).

        ``feedforward`` (u_ff, V) is added in the residual form: u = clip(u_lin + u_ff) and
        x_c <- A_c x_c + B_c e + E_c (u - u_ff - u_lin), so the state sees only its own u_lin
        (docs/base-sensor.md); 0 is the plain form.
        """
        f, policy = self.form, self.faults
        if policy is not None:
            if not policy.accepts(z, cmd):
                self.fault |= FAULT_INPUT
                self.n_faults += 1
                if self.outage < policy.input_fault_limit:
                    self.outage += 1
                    if self.outage == policy.input_fault_limit:  # the held output is stale: fail safe
                        self.fault |= FAULT_OUTAGE
                        self.n_outages += 1
                        self.u_last = policy.safe_output
                return self.u_last
            if self.outage >= policy.input_fault_limit:
                self._restart()  # trusted again after an outage: re-acquire from x_c = 0
            self.outage = 0
            if self.fault & FAULT_STATE:
                self.n_faults += 1
                return self.u_last  # the safe output, since the state fault
        e = np.array([z, cmd])
        with np.errstate(over="ignore", invalid="ignore"):  # an overflowed state is caught below
            u_lin = float(f.C_c @ self.x_c + f.D_c @ e)
            if policy is not None and not math.isfinite(u_lin):
                self.fault |= FAULT_STATE
                self.n_faults += 1
                self.u_last = policy.safe_output
                return self.u_last
            u = min(max(u_lin + feedforward, -f.saturation), f.saturation)
            if f.F_c is not None and f.F_d is not None:
                self.diagnostic = float(f.F_c @ self.x_c + f.F_d @ e)
            watch = self.monitor_state
            if watch is not None and watch.observe(float(watch.monitor.H_c @ self.x_c + watch.monitor.H_d @ e)):
                self.fault |= FAULT_INNOVATION
            self.x_c = f.A_c @ self.x_c + f.B_c @ e + f.E_c * (u - feedforward - u_lin)
            if watch is not None and watch.reinit_due():
                self.x_c[: watch.monitor.estimator_order] = 0.0  # re-initialise the estimator
        self.u_last = u
        return u


def fixed_gain_form_of(controller: object) -> FixedGainForm | None:
    """The fixed-gain form that behaves as ``controller`` from its reset state, or None.

    Known are :class:`FixedGainController`, :class:`~gimbalstab.controllers.PaperLQG`
    (through :func:`~gimbalstab.design.lqg_fixed_gain` with its T_f hat row)
    and :class:`~gimbalstab.controllers.NoControl` (order 0, u = 0). The compiled
    simulator runs these; any other controller goes through the reference loop. The
    form has no :class:`FaultPolicy`: it behaves as a :class:`FixedGainController`
    for as long as that rejects no sample and its state does not overflow (exactly,
    for one built with ``faults=None``).

    Examples
    --------
    >>> from gimbalstab.controllers import NoControl
    >>> fixed_gain_form_of(NoControl(period=0.0025)).order
    0
    """
    from gimbalstab.controllers.base import NoControl
    from gimbalstab.controllers.lqg import PaperLQG
    from gimbalstab.design.fixed_gain import lqg_fixed_gain

    if isinstance(controller, FixedGainController):
        return controller.form
    if isinstance(controller, PaperLQG):
        return lqg_fixed_gain(controller.design, friction_estimate=True)
    if isinstance(controller, NoControl):
        z = np.zeros(0)
        return FixedGainForm(
            A_c=np.zeros((0, 0)), B_c=np.zeros((0, 2)), C_c=z, D_c=np.zeros(2), E_c=z,
            saturation=float("inf"), period=controller.period,
        )
    return None
