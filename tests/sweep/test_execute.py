"""The engines: serial, a LocalCluster and a scheduler by address give the same bytes."""

from __future__ import annotations

import logging
import threading
import time

import distributed
import pyarrow.parquet as pq
import pytest

from gimbalstab.sweep import Engine, auto_chunk_size, run_sweep, summarise
from tests.sweep._specs import SMALL, load


def test_three_engines_write_bit_identical_results(tmp_path):
    spec = load(tmp_path, SMALL)
    serial = run_sweep(spec, tmp_path / "serial", engine=Engine(kind="serial"), chunk_size=1)
    local = run_sweep(spec, tmp_path / "local", engine=Engine(kind="local", workers=2), chunk_size=2)
    with distributed.LocalCluster(
        host="127.0.0.1", protocol="tcp", n_workers=1, threads_per_worker=1, processes=False,
        dashboard_address="127.0.0.1:0", silence_logs=logging.ERROR,
    ) as cluster:  # fmt: skip
        assert cluster.scheduler_address.startswith("tcp://127.0.0.1:")
        remote = run_sweep(
            spec, tmp_path / "remote", engine=Engine(kind="address", address=cluster.scheduler_address), chunk_size=4
        )
    assert serial.computed == local.computed == remote.computed == 6
    data = [o.results.read_bytes() for o in (serial, local, remote)]
    assert data[0] == data[1] == data[2]
    table = pq.read_table(serial.results)
    assert table.num_rows == 6 and table.column("run").to_pylist() == list(range(6))
    assert len(set(table.column("seed").to_pylist())) == 6


def test_rerun_resumes_and_adds_nothing(tmp_path):
    spec = load(tmp_path, SMALL)
    first = run_sweep(spec, tmp_path / "out", engine=Engine(kind="serial"), chunk_size=4)
    again = run_sweep(spec, tmp_path / "out", engine=Engine(kind="serial"))
    assert (first.computed, again.computed, again.resumed) == (6, 0, 6)
    assert again.results.read_bytes() == first.results.read_bytes()
    assert len(list((tmp_path / "out" / "parts").glob("part-*.parquet"))) == 2


def test_summary_percentiles_and_worst_case(tmp_path):
    spec = load(tmp_path, SMALL)
    table = pq.read_table(run_sweep(spec, tmp_path / "out", engine=Engine(kind="serial")).results)
    (s,) = summarise(table, metrics=spec.metrics, max_saturation_fraction=spec.max_saturation_fraction)
    rms = table.column("los_rate_rms").to_numpy()
    stable = table.column("stable").to_numpy(zero_copy_only=False)
    assert s.controller == "lqg" and s.runs == 6 and s.stable_fraction == pytest.approx(stable.mean())
    finite = sorted(r for r, ok in zip(rms, stable) if ok)
    assert s.worst_rms == finite[-1] and s.worst_run == list(rms).index(finite[-1])
    assert s.los_rate_rms[50] == finite[(len(finite) + 1) // 2 - 1]  # inverted CDF over the stable runs
    assert s.los_rate_rms[99] == finite[-1]
    assert s.unstable == 6 - len(finite)
    assert set(s.worst_parameters) == {"friction.coulomb_torque", "gimbal.modes[0].frequency_hz"}


def test_auto_chunk_size_bounds():
    assert auto_chunk_size(10_000, 2) == 64
    assert auto_chunk_size(32, 2) == 2
    assert auto_chunk_size(1, 8) == 1



def test_a_worker_with_other_versions_is_refused(tmp_path, monkeypatch):
    from gimbalstab.errors import SweepError
    from gimbalstab.sweep import execute

    here = execute.package_versions()
    execute.check_worker_versions({"tcp://a:1": dict(here), "tcp://b:2": dict(here)}, "tcp://s:8786")  # all alike
    with pytest.raises(SweepError, match=r"worker tcp://b:2 .* runs numpy 1\.0\.0 \(here "):
        execute.check_worker_versions({"tcp://a:1": dict(here), "tcp://b:2": dict(here, numpy="1.0.0")}, "tcp://s:8786")
    # end to end: the workers (threads of this process here) report another gimbalstab
    monkeypatch.setattr(execute, "worker_versions", lambda: dict(execute.package_versions(), gimbalstab="0.0.0"))
    spec = load(tmp_path, SMALL)
    with distributed.LocalCluster(
        host="127.0.0.1", protocol="tcp", n_workers=1, threads_per_worker=1, processes=False,
        dashboard_address="127.0.0.1:0", silence_logs=logging.ERROR,
    ) as cluster:  # fmt: skip
        with pytest.raises(SweepError, match=r"runs gimbalstab 0\.0\.0 .*install the same versions"):
            run_sweep(spec, tmp_path / "remote", engine=Engine(kind="address", address=cluster.scheduler_address))
    assert not (tmp_path / "remote" / "results.parquet").exists()


LONGER = SMALL.replace("samples = 6", "samples = 40").replace("duration = 0.6", "duration = 1.0")


def _when_first_part(out, action) -> threading.Thread:
    """Run ``action`` in a thread once the sweep in ``out`` has written its first part (bounded at 60 s)."""

    def wait() -> None:
        deadline = time.monotonic() + 60.0
        while not list((out / "parts").glob("part-*.parquet")) and time.monotonic() < deadline:
            time.sleep(0.01)
        action()

    t = threading.Thread(target=wait, daemon=True)
    t.start()
    return t


def test_a_cluster_left_without_workers_stops_the_sweep(tmp_path):
    from gimbalstab.errors import SweepError

    spec = load(tmp_path, LONGER)
    with distributed.LocalCluster(
        host="127.0.0.1", protocol="tcp", n_workers=1, threads_per_worker=1, processes=False,
        dashboard_address="127.0.0.1:0", silence_logs=logging.ERROR,
    ) as cluster:  # fmt: skip
        gone = _when_first_part(tmp_path / "out", lambda: cluster.scale(0))
        engine = Engine(kind="address", address=cluster.scheduler_address, worker_timeout=1.0)
        with pytest.raises(SweepError, match=r"no worker for 1 s; \d+ runs are saved in .*re-run the same command"):
            run_sweep(spec, tmp_path / "out", engine=engine, chunk_size=1)
        gone.join(timeout=60)
    saved = len(list((tmp_path / "out" / "parts").glob("part-*.parquet")))
    assert 1 <= saved < 40 and not (tmp_path / "out" / "results.parquet").exists()


def test_a_worker_that_joins_with_other_versions_is_refused(tmp_path, monkeypatch):
    from gimbalstab.errors import SweepError
    from gimbalstab.sweep import execute

    spec = load(tmp_path, LONGER)
    with distributed.LocalCluster(
        host="127.0.0.1", protocol="tcp", n_workers=1, threads_per_worker=1, processes=False,
        dashboard_address="127.0.0.1:0", silence_logs=logging.ERROR,
    ) as cluster:  # fmt: skip
        def join_stale() -> None:  # from now on the workers report another numpy; one more joins
            monkeypatch.setattr(execute, "worker_versions", lambda: dict(execute.package_versions(), numpy="1.0.0"))
            cluster.scale(2)

        joined = _when_first_part(tmp_path / "out", join_stale)
        engine = Engine(kind="address", address=cluster.scheduler_address)
        with pytest.raises(SweepError, match=r"runs numpy 1\.0\.0 \(here .*install the same versions"):
            run_sweep(spec, tmp_path / "out", engine=engine, chunk_size=1)
        joined.join(timeout=60)
    assert not (tmp_path / "out" / "results.parquet").exists()


def _blocked_signals(status: str) -> int:
    return int(next(line.split()[1] for line in status.splitlines() if line.startswith("SigBlk:")), 16)


def test_a_ctrl_c_while_the_cluster_starts_is_held_not_lost_and_children_never_see_it() -> None:
    """Inside interrupts_deferred a SIGINT waits; a child started there has it blocked; it arrives at the end."""
    import os
    import signal
    import subprocess
    import sys

    from gimbalstab.sweep.execute import interrupts_deferred

    child_status = [sys.executable, "-c", "print(open('/proc/self/status').read())"]
    bit = 1 << (signal.SIGINT - 1)
    reached_the_end = False
    with pytest.raises(KeyboardInterrupt):
        with interrupts_deferred():
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(0.05)  # a delivered SIGINT would have raised by now
            status = subprocess.run(child_status, capture_output=True, text=True, timeout=60, check=True).stdout
            reached_the_end = True
    assert reached_the_end
    assert _blocked_signals(status) & bit  # the child inherited the blocked SIGINT
    assert not signal.SIGINT in signal.pthread_sigmask(signal.SIG_BLOCK, set())  # and this thread is as before
    after = subprocess.run(child_status, capture_output=True, text=True, timeout=60, check=True).stdout
    assert not _blocked_signals(after) & bit
