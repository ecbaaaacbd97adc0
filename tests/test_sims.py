"""The sims/ scripts, run as a user runs them (short settings), and the three-link arm's targets."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from roverarm_drake.run.simulation import simulate
from roverarm_drake.scenario.schema import load_scenario

from .conftest import REPO


def run_script(name: str, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, str(REPO / "sims" / name), *args], capture_output=True, text=True, timeout=300
    )


def test_reproduce_paper_prints_the_table(tmp_path):
    completed = run_script("reproduce_paper.py", "--out", str(tmp_path), "--no-figures")
    assert completed.returncode == 0, completed.stderr
    assert "| paper_euler |" in completed.stdout and "| paper |" in completed.stdout
    assert (tmp_path / "paper" / "trajectory.csv").exists()


def test_three_link_script_runs_briefly():
    completed = run_script("three_link_arm.py", "--duration", "0.3")
    assert completed.returncode == 0, completed.stderr
    assert "x_e (m)" in completed.stdout


@pytest.fixture(scope="module")
def three_link():
    return simulate(load_scenario(REPO / "sims" / "scenarios" / "three_link.yaml"), name="three_link")


def test_three_link_arm_reaches_its_targets(three_link):
    scenario = three_link.scenario
    target = np.array([*scenario.motion.end_effector_target, *scenario.motion.extra_task_target])
    assert three_link.success, three_link.failure_reason
    # RK3 at accuracy 1e-6, then 2 s of drift correction at K = 1/s.
    np.testing.assert_allclose(three_link.motion_end_task, target, atol=1e-5)
    np.testing.assert_allclose(three_link.final_task, target, atol=1e-6)
    assert np.max(np.abs(three_link.signals["nonholonomic_residual"])) < 1e-14


def test_multibody_live_script_runs_briefly():
    completed = run_script("multibody_live.py", "--duration", "0.2", "--realtime-rate", "0")
    assert completed.returncode == 0, completed.stderr
    assert "end-effector at x_e" in completed.stdout
