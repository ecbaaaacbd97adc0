"""Running a sweep on Dask distributed: an embedded ``LocalCluster``, or a client of an existing scheduler.

Workers import the package once (the first task imports
:mod:`roverarm_drake.study.runner`); each task builds and simulates one run's
diagram. The spec (a few hundred bytes) travels with each task, so a restarted
worker needs nothing back. Rows come back as runs finish and go into the store
at once, one transaction each.

Worker recycling: each task also returns its worker's address and resident
memory after the run. A worker whose memory passes the budget is restarted by
its nanny (``Client.restart_workers``); the runs it held are rescheduled by
Dask. This bounds the memory of a worker on a pydrake that never frees a
Diagram holding a Python LeafSystem (Drake issue 22515, pydrake up to 1.52);
on a pydrake that frees it, memory stays under the budget and nothing restarts.
"""

from __future__ import annotations

import logging
import os
import sys
import time
from collections.abc import Callable, Iterator
from contextlib import closing, contextmanager
from dataclasses import dataclass, field

import dask
import psutil
from distributed import Client, KilledWorker, LocalCluster, as_completed, get_worker

from roverarm_drake.study.runner import run_sample
from roverarm_drake.study.spec import SweepSpec
from roverarm_drake.study.store import SweepStore

#: Seconds to wait for ``--scheduler`` before refusing it.
CONNECT_TIMEOUT = 5.0
#: Default memory budget of a worker (MB): a worker past it after a run is restarted.
DEFAULT_WORKER_MEMORY_MB = 1500.0
#: Seconds to wait for a restarted worker.
RESTART_TIMEOUT = 60.0
#: Submissions of one run in all: a run whose workers keep dying under it (Dask's ``KilledWorker``,
#: after ``distributed.scheduler.allowed-failures`` deaths) is sent again, up to this many times.
MAX_SUBMISSIONS = 4


class EngineError(ValueError):
    """A scheduler that cannot be reached, or a bad worker count."""


#: Settings of the embedded cluster's workers. A run is Python that the simulator calls back
#: between C++ steps, on the worker's task thread; every wake-up of the worker's event loop
#: (its 20 ms tick, the 10 ms statistical profiler, the 100 ms memory monitor) takes the GIL from
#: it. These cut the wake-ups (``bench`` measures what a run then costs against one process); a
#: tick of 1 s is quieter still but stalls the nanny's restart of a worker. Set the same on
#: ``dask worker`` processes of a cluster of your own (docs/sweeps.md).
QUIET_WORKER_CONFIG = {
    "distributed.worker.profile.enabled": False,
    "distributed.admin.tick.interval": "250ms",
    "distributed.worker.memory.monitor-interval": "1s",
}


def default_workers() -> int:
    """One worker process per core: ``os.cpu_count()`` (1 if unknown)."""
    return os.cpu_count() or 1


@contextmanager
def dask_client(scheduler: str | None = None, workers: int | None = None) -> Iterator[Client]:
    """A Dask client: of the scheduler at ``scheduler``, or of a new ``LocalCluster`` of ``workers`` processes.

    The local cluster has one thread per worker and its HTTP endpoints on a free port; it is shut down on exit.

    Raises:
        EngineError: the scheduler does not answer within :data:`CONNECT_TIMEOUT`.
    """
    if scheduler is not None:
        try:
            client = Client(scheduler, timeout=CONNECT_TIMEOUT)
        except (OSError, TimeoutError, ValueError) as error:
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
    with dask.config.set(QUIET_WORKER_CONFIG):  # the nannies hand this configuration to their workers
        cluster = LocalCluster(
            n_workers=count, threads_per_worker=1, processes=True, dashboard_address=":0", silence_logs=logging.ERROR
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
    """Resident memory of every worker process (bytes), by worker address."""

    return client.run(process_rss)


@dataclass(frozen=True)
class SessionResult:
    """What one call of :func:`run_pending` did.

    Attributes:
            submitted: runs sent to the workers.
            stored: rows stored.
            skipped: runs the store already held.
            failures: stored rows that are not a success.
            lost: runs whose worker died (not stored; a resume runs them again).
            wall_time: seconds from the first submission to the last row.
            restarts: workers restarted for passing the memory budget.
    """

    submitted: int
    stored: int
    skipped: int
    failures: int
    lost: int
    wall_time: float
    restarts: int = 0


def run_on_worker(spec: SweepSpec, sample: int, variant: str) -> tuple[dict[str, object], str, int]:
    """Run one sample on a Dask worker: its row, the worker's address and its resident memory after (bytes)."""
    row = run_sample(spec, sample, variant)
    return row, get_worker().address, process_rss()


def map_runs(client: Client, spec: SweepSpec, runs: list[tuple[int, str]]) -> list:
    """Submit ``(sample, variant)`` runs of ``spec`` to the client's workers; their futures, in order.

    Each task runs :func:`run_on_worker` and gives ``(row, worker address, worker RSS in bytes)``.
    """
    count = len(runs)
    return client.map(run_on_worker, [spec] * count, [s for s, _ in runs], [v for _, v in runs], pure=False)


@dataclass
class Recycling:
    """The memory budget of the workers and what it did in one stream of runs.

    Attributes:
            budget: resident memory (bytes) past which a worker is restarted after its run.
            restarts: workers restarted.
            lost: runs whose worker died under them (not returned).
            peak: the largest worker memory reported after a run (bytes).
            restarted: addresses of the restarted workers.
    """

    budget: float
    restarts: int = 0
    lost: int = 0
    peak: int = 0
    restarted: set[str] = field(default_factory=set)


def restart_worker(client: Client, address: str) -> bool:
    """Restart the worker at ``address`` through its nanny; False if it has no nanny or is gone.

    A worker without a nanny (a cluster behind ``--scheduler`` may have some) is left alone:
    restarting it would remove it.
    """
    info = client.scheduler_info(n_workers=-1)["workers"].get(address)
    if not info or not info.get("nanny"):
        return False
    status = client.restart_workers([address], timeout=RESTART_TIMEOUT, raise_for_error=False)
    return status.get(address) == "OK"


def completed_rows(
    client: Client, spec: SweepSpec, runs: list[tuple[int, str]], recycling: Recycling
) -> Iterator[dict[str, object]]:
    """The rows of ``runs`` as they finish; a worker past ``recycling.budget`` is restarted after its row.

    The row is yielded before its worker restarts, so a consumer that stores it keeps it whatever
    follows. A restart (ours, or a crash) kills the run its worker holds then; Dask reschedules it,
    and past ``allowed-failures`` deaths it fails as ``KilledWorker``. Such a run is submitted again,
    up to :data:`MAX_SUBMISSIONS` times in all; only then is it counted in ``recycling.lost``.
    """
    futures = map_runs(client, spec, runs)
    run_of = {future.key: run for future, run in zip(futures, runs, strict=True)}
    submissions = dict.fromkeys(runs, 1)
    stream = as_completed(futures)
    try:
        for future in stream:
            run = run_of.pop(future.key)
            try:
                row, address, rss = future.result()
            except KilledWorker:
                if submissions[run] < MAX_SUBMISSIONS:
                    submissions[run] += 1
                    again = client.submit(run_on_worker, spec, *run, pure=False)
                    run_of[again.key] = run
                    futures.append(again)
                    stream.add(again)
                else:
                    recycling.lost += 1
                continue
            except Exception:  # the run's task died otherwise: not returned, a resume retries it
                recycling.lost += 1
                continue
            finally:
                future.release()
            recycling.peak = max(recycling.peak, rss)
            yield row
            if rss > recycling.budget and address not in recycling.restarted:
                recycling.restarted.add(address)
                recycling.restarts += restart_worker(client, address)
    finally:
        client.cancel(futures)


def pending_runs(spec: SweepSpec, store: SweepStore) -> list[tuple[int, str]]:
    """The ``(sample, variant)`` pairs of the spec that the store does not hold, by sample."""
    done = store.done()
    return [(s, v) for s in range(spec.num_samples) for v in spec.variants if (s, v) not in done]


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
            worker_memory: the memory budget of a worker (bytes); past it after a run, the worker restarts.
    """
    # Local import: tqdm is only needed with a progress bar.
    from tqdm import tqdm

    pending = pending_runs(spec, store)
    skipped = spec.num_runs - len(pending)
    start = time.perf_counter()
    stored = failures = 0
    if not pending:
        return SessionResult(0, 0, skipped, 0, 0, 0.0)
    recycling = Recycling(worker_memory)
    bar = tqdm(
        total=spec.num_runs, initial=skipped, unit="run", file=sys.stderr, disable=not progress, dynamic_ncols=True
    )
    with bar, closing(completed_rows(client, spec, pending, recycling)) as rows:
        for row in rows:
            store.add(row)
            stored += 1
            failures += not row["success"]
            if on_row is not None:
                on_row(row)
            bar.update(1)
            bar.set_postfix(failures=failures, restarts=recycling.restarts, refresh=False)
    return SessionResult(
        len(pending), stored, skipped, failures, recycling.lost, time.perf_counter() - start, recycling.restarts
    )
