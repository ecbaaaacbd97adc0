"""ObstacleDistances: the robot-obstacle signed distances of a SceneGraph and their Jacobians in ``q``."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from pydrake.common.value import Value
from pydrake.geometry import GeometryId, QueryObject, Shape, SignedDistancePair
from pydrake.systems.framework import Context, LeafSystem, ValueProducer

from roverarm_drake.control.avoidance import DistanceRows
from roverarm_drake.model.collision import (
    Obstacle,
    closed_form,
    distance_row,
    in_world,
    point_jacobian,
    witness_points,
)
from roverarm_drake.model.robot import RoverArm

#: Entries of ``obstacle_distances`` per obstacle: the distance, the primitive's index, the witness point's x, y.
ENTRIES_PER_OBSTACLE = 4


def _distance(pair: SignedDistancePair) -> float:
    return pair.distance


class ObstacleDistances(LeafSystem):
    """Every robot-obstacle pair's signed distance from ``QueryObject.ComputeSignedDistancePairwiseClosestPoints``,
    and for the pairs closer than ``influence_distance`` the distance rows of the controller.

    A pair's row is ``n^T J_C``: ``n`` the unit normal of the pair (from the obstacle to the robot, Drake's
    ``nhat_BA_W`` turned so), ``J_C`` the planar Jacobian of the robot's witness point, fixed in its
    primitive's frame (:func:`~roverarm_drake.model.collision.point_jacobian`: planar, or spatial for a model
    file's arm); the obstacle's witness point does not move. The pairs inside the influence distance have their
    witness points refined (:func:`~roverarm_drake.model.collision.witness_points`) but where Drake's
    distance is closed-form (:func:`~roverarm_drake.model.collision.closed_form`). The primitives' shapes and
    the obstacles (shapes and poses ``X_WO``, as registered in the SceneGraph) are given at construction, each
    pair's part read once there. Evaluated when read (a cache entry per state).

    Input ports:
        configuration: ``q`` (m, rad), size of the robot's ``q``.
        query: the SceneGraph's query object (abstract ``QueryObject``).

    Output ports:
        distance_rows: the pairs inside the influence distance (abstract
            :class:`~roverarm_drake.control.avoidance.DistanceRows`).
        obstacle_distances: for each obstacle ``[d, primitive, x, y]``: the smallest signed distance to the
            robot (m), the index of the robot's primitive there, and that primitive's witness point (m), size
            4 per obstacle.
        self_collision_distance: with ``self_collision``, ``[d, a, b]``: the smallest signed distance of the
            robot's own pairs that the SceneGraph does not filter out (m) and the indices of its two primitives
            (with ``self_collision_rows`` their rows ``n^T (J_Ca - J_Cb)``, ``n`` from b to a, join
            ``distance_rows``, named ``(a's name, b's name)``), size 3.
    """

    def __init__(
        self,
        robot: RoverArm,
        robot_geometry_ids: Sequence[GeometryId],
        primitive_frames: Sequence[int],
        primitive_names: Sequence[str],
        primitive_shapes: Sequence[Shape],
        obstacle_geometry_ids: Sequence[GeometryId],
        obstacles: Sequence[Obstacle],
        influence_distance: float,
        self_collision: bool = False,
        self_collision_rows: bool = False,
    ) -> None:
        super().__init__()
        self._robot = robot
        self._frames = list(primitive_frames)
        self._primitive_names = list(primitive_names)
        self._primitive_shapes = list(primitive_shapes)
        self._obstacles = list(obstacles)
        self._obstacle_names = [obstacle.name for obstacle in self._obstacles]
        self._influence = float(influence_distance)
        # Each pair's part, read once here (the geometry does not change), under both orders of its ids:
        # (robot first, primitive, obstacle, refined) for a robot-obstacle pair, (primitive a, primitive b) for
        # the robot's own (in Drake's order of the two).
        self._pair_of: dict[tuple[GeometryId, GeometryId], tuple] = {}
        for primitive, (robot_id, shape) in enumerate(zip(robot_geometry_ids, self._primitive_shapes, strict=True)):
            for obstacle, (obstacle_id, placed) in enumerate(zip(obstacle_geometry_ids, self._obstacles, strict=True)):
                refined = not closed_form(shape, placed.shape)
                self._pair_of[(robot_id, obstacle_id)] = (True, primitive, obstacle, refined)
                self._pair_of[(obstacle_id, robot_id)] = (False, primitive, obstacle, refined)
            for other, other_id in enumerate(robot_geometry_ids):
                if other != primitive:
                    self._pair_of[(robot_id, other_id)] = (primitive, other)
        # The obstacles' poses X_WO as R and p, for a point of theirs in the world (anchored: fixed).
        self._obstacle_frames = [
            (obstacle.pose.rotation().matrix(), obstacle.pose.translation()) for obstacle in self._obstacles
        ]
        self._self_collision = bool(self_collision)
        self._self_rows = bool(self_collision_rows)
        self._configuration_port = self.DeclareVectorInputPort("configuration", robot.num_configurations)
        self._query_port = self.DeclareAbstractInputPort("query", Value[QueryObject]())
        self._pairs_cache = self.DeclareCacheEntry(
            "the robot-obstacle pairs",
            ValueProducer(allocate=Value[object]().Clone, calc=self._make_calc_pairs()),
            prerequisites_of_calc={self._configuration_port.ticket(), self._query_port.ticket()},
        )
        pairs_of = self._pairs_cache.EvalAbstract
        self.DeclareAbstractOutputPort(
            "distance_rows",
            lambda: Value[object](),
            lambda context, output: output.set_value(pairs_of(context).get_value()[0]),
            prerequisites_of_calc={self._pairs_cache.ticket()},
        )
        self.DeclareVectorOutputPort(
            "obstacle_distances",
            ENTRIES_PER_OBSTACLE * len(self._obstacle_names),
            lambda context, output: output.SetFromVector(pairs_of(context).get_value()[1]),
            prerequisites_of_calc={self._pairs_cache.ticket()},
        )
        if self._self_collision:
            self.DeclareVectorOutputPort(
                "self_collision_distance",
                3,
                lambda context, output: output.SetFromVector(pairs_of(context).get_value()[2]),
                prerequisites_of_calc={self._pairs_cache.ticket()},
            )

    @property
    def obstacle_names(self) -> list[str]:
        """The obstacles' names, in the order of ``obstacle_distances``."""
        return list(self._obstacle_names)

    @property
    def primitive_names(self) -> list[str]:
        """The robot's primitives' names, by the index ``obstacle_distances`` gives."""
        return list(self._primitive_names)

    def _make_calc_pairs(self):
        """The pairs entry's calc, with the system's parts bound once (the hot path of the distance rows)."""
        configuration_of, query_of = self._configuration_port.Eval, self._query_port.Eval
        influence, pair_of, robot, frames = self._influence, self._pair_of, self._robot, self._frames
        shapes, obstacles, obstacle_frames = self._primitive_shapes, self._obstacles, self._obstacle_frames
        primitive_names, obstacle_names, size = self._primitive_names, self._obstacle_names, robot.num_configurations
        self_collision, self_pair = self._self_collision, self._self_pair

        def calc(context: Context, value) -> None:
            query = query_of(context)
            nearest = [[math.inf, -1.0, math.inf, math.inf] for _ in obstacles]
            nearest_self = [math.inf, -1.0, -1.0]
            distances, rows, names = [], [], []
            q = None
            # Nearest first: a farther pair outside the influence distance is not the obstacle's nearest either.
            for pair in sorted(query.ComputeSignedDistancePairwiseClosestPoints(math.inf), key=_distance):
                part = pair_of.get((pair.id_A, pair.id_B))
                if part is None:
                    continue  # not a pair of the robot's primitives and the obstacles
                distance = pair.distance
                if len(part) == 2:
                    if self_collision and (distance < influence or distance < nearest_self[0]):
                        if q is None:
                            q = configuration_of(context)
                        self_pair(q, query, pair, part, nearest_self, distances, rows, names)
                    continue
                robot_first, primitive, obstacle, refined = part
                if distance >= influence and distance >= nearest[obstacle][0]:
                    continue  # neither a row nor the obstacle's nearest so far
                if robot_first:
                    robot_id, p_robot, p_obstacle = pair.id_A, pair.p_ACa, pair.p_BCb
                else:
                    robot_id, p_robot, p_obstacle = pair.id_B, pair.p_BCb, pair.p_ACa
                pose = query.GetPoseInWorld(robot_id)
                # A row's pair without Drake's closed form; the others' GJK distances are accurate to ~1e-6 m.
                if refined and 0 < distance < influence:
                    placed = obstacles[obstacle]
                    rotation, translation = obstacle_frames[obstacle]
                    on_obstacle = np.dot(rotation, p_obstacle) + translation
                    point, on_obstacle = witness_points(shapes[primitive], pose, placed.shape, placed.pose, on_obstacle)
                    gap = point - on_obstacle
                    distance = math.sqrt(np.dot(gap, gap))
                    normal = gap / distance
                else:
                    point = in_world(pose, p_robot)
                    normal = pair.nhat_BA_W if robot_first else -pair.nhat_BA_W
                if distance < nearest[obstacle][0]:
                    nearest[obstacle] = [distance, primitive, point[0], point[1]]
                if distance < influence:
                    if q is None:
                        q = configuration_of(context)
                    distances.append(distance)
                    rows.append(distance_row(robot, q, frames[primitive], point, normal))
                    names.append((primitive_names[primitive], obstacle_names[obstacle]))
            jacobian = np.array(rows, float).reshape(len(rows), size)
            found = DistanceRows(np.array(distances, float), jacobian, tuple(names))
            value.set_value((found, np.array(nearest, float).reshape(-1), np.array(nearest_self, float)))

        return calc

    def _self_pair(self, q, query, pair, part, nearest_self, distances, rows, names) -> None:
        """A pair of the robot's own primitives: ``d dot = n^T (J_Ca - J_Cb) q dot``, ``n`` from b to a."""
        a, b = part
        distance = pair.distance
        if distance < nearest_self[0]:
            nearest_self[:] = [distance, a, b]
        if distance >= self._influence or not self._self_rows:
            return
        pose_a, pose_b = query.GetPoseInWorld(pair.id_A), query.GetPoseInWorld(pair.id_B)
        point_a, point_b, normal = in_world(pose_a, pair.p_ACa), in_world(pose_b, pair.p_BCb), pair.nhat_BA_W
        shape_a, shape_b = self._primitive_shapes[a], self._primitive_shapes[b]
        if distance > 0 and not closed_form(shape_a, shape_b):
            point_a, point_b = witness_points(shape_a, pose_a, shape_b, pose_b, point_b)
            distance = float(np.linalg.norm(point_a - point_b))
            normal = (point_a - point_b) / distance
            nearest_self[0] = min(nearest_self[0], distance)
        jacobian = point_jacobian(self._robot, q, self._frames[a], point_a) - point_jacobian(
            self._robot, q, self._frames[b], point_b
        )
        distances.append(distance)
        rows.append(normal[: len(jacobian)] @ jacobian)
        names.append((self._primitive_names[a], self._primitive_names[b]))
