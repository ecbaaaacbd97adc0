"""Export a diagram's graph: Graphviz ``.dot`` always, ``.svg`` where ``dot`` is installed.

``Diagram.GetGraphvizString`` names each node after its system's id, a process-wide
counter, and lists the connections in the order of a map keyed by memory addresses,
so two runs of the same code give different text. :func:`deterministic_graphviz`
renumbers the ids by order of appearance and sorts each block of edges, so the same
diagram always gives the same ``.dot`` file.
"""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

from pydrake.systems.framework import Diagram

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


def graphviz_available() -> bool:
    """Whether the Graphviz ``dot`` program is on the PATH."""
    return shutil.which("dot") is not None


def export_diagram_graph(diagram: Diagram, stem: Path, max_depth: int = 1) -> list[Path]:
    """Write ``stem.dot`` (deterministic text) and, with Graphviz, ``stem.svg``.

    Args:
        diagram: the diagram to draw.
        stem: path without suffix.
        max_depth: how many levels of nested diagrams to expand.

    Returns:
        The files written (the ``.svg`` is missing when Graphviz is not installed).
    """
    stem = Path(stem)
    stem.parent.mkdir(parents=True, exist_ok=True)
    dot_path = stem.with_suffix(".dot")
    dot_path.write_text(deterministic_graphviz(diagram.GetGraphvizString(max_depth=max_depth)))
    written = [dot_path]
    if graphviz_available():
        svg_path = stem.with_suffix(".svg")
        subprocess.run(["dot", "-Tsvg", str(dot_path), "-o", str(svg_path)], check=True, capture_output=True)
        written.append(svg_path)
    return written
