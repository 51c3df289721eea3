"""``gimbalstab sweep``: what a person sees, resuming after SIGKILL, one-line errors with exit 2."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import pyarrow.parquet as pq
import pytest

from tests._helpers import error_lines, run_cli as run
from tests.sweep._specs import SMALL, write_spec


def test_sweep_writes_table_summary_and_figures(tmp_path, capsys):
    spec = write_spec(tmp_path, SMALL)
    code, out, err = run(["sweep", str(spec), "--out", str(tmp_path / "out"), "--serial"], capsys)
    assert code == 0, err
    assert error_lines(err) == []  # no progress bar when stderr is not a terminal
    assert "controller" in out and "rms p99" in out and "worst case of lqg: run" in out
    assert "6 runs computed, 0 resumed" in out
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    table = pq.read_table(tmp_path / "out" / "results.parquet")
    stable = table.column("stable").to_pylist()
    assert summary[0]["controller"] == "lqg" and summary[0]["stable_fraction"] == sum(stable) / 6
    for stem in ("hist_los_rate_rms", "los_rate_rms_vs_parameters"):
        assert (tmp_path / "out" / "figures" / f"{stem}.png").stat().st_size > 1000
    code, out, _ = run(["sweep", str(spec), "--out", str(tmp_path / "out"), "--serial", "--no-figures"], capsys)
    assert code == 0 and "0 runs computed, 6 resumed" in out


def test_two_d_grid_writes_a_stability_map(tmp_path, capsys):
    grid = """
samples = 1
seed = 2
duration = 0.6
[parameters."gimbal.modes[0].frequency_hz"]
distribution = "grid"
values = [125.0, 166.0]
[parameters."gimbal.inertia"]
distribution = "grid"
values = [5.0, 7.34]
"""
    code, out, err = run(["sweep", str(write_spec(tmp_path, grid)), "--out", str(tmp_path / "g"), "--workers", "0"], capsys)
    assert code == 0, err
    assert (tmp_path / "g" / "figures" / "stability_map_lqg.png").exists()
    table = pq.read_table(tmp_path / "g" / "results.parquet")
    stable = dict(zip(zip(table.column("gimbal.inertia").to_pylist(), table.column("gimbal.modes[0].frequency_hz").to_pylist()), table.column("stable").to_pylist()))
    assert stable[(7.34, 166.0)] and not stable[(7.34, 125.0)]


KILLABLE = SMALL.replace("samples = 6", "samples = 12").replace("duration = 0.6", "duration = 1.0")


def test_sigkill_then_rerun_gives_the_uninterrupted_rows(tmp_path, capsys):
    spec = write_spec(tmp_path, KILLABLE)
    out = tmp_path / "killed"
    argv = [sys.executable, "-m", "gimbalstab", "sweep", str(spec), "--out", str(out), "--serial", "--chunk-size", "1", "--no-figures"]
    env = {**os.environ, "PYTHONWARNINGS": "ignore"}
    proc = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)
    parts = out / "parts"
    try:
        deadline = time.monotonic() + 120  # a guard against a hang, not a timing assertion
        while not list(parts.glob("part-*.parquet")) and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.005)
        proc.send_signal(signal.SIGKILL)
    finally:
        proc.wait(timeout=60)
    assert proc.returncode == -signal.SIGKILL
    # A part is done once its checksum is in the manifest; one killed between its rename and
    # that record is computed again on resume.
    recorded = json.loads((out / "manifest.json").read_text())["parts"]
    before = len([p for p in parts.glob("part-*.parquet") if p.name in recorded])
    assert len(list(parts.glob("part-*.parquet"))) - before in (0, 1)
    assert before < 12, "the kill came after the last part"
    assert not (out / "results.parquet").exists()

    code, out_text, _ = run(argv[3:], capsys)  # the same command again, in this process
    assert code == 0 and f"{12 - before} runs computed, {before} resumed" in out_text
    code, _, _ = run([*argv[3:6], str(tmp_path / "fresh"), *argv[7:]], capsys)  # uninterrupted
    assert code == 0
    resumed = pq.read_table(out / "results.parquet")
    assert resumed.column("run").to_pylist() == list(range(12))  # every run once: none lost, none twice
    assert (out / "results.parquet").read_bytes() == (tmp_path / "fresh" / "results.parquet").read_bytes()


BAD_PARAMETER = [
    ('[parameters."gimbal.inertai"]\ndistribution = "tolerance"\npercent = 5.0', r'parameters\."gimbal\.inertai": unknown key path'),
    ('[parameters."gimbal.inertia"]\ndistribution = "normal"\nstd = -0.5', r'parameters\."gimbal\.inertia"\.std: standard deviation must be > 0'),
    ('[parameters."gimbal.inertia"]\ndistribution = "uniform"\nlow = 7.0\nhigh = 7.0', r'parameters\."gimbal\.inertia"\.high: empty range'),
]


@pytest.mark.parametrize("table, match", BAD_PARAMETER)
def test_bad_spec_is_one_line_and_exit_2(tmp_path, capsys, table, match):
    spec = write_spec(tmp_path, "samples = 2\nseed = 1\nduration = 0.6\n" + table + "\n")
    code, out, err = run(["sweep", str(spec), "--out", str(tmp_path / "out"), "--serial"], capsys)
    lines = error_lines(err)
    assert code == 2 and out == "" and len(lines) == 1
    assert lines[0].startswith("gimbalstab: error: ")
    assert re.search(match, lines[0])
    assert not (tmp_path / "out").exists()


def test_output_of_another_spec_is_refused(tmp_path, capsys):
    first = write_spec(tmp_path, SMALL.replace("samples = 6", "samples = 2"), name="a.toml")
    second = write_spec(tmp_path, SMALL.replace("samples = 6", "samples = 3"), name="b.toml")
    assert run(["sweep", str(first), "--out", str(tmp_path / "out"), "--serial", "--no-figures"], capsys)[0] == 0
    before = sorted(p.name for p in (tmp_path / "out" / "parts").iterdir())
    code, _, err = run(["sweep", str(second), "--out", str(tmp_path / "out"), "--workers", "2"], capsys)
    lines = error_lines(err)
    assert code == 2 and len(lines) == 1 and "holds the results of a different spec" in lines[0]
    assert sorted(p.name for p in (tmp_path / "out" / "parts").iterdir()) == before


def test_scheduler_that_does_not_answer_fails_within_the_timeout(tmp_path, capsys):
    import socket

    with socket.socket() as s:  # a port that was free a moment ago: nothing listens on it
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    spec = write_spec(tmp_path, SMALL)
    argv = ["sweep", str(spec), "--out", str(tmp_path / "out"), "--scheduler", f"tcp://127.0.0.1:{port}", "--connect-timeout", "1"]
    code, out, err = run(argv, capsys)
    lines = error_lines(err)
    assert code == 2 and out == "" and len(lines) == 1
    assert f"cannot connect to the Dask scheduler at tcp://127.0.0.1:{port} within 1 s" in lines[0]
    assert not (tmp_path / "out").exists()  # nothing written before the engine answered


@contextmanager
def _listener(reply: bytes | None) -> Iterator[tuple[int, list[Any]]]:
    """A TCP listener on 127.0.0.1 that sends ``reply`` to each connection, or nothing (None); yields (port, connections)."""
    import socket
    import threading

    server = socket.socket()
    server.bind(("127.0.0.1", 0))
    server.listen(4)
    server.settimeout(30.0)
    held: list[socket.socket] = []

    def accept() -> None:
        try:
            while len(held) < 4:
                conn = server.accept()[0]
                held.append(conn)
                if reply is not None:
                    conn.sendall(reply)
        except OSError:
            pass

    threading.Thread(target=accept, daemon=True).start()
    try:
        yield server.getsockname()[1], held
    finally:
        server.close()
        for c in held:
            c.close()


def _sweep_on(tmp_path: Path, port: int, timeout: str) -> subprocess.CompletedProcess[str]:
    spec = write_spec(tmp_path, SMALL)
    cmd = [sys.executable, "-m", "gimbalstab", "sweep", str(spec), "--out", str(tmp_path / "out"),
           "--scheduler", f"tcp://127.0.0.1:{port}", "--connect-timeout", timeout]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=60)  # a hang fails here


def test_a_listener_that_is_not_dask_fails_within_the_timeout(tmp_path):
    # Something on the port accepts connections and says nothing: the Dask client's
    # handshake used to wait for it forever, whatever --connect-timeout said.
    with _listener(None) as (port, held):
        done = _sweep_on(tmp_path, port, "1")
    lines = error_lines(done.stderr)
    assert done.returncode == 2 and len(lines) == 1, done.stderr
    assert lines[0] == (f"gimbalstab: error: tcp://127.0.0.1:{port} accepted a connection but sent no Dask handshake "
                        "within 1 s: it is not a Dask scheduler (check the address and port)")
    assert held, "the command never connected to the listener"
    assert not (tmp_path / "out").exists()


def test_a_listener_that_answers_http_is_not_taken_for_dask(tmp_path):
    # An HTTP server on the port: its first bytes read as a Dask message of 3.5e18 bytes, and the
    # client ran out of memory, which the sweep reported as a run too long.
    with _listener(b"HTTP/1.1 400 Bad Request\r\nContent-Length: 0\r\n\r\n") as (port, held):
        done = _sweep_on(tmp_path, port, "5")
    lines = error_lines(done.stderr)
    assert done.returncode == 2 and len(lines) == 1, done.stderr
    assert lines[0].startswith(f"gimbalstab: error: tcp://127.0.0.1:{port} is not a Dask scheduler: its first bytes "
                               "b'HTTP/1.1' read as a message of "), lines[0]
    assert "memory" not in lines[0] and held and not (tmp_path / "out").exists()


def test_a_truncated_part_is_named_on_resume_and_computed_again(tmp_path, capsys):
    spec = write_spec(tmp_path, SMALL)
    out = tmp_path / "out"
    code, _, _ = run(["sweep", str(spec), "--out", str(out), "--serial", "--no-figures", "--chunk-size", "2"], capsys)
    assert code == 0
    part = sorted((out / "parts").glob("part-*.parquet"))[0]
    part.write_bytes(part.read_bytes()[:100])  # a disk that filled up, a copy cut short
    code, stdout, err = run(["sweep", str(spec), "--out", str(out), "--serial", "--no-figures"], capsys)
    assert code == 0, err
    warned = [line for line in err.splitlines() if "does not match its checksum" in line]
    assert warned == [f"gimbalstab: warning: parts/{part.name} does not match its checksum in manifest.json "
                      "(truncated or edited); its runs are computed again"]
    assert "2 runs computed, 4 resumed" in stdout
    assert pq.read_table(out / "results.parquet").num_rows == 6


@pytest.mark.parametrize("option", ["--connect-timeout", "--worker-timeout"])
def test_a_timeout_that_is_not_positive_names_its_option(tmp_path, capsys, option):
    spec = write_spec(tmp_path, SMALL)
    code, out, err = run(["sweep", str(spec), "--out", str(tmp_path / "out"), option, "0"], capsys)
    assert code == 2 and out == "" and error_lines(err) == [f"gimbalstab: error: {option}: must be > 0 s, found 0.0"]
    assert not (tmp_path / "out").exists()


def _children_cmdlines(pid: int) -> list[str]:
    found = []
    for task in Path(f"/proc/{pid}/task").glob("*"):
        try:
            children = (task / "children").read_text().split()
        except OSError:
            continue
        for child in children:
            try:
                found.append(Path(f"/proc/{child}/cmdline").read_bytes().replace(b"\0", b" ").decode())
            except OSError:
                pass
    return found


def _a_part_is_written(proc: subprocess.Popen, out: Path) -> bool:
    return bool(list((out / "parts").glob("part-*.parquet")))


def _the_cluster_is_starting(proc: subprocess.Popen, out: Path) -> bool:
    # the sweep starts multiprocessing's resource tracker just before the cluster's workers
    return any("resource_tracker" in c for c in _children_cmdlines(proc.pid))


@pytest.mark.parametrize("ready", [_a_part_is_written, _the_cluster_is_starting], ids=["running", "starting"])
def test_ctrl_c_of_a_local_cluster_sweep_exits_130_without_a_worker_traceback(tmp_path, ready):
    # Ctrl-C on a terminal signals the whole process group: the sweep and its LocalCluster's workers.
    # While the cluster starts, SIGINT used to be ignored: the Ctrl-C was lost and the sweep ran to the end.
    spec = write_spec(tmp_path, KILLABLE.replace("samples = 12", "samples = 400").replace("duration = 1.0", "duration = 4.0"))
    out = tmp_path / "interrupted"
    argv = [sys.executable, "-m", "gimbalstab", "sweep", str(spec), "--out", str(out), "--workers", "2", "--chunk-size",
            "2", "--no-figures", "--no-html"]
    env = {**os.environ, "PYTHONWARNINGS": "ignore"}
    proc = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=env, start_new_session=True)
    try:
        deadline = time.monotonic() + 120  # a guard against a hang, not a timing assertion
        while not ready(proc, out) and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.01)
        assert proc.poll() is None, "the sweep ended before it could be interrupted"
        os.killpg(proc.pid, signal.SIGINT)
        _, err = proc.communicate(timeout=90)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(timeout=30)
    text = err.decode("utf-8", "replace")
    assert proc.returncode == 130, text
    assert "Traceback" not in text and "KeyboardInterrupt" not in text, text
    assert text.strip().splitlines()[-1] == "gimbalstab: interrupted"
    assert not (out / "results.parquet").exists()
