"""The arm's share of the robot model: what the controller, the tasks and the plants need of any arm.

:class:`ArmKinematics` is the interface; :class:`~roverarm_drake.model.planar_arm.PlanarArm` (the paper's
n-link planar arm, kinematics written out) is one implementation. An arm whose kinematics come from a
``MultibodyPlant`` implements the same methods. Every method takes the whole configuration ``q`` and
the robot's :class:`~roverarm_drake.model.layout.Layout` (the base pose ``[x_P, y_P, phi]`` of the
mount point P and the arm joints), and runs on float arrays and on object arrays of ``AutoDiffXd``
(and ``Expression`` where the arm can).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from roverarm_drake.model.layout import Layout


@runtime_checkable
class ArmKinematics(Protocol):
    """Kinematics of an arm mounted at P on a planar base.

    Attributes:
        num_joints: the controlled joints ``n``.
        tip_dimension: rows of the end-effector task (2: the tip's planar position).
    """

    num_joints: int
    tip_dimension: int

    def tip_position_and_jacobian(self, q: np.ndarray, layout: Layout) -> tuple[np.ndarray, np.ndarray]:
        """The tip's world position and its Jacobian with respect to every coordinate of ``q``
        (shape (tip_dimension, size of q)), of ``q``'s scalar type."""

    def write_tip_jacobian(self, q: np.ndarray, layout: Layout, jacobian: np.ndarray) -> tuple[float, ...]:
        """Float fast path of :meth:`tip_position_and_jacobian`: writes the Jacobian into ``jacobian`` (a float
        array or view of that shape) and returns the position."""

    def tip_orientation(self, q: np.ndarray, layout: Layout) -> np.ndarray | None:
        """The tip's world orientation where the arm has one (a rotation matrix), else None."""


@dataclass(frozen=True)
class TipTask:
    """One kind of end-effector task of an arm from a model file.

    Attributes:
        name: its name (a scenario's ``robot.arm.tip_task``).
        dimension: rows of the end-effector task.
        position_rows: which rows of the tip's world position (x, y, z) it takes, in order.
        description: one line for messages.
    """

    name: str
    dimension: int
    position_rows: tuple[int, ...]
    description: str


#: The end-effector tasks of an arm from a model file, by name.
TIP_TASKS: dict[str, TipTask] = {
    "planar_position": TipTask("planar_position", 2, (0, 1), "world x, y of the tip (the paper's planar task)"),
    "position": TipTask("position", 3, (0, 1, 2), "world x, y, z of the tip"),
}


@dataclass(frozen=True)
class ArmOutline:
    """The sizes of an arm whose kinematics are not built yet: an arm of a model file as a scenario names it.

    The schema sizes a scenario's vectors from it (the layout) without reading the model; the planning step
    (``roverarm_drake.run.plan``) builds the arm itself. Its kinematic methods raise ``TypeError``.

    Attributes:
        joint_names: the controlled joints, in the order of ``q``.
        tip_task: the key of :data:`TIP_TASKS` of its end-effector task.
    """

    joint_names: tuple[str, ...]
    tip_task: str = "planar_position"

    @property
    def num_joints(self) -> int:
        """The controlled joints n."""
        return len(self.joint_names)

    @property
    def tip_dimension(self) -> int:
        """Rows of the end-effector task."""
        return TIP_TASKS[self.tip_task].dimension

    def _unbuilt(self, *_args) -> None:
        raise TypeError(
            "ArmOutline has no kinematics: the arm of a model file is built by the planning step "
            "(roverarm_drake.run.plan.make_control_plan(scenario).robot)"
        )

    tip_position_and_jacobian = write_tip_jacobian = tip_orientation = _unbuilt
