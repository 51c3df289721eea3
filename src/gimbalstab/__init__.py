"""gimbalstab: friction-compensating control of inertially stabilized gimbals.

Built from B. Li, D. Hullender and M. DiRenzo, "Nonlinear Induced Disturbance
Rejection in Inertial Stabilization Systems", IEEE Trans. CST, 1998.
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("gimbalstab")
except PackageNotFoundError:  # running from a source tree without an install
    __version__ = "0+unknown"

__all__ = ["__version__"]
