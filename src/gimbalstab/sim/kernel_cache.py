"""Keep numba's on-disk cache of the compiled kernel from outliving the code it was built from.

numba keys each cached function on its own source file's time stamp and size only. The
kernel's functions inline helpers from the other ``kernel_*`` modules, so after an edit (or a
partial upgrade) of one of those, numba would load a cache that still holds the old helper.
On first import of a kernel module, :func:`refresh_stale_cache` hashes every kernel module's
source, and the friction laws' and the feed-forward's (whose steps the kernel compiles in), with the numba
version; when the hash differs from the one the cache was built with, it deletes the kernel's
cache files, so numba compiles afresh. ``make clean`` deletes them too.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

import numba

STAMP = "kernel-sources.sha256"


def sources_hash(source_dir: Path) -> str:
    """sha256 of the numba version and of every ``kernel*.py`` file in ``source_dir``, in name order.

    The friction laws' sources (``../model/friction/*.py``, whose steps the kernel compiles in) count too,
    and the base gyro's feed-forward (``../model/basegyro.py``).
    """
    h = hashlib.sha256(numba.__version__.encode())
    model = source_dir.parent / "model"
    friction = sorted((model / "friction").glob("*.py")) + sorted(model.glob("basegyro.py"))
    for path in sorted(source_dir.glob("kernel*.py")) + friction:
        h.update(path.name.encode())
        h.update(path.read_bytes())
    return h.hexdigest()


def refresh_stale_cache(source_dir: Path, cache_dir: Path) -> bool:
    """Delete the kernel's numba cache files in ``cache_dir`` if they were built from other sources.

    Returns whether it deleted them. A cache directory that cannot be written is left alone
    (numba then keeps its cache elsewhere, under its own rules).
    """
    digest = sources_hash(source_dir)
    stamp = cache_dir / STAMP
    try:
        if stamp.read_text(encoding="ascii").strip() == digest:
            return False
    except OSError:
        pass
    try:
        cache_dir.mkdir(exist_ok=True)
        for path in cache_dir.glob("kernel*.nb[ic]"):
            path.unlink(missing_ok=True)
        stamp.write_text(digest + "\n", encoding="ascii")
    except OSError:
        return False
    return True


refresh_stale_cache(Path(__file__).parent, Path(__file__).parent / "__pycache__")
