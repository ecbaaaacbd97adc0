"""The run process of a sweep's worker: same rows as here, a death under a run is an error not a row, no orphans."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time

import psutil
import pytest

from roverarm_drake.apps.study.child import RunProcess, RunProcessDiedError, run_in_child, run_process_rss
from roverarm_drake.apps.study.runner import TIMING_FIELDS, run_sample
from roverarm_drake.apps.study.spec import load_spec, parse_spec

from .conftest import REPO

# One run of the paper scenario over 30 s of simulated time: about a second of wall time, long enough to
# be killed while it runs.
LONG = parse_spec("base: paper\nsamples: 2\nseed: 0\nsimulation_duration: 30.0\nmax_steps: 100000\n")
SHORT = parse_spec("base: paper\nsamples: 2\nseed: 0\nsimulation_duration: 0.5\n")


def _outcome(row: dict) -> dict:
    return {key: value for key, value in row.items() if key not in TIMING_FIELDS}


def _gone(pid: int, timeout: float) -> bool:
    """The process ``pid`` has exited (or is a zombie nobody reaped yet) within ``timeout`` s."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        try:
            if psutil.Process(pid).status() == psutil.STATUS_ZOMBIE:
                return True
        except psutil.NoSuchProcess:
            return True
        time.sleep(0.01)
    return False


def _wait_until_queued(process: RunProcess, count: int, timeout: float = 120) -> None:
    """Wait until ``count`` runs are in ``process`` (written into its input, not answered): the event
    that a test means by "under a run" (``timeout`` bounds a hang; it is no timing)."""
    deadline = time.monotonic() + timeout
    while process.queued < count:
        assert time.monotonic() < deadline, f"{count} runs never reached the run process"
        time.sleep(0.001)


def test_a_run_process_gives_the_row_of_running_it_here_and_its_own_memory():
    process = RunProcess()
    try:
        row, rss = process.run(SHORT, 1, "base")
        assert _outcome(row) == _outcome(run_sample(SHORT, 1, "base"))
        assert row["num_steps"] > 0 and row["final_time"] == pytest.approx(0.5, abs=1e-9)
        # Its own resident memory: at least what importing Drake takes, not this process's.
        assert rss == pytest.approx(psutil.Process(process.pid).memory_info().rss, rel=0.05) and rss > 50 * 2**20
    finally:
        process.close()
    assert _gone(process.pid, 1.0)


def test_a_run_process_killed_under_a_run_gives_an_error_and_no_row():
    process = RunProcess()
    process.run(SHORT, 0, "base")  # started and warm
    answers: list = []

    def run_long() -> None:
        try:
            answers.append(process.run(LONG, 0, "base"))
        except RunProcessDiedError as error:
            answers.append(error)

    runner = threading.Thread(target=run_long)
    runner.start()
    _wait_until_queued(process, 1)
    assert runner.is_alive(), "the long run should still be running"
    os.kill(process.pid, signal.SIGKILL)
    runner.join(10)
    assert len(answers) == 1 and isinstance(answers[0], RunProcessDiedError)
    assert "died under run (0, 'base')" in str(answers[0]) and "-9" in str(answers[0])
    with pytest.raises(RunProcessDiedError):  # closed: it does not come back by itself
        process.run(SHORT, 0, "base")


def test_a_run_process_past_the_budget_is_replaced_and_a_dead_one_is_replaced_at_the_next_run():
    row, rss, replaced = run_in_child(SHORT, 0, "base", budget=float("inf"))
    first = run_process_rss()
    assert not replaced and row["num_steps"] > 0 and len(first) == 1 and first[0] > 0
    row, rss, replaced = run_in_child(SHORT, 1, "base", budget=1.0)  # 1 byte: past it after any run
    assert replaced and rss > 1 and row["num_steps"] > 0 and run_process_rss() == []
    run_in_child(SHORT, 0, "base", budget=float("inf"))
    (pid,) = [p.pid for p in psutil.Process().children() if "roverarm_drake.apps.study.child" in " ".join(p.cmdline())]
    os.kill(pid, signal.SIGKILL)
    assert _gone(pid, 5.0)
    with pytest.raises(RunProcessDiedError):
        run_in_child(SHORT, 0, "base", budget=float("inf"))
    row, _, _ = run_in_child(SHORT, 1, "base", budget=1.0)  # a new one, closed after its run
    assert _outcome(row) == _outcome(run_sample(SHORT, 1, "base"))
    assert run_process_rss() == []


@pytest.mark.parametrize("how", ["SIGKILL", "exit"])
def test_a_run_process_ends_with_its_parent_even_in_the_middle_of_a_run(how):
    # A parent that starts a run process, gives it a long run and dies (killed, or exiting without closing it).
    script = (
        "import sys, threading, os\n"
        "from roverarm_drake.apps.study.child import RunProcess\n"
        "from tests.test_study_run_process import LONG, SHORT\n"
        "p = RunProcess(); p.run(SHORT, 0, 'base')\n"
        "threading.Thread(target=p.run, args=(LONG, 0, 'base'), daemon=True).start()\n"
        "from tests.test_study_run_process import _wait_until_queued\n"
        "_wait_until_queued(p, 1)\n"
        "print(p.pid, flush=True)\n"
        f"{'threading.Event().wait()' if how == 'SIGKILL' else 'sys.stdin.readline(); os._exit(0)'}\n"
    )
    environment = {**os.environ, "PYTHONPATH": os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")])}
    parent = subprocess.Popen(
        [sys.executable, "-c", script], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, env=environment
    )
    try:
        child = int(parent.stdout.readline())  # once the long run is in it
        assert psutil.Process(child).status() != psutil.STATUS_ZOMBIE
        if how == "SIGKILL":
            parent.kill()
        else:
            parent.stdin.write("\n")
            parent.stdin.flush()
        parent.wait(10)
        assert _gone(child, 5.0), "the run process outlived its parent"
    finally:
        parent.kill()
        parent.wait()


def test_runs_given_at_once_from_two_threads_each_get_their_own_row_and_a_retired_process_answers_its_queue():
    spec = parse_spec(
        "base: paper\nsamples: 6\nseed: 1\nsimulation_duration: 0.3\nvary:\n  feedback_gains: {uniform: [0.5, 2.0]}\n"
    )
    process = RunProcess()
    rows: dict[int, dict] = {}

    def give(samples: range) -> None:
        for sample in samples:
            rows[sample] = process.run(spec, sample, "base")[0]

    threads = [threading.Thread(target=give, args=(range(k, 6, 2),)) for k in (0, 1)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join(60)
    assert sorted(rows) == list(range(6))
    for sample, row in rows.items():  # each answer is the row of the run its thread gave
        assert row["sample"] == sample and _outcome(row) == _outcome(run_sample(spec, sample, "base"))
    # Retired with a run queued in it: it answers that run, then closes.
    queued: list = []
    waiting = threading.Thread(target=lambda: queued.append(process.run(LONG, 0, "base")))
    waiting.start()
    _wait_until_queued(process, 1)
    assert process.retire() and not process.retire()
    with pytest.raises(RunProcessDiedError):
        process.run(SHORT, 0, "base")  # no new runs once retired
    waiting.join(30)
    assert queued and queued[0][0]["final_time"] == pytest.approx(30.0, abs=1e-9)
    assert _gone(process.pid, 5.0)


#: A ``sitecustomize`` module for a run process: every DAQP solve reports its iteration limit (exit flag -4),
#: so the controller's prepared QP hands every driving direction to its plain form (Drake's default solver).
_DAQP_GIVES_UP = """import daqp

_solve = daqp.solve


def _gives_up(*arguments, **settings):
    rates, value, _, info = _solve(*arguments, **settings)
    return rates, value, -4, info


daqp.solve = _gives_up
"""


def test_a_run_process_keeps_drakes_info_lines_off_the_terminal(capfd, tmp_path, monkeypatch):
    # Sample 163 of the shipped study under the QP's plain form: Drake's solver fails numerically on the
    # way (Drake logs that at INFO level), and the run stops as "no rates satisfy the limits". (The
    # prepared QP solves that run's every step; here DAQP gives up at each, so the plain form runs.)
    (tmp_path / "sitecustomize.py").write_text(_DAQP_GIVES_UP)
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join([str(tmp_path), *filter(None, [os.environ.get("PYTHONPATH")])]))
    spec = load_spec(REPO / "sims" / "sweeps" / "reaching_success.yaml")
    process = RunProcess()
    try:
        row, _ = process.run(spec, 163, "qp")
    finally:
        process.close()
    assert row["failure_kind"] == "no rates satisfy the limits"
    assert "INFO:drake" not in capfd.readouterr().err
