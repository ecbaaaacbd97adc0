"""The differential-drive physical rover: two driven wheels on one axle, a ball caster ahead of it.

- ``chassis``: a box from one wheel radius behind the axle to the caster; P, the arm's
  mount, is ``axle_offset`` ahead of the axle midpoint R.
- ``{left,right}_wheel`` on ``{left,right}_drive`` joints about the chassis's y axis
  (PD speed loops, ``multibody.drive_gains``); wheel radius and track width are the
  drive's (``robot.drive``), so the physical rover is the one the controller models.
- the caster: a sphere of ``multibody.caster_radius``, ``multibody.caster_offset`` ahead
  of the axle, fixed under the chassis on a strut, with the low Coulomb friction
  ``multibody.caster_friction``. A ball caster, not a swivel caster: it is one more
  contact point and no more state (a swivel caster adds two joints, a trail and its
  shimmy), it resists no direction more than another (a swivel caster must first turn
  into a new direction of travel, which a turn in place or a reversal asks for at once),
  and its drag (caster friction times its share of the weight) is small and taken up by
  the wheel speed loops.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
from pydrake.symbolic import Expression

from roverarm_drake.model import DifferentialDrive
from roverarm_drake.model.robot import RoverArm
from roverarm_drake.multibody import sdf
from roverarm_drake.scenario.multibody_config import MultibodyConfig, MultibodyConfigError

#: Left first.
SIDES = ("left", "right")
#: The drive-specific ``multibody:`` keys of this rover and their defaults.
#: How far the arm's plane clears the wheel tops by default (m).
ARM_CLEARANCE = 0.02
#: The drive-specific ``multibody:`` keys of the differential drive and their defaults (a callable: of the drive).
DEFAULTS = {
    "caster_radius": 0.01,
    "caster_offset": 0.12,
    "caster_friction": 0.01,
    "arm_height": lambda drive: 2 * drive.wheel_radius + ARM_CLEARANCE,
}
#: Drive-specific keys of other rovers that this one takes from ``robot.drive`` instead.
FROM_DRIVE = {"wheel_radius": "robot.drive.wheel_radius", "track_width": "robot.drive.track_width"}
#: Radius of the caster's strut (m).
STRUT_RADIUS = 0.003


@dataclass(frozen=True)
class DifferentialDriveBase:
    """The differential-drive rover's base (see the module docstring)."""

    drive: DifferentialDrive
    config: MultibodyConfig
    angle_joints = ()
    rate_joints = tuple(f"{side}_drive" for side in SIDES)
    measured_wheels = rate_joints
    track_width_field = "robot.drive.track_width"

    def check(self, geometry: RoverArm) -> None:
        """The caster must fit under the chassis and stand ahead of the wheels."""
        config = self.config
        clearance = sdf.RoverDimensions.of(geometry, config).chassis_bottom
        if 2 * config.caster_radius > clearance:
            raise MultibodyConfigError(
                f"multibody.caster_radius: the caster would reach below the ground (it hangs under the chassis, "
                f"{clearance:.4g} m above the ground); must be <= {clearance / 2:.4g} m, got {config.caster_radius}"
            )
        if config.caster_offset <= config.wheel_radius + config.caster_radius:
            raise MultibodyConfigError(
                f"multibody.caster_offset: the caster would touch the wheels; must be > robot.drive.wheel_radius + "
                f"caster_radius ({config.wheel_radius + config.caster_radius:.4g} m), got {config.caster_offset}"
            )

    def links(self, size: sdf.RoverDimensions) -> str:
        """Chassis with the caster, the two wheels and their drive joints."""
        config, axle, half_track = self.config, -self.drive.axle_offset, size.track_width / 2
        radius, x_caster = config.caster_radius, axle + config.caster_offset
        strut = size.chassis_bottom - 2 * radius
        caster = (
            '      <visual name="caster_visual">\n'
            f"        <pose>{x_caster:.6g} 0 {radius - size.wheel_radius:.6g} 0 0 0</pose>\n"
            f"        <geometry><sphere><radius>{radius:.6g}</radius></sphere></geometry>\n"
            "        <material><diffuse>0.7 0.7 0.7 1</diffuse></material>\n      </visual>\n"
        )
        if strut > 0:
            caster += (
                '      <visual name="caster_strut_visual">\n'
                f"        <pose>{x_caster:.6g} 0 {2 * radius + strut / 2 - size.wheel_radius:.6g} 0 0 0</pose>\n"
                f"        <geometry><cylinder><radius>{STRUT_RADIUS}</radius><length>{strut:.6g}</length></cylinder>"
                "</geometry>\n        <material><diffuse>0.3 0.3 0.3 1</diffuse></material>\n      </visual>\n"
            )
        caster += (
            '      <collision name="caster_collision">\n'
            f"        <pose>{x_caster:.6g} 0 {radius - size.wheel_radius:.6g} 0 0 0</pose>\n"
            f"        <geometry><sphere><radius>{radius:.6g}</radius></sphere></geometry>\n"
            + sdf.friction(config.caster_friction)
            + "      </collision>\n"
        )
        parts = [sdf.chassis_link(size, config, axle - size.wheel_radius, x_caster + radius, caster)]
        for side, sign in zip(SIDES, (1, -1), strict=True):
            wheel = f"{side}_wheel"
            parts.append(sdf.wheel_link(wheel, f"{axle:.6g} {sign * half_track:.6g} 0 0 0 0", size, config))
            parts.append(sdf.revolute(f"{side}_drive", "chassis", wheel, "0 1 0", config.drive_gains))
        return "".join(parts)

    def wheel_setpoints(self, speed: float, yaw_rate: float) -> np.ndarray:
        """``[drive_rate_left, drive_rate_right]`` (rad/s): :meth:`DifferentialDrive.wheel_speeds`."""
        return np.array(self.drive.wheel_speeds(speed, yaw_rate))

    def wheel_setpoint_matrix(self) -> np.ndarray:
        """:meth:`wheel_setpoints` is linear: its 2 x 2 matrix on ``[v, omega]`` (columns: the unit commands)."""
        return np.column_stack([self.wheel_setpoints(1.0, 0.0), self.wheel_setpoints(0.0, 1.0)])

    def wheel_setpoint_expressions(self, speed: Expression, yaw_rate: Expression) -> None:
        """None: :meth:`wheel_setpoint_matrix` gives these set-points (a MatrixGain, cheaper still)."""
        return None

    def mass(self) -> float:
        """Chassis with the caster, two wheels (kg)."""
        return self.config.chassis_mass + 2 * self.config.wheel_mass


def make_base(drive: DifferentialDrive, config: MultibodyConfig) -> DifferentialDriveBase:
    """The differential-drive base of ``drive``: its wheel radius and track width, the rest from ``config``."""
    return DifferentialDriveBase(
        drive, dataclasses.replace(config, wheel_radius=drive.wheel_radius, track_width=drive.track_width)
    )
