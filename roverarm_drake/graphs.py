"""Export a diagram's graph: Graphviz ``.dot`` always, ``.svg`` where ``dot`` is installed."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

from pydrake.systems.framework import Diagram


def graphviz_available() -> bool:
    """Whether the Graphviz ``dot`` program is on the PATH."""
    return shutil.which("dot") is not None


def export_diagram_graph(diagram: Diagram, stem: Path, max_depth: int = 1) -> list[Path]:
    """Write ``stem.dot`` and, with Graphviz, ``stem.svg``.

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
    dot_path.write_text(diagram.GetGraphvizString(max_depth=max_depth))
    written = [dot_path]
    if graphviz_available():
        svg_path = stem.with_suffix(".svg")
        subprocess.run(["dot", "-Tsvg", str(dot_path), "-o", str(svg_path)], check=True, capture_output=True)
        written.append(svg_path)
    return written
