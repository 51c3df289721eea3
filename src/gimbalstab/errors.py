"""The one error hierarchy of gimbalstab.

Every error a user can cause derives from :class:`GimbalstabError`. The CLI catches
the hierarchy and prints the message as one line; anything else is a bug.
"""

from __future__ import annotations

import stat
from pathlib import Path


class GimbalstabError(Exception):
    """Base class of every error that gimbalstab raises on purpose."""


class ConfigError(GimbalstabError, ValueError):
    """A parameter or configuration value is invalid.

    Parameters
    ----------
    message
        What was wrong, what was expected and what was found.
    key
        Where: the TOML key path (``"gimbal.inertia"``) or the field name. The
        config layer prefixes field names with their table as errors pass through it.
    """

    def __init__(self, message: str, *, key: str | None = None) -> None:
        super().__init__(message)
        self.message = message
        self.key = key

    def with_prefix(self, prefix: str) -> ConfigError:
        """Return the same error with ``prefix.`` put before its key path."""
        key = f"{prefix}.{self.key}" if self.key else prefix
        return ConfigError(self.message, key=key)

    def __str__(self) -> str:
        return f"{self.key}: {self.message}" if self.key else self.message


class ConfigWarning(UserWarning):
    """A configuration is valid but suspicious (e.g. a mode close to Nyquist)."""


class SweepWarning(UserWarning):
    """A sweep found damage it can repair (a corrupt part it computes again)."""


class DesignError(GimbalstabError, RuntimeError):
    """A design problem has no solution (e.g. a Riccati equation with no stabilising solution)."""


class WeightRangeError(ConfigError, DesignError):
    """A design weight outside its valid range for the plant (``gimbalstab.design.riccati.WEIGHT_RATIO_RANGE``).

    It names its key like any :class:`ConfigError`, and a search that treats a failed design as
    infeasible (it catches :class:`DesignError`) treats such a weight the same way.
    """


class SimulationError(GimbalstabError, RuntimeError):
    """A simulation could not be run or diverged."""


class SweepError(GimbalstabError, RuntimeError):
    """A robustness sweep cannot run: its output directory, its cluster or its controllers."""


class ReportError(GimbalstabError, ValueError):
    """A report cannot be built from a directory: a file is missing, unreadable or malformed."""


def check_readable(path: Path, *, what: str) -> None:
    """Refuse, as a one-line ConfigError, a ``path`` to read that is missing or is not a regular file.

    A FIFO would block the read until a writer came, a device might never end: both are refused
    before they are opened, as is a directory.
    """
    try:
        mode = path.stat().st_mode
    except FileNotFoundError:
        raise ConfigError(f"{what} not found: {path}") from None
    except OSError as exc:
        raise ConfigError(f"cannot read {what} {path}: {exc.__class__.__name__}") from None
    if not stat.S_ISREG(mode):
        kind = ("a directory" if stat.S_ISDIR(mode) else "a FIFO" if stat.S_ISFIFO(mode)
                else "a device" if stat.S_ISCHR(mode) or stat.S_ISBLK(mode) else "a socket or another special file")
        raise ConfigError(f"{what} {path} is {kind}, not a regular file")
