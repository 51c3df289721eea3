"""The output directory: manifest, atomic parts, resume bookkeeping, foreign directories."""

from __future__ import annotations

import json

import numpy as np
import pyarrow.parquet as pq
import pytest

from gimbalstab import __version__
from gimbalstab.errors import SweepError
from gimbalstab.sweep import open_store, read_results, run_chunk, spec_hash
from tests.sweep._specs import SMALL, load


def test_manifest_records_hash_version_and_entropy(tmp_path):
    spec = load(tmp_path, SMALL)
    store = open_store(spec, tmp_path / "out")
    m = json.loads((tmp_path / "out" / "manifest.json").read_text())
    assert m["spec_hash"] == spec_hash(spec) == store.spec_hash
    assert m["package_version"] == __version__ and m["seed_entropy"] == "7"
    assert m["runs_per_controller"] == 6 and m["spec"]["samples"] == 6


def test_fresh_entropy_is_recorded_and_reused_on_resume(tmp_path):
    spec = load(tmp_path, SMALL.replace("seed = 7\n", ""))
    assert spec.seed is None
    first = open_store(spec, tmp_path / "out").spec.seed
    again = open_store(spec, tmp_path / "out").spec.seed
    assert first is not None and first == again
    assert json.loads((tmp_path / "out" / "manifest.json").read_text())["seed_entropy"] == str(first)


def test_parts_are_atomic_and_resume_skips_what_is_on_disk(tmp_path):
    spec = load(tmp_path, SMALL)
    store = open_store(spec, tmp_path / "out")
    store.write_part(run_chunk(store.spec, [4, 5]))
    store.write_part(run_chunk(store.spec, [0]))
    (store.parts / ".tmp-part-00000001-00000003-deadbeef.parquet").write_bytes(b"half a file")
    assert store.done_runs() == {0, 4, 5}
    reopened = open_store(spec, tmp_path / "out")
    assert not list(reopened.parts.glob(".tmp-*"))  # a killed write is discarded, not read
    assert reopened.read().column("run").to_pylist() == [0, 4, 5]
    with pytest.raises(SweepError, match=r"runs 4\.\.5 were written twice"):
        reopened.write_part(run_chunk(store.spec, [4, 5]))
    path = reopened.consolidate()
    assert path.name == "results.parquet" and pq.read_table(path).column("run").to_pylist() == [0, 4, 5]
    assert read_results(tmp_path / "out").column("seed").to_pylist() == pq.read_table(path).column("seed").to_pylist()


def test_a_different_spec_or_a_foreign_directory_is_refused(tmp_path):
    open_store(load(tmp_path, SMALL), tmp_path / "out")
    other = load(tmp_path, SMALL.replace("samples = 6", "samples = 7"))
    with pytest.raises(SweepError, match=r"holds the results of a different spec \(hash [0-9a-f]{12}"):
        open_store(other, tmp_path / "out")
    (tmp_path / "foreign").mkdir()
    (tmp_path / "foreign" / "notes.txt").write_text("mine")
    with pytest.raises(SweepError, match=r"not empty and holds no manifest\.json"):
        open_store(other, tmp_path / "foreign")


def test_results_table_schema(tmp_path):
    spec = load(tmp_path, SMALL)
    store = open_store(spec, tmp_path / "out")
    store.write_part(run_chunk(store.spec, [0, 1]))
    t = store.read()
    assert t.column_names == [
        "run", "controller", "seed", "friction.coulomb_torque", "gimbal.modes[0].frequency_hz",
        "stable", "failure", "closed_loop_radius", "los_rate_rms", "los_rate_peak", "control_rms",
        "saturation_fraction",
    ]  # fmt: skip
    assert str(t.schema.field("seed").type) == "uint64" and str(t.schema.field("stable").type) == "bool"


def _damage(kind: str, path) -> None:
    """Damage one part as a disk, a user or a killed process might."""
    data = path.read_bytes()
    if kind == "truncated":
        path.write_bytes(data[: len(data) // 2])
    elif kind == "empty":
        path.write_bytes(b"")
    elif kind == "edited":  # a valid table with one value changed
        table = pq.read_table(path)
        cols = {n: table.column(n).to_pylist() for n in table.column_names}
        cols["los_rate_rms"][0] = 0.0
        pq.write_table(table.from_pydict(cols, schema=table.schema), path)
    elif kind == "column_missing":
        pq.write_table(pq.read_table(path).drop(["los_rate_rms"]), path)


@pytest.mark.parametrize("kind", ["truncated", "empty", "edited", "column_missing"])
def test_a_damaged_part_is_named_and_its_runs_computed_again(tmp_path, kind):
    spec = load(tmp_path, SMALL)
    store = open_store(spec, tmp_path / "out")
    good = store.write_part(run_chunk(store.spec, [0, 1]))
    bad = store.write_part(run_chunk(store.spec, [2, 3]))
    assert set(store.recorded_parts()) == {good.name, bad.name}  # each part's sha256 is in the manifest
    _damage(kind, bad)
    reopened = open_store(spec, tmp_path / "out")
    notes = reopened.verify_parts()
    assert len(notes) == 1 and notes[0].startswith(f"parts/{bad.name} does not match its checksum")
    assert not bad.exists() and reopened.done_runs() == {0, 1}
    assert set(reopened.recorded_parts()) == {good.name}
    assert reopened.verify_parts() == []  # repaired: nothing more to say


def test_a_part_without_a_checksum_or_a_checksum_without_a_part_is_named(tmp_path):
    spec = load(tmp_path, SMALL)
    store = open_store(spec, tmp_path / "out")
    kept = store.write_part(run_chunk(store.spec, [0]))
    cut = store.write_part(run_chunk(store.spec, [1]))
    gone = store.write_part(run_chunk(store.spec, [2]))
    recorded = store.recorded_parts()
    del recorded[cut.name]  # as if killed between the part's rename and the manifest's
    store._record_parts(recorded)
    gone.unlink()
    notes = open_store(spec, tmp_path / "out").verify_parts()
    assert notes == [
        f"parts/{cut.name} has no checksum in manifest.json (its write was cut short); its runs are computed again",
        f"parts/{gone.name} is recorded in manifest.json but missing; its runs are computed again",
    ]
    assert store.done_runs() == {0} and set(store.recorded_parts()) == {kept.name}


def test_resuming_a_damaged_sweep_warns_and_gives_the_clean_results(tmp_path):
    from gimbalstab.errors import SweepWarning
    from gimbalstab.sweep import Engine, run_sweep

    spec = load(tmp_path, SMALL)
    clean = run_sweep(spec, tmp_path / "clean", engine=Engine(kind="serial"), chunk_size=2)
    first = run_sweep(spec, tmp_path / "out", engine=Engine(kind="serial"), chunk_size=2)
    part = sorted((tmp_path / "out" / "parts").glob("part-*.parquet"))[1]
    _damage("truncated", part)
    (tmp_path / "out" / "results.parquet").unlink()
    with pytest.warns(SweepWarning, match=rf"parts/{part.name} does not match its checksum"):
        again = run_sweep(spec, tmp_path / "out", engine=Engine(kind="serial"), chunk_size=2)
    assert first.computed == 6 and again.resumed == 4 and again.computed == 2
    got, want = pq.read_table(again.results), pq.read_table(clean.results)
    assert got.column_names == want.column_names and got.num_rows == want.num_rows == 6
    for name in want.column_names:  # the same rows, NaN where NaN
        np.testing.assert_array_equal(got.column(name).to_numpy(zero_copy_only=False),
                                      want.column(name).to_numpy(zero_copy_only=False), err_msg=name)
