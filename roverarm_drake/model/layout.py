"""The layout of the robot's vectors: named slices of the configuration, the rows of ``J``, the task
vector and the command, for one drive, one arm and ``r`` extra tasks.

Every layer reads its offsets from here; none writes them itself:

- configuration ``q = [base coordinates, arm joints]``; every drive's base starts with the planar
  pose ``[x_P, y_P, phi]`` of the arm's mount point P (:attr:`Layout.x`, :attr:`Layout.y`,
  :attr:`Layout.heading`);
- rows of ``J`` = ``[constraint rows, end-effector rows, task rows]``: the drive's no-slip rows
  (one for a car-like rover or a differential drive, none for a holonomic base), the tip's
  rows, the ``r`` extra tasks;
- the task vector ``X = [end effector, extra tasks]`` has no entry for a constraint row (it is
  not integrable): entry ``k`` of ``X`` is row ``num_constraints + k`` of ``J``;
- the command = ``[the drive's controls, arm joint rates]``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar


@dataclass(frozen=True)
class Layout:
    """Sizes and named slices of ``q``, ``J``, ``X`` and the command.

    The slices are plain attributes, set once (the control law reads them at every evaluation).

    Attributes:
        num_base: base coordinates at the front of ``q`` (3: ``x_P, y_P, phi``).
        num_joints: arm joints ``n``.
        num_constraints: the drive's constraint rows at the top of ``J``.
        num_end_effector: end-effector rows (2 for a planar tip).
        num_extra_tasks: extra task rows ``r``.
        num_controls: the drive's entries at the front of the command.
        num_configurations: size of ``q``.
        base, arm: the base coordinates and the arm joints of ``q`` (and of ``qdot``).
        num_rows: rows of ``J``.
        constraint_rows, end_effector_rows, task_rows: the rows of ``J`` of each kind.
        num_tasks: size of the task vector ``X`` (the rows of ``J`` without the constraints).
        end_effector, extra_tasks: the entries of ``X`` of each kind.
        task_in_rows: the rows of ``J`` that the entries of ``X`` stand for.
        num_commands: size of the command.
        controls, arm_command: the drive's entries and the arm rates of the command.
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

    num_configurations: int = field(init=False, repr=False, compare=False)
    base: slice = field(init=False, repr=False, compare=False)
    arm: slice = field(init=False, repr=False, compare=False)
    num_rows: int = field(init=False, repr=False, compare=False)
    constraint_rows: slice = field(init=False, repr=False, compare=False)
    end_effector_rows: slice = field(init=False, repr=False, compare=False)
    task_rows: slice = field(init=False, repr=False, compare=False)
    num_tasks: int = field(init=False, repr=False, compare=False)
    end_effector: slice = field(init=False, repr=False, compare=False)
    extra_tasks: slice = field(init=False, repr=False, compare=False)
    task_in_rows: slice = field(init=False, repr=False, compare=False)
    num_commands: int = field(init=False, repr=False, compare=False)
    controls: slice = field(init=False, repr=False, compare=False)
    arm_command: slice = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        size = self.num_base + self.num_joints
        c, e, r = self.num_constraints, self.num_end_effector, self.num_extra_tasks
        derived = {
            "num_configurations": size,
            "base": slice(0, self.num_base),
            "arm": slice(self.num_base, size),
            "num_rows": c + e + r,
            "constraint_rows": slice(0, c),
            "end_effector_rows": slice(c, c + e),
            "task_rows": slice(c + e, c + e + r),
            "num_tasks": e + r,
            "end_effector": slice(0, e),
            "extra_tasks": slice(e, e + r),
            "task_in_rows": slice(c, c + e + r),
            "num_commands": self.num_controls + self.num_joints,
            "controls": slice(0, self.num_controls),
            "arm_command": slice(self.num_controls, self.num_controls + self.num_joints),
        }
        for name, value in derived.items():
            object.__setattr__(self, name, value)

    def joint(self, k: int) -> int:
        """Index in ``q`` of arm joint ``k``, counted from 1 as in the paper."""
        return self.num_base + k - 1
