"""The run process: a child process of a Dask worker that simulates the worker's runs.

A run is Python code that the simulator calls back between C++ steps. On a Dask
worker's task thread it shares the interpreter lock with the worker's event loop
(heartbeats, the scheduler's messages, the memory monitor), and every wake-up of
the loop takes the lock from the run. So a worker hands each run to a child
process of its own (``python -m roverarm_drake.study.child``), one per task
thread, created at the first run and kept: it imports the package once, has no
event loop, and simulates the runs one after the other, while the worker's task
thread waits on a pipe with the lock released.

The child holds the diagrams, so it is the child whose memory grows where a
pydrake never frees a Diagram that holds a Python LeafSystem (Drake issue 22515,
pydrake up to 1.52): a child whose resident memory passes the budget after a
run is closed once it has answered, and the next run starts a new one. No
worker is restarted for it, and no run is killed.

Lifetime: the child ends with its worker, however the worker ends (closed,
killed, its cluster stopped by Ctrl-C): it holds the read end of a pipe whose
only write end is in the worker, and a thread of the child exits the process
when the kernel closes that end. The child ignores SIGINT (Ctrl-C in a
terminal reaches the whole process group); its worker decides. A child that
dies under a run (killed, crashed) raises :class:`RunProcessDiedError` in the
worker: the run has no row.

Protocol: one pickle ``(spec, sample, variant)`` on the child's stdin per run,
one pickle ``(row, resident memory in bytes)`` back on what was its stdout; the
child's own stdout goes to its stderr, so nothing printed can corrupt the
stream.
"""

from __future__ import annotations

import contextlib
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
PACKAGE_ROOT = Path(__file__).resolve().parents[2]


class RunProcessDiedError(RuntimeError):
    """The run process died under a run (killed or crashed): the run has no row."""


class RunProcess:
    """A child process that simulates runs of a sweep, one at a time (see the module docstring)."""

    def __init__(self) -> None:
        lifeline, self._lifeline = os.pipe()
        path = os.environ.get("PYTHONPATH")
        environment = {**os.environ, "PYTHONPATH": os.pathsep.join([str(PACKAGE_ROOT), *([path] if path else [])])}
        try:
            self._process = subprocess.Popen(
                [sys.executable, "-m", "roverarm_drake.study.child", str(lifeline)],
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

    @property
    def pid(self) -> int:
        """The child's process id."""
        return self._process.pid

    def run(self, spec: object, sample: int, variant: str) -> tuple[dict[str, object], int]:
        """Simulate one run in the child: its row and the child's resident memory after it (bytes).

        Raises:
            RunProcessDiedError: the child died before it answered (it is closed then), or was closed.
        """
        if self._lifeline < 0:
            raise RunProcessDiedError(f"the run process {self.pid} is closed")
        try:
            pickle.dump((spec, sample, variant), self._process.stdin, protocol=pickle.HIGHEST_PROTOCOL)
            self._process.stdin.flush()
            return pickle.load(self._process.stdout)
        except (OSError, EOFError, pickle.UnpicklingError):
            self.close()
            raise RunProcessDiedError(
                f"the run process {self.pid} died under run ({sample}, {variant!r}) with exit status "
                f"{self._process.returncode}"
            ) from None

    def close(self) -> None:
        """End the child: end of its input, then a kill if it has not exited within :data:`CLOSE_TIMEOUT`."""
        for stream in (self._process.stdin, self._process.stdout):
            with contextlib.suppress(OSError):  # a broken pipe: the child is gone already
                stream.close()
        try:
            self._process.wait(timeout=CLOSE_TIMEOUT)
        except subprocess.TimeoutExpired:
            self._process.kill()
            self._process.wait()
        if self._lifeline >= 0:
            os.close(self._lifeline)
            self._lifeline = -1


_processes: dict[threading.Thread, RunProcess] = {}
_processes_lock = threading.Lock()


def thread_run_process() -> RunProcess:
    """The run process of the calling thread, started at its first call; those of finished threads are closed."""
    me = threading.current_thread()
    with _processes_lock:
        gone = [thread for thread in _processes if not thread.is_alive()]
        for thread in gone:
            _processes.pop(thread).close()
        if me not in _processes:
            _processes[me] = RunProcess()
        return _processes[me]


def close_thread_run_process() -> None:
    """Close the calling thread's run process, if it has one; its next run starts a new one."""
    with _processes_lock:
        process = _processes.pop(threading.current_thread(), None)
    if process is not None:
        process.close()


def run_process_rss() -> list[int]:
    """Resident memory of the live run processes of this process (bytes), one per thread that has one."""
    with _processes_lock:
        pids = [process.pid for process in _processes.values()]
    sizes = []
    for pid in pids:
        with contextlib.suppress(psutil.NoSuchProcess):  # it died since: its thread replaces it at its next run
            sizes.append(psutil.Process(pid).memory_info().rss)
    return sizes


def run_in_child(spec: object, sample: int, variant: str, budget: float) -> tuple[dict[str, object], int, bool]:
    """One run in the calling thread's run process: its row, the child's memory after it, and whether it was replaced.

    A child past ``budget`` bytes after the run is closed (its successor starts at the next run).

    Raises:
        RunProcessDiedError: the child died under the run (it is replaced at the next run).
    """
    process = thread_run_process()
    try:
        row, rss = process.run(spec, sample, variant)
    except RunProcessDiedError:
        close_thread_run_process()
        raise
    replaced = rss > budget
    if replaced:
        close_thread_run_process()
    return row, rss, replaced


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
    from roverarm_drake.study.runner import run_sample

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
