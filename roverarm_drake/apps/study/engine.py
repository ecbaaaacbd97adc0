"""Running a sweep on Dask distributed: an embedded ``LocalCluster``, or a client of an existing scheduler.

Each task gives a batch of runs (:func:`batches`) to its worker's run process
(:mod:`roverarm_drake.apps.study.child`): a child process of the worker that imports the package
once and builds each run's diagram, with no event loop to share the interpreter lock with.
The spec (a few hundred bytes) travels with each task. Rows come back as batches finish and
go into the store at once, one transaction each.

Memory: a run process past the budget after a run is replaced by a new one, in the worker;
no worker is restarted for it. This bounds the memory of a worker on a pydrake that never frees a
Diagram holding a Python LeafSystem (Drake issue 22515, pydrake up to 1.52); on a pydrake
that frees it, nothing is replaced.

A batch whose run process or worker dies under it (a kill, a crash) has no row; it is
submitted again, up to :data:`MAX_SUBMISSIONS` times in all, and only then counted lost.
"""

from __future__ import annotations

import itertools
import logging
import math
import os
import signal
import socket
import struct
import sys
import threading
import time
from collections.abc import Callable, Iterable, Iterator
from contextlib import closing, contextmanager
from dataclasses import dataclass

import dask
import psutil
from distributed import Client, KilledWorker, LocalCluster, as_completed

from roverarm_drake.apps.study.child import RunProcessDiedError, run_in_child, run_process_rss
from roverarm_drake.apps.study.spec import SweepSpec, count_pending
from roverarm_drake.apps.study.store import SweepStore

#: Seconds to wait for ``--scheduler`` before refusing it.
CONNECT_TIMEOUT = 5.0
#: Where the embedded cluster listens: its scheduler, workers, nannies and their HTTP endpoints (a Dask
#: scheduler runs whatever a client sends it, and its dashboard shows the workers, logs and call stacks),
#: so on this machine's loopback alone, on free ports.
LOCAL_HOST = "127.0.0.1"
#: Default memory budget of a run process (MB): one past it after a run is replaced.
DEFAULT_WORKER_MEMORY_MB = 1500.0
#: Submissions of one run in all: a run whose run process dies under it (:class:`RunProcessDiedError`), or
#: whose workers do (Dask's ``KilledWorker``, after ``distributed.scheduler.allowed-failures`` deaths),
#: is sent again, up to this many times; then it is counted lost.
MAX_SUBMISSIONS = 4


#: Task threads of a worker of the embedded cluster. A worker has one run process; with two threads,
#: the next run waits in its input while it simulates one, so it never waits for the worker in between.
THREADS_PER_WORKER = 2


class EngineError(ValueError):
    """A scheduler that cannot be reached, or a bad worker count."""


#: The schemes of ``--scheduler`` addresses: Dask's TCP, and TCP with TLS (with Dask's TLS settings).
SCHEDULER_SCHEMES = ("tcp", "tls")
#: The most bytes a Dask scheduler's handshake takes (it is about 60): an answer that announces more is
#: not a scheduler's, and is not read.
MAX_HANDSHAKE_BYTES = 4096


def _receive(connection: socket.socket, count: int, deadline: float) -> bytes:
    """``count`` bytes from ``connection`` before the ``time.monotonic()`` ``deadline``.

    Raises:
        TimeoutError: not before the deadline. ConnectionError: the peer closed first.
    """
    data = b""
    while len(data) < count:
        connection.settimeout(max(deadline - time.monotonic(), 1e-3))
        chunk = connection.recv(count - len(data))
        if not chunk:
            raise ConnectionError("it closed the connection")
        data += chunk
    return data


def _is_dask_handshake(message: bytes) -> bool:
    """Whether ``message`` (what a TCP comm reads after its 8-byte length) is a Dask comm's handshake."""
    # Local import: distributed's protocol loads with Dask, which this module imports anyway.
    from distributed.protocol import loads
    from distributed.protocol.utils import unpack_frames

    try:
        handshake = loads(unpack_frames(message), deserialize=False)
    except Exception:  # garbage: whatever it is, it is no handshake
        return False
    return isinstance(handshake, dict) and "pickle-protocol" in handshake


def tls_context():
    """The client's TLS context from Dask's settings (``distributed.comm.tls.*``), None when they set none."""
    # Local import: as above.
    from distributed.security import Security

    return Security().get_connection_args("client")["ssl_context"]


def probe_scheduler(address: str, timeout: float = CONNECT_TIMEOUT) -> None:
    """Check within ``timeout`` seconds that a Dask scheduler answers at ``address`` (``tcp://`` or ``tls://``).

    A Dask scheduler sends its handshake (a few dozen bytes) as soon as a client connects. This reads at
    most :data:`MAX_HANDSHAKE_BYTES` of that, before a deadline, on a socket of its own, so that a server
    that is not Dask (an HTTP server, which waits for a request; one that never answers; one that answers
    something else) is refused in bounded time and memory, where Dask's own client would wait for ever or
    allocate what the answer's first bytes announce.

    Raises:
        EngineError: a scheme other than :data:`SCHEDULER_SCHEMES`, an address without host and port,
            ``tls://`` without Dask's TLS settings, or no Dask handshake before the deadline.
    """
    scheme, _, location = address.rpartition("://")
    scheme = scheme or "tcp"
    if scheme not in SCHEDULER_SCHEMES:
        raise EngineError(
            f"--scheduler: {scheme}:// is not supported; give tcp://host:port, or tls://host:port with Dask's "
            "TLS settings"
        )
    host, _, port = location.rpartition(":")
    if not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise EngineError(f"--scheduler: expected an address like tcp://host:8786, got {address!r}")
    context = tls_context() if scheme == "tls" else None
    if scheme == "tls" and context is None:
        raise EngineError(
            "--scheduler: tls:// needs Dask's TLS settings (distributed.comm.tls.ca-file, .client.cert and "
            ".client.key in the Dask config)"
        )
    deadline = time.monotonic() + timeout
    host = host.strip("[]")
    try:
        with socket.create_connection((host, int(port)), timeout=timeout) as raw:
            connection = context.wrap_socket(raw, server_hostname=host) if context is not None else raw
            with connection:
                (length,) = struct.unpack("<Q", _receive(connection, 8, deadline))
                answered = 0 < length <= MAX_HANDSHAKE_BYTES and _is_dask_handshake(
                    _receive(connection, length, deadline)
                )
    except TimeoutError:
        raise EngineError(f"--scheduler: no Dask scheduler answered at {address} within {timeout:g} s") from None
    except OSError as error:  # refused, unknown host, reset, closed, a failed TLS handshake
        message = " ".join(str(error.strerror or error).split())[:160]
        raise EngineError(f"--scheduler: cannot reach {address} ({message})") from None
    if not answered:
        raise EngineError(f"--scheduler: {address} answers, but not as a Dask scheduler")


#: Settings of the embedded cluster's scheduler and workers: no statistical profiler (it samples the
#: task thread, which only waits on its run process), a 250 ms tick, a 1 s memory monitor, a 2 s
#: system monitor (the dashboard's plots) and no work stealing (the scheduler queues the tasks and
#: hands each to the first free thread). They spare the CPU that the run processes use; a run never
#: shares its interpreter with a worker.
QUIET_WORKER_CONFIG = {
    "distributed.worker.profile.enabled": False,
    "distributed.admin.tick.interval": "250ms",
    "distributed.worker.memory.monitor-interval": "1s",
    "distributed.admin.system-monitor.interval": "2s",
    "distributed.scheduler.work-stealing": False,
}


def default_workers() -> int:
    """One worker process per core: ``os.cpu_count()`` (1 if unknown)."""
    return os.cpu_count() or 1


@contextmanager
def _ctrl_c_for_this_process_only() -> Iterator[None]:
    """SIGINT ignored while a local cluster starts (on the main thread), then as before.

    A Ctrl-C in a terminal reaches the whole process group. Worker processes started while SIGINT is
    ignored ignore it for good (an ignored signal stays ignored across ``exec``, and Python then sets
    no handler of its own), so Ctrl-C interrupts this process alone, which closes them, instead of
    each worker printing its traceback. A Ctrl-C in the few seconds of the start is not seen.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


@contextmanager
def dask_client(scheduler: str | None = None, workers: int | None = None) -> Iterator[Client]:
    """A Dask client: of the scheduler at ``scheduler``, or of a new ``LocalCluster`` of ``workers`` processes.

    The local cluster has :data:`THREADS_PER_WORKER` threads per worker; it listens on :data:`LOCAL_HOST`
    alone (its scheduler, workers and their HTTP endpoints, on free ports); it is shut down on exit (and the
    run processes of its workers with it).

    Raises:
        EngineError: no Dask scheduler answers at ``scheduler`` within :data:`CONNECT_TIMEOUT`
            (:func:`probe_scheduler`).
    """
    if scheduler is not None:
        probe_scheduler(scheduler)
        try:
            client = Client(scheduler, timeout=CONNECT_TIMEOUT)
        except Exception as error:  # whatever Dask raises for it: one line
            message = " ".join(str(error).split())[:160]
            raise EngineError(
                f"--scheduler: cannot reach {scheduler} within {CONNECT_TIMEOUT:g} s ({message})"
            ) from None
        try:
            yield client
        finally:
            client.close()
        return
    count = workers or default_workers()
    # the nannies hand this configuration to their workers
    with dask.config.set(QUIET_WORKER_CONFIG), _ctrl_c_for_this_process_only():
        cluster = LocalCluster(
            n_workers=count,
            threads_per_worker=THREADS_PER_WORKER,
            processes=True,
            host=LOCAL_HOST,
            dashboard_address=f"{LOCAL_HOST}:0",
            worker_dashboard_address=f"{LOCAL_HOST}:0",
            silence_logs=logging.CRITICAL,
        )
    client = Client(cluster)
    try:
        yield client
    finally:
        client.close()
        cluster.close()


def worker_count(client: Client) -> int:
    """Workers connected to the client's scheduler."""
    return len(client.scheduler_info(n_workers=-1)["workers"])


def process_rss() -> int:
    """Resident memory of this process (bytes)."""
    return psutil.Process().memory_info().rss


def worker_rss(client: Client) -> dict[str, int]:
    """Resident memory of every worker process itself (bytes), by worker address."""
    return client.run(process_rss)


def run_process_memory(client: Client) -> dict[str, list[int]]:
    """Resident memory of the run processes of every worker (bytes), by worker address."""
    return client.run(run_process_rss)


@dataclass(frozen=True)
class SessionResult:
    """What one call of :func:`run_pending` did.

    Attributes:
            submitted: runs sent to the workers.
            stored: rows stored.
            skipped: runs the store already held.
            failures: stored rows that are not a success.
            lost: runs whose run process died under every submission (not stored; a resume runs them again).
            wall_time: seconds from the first submission to the last row.
            replacements: run processes replaced for passing the memory budget.
            resubmissions: runs submitted again after their run process or worker died under them.
    """

    submitted: int
    stored: int
    skipped: int
    failures: int
    lost: int
    wall_time: float
    replacements: int = 0
    resubmissions: int = 0


def run_on_worker(
    spec: SweepSpec, batch: list[tuple[int, str]], budget: float
) -> list[tuple[dict[str, object], int, bool]]:
    """Run a batch of ``(sample, variant)`` runs, one after the other, in this Dask worker's run process.

    Returns:
        For each run: its row, the run process's resident memory after it (bytes), and whether
        the run process was replaced for passing ``budget`` (bytes).

    Raises:
        RunProcessDiedError: the run process died under one of the runs (none of the batch is returned).
    """
    return [run_in_child(spec, sample, variant, budget) for sample, variant in batch]


#: The most runs in one Dask task. A task costs the scheduler and the worker a few milliseconds of CPU,
#: about a tenth of a short run; batches share that cost, and stay small enough to balance the workers.
MAX_BATCH = 4


def batch_size(count: int, workers: int) -> int:
    """Runs per Dask task for a sweep of ``count`` runs on ``workers`` workers: :data:`MAX_BATCH` at
    most, and at most an eighth of a worker thread's share, so that a short sweep sends its runs one by one."""
    share = math.ceil(count / (8 * max(workers, 1) * THREADS_PER_WORKER))
    return max(1, min(MAX_BATCH, share))


def iter_batches(
    runs: Iterable[tuple[int, str]], count: int, size: int, workers: int | None = None
) -> Iterator[list[tuple[int, str]]]:
    """The ``count`` runs of ``runs`` cut into consecutive batches of ``size``, as they are taken (the
    runs are read as the batches are, never all at once).

    With ``workers``, the batches shrink towards the end: none holds more than the runs left over
    twice the workers' task threads, down to single runs, so that the workers finish together
    instead of one waiting on the other's last batch.
    """
    threads = 2 * max(workers, 1) * THREADS_PER_WORKER if workers is not None else None
    source, left = iter(runs), count
    while left > 0:
        take = size if threads is None else max(1, min(size, math.ceil(left / threads)))
        batch = list(itertools.islice(source, take))
        if not batch:
            return
        left -= len(batch)
        yield batch


def batches(runs: list[tuple[int, str]], size: int, workers: int | None = None) -> list[list[tuple[int, str]]]:
    """``runs`` cut into consecutive batches of ``size`` (the last one may be shorter); see :func:`iter_batches`."""
    return list(iter_batches(runs, len(runs), size, workers))


def map_runs(
    client: Client,
    spec: SweepSpec,
    runs: list[list[tuple[int, str]]],
    budget: float = float("inf"),
    workers: list[str] | None = None,
) -> list:
    """Submit batches of ``(sample, variant)`` runs of ``spec`` to the client's workers (those at the
    addresses ``workers`` alone, when given); their futures, in order.

    Each task runs :func:`run_on_worker` on one batch (with the memory budget ``budget``, bytes)
    and gives a ``(row, run process RSS in bytes, replaced)`` for each run of it.
    """
    count = len(runs)
    return client.map(run_on_worker, [spec] * count, runs, [budget] * count, pure=False, workers=workers)


@dataclass
class Recycling:
    """The memory budget of the run processes and what happened in one stream of runs.

    Attributes:
            budget: resident memory (bytes) past which a run process is replaced after its run.
            replacements: run processes replaced.
            resubmissions: runs submitted again after their run process or worker died under them.
            lost: runs that died under every one of their :data:`MAX_SUBMISSIONS` submissions.
            peak: the largest run process memory reported after a run (bytes).
    """

    budget: float
    replacements: int = 0
    resubmissions: int = 0
    lost: int = 0
    peak: int = 0


#: Batches in flight per worker task thread: enough that a thread never waits for the next one, few
#: enough that a sweep of a million runs holds a few dozen futures, not a million.
IN_FLIGHT_PER_THREAD = 4


def completed_rows(
    client: Client,
    spec: SweepSpec,
    runs: Iterable[tuple[int, str]],
    recycling: Recycling,
    count: int | None = None,
) -> Iterator[dict[str, object]]:
    """The rows of ``runs`` (``count`` of them; ``len(runs)`` when None) as their batches finish; a run
    process past ``recycling.budget`` after a run is replaced.

    Runs go to the workers in batches of :func:`batch_size`, smaller towards the end
    (:func:`iter_batches`), and are read as they are sent: :data:`IN_FLIGHT_PER_THREAD` batches per
    worker task thread are in flight, and each finished one sends the next, so the memory of the
    sweep's process does not grow with the number of runs. A batch whose run process dies under it
    (:class:`RunProcessDiedError`) or whose worker does (``KilledWorker``) is submitted again, up to
    :data:`MAX_SUBMISSIONS` times in all; only then are its runs counted in ``recycling.lost``. A run
    gives one row at most: a row is the answer of a run process that finished its whole batch.
    """
    count = len(runs) if count is None else count
    workers = worker_count(client)
    groups = iter_batches(runs, count, batch_size(count, workers), workers)
    batch_of: dict[str, tuple[tuple[int, str], ...]] = {}
    in_flight: dict[str, object] = {}
    submissions: dict[tuple[tuple[int, str], ...], int] = {}
    stream = as_completed()

    def send(batch: tuple[tuple[int, str], ...]) -> None:
        future = client.submit(run_on_worker, spec, list(batch), recycling.budget, pure=False)
        batch_of[future.key], in_flight[future.key] = batch, future
        submissions[batch] = submissions.get(batch, 0) + 1
        stream.add(future)

    def send_next() -> None:
        batch = next(groups, None)
        if batch is not None:
            send(tuple(batch))

    try:
        for _ in range(IN_FLIGHT_PER_THREAD * max(workers, 1) * THREADS_PER_WORKER):
            send_next()
        for future in stream:
            batch = batch_of.pop(future.key)
            del in_flight[future.key]
            try:
                answers = future.result()
            except (KilledWorker, RunProcessDiedError):
                if submissions[batch] < MAX_SUBMISSIONS:
                    recycling.resubmissions += len(batch)
                    send(batch)
                else:
                    recycling.lost += len(batch)
                    del submissions[batch]
                    send_next()
                continue
            except Exception:  # the batch's task failed otherwise: not returned, a resume retries it
                recycling.lost += len(batch)
                del submissions[batch]
                send_next()
                continue
            finally:
                future.release()
            del submissions[batch]
            send_next()
            for row, rss, replaced in answers:
                recycling.peak = max(recycling.peak, rss)
                recycling.replacements += replaced
                yield row
    finally:
        client.cancel(list(in_flight.values()))


def pending_runs(spec: SweepSpec, done: set[tuple[int, str]]) -> Iterator[tuple[int, str]]:
    """The ``(sample, variant)`` pairs of the spec not in ``done``, by sample, as they are taken."""
    return ((s, v) for s in range(spec.num_samples) for v in spec.variants if (s, v) not in done)


def run_pending(
    spec: SweepSpec,
    store: SweepStore,
    client: Client,
    *,
    progress: bool = True,
    on_row: Callable[[dict], object] | None = None,
    worker_memory: float = DEFAULT_WORKER_MEMORY_MB * 2**20,
) -> SessionResult:
    """Run every run the store lacks on the client's workers, storing each row as it arrives.

    Args:
            spec: the validated spec.
            store: the sweep's open store.
            client: a Dask client.
            progress: a tqdm bar on stderr (done/total, rate, ETA, failures).
            on_row: called with each stored row.
            worker_memory: the memory budget of a run process (bytes); past it after a run, it is replaced.
    """
    # Local import: tqdm is only needed with a progress bar.
    from tqdm import tqdm

    done = store.done()
    missing = count_pending(spec, done)
    skipped = spec.num_runs - missing
    start = time.perf_counter()
    stored = failures = 0
    if not missing:
        return SessionResult(0, 0, skipped, 0, 0, 0.0)
    recycling = Recycling(worker_memory)
    bar = tqdm(
        total=spec.num_runs, initial=skipped, unit="run", file=sys.stderr, disable=not progress, dynamic_ncols=True
    )
    with bar, closing(completed_rows(client, spec, pending_runs(spec, done), recycling, missing)) as rows:
        for row in rows:
            store.add(row)
            stored += 1
            failures += not row["success"]
            if on_row is not None:
                on_row(row)
            bar.update(1)
            bar.set_postfix(failures=failures, replaced=recycling.replacements, refresh=False)
    return SessionResult(
        missing,
        stored,
        skipped,
        failures,
        recycling.lost,
        time.perf_counter() - start,
        recycling.replacements,
        recycling.resubmissions,
    )
