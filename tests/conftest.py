"""Shared fixtures: the shipped scenarios and the paper runs (simulated once per session).

The runs come from the package's own pytest plugin, :mod:`roverarm_drake.testing`
(its ``simulate_scenario`` fixture). An installed package registers the plugin through
its ``pytest11`` entry point; from a checkout that is not installed, it is registered here.
"""

from __future__ import annotations

import re
import shutil
import sys
from pathlib import Path

import pytest

from roverarm_drake import testing as roverarm_testing
from roverarm_drake.model.multibody_arm import installed_packages
from roverarm_drake.run.simulation import SimulationResult
from roverarm_drake.scenario.schema import Scenario, load_scenario

REPO = Path(__file__).resolve().parents[1]
SCENARIOS = REPO / "sims" / "scenarios"


def environment_command(name: str) -> str | None:
    """The path of the console script ``name`` of the environment running the tests (beside its Python, which
    need not be on ``PATH``: ``venv/bin/python -m pytest``), else the one on ``PATH``, else None."""
    beside = Path(sys.executable).parent / name
    return str(beside) if beside.is_file() else shutil.which(name)


def missing_model_packages(path: Path) -> list[str]:
    """The ``package://`` model packages that the scenario file at ``path`` names and no installed
    distribution provides (``example-robot-data``: the ``robots`` extra)."""
    named = set(re.findall(r"package://([^/\s'\"]+)/", path.read_text()))
    return sorted(named - set(installed_packages()))


def shipped_scenarios(kind: str | None = None) -> list:
    """Every shipped scenario's name as a pytest parameter; one that needs a model package that is not
    installed is skipped, saying which (``.ci/run`` installs the ``robots`` extra, so CI runs them all)."""
    params = []
    for path in sorted(SCENARIOS.glob("*.yaml")):
        missing = missing_model_packages(path)
        marks = [pytest.mark.skip(reason=f"needs {', '.join(missing)} (pip install '.[robots]')")] if missing else []
        params.append(pytest.param(path.stem, marks=marks, id=path.stem))
    return params


def pytest_configure(config: pytest.Config) -> None:
    # Registered already by the entry point or by -p roverarm_drake.testing: the same module object.
    if not config.pluginmanager.is_registered(roverarm_testing):
        config.pluginmanager.register(roverarm_testing, "roverarm_drake")


@pytest.fixture(scope="session")
def paper() -> Scenario:
    return load_scenario("paper")


@pytest.fixture(scope="session")
def paper_yaml() -> str:
    return (SCENARIOS / "paper.yaml").read_text()


@pytest.fixture(scope="session")
def paper_rk3(simulate_scenario) -> SimulationResult:
    return simulate_scenario("paper")


@pytest.fixture(scope="session")
def paper_euler(simulate_scenario) -> SimulationResult:
    return simulate_scenario("paper_euler")


def assert_one_line_error(completed, field: str) -> None:
    """A refused CLI run: exit status 2, no traceback, one line on stderr naming ``field``."""
    assert completed.returncode == 2, completed.stderr
    assert "Traceback" not in completed.stderr
    lines = completed.stderr.strip().splitlines()
    assert len(lines) == 1 and field in lines[0], completed.stderr
