"""``python -m roverarm_drake`` and the ``roverarm-drake`` script: the command line.

SIGINT and SIGTERM are caught from the first line on: while Drake, NumPy and the
command line are imported (about a second, before anything is written), a signal
ends the process at once with one line and exit status 130. The commands then
install their own handlers (:mod:`roverarm_drake.run.run_control`), which stop a run and
write what it computed.
"""

import os
import signal
import sys


def _stop_at_once(number: int, frame: object) -> None:
    os.write(2, f"roverarm-drake: interrupted by {signal.Signals(number).name}\n".encode())
    os._exit(130)  # the status of roverarm_drake.run.run_control.INTERRUPTED_EXIT_STATUS, before it is imported


def main() -> int:
    """Run the command line with the start-up's signal handlers; returns the exit status."""
    for number in (signal.SIGINT, signal.SIGTERM):
        signal.signal(number, _stop_at_once)
    from roverarm_drake.apps.cli import main as run_command_line

    return run_command_line()


if __name__ == "__main__":
    sys.exit(main())
