"""``roverarm-drake sweep SPEC.yaml --out DIR``: run a parameter study on Dask and write its report.

Exit status: 0 when every run is stored (failed runs are results, counted in
the report), 1 when runs were lost (their process died under every
submission; the summary is marked partial), 2 on bad input or a database that
cannot be read or written (one line naming the problem; nothing in ``--out``
lost), 130 when interrupted by SIGINT or SIGTERM (the stored runs stay, and
are summarized in a partial ``summary.md`` and ``summary.csv``; the same
command resumes).
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

from roverarm_drake.apps.study.spec import SpecError, SweepSpec, count_pending, load_spec
from roverarm_drake.apps.study.store import DATABASE_NAME, StoreError, SweepStore, stored_fingerprint
from roverarm_drake.run.run_control import INTERRUPTED_EXIT_STATUS, Interrupted
from roverarm_drake.scenario.safe_yaml import YamlInputError, one_line
from roverarm_drake.scenario.schema import ScenarioError


class SweepUsageError(ValueError):
    """Bad command-line input of ``sweep``."""


def add_sweep_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add the ``sweep`` command to ``roverarm-drake``'s subcommands."""
    parser = subparsers.add_parser("sweep", help="run a parameter study (Dask) into DIR/sweep.sqlite and summarize it")
    parser.add_argument("spec", help="the sweep spec YAML (see docs/sweeps.md)")
    parser.add_argument(
        "--out", required=True, metavar="DIR", help="the sweep's folder: sweep.sqlite, summary.md/.csv, plots"
    )
    parser.add_argument(
        "--scheduler", metavar="ADDRESS", help="a running Dask scheduler, tcp:// or tls://, e.g. tcp://127.0.0.1:8786"
    )
    parser.add_argument(
        "--workers", type=int, metavar="N", help="worker processes of the embedded cluster (default: one per core)"
    )
    parser.add_argument(
        "--worker-memory",
        metavar="MB",
        default="1500",
        help="a worker's run process whose resident memory passes MB after a run is replaced (default: 1500)",
    )
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.add_argument(
        "--markdown", metavar="PAGE", help="also put the summary into PAGE (between its markers), plots into figures/"
    )
    parser.add_argument(
        "--table", metavar="PAGE", help="also put the summary without its plots into PAGE (between its markers)"
    )
    parser.set_defaults(run=run_sweep_command)
    return parser


def worker_memory_bytes(text: str) -> float:
    """``--worker-memory`` in bytes.

    Raises:
        SweepUsageError: not a finite number of MB > 0.
    """
    try:
        megabytes = float(text)
    except ValueError:
        megabytes = math.nan
    if not math.isfinite(megabytes) or megabytes <= 0:
        raise SweepUsageError(f"--worker-memory: must be a number of MB > 0, got {text!r}")
    return megabytes * 2**20


def _check_page(page: Path, folder: Path, option: str) -> None:
    """Refuse a page that is one of the sweep's own files in ``folder``, or that is no markdown text (a FIFO,
    a device, binary, not UTF-8, over 1 MB), before anything runs."""
    # Local import: the report's module (scipy) loads only when a page is given.
    from roverarm_drake.apps.study.report import REPORT_NAMES, read_page

    own = {DATABASE_NAME, f"{DATABASE_NAME}-wal", f"{DATABASE_NAME}-shm", *REPORT_NAMES}
    resolved = page.resolve()
    if resolved.name in own and resolved.parent == folder.resolve():
        raise SweepUsageError(f"{option}: {str(page)!r} is the sweep's own {resolved.name} in --out; give another page")
    read_page(page, option)


def _check_arguments(arguments: argparse.Namespace) -> Path:
    worker_memory_bytes(arguments.worker_memory)
    if arguments.workers is not None and arguments.workers <= 0:
        raise SweepUsageError(f"--workers: must be an integer > 0, got {arguments.workers}")
    if arguments.workers is not None and arguments.scheduler:
        raise SweepUsageError("--workers: sizes the embedded cluster; the cluster behind --scheduler has its own")
    if arguments.scheduler is not None and "://" not in arguments.scheduler and ":" not in arguments.scheduler:
        raise SweepUsageError(f"--scheduler: expected an address like tcp://host:8786, got {arguments.scheduler!r}")
    if arguments.out == "":
        raise SweepUsageError("--out: must not be empty (give a folder, . for the current one)")
    for option in ("markdown", "table"):
        page = getattr(arguments, option)
        if page is not None and (not page or Path(page).is_dir()):
            raise SweepUsageError(f"--{option}: {page!r} is not a markdown file's path")
        if page is not None:
            _check_page(Path(page), Path(arguments.out), f"--{option}")
    if arguments.markdown and arguments.table and Path(arguments.markdown).resolve() == Path(arguments.table).resolve():
        raise SweepUsageError("--table: the page of --markdown already gets the summary (with its plots)")
    folder = Path(arguments.out)
    if folder.exists() and not folder.is_dir():
        raise SweepUsageError(f"--out: {arguments.out!r} exists and is not a folder")
    parent = next((p for p in folder.absolute().parents if p.exists()), None)
    if parent is not None and not parent.is_dir():
        raise SweepUsageError(f"--out: {str(parent)!r} is not a folder")
    return folder


def _record_session(store: SweepStore, started: float, workers: int, engine: str, before: int, failed: bool) -> None:
    """Record the session in the store and close it; when the session failed already (its error is on its
    way), a store that cannot record it (a full disk) does not hide that error."""
    try:
        store.add_session(started, workers, engine, store.count() - before)
    except StoreError:
        if not failed:
            raise
    finally:
        store.close()


def _run(
    arguments: argparse.Namespace,
    spec: SweepSpec,
    folder: Path,
    fingerprint: str,
    spec_text: str,
    store: SweepStore | None,
) -> tuple[int, int]:
    """Run the missing runs on Dask; the rows stored and the runs lost.

    The store is created once Dask answers (an unreachable scheduler writes nothing) and closed on return.
    """
    # Local import: Dask loads only when there is something to run.
    from roverarm_drake.apps.study.engine import EngineError, dask_client, run_pending, worker_count
    from roverarm_drake.apps.study.runner import expected_cost, seconds_per_run

    say = (lambda message: None) if arguments.quiet else (lambda message: print(message, file=sys.stderr))
    try:
        with dask_client(arguments.scheduler, arguments.workers) as client:
            workers = worker_count(client)
            store = store or SweepStore(folder, fingerprint, spec_text)
            engine = f"scheduler {arguments.scheduler}" if arguments.scheduler else "LocalCluster"
            say(f"sweep {Path(arguments.spec).stem}: {spec.num_runs} runs on {workers} Dask workers ({engine})")
            started, before = time.time(), store.count()
            result, probes = None, 0
            try:
                if not arguments.quiet:  # the expected cost, before the runs start
                    seconds, probes = seconds_per_run(spec, store.rows(), store.add)
                    say(expected_cost(spec, store.done(), seconds, workers))
                result = run_pending(
                    spec,
                    store,
                    client,
                    progress=not arguments.quiet,
                    worker_memory=worker_memory_bytes(arguments.worker_memory),
                )
            finally:
                _record_session(store, started, workers, engine, before, failed=result is None)
    except EngineError as error:
        raise SweepUsageError(str(error)) from None
    if result.replacements:
        say(f"{result.replacements} run processes replaced past --worker-memory {arguments.worker_memory} MB")
    if result.resubmissions:
        say(f"{result.resubmissions} runs submitted again: their run process or worker died under them")
    return result.stored + probes, result.lost


def _interrupted(spec: SweepSpec, folder: Path, fingerprint: str, spec_text: str, reason: str) -> int:
    """After a stop: the partial ``summary.md`` and ``summary.csv`` from the stored runs (marked partial, with
    the reason), one line on stderr; exit status 130. A second stop while they are written is not seen."""
    # Local import: as in _sweep.
    from roverarm_drake.apps.study.report import CSV_NAME, MARKDOWN_NAME, write_reports

    where = "no run stored; the same command starts the sweep again"
    try:
        if stored_fingerprint(folder) is not None:
            store = SweepStore(folder, fingerprint, spec_text)
            try:
                rows = store.rows()
                if rows:
                    write_reports(spec, rows, store.sessions(), folder, partial=reason)
                    where = (
                        f"{len(rows)} of {spec.num_runs} runs stored, summarized in {folder / MARKDOWN_NAME} and "
                        f"{CSV_NAME} (marked partial); the same command resumes"
                    )
            finally:
                store.close()
    except (StoreError, OSError) as error:
        where = f"the stored runs stay; no partial summary ({one_line(error, 160)}); the same command resumes"
    print(f"roverarm-drake: sweep {reason}: {where}", file=sys.stderr)
    return INTERRUPTED_EXIT_STATUS


def _sweep(arguments: argparse.Namespace) -> int:
    folder = _check_arguments(arguments)
    spec = load_spec(arguments.spec)
    fingerprint = spec.fingerprint()
    existing = stored_fingerprint(folder)
    if existing is not None and existing != fingerprint:
        raise StoreError(
            f"--out: {folder} holds another sweep (spec fingerprint {existing}, this spec {fingerprint}); "
            "give another folder"
        )
    # Local import: matplotlib loads only once the input is known to be good.
    from roverarm_drake.apps.study.report import update_markdown_page, write_reports

    spec_text = Path(arguments.spec).read_text()
    store = SweepStore(folder, fingerprint, spec_text) if existing is not None else None
    done = store.done() if store is not None else set()
    missing = count_pending(spec, done)
    stored = lost = 0
    if missing:
        try:
            stored, lost = _run(arguments, spec, folder, fingerprint, spec_text, store)
        except (KeyboardInterrupt, Interrupted) as stop:
            return _interrupted(spec, folder, fingerprint, spec_text, str(stop) or "interrupted by SIGINT")
        store = SweepStore(folder, fingerprint, spec_text)
    rows, sessions = store.rows(), store.sessions()
    partial = f"{lost} runs lost (their run process or worker died under every submission)" if lost else None
    written = write_reports(spec, rows, sessions, folder, partial=partial)
    if arguments.markdown:
        plots = {title: path for title, path in written.items() if path.suffix == ".png"}
        written["page"] = update_markdown_page(
            Path(arguments.markdown), Path(arguments.spec).stem, spec, rows, sessions, plots, "--markdown", partial
        )
    if arguments.table:
        written["table"] = update_markdown_page(
            Path(arguments.table), Path(arguments.spec).stem, spec, rows, sessions, {}, "--table", partial
        )
    store.close()
    print((folder / "summary.md").read_text(), end="")
    if lost:
        print(
            f"{lost} runs lost: their run process or worker died under every submission; "
            "the same command runs them again",
            file=sys.stderr,
        )
    print(f"{stored} runs stored now, {spec.num_runs - missing} before; wrote {', '.join(map(str, written.values()))}")
    return 1 if lost else 0


def run_sweep_command(arguments: argparse.Namespace) -> int:
    """Run ``roverarm-drake sweep``; returns the exit status (0; 1 when runs were lost; 2 on bad input; 130 when
    interrupted)."""
    try:
        return _sweep(arguments)
    except (SpecError, StoreError, SweepUsageError, ScenarioError, YamlInputError) as error:
        print(f"roverarm-drake: error: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("roverarm-drake: sweep interrupted: the stored runs stay; the same command resumes", file=sys.stderr)
        return INTERRUPTED_EXIT_STATUS
