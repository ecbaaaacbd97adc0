"""WheelAndArmSetpoints: samples the controller's command as wheel and arm set-points."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.systems.framework import Context, DiscreteValues, EventStatus, LeafSystem

from roverarm_drake.kinematics import RoverArmGeometry, ackermann_front_wheels


@dataclass(frozen=True)
class ActuatorSlots:
    """Where each actuator sits in the plant's actuator order (``JointActuatorIndex`` order).

    Attributes:
        steering: slots of the left and right front steering actuators.
        drive: slots of the left and right front drive actuators.
        arm: slots of the arm joint actuators, joint 1 first.
        num_actuators: size of the actuator vector.
    """

    steering: tuple[int, int]
    drive: tuple[int, int]
    arm: tuple[int, ...]
    num_actuators: int

    def desired_state_matrix(self) -> np.ndarray:
        """The 0/1 matrix that places ``[wheel_setpoints, arm_rate_setpoints, arm_angle_setpoints]``
        (4 + n + n) into the plant's desired state ``[q_d, v_d]`` (2 * num_actuators)."""
        m, n = self.num_actuators, len(self.arm)
        matrix = np.zeros((2 * m, 4 + 2 * n))
        for k, slot in enumerate(self.steering):
            matrix[slot, k] = 1.0  # steering angle; its desired rate stays 0
        for k, slot in enumerate(self.drive):
            matrix[m + slot, 2 + k] = 1.0  # drive spin rate; the desired angle stays 0 (p = 0: unused)
        for k, slot in enumerate(self.arm):
            matrix[m + slot, 4 + k] = 1.0  # arm joint rate
            matrix[slot, 4 + n + k] = 1.0  # arm joint angle
        return matrix


class WheelAndArmSetpoints(LeafSystem):
    """Samples ``[v, gamma, thetadot]`` every ``sample_period`` and holds it as PD set-points.

    A digital servo loop: at each sample the command becomes

    - steering: the Ackermann angles of the two front wheels for ``gamma``
      (:func:`~roverarm_drake.kinematics.ackermann_front_wheels`);
    - drive: each front wheel's own ground speed over the wheel radius, the
      desired spin rate (with ``p = 0`` the drive is a speed loop);
    - arm: the desired joint rates ``thetadot``.

    Both outputs are state: nothing here runs between samples, so a plant that
    steps faster than the controller pays no Python per step (the plant block
    integrates the arm rates into angle set-points with a C++
    ``DiscreteTimeIntegrator`` at the plant's step).

    Input ports:
        command: ``[v, gamma, thetadot_1..n]`` (m/s, rad, rad/s), size 2 + n.

    Output ports:
        wheel_setpoints: ``[steering_left, steering_right, drive_rate_left, drive_rate_right]``
            (rad, rad/s), size 4; held between samples.
        arm_rate_setpoints: ``thetadot`` (rad/s), size n; held between samples.
    """

    def __init__(
        self, geometry: RoverArmGeometry, track_width: float, wheel_radius: float, sample_period: float
    ) -> None:
        super().__init__()
        self._geometry = geometry
        self._track_width = float(track_width)
        self._wheel_radius = float(wheel_radius)
        n = geometry.num_links
        self._command_port = self.DeclareVectorInputPort("command", 2 + n)
        self._wheel_index = self.DeclareDiscreteState(4)
        self._arm_rate_index = self.DeclareDiscreteState(n)
        self.DeclarePeriodicDiscreteUpdateEvent(float(sample_period), 0.0, self._sample)
        self.DeclareStateOutputPort("wheel_setpoints", self._wheel_index)
        self.DeclareStateOutputPort("arm_rate_setpoints", self._arm_rate_index)

    def _sample(self, context: Context, discrete_state: DiscreteValues) -> EventStatus:
        command = self._command_port.Eval(context)
        angles, speeds = ackermann_front_wheels(command[0], command[1], self._geometry.rover_length, self._track_width)
        discrete_state.get_mutable_vector(self._wheel_index).SetFromVector(
            np.concatenate([angles, speeds / self._wheel_radius])
        )
        discrete_state.get_mutable_vector(self._arm_rate_index).SetFromVector(command[2:])
        return EventStatus.Succeeded()
