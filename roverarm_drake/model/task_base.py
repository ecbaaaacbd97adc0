"""The interface of an extra task ``z = g(q)`` (:class:`ExtraTask`) and the helper its Jacobian rows share.

:mod:`~roverarm_drake.model.tasks` holds the paper's and the planar tasks and the registry ``TASK_TYPES``;
:mod:`~roverarm_drake.model.spatial_tasks` the tasks of an arm of a model file. Both subclass :class:`ExtraTask`.
"""

import abc

import numpy as np

from roverarm_drake.model.robot import RoverArm


class ExtraTask(abc.ABC):
    """One scalar task function of the configuration.

    Attributes:
        unit: ``"rad"``, ``"m"``, ``"m^2"`` or ``"1"`` (dimensionless); figures
            show rad in degrees, m in cm, m^2 in cm^2 and ``"1"`` as is.
        affine: True only if ``g(q) = c + J q`` with a constant ``J``; the control
            law then builds the row once and evaluates ``g`` as ``c + J q``.
    """

    unit: str = "rad"
    affine: bool = False

    @abc.abstractmethod
    def value(self, robot: RoverArm, q: np.ndarray):
        """``z = g(q)``, a scalar (float, or AutoDiffXd for object arrays)."""

    @abc.abstractmethod
    def jacobian(self, robot: RoverArm, q: np.ndarray) -> np.ndarray:
        """``dg/dq``, shape (n + 3,)."""

    def validate(self, robot: RoverArm) -> None:  # noqa: B027 - optional hook
        """Raise ``ValueError`` if the task does not fit ``robot``."""

    @property
    def label(self) -> str:
        """Short human-readable name, e.g. ``ElbowAngle(joint=2)``."""
        return repr(self)


def sparse_row(robot: RoverArm, entries: dict[int, object]) -> np.ndarray:
    """A Jacobian row, shape (n + 3,), with ``entries`` (index -> value) and zeros elsewhere.

    The row has object dtype when an entry is an ``AutoDiffXd``, float dtype otherwise.
    """
    dtype = np.result_type(float, *(np.asarray(entry).dtype for entry in entries.values()))
    row = np.zeros(robot.num_configurations, dtype=dtype)
    for index, entry in entries.items():
        row[index] = entry
    return row
