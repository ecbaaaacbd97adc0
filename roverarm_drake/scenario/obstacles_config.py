"""The scenario's ``obstacles:`` (tagged shapes with poses) and ``avoidance:`` (the distance rows' settings).

``obstacles:`` is a list of ``!Sphere {radius}``, ``!Box {size}`` and ``!Cylinder {radius, length}``, each
with an optional ``pose: {xyz, rpy}`` of its centre (Drake's axes: a cylinder's along z) and an optional
``name``. A planar scenario uses upright cylinders and boxes standing on the ground (``z`` half their
height). :func:`validate_obstacles` checks sizes and the avoidance settings; the planning step refuses a
start inside an obstacle (it needs the geometry queries).
"""

import math
import typing
from dataclasses import dataclass, field

import numpy as np
from pydrake.geometry import Box as DrakeBox
from pydrake.geometry import Cylinder as DrakeCylinder
from pydrake.geometry import Sphere as DrakeSphere
from pydrake.math import RigidTransform, RollPitchYaw

from roverarm_drake.model.collision import CollisionGeometry, Obstacle

_REQUIRED = {"required": True}


@dataclass
class ObstaclePose:
    """An obstacle's centre ``xyz`` (m) and orientation ``rpy`` (rad, about the fixed x, y, z axes) in the world."""

    xyz: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    rpy: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])


@dataclass
class Sphere:
    """A ball of ``radius`` (m)."""

    radius: float = field(default=math.nan, metadata=_REQUIRED)
    pose: ObstaclePose = field(default_factory=ObstaclePose)
    name: str = ""


@dataclass
class Box:
    """A box of edge lengths ``size`` ``[x, y, z]`` (m) along its pose's axes."""

    size: list[float] = field(default_factory=list, metadata=_REQUIRED)
    pose: ObstaclePose = field(default_factory=ObstaclePose)
    name: str = ""


@dataclass
class Cylinder:
    """A cylinder of ``radius`` and ``length`` (m) along its pose's z axis (upright at ``rpy = 0``)."""

    radius: float = field(default=math.nan, metadata=_REQUIRED)
    length: float = field(default=math.nan, metadata=_REQUIRED)
    pose: ObstaclePose = field(default_factory=ObstaclePose)
    name: str = ""


OBSTACLE_TYPES = (Sphere, Box, Cylinder)
#: An entry of ``obstacles:``.
ObstacleConfig = typing.Union[OBSTACLE_TYPES]  # noqa: UP007 - yaml_load_typed reads typing.Union


@dataclass
class AvoidanceConfig:
    """How the controller keeps the robot off the obstacles (docs/obstacles.md).

    Attributes:
        enabled: false runs the scenario without the distance rows (the distances are still logged).
        safety_distance: ``d_s`` (m): the smallest signed distance the rows keep.
        influence_distance: ``d_i > d_s`` (m): a pair farther than this has no row.
        max_weight: the row's task weight from ``d_s`` down.
        gain: ``k`` (1/s): the fastest approach ``-k (d - d_s)`` a row allows.
        damper_speed: ``xi`` (m/s): the ``qp`` solver's velocity damper, ``d dot >= -xi (d - d_s) / (d_i - d)``.
        link_radius: each link's capsule radius (m).
        body_width: the rover body box's width (m).
        body_length: its length (m); the drive's lever (R to P) when absent.
        arm_height: the arm's plane above the ground (m); the body box reaches up to it.
        self_collision: an arm of a model file's own pairs of non-adjacent links (those farther apart than
            ``safety_distance`` at the start): ``watch`` (their smallest distance in the summary, a collision
            below zero), ``rows`` (also distance rows, with ``enabled``), ``off``.
    """

    enabled: bool = True
    safety_distance: float = 0.02
    influence_distance: float = 0.1
    max_weight: float = 1e3
    gain: float = 2.0
    damper_speed: float = 0.1
    link_radius: float = 0.01
    body_width: float = 0.14
    body_length: float | None = None
    arm_height: float = 0.09
    self_collision: str = "watch"

    def collision_geometry(self) -> CollisionGeometry:
        """The robot's primitives' sizes."""
        return CollisionGeometry(self.link_radius, self.body_width, self.body_length, self.arm_height)


#: The values of ``avoidance.self_collision``.
SELF_COLLISION = ("watch", "rows", "off")
#: The refusal of obstacles on the multibody plant with an arm of a model file.
MULTIBODY_MODEL_ARM_REFUSAL = (
    "obstacles: on the multibody plant only with the planar arm (robot.link_lengths); "
    "an arm of a model file runs them on the kinematic plant (--plant kinematic)"
)


def obstacle_name(obstacle: ObstacleConfig, index: int) -> str:
    """The obstacle's ``name``, or ``obstacle_<index>``."""
    return obstacle.name or f"obstacle_{index}"


def to_obstacle(obstacle: ObstacleConfig, index: int) -> Obstacle:
    """The model's :class:`~roverarm_drake.model.collision.Obstacle` of an entry."""
    if isinstance(obstacle, Sphere):
        shape = DrakeSphere(obstacle.radius)
    elif isinstance(obstacle, Box):
        shape = DrakeBox(*obstacle.size)
    else:
        shape = DrakeCylinder(obstacle.radius, obstacle.length)
    pose = RigidTransform(RollPitchYaw(obstacle.pose.rpy), obstacle.pose.xyz)
    return Obstacle(obstacle_name(obstacle, index), shape, pose)


def _positive(value: object, name: str) -> None:
    if isinstance(value, bool) or not isinstance(value, int | float) or not (math.isfinite(value) and value > 0):
        raise ValueError(f"{name}: must be a finite number > 0 (m), got {value!r}")


def _finite_vector(values: object, name: str, size: int) -> None:
    array = np.asarray(values, float) if isinstance(values, list | tuple) else np.zeros(0)
    if array.shape != (size,) or not np.all(np.isfinite(array)):
        raise ValueError(f"{name}: expected {size} finite numbers, got {values!r}")


def validate_obstacles(obstacles: list[ObstacleConfig], avoidance: AvoidanceConfig) -> None:
    """Sizes > 0, finite poses, names unique, and the avoidance settings.

    Raises:
        ValueError: one line naming the field.
    """
    names = set()
    for k, obstacle in enumerate(obstacles):
        where = f"obstacles[{k}]"
        if isinstance(obstacle, Box):
            _finite_vector(obstacle.size, f"{where}.size", 3)
            for axis, value in zip("xyz", obstacle.size, strict=True):
                _positive(value, f"{where}.size ({axis})")
        else:
            _positive(obstacle.radius, f"{where}.radius")
        if isinstance(obstacle, Cylinder):
            _positive(obstacle.length, f"{where}.length")
        _finite_vector(obstacle.pose.xyz, f"{where}.pose.xyz", 3)
        _finite_vector(obstacle.pose.rpy, f"{where}.pose.rpy", 3)
        name = obstacle_name(obstacle, k)
        if name in names:
            raise ValueError(f"{where}.name: {name!r} is given twice")
        names.add(name)
    a = avoidance
    keys = ("influence_distance", "max_weight", "gain", "damper_speed", "link_radius", "body_width", "arm_height")
    for key in keys:
        _positive(getattr(a, key), f"avoidance.{key}")
    if a.body_length is not None:
        _positive(a.body_length, "avoidance.body_length")
    if a.self_collision not in SELF_COLLISION:
        raise ValueError(f"avoidance.self_collision: one of {', '.join(SELF_COLLISION)}, got {a.self_collision!r}")
    safety = a.safety_distance
    if isinstance(safety, bool) or not isinstance(safety, int | float) or not (math.isfinite(safety) and safety >= 0):
        raise ValueError(f"avoidance.safety_distance: must be a finite number >= 0 (m), got {safety!r}")
    if not a.influence_distance > safety:
        raise ValueError(
            f"avoidance.influence_distance: must exceed safety_distance ({safety} m), got {a.influence_distance}"
        )
