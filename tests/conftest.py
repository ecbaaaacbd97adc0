"""Shared fixtures: the shipped scenarios and the paper runs (simulated once per session)."""

from __future__ import annotations

from pathlib import Path

import pytest

from roverarm_drake.scenario import Scenario, load_scenario
from roverarm_drake.simulation import SimulationResult, simulate

REPO = Path(__file__).resolve().parents[1]
SCENARIOS = REPO / "sims" / "scenarios"


@pytest.fixture(scope="session")
def paper() -> Scenario:
    return load_scenario("paper")


@pytest.fixture(scope="session")
def paper_yaml() -> str:
    return (SCENARIOS / "paper.yaml").read_text()


@pytest.fixture(scope="session")
def paper_rk3(paper) -> SimulationResult:
    return simulate(paper, name="paper")


@pytest.fixture(scope="session")
def paper_euler() -> SimulationResult:
    return simulate(load_scenario("paper_euler"), name="paper_euler")


def assert_one_line_error(completed, field: str) -> None:
    """A refused CLI run: exit status 2, no traceback, one line on stderr naming ``field``."""
    assert completed.returncode == 2, completed.stderr
    assert "Traceback" not in completed.stderr
    lines = completed.stderr.strip().splitlines()
    assert len(lines) == 1 and field in lines[0], completed.stderr
