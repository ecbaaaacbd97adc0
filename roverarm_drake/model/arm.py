"""The arm's share of the robot model: what the controller, the tasks and the plants need of any arm.

:class:`ArmKinematics` is the interface; :class:`~roverarm_drake.model.planar_arm.PlanarArm` (the paper's
n-link planar arm, kinematics written out) is one implementation. An arm whose kinematics come from a
``MultibodyPlant`` implements the same methods. Every method takes the whole configuration ``q`` and
the robot's :class:`~roverarm_drake.model.layout.Layout` (the base pose ``[x_P, y_P, phi]`` of the
mount point P and the arm joints), and runs on float arrays and on object arrays of ``AutoDiffXd``
(and ``Expression`` where the arm can).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from roverarm_drake.model.layout import Layout
from roverarm_drake.model.rotations import orientation_error, rotation_vector, swing_entries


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
        entry_names: the names of its entries in the task vector (``trajectory.csv``'s columns).
        orientation: whether its last three entries are the tip frame's world orientation ``R_WT`` as a
            rotation vector (rad, :mod:`~roverarm_drake.model.rotations`); their rows of the Jacobian are
            the spatial angular velocity's, and their desired rate is the desired angular velocity (world).
        axis: for an approach-axis task, the unit axis ``a_T`` fixed in the tip frame whose world direction
            ``a = R_WT a_T`` its last two entries are, as :func:`~roverarm_drake.model.rotations.swing_entries`
            (rad: the rotation vector from the world's down to ``a``, its x and y); their rows of the Jacobian are
            those entries' exact rates (:func:`~roverarm_drake.model.rotations.swing_rate_rows` times the
            angular velocity's rows: the turn about ``a`` stays free), so their error is ``desired - actual``.
            None for the other tasks.
    """

    name: str
    dimension: int
    position_rows: tuple[int, ...]
    description: str
    entry_names: tuple[str, ...]
    orientation: bool = False
    axis: tuple[float, float, float] | None = None

    @property
    def num_position(self) -> int:
        """Its position entries (m), the first ones."""
        return len(self.position_rows)

    @property
    def orientation_entries(self) -> slice | None:
        """The entries of its orientation (a rotation vector), or None."""
        return slice(self.num_position, self.num_position + 3) if self.orientation else None

    @property
    def axis_entries(self) -> slice | None:
        """The two entries of its approach axis (:attr:`axis`), or None."""
        return slice(self.num_position, self.num_position + 2) if self.axis is not None else None

    def with_axis(self, axis) -> TipTask:
        """This approach-axis task with the tip-frame axis ``axis`` (three numbers, normalised here).

        Raises:
            ValueError: the task has no axis, or ``axis`` is not three finite numbers of a positive length.
        """
        if self.axis is None:
            raise ValueError(f"tip_axis: the tip task {self.name!r} has no axis (only position_and_axis has)")
        vector = np.asarray(axis, float)
        length = float(np.linalg.norm(vector)) if vector.shape == (3,) else math.nan
        if not (math.isfinite(length) and length > 1e-9):
            raise ValueError(
                f"tip_axis: three finite numbers of a length > 0 (the tip frame's axis), got {vector.tolist()}"
            )
        return dataclasses.replace(self, axis=tuple((vector / length).tolist()))

    def value(self, position: np.ndarray, rotation: np.ndarray | None = None) -> np.ndarray:
        """Its entries for the tool point's world position ``p_WE`` (3) and the tip frame's world rotation
        ``R_WT`` (3 x 3; needed with an orientation or an axis): the position rows, then ``log(R_WT)`` or the
        swing entries of ``R_WT a_T``. Any scalar."""
        entries = np.asarray(position)[list(self.position_rows)]
        if self.axis is not None:
            return np.concatenate([entries, swing_entries(np.asarray(rotation) @ np.array(self.axis))])
        if not self.orientation:
            return entries
        return np.concatenate([entries, rotation_vector(rotation)])

    def error(self, desired: np.ndarray, actual: np.ndarray) -> np.ndarray:
        """The error ``desired - actual`` of its entries; on the orientation entries ``log(R_d R^T)`` (world
        frame, rad: :func:`~roverarm_drake.model.rotations.orientation_error`). Any scalar."""
        error = np.asarray(desired) - np.asarray(actual)
        if self.orientation:
            p = self.num_position
            error[p : p + 3] = orientation_error(desired[p : p + 3], actual[p : p + 3])
        return error


#: The end-effector tasks of an arm from a model file, by name.
TIP_TASKS: dict[str, TipTask] = {
    "planar_position": TipTask(
        "planar_position", 2, (0, 1), "world x, y of the tip (the paper's planar task)", ("x_e", "y_e")
    ),
    "position": TipTask("position", 3, (0, 1, 2), "world x, y, z of the tip", ("x_e", "y_e", "z_e")),
    "pose": TipTask(
        "pose",
        6,
        (0, 1, 2),
        "world x, y, z of the tip, then its frame's world orientation as a rotation vector",
        ("x_e", "y_e", "z_e", "rx_e", "ry_e", "rz_e"),
        orientation=True,
    ),
    "position_and_axis": TipTask(
        "position_and_axis",
        5,
        (0, 1, 2),
        "world x, y, z of the tip, then the swing of its approach axis from the world's down (x and y)",
        ("x_e", "y_e", "z_e", "swing_x_e", "swing_y_e"),
        axis=(0.0, 0.0, 1.0),
    ),
}


def tip_task_of(arm: ArmKinematics) -> TipTask:
    """The end-effector task of ``arm``: its ``tip_task``, or the planar position of an arm without one
    (:class:`~roverarm_drake.model.planar_arm.PlanarArm`)."""
    task = getattr(arm, "tip_task", None)
    return TIP_TASKS["planar_position"] if task is None else task


@dataclass(frozen=True)
class ArmOutline:
    """The sizes of an arm whose kinematics are not built yet: an arm of a model file as a scenario names it.

    The schema sizes a scenario's vectors from it (the layout) without reading the model; the planning step
    (``roverarm_drake.run.plan``) builds the arm itself. Its kinematic methods raise ``TypeError``.

    Attributes:
        joint_names: the controlled joints, in the order of ``q``.
        tip_task_name: the key of :data:`TIP_TASKS` of its end-effector task.
    """

    joint_names: tuple[str, ...]
    tip_task_name: str = "planar_position"

    @property
    def num_joints(self) -> int:
        """The controlled joints n."""
        return len(self.joint_names)

    @property
    def tip_task(self) -> TipTask:
        """Its end-effector task."""
        return TIP_TASKS[self.tip_task_name]

    @property
    def tip_dimension(self) -> int:
        """Rows of the end-effector task."""
        return self.tip_task.dimension

    def _unbuilt(self, *_args) -> None:
        raise TypeError(
            "ArmOutline has no kinematics: the arm of a model file is built by the planning step "
            "(roverarm_drake.run.plan.make_control_plan(scenario).robot)"
        )

    tip_position_and_jacobian = write_tip_jacobian = tip_orientation = _unbuilt
