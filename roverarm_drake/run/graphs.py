"""Export a diagram's graph: Graphviz ``.dot`` always, ``.svg`` where ``dot`` is installed.

``Diagram.GetGraphvizString`` names each node after its system's id, a process-wide
counter, and lists the connections in the order of a map keyed by memory addresses,
so two runs of the same code give different text. :func:`deterministic_graphviz`
renumbers the ids by order of appearance and sorts each block of edges, so the same
diagram always gives the same ``.dot`` file.
"""

from __future__ import annotations

import importlib.metadata
import re
import shutil
import subprocess
from collections.abc import Callable
from pathlib import Path

from pydrake.systems.framework import Diagram

from roverarm_drake.run.output_set import replace_atomically, write_text_atomically
from roverarm_drake.scenario.safe_yaml import one_line

#: Lines that hold graph structure (as opposed to the HTML of the node labels).
_STRUCTURE = re.compile(r"^(digraph |subgraph |s\d)")
#: A system id inside a structural line: ``_17``, ``s3``, ``s17in``, ``cluster17diagram``, ``clusters17out``.
_SYSTEM_ID = re.compile(
    r"(?<![A-Za-z0-9_])(_|s|cluster|clusters)(\d+)(?=(?:in|out|diagram|subsystems)?(?![A-Za-z0-9_]))"
)


def _natural_key(line: str) -> list[int | str]:
    """Sort key that orders the numbers inside ``line`` numerically (``s2`` before ``s10``)."""
    return [int(part) if part.isdigit() else part for part in re.split(r"(\d+)", line)]


def deterministic_graphviz(text: str) -> str:
    """The same graph with system ids numbered 0, 1, ... by first appearance and each run of edges sorted.

    Args:
        text: Graphviz text from ``Diagram.GetGraphvizString``.

    Returns:
        Graphviz text that depends only on the diagram, not on the process that built it.
    """
    numbers: dict[str, str] = {}

    def renumber(match: re.Match) -> str:
        return match.group(1) + numbers.setdefault(match.group(2), str(len(numbers)))

    lines = [_SYSTEM_ID.sub(renumber, line) if _STRUCTURE.match(line) else line for line in text.splitlines()]
    result: list[str] = []
    edges: list[str] = []
    for line in lines:
        if " -> " in line and _STRUCTURE.match(line):
            edges.append(line)
            continue
        result += sorted(edges, key=_natural_key)
        edges = []
        result.append(line)
    result += sorted(edges, key=_natural_key)
    return "\n".join(result) + "\n"


def drake_version() -> str:
    """The installed Drake's version, as its package metadata gives it ("unknown" without metadata)."""
    try:
        return importlib.metadata.version("drake")
    except importlib.metadata.PackageNotFoundError:
        return "unknown"


#: The first line of every ``.dot`` file: which Drake drew it (its MultibodyPlant ports change between releases).
DRAWN_BY = "// drawn by Drake {version}"


def graphviz_available() -> bool:
    """Whether the Graphviz ``dot`` program is on the PATH."""
    return shutil.which("dot") is not None


#: What a command says (once) when Graphviz is missing.
GRAPHVIZ_MISSING = (
    "Graphviz 'dot' is not installed: wrote the .dot graphs without .svg "
    "(for them: apt-get install graphviz, or graphviz from your package manager)"
)

#: Longest wait for Graphviz (s).
DOT_TIMEOUT = 60.0


def export_diagram_graph(
    diagram: Diagram, stem: Path, max_depth: int = 1, on_error: Callable[[str], object] | None = None
) -> list[Path]:
    """Write ``stem.dot`` (deterministic text, after a comment line naming the Drake version) and,
    with Graphviz, ``stem.svg``.

    A missing ``dot``, or one that fails (exit status, crash, timeout, not executable), costs
    only the ``.svg``: no partial ``.svg`` is left, and ``on_error`` gets one line saying why
    (:data:`GRAPHVIZ_MISSING` when it is not installed: the same line for every graph).

    Args:
        diagram: the diagram to draw.
        stem: path without suffix.
        max_depth: how many levels of nested diagrams to expand.
        on_error: called with a one-line message when ``dot`` is missing or fails; ignored when None.

    Returns:
        The files written (the ``.svg`` is missing when Graphviz is not installed or failed).

    Raises:
        OSError: the ``.dot`` file cannot be written.
    """
    stem = Path(stem)
    dot_path = stem.with_suffix(".dot")
    text = deterministic_graphviz(diagram.GetGraphvizString(max_depth=max_depth))
    write_text_atomically(dot_path, DRAWN_BY.format(version=drake_version()) + "\n" + text)
    written = [dot_path]
    if not graphviz_available():
        (on_error or _ignore)(GRAPHVIZ_MISSING)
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
