"""RobotGeometryPoses: the kinematic robot's collision primitives and the obstacles in a SceneGraph."""

from __future__ import annotations

from collections.abc import Sequence

from pydrake.common.value import Value
from pydrake.geometry import FramePoseVector, GeometryId, SceneGraph
from pydrake.systems.framework import Context, LeafSystem

from roverarm_drake.model.collision import CollisionGeometry, Obstacle, register_scene
from roverarm_drake.model.robot import RoverArm


class RobotGeometryPoses(LeafSystem):
    """A geometry source of ``scene_graph`` (:func:`~roverarm_drake.model.collision.register_scene`): the
    robot's primitives (the body box and a capsule a link) on frames posed from ``q``, and the obstacles as
    anchored geometry, with the proximity and illustration roles; the robot's own pairs are filtered out of
    the proximity queries but those of ``self_pairs`` (primitive indices: self-collision).

    Input ports:
        configuration: ``q`` (m, rad), size of the robot's ``q``.

    Output ports:
        geometry_pose: the frames' poses (abstract ``FramePoseVector``), for ``scene_graph``'s source pose port.
    """

    def __init__(
        self,
        robot: RoverArm,
        geometry: CollisionGeometry,
        scene_graph: SceneGraph,
        obstacles: Sequence[Obstacle] = (),
        self_pairs: Sequence[tuple[int, int]] = (),
    ) -> None:
        super().__init__()
        self._robot = robot
        self._scene = register_scene(scene_graph, robot, geometry, obstacles, self_pairs)
        self._configuration_port = self.DeclareVectorInputPort("configuration", robot.num_configurations)
        self.DeclareAbstractOutputPort(
            "geometry_pose",
            lambda: Value[FramePoseVector](FramePoseVector()),
            self._make_calc_poses(),
            prerequisites_of_calc={self._configuration_port.ticket()},
        )

    @property
    def source_id(self):
        """The SceneGraph source id of the robot and the obstacles."""
        return self._scene.source_id

    @property
    def robot_geometry_ids(self) -> list[GeometryId]:
        """The robot's primitives' geometry ids, in the order of :attr:`primitive_frames`."""
        return list(self._scene.robot_ids)

    @property
    def primitive_frames(self) -> list[int]:
        """Each primitive's frame: 0 the body, k link k."""
        return [primitive.frame for primitive in self._scene.primitives]

    @property
    def primitive_names(self) -> list[str]:
        """Each primitive's name (``body``, ``link_1`` ..)."""
        return [primitive.name for primitive in self._scene.primitives]

    @property
    def obstacle_geometry_ids(self) -> list[GeometryId]:
        """The obstacles' geometry ids, in their order."""
        return list(self._scene.obstacle_ids)

    def _make_calc_poses(self):
        """The pose port's calc, the system's parts bound once (on the distance rows' path)."""
        configuration_of, frame_pose_vector, robot = (
            self._configuration_port.Eval,
            self._scene.frame_pose_vector,
            self._robot,
        )

        def calc(context: Context, output) -> None:
            frame_pose_vector(robot, configuration_of(context), output.get_mutable_value())

        return calc
