"""gimbalstab: friction-compensating control of inertially stabilized gimbals.

Built from B. Li, D. Hullender and M. DiRenzo, "Nonlinear Induced Disturbance
Rejection in Inertial Stabilization Systems", IEEE Trans. CST, 1998.
"""

from typing import Any

__all__ = ["__version__"]


def __getattr__(name: str) -> Any:
    """``__version__``, read from the installed metadata on first use.

    Lazily: importlib.metadata takes tens of milliseconds to import, and the command line
    installs its Ctrl-C handler only once this package is imported.
    """
    if name == "__version__":
        from importlib.metadata import PackageNotFoundError, version

        try:
            value = version("gimbalstab")
        except PackageNotFoundError:  # running from a source tree without an install
            value = "0+unknown"
        globals()["__version__"] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
