"""Joint clamping (``limits.clamp_joints``): a joint that would cross its position or rate limit is held at its
bound and eq. 25 solved again for the rest; the step time scaling; the study's orientation errors."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from roverarm_drake.apps.study.metrics import judged_errors
from roverarm_drake.control.joint_clamping import clamp_at_joint_limits
from roverarm_drake.control.law import ConfigurationControlLaw
from roverarm_drake.control.motion import PhaseMotion
from roverarm_drake.model.arm import TIP_TASKS
from roverarm_drake.model.rotations import orientation_error
from roverarm_drake.run.plan import make_control_plan
from roverarm_drake.scenario.schema import LimitsConfig, ScenarioError, load_scenario
from roverarm_drake.testing import assert_within_limits, with_overrides


@pytest.fixture(scope="module")
def elbow_problem():
    """joint_limits.yaml's law at its start, the elbow 0.01 rad above its lower limit 2.0 rad."""
    scenario = load_scenario("joint_limits")
    plan = make_control_plan(scenario)
    law = ConfigurationControlLaw(plan.robot, plan.tasks)
    q = np.asarray(scenario.initial_configuration, float)
    q[law.layout.arm.start + 1] = 2.01
    target = np.asarray(plan.phase_motions[0].target, float)
    return law, plan, q, target


def test_a_joint_leaving_its_bound_is_clamped_and_the_rest_solved_again(elbow_problem):
    law, plan, q, target = elbow_problem
    weights, limits = plan.phase_weights[0], plan.limits
    rate = np.zeros(law.num_tasks)
    free = law.solve(q, target, rate, weights)
    arm = law.layout.arm
    lower, upper = limits.joint_rate_bounds(q[arm])
    elbow = arm.start + 1
    assert free.configuration_rate[elbow] < lower[1] - 0.1  # eq. 25 alone drives the elbow through its limit
    clamped = clamp_at_joint_limits(law, q, target, rate, weights, None, limits, free).configuration_rate
    # The elbow at its bound (0.01 rad over the 0.05 s horizon), every joint inside its bounds.
    assert clamped[elbow] == pytest.approx(lower[1], abs=1e-12)
    assert np.all(clamped[arm] >= lower - 1e-12) and np.all(clamped[arm] <= upper + 1e-12)
    # The others: the weighted least squares of eq. 25 with the elbow's column fixed (normal equations).
    system = law.active_system(q, target, rate, weights)
    others = np.ones(len(q), bool)
    others[elbow] = False
    reduced = system.jacobian[:, others]
    normal = reduced.T @ np.diag(system.task_weights) @ reduced + np.diag(weights.velocity[others])
    rhs = system.rhs - system.jacobian[:, elbow] * lower[1]
    expected = np.linalg.solve(normal, reduced.T @ np.diag(system.task_weights) @ rhs)
    np.testing.assert_allclose(clamped[others], expected, rtol=1e-9, atol=1e-12)


def _reduced_least_squares(law, q, target, rate, weights, held: dict[int, float]) -> np.ndarray:
    """Eq. 25's weighted least squares with the coordinates of ``held`` fixed at their values (normal equations)."""
    system = law.active_system(q, target, rate, weights)
    others = np.ones(len(q), bool)
    others[list(held)] = False
    reduced = system.jacobian[:, others]
    normal = reduced.T @ np.diag(system.task_weights) @ reduced + np.diag(weights.velocity[others])
    rhs = system.rhs - system.jacobian[:, list(held)] @ np.array(list(held.values()))
    return np.linalg.solve(normal, reduced.T @ np.diag(system.task_weights) @ rhs)


def test_a_joint_past_its_rate_limit_is_held_at_that_rate_and_the_rest_solved_again(elbow_problem):
    """Away from its position limits, the elbow's rate bound is its max_joint_rates: eq. 25 asks for more, the
    clamp holds it at that rate and gives the rest of the motion to the other coordinates."""
    law, plan, q, target = elbow_problem
    weights = plan.phase_weights[0]
    inside = q.copy()
    elbow = law.layout.arm.start + 1
    inside[elbow] = 2.5
    rate = np.zeros(law.num_tasks)
    free = law.solve(inside, target, rate, weights).configuration_rate
    cap = 0.5 * abs(free[elbow])
    assert cap > 1e-3  # eq. 25 moves the elbow here
    max_rates = np.full(law.layout.num_joints, 10.0 * np.max(np.abs(free)))
    max_rates[1] = cap
    limits = dataclasses.replace(plan.limits, max_joint_rates=max_rates)
    solution = law.solve(inside, target, rate, weights)
    clamped = clamp_at_joint_limits(law, inside, target, rate, weights, None, limits, solution).configuration_rate
    assert clamped[elbow] == pytest.approx(np.sign(free[elbow]) * cap, abs=1e-12)
    others = np.arange(len(q)) != elbow
    expected = _reduced_least_squares(law, inside, target, rate, weights, {elbow: clamped[elbow]})
    np.testing.assert_allclose(clamped[others], expected, rtol=1e-9, atol=1e-12)


def test_a_solution_inside_the_bounds_is_unchanged(elbow_problem):
    law, plan, q, target = elbow_problem
    inside = q.copy()
    inside[law.layout.arm.start + 1] = 2.5
    solution = law.solve(inside, target, np.zeros(law.num_tasks), plan.phase_weights[0])
    clamped = clamp_at_joint_limits(
        law, inside, target, np.zeros(law.num_tasks), plan.phase_weights[0], None, plan.limits, solution
    )
    assert clamped is solution


def test_clamping_lets_dls_trade_off_only_the_infeasible_task(simulate_scenario):
    """joint_limits.yaml with dls: scaling stops the whole motion at the elbow's limit; clamping holds the elbow
    there and the tip and the heading still reach their targets, as the QP does."""
    result = simulate_scenario("joint_limits", overrides={"controller.solver": "dls", "limits.clamp_joints": True})
    assert result.completed, result.stop_reason
    assert_within_limits(result, tolerance=1e-6)
    final = result.final_task - np.asarray(result.plan.phase_motions[0].target)
    assert np.max(np.abs(final[:2])) < 1e-5  # the tip
    assert abs(final[2]) < 1e-6  # the heading
    elbow = result.signals["configuration"][-1][result.plan.robot.layout.arm.start + 1]
    assert elbow == pytest.approx(2.0, abs=1e-5)  # held at its lower limit


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        ({"limits": LimitsConfig(clamp_joints=True)}, "limits.clamp_joints: there are no joint limits"),
        ({"limits.clamp_joints": True}, "limits.clamp_joints: applies to controller.solver: dls, not 'qp'"),
    ],
)
def test_clamping_without_position_limits_or_with_another_solver_is_refused(overrides, message):
    name = "paper" if "limits" in overrides else "joint_limits"
    with pytest.raises(ScenarioError, match=message):
        make_control_plan(with_overrides(load_scenario(name), overrides))


def test_the_step_time_scaling_is_the_target_from_the_start_with_no_feed_forward():
    start, target = np.array([0.0, 1.0]), np.array([2.0, -1.0])
    motion = PhaseMotion(0.0, 3.0, target, np.ones(2, bool), "step")
    for time in (0.0, 1.0, 3.0, 5.0):
        desired, rate = motion.at(start, time)
        np.testing.assert_array_equal(desired, target)
        np.testing.assert_array_equal(rate, np.zeros(2))
    coefficients = motion.polynomial_coefficients(start)
    np.testing.assert_array_equal(coefficients, target[:, np.newaxis])


def test_the_study_judges_a_pose_by_its_orientation_error_not_rotation_vector_differences():
    """Two rotation vectors of nearly a half turn about opposite axes are the same orientation give or take 0.02
    rad, but their entries differ by about 2 pi."""
    tip = TIP_TASKS["pose"]
    axis = np.array([0.0, 0.0, 1.0])
    target = np.concatenate([[1.0, 2.0, 0.5], (np.pi - 0.01) * axis, [0.3]])
    task = np.concatenate([[1.0, 2.0, 0.51], -(np.pi - 0.01) * axis, [0.2]])
    errors = judged_errors(tip, task, target)
    np.testing.assert_allclose(errors[:3], [0.0, 0.0, 0.01], atol=1e-15)
    np.testing.assert_allclose(errors[3:6], -orientation_error(target[3:6], task[3:6]), atol=1e-15)
    assert np.linalg.norm(errors[3:6]) == pytest.approx(0.02, abs=1e-12)
    assert errors[6] == pytest.approx(-0.1, abs=1e-15)
    rows = judged_errors(tip, np.array([task, target]), target)  # logged rows at once
    np.testing.assert_allclose(rows, [errors, np.zeros(7)], atol=1e-15)
    planar = judged_errors(TIP_TASKS["planar_position"], np.array([1.0, 2.0]), np.array([0.5, 2.5]))
    np.testing.assert_array_equal(planar, [0.5, -0.5])
