"""Layers point one way: every module's imports, read with ast, against the package's layering rules.

The package's folders are its layers, lowest first:

- ``model``: the robot model (layout, drives, arms), its kinematics, tasks and limits; imports no
  other layer.
- ``control``: the control law, the QP, the solvers, eq. 30 and the loop's linearization; imports
  the model only.
- ``scenario``: the schema of scenario files; names the tagged task and drive models of its YAML
  and builds the robot model (``model``, and the time scalings of ``control.motion``); imports no
  control law, no systems, no multibody code.
- ``systems``: the LeafSystems; import the model and the control law, never the schema or the plan.
- ``run``: the planning step (``run.plan``: schema and control law in, plain objects out; never the
  systems or the builders), then the builders, the simulation, the results and the figures.
- ``multibody``: the physical rover and its block.
- ``apps``: the command line, the benchmark and the studies, on top of everything.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "roverarm_drake"

#: Each layer and the layers it must not import.
FORBIDDEN = {
    "model": {"control", "scenario", "systems", "run", "multibody", "apps"},
    "control": {"scenario", "systems", "run", "multibody", "apps"},
    "scenario": {"control", "systems", "run", "multibody", "apps"},
    "systems": {"scenario", "run", "multibody", "apps"},
    "run": {"apps"},
    "multibody": {"apps"},
}
#: What a layer may import although its layer's rule forbids the rest of that layer.
ALLOWED = {"scenario": {"control.motion"}}
#: The planning step sits between the schema and the systems.
PLAN_FORBIDDEN = {"systems", "multibody", "run.builders", "run.simulation", "apps"}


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
                module = PACKAGE / candidate.replace(".", "/")
                found.add(candidate if module.with_suffix(".py").exists() or module.is_dir() else base)
        elif isinstance(node, ast.Import):
            found.update(a.name.removeprefix("roverarm_drake.") for a in node.names if a.name.startswith("roverarm_"))
    return {name for name in found if name}


MODULES = {_module_name(path): package_imports(path) for path in sorted(PACKAGE.rglob("*.py"))}


def _in(name: str, group: set[str]) -> bool:
    return name in group or any(name.startswith(f"{g}.") for g in group)


def _wrong_imports(importer: str) -> list[str]:
    layer = importer.split(".")[0]
    if importer == "run.plan":
        forbidden, allowed = PLAN_FORBIDDEN, set()
    else:
        forbidden, allowed = FORBIDDEN.get(layer, {"apps.cli"}), ALLOWED.get(layer, set())
    if layer == "apps" or importer == "__main__":
        return []
    return sorted(name for name in MODULES[importer] if _in(name, forbidden) and not _in(name, allowed))


def test_the_import_reader_sees_the_imports_that_exist():
    # Not vacuous: the reader finds imports the package is known to make.
    assert {"run.plan", "systems.configuration_controller"} <= MODULES["run.builders"]
    assert "scenario.schema" in MODULES["run.plan"] and "control.law" in MODULES["run.plan"]
    assert "model.robot" in MODULES["control.law"] and "model.drives" in MODULES["scenario.schema"]


def test_every_module_lives_in_a_layer():
    top = {name for name in MODULES if "." not in name}
    assert top <= {"", "__main__", "testing", *FORBIDDEN, "apps"}, sorted(top)


@pytest.mark.parametrize("importer", sorted(name for name in MODULES if name))
def test_imports_point_one_way(importer):
    wrong = _wrong_imports(importer)
    assert not wrong, f"{importer} imports {wrong}, against the layering"
