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
    AnchoredWitnessPoints,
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


def _first(entry: tuple[float, SignedDistancePair]) -> float:
    return entry[0]


class ObstacleDistances(LeafSystem):
    """Every robot-obstacle pair's signed distance from ``QueryObject.ComputeSignedDistancePairwiseClosestPoints``,
    and for the pairs closer than ``influence_distance`` the distance rows of the controller.

    A pair's row is ``n^T J_C``: ``n`` the unit normal of the pair (from the obstacle to the robot, Drake's
    ``nhat_BA_W`` turned so), ``J_C`` the planar Jacobian of the robot's witness point, fixed in its
    primitive's frame (:func:`~roverarm_drake.model.collision.distance_row`: planar, or spatial for a model
    file's arm); the obstacle's witness point does not move. The pairs inside the influence distance have their
    witness points refined (:class:`~roverarm_drake.model.collision.AnchoredWitnessPoints`) but where Drake's
    distance is closed-form (:func:`~roverarm_drake.model.collision.closed_form`). The primitives' shapes and
    the obstacles (shapes and poses ``X_WO``, as registered in the SceneGraph) are given at construction, each
    pair's part read once there.

    Two cache entries, each evaluated when read: the rows from a query with ``max_distance`` the influence
    distance (Drake reports no farther pair: the controller's path), and the nearest pairs of the two vector
    outputs from a query of every pair (their pairs inside the influence distance taken from the rows' entry).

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
        # (robot first, primitive, obstacle, witness) for a robot-obstacle pair, its witness points refined where
        # Drake's are not closed-form (else None); (primitive a, primitive b) for the robot's own, in Drake's order.
        self._pair_of: dict[tuple[GeometryId, GeometryId], tuple] = {}
        for primitive, (robot_id, shape) in enumerate(zip(robot_geometry_ids, self._primitive_shapes, strict=True)):
            for obstacle, (obstacle_id, placed) in enumerate(zip(obstacle_geometry_ids, self._obstacles, strict=True)):
                refined = not closed_form(shape, placed.shape)
                witness = AnchoredWitnessPoints(shape, placed.shape, placed.pose) if refined else None
                self._pair_of[(robot_id, obstacle_id)] = (True, primitive, obstacle, witness)
                self._pair_of[(obstacle_id, robot_id)] = (False, primitive, obstacle, witness)
            for other, other_id in enumerate(robot_geometry_ids):
                if other != primitive:
                    self._pair_of[(robot_id, other_id)] = (primitive, other)
        self._self_collision = bool(self_collision)
        self._self_rows = bool(self_collision_rows)
        self._configuration_port = self.DeclareVectorInputPort("configuration", robot.num_configurations)
        self._query_port = self.DeclareAbstractInputPort("query", Value[QueryObject]())
        inputs = {self._configuration_port.ticket(), self._query_port.ticket()}
        # Two entries: the pairs inside the influence distance (the controller's rows) from a query that reports
        # no farther pair, and each obstacle's nearest pair (logged) from one that reports every pair.
        self._rows_cache = self.DeclareCacheEntry(
            "the pairs inside the influence distance",
            ValueProducer(allocate=Value[object]().Clone, calc=self._make_calc_rows()),
            prerequisites_of_calc=inputs,
        )
        self._nearest_cache = self.DeclareCacheEntry(
            "each obstacle's nearest pair",
            ValueProducer(allocate=Value[object]().Clone, calc=self._calc_nearest),
            prerequisites_of_calc={*inputs, self._rows_cache.ticket()},
        )
        rows_of, nearest_of = self._rows_cache.EvalAbstract, self._nearest_cache.EvalAbstract
        self.DeclareAbstractOutputPort(
            "distance_rows",
            lambda: Value[object](),
            lambda context, output: output.set_value(rows_of(context).get_value()[0]),
            prerequisites_of_calc={self._rows_cache.ticket()},
        )
        self.DeclareVectorOutputPort(
            "obstacle_distances",
            ENTRIES_PER_OBSTACLE * len(self._obstacle_names),
            lambda context, output: output.SetFromVector(nearest_of(context).get_value()[0]),
            prerequisites_of_calc={self._nearest_cache.ticket()},
        )
        if self._self_collision:
            self.DeclareVectorOutputPort(
                "self_collision_distance",
                3,
                lambda context, output: output.SetFromVector(nearest_of(context).get_value()[1]),
                prerequisites_of_calc={self._nearest_cache.ticket()},
            )

    @property
    def obstacle_names(self) -> list[str]:
        """The obstacles' names, in the order of ``obstacle_distances``."""
        return list(self._obstacle_names)

    @property
    def primitive_names(self) -> list[str]:
        """The robot's primitives' names, by the index ``obstacle_distances`` gives."""
        return list(self._primitive_names)

    def _make_calc_rows(self):
        """The rows entry's calc, with the system's parts bound once (the hot path of the distance rows): the
        pairs the query reports within the influence distance, nearest first, each as ``DistanceRows`` has it, and
        what the nearest entry takes from them: ``(obstacle, primitive, d, x, y)`` of each robot-obstacle pair and
        ``(a, b, d)`` of each own pair (``d`` refined where the row's is)."""
        configuration_of, query_of = self._configuration_port.Eval, self._query_port.Eval
        influence, pair_of, robot, frames = self._influence, self._pair_of, self._robot, self._frames
        primitive_names, obstacle_names = self._primitive_names, self._obstacle_names
        size = robot.num_configurations
        self_rows, self_pair = self._self_collision and self._self_rows, self._self_pair

        def calc(context: Context, value) -> None:
            query = query_of(context)
            distances, rows, names, near, near_self = [], [], [], [], []
            q = None
            pairs = [(pair.distance, pair) for pair in query.ComputeSignedDistancePairwiseClosestPoints(influence)]
            if len(pairs) > 1:
                pairs.sort(key=_first)  # nearest first
            for distance, pair in pairs:
                if not distance < influence:
                    continue  # reported at the influence distance itself
                id_a, id_b = pair.id_A, pair.id_B
                part = pair_of.get((id_a, id_b))
                if part is None:
                    continue  # not a pair of the robot's primitives and the obstacles
                if len(part) == 2:
                    if self_rows:
                        if q is None:
                            q = configuration_of(context)
                        self_pair(q, query, pair, part, near_self, distances, rows, names)
                    continue
                robot_first, primitive, obstacle, witness = part
                pose = query.GetPoseInWorld(id_a if robot_first else id_b)
                # A row's pair without Drake's closed form; the others' GJK distances are accurate to ~1e-6 m.
                refined = None
                if witness is not None and distance > 0:
                    refined = witness(pose, pair.p_BCb if robot_first else pair.p_ACa)
                if refined is not None:
                    point, _, distance, normal = refined
                elif robot_first:
                    point, normal = in_world(pose, pair.p_ACa), pair.nhat_BA_W
                else:
                    point, normal = in_world(pose, pair.p_BCb), -pair.nhat_BA_W
                near.append((obstacle, primitive, distance, point[0], point[1]))
                if q is None:
                    q = configuration_of(context)
                distances.append(distance)
                rows.append(distance_row(robot, q, frames[primitive], point, normal))
                names.append((primitive_names[primitive], obstacle_names[obstacle]))
            jacobian = np.array(rows) if rows else np.zeros((0, size))
            value.set_value((DistanceRows(np.array(distances, float), jacobian, tuple(names)), near, near_self))

        return calc

    def _calc_nearest(self, context: Context, value) -> None:
        """Each obstacle's ``[d, primitive, x, y]`` and the own pairs' ``[d, a, b]`` (the outputs): the rows entry's
        pairs inside the influence distance (their distances and points refined), every other pair from a query
        that reports them all, with Drake's distance and witness point."""
        _, near, near_self = self._rows_cache.EvalAbstract(context).get_value()
        query = self._query_port.Eval(context)
        influence = self._influence
        nearest = [[math.inf, -1.0, math.inf, math.inf] for _ in self._obstacles]
        for obstacle, primitive, distance, x, y in near:
            if distance < nearest[obstacle][0]:
                nearest[obstacle] = [distance, primitive, x, y]
        farther: list = [None] * len(self._obstacles)
        nearest_self = [math.inf, -1.0, -1.0]
        for pair in query.ComputeSignedDistancePairwiseClosestPoints(math.inf):
            part = self._pair_of.get((pair.id_A, pair.id_B))
            if part is None:
                continue
            distance = pair.distance
            if len(part) == 2:
                # The nearest own pair by Drake's distance, less any row's refined distance.
                if self._self_collision and distance < nearest_self[0]:
                    nearest_self = [distance, *part]
                continue
            obstacle = part[2]
            if distance >= influence and distance < nearest[obstacle][0]:
                nearest[obstacle][0], farther[obstacle] = distance, (pair, part)
        for found in farther:
            if found is not None:
                (pair, (robot_first, primitive, obstacle, _)) = found
                pose = query.GetPoseInWorld(pair.id_A if robot_first else pair.id_B)
                point = in_world(pose, pair.p_ACa if robot_first else pair.p_BCb)
                nearest[obstacle] = [pair.distance, primitive, point[0], point[1]]
        for _, _, distance in near_self:
            nearest_self[0] = min(nearest_self[0], distance)
        value.set_value((np.array(nearest, float).reshape(-1), np.array(nearest_self, float)))

    def _self_pair(self, q, query, pair, part, near_self, distances, rows, names) -> None:
        """The row of a pair of the robot's own primitives inside the influence distance (``self_collision_rows``;
        its refined distance also into ``near_self``): ``d dot = n^T (J_Ca - J_Cb) q dot``, ``n`` from b to a."""
        a, b = part
        distance = pair.distance
        pose_a, pose_b = query.GetPoseInWorld(pair.id_A), query.GetPoseInWorld(pair.id_B)
        point_a, point_b, normal = in_world(pose_a, pair.p_ACa), in_world(pose_b, pair.p_BCb), pair.nhat_BA_W
        shape_a, shape_b = self._primitive_shapes[a], self._primitive_shapes[b]
        if distance > 0 and not closed_form(shape_a, shape_b):
            point_a, point_b = witness_points(shape_a, pose_a, shape_b, pose_b, point_b)
            distance = float(np.linalg.norm(point_a - point_b))
            normal = (point_a - point_b) / distance
        near_self.append((a, b, distance))
        jacobian = point_jacobian(self._robot, q, self._frames[a], point_a) - point_jacobian(
            self._robot, q, self._frames[b], point_b
        )
        distances.append(distance)
        rows.append(normal[: len(jacobian)] @ jacobian)
        names.append((self._primitive_names[a], self._primitive_names[b]))
