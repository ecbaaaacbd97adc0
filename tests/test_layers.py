"""Layers point one way: every module's imports, read with ast, against the package's layering rules.

- The scenario schema imports no algorithm (control law, solvers, plan), no multibody code and
  no systems; it names the tagged task and drive models of its YAML and builds the robot model
  (model, tasks, drives, with the kinematics, limits and motion types they build on).
- The robot model and the algorithms (model, kinematics, tasks, control law, solvers, limits,
  motions) import no schema, no plan and no systems.
- LeafSystems import no schema and no plan.
- The planning step imports the schema and the algorithms, never the systems or the builders.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "roverarm_drake"

SCHEMA = {"scenario", "multibody_config", "safe_yaml"}
ALGORITHMS = {"model", "kinematics", "drives", "tasks", "control", "control_qp", "solvers", "limits", "motion"}
#: What the application layers above the plan are made of.
ASSEMBLY = {"builders", "simulation", "results", "cli", "plotting", "bench", "sweep", "reproduction", "comparison"}


def _module_name(path: Path) -> str:
    relative = path.relative_to(PACKAGE).with_suffix("")
    parts = [p for p in relative.parts if p != "__init__"]
    return ".".join(parts)


def package_imports(path: Path) -> set[str]:
    """The package modules ``path`` imports (anywhere in the file: top level, functions, TYPE_CHECKING)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("roverarm_drake"):
            base = node.module.removeprefix("roverarm_drake").lstrip(".")
            for alias in node.names:
                candidate = f"{base}.{alias.name}" if base else alias.name
                found.add(candidate if (PACKAGE / (candidate.replace(".", "/") + ".py")).exists() else base)
        elif isinstance(node, ast.Import):
            found.update(a.name.removeprefix("roverarm_drake.") for a in node.names if a.name.startswith("roverarm_"))
    return {name for name in found if name}


MODULES = {_module_name(path): package_imports(path) for path in sorted(PACKAGE.rglob("*.py"))}


def _in(name: str, group: set[str]) -> bool:
    return name in group or any(name.startswith(f"{g}.") for g in group)


def _forbidden(importer: str) -> set[str]:
    if importer in SCHEMA:
        return {
            *ALGORITHMS - {"model", "kinematics", "drives", "tasks", "motion", "limits"},
            "plan",
            "systems",
            "multibody",
            *ASSEMBLY,
        }
    if importer in ALGORITHMS:
        return {*SCHEMA, "plan", "systems", "multibody", *ASSEMBLY}
    if importer.startswith("systems"):
        return {*SCHEMA, "plan", "multibody", *ASSEMBLY}
    if importer == "plan":
        return {"systems", "multibody", *ASSEMBLY}
    return {"cli"} if importer not in ("cli", "__main__") else set()


def test_the_import_reader_sees_the_imports_that_exist():
    # Not vacuous: the reader finds imports the package is known to make.
    assert {"plan", "systems.configuration_controller"} <= MODULES["builders"]
    assert "model.robot" in MODULES["control"] and "model.drives" in MODULES["scenario"]
    assert "scenario" in MODULES["plan"]
    assert "control" in MODULES["plan"]


@pytest.mark.parametrize("importer", sorted(MODULES))
def test_imports_point_one_way(importer):
    forbidden = _forbidden(importer)
    wrong = sorted(name for name in MODULES[importer] if _in(name, forbidden))
    assert not wrong, f"{importer} imports {wrong}, against the layering"
