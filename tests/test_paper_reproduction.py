"""The paper's simulation (section 3), reproduced: the numbers the README's table states."""

from __future__ import annotations

import copy
import dataclasses

import numpy as np
import pytest
from numpy.testing import assert_allclose

from roverarm_drake.run.results import distance_from_segment, summarize
from roverarm_drake.run.simulation import simulate
from roverarm_drake.testing import assert_nonholonomic, assert_reaches

TARGET = np.array([0.6518, 0.45])
MM = 1e-3


def test_rk3_reaches_the_target_on_the_straight_line(paper_rk3):
    """Issue requirement: within 0.01 mm of (65.18, 45) cm at tau, within 0.01 mm of the line,
    phi and psi within 0.001 deg of 30 and 90 deg (integrator accuracy 1e-6)."""
    assert paper_rk3.success, paper_rk3.failure_reason
    task = paper_rk3.motion_end_task
    assert np.linalg.norm(task[:2] - TARGET) < 0.01 * MM
    assert abs(np.degrees(task[2]) - 30.0) < 1e-3
    assert abs(np.degrees(task[3]) - 90.0) < 1e-3
    ee = paper_rk3.signals["end_effector_position"]
    start = ee[0]
    assert np.max(distance_from_segment(ee, start, TARGET)) < 0.01 * MM
    # After tau the desired rate is zero and K only shrinks the errors further.
    assert_reaches(paper_rk3, tolerance=0.01 * MM)


@pytest.mark.parametrize("run", ["paper_rk3", "paper_euler"])
def test_nonholonomic_constraint_holds_throughout(run, request):
    result = request.getfixturevalue(run)
    # Square J solved directly: the residual is round-off; the plant obeys eq. 8 exactly.
    assert_nonholonomic(result, tolerance=1e-14)


def test_the_target_is_not_reachable_without_rover_motion(paper_rk3):
    """The paper: the target is not attainable by the arm alone (reach 20 cm from P)."""
    q = paper_rk3.signals["configuration"]
    assert np.linalg.norm(q[0, :2] - TARGET) > 0.2
    assert np.linalg.norm(q[-1, :2] - q[0, :2]) > 0.25


def test_euler_error_is_first_order_in_the_step(paper_euler):
    """The paper's explicit Euler: halving Delta t halves the end-effector error at tau."""
    scenario = paper_euler.scenario
    config = copy.copy(scenario.simulator_config)
    config.max_step_size = 0.005
    half_step = simulate(dataclasses.replace(scenario, simulator_config=config), name="paper_euler_half")
    error = np.linalg.norm(paper_euler.motion_end_task[:2] - TARGET)
    error_half = np.linalg.norm(half_step.motion_end_task[:2] - TARGET)
    assert 0.4 < error_half / error < 0.6, (error, error_half)
    # Drift correction K = 0.1 on the end-effector rows: after tau the error decays like exp(-0.1 t).
    error_end = np.linalg.norm(paper_euler.final_task[:2] - TARGET)
    assert_allclose(error_end / error, np.exp(-0.1 * 2.0), rtol=0.02)


def test_logged_samples_are_one_per_log_period_from_zero(paper_rk3):
    assert_allclose(paper_rk3.times, np.arange(301) * 0.01, atol=1e-12)


def test_summary_reports_the_same_numbers(paper_rk3):
    summary = summarize(paper_rk3)
    assert summary["success"] is True and summary["failure_reason"] is None
    assert_allclose(
        summary["at_motion_end"]["end_effector_error"], np.linalg.norm(paper_rk3.motion_end_task[:2] - TARGET)
    )
    assert summary["num_samples"] == 301
