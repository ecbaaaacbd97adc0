"""ObstacleDistances: the robot-obstacle signed distances of a SceneGraph and their Jacobians in ``q``."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from pydrake.common.value import Value
from pydrake.geometry import GeometryId, QueryObject
from pydrake.systems.framework import Context, LeafSystem, ValueProducer

from roverarm_drake.control.avoidance import DistanceRows
from roverarm_drake.model.collision import point_jacobian, refined_witness_points
from roverarm_drake.model.robot import RoverArm

#: Entries of ``obstacle_distances`` per obstacle: the distance, the primitive's index, the witness point's x, y.
ENTRIES_PER_OBSTACLE = 4


class ObstacleDistances(LeafSystem):
    """Every robot-obstacle pair's signed distance from ``QueryObject.ComputeSignedDistancePairwiseClosestPoints``,
    and for the pairs closer than ``influence_distance`` the distance rows of the controller.

    A pair's row is ``n^T J_C``: ``n`` the unit normal of the pair (from the obstacle to the robot, Drake's
    ``nhat_BA_W`` turned so), ``J_C`` the planar Jacobian of the robot's witness point, fixed in its
    primitive's frame (:func:`~roverarm_drake.model.collision.point_jacobian`); the obstacle's witness point
    does not move. Evaluated when read (a cache entry per state).

    Input ports:
        configuration: ``q`` (m, rad), size of the robot's ``q``.
        query: the SceneGraph's query object (abstract ``QueryObject``).

    Output ports:
        distance_rows: the pairs inside the influence distance (abstract
            :class:`~roverarm_drake.control.avoidance.DistanceRows`).
        obstacle_distances: for each obstacle ``[d, primitive, x, y]``: the smallest signed distance to the
            robot (m), the index of the robot's primitive there, and that primitive's witness point (m), size
            4 per obstacle.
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
    ) -> None:
        super().__init__()
        self._robot = robot
        self._robot_index = {gid: k for k, gid in enumerate(robot_geometry_ids)}
        self._obstacle_index = {gid: k for k, gid in enumerate(obstacle_geometry_ids)}
        self._frames = list(primitive_frames)
        self._primitive_names = list(primitive_names)
        self._obstacle_names = list(obstacle_names)
        self._influence = float(influence_distance)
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

    @property
    def obstacle_names(self) -> list[str]:
        """The obstacles' names, in the order of ``obstacle_distances``."""
        return list(self._obstacle_names)

    @property
    def primitive_names(self) -> list[str]:
        """The robot's primitives' names, by the index ``obstacle_distances`` gives."""
        return list(self._primitive_names)

    def _pairs(self, context: Context) -> tuple[DistanceRows, np.ndarray]:
        return self._pairs_cache.EvalAbstract(context).get_value()

    def _calc_pairs(self, context: Context, value) -> None:
        q = np.asarray(self._configuration_port.Eval(context), float)
        query = self._query_port.Eval(context)
        inspector = query.inspector()
        nearest = np.full((len(self._obstacle_names), ENTRIES_PER_OBSTACLE), np.inf)
        distances, rows, names = [], [], []
        for pair in query.ComputeSignedDistancePairwiseClosestPoints(np.inf):
            if pair.id_A in self._robot_index:
                robot_id, p_robot, normal = pair.id_A, pair.p_ACa, pair.nhat_BA_W
                obstacle = self._obstacle_index.get(pair.id_B)
            else:
                robot_id, p_robot, normal = pair.id_B, pair.p_BCb, -pair.nhat_BA_W
                obstacle = self._obstacle_index.get(pair.id_A)
            primitive = self._robot_index.get(robot_id)
            if obstacle is None or primitive is None:
                continue
            point = query.GetPoseInWorld(robot_id) @ p_robot
            distance = pair.distance
            if distance > 0:
                obstacle_id = pair.id_B if robot_id == pair.id_A else pair.id_A
                point, on_obstacle = refined_witness_points(
                    inspector.GetShape(robot_id),
                    query.GetPoseInWorld(robot_id),
                    inspector.GetShape(obstacle_id),
                    query.GetPoseInWorld(obstacle_id),
                    query.GetPoseInWorld(obstacle_id) @ (pair.p_BCb if robot_id == pair.id_A else pair.p_ACa),
                )
                distance = float(np.linalg.norm(point - on_obstacle))
                normal = (point - on_obstacle) / distance
            if distance < nearest[obstacle, 0]:
                nearest[obstacle] = [distance, primitive, point[0], point[1]]
            if distance < self._influence:
                distances.append(distance)
                rows.append(normal[:2] @ point_jacobian(self._robot, q, self._frames[primitive], point))
                names.append((self._primitive_names[primitive], self._obstacle_names[obstacle]))
        size = self._robot.num_configurations
        found = DistanceRows(np.array(distances, float), np.array(rows, float).reshape(len(rows), size), tuple(names))
        value.set_value((found, nearest.reshape(-1)))
