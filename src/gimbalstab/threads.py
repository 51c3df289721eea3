"""How many threads the BLAS under NumPy and SciPy may use, through threadpoolctl.

The fits and designs of gimbalstab work on small dense matrices (a few states), where a
multithreaded BLAS only adds the cost of waking its threads, and on a busy machine far more:
the threads wait for a core. :func:`one_blas_thread` runs a block of such work on one thread.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

from threadpoolctl import threadpool_limits


@contextmanager
def one_blas_thread() -> Iterator[None]:
    """Run the block with the BLAS limited to one thread, and restore the limit after it.

    Examples
    --------
    >>> import numpy as np
    >>> with one_blas_thread():
    ...     float(np.linalg.det(np.eye(3)))
    1.0
    """
    with threadpool_limits(limits=1, user_api="blas"):
        yield
