"""WheelAndArmSetpoints: the controller's command as the plant's PD actuators' desired state."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.systems.framework import BasicVector, Context, DiscreteValues, EventStatus, LeafSystem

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


class WheelAndArmSetpoints(LeafSystem):
    """Turns ``[v, gamma, thetadot]`` into PD set-points for steering, drive and arm actuators.

    - Steering: the Ackermann angles of the two front wheels for ``gamma``
      (:func:`~roverarm_drake.kinematics.ackermann_front_wheels`), desired rate 0.
    - Drive: each front wheel's own ground speed over the wheel radius as the
      desired spin rate (with ``p = 0`` the drive is a speed loop; the desired
      angle is 0 and unused).
    - Arm: desired rate ``thetadot``; desired angle the integral of ``thetadot``
      from the initial angles, held as discrete state and advanced by explicit
      Euler every ``time_step`` (the plant's step, so both update together).

    Input ports:
        command: ``[v, gamma, thetadot_1..n]`` (m/s, rad, rad/s), size 2 + n.

    Output ports:
        desired_state: ``[q_d, v_d]`` in the plant's actuator order (rad, rad/s),
            size 2 * num_actuators; direct feedthrough from ``command``.
    """

    def __init__(
        self,
        geometry: RoverArmGeometry,
        slots: ActuatorSlots,
        track_width: float,
        wheel_radius: float,
        time_step: float,
        initial_arm_angles: np.ndarray,
    ) -> None:
        super().__init__()
        n = geometry.num_links
        initial_arm_angles = np.asarray(initial_arm_angles, float)
        if initial_arm_angles.shape != (n,) or len(slots.arm) != n:
            raise ValueError(
                f"expected {n} arm joints, got {initial_arm_angles.shape} angles and {len(slots.arm)} slots"
            )
        self._geometry = geometry
        self._slots = slots
        self._track_width = float(track_width)
        self._wheel_radius = float(wheel_radius)
        self._time_step = float(time_step)
        self._command_port = self.DeclareVectorInputPort("command", 2 + n)
        self._arm_setpoint_index = self.DeclareDiscreteState(BasicVector(initial_arm_angles))
        self.DeclarePeriodicDiscreteUpdateEvent(self._time_step, 0.0, self._advance_arm_setpoints)
        self.DeclareVectorOutputPort(
            "desired_state",
            2 * slots.num_actuators,
            self._calc_desired_state,
            prerequisites_of_calc={self._command_port.ticket(), self.xd_ticket()},
        )

    def _advance_arm_setpoints(self, context: Context, discrete_state: DiscreteValues) -> EventStatus:
        setpoints = context.get_discrete_state(self._arm_setpoint_index).CopyToVector()
        rates = self._command_port.Eval(context)[2:]
        discrete_state.get_mutable_vector(self._arm_setpoint_index).SetFromVector(setpoints + self._time_step * rates)
        return EventStatus.Succeeded()

    def _calc_desired_state(self, context: Context, output: BasicVector) -> None:
        command = self._command_port.Eval(context)
        slots, m = self._slots, self._slots.num_actuators
        angles, speeds = ackermann_front_wheels(command[0], command[1], self._geometry.rover_length, self._track_width)
        desired = np.zeros(2 * m)
        desired[list(slots.steering)] = angles
        desired[[m + k for k in slots.drive]] = speeds / self._wheel_radius
        desired[list(slots.arm)] = context.get_discrete_state(self._arm_setpoint_index).CopyToVector()
        desired[[m + k for k in slots.arm]] = command[2:]
        output.SetFromVector(desired)
