"""The configuration control law (eq. 20-25), as plain functions of arrays.

The stacked Jacobian ``J`` has ``3 + r`` rows in this order: the non-holonomic
row, the two end-effector rows, the ``r`` extra-task rows. Its task vector
``X = [x_e, y_e, z_1 .. z_r]`` has no entry for the non-holonomic row, which is
not integrable; the right-hand side of that row is always zero.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from roverarm_drake.kinematics import (
    NUM_ROVER_COORDINATES,
    RoverArmGeometry,
    end_effector_in_vehicle_frame,
    end_effector_jacobian,
    end_effector_position,
    nonholonomic_row,
)
from roverarm_drake.tasks import ExtraTask

#: Row of the non-holonomic constraint in ``J``.
NONHOLONOMIC_ROW = 0


class SingularJacobianError(RuntimeError):
    """The square Jacobian is singular and no damping (``W_v = 0``) is there to help."""


@dataclass(frozen=True)
class ControlWeights:
    """Diagonals of the weights and gains of eq. 25 (all >= 0).

    Attributes:
        velocity: ``W_v = diag(W_a, W_b)``, size n + 3, on ``[pdot, thetadot]``.
        task: ``W_t = diag(W_r, W_e, W_c)``, size 3 + r, in the row order of ``J``.
        gains: ``K``, size 3 + r, in the row order of ``J``; ``K[0]`` is 0.
    """

    velocity: np.ndarray
    task: np.ndarray
    gains: np.ndarray


@dataclass(frozen=True)
class RateSolution:
    """What one solve of eq. 25 yields.

    Attributes:
        configuration_rate: ``qdot``, size n + 3.
        nonholonomic_residual: ``[sin phi, -cos phi, l, 0..] . qdot`` (m/s).
        jacobian_determinant: ``det J`` when square, else ``sqrt(det(J J^T))``.
    """

    configuration_rate: np.ndarray
    nonholonomic_residual: float
    jacobian_determinant: float


class ConfigurationControlLaw:
    """Stacks the rows of ``J`` for one arm and one set of extra tasks, and solves eq. 25.

    Args:
        geometry: rover and arm lengths.
        tasks: the ``r`` extra tasks, in row order.
        singular_tolerance: with ``W_v = 0`` and a square ``J``, a solve at
            ``|det J|`` below this raises :class:`SingularJacobianError`.
    """

    def __init__(
        self,
        geometry: RoverArmGeometry,
        tasks: Sequence[ExtraTask],
        singular_tolerance: float = 1e-6,
    ) -> None:
        for task in tasks:
            task.validate(geometry)
        self.geometry = geometry
        self.tasks = tuple(tasks)
        self.singular_tolerance = singular_tolerance

    @property
    def num_tasks(self) -> int:
        """``2 + r``: the size of the task vector ``X``."""
        return 2 + len(self.tasks)

    @property
    def num_rows(self) -> int:
        """``3 + r``: rows of ``J`` (non-holonomic, end-effector, extra tasks)."""
        return 3 + len(self.tasks)

    @property
    def is_square(self) -> bool:
        """Whether ``J`` is square (``r = n``)."""
        return self.num_rows == self.geometry.num_configurations

    def task_vector(self, q: np.ndarray) -> np.ndarray:
        """``X = [x_e, y_e, z_1 .. z_r]`` at ``q``."""
        values = [task.value(q, self.geometry) for task in self.tasks]
        return np.concatenate([end_effector_position(q, self.geometry), np.array(values, dtype=np.asarray(q).dtype)])

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """The stacked ``J``, shape (3 + r, n + 3)."""
        rows = [nonholonomic_row(q, self.geometry)[np.newaxis, :], end_effector_jacobian(q, self.geometry)]
        rows.extend(task.jacobian(q, self.geometry)[np.newaxis, :] for task in self.tasks)
        return np.vstack(rows)

    def right_hand_side(
        self, q: np.ndarray, desired_task: np.ndarray, desired_task_rate: np.ndarray, gains: np.ndarray
    ) -> np.ndarray:
        """``Xdot_d + K (X_d - X)`` with the non-holonomic entry zero (size 3 + r)."""
        error = np.asarray(desired_task) - self.task_vector(q)
        rhs = np.empty(self.num_rows)
        rhs[NONHOLONOMIC_ROW] = 0.0
        rhs[1:] = np.asarray(desired_task_rate) + np.asarray(gains)[1:] * error
        return rhs

    def solve(
        self,
        q: np.ndarray,
        desired_task: np.ndarray,
        desired_task_rate: np.ndarray,
        weights: ControlWeights,
    ) -> RateSolution:
        """Eq. 25: ``qdot = (J^T W_t J + W_v)^-1 J^T W_t (Xdot_d + K (X_d - X))``.

        With ``W_v = 0`` and a square ``J`` it solves ``J qdot = rhs`` directly:
        the normal equations would square the condition number.

        Raises:
            SingularJacobianError: ``W_v = 0``, ``J`` square and ``|det J|`` below
                ``singular_tolerance``.
        """
        q = np.asarray(q, dtype=float)
        jacobian = self.jacobian(q)
        rhs = self.right_hand_side(q, desired_task, desired_task_rate, weights.gains)
        undamped = not np.any(weights.velocity)
        if self.is_square:
            determinant = float(np.linalg.det(jacobian))
        else:
            determinant = float(np.sqrt(max(np.linalg.det(jacobian @ jacobian.T), 0.0)))
        if undamped and self.is_square:
            if not abs(determinant) >= self.singular_tolerance:
                tip = end_effector_in_vehicle_frame(q, self.geometry)
                raise SingularJacobianError(
                    f"singular Jacobian (det J = {determinant:.3g}) with W_v = 0 at q = "
                    f"{np.array2string(q, precision=5, separator=', ')}; "
                    f"tip in vehicle frame {np.array2string(tip, precision=5)} m"
                )
            rates = np.linalg.solve(jacobian, rhs)
        else:
            weighted_transpose = jacobian.T * weights.task
            normal_matrix = weighted_transpose @ jacobian + np.diag(weights.velocity)
            rates = np.linalg.solve(normal_matrix, weighted_transpose @ rhs)
        residual = float(jacobian[NONHOLONOMIC_ROW] @ rates)
        return RateSolution(rates, residual, determinant)


def split_rates(configuration_rate: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(pdot, thetadot)``: rover rates (3) and arm joint rates (n) of ``qdot``."""
    return configuration_rate[:NUM_ROVER_COORDINATES], configuration_rate[NUM_ROVER_COORDINATES:]
