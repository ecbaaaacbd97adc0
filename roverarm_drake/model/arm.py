"""The arm's share of the robot model: what the controller, the tasks and the plants need of any arm.

:class:`ArmKinematics` is the interface; :class:`~roverarm_drake.model.planar_arm.PlanarArm` (the paper's
n-link planar arm, kinematics written out) is one implementation. An arm whose kinematics come from a
``MultibodyPlant`` implements the same methods. Every method takes the whole configuration ``q`` and
the robot's :class:`~roverarm_drake.model.layout.Layout` (the base pose ``[x_P, y_P, phi]`` of the
mount point P and the arm joints), and runs on float arrays and on object arrays of ``AutoDiffXd``
(and ``Expression`` where the arm can).
"""

from __future__ import annotations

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
