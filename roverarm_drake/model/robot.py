"""The robot model every layer reads: a drive model and an arm model, and the layout of their vectors."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from roverarm_drake.model.arm import ArmKinematics
from roverarm_drake.model.drives import DriveModel
from roverarm_drake.model.layout import Layout
from roverarm_drake.model.planar_arm import PlanarArm


@dataclass(frozen=True)
class RoverArm:
    """A rover base (its drive model) carrying an arm mounted at P.

    Attributes:
        drive: the base's :class:`~roverarm_drake.model.drives.DriveModel`.
        arm: the arm's kinematics (:class:`~roverarm_drake.model.planar_arm.PlanarArm`, or any
            :class:`~roverarm_drake.model.arm.ArmKinematics`).
        layout: the layout of ``q``, the command and the rows of ``J`` without extra tasks
            (:meth:`with_tasks` gives it with ``r`` of them).
    """

    drive: DriveModel
    arm: ArmKinematics
    layout: Layout = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "layout", self.with_tasks(0))

    def with_tasks(self, num_extra_tasks: int) -> Layout:
        """The layout with ``num_extra_tasks`` extra task rows."""
        return Layout(
            num_base=self.drive.num_coordinates,
            num_joints=self.arm.num_joints,
            num_constraints=self.drive.num_constraints,
            num_end_effector=self.arm.tip_dimension,
            num_extra_tasks=num_extra_tasks,
            num_controls=self.drive.num_controls,
        )

    # The sizes tasks and messages ask for.
    @property
    def num_configurations(self) -> int:
        """Size of ``q``."""
        return self.layout.num_configurations

    @property
    def num_links(self) -> int:
        """The arm's joints ``n``."""
        return self.arm.num_joints

    @property
    def link_lengths(self) -> tuple[float, ...]:
        """The planar arm's link lengths (m); an arm without them (a
        :class:`~roverarm_drake.model.multibody_arm.MultibodyArm`) raises ``AttributeError``."""
        return self.arm.link_lengths

    @property
    def reach(self) -> float:
        """The arm's largest reach from P (m)."""
        return self.arm.reach

    @property
    def rover_length(self) -> float:
        """The lever of the drive's no-slip row (m): ``l`` of a car-like rover, ``d`` of a differential drive."""
        return self.drive.lever

    # The arm's kinematics in this robot's layout.
    def tip_position_and_jacobian(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The tip's world position and its Jacobian with respect to ``q`` (any scalar)."""
        return self.arm.tip_position_and_jacobian(q, self.layout)

    def tip_value(self, q: np.ndarray) -> np.ndarray:
        """The tip's world position alone (the end-effector task's value, any scalar): the arm's ``tip_value``
        where it has one (the same values without the Jacobian), else the first result of
        :meth:`tip_position_and_jacobian`."""
        tip_value = getattr(self.arm, "tip_value", None)
        if tip_value is None:
            return self.arm.tip_position_and_jacobian(q, self.layout)[0]
        return tip_value(q, self.layout)


def planar_rover_arm(drive: DriveModel, link_lengths) -> RoverArm:
    """A :class:`RoverArm` of ``drive`` carrying the paper's planar arm of ``link_lengths`` (m)."""
    return RoverArm(drive, PlanarArm(tuple(link_lengths)))
