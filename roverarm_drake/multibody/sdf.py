"""SDFormat pieces every generated rover shares: inertials, wheels, joints, the chassis with its turret, the arm.

Frames: x forward, y left, z up; the chassis frame's origin is P, the arm's mount, at
axle height. Numbers are written with six significant digits, one element per line.
"""

from __future__ import annotations

from dataclasses import dataclass

from roverarm_drake.model.robot import RoverArm
from roverarm_drake.scenario.multibody_config import MultibodyConfig, PdGains

#: Thickness (z) and width (y) of an arm link (m).
LINK_THICKNESS, LINK_WIDTH = 0.01, 0.012
#: Radius of the turret that carries the arm at P (m).
TURRET_RADIUS = 0.012
#: Lateral clearance between the chassis and each wheel (m).
WHEEL_CLEARANCE = 0.005
#: Colour of a tyre.
TYRE_COLOR = "0.15 0.15 0.15 1"


@dataclass(frozen=True)
class RoverDimensions:
    """Sizes derived from the geometry and the config (m).

    Attributes:
        rover_length: the drive's lever, from the axle that cannot slip sideways (R) to P.
        link_lengths: l_1..l_n of the planar arm (empty for an arm of a model file).
        wheel_radius, wheel_width, track_width: of the rover's wheels.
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
    def of(cls, geometry: RoverArm, config: MultibodyConfig) -> RoverDimensions:
        """The model's sizes for ``geometry`` and ``config`` (wheel sizes as the config has them)."""
        return cls(
            rover_length=geometry.rover_length,
            link_lengths=tuple(getattr(geometry.arm, "link_lengths", ())),  # none: an arm of a model file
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
    def chassis_bottom(self) -> float:
        """Height of the chassis box's bottom above the ground at rest (m)."""
        return self.wheel_radius - 0.5 * self.chassis_height

    @property
    def arm_offset(self) -> float:
        """Height of the arm plane above P (m)."""
        return self.arm_height - self.wheel_radius


def box_inertia(mass: float, x: float, y: float, z: float) -> tuple[float, float, float]:
    """A box's ``(Ixx, Iyy, Izz)`` about its centre."""
    return (mass * (y * y + z * z) / 12, mass * (x * x + z * z) / 12, mass * (x * x + y * y) / 12)


def cylinder_y_inertia(mass: float, radius: float, width: float) -> tuple[float, float, float]:
    """A cylinder whose axis is y: ``(Ixx, Iyy, Izz)`` about its centre."""
    transverse = mass * (3 * radius * radius + width * width) / 12
    return (transverse, mass * radius * radius / 2, transverse)


def inertial(mass: float, moments: tuple[float, float, float], pose: str = "0 0 0 0 0 0") -> str:
    """An ``<inertial>`` element with a diagonal inertia."""
    ixx, iyy, izz = moments
    return (
        f"      <inertial>\n        <pose>{pose}</pose>\n        <mass>{mass:.6g}</mass>\n"
        f"        <inertia><ixx>{ixx:.6g}</ixx><iyy>{iyy:.6g}</iyy><izz>{izz:.6g}</izz>"
        "<ixy>0</ixy><ixz>0</ixz><iyz>0</iyz></inertia>\n      </inertial>\n"
    )


def friction(mu: float) -> str:
    """Drake's proximity properties with Coulomb friction ``mu`` (static = dynamic)."""
    return (
        "        <drake:proximity_properties>\n"
        f"          <drake:mu_dynamic>{mu:.6g}</drake:mu_dynamic>\n"
        f"          <drake:mu_static>{mu:.6g}</drake:mu_static>\n"
        "        </drake:proximity_properties>\n"
    )


def wheel_link(name: str, pose: str, size: RoverDimensions, config: MultibodyConfig, color: str = TYRE_COLOR) -> str:
    """A wheel: a cylinder to see, a sphere of the wheel radius to collide (one contact point)."""
    radius, width = size.wheel_radius, size.wheel_width
    return (
        f'    <link name="{name}">\n      <pose relative_to="chassis">{pose}</pose>\n'
        + inertial(config.wheel_mass, cylinder_y_inertia(config.wheel_mass, radius, width))
        + f'      <visual name="{name}_visual">\n        <pose>0 0 0 1.5707963268 0 0</pose>\n'
        f"        <geometry><cylinder><radius>{radius:.6g}</radius><length>{width:.6g}</length></cylinder>"
        f"</geometry>\n        <material><diffuse>{color}</diffuse></material>\n      </visual>\n"
        f'      <visual name="{name}_spoke">\n'
        f"        <geometry><box><size>{1.6 * radius:.6g} {1.02 * width:.6g} {0.25 * radius:.6g}</size></box>"
        "</geometry>\n        <material><diffuse>0.9 0.9 0.9 1</diffuse></material>\n      </visual>\n"
        f'      <collision name="{name}_collision">\n'
        f"        <geometry><sphere><radius>{radius:.6g}</radius></sphere></geometry>\n"
        + friction(config.friction)
        + "      </collision>\n    </link>\n"
    )


def revolute(name: str, parent: str, child: str, axis: str, gains: PdGains | None = None, effort: str = "-1") -> str:
    """A revolute joint; ``effort`` 0 means no actuator (Drake's SDFormat rule)."""
    controller = f'      <drake:controller_gains p="{gains.p:.6g}" d="{gains.d:.6g}"/>\n' if gains else ""
    return (
        f'    <joint name="{name}" type="revolute">\n      <parent>{parent}</parent>\n      <child>{child}</child>\n'
        f"      <axis>\n        <xyz>{axis}</xyz>\n"
        f"        <limit><lower>-1e16</lower><upper>1e16</upper><effort>{effort}</effort></limit>\n"
        f"      </axis>\n{controller}    </joint>\n"
    )


def chassis_link(size: RoverDimensions, config: MultibodyConfig, rear: float, front: float, extra: str = "") -> str:
    """The chassis box from ``x = rear`` to ``x = front`` (m, in the frame at P), the turret at P,
    then ``extra`` (more visuals or collisions of the chassis), and the frame ``P``."""
    length, centre = front - rear, 0.5 * (front + rear)
    chassis = (length, size.chassis_width, size.chassis_height)
    turret_height = size.arm_offset - 0.5 * LINK_THICKNESS
    return "".join(
        [
            '    <link name="chassis">\n',
            inertial(config.chassis_mass, box_inertia(config.chassis_mass, *chassis), f"{centre:.6g} 0 0 0 0 0"),
            '      <visual name="chassis_visual">\n',
            f"        <pose>{centre:.6g} 0 0 0 0 0</pose>\n",
            f"        <geometry><box><size>{chassis[0]:.6g} {chassis[1]:.6g} {chassis[2]:.6g}</size></box>"
            "</geometry>\n",
            "        <material><diffuse>0.85 0.55 0.15 1</diffuse></material>\n      </visual>\n",
            '      <visual name="turret_visual">\n',
            f"        <pose>0 0 {turret_height / 2:.6g} 0 0 0</pose>\n",
            f"        <geometry><cylinder><radius>{TURRET_RADIUS}</radius><length>{turret_height:.6g}</length>"
            "</cylinder></geometry>\n",
            "        <material><diffuse>0.3 0.3 0.3 1</diffuse></material>\n      </visual>\n",
            extra,
            "    </link>\n",
            '    <frame name="P" attached_to="chassis"><pose relative_to="chassis">0 0 0 0 0 0</pose></frame>\n',
        ]
    )


def arm(size: RoverDimensions, config: MultibodyConfig) -> str:
    """``link_1 .. link_n`` on ``arm_joint_k`` about vertical axes (joint 1 at P), and the ``end_effector`` frame."""
    parts = []
    parent, x = "chassis", 0.0
    for k, link_length in enumerate(size.link_lengths, start=1):
        link, mass = f"link_{k}", config.arm_link_mass
        parts.append(
            f'    <link name="{link}">\n'
            f'      <pose relative_to="chassis">{x:.6g} 0 {size.arm_offset:.6g} 0 0 0</pose>\n'
            + inertial(
                mass, box_inertia(mass, link_length, LINK_WIDTH, LINK_THICKNESS), f"{link_length / 2:.6g} 0 0 0 0 0"
            )
            + f'      <visual name="{link}_visual">\n        <pose>{link_length / 2:.6g} 0 0 0 0 0</pose>\n'
            f"        <geometry><box><size>{link_length:.6g} {LINK_WIDTH} {LINK_THICKNESS}</size></box></geometry>\n"
            f"        <material><diffuse>{0.2 + 0.15 * (k % 2):.2g} 0.45 0.85 1</diffuse></material>\n"
            "      </visual>\n" + "    </link>\n"
        )
        parts.append(revolute(f"arm_joint_{k}", parent, link, "0 0 1", config.arm_gains))
        parent, x = link, x + link_length
    tip = f"{size.link_lengths[-1]:.6g} 0 0 0 0 0"
    parts.append(
        f'    <frame name="end_effector" attached_to="{parent}"><pose relative_to="{parent}">{tip}</pose></frame>\n'
    )
    return "".join(parts)
