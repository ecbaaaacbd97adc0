"""Running a sweep on Dask distributed: an embedded ``LocalCluster``, or a client of an existing scheduler.

Workers import the package once (the first task imports
:mod:`roverarm_drake.study.runner`); each task builds and simulates one run's
diagram. The spec is sent to every worker once (``scatter``). Rows come back
as runs finish and go into the store at once, one transaction each.
"""

from __future__ import annotations

import logging
import os
import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass

from distributed import Client, LocalCluster, as_completed

from roverarm_drake.study.runner import run_sample
from roverarm_drake.study.spec import SweepSpec
from roverarm_drake.study.store import SweepStore

#: Seconds to wait for ``--scheduler`` before refusing it.
CONNECT_TIMEOUT = 5.0


class EngineError(ValueError):
    """A scheduler that cannot be reached, or a bad worker count."""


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


def worker_rss(client: Client) -> dict[str, int]:
    """Resident memory of every worker process (bytes), by worker address."""

    def rss() -> int:
        # Local import: runs on the worker.
        import psutil

        return psutil.Process().memory_info().rss

    return client.run(rss)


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
    """

    submitted: int
    stored: int
    skipped: int
    failures: int
    lost: int
    wall_time: float


def map_runs(client: Client, spec: SweepSpec, runs: list[tuple[int, str]]) -> list:
    """Submit ``(sample, variant)`` runs of ``spec`` to the client's workers; their futures, in order.

    The spec goes to every worker once; each task runs :func:`~roverarm_drake.study.runner.run_sample`.
    """
    spec_future = client.scatter(spec, broadcast=True, hash=False)
    return client.map(run_sample, [spec_future] * len(runs), [s for s, _ in runs], [v for _, v in runs], pure=False)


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
) -> SessionResult:
    """Run every run the store lacks on the client's workers, storing each row as it arrives.

    Args:
        spec: the validated spec.
        store: the sweep's open store.
        client: a Dask client.
        progress: a tqdm bar on stderr (done/total, rate, ETA, failures).
        on_row: called with each stored row.
    """
    # Local import: tqdm is only needed with a progress bar.
    from tqdm import tqdm

    pending = pending_runs(spec, store)
    skipped = spec.num_runs - len(pending)
    start = time.perf_counter()
    stored = failures = lost = 0
    if not pending:
        return SessionResult(0, 0, skipped, 0, 0, 0.0)
    futures = map_runs(client, spec, pending)
    bar = tqdm(
        total=spec.num_runs, initial=skipped, unit="run", file=sys.stderr, disable=not progress, dynamic_ncols=True
    )
    try:
        for future in as_completed(futures):
            try:
                row = future.result()
            except Exception:  # a worker died under the run: not stored, a resume retries it
                lost += 1
                continue
            finally:
                future.release()
            store.add(row)
            stored += 1
            failures += not row["success"]
            if on_row is not None:
                on_row(row)
            bar.update(1)
            bar.set_postfix(failures=failures, refresh=False)
    finally:
        bar.close()
        client.cancel(futures)
    return SessionResult(len(pending), stored, skipped, failures, lost, time.perf_counter() - start)
