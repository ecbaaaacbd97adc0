"""The scenario's obstacles in the multibody plant's own SceneGraph, beside the robot's collision primitives.

The obstacles are anchored contact geometry of the ``MultibodyPlant`` (on its world body, with the proximity
and illustration roles): the rover and its arm touch them as they touch the ground. The robot's side of each
distance is the robot model's collision primitives (:func:`~roverarm_drake.model.collision.collision_primitives`:
the body box and a capsule a link of the planar arm), registered as collision geometry (proximity role only: the
rover's own visuals draw it) of the plant body that carries their model frame:

- frame 0, the body's (origin P on the ground, x along the rover): the body ``chassis``, whose origin is P at
  the wheels' radius above the ground;
- frame k, link k's (origin joint k on the ground, x along the link): the body ``link_k``, whose origin is joint
  k in the arm's plane, ``multibody.arm_height`` above the ground.

Each body is its model frame raised by that height, so a primitive's pose in its body is its pose in the frame
lowered by it. The primitives meet the obstacles only: the SceneGraph's collision filter excludes them from
each other (but the self-collision pairs of the plan), from the ground and from the plant's own geometry (the
wheels' contact spheres). The ``ObstacleDistances`` system then reads the plant's query port as it reads the
kinematic plant's SceneGraph, and its rows ``n^T J_C`` come from the robot model at the plant's measured
``q`` (:func:`~roverarm_drake.model.collision.point_jacobian` of the witness point).

The wheels are not among the primitives: their pairs with an obstacle are contact, neither rows nor logged
distances. An arm of a model file (on the rover or on its own base) has no mapping here: the obstacles of
such a scenario run on the kinematic plant.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from pydrake.geometry import CollisionFilterDeclaration, GeometryId, GeometrySet, Role, SceneGraph
from pydrake.math import RigidTransform
from pydrake.multibody.plant import CoulombFriction, MultibodyPlant

from roverarm_drake.model.collision import (
    BODY_FRAME,
    OBSTACLE_COLOUR,
    CollisionGeometry,
    Obstacle,
    collision_primitives,
)
from roverarm_drake.model.planar_arm import PlanarArm
from roverarm_drake.model.robot import RoverArm
from roverarm_drake.multibody.bases import base_of
from roverarm_drake.multibody.model import ROVER_MODEL
from roverarm_drake.scenario.multibody_config import MultibodyConfig, MultibodyConfigError
from roverarm_drake.scenario.obstacles_config import MULTIBODY_MODEL_ARM_REFUSAL
from roverarm_drake.scenario.schema import Scenario, ScenarioError


@dataclass(frozen=True)
class PlantObstacleGeometry:
    """What :func:`register_obstacle_geometry` registered in the plant, in the terms of ``ObstacleDistances``.

    Attributes:
        robot_geometry_ids: the robot's primitives' geometry ids, in the order of ``collision_primitives``.
        primitive_frames: each primitive's model frame (0 the body, k link k).
        primitive_names: each primitive's name (``body``, ``link_1`` ..).
        obstacle_geometry_ids: the obstacles' geometry ids, in their order.
    """

    robot_geometry_ids: tuple[GeometryId, ...]
    primitive_frames: tuple[int, ...]
    primitive_names: tuple[str, ...]
    obstacle_geometry_ids: tuple[GeometryId, ...]


def check_obstacle_plant(robot: RoverArm, geometry: CollisionGeometry, config: MultibodyConfig) -> None:
    """The robot model's primitives must fit the physical rover: the planar arm, in the rover's arm plane.

    Raises:
        MultibodyConfigError: one line naming the field.
    """
    if not isinstance(robot.arm, PlanarArm):
        raise MultibodyConfigError(MULTIBODY_MODEL_ARM_REFUSAL)
    if abs(geometry.arm_height - config.arm_height) > 1e-12:
        raise MultibodyConfigError(
            f"avoidance.arm_height: must equal the rover's arm plane on the multibody plant "
            f"(multibody.arm_height {config.arm_height:.6g} m), got {geometry.arm_height:.6g}"
        )


def check_multibody_obstacles(scenario: Scenario) -> None:
    """:func:`check_obstacle_plant` of a scenario for the multibody plant (nothing without obstacles).

    Raises:
        ScenarioError: one line naming ``obstacles`` (an arm of a model file) or ``avoidance.arm_height``.
    """
    if not scenario.obstacles:
        return
    if scenario.model_arm is not None:
        raise ScenarioError(MULTIBODY_MODEL_ARM_REFUSAL)
    try:
        config = base_of(scenario.geometry, scenario.multibody).config
        check_obstacle_plant(scenario.geometry, scenario.avoidance.collision_geometry(), config)
    except MultibodyConfigError as error:
        raise ScenarioError(str(error)) from None


def register_obstacle_geometry(
    plant: MultibodyPlant,
    robot: RoverArm,
    geometry: CollisionGeometry,
    obstacles: Sequence[Obstacle],
    config: MultibodyConfig,
) -> PlantObstacleGeometry:
    """Register, before ``Finalize``, the obstacles on the world body and the robot's primitives on the bodies of
    their frames (see the module's docstring), with ``config.friction`` as their Coulomb friction.

    ``config`` is the rover's (the base's defaults filled in: its wheel radius and arm height).

    Raises:
        MultibodyConfigError: :func:`check_obstacle_plant`.
    """
    check_obstacle_plant(robot, geometry, config)
    friction = CoulombFriction(config.friction, config.friction)
    rover = plant.GetModelInstanceByName(ROVER_MODEL)
    robot_ids, frames, names = [], [], []
    for primitive in collision_primitives(robot, geometry):
        if primitive.frame == BODY_FRAME:
            body, height = plant.GetBodyByName("chassis", rover), config.wheel_radius
        else:
            body, height = plant.GetBodyByName(f"link_{primitive.frame}", rover), config.arm_height
        pose = RigidTransform([0.0, 0.0, -height]) @ primitive.pose_in_frame
        robot_ids.append(plant.RegisterCollisionGeometry(body, pose, primitive.shape, primitive.name, friction))
        frames.append(primitive.frame)
        names.append(primitive.name)
    world = plant.world_body()
    obstacle_ids = []
    for obstacle in obstacles:
        name = f"obstacle_{obstacle.name}"
        obstacle_ids.append(plant.RegisterCollisionGeometry(world, obstacle.pose, obstacle.shape, name, friction))
        plant.RegisterVisualGeometry(world, obstacle.pose, obstacle.shape, name, OBSTACLE_COLOUR.rgba)
    return PlantObstacleGeometry(tuple(robot_ids), tuple(frames), tuple(names), tuple(obstacle_ids))


def filter_obstacle_collisions(
    plant: MultibodyPlant,
    scene_graph: SceneGraph,
    registered: PlantObstacleGeometry,
    self_pairs: Sequence[tuple[int, int]] = (),
) -> None:
    """After ``Finalize``: the primitives meet the obstacles only (and each other in ``self_pairs``, primitive
    indices); the obstacles do not meet the ground (both anchored)."""
    inspector = scene_graph.model_inspector()
    robot = GeometrySet(list(registered.robot_geometry_ids))
    obstacles = GeometrySet(list(registered.obstacle_geometry_ids))
    own = set(registered.robot_geometry_ids) | set(registered.obstacle_geometry_ids)
    others = [gid for gid in inspector.GetAllGeometryIds(Role.kProximity) if gid not in own]
    declaration = CollisionFilterDeclaration().ExcludeWithin(robot)
    if others:
        declaration.ExcludeBetween(robot, GeometrySet(others))
        welded = {body.index() for body in plant.GetBodiesWeldedTo(plant.world_body())}
        anchored = [gid for gid in others if plant.GetBodyFromFrameId(inspector.GetFrameId(gid)).index() in welded]
        if anchored:
            declaration.ExcludeBetween(obstacles, GeometrySet(anchored))
    ids = registered.robot_geometry_ids
    for a, b in self_pairs:
        declaration.AllowBetween(GeometrySet([ids[a]]), GeometrySet([ids[b]]))
    scene_graph.collision_filter_manager().Apply(declaration)
