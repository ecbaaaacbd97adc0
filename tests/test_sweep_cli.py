"""``roverarm-drake sweep`` end to end on tiny sweeps: the embedded cluster, a scheduler, resume, refusals."""

from __future__ import annotations

import contextlib
import csv
import os
import re
import signal
import socket
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import psutil
import pytest

from roverarm_drake.apps.study.engine import MAX_SUBMISSIONS, THREADS_PER_WORKER
from roverarm_drake.apps.study.runner import TIMING_FIELDS, run_sample
from roverarm_drake.apps.study.spec import parse_spec

from .conftest import REPO, assert_one_line_error, environment_command
from .test_bad_input import assert_refused, run_main

ENVIRONMENT = {**os.environ, "PYTHONPATH": os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")])}
# Four samples under two variants; a steering limit of 2 rad is not allowed: those runs are rows of kind invalid.
TINY = """
base: paper
samples: 4
seed: 3
simulation_duration: 1.5
vary:
  motion.end_effector_target: {uniform: [[0.6, 0.7], [0.4, 0.5]]}
  limits.max_steering_angle: {choice: [0.6, 2.0]}
variants:
  dls: {}
  qp: {controller.solver: qp}
"""


def _bar_lines(lines: list[str], total: int) -> list[int]:
    """The indexes of the lines (split at carriage returns too) that are the progress bar of ``total`` runs.

    At each update the bar writes ``done/total [elapsed<left, rate]``, whatever the rate (``run/s`` or
    ``s/run``) is.
    """
    bar = re.compile(r"\b\d+/" + str(total) + r" \[")
    return [k for k, line in enumerate(lines) if bar.search(line)]


def _start_sweep(spec: Path, folder: Path, *options: str, **popen) -> subprocess.Popen:
    """``sweep spec --out folder --workers 1 [options]`` started in the background (stdout and stderr piped,
    unless ``popen`` says otherwise)."""
    return subprocess.Popen(
        [sys.executable, "-m", "roverarm_drake", "sweep", str(spec), "--out", str(folder), "--workers", "1", *options],
        env=ENVIRONMENT,
        text=True,
        **{"stdout": subprocess.PIPE, "stderr": subprocess.PIPE, **popen},
    )


def _sweep(*arguments: str, timeout: float = 120) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "roverarm_drake", "sweep", *arguments],
        capture_output=True,
        text=True,
        timeout=timeout,
        env=ENVIRONMENT,
    )


def _rows(folder: Path) -> list[dict]:
    with sqlite3.connect(folder / "sweep.sqlite") as connection:
        connection.row_factory = sqlite3.Row
        rows = [dict(row) for row in connection.execute("SELECT * FROM runs ORDER BY sample, variant")]
    connection.close()
    return rows


def _stored(folder: Path) -> int:
    """Rows stored so far by a sweep that runs (0 before its database has its tables)."""
    try:
        return len(_rows(folder)) if (folder / "sweep.sqlite").exists() else 0
    except sqlite3.OperationalError:  # the file is there, its tables not yet
        return 0


def _free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


@pytest.fixture(scope="module")
def tiny_spec(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("spec") / "tiny.yaml"
    path.write_text(TINY)
    return path


@pytest.fixture(scope="module")
def local_sweep(tiny_spec, tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("sweep") / "out"
    completed = _sweep(str(tiny_spec), "--out", str(folder), "--workers", "2")
    assert completed.returncode == 0, completed.stderr
    assert "8 runs stored now, 0 before" in completed.stdout
    lines = completed.stderr.splitlines()
    bar = _bar_lines(lines, 8)
    assert bar and "8/8 [" in lines[bar[-1]], "the progress bar should end at 8 of 8 runs"
    return folder


def test_every_run_is_a_row_equal_to_running_it_here(local_sweep):
    rows = _rows(local_sweep)
    assert [(r["sample"], r["variant"]) for r in rows] == [(k, v) for k in range(4) for v in ("dls", "qp")]
    spec = parse_spec(TINY)
    for row in rows:
        again = run_sample(spec, row["sample"], row["variant"])
        assert bool(row["success"]) == again["success"] and row["failure_kind"] == again["failure_kind"]
        if row["failure_kind"] == "invalid":
            assert "limits.max_steering_angle" in row["failure_message"] and row["num_steps"] is None
        else:
            assert row["num_steps"] == again["num_steps"]
            assert row["max_abs_final_task_error"] == pytest.approx(again["max_abs_final_task_error"], abs=1e-12)
    kinds = {row["failure_kind"] for row in rows}
    assert "invalid" in kinds and kinds - {"invalid"}, "the tiny sweep should hold invalid and simulated runs"


def test_the_summary_counts_the_stored_rows(local_sweep):
    rows = _rows(local_sweep)
    with open(local_sweep / "summary.csv", newline="") as stream:
        table = {line["variant"]: line for line in csv.DictReader(stream)}
    for variant in ("dls", "qp"):
        mine = [r for r in rows if r["variant"] == variant]
        successes = sum(r["success"] for r in mine)
        assert int(table[variant]["runs"]) == len(mine) and int(table[variant]["successes"]) == successes
        assert float(table[variant]["success_rate"]) == pytest.approx(successes / len(mine), abs=1e-6)
        assert 0 <= float(table[variant]["wilson_low"]) <= successes / len(mine) <= float(table[variant]["wilson_high"])
        invalid = sum(r["failure_kind"] == "invalid" for r in mine)
        assert f"invalid: {invalid}" in table[variant]["failures"]
    assert "| variant | runs | reached |" in (local_sweep / "summary.md").read_text()
    for plot in ("success_by_parameter.png", "paired_time_to_target.png"):
        assert (local_sweep / plot).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_running_again_resumes_and_a_markdown_page_gets_the_table(local_sweep, tiny_spec, tmp_path):
    before = _rows(local_sweep)
    page = tmp_path / "page.md"
    page.write_text("# Sweeps\n\nProse that stays.\n")
    completed = _sweep(str(tiny_spec), "--out", str(local_sweep), "--workers", "1", "--quiet", "--markdown", str(page))
    assert completed.returncode == 0, completed.stderr
    assert "0 runs stored now, 8 before" in completed.stdout and completed.stderr == ""
    assert _rows(local_sweep) == before
    text = page.read_text()
    assert text.startswith("# Sweeps\n\nProse that stays.\n") and "<!-- sweep:tiny -->" in text
    assert "| dls | 4 |" in text and (tmp_path / "figures" / "sweep_tiny_paired_time_to_target.png").is_file()


def test_a_table_page_gets_the_summary_without_plots(local_sweep, tiny_spec, tmp_path):
    page = tmp_path / "readme" / "README.md"
    page.parent.mkdir()
    page.write_text("# A readme\n\n<!-- sweep:tiny -->\nold\n<!-- /sweep:tiny -->\n\nThe end.\n")
    completed = _sweep(str(tiny_spec), "--out", str(local_sweep), "--quiet", "--table", str(page))
    assert completed.returncode == 0, completed.stderr
    text = page.read_text()
    assert text.startswith("# A readme\n\n<!-- sweep:tiny -->\n") and text.endswith(
        "<!-- /sweep:tiny -->\n\nThe end.\n"
    )
    assert "| dls | 4 |" in text and "\nold\n" not in text and "![" not in text  # the block's old line is gone
    assert not (page.parent / "figures").exists()


def test_another_spec_into_the_same_folder_is_refused_and_nothing_is_lost(local_sweep, tmp_path):
    other = tmp_path / "other.yaml"
    other.write_text(TINY.replace("seed: 3", "seed: 4"))
    database = (local_sweep / "sweep.sqlite").read_bytes()
    completed = _sweep(str(other), "--out", str(local_sweep))
    assert_one_line_error(completed, "--out")
    assert "another sweep" in completed.stderr
    assert (local_sweep / "sweep.sqlite").read_bytes() == database


def _outcome(rows: list[dict]) -> list[dict]:
    return [{k: v for k, v in row.items() if k not in TIMING_FIELDS} for row in rows]


def test_run_processes_past_the_memory_budget_are_replaced_and_no_row_is_lost_or_doubled(
    tiny_spec, local_sweep, tmp_path
):
    # A 1 MB budget: every run process passes it after every run, so each run has a new one.
    folder = tmp_path / "recycled"
    completed = _sweep(str(tiny_spec), "--out", str(folder), "--workers", "2", "--worker-memory", "1", timeout=300)
    assert completed.returncode == 0, completed.stderr
    replaced = re.search(r"(\d+) run processes replaced past --worker-memory 1 MB", completed.stderr)
    # A run process answers the runs queued in it when it is retired: one per task thread at most.
    assert replaced and 8 / THREADS_PER_WORKER <= int(replaced.group(1)) <= 8, completed.stderr
    assert "8 runs stored now, 0 before" in completed.stdout and "lost" not in completed.stderr
    assert "submitted again" not in completed.stderr, "replacing a run process must not kill a run"
    assert _outcome(_rows(folder)) == _outcome(_rows(local_sweep))


def _run_processes(pid: int) -> list[psutil.Process]:
    """The run processes among the descendants of process ``pid``."""
    found = []
    for process in psutil.Process(pid).children(recursive=True):
        with contextlib.suppress(psutil.NoSuchProcess):
            if "roverarm_drake.apps.study.child" in " ".join(process.cmdline()):
                found.append(process)
    return found


def _sweep_killing_run_processes(
    spec: Path, folder: Path, kills: int | None
) -> tuple[subprocess.CompletedProcess, int]:
    """A sweep on 1 worker while this test kills (SIGKILL) its first ``kills`` run processes (None: every one).

    Returns the finished command and the run processes killed.

    A run process starts with the run it is made for, and importing Drake takes it a second, so each
    kill lands under a run: while it imports, simulates or answers. When every run process is killed,
    ``--quiet``: no expected-cost line, whose sample-0 run in the sweep's own process would store the
    run before any run process starts.
    """
    process = _start_sweep(spec, folder, *(("--quiet",) if kills is None else ()))
    killed: set[int] = set()
    try:
        while process.poll() is None:
            for child in _run_processes(process.pid):
                if child.pid not in killed and (kills is None or len(killed) < kills):
                    with contextlib.suppress(psutil.NoSuchProcess):
                        child.kill()
                    killed.add(child.pid)
            time.sleep(0.01)
        stdout, stderr = process.communicate(timeout=60)
    finally:
        if process.poll() is None:
            process.kill()
            process.communicate()
    return subprocess.CompletedProcess(process.args, process.returncode, stdout, stderr), len(killed)


def test_a_run_whose_run_process_is_killed_is_run_again_and_stored_once(tiny_spec, local_sweep, tmp_path):
    folder = tmp_path / "killed_once"
    completed, killed = _sweep_killing_run_processes(tiny_spec, folder, kills=1)
    assert killed == 1 and completed.returncode == 0, completed.stderr
    again = re.search(r"(\d+) runs submitted again: their run process or worker died under them", completed.stderr)
    # The runs the killed run process held: the one it ran, and those queued in it (one per other task thread).
    assert again and 1 <= int(again.group(1)) <= THREADS_PER_WORKER, completed.stderr
    assert "8 runs stored now, 0 before" in completed.stdout and "lost" not in completed.stderr
    assert _outcome(_rows(folder)) == _outcome(_rows(local_sweep)), "each run once, as it runs anywhere"


def test_a_run_whose_run_process_dies_every_time_is_lost_not_stored_and_runs_on_the_next_command(tmp_path):
    spec = tmp_path / "one.yaml"
    spec.write_text("base: paper\nsamples: 1\nseed: 0\nsimulation_duration: 0.5\n")
    folder = tmp_path / "killed_always"
    completed, killed = _sweep_killing_run_processes(spec, folder, kills=None)
    assert completed.returncode == 1, "a sweep that lost runs did not finish"
    assert killed == MAX_SUBMISSIONS, "one run process for each submission of the run"
    assert "1 runs lost: their run process or worker died under every submission" in completed.stderr
    assert "0 runs stored now, 0 before" in completed.stdout and _rows(folder) == []
    again = _sweep(str(spec), "--out", str(folder), "--workers", "1", "--quiet")
    assert again.returncode == 0, again.stderr
    assert "1 runs stored now, 0 before" in again.stdout and len(_rows(folder)) == 1


def test_a_run_process_ends_with_its_worker_and_the_run_is_stored_once(tiny_spec, local_sweep, tmp_path):
    folder = tmp_path / "worker_killed"
    process = _start_sweep(tiny_spec, folder)
    try:
        deadline = time.monotonic() + 300  # a bound on a hang, not a timing
        while not _run_processes(process.pid) and time.monotonic() < deadline and process.poll() is None:
            time.sleep(0.01)
        (child,) = _run_processes(process.pid)
        worker = child.parent()
        worker.kill()  # the nanny starts another; Dask runs the worker's run again
        child.wait(timeout=60)  # raises if the run process outlives its worker (a generous bound, not a timing)
        stdout, stderr = process.communicate(timeout=180)
    finally:
        if process.poll() is None:
            process.kill()
            process.communicate()
    assert process.returncode == 0, stderr
    assert "8 runs stored now, 0 before" in stdout and "lost" not in stderr
    assert _outcome(_rows(folder)) == _outcome(_rows(local_sweep))


@pytest.mark.parametrize("value", ["0", "-200", "lots", "nan"])
def test_a_bad_worker_memory_is_refused_with_one_line(value, tiny_spec, tmp_path, capsys):
    # The refusals of options and spec values happen before anything runs: the command line's main in this
    # process (a bad spec file's refusals run it in its own).
    arguments = ["sweep", str(tiny_spec), "--out", str(tmp_path / "out"), "--worker-memory", value]
    status, _, err = run_main(arguments, capsys)
    assert_refused(status, err, "--worker-memory")
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("option", ["--markdown", "--table"])
@pytest.mark.parametrize("page", ["", "folder"])
def test_a_page_that_is_no_file_s_path_is_refused_with_one_line(option, page, tiny_spec, tmp_path, capsys):
    (tmp_path / "folder").mkdir()
    path = str(tmp_path / page) if page else page
    status, _, err = run_main(["sweep", str(tiny_spec), "--out", str(tmp_path / "out"), option, path], capsys)
    assert_refused(status, err, option)
    assert not (tmp_path / "out").exists()


def test_one_page_for_both_markdown_and_table_is_refused_with_one_line(tiny_spec, tmp_path, capsys):
    page = str(tmp_path / "page.md")
    arguments = ["sweep", str(tiny_spec), "--out", str(tmp_path / "out"), "--markdown", page, "--table", page]
    status, _, err = run_main(arguments, capsys)
    assert_refused(status, err, "--table")
    assert not (tmp_path / "out").exists() and not (tmp_path / "page.md").exists()


@pytest.mark.parametrize(
    ("replace", "by", "field"),
    [
        ("motion.end_effector_target:", "motion.end_effector_targt:", "motion.end_effector_targt"),
        ("{choice: [0.6, 2.0]}", "{choice: [0.6, wide]}", "limits.max_steering_angle"),
        ("[[0.6, 0.7], [0.4, 0.5]]", "[[0.6, 0.7]]", "motion.end_effector_target"),
        ("samples: 4", "samples: 0", "samples"),
    ],
)
def test_bad_specs_exit_2_with_one_line_and_write_nothing(replace, by, field, tmp_path, capsys):
    spec = tmp_path / "bad.yaml"
    spec.write_text(TINY.replace(replace, by))
    status, _, err = run_main(["sweep", str(spec), "--out", str(tmp_path / "out")], capsys)
    assert_refused(status, err, field)
    assert not (tmp_path / "out").exists()


ALIAS_BOMB = "".join(f"  {n}: &{n} [{', '.join([f'*{m}'] * 10)}]\n" for m, n in zip("abcdefg", "bcdefgh", strict=True))


@pytest.mark.parametrize(
    ("content", "field"),
    [
        (b"", "spec: the file is empty"),
        (b"\x00\x01samples: 4\n", "is binary"),
        (TINY.encode() + b"# caf\xe9\n", "not UTF-8"),
        (TINY.encode() + b"# " + b"x" * 1_100_000 + b"\n", "more than the limit"),
        (TINY.replace("seed: 3", "seed: 3\nseed: 4").encode(), "seed: duplicate key"),
        (TINY.replace("seed: 3", "seed: 1" + "0" * 5000).encode(), "seed: the integer"),
        (("samples: " + "[" * 3000 + "]" * 3000 + "\n").encode(), "nested more than"),
        ((TINY + "reaching:\n  a: &a [x, x, x, x, x, x, x, x, x, x]\n" + ALIAS_BOMB).encode(), "aliases are expanded"),
    ],
    ids=["empty", "binary", "not_utf8", "over_1MB", "duplicate_key", "huge_integer", "deep_nesting", "alias_bomb"],
)
def test_a_bad_spec_file_exits_2_with_one_line_and_writes_nothing(content, field, tmp_path):
    spec = tmp_path / "bad.yaml"
    spec.write_bytes(content)
    completed = _sweep(str(spec), "--out", str(tmp_path / "out"), timeout=60)
    assert_one_line_error(completed, field)
    assert not (tmp_path / "out").exists()


def test_a_sweep_never_writes_through_a_symlink_in_out(tiny_spec, tmp_path):
    folder, outside = tmp_path / "out", tmp_path / "outside"
    folder.mkdir()
    outside.mkdir()
    names = ["summary.md", "summary.csv", "paired_time_to_target.png", "success_by_parameter.png"]
    for name in names:
        (outside / name).write_text("keep me\n")
        (folder / name).symlink_to(outside / name)
    completed = _sweep(str(tiny_spec), "--out", str(folder), "--workers", "1")
    assert completed.returncode == 0, completed.stderr
    assert all((outside / name).read_text() == "keep me\n" for name in names)
    assert not any((folder / name).is_symlink() for name in names)
    assert (folder / "summary.csv").read_text().startswith("variant,runs,successes")

    # A database planted as a link to the sweep above (same spec): the sweep would resume into it.
    database = (folder / "sweep.sqlite").read_bytes()
    second = tmp_path / "second"
    second.mkdir()
    (second / "sweep.sqlite").symlink_to(folder / "sweep.sqlite")
    completed = _sweep(str(tiny_spec), "--out", str(second), "--workers", "1", timeout=60)
    assert_one_line_error(completed, "is a symlink")
    assert (folder / "sweep.sqlite").read_bytes() == database
    assert sorted(p.name for p in second.iterdir()) == ["sweep.sqlite"]


def test_an_unreachable_scheduler_is_refused(tiny_spec, tmp_path):
    port = _free_port()
    completed = _sweep(
        str(tiny_spec), "--out", str(tmp_path / "out"), "--scheduler", f"tcp://127.0.0.1:{port}", timeout=30
    )
    assert_one_line_error(completed, "--scheduler")
    assert not (tmp_path / "out").exists()


@pytest.fixture()
def dask_scheduler(tmp_path):
    """A ``dask scheduler`` and two ``dask worker`` processes on 127.0.0.1, stopped at teardown."""
    dask = environment_command("dask")
    assert dask, "dask's console script comes with the package's dependencies (distributed)"
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    log = open(tmp_path / "dask.log", "w")  # noqa: SIM115 - closed at teardown
    processes = [
        subprocess.Popen(
            [dask, "scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"],
            env=ENVIRONMENT,
            stdout=log,
            stderr=subprocess.STDOUT,
        )
    ]
    try:
        for _ in range(2):
            processes.append(
                subprocess.Popen(
                    [dask, "worker", address, "--nthreads", "2", "--nworkers", "1", "--no-dashboard"],
                    env=ENVIRONMENT,
                    stdout=log,
                    stderr=subprocess.STDOUT,
                )
            )
        from distributed import Client

        with Client(address, timeout=30) as client:
            client.wait_for_workers(2, timeout=60)
        yield address
    finally:
        for process in reversed(processes):
            process.send_signal(signal.SIGTERM)
        for process in processes:
            try:
                process.wait(timeout=20)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait()
        log.close()


def test_the_same_sweep_on_a_scheduler_gives_the_same_rows(dask_scheduler, tiny_spec, local_sweep, tmp_path):
    folder = tmp_path / "remote"
    completed = _sweep(str(tiny_spec), "--out", str(folder), "--scheduler", dask_scheduler, "--quiet")
    assert completed.returncode == 0, completed.stderr
    assert "on 2 Dask workers" in completed.stdout
    assert _outcome(_rows(folder)) == _outcome(_rows(local_sweep))
