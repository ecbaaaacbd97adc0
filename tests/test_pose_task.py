"""The full-pose end-effector task: rotation vectors, the angular Jacobian rows, the orientation feedback, slerp."""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.autodiffutils import AutoDiffXd, ExtractGradient, ExtractValue, InitializeAutoDiff
from pydrake.common.eigen_geometry import AngleAxis
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.trajectories import PiecewiseQuaternionSlerp

from roverarm_drake.control.law import ConfigurationControlLaw
from roverarm_drake.control.motion import PhaseMotion
from roverarm_drake.model.arm import TIP_TASKS
from roverarm_drake.model.drives.ackermann import Ackermann
from roverarm_drake.model.multibody_arm import MultibodyArm, planar_arm_urdf
from roverarm_drake.model.robot import RoverArm
from roverarm_drake.model.rotations import orientation_error, rotation_matrix, rotation_vector

ROTATIONS = [RollPitchYaw(0.3, -0.2, 1.1), RollPitchYaw(2.9, 0.1, -0.4), RollPitchYaw(0.0, 0.0, 0.0)]


def _drake_rotation_vector(rotation: RotationMatrix) -> np.ndarray:
    angle_axis = rotation.ToAngleAxis()
    return angle_axis.angle() * angle_axis.axis()


@pytest.mark.parametrize("rpy", ROTATIONS)
def test_rotation_vectors_are_drakes_angle_axis(rpy):
    rotation = RotationMatrix(rpy)
    vector = rotation_vector(rotation.matrix())
    # Round-off of a 3 x 3 rotation's trace and skew part: 1e-15 rad.
    np.testing.assert_allclose(vector, _drake_rotation_vector(rotation), rtol=0, atol=1e-15)
    np.testing.assert_allclose(rotation_matrix(vector), rotation.matrix(), rtol=0, atol=1e-15)


@pytest.mark.parametrize("angle", [1e-9, np.pi - 1e-9, np.pi])
def test_rotation_vectors_near_zero_and_a_half_turn(angle):
    axis = np.array([0.48, -0.6, 0.64])
    rotation = AngleAxis(angle, axis).rotation()
    vector = rotation_vector(rotation)
    # Near a half turn the two signs of the axis are the same rotation: compare the rotations, and the angle.
    assert np.linalg.norm(vector) == pytest.approx(angle, abs=1e-8)
    np.testing.assert_allclose(rotation_matrix(vector), rotation, rtol=0, atol=1e-8)


def test_the_derivative_of_the_rotation_vector_is_finite_at_zero():
    vector = InitializeAutoDiff(np.zeros(3)).ravel()
    rotated = rotation_vector(rotation_matrix(vector))
    assert isinstance(rotated[0], AutoDiffXd)
    # log(exp(r)) = r: its derivative at r = 0 is the identity, exactly.
    np.testing.assert_array_equal(ExtractGradient(rotated), np.eye(3))


def test_the_orientation_error_is_the_world_frame_rotation_to_the_desired():
    actual, desired = RotationMatrix(ROTATIONS[0]), RotationMatrix(ROTATIONS[1])
    error = orientation_error(_drake_rotation_vector(desired), _drake_rotation_vector(actual))
    # exp(e) R = R_d: the error turns the actual orientation into the desired one, in the world frame.
    np.testing.assert_allclose(rotation_matrix(error) @ actual.matrix(), desired.matrix(), rtol=0, atol=1e-14)
    # Two rotation vectors of nearly the same orientation on either side of a half turn: a small error.
    axis = np.array([0.0, 0.0, 1.0])
    small = orientation_error((np.pi - 1e-3) * axis, -(np.pi - 1e-3) * axis)
    np.testing.assert_allclose(small, -2e-3 * axis, rtol=0, atol=1e-12)


@pytest.fixture(scope="module")
def posed_arm() -> MultibodyArm:
    """The planar URDF arm stood up and turned on the rover, with a pose task (its kinematics are all 3-D)."""
    mount = RigidTransform(RollPitchYaw(np.pi / 2, 0.3, -0.4), [0.05, -0.02, 0.3])
    text = planar_arm_urdf([0.1, 0.07, 0.12])
    return MultibodyArm.from_text(
        text, "urdf", "base", "tip", ["joint1", "joint2", "joint3"], mount=mount, tip_task="pose"
    )


def test_the_angular_rows_are_the_spatial_angular_velocity(posed_arm):
    layout = RoverArm(Ackermann(0.2), posed_arm).layout
    assert layout.num_end_effector == 6
    for q in np.random.default_rng(3).uniform(-np.pi, np.pi, size=(5, layout.num_configurations)):
        value, jacobian = posed_arm.tip_position_and_jacobian(q, layout)
        rotation = posed_arm.tip_orientation(q, layout)
        np.testing.assert_allclose(rotation_matrix(value[3:]), rotation, rtol=0, atol=1e-14)
        # d R / d q_i R^T = [omega_i]_x, from autodiff of the orientation.
        autodiff = posed_arm.tip_orientation(InitializeAutoDiff(q).ravel(), layout)
        values = ExtractValue(autodiff.ravel()).reshape(3, 3)
        derivatives = ExtractGradient(autodiff.ravel()).reshape(3, 3, -1)
        for i in range(layout.num_configurations):
            omega = derivatives[:, :, i] @ values.T
            np.testing.assert_allclose(
                [omega[2, 1], omega[0, 2], omega[1, 0]], jacobian[3:, i], rtol=0, atol=1e-14, err_msg=f"q[{i}]"
            )
        assert np.abs(jacobian[3:, layout.arm]).max() > 0.1  # not vacuous


def test_the_pose_feedback_uses_the_orientation_error_and_the_position_stays_as_it_was(posed_arm):
    robot = RoverArm(Ackermann(0.2), posed_arm)
    law = ConfigurationControlLaw(robot, [])
    q = np.array([0.1, -0.2, 0.4, 0.5, -0.3, 0.8])
    task = law.task_vector(q)
    desired = task.copy()
    desired[:3] += [0.01, -0.02, 0.03]
    turn = np.array([0.2, -0.1, 0.3])
    desired[3:] = rotation_vector(rotation_matrix(turn) @ rotation_matrix(task[3:]))
    gains = np.array([0.0, 2.0, 2.0, 2.0, 3.0, 3.0, 3.0])
    rhs = law.right_hand_side(q, desired, np.zeros(6), gains)
    np.testing.assert_allclose(rhs[1:4], 2.0 * (desired[:3] - task[:3]), rtol=0, atol=1e-16)
    # K log(R_d R^T): the turn that was put between them, not the difference of the rotation vectors.
    np.testing.assert_allclose(rhs[4:], 3.0 * turn, rtol=0, atol=1e-14)
    assert np.abs(3.0 * (desired[3:] - task[3:]) - rhs[4:]).max() > 1e-3  # not vacuous: the naive error differs
    # The any-scalar path feeds back the same error.
    weights = (np.full(6, 1e-3), np.ones(7), gains)
    rates = law.solve_any_scalar(q, desired, np.zeros(6), *weights)
    jacobian = law.jacobian(q)
    normal = jacobian.T @ jacobian + np.diag(weights[0])
    np.testing.assert_allclose(rates, np.linalg.solve(normal, jacobian.T @ rhs), rtol=1e-9, atol=0)


def test_the_pose_feedback_beside_extra_tasks_is_the_formula_entry_by_entry(posed_arm):
    from roverarm_drake.model.tasks import ElbowAngle, RoverHeading

    robot = RoverArm(Ackermann(0.2), posed_arm)
    law = ConfigurationControlLaw(robot, [RoverHeading(), ElbowAngle(joint=2)])
    q = np.array([0.1, -0.2, 0.4, 0.5, -0.3, 0.8])
    task = law.task_vector(q)
    desired = task + np.array([0.01, -0.02, 0.03, 0.2, -0.1, 0.3, 0.05, -0.04])
    desired_rate = np.linspace(-0.1, 0.2, 8)
    gains = np.array([0.0, *np.linspace(1.0, 4.5, 8)])
    rhs = law.right_hand_side(q, desired, desired_rate, gains)
    want = np.concatenate([[0.0], desired_rate + gains[1:] * (desired - task)])
    want[4:7] = desired_rate[3:6] + gains[4:7] * orientation_error(desired[3:6], task[3:6])
    np.testing.assert_array_equal(rhs, want)  # the same operations entry by entry: equal, not merely close


@pytest.mark.parametrize("time_scaling", ["linear", "quintic"])
def test_a_pose_motion_moves_its_orientation_by_slerp(time_scaling):
    start_rotation, end_rotation = RotationMatrix(ROTATIONS[0]), RotationMatrix(ROTATIONS[1])
    start = np.concatenate([[0.1, 0.2, 0.3], _drake_rotation_vector(start_rotation)])
    target = np.concatenate([[0.5, -0.1, 0.6], _drake_rotation_vector(end_rotation)])
    pose = TIP_TASKS["pose"]
    motion = PhaseMotion(0.5, 2.0, target, np.ones(6, bool), time_scaling, pose.orientation_entries)
    slerp = PiecewiseQuaternionSlerp([0.0, 1.0], [start_rotation, end_rotation])
    for time in (0.5, 0.9, 1.5, 2.3, 2.5, 3.0):
        progress, progress_rate = motion._progress(time)
        desired, rate = motion.at(start, time)
        np.testing.assert_allclose(desired[:3], start[:3] + progress * (target[:3] - start[:3]), rtol=0, atol=1e-15)
        # Drake's slerp at the same progress, and its angular velocity times ds/dt.
        want = RotationMatrix(slerp.orientation(progress)).matrix()
        np.testing.assert_allclose(rotation_matrix(desired[3:]), want, rtol=0, atol=1e-14, err_msg=str(time))
        inside = motion.inside(time)
        want_rate = slerp.angular_velocity(progress).ravel() * progress_rate / 2.0 if inside else np.zeros(3)
        np.testing.assert_allclose(rate[3:], want_rate, rtol=0, atol=1e-14, err_msg=str(time))


@pytest.mark.parametrize("time_scaling", ["linear", "quintic"])
@pytest.mark.parametrize("all_active", [True, False])
def test_a_motion_from_its_start_is_the_motions_values_bit_for_bit(time_scaling, all_active):
    """The float source's fast path (MotionFromStart) against PhaseMotion's plain desired and desired_rate."""
    start = np.array([0.1, 0.2, 0.3, *_drake_rotation_vector(RotationMatrix(ROTATIONS[0])), 0.7])
    target = np.array([0.5, -0.1, 0.6, *_drake_rotation_vector(RotationMatrix(ROTATIONS[1])), -0.2])
    active = np.ones(7, bool) if all_active else np.array([True, True, True, True, True, True, False])
    motion = PhaseMotion(0.5, 2.0, target, active, time_scaling, slice(3, 6))
    fast = motion.from_start(start)
    for time in np.linspace(0.0, 3.0, 31):
        # The same operations in the same order: equal, not merely close.
        np.testing.assert_array_equal(fast.desired(time), motion.desired(start, time))
        np.testing.assert_array_equal(fast.desired_rate(time), motion.desired_rate(start, time))
    assert not np.array_equal(fast.desired(1.0), fast.desired(2.0))  # not vacuous: the motion moves


@pytest.mark.parametrize("time_scaling", ["linear", "quintic"])
def test_the_time_scaling_is_numpys_polynomial_bit_for_bit(time_scaling):
    from numpy.polynomial import polynomial

    from roverarm_drake.control.motion import TIME_SCALINGS, time_scaling_progress

    coefficients = TIME_SCALINGS[time_scaling]
    for fraction in [*np.random.default_rng(5).uniform(0.0, 1.0, 200), 0.0, 1.0, 0.5]:
        progress, rate = time_scaling_progress(time_scaling, float(fraction))
        assert progress == float(polynomial.polyval(fraction, coefficients))
        assert rate == float(polynomial.polyval(fraction, polynomial.polyder(coefficients)))


def test_the_float_fast_paths_of_the_rotations_are_their_plain_forms():
    from roverarm_drake.model.rotations import (
        orientation_error_any_scalar,
        rotation_vector_any_scalar,
        rotation_vector_of_rows,
    )

    generator = np.random.default_rng(7)
    vectors = [*(generator.uniform(-1.8, 1.8, 3) for _ in range(20)), np.zeros(3), np.array([1e-9, 0.0, -2e-9])]
    for vector in vectors:
        rotation = rotation_matrix(vector)
        # Round-off of the same formulas in another order, divided by sin(theta) in the log: these angles
        # reach 2.96 rad (sin theta down to 0.015), 1e-14 rad.
        np.testing.assert_allclose(rotation_vector(rotation), rotation_vector_any_scalar(rotation), rtol=0, atol=1e-14)
        assert rotation_vector_of_rows(rotation.tolist()) == rotation_vector(rotation).tolist()
        other = generator.uniform(-1.8, 1.8, 3)
        np.testing.assert_allclose(
            orientation_error(vector, other), orientation_error_any_scalar(vector, other), rtol=0, atol=1e-14
        )
    from roverarm_drake.model.rotations import rotation_matrix_any_scalar

    for vector in [*vectors, np.array([3.0, -0.5, 0.2]), np.array([1e-8, 0.0, 0.0])]:
        # The same operations without their set-up: equal, not merely close.
        np.testing.assert_array_equal(rotation_matrix(vector), rotation_matrix_any_scalar(vector))
    # A half turn: the fast path hands over to the plain form's branch.
    half_turn = np.array([0.0, np.pi, 0.0])
    np.testing.assert_allclose(orientation_error(half_turn, np.zeros(3)), [0.0, np.pi, 0.0], rtol=0, atol=1e-8)
    half_turn_rows = rotation_matrix(half_turn).tolist()
    np.testing.assert_allclose(rotation_vector_of_rows(half_turn_rows), half_turn, rtol=0, atol=1e-8)
