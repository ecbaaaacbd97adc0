"""SDFormat text of the rover-mounted arm, generated from the kinematic geometry and the config.

The model (frames: x forward, y left, z up; P is the front-axle midpoint at
axle height, the chassis frame's origin):

- ``chassis``: a box from the rear axle R to the front axle P, with a turret at P
  that carries the arm above the wheels. A floating joint (added by the plant
  builder, SDFormat has no roll-pitch-yaw floating joint) puts P's ``x, y`` and the
  heading directly in the state.
- ``front_{left,right}_knuckle``: on vertical ``front_*_steering`` joints whose axis
  passes through the wheel centre (PD position control, the Ackermann angles).
- ``front_*_wheel``: on ``front_*_drive`` joints about the knuckle's y axis
  (PD speed loop: front-wheel drive).
- ``rear_*_wheel``: on free ``rear_*_axle`` joints (effort 0: no actuator).
- ``link_1 .. link_n``: the planar arm, ``arm_joint_k`` about vertical axes,
  joint 1 at P (PD position control on the integrated ``thetadot``).

Wheels collide as spheres of the wheel radius (one contact point under each
steering axis); their Coulomb friction is ``friction``. The ground is a static
box (Meshcat does not draw half-spaces) whose top face is ``z = 0``. The arm has
no collision geometry: :func:`check_model_geometry` makes sure its plane clears
the chassis and the wheels, so it cannot hit them.

The no-slip behaviour of the rear axle comes only from the wheel-ground
friction: there is no constraint and no force that enforces it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from roverarm_drake.kinematics import RoverArmGeometry
from roverarm_drake.multibody_config import MultibodyConfig, MultibodyConfigError

#: Name of the rover's model instance and of the ground's.
ROVER_MODEL, GROUND_MODEL = "rover_arm", "ground"
#: Front wheels, left first: steering joint, drive joint.
FRONT_SIDES = ("left", "right")
#: Thickness (z) and width (y) of an arm link (m).
LINK_THICKNESS, LINK_WIDTH = 0.01, 0.012
#: Radius of the turret that carries the arm at P (m).
TURRET_RADIUS = 0.012
#: Lateral clearance between the chassis and each wheel (m).
WHEEL_CLEARANCE = 0.005
#: Half-size of the ground box in x and y (m), and its thickness.
GROUND_HALF_SIZE, GROUND_THICKNESS = 5.0, 0.1


@dataclass(frozen=True)
class RoverDimensions:
    """Sizes derived from the geometry and the config (m).

    Attributes:
        rover_length: l, R to P.
        link_lengths: l_1..l_n.
        wheel_radius, wheel_width, track_width: as in the config.
        chassis_width: the chassis box's width, between the wheels.
        chassis_height: the chassis box's height, centred on the axles.
        arm_height: the arm plane above the ground at rest.
    """

    rover_length: float
    link_lengths: tuple[float, ...]
    wheel_radius: float
    wheel_width: float
    track_width: float
    chassis_width: float
    chassis_height: float
    arm_height: float

    @classmethod
    def of(cls, geometry: RoverArmGeometry, config: MultibodyConfig) -> RoverDimensions:
        """The model's sizes for ``geometry`` and ``config``."""
        return cls(
            rover_length=geometry.rover_length,
            link_lengths=geometry.link_lengths,
            wheel_radius=config.wheel_radius,
            wheel_width=config.wheel_width,
            track_width=config.track_width,
            chassis_width=config.track_width - config.wheel_width - 2 * WHEEL_CLEARANCE,
            chassis_height=config.wheel_radius,
            arm_height=config.arm_height,
        )

    @property
    def chassis_top(self) -> float:
        """Height of the chassis box's top above the ground at rest (m)."""
        return self.wheel_radius + 0.5 * self.chassis_height

    @property
    def arm_offset(self) -> float:
        """Height of the arm plane above P (m)."""
        return self.arm_height - self.wheel_radius


def check_model_geometry(geometry: RoverArmGeometry, config: MultibodyConfig) -> None:
    """Reject proportions the model cannot have: wheels that overlap, an arm that would hit the rover.

    The arm turns about vertical axes in one plane, so it can sweep over the
    chassis and the front wheels: its plane must clear both, at the start and
    at every later configuration.

    Raises:
        MultibodyConfigError: one line naming the field.
    """
    size = RoverDimensions.of(geometry, config)
    if size.chassis_width <= 0:
        raise MultibodyConfigError(
            f"multibody.track_width: leaves no room for the chassis between the wheels "
            f"(needs > wheel_width + {2 * WHEEL_CLEARANCE} m), got {config.track_width}"
        )
    if 2 * config.wheel_radius >= geometry.rover_length:
        raise MultibodyConfigError(
            f"multibody.wheel_radius: front and rear wheels overlap; must be < rover_length / 2 "
            f"({geometry.rover_length / 2} m), got {config.wheel_radius}"
        )
    highest = max(2 * config.wheel_radius, size.chassis_top)
    if config.arm_height - 0.5 * LINK_THICKNESS <= highest:
        raise MultibodyConfigError(
            f"multibody.arm_height: the arm would hit the chassis and wheels (their top is {highest:.4g} m, "
            f"the links are {LINK_THICKNESS} m thick); must be > {highest + 0.5 * LINK_THICKNESS:.4g} m, "
            f"got {config.arm_height}"
        )


def _box_inertia(mass: float, x: float, y: float, z: float) -> tuple[float, float, float]:
    return (mass * (y * y + z * z) / 12, mass * (x * x + z * z) / 12, mass * (x * x + y * y) / 12)


def _cylinder_y_inertia(mass: float, radius: float, width: float) -> tuple[float, float, float]:
    """A cylinder whose axis is y: (Ixx, Iyy, Izz) about its centre."""
    transverse = mass * (3 * radius * radius + width * width) / 12
    return (transverse, mass * radius * radius / 2, transverse)


def _inertial(mass: float, moments: tuple[float, float, float], pose: str = "0 0 0 0 0 0") -> str:
    ixx, iyy, izz = moments
    return (
        f"      <inertial>\n        <pose>{pose}</pose>\n        <mass>{mass:.6g}</mass>\n"
        f"        <inertia><ixx>{ixx:.6g}</ixx><iyy>{iyy:.6g}</iyy><izz>{izz:.6g}</izz>"
        "<ixy>0</ixy><ixz>0</ixz><iyz>0</iyz></inertia>\n      </inertial>\n"
    )


def _friction(mu: float) -> str:
    return (
        "        <drake:proximity_properties>\n"
        f"          <drake:mu_dynamic>{mu:.6g}</drake:mu_dynamic>\n"
        f"          <drake:mu_static>{mu:.6g}</drake:mu_static>\n"
        "        </drake:proximity_properties>\n"
    )


def _wheel_link(name: str, pose: str, size: RoverDimensions, config: MultibodyConfig, color: str) -> str:
    radius, width = size.wheel_radius, size.wheel_width
    return (
        f'    <link name="{name}">\n      <pose relative_to="chassis">{pose}</pose>\n'
        + _inertial(config.wheel_mass, _cylinder_y_inertia(config.wheel_mass, radius, width))
        + f'      <visual name="{name}_visual">\n        <pose>0 0 0 1.5707963268 0 0</pose>\n'
        f"        <geometry><cylinder><radius>{radius:.6g}</radius><length>{width:.6g}</length></cylinder>"
        f"</geometry>\n        <material><diffuse>{color}</diffuse></material>\n      </visual>\n"
        f'      <visual name="{name}_spoke">\n'
        f"        <geometry><box><size>{1.6 * radius:.6g} {1.02 * width:.6g} {0.25 * radius:.6g}</size></box>"
        "</geometry>\n        <material><diffuse>0.9 0.9 0.9 1</diffuse></material>\n      </visual>\n"
        f'      <collision name="{name}_collision">\n'
        f"        <geometry><sphere><radius>{radius:.6g}</radius></sphere></geometry>\n"
        + _friction(config.friction)
        + "      </collision>\n    </link>\n"
    )


def _revolute(name: str, parent: str, child: str, axis: str, gains=None, effort: str = "-1") -> str:
    """A revolute joint; ``effort`` 0 means no actuator (Drake's SDFormat rule)."""
    controller = f'      <drake:controller_gains p="{gains.p:.6g}" d="{gains.d:.6g}"/>\n' if gains else ""
    return (
        f'    <joint name="{name}" type="revolute">\n      <parent>{parent}</parent>\n      <child>{child}</child>\n'
        f"      <axis>\n        <xyz>{axis}</xyz>\n"
        f"        <limit><lower>-1e16</lower><upper>1e16</upper><effort>{effort}</effort></limit>\n"
        f"      </axis>\n{controller}    </joint>\n"
    )


def rover_arm_sdf(geometry: RoverArmGeometry, config: MultibodyConfig) -> str:
    """The rover-mounted arm as SDFormat text (readable: one element per line)."""
    size = RoverDimensions.of(geometry, config)
    length, half_track = size.rover_length, size.track_width / 2
    chassis = (length, size.chassis_width, size.chassis_height)
    turret_height = size.arm_offset - 0.5 * LINK_THICKNESS
    parts = [
        '<?xml version="1.0"?>\n<sdf version="1.9" xmlns:drake="http://drake.mit.edu">\n',
        f'  <model name="{ROVER_MODEL}">\n',
        "    <!-- Generated by roverarm_drake.multibody.model from the scenario's geometry. -->\n",
        '    <link name="chassis">\n',
        _inertial(config.chassis_mass, _box_inertia(config.chassis_mass, *chassis), f"{-length / 2:.6g} 0 0 0 0 0"),
        '      <visual name="chassis_visual">\n',
        f"        <pose>{-length / 2:.6g} 0 0 0 0 0</pose>\n",
        f"        <geometry><box><size>{chassis[0]:.6g} {chassis[1]:.6g} {chassis[2]:.6g}</size></box></geometry>\n",
        "        <material><diffuse>0.85 0.55 0.15 1</diffuse></material>\n      </visual>\n",
        '      <visual name="turret_visual">\n',
        f"        <pose>0 0 {turret_height / 2:.6g} 0 0 0</pose>\n",
        f"        <geometry><cylinder><radius>{TURRET_RADIUS}</radius><length>{turret_height:.6g}</length>"
        "</cylinder></geometry>\n",
        "        <material><diffuse>0.3 0.3 0.3 1</diffuse></material>\n      </visual>\n",
        "    </link>\n",
        '    <frame name="P" attached_to="chassis"><pose relative_to="chassis">0 0 0 0 0 0</pose></frame>\n',
    ]
    for side, sign in zip(FRONT_SIDES, (1, -1), strict=True):
        knuckle = f"front_{side}_knuckle"
        mass = config.steering_knuckle_mass
        parts.append(
            f'    <link name="{knuckle}">\n      <pose relative_to="chassis">0 {sign * half_track:.6g} 0 0 0 0</pose>\n'
            + _inertial(mass, _box_inertia(mass, 0.01, 0.01, 0.01))
            + "    </link>\n"
        )
        parts.append(_revolute(f"front_{side}_steering", "chassis", knuckle, "0 0 1", config.steering_gains))
        wheel = f"front_{side}_wheel"
        parts.append(_wheel_link(wheel, f"0 {sign * half_track:.6g} 0 0 0 0", size, config, "0.15 0.15 0.15 1"))
        parts.append(_revolute(f"front_{side}_drive", knuckle, wheel, "0 1 0", config.drive_gains))
    for side, sign in zip(FRONT_SIDES, (1, -1), strict=True):
        wheel = f"rear_{side}_wheel"
        parts.append(
            _wheel_link(wheel, f"{-length:.6g} {sign * half_track:.6g} 0 0 0 0", size, config, "0.15 0.15 0.15 1")
        )
        parts.append(_revolute(f"rear_{side}_axle", "chassis", wheel, "0 1 0", effort="0"))
    parent, x = "chassis", 0.0
    for k, link_length in enumerate(size.link_lengths, start=1):
        link, mass = f"link_{k}", config.arm_link_mass
        parts.append(
            f'    <link name="{link}">\n'
            f'      <pose relative_to="chassis">{x:.6g} 0 {size.arm_offset:.6g} 0 0 0</pose>\n'
            + _inertial(
                mass, _box_inertia(mass, link_length, LINK_WIDTH, LINK_THICKNESS), f"{link_length / 2:.6g} 0 0 0 0 0"
            )
            + f'      <visual name="{link}_visual">\n        <pose>{link_length / 2:.6g} 0 0 0 0 0</pose>\n'
            f"        <geometry><box><size>{link_length:.6g} {LINK_WIDTH} {LINK_THICKNESS}</size></box></geometry>\n"
            f"        <material><diffuse>{0.2 + 0.15 * (k % 2):.2g} 0.45 0.85 1</diffuse></material>\n"
            "      </visual>\n" + "    </link>\n"
        )
        parts.append(_revolute(f"arm_joint_{k}", parent, link, "0 0 1", config.arm_gains))
        parent, x = link, x + link_length
    tip = f"{size.link_lengths[-1]:.6g} 0 0 0 0 0"
    parts.append(
        f'    <frame name="end_effector" attached_to="{parent}"><pose relative_to="{parent}">{tip}</pose></frame>\n'
    )
    parts.append("  </model>\n</sdf>\n")
    return "".join(parts)


def ground_sdf(config: MultibodyConfig) -> str:
    """A static box whose top face is the plane ``z = 0``, with the wheels' friction."""
    half = GROUND_THICKNESS / 2
    box = f"<box><size>{2 * GROUND_HALF_SIZE} {2 * GROUND_HALF_SIZE} {GROUND_THICKNESS}</size></box>"
    return (
        '<?xml version="1.0"?>\n<sdf version="1.9" xmlns:drake="http://drake.mit.edu">\n'
        f'  <model name="{GROUND_MODEL}">\n    <static>true</static>\n    <link name="ground">\n'
        f"      <pose>0 0 {-half} 0 0 0</pose>\n"
        f'      <visual name="ground_visual">\n        <geometry>{box}</geometry>\n'
        "        <material><diffuse>0.75 0.78 0.72 1</diffuse></material>\n      </visual>\n"
        f'      <collision name="ground_collision">\n        <geometry>{box}</geometry>\n'
        + _friction(config.friction)
        + "      </collision>\n    </link>\n  </model>\n</sdf>\n"
    )


def arm_link_names(geometry: RoverArmGeometry) -> list[str]:
    """``link_1 .. link_n``."""
    return [f"link_{k}" for k in range(1, geometry.num_links + 1)]


def rear_axle_offset(geometry: RoverArmGeometry) -> np.ndarray:
    """R in the chassis frame (at P): ``[-l, 0, 0]`` (m)."""
    return np.array([-geometry.rover_length, 0.0, 0.0])
