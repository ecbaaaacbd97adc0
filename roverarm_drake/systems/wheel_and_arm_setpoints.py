"""The servo loop's set-points: where each goes in the plant (ActuatorSlots), and WheelSetpoints."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from pydrake.systems.framework import BasicVector, Context, LeafSystem


@dataclass(frozen=True)
class ActuatorSlots:
    """Where each actuator sits in the plant's actuator order (``JointActuatorIndex`` order).

    Attributes:
        wheel_angles: slots of the wheel-side actuators driven to an angle (the Ackermann
            steering, left first), in the order of the wheel set-points.
        wheel_rates: slots of the wheel-side actuators driven at a rate (the wheel drives,
            left first), after the angles in the wheel set-points.
        arm: slots of the arm joint actuators, joint 1 first.
        num_actuators: size of the actuator vector.
    """

    wheel_angles: tuple[int, ...]
    wheel_rates: tuple[int, ...]
    arm: tuple[int, ...]
    num_actuators: int

    @property
    def num_wheel_setpoints(self) -> int:
        """Size of the wheel set-points: angles, then rates."""
        return len(self.wheel_angles) + len(self.wheel_rates)

    def desired_state_matrix(self) -> np.ndarray:
        """The 0/1 matrix that places ``[wheel_setpoints, arm_rate_setpoints, arm_angle_setpoints]``
        (w + n + n) into the plant's desired state ``[q_d, v_d]`` (2 * num_actuators)."""
        m, n, w = self.num_actuators, len(self.arm), self.num_wheel_setpoints
        matrix = np.zeros((2 * m, w + 2 * n))
        for k, slot in enumerate(self.wheel_angles):
            matrix[slot, k] = 1.0  # an angle (steering); its desired rate stays 0
        for k, slot in enumerate(self.wheel_rates, start=len(self.wheel_angles)):
            matrix[m + slot, k] = 1.0  # a spin rate; the desired angle stays 0 (p = 0: unused)
        for k, slot in enumerate(self.arm):
            matrix[m + slot, w + k] = 1.0  # arm joint rate
            matrix[slot, w + n + k] = 1.0  # arm joint angle
        return matrix


class WheelSetpoints(LeafSystem):
    """The drive's wheel set-points for a held command ``[u_1, u_2, thetadot]``.

    The command's two rover entries become the wheel set-points through
    ``wheel_setpoints`` (the drive's: the Ackermann steering angles and front-wheel spin
    rates for ``[v, gamma]``, the two wheel speeds ``(v -/+ omega w / 2) / rho`` for
    ``[v, omega]``; with ``p = 0`` a drive is a speed loop).

    The output depends on the input alone and is cached: behind a ZeroOrderHold (the
    plant block's sampler) it is computed once per sample, and a plant that steps
    faster than the controller pays no Python at the steps between samples.

    Input ports:
        held_command: ``[u_1, u_2, thetadot_1..n]`` (m/s, rad or rad/s, rad/s), size 2 + n.

    Output ports:
        wheel_setpoints: the drive's set-points, angles (rad) then rates (rad/s), size
            ``num_wheel_setpoints``.
    """

    def __init__(
        self, num_links: int, wheel_setpoints: Callable[[float, float], np.ndarray], num_wheel_setpoints: int
    ) -> None:
        super().__init__()
        self._wheel_setpoints = wheel_setpoints
        self._command_port = self.DeclareVectorInputPort("held_command", 2 + num_links)
        self.DeclareVectorOutputPort(
            "wheel_setpoints",
            num_wheel_setpoints,
            self._calc_wheel_setpoints,
            prerequisites_of_calc={self._command_port.ticket()},
        )

    def _calc_wheel_setpoints(self, context: Context, output: BasicVector) -> None:
        speed, second = self._command_port.Eval(context)[:2].tolist()
        output.SetFromVector(self._wheel_setpoints(speed, second))
