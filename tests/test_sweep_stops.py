"""``roverarm-drake sweep`` stopped and resumed, and sent in batches: each test a sweep of its own (apart from
``test_sweep_cli.py`` so that the suite's workers share the sweep tests)."""

from __future__ import annotations

import csv
import os
import signal
import sqlite3
import subprocess
import time
from pathlib import Path

import psutil
import pytest

from roverarm_drake.apps.study.engine import MAX_BATCH, THREADS_PER_WORKER, batch_size, batches
from roverarm_drake.apps.study.runner import run_sample
from roverarm_drake.apps.study.spec import parse_spec

from .test_sweep_cli import TINY, _bar_lines, _rows, _run_processes, _start_sweep, _stored, _sweep


@pytest.mark.parametrize("stop", ["ctrl-c", signal.SIGINT, signal.SIGTERM, signal.SIGKILL])
def test_a_stopped_sweep_keeps_whole_rows_and_resumes(stop, tmp_path):
    spec = tmp_path / "longer.yaml"
    # 40 short runs of dls alone: long enough to stop it while it runs (it is stopped at its second stored
    # row), short enough to resume.
    spec.write_text(
        TINY.replace("samples: 4", "samples: 40")
        .replace("simulation_duration: 1.5", "simulation_duration: 0.5")
        .replace("  qp: {controller.solver: qp}\n", "")
    )
    folder = tmp_path / "stopped"
    process = _start_sweep(
        spec,
        folder,
        stdout=subprocess.DEVNULL,
        start_new_session=True,
        # A suite started in the background inherits SIGINT ignored; the sweep's user has it on.
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    try:
        deadline = time.monotonic() + 300  # a bound on a hang, not a timing
        run_processes = set()
        while time.monotonic() < deadline and process.poll() is None:
            run_processes |= set(_run_processes(process.pid))
            if _stored(folder) >= 2:
                break
            time.sleep(0.1)
        if stop != signal.SIGKILL:
            # Ctrl-C in a terminal reaches the whole process group: the sweep and its Dask workers.
            if stop == "ctrl-c":
                os.killpg(process.pid, signal.SIGINT)
            else:
                process.send_signal(stop)
            assert process.wait(timeout=120) == 130
            # After the progress bar (one line of carriage returns), the reason alone: no traceback.
            lines = process.stderr.read().strip().splitlines()
            bar = max(_bar_lines(lines, 40))
            assert len(lines) == bar + 2 and "interrupted" in lines[-1], lines[bar + 1 : bar + 12]
            name = "SIGTERM" if stop == signal.SIGTERM else "SIGINT"
            assert f"sweep interrupted by {name}: " in lines[-1] and "(marked partial)" in lines[-1], lines[-1]
            assert run_processes, "the sweep ran its runs in run processes"
            _, alive = psutil.wait_procs(list(run_processes), timeout=60)
            assert not alive, "a run process outlived the interrupted sweep"
    finally:
        if process.poll() is None or stop == signal.SIGKILL:
            os.killpg(process.pid, signal.SIGKILL)
        process.wait()
        process.stderr.close()
    kept = _rows(folder)
    assert 2 <= len(kept) < 40, "stop the sweep while it runs"
    with sqlite3.connect(folder / "sweep.sqlite") as connection:
        assert connection.execute("PRAGMA integrity_check").fetchone() == ("ok",)
    connection.close()
    if stop != signal.SIGKILL:  # the partial summary of what is stored, marked so
        first = (folder / "summary.md").read_text().splitlines()[0]
        assert first.startswith("**Partial summary:** interrupted by SIG"), first
        assert f"with {len(kept)} of 40 runs stored" in first, first
        (line,) = _summary_csv(folder)
        assert int(line["runs"]) == len(kept) and line["planned_runs"] == "40" and line["partial"] == "true"
    else:  # nothing runs after SIGKILL: the next command resumes and writes the whole summary
        completed = _sweep(str(spec), "--out", str(folder), "--workers", "2", "--quiet")
        assert completed.returncode == 0, completed.stderr
        assert f"{40 - len(kept)} runs stored now, {len(kept)} before" in completed.stdout
        rows = _rows(folder)
        assert len(rows) == 40 and all(row in rows for row in kept)
        assert not (folder / "summary.md").read_text().startswith("**Partial")
        (line,) = _summary_csv(folder)
        assert line["runs"] == "40" and line["partial"] == "false"


def _summary_csv(folder: Path) -> list[dict]:
    with open(folder / "summary.csv", newline="") as stream:
        return list(csv.DictReader(stream))


def test_runs_are_cut_into_batches_that_cover_each_run_once_in_order():
    runs = [(k, v) for k in range(50) for v in ("dls", "qp")]
    assert batch_size(8, 2) == 1  # a short sweep sends its runs one by one
    assert batch_size(len(runs), 1) == MAX_BATCH and batch_size(40, 1) == 3
    for size in (1, 3, MAX_BATCH):
        cut = batches(runs, size)
        assert [run for batch in cut for run in batch] == runs
        assert max(map(len, cut)) == size and min(map(len, cut)) >= 1
        for workers in (1, 2, 3):  # shrinking towards the end, down to single runs
            cut = batches(runs, size, workers)
            assert [run for batch in cut for run in batch] == runs and len(cut[0]) == size
            sizes = [len(batch) for batch in cut]
            assert sizes == sorted(sizes, reverse=True) and sizes[-1] == 1
            threads = 2 * workers * THREADS_PER_WORKER
            assert all(len(batch) <= max(1, -(-len(runs[k:]) // threads)) for k, batch in _starts(cut))


def _starts(cut: list[list]) -> list[tuple[int, list]]:
    """Each batch with the index of its first run."""
    starts, start = [], 0
    for batch in cut:
        starts.append((start, batch))
        start += len(batch)
    return starts


def test_a_sweep_sent_in_batches_stores_every_run_once_as_running_it_here(tmp_path):
    # 20 samples under two variants on 1 worker: batches of 3 runs (batch_size(40, 1)).
    spec_text = TINY.replace("samples: 4", "samples: 20")
    spec_text = spec_text.replace("simulation_duration: 1.5", "simulation_duration: 0.3")
    path = tmp_path / "batched.yaml"
    path.write_text(spec_text)
    folder = tmp_path / "out"
    completed = _sweep(str(path), "--out", str(folder), "--workers", "1", "--quiet", timeout=300)
    assert completed.returncode == 0, completed.stderr
    assert "40 runs stored now, 0 before" in completed.stdout
    rows = _rows(folder)
    assert [(r["sample"], r["variant"]) for r in rows] == [(k, v) for k in range(20) for v in ("dls", "qp")]
    spec = parse_spec(spec_text)
    for row in rows[::7]:
        again = run_sample(spec, row["sample"], row["variant"])
        assert bool(row["success"]) == again["success"] and row["failure_kind"] == again["failure_kind"]
        assert row["final_time"] == pytest.approx(again["final_time"], abs=1e-12)
