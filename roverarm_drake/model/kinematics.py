"""Kinematics of a rover carrying an n-link planar arm, as functions of ``q`` and the robot model.

The robot is a :class:`~roverarm_drake.model.robot.RoverArm` (a drive model and an arm model; its
:class:`~roverarm_drake.model.layout.Layout` names the slices of ``q``). The math lives in the
model (:mod:`roverarm_drake.model.planar_arm`, :mod:`roverarm_drake.model.drives.ackermann`); this
module is its functional face: ``end_effector_position(q, robot)``, eq. 8 and eq. 9, the no-slip
row, the car's Ackermann wheels. :func:`RoverArmGeometry` builds the robot from lengths.

Configuration ``q = [x_f, y_f, phi, theta_1, ..., theta_n]`` (m, m, rad, rad...): ``(x_f, y_f)``
is the arm's mount point P in the world frame W, ``phi`` the rover heading, ``theta_k`` the arm
joint angles (joint 1 at P, relative to the rover's main axis; joint k relative to link k-1).

Every function that takes ``q`` runs on object arrays of ``AutoDiffXd`` (or ``Expression``) too;
the tests check each analytic Jacobian against autodiff of the position functions.
"""

from __future__ import annotations

import numpy as np

from roverarm_drake.model.drives import DriveModel
from roverarm_drake.model.drives.ackermann import (
    Ackermann,
    ackermann_front_wheels,
    configuration_rate_from_command,
    controls_from_rover_rates,
    rear_axle_lateral_speed,
    rover_rates_from_controls,
)
from roverarm_drake.model.robot import RoverArm, planar_rover_arm

__all__ = [
    "RoverArm",
    "RoverArmGeometry",
    "absolute_link_angles",
    "ackermann_front_wheels",
    "arm_jacobian",
    "arm_jacobian_derivatives",
    "arm_points",
    "configuration_rate_from_command",
    "controls_from_rover_rates",
    "end_effector_in_vehicle_frame",
    "end_effector_jacobian",
    "end_effector_position",
    "end_effector_position_and_jacobian",
    "link_vectors",
    "nonholonomic_row",
    "rear_axle_lateral_speed",
    "rear_axle_position",
    "rover_rates_from_controls",
    "write_end_effector_jacobian",
]


def RoverArmGeometry(
    rover_length: float, link_lengths: tuple[float, ...] | list[float], drive: DriveModel | None = None
) -> RoverArm:
    """The robot of a drive and the paper's planar arm, from lengths (m).

    Args:
        rover_length: the lever of the no-slip row: ``l`` of the car-like rover (the drive when
            ``drive`` is None), or the given drive's lever, which it must equal.
        link_lengths: ``l_1 .. l_n``, n >= 1.
        drive: a drive model, or None for the car-like rover of ``rover_length``.

    Raises:
        ValueError: a length that is not a finite number > 0, or a drive whose lever differs.
    """
    rover_length = float(rover_length)
    if drive is None:
        if not (np.isfinite(rover_length) and rover_length > 0):
            raise ValueError(f"robot.rover_length must be a finite number > 0, got {rover_length}")
        drive = Ackermann(rover_length)
    elif float(getattr(drive, "lever", rover_length)) != rover_length:
        raise ValueError(f"robot.drive: its lever {drive.lever} m differs from rover_length {rover_length}")
    return planar_rover_arm(drive, link_lengths)


def absolute_link_angles(q: np.ndarray, robot: RoverArm) -> np.ndarray:
    """Angle of each link in the world frame, ``phi + theta_1 + ... + theta_j`` (rad)."""
    return robot.arm.absolute_link_angles(q, robot.layout)


def link_vectors(q: np.ndarray, robot: RoverArm) -> np.ndarray:
    """Each link as a world vector, shape (2, n), m."""
    return robot.arm.link_vectors(q, robot.layout)


def arm_points(q: np.ndarray, robot: RoverArm) -> np.ndarray:
    """World positions of P, of each joint after the first, and of the tip, shape (n + 1, 2), m."""
    return robot.arm.points(q, robot.layout)


def end_effector_position_and_jacobian(q: np.ndarray, robot: RoverArm) -> tuple[np.ndarray, np.ndarray]:
    """Arm tip ``p_WE`` (eq. 11, m) and ``J_m = d p_WE / dq`` (eq. 13 as corrected in docs/paper.md item 3)."""
    return robot.arm.tip_position_and_jacobian(q, robot.layout)


def write_end_effector_jacobian(q: np.ndarray, robot: RoverArm, jacobian: np.ndarray) -> tuple[float, float]:
    """Float fast path of :func:`end_effector_position_and_jacobian`: writes ``J_m`` into ``jacobian``
    and returns ``p_WE`` (:meth:`~roverarm_drake.model.planar_arm.PlanarArm.write_tip_jacobian`)."""
    return robot.arm.write_tip_jacobian(q, robot.layout, jacobian)


def end_effector_position(q: np.ndarray, robot: RoverArm) -> np.ndarray:
    """Arm tip ``p_WE = [x_e, y_e]`` in the world frame (eq. 11), m."""
    return end_effector_position_and_jacobian(q, robot)[0]


def end_effector_jacobian(q: np.ndarray, robot: RoverArm) -> np.ndarray:
    """``J_m = d p_WE / dq``, shape (2, size of q)."""
    return end_effector_position_and_jacobian(q, robot)[1]


def end_effector_in_vehicle_frame(q: np.ndarray, robot: RoverArm) -> np.ndarray:
    """Arm tip ``[x_hat_e, y_hat_e]`` in the vehicle frame V at P (eq. 10), m."""
    return robot.arm.tip_in_vehicle_frame(q, robot.layout)


def arm_jacobian(q: np.ndarray, robot: RoverArm) -> np.ndarray:
    """``J_a = d p_WE / d theta``, shape (2, n), m/rad."""
    return robot.arm.joint_jacobian(q, robot.layout)


def arm_jacobian_derivatives(q: np.ndarray, robot: RoverArm) -> np.ndarray:
    """``dJ_a / dq_i`` for every coordinate of ``q``, shape (size of q, 2, n), m/rad^2."""
    return robot.arm.joint_jacobian_derivatives(q, robot.layout)


def rear_axle_position(q: np.ndarray, robot: RoverArm) -> np.ndarray:
    """Midpoint R of the axle that cannot slip, ``lever`` behind P (eq. 3), m."""
    q = np.asarray(q)
    layout, lever = robot.layout, robot.drive.lever
    return np.array([q[layout.x] - lever * np.cos(q[layout.heading]), q[layout.y] - lever * np.sin(q[layout.heading])])


def nonholonomic_row(q: np.ndarray, robot: RoverArm, out: np.ndarray | None = None) -> np.ndarray:
    """The no-side-slip row ``[sin phi, -cos phi, c, 0 ... 0]`` (eq. 6) of a drive with one, shape (size of q,).

    With ``out`` (a zeroed row of a float array) it is written there.
    """
    if out is not None:
        robot.drive.write_constraint_rows(np.asarray(q), out[np.newaxis])
        return out
    return robot.drive.constraint_rows(q, robot.num_configurations)[0]
