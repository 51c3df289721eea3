"""The output directory: manifest, atomic parts, resume bookkeeping, foreign directories."""

from __future__ import annotations

import json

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
