"""Extra task functions ``z = g(q)`` and their Jacobians ``J_c = dg/dq`` (eq. 18/19).

Each task is a small dataclass; its class name is its YAML tag in a scenario
(``!RoverHeading {}``, ``!ElbowAngle {joint: 2}``). To add a task from Python,
subclass :class:`ExtraTask`, implement :meth:`~ExtraTask.value` and
:meth:`~ExtraTask.jacobian` with numpy operations (so autodiff can check the
Jacobian), and pass an instance to the controller; nothing in the package has
to change. Joints count from 1, as in the paper.
"""

import abc
from dataclasses import dataclass

import numpy as np

from roverarm_drake.kinematics import NUM_ROVER_COORDINATES, PHI, RoverArmGeometry


class ExtraTask(abc.ABC):
    """One scalar task function of the configuration.

    Attributes:
        unit: ``"rad"`` or ``"m"``; figures show rad in degrees and m in cm.
    """

    unit: str = "rad"

    @abc.abstractmethod
    def value(self, q: np.ndarray, geometry: RoverArmGeometry):
        """``z = g(q)``, a scalar (float, or AutoDiffXd for object arrays)."""

    @abc.abstractmethod
    def jacobian(self, q: np.ndarray, geometry: RoverArmGeometry) -> np.ndarray:
        """``dg/dq``, shape (n + 3,)."""

    def validate(self, geometry: RoverArmGeometry) -> None:  # noqa: B027 - optional hook
        """Raise ``ValueError`` if the task does not fit ``geometry``."""

    @property
    def label(self) -> str:
        """Short human-readable name, e.g. ``ElbowAngle(joint=2)``."""
        return repr(self)


class _JointTask(ExtraTask):
    """A task on one arm joint ``joint`` (from 1)."""

    joint: int

    def validate(self, geometry: RoverArmGeometry) -> None:
        if not isinstance(self.joint, int) or not 1 <= self.joint <= geometry.num_links:
            raise ValueError(
                f"extra_tasks: {type(self).__name__}.joint must be an integer in "
                f"1..{geometry.num_links} (the arm's joints), got {self.joint!r}"
            )

    def _index(self) -> int:
        return NUM_ROVER_COORDINATES + self.joint - 1


@dataclass
class RoverHeading(ExtraTask):
    """``z = phi``, the rover heading (rad)."""

    def value(self, q, geometry):
        return q[PHI]

    def jacobian(self, q, geometry):
        row = np.zeros(geometry.num_configurations)
        row[PHI] = 1.0
        return row


@dataclass
class JointAngle(_JointTask):
    """``z = theta_k``, one arm joint angle (rad)."""

    joint: int = 1

    def value(self, q, geometry):
        return q[self._index()]

    def jacobian(self, q, geometry):
        row = np.zeros(geometry.num_configurations)
        row[self._index()] = 1.0
        return row


@dataclass
class ElbowAngle(_JointTask):
    """``z = psi = pi - theta_k``, the inner angle between links k-1 and k (rad, eq. 26)."""

    joint: int = 2

    def value(self, q, geometry):
        return np.pi - q[self._index()]

    def jacobian(self, q, geometry):
        row = np.zeros(geometry.num_configurations)
        row[self._index()] = -1.0
        return row


#: The task kinds a scenario file can name, by tag.
TASK_TYPES: tuple[type[ExtraTask], ...] = (RoverHeading, JointAngle, ElbowAngle)
