"""ObstacleDistances: the robot-obstacle signed distances of a SceneGraph and their Jacobians in ``q``."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from pydrake.common.value import Value
from pydrake.geometry import GeometryId, QueryObject, Shape, SignedDistancePair
from pydrake.systems.framework import Context, LeafSystem, ValueProducer

from roverarm_drake.control.avoidance import DistanceRows
from roverarm_drake.model.collision import closed_form, in_world, point_jacobian, witness_points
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
    witness points refined (:func:`~roverarm_drake.model.collision.refined_witness_points`) but where Drake's
    distance is closed-form (:func:`~roverarm_drake.model.collision.closed_form`). Evaluated when read
    (a cache entry per state).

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
        obstacle_geometry_ids: Sequence[GeometryId],
        obstacle_names: Sequence[str],
        influence_distance: float,
        self_collision: bool = False,
        self_collision_rows: bool = False,
    ) -> None:
        super().__init__()
        self._robot = robot
        self._robot_index = {gid: k for k, gid in enumerate(robot_geometry_ids)}
        self._obstacle_index = {gid: k for k, gid in enumerate(obstacle_geometry_ids)}
        self._frames = list(primitive_frames)
        self._primitive_names = list(primitive_names)
        self._obstacle_names = list(obstacle_names)
        self._influence = float(influence_distance)
        self._shapes: dict[tuple[GeometryId, GeometryId], tuple[Shape, Shape] | None] = {}
        self._configuration_port = self.DeclareVectorInputPort("configuration", robot.num_configurations)
        self._query_port = self.DeclareAbstractInputPort("query", Value[QueryObject]())
        self._pairs_cache = self.DeclareCacheEntry(
            "the robot-obstacle pairs",
            ValueProducer(allocate=Value[object]().Clone, calc=self._calc_pairs),
            prerequisites_of_calc={self._configuration_port.ticket(), self._query_port.ticket()},
        )
        self.DeclareAbstractOutputPort(
            "distance_rows",
            lambda: Value[object](),
            lambda context, output: output.set_value(self._pairs(context)[0]),
            prerequisites_of_calc={self._pairs_cache.ticket()},
        )
        self.DeclareVectorOutputPort(
            "obstacle_distances",
            ENTRIES_PER_OBSTACLE * len(self._obstacle_names),
            lambda context, output: output.SetFromVector(self._pairs(context)[1]),
            prerequisites_of_calc={self._pairs_cache.ticket()},
        )
        self._self_collision = bool(self_collision)
        self._self_rows = bool(self_collision_rows)
        if self._self_collision:
            self.DeclareVectorOutputPort(
                "self_collision_distance",
                3,
                lambda context, output: output.SetFromVector(self._pairs(context)[2]),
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

    def _shapes_of(self, inspector, robot_id: GeometryId, obstacle_id: GeometryId) -> tuple[Shape, Shape] | None:
        """The two shapes of a robot-obstacle pair, or None where Drake's distance is closed-form (copies kept
        from the first query, the inspector's belonging to its context: the geometry does not change)."""
        key = (robot_id, obstacle_id)
        if key not in self._shapes:
            shapes = inspector.GetShape(robot_id).Clone(), inspector.GetShape(obstacle_id).Clone()
            self._shapes[key] = None if closed_form(*shapes) else shapes
        return self._shapes[key]

    def _pairs(self, context: Context) -> tuple[DistanceRows, np.ndarray, np.ndarray]:
        return self._pairs_cache.EvalAbstract(context).get_value()

    def _calc_pairs(self, context: Context, value) -> None:
        q = np.asarray(self._configuration_port.Eval(context), float)
        query = self._query_port.Eval(context)
        inspector = query.inspector()
        nearest = [[math.inf, -1.0, math.inf, math.inf] for _ in self._obstacle_names]
        distances, rows, names = [], [], []
        nearest_self = np.array([np.inf, -1.0, -1.0])
        robot_index, obstacle_index, influence = self._robot_index, self._obstacle_index, self._influence
        # Nearest first: a farther pair outside the influence distance is then not the obstacle's nearest either.
        pairs = sorted(query.ComputeSignedDistancePairwiseClosestPoints(math.inf), key=_distance)
        for pair in pairs:
            id_a, id_b = pair.id_A, pair.id_B
            index_a, index_b = robot_index.get(id_a), robot_index.get(id_b)
            if index_a is not None and index_b is not None:
                if self._self_collision:
                    self._self_pair(q, query, pair, nearest_self, distances, rows, names)
                continue
            if index_a is not None:
                robot_id, obstacle_id, primitive, obstacle = id_a, id_b, index_a, obstacle_index.get(id_b)
            else:
                robot_id, obstacle_id, primitive, obstacle = id_b, id_a, index_b, obstacle_index.get(id_a)
            if obstacle is None or primitive is None:
                continue
            distance = pair.distance
            if distance >= influence and distance >= nearest[obstacle][0]:
                continue  # neither a row nor the obstacle's nearest so far
            pose = query.GetPoseInWorld(robot_id)
            # A row's pair without Drake's closed form; the others' GJK distances are accurate to ~1e-6 m.
            shapes = self._shapes_of(inspector, robot_id, obstacle_id) if 0 < distance < influence else None
            if shapes is not None:
                obstacle_pose = query.GetPoseInWorld(obstacle_id)
                on_obstacle = in_world(obstacle_pose, pair.p_BCb if index_a is not None else pair.p_ACa)
                point, on_obstacle = witness_points(shapes[0], pose, shapes[1], obstacle_pose, on_obstacle)
                distance = float(np.linalg.norm(point - on_obstacle))
                normal = (point - on_obstacle) / distance
            elif index_a is not None:
                point, normal = in_world(pose, pair.p_ACa), pair.nhat_BA_W
            else:
                point, normal = in_world(pose, pair.p_BCb), -pair.nhat_BA_W
            if distance < nearest[obstacle][0]:
                nearest[obstacle] = [distance, primitive, point[0], point[1]]
            if distance < influence:
                distances.append(distance)
                jacobian = point_jacobian(self._robot, q, self._frames[primitive], point)
                rows.append(normal[: len(jacobian)] @ jacobian)
                names.append((self._primitive_names[primitive], self._obstacle_names[obstacle]))
        size = self._robot.num_configurations
        found = DistanceRows(np.array(distances, float), np.array(rows, float).reshape(len(rows), size), tuple(names))
        value.set_value((found, np.array(nearest, float).reshape(-1), nearest_self))

    def _self_pair(self, q, query, pair, nearest_self, distances, rows, names) -> None:
        """A pair of the robot's own primitives: ``d dot = n^T (J_Ca - J_Cb) q dot``, ``n`` from b to a."""
        a, b = self._robot_index[pair.id_A], self._robot_index[pair.id_B]
        distance = pair.distance
        if distance >= self._influence and distance >= nearest_self[0]:
            return
        if distance < nearest_self[0]:
            nearest_self[:] = [distance, a, b]
        if distance >= self._influence or not self._self_rows:
            return
        inspector = query.inspector()
        pose_a, pose_b = query.GetPoseInWorld(pair.id_A), query.GetPoseInWorld(pair.id_B)
        point_a, point_b, normal = in_world(pose_a, pair.p_ACa), in_world(pose_b, pair.p_BCb), pair.nhat_BA_W
        shape_a, shape_b = inspector.GetShape(pair.id_A), inspector.GetShape(pair.id_B)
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
