"""The output directory of a sweep: manifest, per-chunk Parquet parts, the consolidated table.

Layout::

    DIR/manifest.json           spec hash, spec, package version, seed entropy (written first),
                                and the sha256 of every finished part
    DIR/parts/part-*.parquet    one file per finished chunk, each written to a temporary
                                name, flushed to disk, then renamed into place
    DIR/results.parquet         every row of every part, sorted by run (rewritten at the end)

A part either exists whole or not at all, and no two parts hold the same run, so a
SIGKILL loses at most the chunks in flight. A part counts as done only once its checksum
is in the manifest: on resume, :meth:`SweepStore.verify_parts` removes every part that is
unrecorded, truncated, empty or edited, so its runs are computed again. Only the
coordinator calls these functions.
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq

from gimbalstab import __version__
from gimbalstab.errors import SweepError
from gimbalstab.sweep.sampling import spec_document, spec_hash
from gimbalstab.sweep.spec import SweepSpec

FORMAT = "gimbalstab-sweep/1"
MANIFEST = "manifest.json"
PARTS = "parts"
RESULTS = "results.parquet"


def schema(spec: SweepSpec) -> pa.Schema:
    """Columns of the results table: run, controller, seed, parameters, stability, metrics."""
    fields = [pa.field("run", pa.int64()), pa.field("controller", pa.string()), pa.field("seed", pa.uint64())]
    fields += [pa.field(p.key, pa.float64()) for p in spec.parameters]
    fields += [pa.field("stable", pa.bool_()), pa.field("failure", pa.string())]
    fields += [pa.field("closed_loop_radius", pa.float64())]
    fields += [pa.field(m, pa.float64()) for m in spec.metrics]
    return pa.schema(fields)


def _fsync_dir(path: Path) -> None:
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _atomic_write_bytes(path: Path, data: bytes) -> None:
    tmp = path.with_name(f".tmp-{path.name}")
    with open(tmp, "wb") as fh:
        fh.write(data)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)
    _fsync_dir(path.parent)


def _atomic_write_table(path: Path, table: pa.Table) -> bytes:
    sink = pa.BufferOutputStream()
    pq.write_table(table, sink, compression="zstd")
    data: bytes = sink.getvalue().to_pybytes()
    _atomic_write_bytes(path, data)
    return data


def _sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


@dataclass(frozen=True)
class SweepStore:
    """An opened output directory, checked to belong to one spec.

    Attributes
    ----------
    root
        The directory.
    spec
        The spec, with its seed entropy resolved (from the spec, the manifest, or fresh).
    spec_hash
        SHA-256 of the spec as given (before fresh entropy is drawn).
    schema
        Columns of every part and of the consolidated table.
    """

    root: Path
    spec: SweepSpec
    spec_hash: str
    schema: pa.Schema

    @property
    def parts(self) -> Path:
        return self.root / PARTS

    def part_files(self) -> list[Path]:
        """Finished parts (temporary leftovers of a killed write are not parts)."""
        return sorted(p for p in self.parts.glob("part-*.parquet"))

    @property
    def manifest_path(self) -> Path:
        return self.root / MANIFEST

    def _manifest(self) -> dict[str, Any]:
        manifest: dict[str, Any] = json.loads(self.manifest_path.read_text(encoding="utf-8"))
        return manifest

    def _record_parts(self, parts: dict[str, str]) -> None:
        """Rewrite the manifest, atomically, with ``parts`` (name -> sha256) as its part checksums."""
        manifest = self._manifest()
        manifest["parts"] = dict(sorted(parts.items()))
        text = json.dumps(manifest, indent=2, sort_keys=True) + "\n"
        _atomic_write_bytes(self.manifest_path, text.encode("utf-8"))

    def recorded_parts(self) -> dict[str, str]:
        """The parts the manifest vouches for: file name -> sha256."""
        return dict(self._manifest().get("parts", {}))

    def verify_parts(self) -> list[str]:
        """Remove every part the manifest does not vouch for, so that its runs are computed again.

        A part is removed when it is not recorded (its write was interrupted before its
        checksum was), or when its sha256 differs from the recorded one (truncated, emptied or
        edited); a recorded part whose file is gone is forgotten. Returns one message per
        part removed or forgotten, naming it.
        """
        recorded = self.recorded_parts()
        files = self.part_files()
        kept: dict[str, str] = {}
        notes: list[str] = []
        for path in files:
            where, digest = f"{PARTS}/{path.name}", recorded.get(path.name)
            if digest is None:
                notes.append(f"{where} has no checksum in {MANIFEST} (its write was cut short); its runs are computed again")
            elif _sha256(path.read_bytes()) != digest:
                notes.append(f"{where} does not match its checksum in {MANIFEST} (truncated or edited); its runs are computed again")
            else:
                kept[path.name] = digest
                continue
            path.unlink()
        for name in sorted(set(recorded) - {p.name for p in files}):
            notes.append(f"{PARTS}/{name} is recorded in {MANIFEST} but missing; its runs are computed again")
        if kept != recorded:
            self._record_parts(kept)
        return notes

    def done_runs(self) -> set[int]:
        """Runs whose rows are on disk."""
        done: set[int] = set()
        for path in self.part_files():
            runs = set(pq.read_table(path, columns=["run"]).column("run").to_pylist())
            if done & runs:
                raise SweepError(f"{path} repeats runs of another part; {self.root} is corrupt")
            done |= runs
        return done

    def write_part(self, rows: Sequence[dict[str, Any]]) -> Path:
        """Write one chunk's rows as a new part, atomically."""
        if not rows:
            raise SweepError("a chunk returned no rows")
        columns = {f.name: [r[f.name] for r in rows] for f in self.schema}
        table = pa.Table.from_pydict(columns, schema=self.schema)
        runs = sorted({int(r["run"]) for r in rows})
        tag = hashlib.sha256(np.asarray(runs, dtype=np.int64).tobytes()).hexdigest()[:8]
        path = self.parts / f"part-{runs[0]:08d}-{runs[-1]:08d}-{tag}.parquet"
        if path.exists():
            raise SweepError(f"{path} exists already: runs {runs[0]}..{runs[-1]} were written twice")
        data = _atomic_write_table(path, table)
        self._record_parts({**self.recorded_parts(), path.name: _sha256(data)})  # now it counts as done
        return path

    def read(self) -> pa.Table:
        """Every row on disk, sorted by run (stable, so controllers keep the spec's order)."""
        tables = [pq.read_table(p, schema=self.schema) for p in self.part_files()]
        table = pa.concat_tables(tables) if tables else self.schema.empty_table()
        return table.take(pc.sort_indices(table, sort_keys=[("run", "ascending")]))

    def consolidate(self) -> Path:
        """Write ``results.parquet`` from the parts, atomically, and return its path."""
        path = self.root / RESULTS
        _atomic_write_table(path, self.read())
        return path


def _manifest(spec: SweepSpec, digest: str, entropy: int) -> dict[str, Any]:
    return {
        "format": FORMAT,
        "spec_hash": digest,
        "package_version": __version__,
        "seed_entropy": str(entropy),
        "runs_per_controller": spec.n_runs,
        "controllers": list(spec.controllers),
        "numpy_version": np.__version__,
        "pyarrow_version": pa.__version__,
        "spec": spec_document(spec),
        "parts": {},
    }


def check_output(spec: SweepSpec, root: Path) -> int | None:
    """Check that ``root`` may hold ``spec``'s results, without writing anything.

    Returns
    -------
    int or None
        The seed entropy recorded in its manifest, or None for a new or empty directory.

    Raises
    ------
    SweepError
        When ``root`` holds another spec's results, results of another gimbalstab
        version, or files that are not a sweep's.
    """
    digest = spec_hash(spec)
    root = Path(root)
    manifest_path = root / MANIFEST
    if root.exists() and not root.is_dir():
        raise SweepError(f"output {root} is a file, not a directory")
    if not manifest_path.exists():
        if root.exists() and any(root.iterdir()):
            raise SweepError(f"output directory {root} is not empty and holds no {MANIFEST}: not a sweep's output")
        return None
    try:
        manifest = json.loads(manifest_path.read_text(encoding="utf-8"))
        found, version, entropy = manifest["spec_hash"], manifest["package_version"], int(manifest["seed_entropy"])
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise SweepError(f"cannot read the sweep manifest {manifest_path}: {exc}") from None
    if found != digest:
        raise SweepError(
            f"output directory {root} holds the results of a different spec (hash {found[:12]}, "
            f"this spec {digest[:12]}); choose another --out or remove it"
        )
    if version != __version__:
        raise SweepError(
            f"output directory {root} was written by gimbalstab {version}, this is {__version__}; "
            "its rows would not match new ones: choose another --out"
        )
    return entropy


def open_store(spec: SweepSpec, root: Path) -> SweepStore:
    """Open (or create) the output directory of ``spec``.

    A new or empty directory gets a manifest; a directory with this spec's manifest is
    resumed (with its recorded seed entropy); any other directory is an error (see
    :func:`check_output`).
    """
    root = Path(root)
    digest = spec_hash(spec)
    entropy = check_output(spec, root)
    if entropy is None:
        entropy = spec.seed if spec.seed is not None else int(np.random.SeedSequence().entropy)  # type: ignore[arg-type]
        root.mkdir(parents=True, exist_ok=True)
        text = json.dumps(_manifest(spec, digest, entropy), indent=2, sort_keys=True) + "\n"
        _atomic_write_bytes(root / MANIFEST, text.encode("utf-8"))
    (root / PARTS).mkdir(exist_ok=True)
    for leftover in (root / PARTS).glob(".tmp-*"):
        leftover.unlink()  # a write that a kill interrupted: its runs are not done
    resolved = spec if spec.seed is not None else replace(spec, seed=entropy)
    return SweepStore(root=root, spec=resolved, spec_hash=digest, schema=schema(spec))


def read_results(root: Path) -> pa.Table:
    """The results table of an output directory: ``results.parquet``, or the parts so far."""
    root = Path(root)
    path = root / RESULTS
    try:
        if path.exists():
            return pq.read_table(path)
        parts = sorted((root / PARTS).glob("part-*.parquet"))
        if not parts:
            raise SweepError(f"{root} holds no sweep results")
        table = pa.concat_tables([pq.read_table(p) for p in parts])
    except (OSError, pa.ArrowException) as exc:
        raise SweepError(f"cannot read sweep results from {root}: {exc}") from None
    return table.take(pc.sort_indices(table, sort_keys=[("run", "ascending")]))
