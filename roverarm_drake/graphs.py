"""Export a diagram's graph: Graphviz ``.dot`` always, ``.svg`` where ``dot`` is installed."""

from __future__ import annotations

import shutil
import subprocess
from collections.abc import Callable
from pathlib import Path

from pydrake.systems.framework import Diagram

from roverarm_drake.output_set import replace_atomically, write_text_atomically
from roverarm_drake.safe_yaml import one_line


def graphviz_available() -> bool:
    """Whether the Graphviz ``dot`` program is on the PATH."""
    return shutil.which("dot") is not None


#: Longest wait for Graphviz (s).
DOT_TIMEOUT = 60.0


def export_diagram_graph(
    diagram: Diagram, stem: Path, max_depth: int = 1, on_error: Callable[[str], object] | None = None
) -> list[Path]:
    """Write ``stem.dot`` and, with Graphviz, ``stem.svg``.

    A ``dot`` that fails (exit status, crash, timeout, not executable) costs only the
    ``.svg``: no partial ``.svg`` is left, and ``on_error`` gets one line saying why.

    Args:
        diagram: the diagram to draw.
        stem: path without suffix.
        max_depth: how many levels of nested diagrams to expand.
        on_error: called with a one-line message when ``dot`` fails; ignored when None.

    Returns:
        The files written (the ``.svg`` is missing when Graphviz is not installed or failed).

    Raises:
        OSError: the ``.dot`` file cannot be written.
    """
    stem = Path(stem)
    dot_path = stem.with_suffix(".dot")
    write_text_atomically(dot_path, diagram.GetGraphvizString(max_depth=max_depth))
    written = [dot_path]
    if not graphviz_available():
        return written
    svg_path = stem.with_suffix(".svg")
    try:
        completed = subprocess.run(
            ["dot", "-Tsvg", str(dot_path)], capture_output=True, timeout=DOT_TIMEOUT, check=False
        )
    except (OSError, subprocess.SubprocessError) as error:
        (on_error or _ignore)(f"Graphviz 'dot' failed ({one_line(error)}): wrote {dot_path.name} without .svg")
        return written
    if completed.returncode != 0 or not completed.stdout:
        detail = one_line(completed.stderr.decode(errors="replace")) or f"exit status {completed.returncode}"
        (on_error or _ignore)(f"Graphviz 'dot' failed ({detail}): wrote {dot_path.name} without .svg")
        return written
    replace_atomically(svg_path, lambda stream: stream.write(completed.stdout), binary=True)
    written.append(svg_path)
    return written


def _ignore(message: str) -> None:
    """The default ``on_error``: nothing."""
