"""What a long run watches besides its own state: a stop request (SIGINT, SIGTERM) and progress.

:class:`RunControl` holds the stop flag that a signal handler raises and that the
simulation's monitor reads at every step, and writes a progress line to stderr
(simulated time, real-time factor, time to go) once a run has taken
``progress_after`` wall-clock seconds. :func:`stop_on_signals` installs the
handlers for the time of a ``with`` block and puts the previous ones back.
"""

from __future__ import annotations

import os
import signal
import sys
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from typing import TextIO

#: Exit status of a run stopped by SIGINT or SIGTERM (128 + SIGINT, as shells report Ctrl-C).
INTERRUPTED_EXIT_STATUS = 130
#: Signals that stop a run.
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)


class Interrupted(BaseException):
    """Raised by the handlers of :func:`stop_on_signals` with ``raise_at_once``: stop Python code now."""


class RunControl:
    """A stop flag and a progress report for one or more runs.

    Args:
        progress_after: wall-clock seconds after which a run reports its progress (None: never).
        progress_every: wall-clock seconds between two progress lines.
        stream: where progress goes (standard error when None).
    """

    def __init__(
        self, progress_after: float | None = 5.0, progress_every: float = 5.0, stream: TextIO | None = None
    ) -> None:
        self.progress_after = progress_after
        self.progress_every = progress_every
        self.stream = stream
        self.stop_reason: str | None = None
        self._start = 0.0
        self._start_time = 0.0
        self._end_time = 0.0
        self._next_report = float("inf")

    @property
    def stop_requested(self) -> bool:
        """Whether a stop was requested."""
        return self.stop_reason is not None

    def request_stop(self, reason: str) -> None:
        """Ask the running simulation to stop at its next step (the first reason is kept)."""
        if self.stop_reason is None:
            self.stop_reason = reason

    def start(self, start_time: float, end_time: float) -> None:
        """A run from ``start_time`` to ``end_time`` (simulated s) begins now."""
        self._start = time.perf_counter()
        self._start_time, self._end_time = start_time, end_time
        self._next_report = self._start + self.progress_after if self.progress_after is not None else float("inf")

    def report(self, sim_time: float) -> None:
        """Called at every step: writes a progress line when one is due."""
        now = time.perf_counter()
        if now < self._next_report:
            return
        self._next_report = now + self.progress_every
        wall = now - self._start
        done = sim_time - self._start_time
        rate = done / wall if wall > 0 else 0.0
        to_go = f"about {(self._end_time - sim_time) / rate:.0f} s to go" if rate > 0 else "time to go not known yet"
        print(
            f"roverarm-drake: t = {sim_time:.3f} of {self._end_time:g} s simulated, {rate:.3g}x real time, {to_go}",
            file=self.stream or sys.stderr,
            flush=True,
        )


@contextmanager
def stop_on_signals(control: RunControl, raise_at_once: bool = False) -> Iterator[RunControl]:
    """Turn SIGINT and SIGTERM into a stop request on ``control`` inside the block.

    Args:
        control: receives ``request_stop("interrupted by SIGINT")`` (or SIGTERM).
        raise_at_once: also raise :class:`Interrupted` from the handler, to stop plain Python
            loops (a benchmark) rather than wait for a simulation's monitor.

    Outside the main thread (where Python cannot install handlers) the block runs unchanged;
    in a process forked inside the block (a worker of a parallel sweep) the handlers do nothing.
    """
    if threading.current_thread() is not threading.main_thread():
        yield control
        return

    owner = os.getpid()

    def handler(number: int, frame: object) -> None:
        if os.getpid() != owner:  # a forked worker (a parallel sweep): its parent decides
            return
        first = not control.stop_requested
        control.request_stop(f"interrupted by {signal.Signals(number).name}")
        if raise_at_once and first:
            raise Interrupted(control.stop_reason)

    previous = {number: signal.signal(number, handler) for number in STOP_SIGNALS}
    try:
        yield control
    finally:
        for number, old in previous.items():
            signal.signal(number, old)
