"""A controller that adds a known excitation to another controller's command, for plant identification."""

from __future__ import annotations

import numpy as np

from gimbalstab.controllers.base import Controller
from gimbalstab.errors import ConfigError


class InjectionController:
    """Adds the excitation r_k to the inner controller's u and saturates the sum.

    u_k = clip(u_inner,k + r_k, -u_max, u_max); after the last sample of the excitation r_k = 0.
    The simulator records the applied u_k and the measurement z_k; r is the excitation given here.

    Parameters
    ----------
    inner
        The stabilising feedback controller, e.g. a low-gain PI.
    excitation
        r_k, V at the motor command, one value per sample, shape (N,).
    saturation
        u_max, V.

    Examples
    --------
    >>> import numpy as np
    >>> from gimbalstab.controllers import NoControl
    >>> c = InjectionController(NoControl(period=0.001), excitation=np.array([1.0, 20.0]), saturation=10.0)
    >>> c.reset(); c.step(0.0, 0.0), c.step(0.0, 0.0), c.step(0.0, 0.0)
    (1.0, 10.0, 0.0)
    """

    def __init__(self, inner: Controller, *, excitation: np.ndarray, saturation: float) -> None:
        r = np.asarray(excitation, dtype=float)
        if r.ndim != 1 or not np.all(np.isfinite(r)):
            raise ConfigError(f"must be a finite 1-D array, found shape {r.shape}", key="excitation")
        if not saturation > 0:
            raise ConfigError(f"must be > 0 V, found {saturation!r}", key="saturation")
        self.inner = inner
        self.excitation = r
        self.saturation = float(saturation)
        self.period = inner.period
        self._k = 0

    def reset(self) -> None:
        """Reset the inner controller and rewind the excitation."""
        self.inner.reset()
        self._k = 0

    def step(self, z: float, cmd: float) -> float:
        """u_k = clip(inner.step(z, cmd) + r_k), V."""
        r = self.excitation[self._k] if self._k < len(self.excitation) else 0.0
        self._k += 1
        u = self.inner.step(z, cmd) + r
        return float(min(max(u, -self.saturation), self.saturation))
