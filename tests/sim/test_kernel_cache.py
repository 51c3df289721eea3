"""A numba cache built from other kernel sources is dropped before it can be loaded."""

from __future__ import annotations

from pathlib import Path

from gimbalstab.sim import kernel_cache
from gimbalstab.sim.kernel_cache import STAMP, refresh_stale_cache, sources_hash


def _tree(tmp_path: Path) -> tuple[Path, Path]:
    src, cache = tmp_path / "sim", tmp_path / "sim" / "__pycache__"
    cache.mkdir(parents=True)
    (src / "kernel.py").write_text("def advance(): return 1\n")
    (src / "kernel_friction.py").write_text("def torque(): return 2\n")
    (src / "loop.py").write_text("x = 1\n")
    return src, cache


def _cached(cache: Path) -> list[str]:
    for name in ("kernel.advance-1.py311.nbi", "kernel.advance-1.py311.1.nbc", "loop.other.nbi"):
        (cache / name).write_bytes(b"compiled")
    return sorted(p.name for p in cache.iterdir())


def test_a_cache_from_the_same_sources_is_kept(tmp_path) -> None:
    src, cache = _tree(tmp_path)
    assert refresh_stale_cache(src, cache)  # no stamp yet: whatever is there is of unknown origin
    before = _cached(cache)
    assert not refresh_stale_cache(src, cache)
    assert sorted(p.name for p in cache.iterdir()) == before


def test_editing_a_helper_module_drops_the_kernels_cache(tmp_path) -> None:
    src, cache = _tree(tmp_path)
    refresh_stale_cache(src, cache)
    _cached(cache)
    (src / "kernel_friction.py").write_text("def torque(): return 3\n")  # kernel.py itself unchanged
    assert refresh_stale_cache(src, cache)
    left = sorted(p.name for p in cache.iterdir())
    assert left == sorted(["loop.other.nbi", STAMP])  # the kernel's files gone, others kept
    assert (cache / STAMP).read_text().strip() == sources_hash(src)


def test_the_packages_own_cache_carries_its_stamp() -> None:
    sim = Path(kernel_cache.__file__).parent
    stamp = sim / "__pycache__" / STAMP
    assert stamp.read_text().strip() == sources_hash(sim)


def test_editing_a_friction_law_drops_the_kernels_cache(tmp_path) -> None:
    # The kernel compiles the laws' steps in (model/friction/*.py), so their sources count too.
    src, cache = _tree(tmp_path)
    law = tmp_path / "model" / "friction" / "damper.py"
    law.parent.mkdir(parents=True)
    law.write_text("def damper_step(p, rel, s, h, stick): return p[0] * rel, s\n")
    refresh_stale_cache(src, cache)
    _cached(cache)
    assert not refresh_stale_cache(src, cache)
    law.write_text("def damper_step(p, rel, s, h, stick): return 2 * p[0] * rel, s\n")
    assert refresh_stale_cache(src, cache)
    assert sorted(p.name for p in cache.iterdir()) == sorted(["loop.other.nbi", STAMP])
