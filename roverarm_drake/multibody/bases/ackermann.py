"""The car-like physical rover: a chassis from the rear axle R to the front axle P, steered and driven front wheels.

- ``front_{left,right}_knuckle`` on vertical ``front_*_steering`` joints whose axis passes
  through the wheel centre (PD position control on the Ackermann angles);
- ``front_*_wheel`` on ``front_*_drive`` joints about the knuckle's y axis (PD speed loop:
  front-wheel drive);
- ``rear_*_wheel`` on free ``rear_*_axle`` joints (effort 0: no actuator).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.symbolic import Expression, atan2, cos, if_then_else, sin, sqrt
from pydrake.symbolic import abs as symbolic_abs

from roverarm_drake.model import Ackermann
from roverarm_drake.model.drives.ackermann import ackermann_front_wheels
from roverarm_drake.model.robot import RoverArm
from roverarm_drake.multibody import sdf
from roverarm_drake.scenario.multibody_config import MultibodyConfig, MultibodyConfigError, PdGains

#: Left first.
SIDES = ("left", "right")
#: The drive-specific ``multibody:`` keys of the car and their defaults.
DEFAULTS = {
    "wheel_radius": 0.03,
    "track_width": 0.14,
    "steering_knuckle_mass": 0.01,
    "steering_gains": PdGains(5.0, 0.1),
    "arm_height": 0.09,
}


@dataclass(frozen=True)
class AckermannBase:
    """The car-like rover's base (see the module docstring); sizes from the ``multibody:`` section."""

    drive: Ackermann
    config: MultibodyConfig
    angle_joints = tuple(f"front_{side}_steering" for side in SIDES)
    rate_joints = tuple(f"front_{side}_drive" for side in SIDES)
    measured_wheels = ()
    track_width_field = "multibody.track_width"

    def check(self, geometry: RoverArm) -> None:
        """Front and rear wheels must not overlap."""
        if 2 * self.config.wheel_radius >= geometry.rover_length:
            raise MultibodyConfigError(
                f"multibody.wheel_radius: front and rear wheels overlap; must be < rover_length / 2 "
                f"({geometry.rover_length / 2} m), got {self.config.wheel_radius}"
            )

    def links(self, size: sdf.RoverDimensions) -> str:
        """Chassis, knuckles, the four wheels and their joints."""
        config, length, half_track = self.config, size.rover_length, size.track_width / 2
        parts = [sdf.chassis_link(size, config, -length, 0.0)]
        for side, sign in zip(SIDES, (1, -1), strict=True):
            knuckle = f"front_{side}_knuckle"
            mass = config.steering_knuckle_mass
            parts.append(
                f'    <link name="{knuckle}">\n'
                f'      <pose relative_to="chassis">0 {sign * half_track:.6g} 0 0 0 0</pose>\n'
                + sdf.inertial(mass, sdf.box_inertia(mass, 0.01, 0.01, 0.01))
                + "    </link>\n"
            )
            parts.append(sdf.revolute(f"front_{side}_steering", "chassis", knuckle, "0 0 1", config.steering_gains))
            wheel = f"front_{side}_wheel"
            parts.append(sdf.wheel_link(wheel, f"0 {sign * half_track:.6g} 0 0 0 0", size, config))
            parts.append(sdf.revolute(f"front_{side}_drive", knuckle, wheel, "0 1 0", config.drive_gains))
        for side, sign in zip(SIDES, (1, -1), strict=True):
            wheel = f"rear_{side}_wheel"
            parts.append(sdf.wheel_link(wheel, f"{-length:.6g} {sign * half_track:.6g} 0 0 0 0", size, config))
            parts.append(sdf.revolute(f"rear_{side}_axle", "chassis", wheel, "0 1 0", effort="0"))
        return "".join(parts)

    def wheel_setpoints(self, speed: float, steering: float) -> np.ndarray:
        """``[steering_left, steering_right, drive_rate_left, drive_rate_right]`` (rad, rad/s):
        the Ackermann angles and each front wheel's own ground speed over the wheel radius."""
        angles, speeds = ackermann_front_wheels(speed, steering, self.drive.rover_length, self.config.track_width)
        return np.concatenate([angles, speeds / self.config.wheel_radius])

    def wheel_setpoint_matrix(self) -> None:
        """None: the Ackermann set-points are not linear in the command."""
        return None

    def wheel_setpoint_expressions(self, speed: Expression, steering: Expression) -> list[Expression]:
        """:meth:`wheel_setpoints` as symbolic expressions of ``v`` and ``gamma``, for a C++
        ``SymbolicVectorSystem`` (no Python at a sample); a test holds the two equal.

        The steps of :func:`~roverarm_drake.model.kinematics.ackermann_front_wheels`: each front wheel at
        ``(0, s)`` moves along ``(l cos gamma - s sin gamma, l sin gamma)``, flipped when that points
        backwards, at that length times ``v / l``.
        """
        length, radius = self.drive.rover_length, self.config.wheel_radius
        angles, rates = [], []
        for offset in (0.5 * self.config.track_width, -0.5 * self.config.track_width):
            forward = length * cos(steering) - offset * sin(steering)
            lateral = length * sin(steering)
            direction = if_then_else(forward < 0, -1.0, 1.0)
            angles.append(atan2(lateral * direction, symbolic_abs(forward)))
            rates.append(direction * sqrt(forward * forward + lateral * lateral) * speed / (length * radius))
        return angles + rates

    def mass(self) -> float:
        """Chassis, four wheels, two knuckles (kg)."""
        config = self.config
        return config.chassis_mass + 4 * config.wheel_mass + 2 * config.steering_knuckle_mass


def make_base(drive: Ackermann, config: MultibodyConfig) -> AckermannBase:
    """The car-like base of ``drive`` with the ``multibody:`` section's sizes (:data:`DEFAULTS` filled in)."""
    return AckermannBase(drive, config)
