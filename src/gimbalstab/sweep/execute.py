"""Run a sweep: serially, on a Dask LocalCluster, or on an existing Dask cluster by address.

The coordinator (this process) opens the output directory, splits the runs that are
not yet on disk into chunks, hands each chunk to :func:`~gimbalstab.sweep.runner.run_chunk`
and writes every finished chunk as one Parquet part. Workers only compute; they never
touch the output directory.
"""

from __future__ import annotations

import logging
import math
import signal
import socket
import struct
import threading
import time
import warnings
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

from gimbalstab.errors import ConfigError, GimbalstabError, SweepError, SweepWarning
from gimbalstab.sweep.runner import nominal_designs, run_chunk
from gimbalstab.sweep.spec import SweepSpec
from gimbalstab.sweep.store import SweepStore, check_output, open_store

#: Most runs in one chunk. With the per-run NumPy simulator a 20 s run costs ~1.5 s,
#: so a full chunk is ~100 s of work against ~1 ms of Dask overhead per task.
MAX_CHUNK = 64
CHUNKS_PER_WORKER = 8  # enough chunks for the workers to balance, few enough to stay cheap

Progress = Callable[[int, int], None]  # (runs on disk, runs in all)


@dataclass(frozen=True, kw_only=True)
class Engine:
    """Where the runs go.

    Attributes
    ----------
    kind
        "serial" (this process, no Dask), "local" (a new Dask LocalCluster of worker
        processes) or "address" (an existing Dask scheduler).
    workers
        Worker processes of the LocalCluster (one thread each).
    address
        Scheduler address for kind "address", e.g. ``tcp://10.0.0.5:8786``.
    connect_timeout
        Seconds to wait for the scheduler before giving up, s.
    worker_timeout
        Seconds the cluster may have no worker at all before the sweep gives up, s.
    """

    kind: Literal["serial", "local", "address"] = "local"
    workers: int = 2
    address: str = ""
    connect_timeout: float = 10.0  # s
    worker_timeout: float = 60.0  # s

    def __post_init__(self) -> None:
        if self.kind not in ("serial", "local", "address"):
            raise SweepError(f"unknown engine {self.kind!r}; expected serial, local or address")
        if self.kind == "local" and self.workers < 1:
            raise SweepError(f"a LocalCluster needs at least 1 worker, found {self.workers}")
        if self.kind == "address" and not self.address:
            raise SweepError("engine 'address' needs a scheduler address")
        for name in ("connect_timeout", "worker_timeout"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ConfigError(f"must be > 0 s, found {value}", key=name)


@dataclass(frozen=True)
class SweepOutcome:
    """What a call to :func:`run_sweep` did.

    Attributes
    ----------
    store
        The output directory.
    results
        Path of the consolidated ``results.parquet``.
    runs
        Runs per controller in the spec.
    resumed
        Runs found on disk at the start (skipped).
    computed
        Runs computed by this call.
    chunk_size
        Runs per chunk in this call.
    elapsed
        Wall time of this call, s.
    """

    store: SweepStore
    results: Path
    runs: int
    resumed: int
    computed: int
    chunk_size: int
    elapsed: float


def auto_chunk_size(pending: int, workers: int) -> int:
    """About ``CHUNKS_PER_WORKER`` chunks per worker, at most ``MAX_CHUNK`` runs each.

    Examples
    --------
    >>> auto_chunk_size(10_000, 2), auto_chunk_size(40, 2), auto_chunk_size(3, 2)
    (64, 3, 1)
    """
    if pending <= 0:
        return 1
    return max(1, min(MAX_CHUNK, math.ceil(pending / (max(workers, 1) * CHUNKS_PER_WORKER))))


def chunks(pending: Sequence[int], size: int) -> list[list[int]]:
    """``pending`` cut into consecutive chunks of ``size`` runs (the last may be shorter)."""
    if size < 1:
        raise SweepError(f"chunk size must be >= 1, found {size}")
    return [list(pending[i : i + size]) for i in range(0, len(pending), size)]


#: The packages whose versions decide a run's numbers, bit for bit: ours, the random
#: streams' and the compiled kernel's.
VERSIONED = ("gimbalstab", "numpy", "numba", "llvmlite")


def package_versions() -> dict[str, str]:
    """This process's versions of :data:`VERSIONED` (run on each worker of a remote cluster)."""
    from importlib.metadata import version

    return {p: version(p) for p in VERSIONED}


worker_versions = package_versions  # what each worker of a remote cluster runs (a seam for the tests)


def check_worker_versions(workers: dict[str, dict[str, str]], address: str) -> None:
    """Refuse a cluster whose workers would not compute what this process computes.

    ``workers`` maps each worker to its :func:`package_versions`. A mismatch would make the
    results depend on which worker ran which chunk, and a resumed sweep mix two versions.
    """
    mine = package_versions()
    for worker, theirs in sorted(workers.items()):
        diff = [f"{p} {theirs.get(p, 'missing')} (here {mine[p]})" for p in VERSIONED if theirs.get(p) != mine[p]]
        if diff:
            raise SweepError(f"worker {worker} of the Dask cluster at {address} runs {', '.join(diff)}; "
                             "install the same versions on every worker")


#: A Dask message starts with its length, 8 bytes little-endian (distributed.comm.tcp); a handshake is small.
HANDSHAKE_PRELUDE = 8
#: Far above a Dask handshake's length: a first message longer than this is not Dask's (b"HTTP/1.1" reads as 3.5e18).
MAX_HANDSHAKE_BYTES = 2**26


def probe_scheduler(address: str, *, timeout: float) -> None:
    """Check, within ``timeout`` s, that a ``tcp://`` address is a Dask scheduler: one that speaks first.

    A Dask server sends its handshake as soon as a connection opens. Something else that
    accepts the connection and stays silent would otherwise hold the client's handshake
    forever, whatever its own timeout. Other protocols (``tls://``, ...) are left to the client.

    Raises
    ------
    SweepError
        When nothing accepts the connection, or nothing arrives on it within ``timeout``.
    """
    scheme, _, rest = address.rpartition("://")
    if scheme not in ("", "tcp"):
        return
    host, _, port = rest.rpartition(":")
    if not host or not port.isdigit():
        raise SweepError(f"cannot read the scheduler address {address!r}; expected tcp://HOST:PORT")
    try:
        with socket.create_connection((host.strip("[]"), int(port)), timeout=timeout) as sock:
            sock.settimeout(timeout)
            first = sock.recv(HANDSHAKE_PRELUDE)
            while first and len(first) < HANDSHAKE_PRELUDE:  # the prelude may come in pieces
                more = sock.recv(HANDSHAKE_PRELUDE - len(first))
                if not more:
                    break
                first += more
    except TimeoutError:
        raise SweepError(
            f"{address} accepted a connection but sent no Dask handshake within {timeout:g} s: it is not a Dask "
            "scheduler (check the address and port)"
        ) from None
    except OSError as exc:
        raise SweepError(
            f"cannot connect to the Dask scheduler at {address} within {timeout:g} s ({type(exc).__name__})"
        ) from None
    if not first:
        raise SweepError(f"{address} closed the connection without a Dask handshake: it is not a Dask scheduler")
    size = struct.unpack("<Q", first)[0] if len(first) == HANDSHAKE_PRELUDE else None
    if size is None or size > MAX_HANDSHAKE_BYTES:
        said = f"a message of {size:,} bytes" if size is not None else f"{len(first)} bytes and closed"
        raise SweepError(f"{address} is not a Dask scheduler: its first bytes {first!r} read as {said} (an HTTP server or "
                         "another protocol answered; check the address and port)")


@contextmanager
def _client(engine: Engine) -> Iterator[Any]:
    """A Dask client for the engine (None for "serial"), closed on exit."""
    if engine.kind == "serial":
        yield None
        return
    import distributed

    if engine.kind == "address":
        probe_scheduler(engine.address, timeout=engine.connect_timeout)
        try:
            client = distributed.Client(engine.address, timeout=engine.connect_timeout)
        except (OSError, TimeoutError, ValueError) as exc:
            raise SweepError(
                f"cannot connect to the Dask scheduler at {engine.address} within {engine.connect_timeout:g} s "
                f"({type(exc).__name__})"
            ) from None
        try:
            check_worker_versions(client.run(worker_versions), engine.address)
            yield client
        finally:
            client.close()
        return
    cluster = None
    try:
        # The worker processes start with SIGINT blocked, inherited through fork and exec; a Ctrl-C
        # meanwhile waits, and ends the sweep once the cluster is up (and closed by the finally).
        with interrupts_deferred():
            cluster = distributed.LocalCluster(
                n_workers=engine.workers,
                threads_per_worker=1,
                processes=True,
                host="127.0.0.1",  # a local cluster listens on this machine only, its dashboard too
                dashboard_address="127.0.0.1:0",
                # A worker's own log goes to this terminal. Its errors in a run reach the sweep as the
                # task's exception; at ERROR it would also print the heartbeat tracebacks of workers
                # whose scheduler a Ctrl-C closed first.
                silence_logs=logging.CRITICAL,
            )
        with _tornado_log_silenced():
            client = distributed.Client(cluster)
            try:
                client.register_plugin(_ignore_interrupts_plugin())  # and so does a worker its nanny restarts
                yield client
            finally:
                client.close()
    finally:
        if cluster is not None:
            cluster.close()


@contextmanager
def _tornado_log_silenced() -> Iterator[None]:
    # A Ctrl-C that lands inside one of Dask's blocking calls can make its cancel callback fail in the
    # event-loop thread (distributed.utils.sync: "cannot access free variable 'future'"), which tornado
    # logs as a traceback; the sweep reports its own errors and exits 130, so that log is silenced here.
    tornado_log = logging.getLogger("tornado.application")
    level = tornado_log.level
    tornado_log.setLevel(logging.CRITICAL)
    try:
        yield
    finally:
        tornado_log.setLevel(level)


# Ctrl-C on a terminal signals the whole foreground process group, our LocalCluster's worker processes too.
# They would each print a KeyboardInterrupt traceback; the sweep's own process handles the interrupt (it
# closes the cluster, keeps the finished chunks and exits 130), so the workers never see SIGINT.
@contextmanager
def interrupts_deferred() -> Iterator[None]:
    """SIGINT blocked in this thread, and held if it comes, while the block starts child processes and threads.

    A process or thread started in the block inherits the blocked SIGINT, so Ctrl-C never reaches
    it. One that comes meanwhile is delivered to another thread of this process, or held by the
    kernel; either way it ends the block as a KeyboardInterrupt once the block is done, never lost.
    (In the main thread only; elsewhere the block runs as it is.)
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    # multiprocessing starts its resource tracker with SIGINT blocked and then unblocks it in the
    # starting thread, which would be a thread of the block that goes on to start the workers:
    # started here, before the block, it is already running when they start.
    from multiprocessing import resource_tracker

    resource_tracker.ensure_running()
    held: list[int] = []
    before_handler = signal.signal(signal.SIGINT, lambda signum, frame: held.append(signum))
    before_mask = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, before_mask)  # a held SIGINT goes to the handler restored next
        signal.signal(signal.SIGINT, before_handler)
    if held:
        raise KeyboardInterrupt


def _ignore_interrupts_plugin() -> Any:
    """A Dask worker plugin by which each worker ignores SIGINT from its setup on (see :func:`_interrupts_ignored`)."""
    from distributed.diagnostics.plugin import WorkerPlugin

    class IgnoreInterrupts(WorkerPlugin):
        name = "gimbalstab-ignore-sigint"

        def setup(self, worker: Any) -> None:
            if threading.current_thread() is threading.main_thread():
                signal.signal(signal.SIGINT, signal.SIG_IGN)

    return IgnoreInterrupts()


def _run_serial(store: SweepStore, pending: list[int], size: int, done: int, progress: Progress | None) -> None:
    total = store.spec.n_runs
    for chunk in chunks(pending, size):
        base = done
        tick = (lambda k: progress(base + k, total)) if progress is not None else None
        store.write_part(run_chunk(store.spec, chunk, progress=tick))
        done += len(chunk)


class _WorkerWatch:
    """What the coordinator checks while it waits: every worker that joins, and none at all for too long."""

    def __init__(self, client: Any, engine: Engine) -> None:
        self.client, self.engine = client, engine
        self.seen = set(client.scheduler_info()["workers"])  # checked when the client connected
        self.alone_since: float | None = None

    def check(self, *, done: int, root: Path) -> None:
        workers = set(self.client.scheduler_info()["workers"])
        joined = sorted(workers - self.seen)
        if joined and self.engine.kind == "address":  # our own LocalCluster's workers are this process's
            check_worker_versions(self.client.run(worker_versions, workers=joined), self.engine.address)
        self.seen |= workers
        now = time.monotonic()
        if workers:
            self.alone_since = None
            return
        self.alone_since = self.alone_since if self.alone_since is not None else now
        if now - self.alone_since > self.engine.worker_timeout:
            raise self.no_workers(done=done, root=root)

    def no_workers(self, *, done: int, root: Path) -> SweepError:
        return SweepError(
            f"the Dask cluster has had no worker for {self.engine.worker_timeout:g} s; {done} runs are saved in "
            f"{root}, start workers and re-run the same command to resume"
        )


def _run_dask(
    client: Any, engine: Engine, store: SweepStore, pending: list[int], size: int, done: int, progress: Progress | None
) -> None:
    import distributed

    total = store.spec.n_runs
    futures = {client.submit(run_chunk, store.spec, c, pure=False): c for c in chunks(pending, size)}
    watch = _WorkerWatch(client, engine)
    poll = min(1.0, engine.worker_timeout / 4)
    remaining = set(futures)
    try:
        while remaining:
            try:
                finished, remaining = distributed.wait(remaining, timeout=poll, return_when="FIRST_COMPLETED")
            except TimeoutError:  # nothing finished within the poll: look at the workers
                finished = set()
            for future in finished:
                try:  # a finished chunk's rows live on a worker: if it has gone, they may never come
                    rows = future.result(timeout=engine.worker_timeout)
                except GimbalstabError:
                    raise
                except TimeoutError:
                    if not client.scheduler_info()["workers"]:  # waited worker_timeout with no worker left
                        raise watch.no_workers(done=done, root=store.root) from None
                    runs = futures[future]
                    raise SweepError(
                        f"the rows of runs {runs[0]}..{runs[-1]} did not arrive within {engine.worker_timeout:g} s "
                        f"(the worker that held them left); {done} runs are saved in {store.root}, re-run the same "
                        "command to resume"
                    ) from None
                except Exception as exc:  # a lost worker or scheduler: what is on disk stays valid
                    runs = futures[future]
                    raise SweepError(
                        f"the chunk of runs {runs[0]}..{runs[-1]} failed on the cluster ({type(exc).__name__}: {exc}); "
                        f"{done} runs are saved in {store.root}, re-run the same command to resume"
                    ) from exc
                store.write_part(rows)  # the coordinator alone writes
                done += len(futures[future])
                if progress is not None:
                    progress(done, total)
            watch.check(done=done, root=store.root)
    finally:
        client.cancel(list(futures))


def run_sweep(
    spec: SweepSpec,
    out: Path,
    *,
    engine: Engine = Engine(),
    chunk_size: int | None = None,
    progress: Progress | None = None,
) -> SweepOutcome:
    """Run every run of ``spec`` that ``out`` does not hold yet, and consolidate the results.

    Parameters
    ----------
    spec
        From :func:`gimbalstab.config.load_sweep_spec`.
    out
        Output directory: created, or resumed if it holds this spec's results.
    engine
        Serial, LocalCluster or an existing cluster.
    chunk_size
        Runs per chunk; None picks :func:`auto_chunk_size`. It does not change the results.
    progress
        Called as ``progress(runs_done, runs_total)`` after each chunk (after each run
        when serial).

    Raises
    ------
    SweepError
        For a directory holding another spec's results, an unreachable scheduler, or a
        controller that cannot be built on the nominal plant.

    Examples
    --------
    >>> from gimbalstab.config import load_sweep_spec
    >>> from gimbalstab.sweep import example_path
    >>> spec = load_sweep_spec(example_path(), overrides={"samples": 2, "duration": 0.6})
    >>> run_sweep(spec, Path("out"), engine=Engine(kind="serial")).computed  # doctest: +SKIP
    2
    """
    t0 = time.perf_counter()
    nominal_designs(spec)  # fail here, not on a worker, if a controller cannot be built
    check_output(spec, out)  # and before starting a cluster, if the directory is another spec's
    with _client(engine) as client:  # connect before touching the output directory
        store = open_store(spec, out)
        for note in store.verify_parts():  # a damaged part is named and computed again
            warnings.warn(note, SweepWarning, stacklevel=2)
        done = store.done_runs()
        pending = [i for i in range(spec.n_runs) if i not in done]
        if progress is not None:
            progress(len(done), spec.n_runs)
        workers = 1 if client is None else max(1, sum(client.nthreads().values()))
        size = chunk_size or auto_chunk_size(len(pending), workers)
        if pending and client is None:
            _run_serial(store, pending, size, len(done), progress)
        elif pending:
            _run_dask(client, engine, store, pending, size, len(done), progress)
    results = store.consolidate()
    return SweepOutcome(
        store=store,
        results=results,
        runs=spec.n_runs,
        resumed=len(done),
        computed=len(pending),
        chunk_size=size,
        elapsed=time.perf_counter() - t0,
    )
