"""The robot's collision primitives and the obstacles, and the planar Jacobian of a point on the robot.

The rover's body is a box from the ground up to the arm's plane, centred between R and P (the drive's
lever behind P) and turned with the heading; each link of the planar arm is a capsule in the arm's
plane (height ``arm_height``) from its joint to the next. Every primitive is fixed in one frame: the
body's frame turns with ``phi`` about P, link k's frame with ``phi + theta_1 + .. + theta_k`` about
joint k. A point fixed in frame ``f`` at world position ``p`` then moves with

    d p / d x_P = [1, 0],  d p / d y_P = [0, 1],  d p / d phi = perp(p - P),
    d p / d theta_j = perp(p - joint_j) for j <= k (0 after k),   perp([x, y]) = [-y, x]

(:func:`point_jacobian`), the rows a signed distance's witness point needs: ``d dot = n^T J_C q dot``.
Obstacles are Drake shapes anchored in the world (:class:`Obstacle`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from pydrake.geometry import (
    Box,
    Capsule,
    CollisionFilterDeclaration,
    Cylinder,
    FramePoseVector,
    GeometryFrame,
    GeometryId,
    GeometryInstance,
    GeometrySet,
    IllustrationProperties,
    ProximityProperties,
    Rgba,
    SceneGraph,
    Shape,
    Sphere,
)
from pydrake.math import RigidTransform, RotationMatrix

from roverarm_drake.model.planar_arm import PlanarArm
from roverarm_drake.model.robot import RoverArm

#: The frame of the rover's body (the frame of link k is ``k``, from 1).
BODY_FRAME = 0


@dataclass(frozen=True)
class CollisionGeometry:
    """The sizes of the robot's collision primitives (m).

    Attributes:
        link_radius: each link's capsule radius.
        body_width: the body box's width, across the rover's axis.
        body_length: the body box's length along the axis; None: the drive's lever (R to P), which
            must then be > 0.
        arm_height: the arm's plane above the ground; the body box reaches from the ground up to it.
    """

    link_radius: float = 0.01
    body_width: float = 0.14
    body_length: float | None = None
    arm_height: float = 0.09

    def length_of_body(self, robot: RoverArm) -> float:
        """The body box's length (m): ``body_length``, or the drive's lever."""
        return float(getattr(robot.drive, "lever", 0.0)) if self.body_length is None else float(self.body_length)


@dataclass(frozen=True)
class CollisionPrimitive:
    """One primitive of the robot: its name, its Drake shape, its frame (:data:`BODY_FRAME` or a link
    number from 1) and its pose in that frame."""

    name: str
    shape: Shape
    frame: int
    pose_in_frame: RigidTransform


@dataclass(frozen=True)
class Obstacle:
    """A shape anchored in the world: its name, its Drake shape and its pose ``X_WO``."""

    name: str
    shape: Shape
    pose: RigidTransform


def _planar_arm(robot: RoverArm) -> PlanarArm:
    if not isinstance(robot.arm, PlanarArm):
        raise ValueError("obstacles: the robot's collision geometry needs the planar arm (robot.link_lengths)")
    return robot.arm


def collision_primitives(robot: RoverArm, geometry: CollisionGeometry) -> list[CollisionPrimitive]:
    """The body box and one capsule a link, each in its frame: the body's origin is at P, its x axis
    along the rover; link k's origin is at joint k, its x axis along the link. A capsule's axis is its
    frame's z axis in Drake, so it is turned onto x."""
    arm = _planar_arm(robot)
    length = geometry.length_of_body(robot)
    height = geometry.arm_height
    body = CollisionPrimitive(
        "body",
        Box(length, geometry.body_width, height),
        BODY_FRAME,
        RigidTransform([-0.5 * length, 0.0, 0.5 * height]),
    )
    onto_x = RotationMatrix.MakeYRotation(math.pi / 2)
    links = [
        CollisionPrimitive(
            f"link_{k}",
            Capsule(geometry.link_radius, link_length),
            k,
            RigidTransform(onto_x, [0.5 * link_length, 0.0, height]),
        )
        for k, link_length in enumerate(arm.link_lengths, start=1)
    ]
    return [body, *links]


def frame_origins_and_angles(robot: RoverArm, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The planar pose of every frame at float ``q``: origins (frames 0..n: P, then joint k for link k),
    shape (n + 1, 2), m, and angles (``phi``, then each link's world angle), rad."""
    arm = _planar_arm(robot)
    layout = robot.layout
    q = np.asarray(q, float)
    points = arm.points(q, layout)
    origins = np.vstack([points[:1], points[:-1]])
    angles = np.concatenate([[q[layout.heading]], arm.absolute_link_angles(q, layout)])
    return origins, angles


def frame_poses(robot: RoverArm, q: np.ndarray) -> list[RigidTransform]:
    """``X_WF`` of every frame (body, then link 1..n) at ``q``, on the ground plane."""
    origins, angles = frame_origins_and_angles(robot, q)
    return [
        RigidTransform(RotationMatrix.MakeZRotation(angle), [x, y, 0.0])
        for (x, y), angle in zip(origins.tolist(), angles.tolist(), strict=True)
    ]


def point_jacobian(robot: RoverArm, q: np.ndarray, frame: int, point: np.ndarray) -> np.ndarray:
    """``d p / d q`` of a point fixed in ``frame`` at world position ``point`` (its x and y; m), shape
    (2, size of q): the rows of the module's docstring."""
    layout = robot.layout
    origins, _ = frame_origins_and_angles(robot, q)
    p = np.asarray(point, float)[:2]
    jacobian = np.zeros((2, layout.num_configurations))
    jacobian[0, layout.x] = jacobian[1, layout.y] = 1.0
    lever = p - origins[0]
    jacobian[:, layout.heading] = [-lever[1], lever[0]]
    for j in range(1, frame + 1):
        lever = p - origins[j]
        jacobian[:, layout.joint(j)] = [-lever[1], lever[0]]
    return jacobian


def closest_point(shape: Shape, pose: RigidTransform, point: np.ndarray) -> np.ndarray:
    """The point of the solid ``shape`` at ``pose`` (``X_WG``) nearest to the world ``point`` (``point``
    itself inside): a sphere, a box, a capsule or a cylinder (Drake's axes: a capsule's and a cylinder's
    along z)."""
    local = pose.inverse() @ np.asarray(point, float)
    if isinstance(shape, Sphere):
        nearest = _onto_ball(local, np.zeros(3), shape.radius())
    elif isinstance(shape, Box):
        nearest = np.clip(local, -0.5 * shape.size(), 0.5 * shape.size())
    elif isinstance(shape, Capsule):
        half = 0.5 * shape.length()
        nearest = _onto_ball(local, np.array([0.0, 0.0, min(max(local[2], -half), half)]), shape.radius())
    elif isinstance(shape, Cylinder):
        radial = math.hypot(local[0], local[1])
        scale = min(1.0, shape.radius() / radial) if radial > 0 else 1.0
        half = 0.5 * shape.length()
        nearest = np.array([scale * local[0], scale * local[1], min(max(local[2], -half), half)])
    else:
        raise ValueError(f"closest_point: no {type(shape).__name__}")
    return pose @ nearest


def _onto_ball(point: np.ndarray, centre: np.ndarray, radius: float) -> np.ndarray:
    offset = point - centre
    length = float(np.linalg.norm(offset))
    return point if length <= radius else centre + offset * (radius / length)


#: Alternating projections of :func:`refined_witness_points`: at most this many, to this change (m).
REFINEMENT_STEPS = 100
REFINEMENT_TOLERANCE = 1e-15


def refined_witness_points(
    shape_a: Shape, pose_a: RigidTransform, shape_b: Shape, pose_b: RigidTransform, point_b: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The closest points of two disjoint convex solids, from a point near ``b``'s witness point by
    alternating projections (:func:`closest_point`), which converge to a closest pair for disjoint
    convex sets. Drake's signed distances of pairs without a closed form (GJK: a capsule or a cylinder
    beside a box, a capsule beside a cylinder) are accurate, their witness points to about 1e-3 m; these
    are accurate to rounding, so that ``n^T J_C`` is the distance's gradient."""
    on_b = np.asarray(point_b, float)
    on_a = closest_point(shape_a, pose_a, on_b)
    for _ in range(REFINEMENT_STEPS):
        next_b = closest_point(shape_b, pose_b, on_a)
        next_a = closest_point(shape_a, pose_a, next_b)
        change = max(float(np.abs(next_a - on_a).max()), float(np.abs(next_b - on_b).max()))
        on_a, on_b = next_a, next_b
        if change <= REFINEMENT_TOLERANCE:
            break
    return on_a, on_b


#: The colours of the illustration role: the robot's primitives and the obstacles.
ROBOT_COLOUR = Rgba(0.2, 0.4, 0.8, 1.0)
OBSTACLE_COLOUR = Rgba(0.55, 0.35, 0.2, 1.0)


@dataclass(frozen=True)
class RegisteredScene:
    """What :func:`register_scene` registered: the source, the frames (body, link 1..n), the robot's
    primitives (with their geometry ids, in order) and the obstacles' geometry ids."""

    source_id: object
    frames: tuple
    primitives: tuple[CollisionPrimitive, ...]
    robot_ids: tuple[GeometryId, ...]
    obstacle_ids: tuple[GeometryId, ...]

    def frame_pose_vector(
        self, robot: RoverArm, q: np.ndarray, poses: FramePoseVector | None = None
    ) -> FramePoseVector:
        """The frames' poses at ``q`` (into ``poses`` when given)."""
        poses = FramePoseVector() if poses is None else poses
        for frame, pose in zip(self.frames, frame_poses(robot, q), strict=True):
            poses.set_value(frame, pose)
        return poses


def _instance(pose: RigidTransform, shape: Shape, name: str, colour: Rgba) -> GeometryInstance:
    instance = GeometryInstance(pose, shape, name)
    instance.set_proximity_properties(ProximityProperties())
    illustration = IllustrationProperties()
    illustration.AddProperty("phong", "diffuse", colour)
    instance.set_illustration_properties(illustration)
    return instance


def register_scene(
    scene_graph: SceneGraph, robot: RoverArm, geometry: CollisionGeometry, obstacles: Sequence[Obstacle]
) -> RegisteredScene:
    """Register the robot's primitives on frames of a new source ``rover_arm`` and the obstacles as anchored
    geometry, with the proximity and illustration roles; the robot's own pairs are filtered out."""
    primitives = tuple(collision_primitives(robot, geometry))
    source_id = scene_graph.RegisterSource("rover_arm")
    names = ["body", *(f"link_{k}" for k in range(1, robot.num_links + 1))]
    frames = tuple(scene_graph.RegisterFrame(source_id, GeometryFrame(name)) for name in names)
    robot_ids = tuple(
        scene_graph.RegisterGeometry(
            source_id, frames[p.frame], _instance(p.pose_in_frame, p.shape, p.name, ROBOT_COLOUR)
        )
        for p in primitives
    )
    obstacle_ids = tuple(
        scene_graph.RegisterAnchoredGeometry(source_id, _instance(o.pose, o.shape, o.name, OBSTACLE_COLOUR))
        for o in obstacles
    )
    scene_graph.collision_filter_manager().Apply(CollisionFilterDeclaration().ExcludeWithin(GeometrySet(robot_ids)))
    return RegisteredScene(source_id, frames, primitives, robot_ids, obstacle_ids)


def nearest_pair_at(
    robot: RoverArm, geometry: CollisionGeometry, obstacles: Sequence[Obstacle], q: np.ndarray
) -> tuple[float, str, str]:
    """The smallest signed distance (m) between the robot at ``q`` and the obstacles, from a SceneGraph of
    its own, with the primitive's and the obstacle's names (``inf`` and empty names without obstacles)."""
    scene_graph = SceneGraph()
    scene = register_scene(scene_graph, robot, geometry, obstacles)
    context = scene_graph.CreateDefaultContext()
    scene_graph.get_source_pose_port(scene.source_id).FixValue(context, scene.frame_pose_vector(robot, q))
    query = scene_graph.get_query_output_port().Eval(context)
    names = {gid: p.name for gid, p in zip(scene.robot_ids, scene.primitives, strict=True)}
    names.update({gid: o.name for gid, o in zip(scene.obstacle_ids, obstacles, strict=True)})
    best = (math.inf, "", "")
    for pair in query.ComputeSignedDistancePairwiseClosestPoints(math.inf):
        robot_id, other = (pair.id_A, pair.id_B) if pair.id_A in scene.robot_ids else (pair.id_B, pair.id_A)
        if pair.distance < best[0]:
            best = (pair.distance, names[robot_id], names[other])
    return best
