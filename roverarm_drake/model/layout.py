"""The layout of the robot's vectors: named slices of the configuration, the rows of ``J``, the task
vector and the command, for one drive, one arm and ``r`` extra tasks.

Every layer reads its offsets from here; none writes them itself:

- configuration ``q = [base coordinates, arm joints]``; every drive has the planar pose
  ``[x_P, y_P, phi]`` of the arm's mount point P (:attr:`Layout.x`, :attr:`Layout.y`,
  :attr:`Layout.heading`);
- rows of ``J`` = ``[constraint rows, end-effector rows, task rows]``: the drive's no-slip rows
  (one for a car-like rover or a differential drive, none for a holonomic base), the tip's
  rows, the ``r`` extra tasks;
- the task vector ``X = [end effector, extra tasks]`` has no entry for a constraint row (it is
  not integrable): entry ``k`` of ``X`` is row ``num_constraints + k`` of ``J``;
- the command = ``[the drive's controls, arm joint rates]``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar


@dataclass(frozen=True)
class Layout:
    """Sizes and named slices of ``q``, ``J``, ``X`` and the command.

    Attributes:
        num_base: base coordinates at the front of ``q`` (3: ``x_P, y_P, phi``).
        num_joints: arm joints ``n``.
        num_constraints: the drive's constraint rows at the top of ``J``.
        num_end_effector: end-effector rows (2 for a planar tip).
        num_extra_tasks: extra task rows ``r``.
        num_controls: the drive's entries at the front of the command.
    """

    num_base: int
    num_joints: int
    num_constraints: int
    num_end_effector: int
    num_extra_tasks: int
    num_controls: int

    #: Indices of P's world position and of the heading in ``q``: every drive's base starts with its pose.
    x: ClassVar[int] = 0
    y: ClassVar[int] = 1
    heading: ClassVar[int] = 2

    @property
    def num_configurations(self) -> int:
        """Size of ``q``."""
        return self.num_base + self.num_joints

    @property
    def base(self) -> slice:
        """The base coordinates of ``q`` (and of ``qdot``)."""
        return slice(0, self.num_base)

    @property
    def arm(self) -> slice:
        """The arm joints of ``q`` (and of ``qdot``)."""
        return slice(self.num_base, self.num_configurations)

    def joint(self, k: int) -> int:
        """Index in ``q`` of arm joint ``k``, counted from 1 as in the paper."""
        return self.num_base + k - 1

    @property
    def num_rows(self) -> int:
        """Rows of ``J``."""
        return self.num_constraints + self.num_end_effector + self.num_extra_tasks

    @property
    def constraint_rows(self) -> slice:
        """The drive's constraint rows of ``J``."""
        return slice(0, self.num_constraints)

    @property
    def end_effector_rows(self) -> slice:
        """The end-effector rows of ``J``."""
        return slice(self.num_constraints, self.num_constraints + self.num_end_effector)

    @property
    def task_rows(self) -> slice:
        """The extra task rows of ``J``."""
        return slice(self.num_constraints + self.num_end_effector, self.num_rows)

    @property
    def num_tasks(self) -> int:
        """Size of the task vector ``X`` (the rows of ``J`` without the constraints)."""
        return self.num_end_effector + self.num_extra_tasks

    @property
    def end_effector(self) -> slice:
        """The end-effector entries of ``X``."""
        return slice(0, self.num_end_effector)

    @property
    def extra_tasks(self) -> slice:
        """The extra task entries of ``X``."""
        return slice(self.num_end_effector, self.num_tasks)

    @property
    def task_in_rows(self) -> slice:
        """The rows of ``J`` that the entries of ``X`` stand for (every row but the constraints)."""
        return slice(self.num_constraints, self.num_rows)

    @property
    def num_commands(self) -> int:
        """Size of the command."""
        return self.num_controls + self.num_joints

    @property
    def controls(self) -> slice:
        """The drive's entries of the command."""
        return slice(0, self.num_controls)

    @property
    def arm_command(self) -> slice:
        """The arm joint rates of the command."""
        return slice(self.num_controls, self.num_commands)
