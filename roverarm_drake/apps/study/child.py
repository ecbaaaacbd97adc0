"""The run process: a child process of a Dask worker that simulates the worker's runs.

A run is Python code that the simulator calls back between C++ steps. On a Dask
worker's task thread it would share the interpreter lock with the worker's event
loop (heartbeats, the scheduler's messages, the memory monitor), and every
wake-up of the loop would take the lock from the run. So a worker hands each
run to a child process of its own (``python -m roverarm_drake.apps.study.child``),
created at the first run and kept: it imports the package once, has no event
loop, and simulates the runs one after the other, while the worker's task
threads wait on a pipe with the lock released. A worker with two task threads
keeps it busy: the next run waits in its input while it simulates one, so it
never waits for the worker between runs.

The child holds the diagrams, so it is the child whose memory grows where a
pydrake never frees a Diagram that holds a Python LeafSystem (Drake issue 22515,
pydrake up to 1.52): a child whose resident memory passes the budget after a
run is retired: it takes no new run, answers the runs already queued in it and
exits; the next run starts a new one. No worker is restarted for it, and no
run is killed.

Lifetime: the child ends with its worker, however the worker ends (closed,
killed, its cluster stopped by Ctrl-C): it holds the read end of a pipe whose
only write end is in the worker, and a thread of the child exits the process
when the kernel closes that end. The child ignores SIGINT (Ctrl-C in a
terminal reaches the whole process group); its worker decides. A child that
dies under runs (killed, crashed) raises :class:`RunProcessDiedError` in the
worker for each run it held: those runs have no row.

Protocol: one pickle ``(spec, sample, variant)`` on the child's stdin per run,
one pickle ``(row, resident memory in bytes)`` back on what was its stdout; the
child's own stdout goes to its stderr, so nothing printed can corrupt the
stream.
"""

from __future__ import annotations

import contextlib
import logging
import os
import pickle
import signal
import subprocess
import sys
import threading
from pathlib import Path

import psutil

#: Seconds a closing child gets to exit on its own before it is killed.
CLOSE_TIMEOUT = 5.0
#: The folder that holds the ``roverarm_drake`` package the worker runs: the child imports the same copy.
PACKAGE_ROOT = Path(__file__).resolve().parents[3]


class RunProcessDiedError(RuntimeError):
    """The run process died under a run (killed or crashed): the run has no row."""


class RunProcess:
    """A child process that simulates runs of a sweep one after the other (see the module docstring).

    Several threads may give it runs at once: their requests queue in its input, it answers them
    in order, and each thread gets its own answer.
    """

    def __init__(self) -> None:
        lifeline, self._lifeline = os.pipe()
        path = os.environ.get("PYTHONPATH")
        environment = {**os.environ, "PYTHONPATH": os.pathsep.join([str(PACKAGE_ROOT), *([path] if path else [])])}
        try:
            self._process = subprocess.Popen(
                [sys.executable, "-m", "roverarm_drake.apps.study.child", str(lifeline)],
                stdin=subprocess.PIPE,
                stdout=subprocess.PIPE,
                pass_fds=(lifeline,),
                env=environment,
            )
        except BaseException:
            os.close(self._lifeline)
            raise
        finally:
            os.close(lifeline)
        self._send_lock = threading.Lock()
        self._state = threading.Condition()
        self._sent = self._read = 0
        self._answers: dict[int, tuple[dict[str, object], int]] = {}
        self._reading = False
        self._dead = False
        self._retired = False

    @property
    def pid(self) -> int:
        """The child's process id."""
        return self._process.pid

    @property
    def queued(self) -> int:
        """Runs given to it (written into its input) and not answered yet."""
        with self._state:
            return self._sent - self._read

    @property
    def usable(self) -> bool:
        """Takes new runs: neither dead nor retired."""
        return not (self._dead or self._retired)

    def run(self, spec: object, sample: int, variant: str) -> tuple[dict[str, object], int]:
        """Simulate one run in the child: its row and the child's resident memory after it (bytes).

        Raises:
            RunProcessDiedError: the child died before it answered (it is closed then), or was closed.
        """
        with self._send_lock:
            if not self.usable:
                raise RunProcessDiedError(f"the run process {self.pid} is closed")
            try:
                pickle.dump((spec, sample, variant), self._process.stdin, protocol=pickle.HIGHEST_PROTOCOL)
                self._process.stdin.flush()
            except (OSError, ValueError):
                self._dead = True
            ticket = self._sent
            self._sent += 1
        answer = self._answer(ticket)
        if answer is None:
            self.close()
            raise RunProcessDiedError(
                f"the run process {self.pid} died under run ({sample}, {variant!r}) with exit status "
                f"{self._process.returncode}"
            )
        return answer

    def _answer(self, ticket: int) -> tuple[dict[str, object], int] | None:
        """The answer to request ``ticket`` (None if the child died first); one thread at a time reads."""
        with self._state:
            while ticket not in self._answers:
                if self._dead:
                    return None
                if self._reading:
                    self._state.wait()
                    continue
                self._reading = True
                self._state.release()
                try:
                    answer = pickle.load(self._process.stdout)
                except (OSError, EOFError, ValueError, pickle.UnpicklingError):
                    answer = None
                finally:
                    self._state.acquire()
                    self._reading = False
                if answer is None:
                    self._dead = True
                else:
                    self._answers[self._read] = answer
                    self._read += 1
                self._state.notify_all()
            answer = self._answers.pop(ticket)
            finished = self._retired and self._read == self._sent
        if finished:
            self.close()
        return answer

    def retire(self) -> bool:
        """Take no new runs, and close once the runs given to it are answered (it answers them first).

        Returns:
            True if this call retired it, False if it was retired or dead already.
        """
        with self._send_lock, self._state:
            if not self.usable:
                return False
            self._retired = True
            with contextlib.suppress(OSError):  # end of its input: it exits after the runs queued in it
                self._process.stdin.close()
            finished = self._read == self._sent
        if finished:
            self.close()
        return True

    def close(self) -> None:
        """End the child: end of its input, then a kill if it has not exited within :data:`CLOSE_TIMEOUT`."""
        self._retired = True
        for stream in (self._process.stdin, self._process.stdout):
            with contextlib.suppress(OSError):  # a broken pipe: the child is gone already
                stream.close()
        try:
            self._process.wait(timeout=CLOSE_TIMEOUT)
        except subprocess.TimeoutExpired:
            self._process.kill()
            self._process.wait()
        with self._send_lock:
            if self._lifeline >= 0:
                os.close(self._lifeline)
                self._lifeline = -1
        _live.discard(self)


#: This process's run process that takes new runs (None until the first run, or after it was retired).
_current: RunProcess | None = None
#: Every run process of this process not closed yet (the current one, and retired ones still answering).
_live: set[RunProcess] = set()
_registry_lock = threading.Lock()


def worker_run_process() -> RunProcess:
    """This process's run process, started at the first call and again after one is retired or dies."""
    global _current
    with _registry_lock:
        if _current is None or not _current.usable:
            _current = RunProcess()
            _live.add(_current)
        return _current


def retire_run_process() -> bool:
    """Retire this process's current run process (it answers the runs queued in it and closes): the
    next run starts a new one. True if there was one to retire."""
    with _registry_lock:
        process = _current
    return process is not None and process.retire()


def run_process_rss() -> list[int]:
    """Resident memory of the run processes of this process not closed yet (bytes)."""
    with _registry_lock:
        pids = [process.pid for process in _live]
    sizes = []
    for pid in pids:
        with contextlib.suppress(psutil.NoSuchProcess):  # it exited since
            sizes.append(psutil.Process(pid).memory_info().rss)
    return sizes


def run_in_child(spec: object, sample: int, variant: str, budget: float) -> tuple[dict[str, object], int, bool]:
    """One run in this process's run process: its row, the child's memory after it, and whether it was replaced.

    A child past ``budget`` bytes after the run is retired: it answers the runs already given to
    it and closes; the next run starts a new one. The flag is True for the run that retired it.

    Raises:
        RunProcessDiedError: the child died under the run (the next run starts a new one).
    """
    process = worker_run_process()
    row, rss = process.run(spec, sample, variant)
    return row, rss, rss > budget and process.retire()


def _exit_with_parent(lifeline: int) -> None:
    """Exit the process once the parent's end of ``lifeline`` closes (the read returns at end of file)."""
    while os.read(lifeline, 1):
        pass
    os._exit(1)


def main(lifeline: int) -> int:
    """The child: answer runs from stdin until its end, each with its row and this process's memory after it."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    threading.Thread(target=_exit_with_parent, args=(lifeline,), daemon=True, name="lifeline").start()
    answers = os.fdopen(os.dup(sys.stdout.fileno()), "wb")
    os.dup2(sys.stderr.fileno(), sys.stdout.fileno())
    requests = sys.stdin.buffer
    # Local import: the child imports Drake; the worker that starts it need not.
    from roverarm_drake.apps.study.runner import run_sample

    # Drake's INFO lines (a QP solver's status at a failed solve, many in a sweep whose QP runs stall)
    # would reach the sweep's terminal; the run's row holds how it failed. Set after pydrake's import,
    # which sets the level of its logger.
    logging.getLogger("drake").setLevel(logging.WARNING)

    me = psutil.Process()
    while True:
        try:
            spec, sample, variant = pickle.load(requests)
        except EOFError:
            return 0
        row = run_sample(spec, sample, variant)
        pickle.dump((row, me.memory_info().rss), answers, protocol=pickle.HIGHEST_PROTOCOL)
        answers.flush()


if __name__ == "__main__":
    sys.exit(main(int(sys.argv[1])))
