"""Kinematics: analytic Jacobians against autodiff, eq. 8 / eq. 9 round trips, the identities of docs/paper.md."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose
from pydrake.autodiffutils import ExtractGradient, ExtractValue, InitializeAutoDiff

from roverarm_drake.control.law import ConfigurationControlLaw
from roverarm_drake.model.kinematics import (
    RoverArmGeometry,
    arm_points,
    controls_from_rover_rates,
    end_effector_in_vehicle_frame,
    end_effector_jacobian,
    end_effector_position,
    end_effector_position_and_jacobian,
    nonholonomic_row,
    rear_axle_lateral_speed,
    rear_axle_position,
    rover_rates_from_controls,
    write_end_effector_jacobian,
)
from roverarm_drake.model.tasks import ElbowAngle, JointAngle, RoverHeading

GEOMETRIES = [
    RoverArmGeometry(0.2, (0.1,)),
    RoverArmGeometry(0.2, (0.1, 0.1)),
    RoverArmGeometry(0.25, (0.12, 0.1, 0.08)),
    RoverArmGeometry(0.3, (0.1, 0.09, 0.08, 0.07, 0.06)),
]


def random_configurations(geometry: RoverArmGeometry, count: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return rng.uniform(-np.pi, np.pi, size=(count, geometry.num_configurations))


def autodiff_jacobian(function, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    value = function(InitializeAutoDiff(q)[:, 0])
    return ExtractValue(np.atleast_1d(value))[:, 0], ExtractGradient(np.atleast_1d(value))


@pytest.mark.parametrize("geometry", GEOMETRIES, ids=lambda g: f"n={g.num_links}")
def test_end_effector_jacobian_matches_autodiff(geometry):
    for q in random_configurations(geometry, 20):
        value, gradient = autodiff_jacobian(lambda x: end_effector_position(x, geometry), q)
        assert_allclose(value, end_effector_position(q, geometry), atol=1e-15)
        assert_allclose(end_effector_jacobian(q, geometry), gradient, atol=1e-14, err_msg=f"q = {q}")


@pytest.mark.parametrize("geometry", GEOMETRIES, ids=lambda g: f"n={g.num_links}")
def test_task_jacobians_match_autodiff(geometry):
    tasks = [RoverHeading()] + [JointAngle(k) for k in range(1, geometry.num_links + 1)]
    tasks += [ElbowAngle(k) for k in range(1, geometry.num_links + 1)]
    for q in random_configurations(geometry, 5, seed=1):
        for task in tasks:
            value, gradient = autodiff_jacobian(lambda x, task=task: task.value(geometry, x), q)
            assert_allclose(value[0], task.value(geometry, q), atol=1e-15)
            assert_allclose(task.jacobian(geometry, q), gradient[0], atol=1e-15, err_msg=task.label)


def test_arm_tip_matches_eq_11_for_the_paper_arm():
    geometry = RoverArmGeometry(0.2, (0.1, 0.1))
    q = np.array([0.30, 0.15, 0.0, np.radians(-75), np.radians(150)])
    # The paper's initial task vector: x_e = 35.18 cm, y_e = 15 cm.
    assert_allclose(end_effector_position(q, geometry), [0.3517638, 0.15], atol=1e-7)


@pytest.mark.parametrize("geometry", GEOMETRIES, ids=lambda g: f"n={g.num_links}")
def test_eq8_rates_satisfy_the_nonholonomic_row(geometry):
    rng = np.random.default_rng(2)
    for q in random_configurations(geometry, 20, seed=3):
        speed, steering = rng.uniform(-1, 1), rng.uniform(-1.5, 1.5)
        rates = np.zeros(geometry.num_configurations)
        rates[:3] = rover_rates_from_controls(q[2], speed, steering, geometry.rover_length)
        rates[3:] = rng.normal(size=geometry.num_links)
        assert abs(nonholonomic_row(q, geometry) @ rates) < 1e-15


@pytest.mark.parametrize("speed", [0.3, -0.3, 1e-3, -2.0])
def test_eq9_inverts_eq8_forward_and_backward(speed):
    for phi in np.linspace(-3, 3, 7):
        for steering in np.linspace(-1.5, np.pi / 2, 9):
            rates = rover_rates_from_controls(phi, speed, steering, 0.2)
            v, gamma = controls_from_rover_rates(phi, rates, 0.2)
            if np.isclose(steering, np.pi / 2):
                # gamma = pi/2 moves P sideways: v keeps the sign of that motion.
                assert_allclose([abs(v), gamma], [abs(speed), np.pi / 2], atol=1e-12)
            else:
                assert_allclose([v, gamma], [speed, steering], atol=1e-12, err_msg=f"phi {phi}")
            assert -np.pi / 2 < gamma <= np.pi / 2


def test_eq9_at_rest_keeps_the_previous_steering_angle():
    assert controls_from_rover_rates(0.4, np.zeros(3), 0.2, previous_steering_angle=0.3) == (0.0, 0.3)


def test_eq9_projects_infeasible_rates_to_the_nearest_feasible_ones():
    # P moves purely forward but phidot asks for a turn: the lateral speed is their mean.
    v, gamma = controls_from_rover_rates(0.0, np.array([1.0, 0.0, 0.5]), 0.2)
    assert_allclose([v * np.cos(gamma), v * np.sin(gamma)], [1.0, 0.5 * 0.2 * 0.5], atol=1e-15)


def test_determinant_is_the_tip_x_in_the_vehicle_frame():
    """docs/paper.md item 6: det J = l1 cos(th1) + l2 cos(th1 + th2), independent of l."""
    for rover_length in (0.1, 0.2, 0.7):
        geometry = RoverArmGeometry(rover_length, (0.1, 0.13))
        law = ConfigurationControlLaw(geometry, [RoverHeading(), ElbowAngle(2)])
        for q in random_configurations(geometry, 10, seed=4):
            expected = 0.1 * np.cos(q[3]) + 0.13 * np.cos(q[3] + q[4])
            assert_allclose(np.linalg.det(law.jacobian(q)), expected, atol=1e-14)
            assert_allclose(end_effector_in_vehicle_frame(q, geometry)[0], expected, atol=1e-15)


def test_rear_axle_lateral_speed_is_the_sideways_velocity_of_r():
    geometry = RoverArmGeometry(0.2, (0.1, 0.1))
    rng = np.random.default_rng(5)
    for q in random_configurations(geometry, 10, seed=6):
        _, jacobian = autodiff_jacobian(lambda x: rear_axle_position(x, geometry), q)
        qdot = rng.normal(size=geometry.num_configurations)
        left = np.array([-np.sin(q[2]), np.cos(q[2])])
        expected = left @ (jacobian @ qdot)
        assert_allclose(rear_axle_lateral_speed(q[2], qdot[:3], geometry.rover_length), expected, atol=1e-14)


@pytest.mark.parametrize(
    ("rover_length", "links", "field"),
    [(0.0, (0.1,), "robot.rover_length"), (0.2, (), "robot.link_lengths"), (0.2, (0.1, -0.1), "robot.link_lengths")],
)
def test_geometry_rejects_bad_lengths(rover_length, links, field):
    with pytest.raises(ValueError, match=field):
        RoverArmGeometry(rover_length, links)


@pytest.mark.parametrize("geometry", GEOMETRIES, ids=lambda g: f"n={g.num_links}")
def test_float_fast_path_equals_the_numpy_form(geometry):
    """The scalar fast path of end_effector_position_and_jacobian against its numpy (object-array) form."""
    for q in random_configurations(geometry, 10, seed=7):
        fast_position, fast_jacobian = end_effector_position_and_jacobian(q, geometry)
        generic_position, generic_jacobian = end_effector_position_and_jacobian(InitializeAutoDiff(q)[:, 0], geometry)
        assert_allclose(fast_position, ExtractValue(generic_position)[:, 0], atol=1e-15)
        assert_allclose(fast_jacobian, ExtractValue(generic_jacobian), atol=1e-15)


@pytest.mark.parametrize("geometry", GEOMETRIES, ids=lambda g: f"n={g.num_links}")
def test_arm_points_run_from_p_to_the_tip_link_by_link(geometry):
    for q in random_configurations(geometry, 5, seed=8):
        points = arm_points(q, geometry)
        assert points.shape == (geometry.num_links + 1, 2)
        assert_allclose(points[0], q[:2], atol=0)
        assert_allclose(points[-1], end_effector_position(q, geometry), atol=1e-15)
        assert_allclose(np.linalg.norm(np.diff(points, axis=0), axis=1), geometry.link_lengths, atol=1e-15)


def test_fast_jacobian_writes_through_a_strided_view_and_refuses_a_wrong_shape():
    geometry = RoverArmGeometry(0.2, (0.1, 0.15, 0.05))
    q = np.array([0.3, -0.2, 0.4, 0.5, -1.0, 0.7])
    expected_position, expected_jacobian = end_effector_position_and_jacobian(q, geometry)  # a fresh array
    storage = np.zeros((6, 6))
    position = write_end_effector_jacobian(q, geometry, storage[::3])  # rows 0 and 3: not contiguous
    assert_allclose(position, expected_position, rtol=0, atol=0)
    assert_allclose(storage[::3], expected_jacobian, rtol=0, atol=0)
    assert not storage[[1, 2, 4, 5]].any()
    for shape in [(2, 7), (12,), (3, 6)]:
        with pytest.raises(ValueError, match=r"jacobian must have shape \(2, 6\)"):
            write_end_effector_jacobian(q, geometry, np.zeros(shape))


def test_every_drives_float_command_equals_its_controls_then_the_arm_rates():
    # DriveModel.float_command (the controller's command path without limits; the car-like rover's fused
    # form) against command_from_rates of the drive's controls: bit for bit, moving and near rest (where
    # the memory decides), forward and in reverse, with each memory a drive may hold.
    from roverarm_drake.control.law import command_from_rates
    from roverarm_drake.model.drives.ackermann import Ackermann
    from roverarm_drake.model.drives.differential_drive import DifferentialDrive
    from roverarm_drake.model.drives.omnidirectional import Omnidirectional

    rng = np.random.default_rng(4)
    drives = (Ackermann(0.2), DifferentialDrive(axle_offset=0.2, track_width=0.3, wheel_radius=0.05), Omnidirectional())
    for drive in drives:
        layout = RoverArmGeometry(0.2, (0.1, 0.1, 0.1), drive=drive).layout
        cases = [rng.normal(size=layout.num_configurations) * scale for scale in (1.0, 1e-4, 1e-10) for _ in range(8)]
        cases += [np.zeros(layout.num_configurations)]
        for rates in cases:
            phi = float(rng.uniform(-np.pi, np.pi))
            for memory in ([0.0, 1.0], [0.3, -1.0], [-0.2, 1.0]):
                fast = drive.float_command(phi, rates, memory, 1e-9)
                plain = command_from_rates(drive.controls(phi, rates, memory, 1e-9), rates, layout)
                assert fast.dtype == np.float64 and np.array_equal(fast, plain), (type(drive).__name__, rates, memory)


def test_every_drives_configuration_rate_function_is_its_configuration_rate():
    # What the plant binds (the car-like rover's eq. 8 without the method's frame) against the method, on
    # floats and on AutoDiffXd commands: the same values, bit for bit.
    from pydrake.autodiffutils import AutoDiffXd

    from roverarm_drake.model.drives.ackermann import Ackermann
    from roverarm_drake.model.drives.differential_drive import DifferentialDrive
    from roverarm_drake.model.drives.omnidirectional import Omnidirectional

    rng = np.random.default_rng(6)
    drives = (Ackermann(0.2), DifferentialDrive(axle_offset=0.2, track_width=0.3, wheel_radius=0.05), Omnidirectional())
    for drive in drives:
        layout = RoverArmGeometry(0.2, (0.1, 0.1), drive=drive).layout
        function = drive.configuration_rate_function()
        for _ in range(10):
            phi, command = float(rng.uniform(-np.pi, np.pi)), rng.normal(size=layout.num_commands)
            assert np.array_equal(function(phi, command), drive.configuration_rate(phi, command))
            symbolic = np.array([AutoDiffXd(v, [1.0]) for v in command])
            values = [r.value() for r in function(AutoDiffXd(phi, [0.0]), symbolic)]
            assert values == [r.value() for r in drive.configuration_rate(AutoDiffXd(phi, [0.0]), symbolic)]
