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
class SingularityRobustness:
    """Damping that grows as ``J`` nears a singularity, zero far from it.

    ``lambda^2 = max_damping (1 - (sigma_min / threshold)^2)`` while the
    smallest singular value ``sigma_min`` of ``J`` is below ``threshold``
    (Nakamura and Hanafusa's singularity-robust inverse, with Chiaverini's
    schedule); ``lambda^2 I`` is added to ``W_v``.

    Attributes:
        threshold: ``sigma_min`` below which damping starts (J's mixed units: m and 1).
        max_damping: ``lambda^2`` at ``sigma_min = 0``.
    """

    threshold: float
    max_damping: float

    def damping(self, smallest_singular_value: float) -> float:
        """``lambda^2`` for this ``sigma_min``."""
        if smallest_singular_value >= self.threshold:
            return 0.0
        return self.max_damping * (1.0 - (smallest_singular_value / self.threshold) ** 2)


@dataclass(frozen=True)
class RateSolution:
    """What one solve of eq. 25 yields.

    Attributes:
        configuration_rate: ``qdot``, size n + 3.
        nonholonomic_residual: ``[sin phi, -cos phi, l, 0..] . qdot`` (m/s).
        jacobian_determinant: ``det J`` when square, else ``sqrt(det(J J^T))`` (active rows).
        singularity_measure: smallest singular value of ``J`` (active rows).
        damping: the singularity-robust ``lambda^2`` used (0 far from singularities).
    """

    configuration_rate: np.ndarray
    nonholonomic_residual: float
    jacobian_determinant: float
    singularity_measure: float
    damping: float


@dataclass(frozen=True)
class ActiveSystem:
    """The weighted linear system of one solve: rows of ``J`` with a positive task weight.

    Attributes:
        full_jacobian: all 3 + r rows of ``J``.
        jacobian: the active rows.
        rhs: ``Xdot_d + K (X_d - X)`` of the active rows.
        task_weights: ``W_t`` of the active rows.
    """

    full_jacobian: np.ndarray
    jacobian: np.ndarray
    rhs: np.ndarray
    task_weights: np.ndarray

    def nonholonomic_residual(self, rates: np.ndarray) -> float:
        """``[sin phi, -cos phi, l, 0..] . qdot`` (m/s)."""
        return float(self.full_jacobian[NONHOLONOMIC_ROW] @ rates)


def jacobian_measures(jacobian: np.ndarray) -> tuple[float, float]:
    """``(det J, sigma_min)``; for a non-square ``J``, ``sqrt(det(J J^T))`` stands for ``det J``."""
    singular_values = np.linalg.svd(jacobian, compute_uv=False)
    if jacobian.shape[0] == jacobian.shape[1]:
        return float(np.linalg.det(jacobian)), float(singular_values[-1])
    return float(np.prod(singular_values)), float(singular_values[-1])


class ConfigurationControlLaw:
    """Stacks the rows of ``J`` for one arm and one set of extra tasks, and solves eq. 25.

    Args:
        geometry: rover and arm lengths.
        tasks: the ``r`` extra tasks, in row order.
        singular_tolerance: with ``W_v = 0`` and no damping, a solve where the
            smallest singular value of ``J`` is below this raises
            :class:`SingularJacobianError`.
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

    def active_system(
        self, q: np.ndarray, desired_task: np.ndarray, desired_task_rate: np.ndarray, weights: ControlWeights
    ) -> ActiveSystem:
        """The rows of ``J`` and ``rhs`` whose task weight is positive, at ``q``."""
        full_jacobian = self.jacobian(q)
        rhs = self.right_hand_side(q, desired_task, desired_task_rate, weights.gains)
        active = weights.task > 0
        return ActiveSystem(full_jacobian, full_jacobian[active], rhs[active], weights.task[active])

    def solve(
        self,
        q: np.ndarray,
        desired_task: np.ndarray,
        desired_task_rate: np.ndarray,
        weights: ControlWeights,
        robustness: SingularityRobustness | None = None,
    ) -> RateSolution:
        """Eq. 25: ``qdot = (J^T W_t J + W_v)^-1 J^T W_t (Xdot_d + K (X_d - X))``.

        Rows whose task weight is zero drop out (a task switched off in a
        phase). With ``W_v = 0``, no damping and a square ``J`` of the remaining
        rows it solves ``J qdot = rhs`` directly: the normal equations would
        square the condition number. With ``robustness``, ``lambda^2 I`` is
        added to ``W_v`` as the smallest singular value of ``J`` falls below
        its threshold.

        Raises:
            SingularJacobianError: no damping and ``J`` singular (smallest
                singular value below ``singular_tolerance``) or not square.
        """
        q = np.asarray(q, dtype=float)
        system = self.active_system(q, desired_task, desired_task_rate, weights)
        jacobian, rhs = system.jacobian, system.rhs
        determinant, measure = jacobian_measures(jacobian)
        square = jacobian.shape[0] == jacobian.shape[1]
        damping = robustness.damping(measure) if robustness is not None else 0.0
        if not np.any(weights.velocity) and damping == 0.0:
            if not square or not measure >= self.singular_tolerance:
                raise SingularJacobianError(self._singular_message(q, jacobian, measure, determinant))
            rates = np.linalg.solve(jacobian, rhs)
        else:
            weighted_transpose = jacobian.T * system.task_weights
            normal_matrix = weighted_transpose @ jacobian + np.diag(weights.velocity + damping)
            rates = np.linalg.solve(normal_matrix, weighted_transpose @ rhs)
        return RateSolution(rates, system.nonholonomic_residual(rates), determinant, measure, damping)

    def _singular_message(self, q: np.ndarray, jacobian: np.ndarray, measure: float, determinant: float) -> str:
        tip = end_effector_in_vehicle_frame(q, self.geometry)
        where = (
            f"at q = {np.array2string(q, precision=5, separator=', ')}; "
            f"tip in vehicle frame {np.array2string(tip, precision=5)} m"
        )
        if jacobian.shape[0] != jacobian.shape[1]:
            return f"J has {jacobian.shape[0]} active rows for {jacobian.shape[1]} unknowns with W_v = 0 {where}"
        return (
            f"singular Jacobian (smallest singular value {measure:.3g}, det J = {determinant:.3g}) "
            f"with W_v = 0 and no singularity-robust damping {where}"
        )


def split_rates(configuration_rate: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(pdot, thetadot)``: rover rates (3) and arm joint rates (n) of ``qdot``."""
    return configuration_rate[:NUM_ROVER_COORDINATES], configuration_rate[NUM_ROVER_COORDINATES:]
