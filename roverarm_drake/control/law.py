"""The configuration control law (eq. 20-25), as plain functions of arrays.

The stacked Jacobian ``J`` has its rows in the order of the robot's
:class:`~roverarm_drake.model.layout.Layout`: the drive's constraint rows (the
non-holonomic row of a car-like rover or a differential drive, none for a
holonomic base), the end-effector rows, the ``r`` extra-task rows. Its task vector
``X = [x_e, y_e, z_1 .. z_r]`` has no entry for a constraint row, which is
not integrable; the right-hand side of such a row is always zero.

This is the controller's hot path (it runs at every derivative evaluation),
so :class:`ConfigurationControlLaw` builds what does not depend on ``q`` once:
the rows of affine tasks and their offsets. The singularity
diagnostics are computed only when asked for (the loggers ask once per log
period), except where a decision needs them.
"""

from __future__ import annotations

import math
import operator
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import NamedTuple

import numpy as np
from pydrake.math import inv
from scipy.linalg import lapack

from roverarm_drake.model.arm import tip_task_of
from roverarm_drake.model.layout import Layout
from roverarm_drake.model.robot import RoverArm
from roverarm_drake.model.tasks import ExtraTask


class SingularJacobianError(RuntimeError):
    """The square Jacobian is singular and no damping (``W_v = 0``) is there to help."""


@dataclass(frozen=True, eq=False)
class ControlWeights:
    """Diagonals of the weights and gains of eq. 25 (all >= 0).

    Each field is stored as a read-only 1-D float array (a copy of what was given, a
    list or an array), checked finite and >= 0 when built, so an update reads
    ``dataclasses.replace(weights, gains=5 * weights.gains)``. Sizes are checked
    against the task set where the weights are used (the controller's ``set_weights``).
    Two ControlWeights are equal when their entries are.

    Attributes:
        velocity: ``W_v = diag(W_a, W_b)``, size n + 3, on ``[pdot, thetadot]``.
        task: ``W_t = diag(W_r, W_e, W_c)``, one per row of ``J``, in its order.
        gains: ``K``, one per row of ``J``, in its order; 0 on the constraint rows.

    Raises:
        ValueError: a field that is not a 1-D array of finite numbers >= 0, naming the field.
    """

    velocity: np.ndarray
    task: np.ndarray
    gains: np.ndarray

    def __post_init__(self) -> None:
        for name in ("velocity", "task", "gains"):
            try:
                values = np.array(getattr(self, name), dtype=float)
            except (TypeError, ValueError):
                raise ValueError(f"ControlWeights.{name}: expected a 1-D array of numbers") from None
            if values.ndim != 1 or not np.all(np.isfinite(values)) or np.any(values < 0):
                shown = np.array2string(values, threshold=8, precision=6)
                raise ValueError(f"ControlWeights.{name}: expected a 1-D array of finite numbers >= 0, got {shown}")
            values.setflags(write=False)
            object.__setattr__(self, name, values)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, ControlWeights):
            return NotImplemented
        return all(np.array_equal(getattr(self, n), getattr(other, n)) for n in ("velocity", "task", "gains"))

    def __hash__(self) -> int:
        return hash(tuple(getattr(self, n).tobytes() for n in ("velocity", "task", "gains")))

    @cached_property
    def active_rows(self) -> np.ndarray | None:
        """Rows with a positive task weight, or None when all are (no selection needed)."""
        active = np.asarray(self.task) > 0
        return None if active.all() else active

    @cached_property
    def undamped(self) -> bool:
        """Whether ``W_v = 0``."""
        return not np.any(self.velocity)

    @cached_property
    def velocity_diagonal(self) -> np.ndarray:
        """``diag(W_v)`` as a matrix."""
        return np.diag(np.asarray(self.velocity, float))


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


def hadamard_ratio(jacobian: np.ndarray, lu_factors: np.ndarray | None = None) -> float:
    """``|det J| / prod(|row_i|)`` of a square ``J``: 1 for orthogonal rows, 0 when singular.

    A scale-free closeness-to-singularity test, nearly free given the LU factors
    of ``J`` (``lu_factors``, as LAPACK's ``dgesv`` returns them), used to stop
    an undamped solve; the diagnostics report the smallest singular value.
    """
    if lu_factors is None:
        lu_factors = lapack.dgetrf(jacobian)[0]
    return _ratio_from_rows(lu_factors, jacobian.tolist())


def _ratio_from_rows(lu_factors: np.ndarray, rows: list[list[float]], other_rows_norms_squared: float = 1.0) -> float:
    """:func:`hadamard_ratio` from the LU factors and the rows of ``J`` as lists; the squared norms of
    rows not in ``rows`` multiply as ``other_rows_norms_squared``. Scalar math: numpy reductions
    cost more than the whole sum on rows this short."""
    determinant = math.prod(lu_factors.diagonal().tolist())
    norms_squared = other_rows_norms_squared * math.prod(sum(map(operator.mul, row, row)) for row in rows)
    return abs(determinant) / math.sqrt(norms_squared)


def singular_values(matrix: np.ndarray) -> np.ndarray:
    """Singular values of a float matrix, largest first: LAPACK's ``dgesdd`` (numpy's own routine for
    them) called directly, half the cost of ``numpy.linalg.svd`` on these small matrices; numpy's
    when LAPACK reports a failure, so that it raises as numpy does."""
    _, values, _, info = lapack.dgesdd(matrix, compute_uv=0)
    return values if info == 0 else np.linalg.svd(matrix, compute_uv=False)


class RateSolution:
    """What one solve of eq. 25 yields; the diagnostics are computed on demand.

    Attributes:
        configuration_rate: ``qdot``, size n + 3.
        full_jacobian: all rows of ``J`` at the solve's ``q``.
        jacobian: the active rows of ``J`` the solve used.
        damping: the singularity-robust ``lambda^2`` used (0 far from singularities).
        task: the task vector ``X(q)`` at the solve's ``q``, size 2 + r (None when not given).
        constraint_rows: the rows of ``J`` that are the drive's constraints (its layout's
            ``constraint_rows``; empty for a holonomic base).
        normal_factor: the upper Cholesky factor ``C`` of the normal matrix ``C^T C = J^T W_t J + W_v + lambda^2 I``
            the solve factored (LAPACK's ``dposv``), when it solved the normal equations (None: a square
            ``J qdot = rhs``, or another solver).
    """

    def __init__(
        self,
        configuration_rate: np.ndarray,
        full_jacobian: np.ndarray,
        jacobian: np.ndarray | None = None,
        damping: float = 0.0,
        singular_values: np.ndarray | None = None,
        task: np.ndarray | None = None,
        constraint_rows: slice = slice(0, 0),
        normal_factor: np.ndarray | None = None,
    ) -> None:
        self.configuration_rate = configuration_rate
        self.normal_factor = normal_factor
        self.constraint_rows = constraint_rows
        self.full_jacobian = full_jacobian
        self.jacobian = full_jacobian if jacobian is None else jacobian
        self.damping = damping
        self.task = task
        # Computed on first use (plain attributes: functools.cached_property takes a lock per first
        # access on Python 3.11, which costs more than the residual itself).
        self._singular_values = singular_values
        self._residual: float | None = None
        self._determinant: float | None = None

    @property
    def nonholonomic_residual(self) -> float:
        """The constraint rows' residual ``[sin phi, -cos phi, c, 0..] . qdot`` (m/s): the one of
        largest magnitude, 0 without constraint rows."""
        if self._residual is None:
            residuals = self.full_jacobian[self.constraint_rows] @ self.configuration_rate
            self._residual = float(residuals[np.argmax(np.abs(residuals))]) if len(residuals) else 0.0
        return self._residual

    @property
    def singular_values(self) -> np.ndarray:
        """Singular values of the active ``J``, largest first."""
        if self._singular_values is None:
            self._singular_values = singular_values(self.jacobian)
        return self._singular_values

    @property
    def singularity_measure(self) -> float:
        """Smallest singular value of the active ``J``."""
        return float(self.singular_values[-1])

    @property
    def jacobian_determinant(self) -> float:
        """``det J`` when square, else ``sqrt(det(J J^T))`` (the product of the singular values)."""
        if self._determinant is None:
            if self.jacobian.shape[0] == self.jacobian.shape[1]:
                self._determinant = float(np.linalg.det(self.jacobian))
            else:
                self._determinant = float(np.prod(self.singular_values))
        return self._determinant


class ActiveSystem(NamedTuple):
    """The weighted linear system of one solve: rows of ``J`` with a positive task weight.

    Attributes:
        full_jacobian: all rows of ``J``.
        jacobian: the active rows.
        rhs: ``Xdot_d + K (X_d - X)`` of the active rows.
        task_weights: ``W_t`` of the active rows.
        task: the task vector ``X(q)``, size 2 + r.
    """

    full_jacobian: np.ndarray
    jacobian: np.ndarray
    rhs: np.ndarray
    task_weights: np.ndarray
    task: np.ndarray


class ConfigurationControlLaw:
    """Stacks the rows of ``J`` for one robot and one set of extra tasks, and solves eq. 25.

    The rows follow the robot's layout with ``r = len(tasks)`` (:attr:`layout`): the drive's
    constraint rows, the end-effector rows, the task rows.

    Args:
        robot: the robot model (drive and arm).
        tasks: the ``r`` extra tasks, in row order.
        singular_tolerance: with ``W_v = 0`` and no damping, a solve where the
            Hadamard ratio of ``J`` (:func:`hadamard_ratio`) is below this raises
            :class:`SingularJacobianError`.
    """

    def __init__(
        self,
        robot: RoverArm,
        tasks: Sequence[ExtraTask],
        singular_tolerance: float = 1e-6,
    ) -> None:
        for task in tasks:
            task.validate(robot)
        self.robot = robot
        self.tasks = tuple(tasks)
        self.singular_tolerance = singular_tolerance
        self.layout = layout = robot.with_tasks(len(self.tasks))
        self._drive, self._arm = robot.drive, robot.arm
        # The end effector's error where it is not X_d - X: log(R_d R^T) on the orientation of a pose task.
        tip = tip_task_of(robot.arm)
        self._tip_error = tip.error if tip.orientation else None
        size = layout.num_configurations
        # Rows and offsets of the affine tasks, z = c + A q; the others are evaluated per call.
        self._affine = np.array([k for k, t in enumerate(self.tasks) if t.affine], dtype=int)
        # Their entries in the task vector: a slice when contiguous (the usual case), cheaper to assign.
        slots = layout.extra_tasks.start + self._affine
        contiguous = len(slots) > 0 and np.array_equal(slots, np.arange(slots[0], slots[0] + len(slots)))
        self._affine_slots = slice(int(slots[0]), int(slots[-1]) + 1) if contiguous else slots
        self._general = [k for k, t in enumerate(self.tasks) if not t.affine]
        zero = np.zeros(size)
        rows = [self.tasks[k].jacobian(robot, zero) for k in self._affine]
        self._affine_rows = np.array(rows).reshape(len(rows), size)
        self._affine_offsets = np.array([self.tasks[k].value(robot, zero) for k in self._affine], float)
        # J with its constant rows, those of the affine tasks, filled in.
        first_task_row = layout.task_rows.start
        self._jacobian_template = np.zeros((self.num_rows, size))
        self._jacobian_template[first_task_row + self._affine] = self._affine_rows
        # Squared norms of the rows that do not change with q: the constraint rows (the no-slip row
        # [sin, -cos, c]: 1 + c^2) and the affine task rows (for the Hadamard ratio).
        self._fixed_row_norms_squared = robot.drive.constraint_row_norms_squared * float(
            np.prod(np.sum(self._affine_rows**2, axis=1))
        )
        # The others: the end-effector rows and those of the general tasks (a slice when there are none).
        end_effector = layout.end_effector_rows
        self._varying_rows = (
            end_effector
            if not self._general
            else [*range(end_effector.start, end_effector.stop), *(first_task_row + k for k in self._general)]
        )

    @property
    def num_tasks(self) -> int:
        """Size of the task vector ``X`` (end effector and extra tasks)."""
        return self.layout.num_tasks

    @property
    def num_rows(self) -> int:
        """Rows of ``J`` (constraints, end effector, extra tasks)."""
        return self.layout.num_rows

    @property
    def is_square(self) -> bool:
        """Whether ``J`` is square."""
        return self.num_rows == self.layout.num_configurations

    def check_weights(self, weights: ControlWeights, where: str = "") -> None:
        """That ``weights`` fit these rows: sizes, finite entries >= 0, no gain on a constraint row (it is not
        integrable), and a square ``J`` of the rows with a positive weight when ``W_v = 0``.

        Raises:
            ValueError: naming the entry, prefixed by ``where``.
        """
        layout = self.layout
        sizes = {
            "velocity": (weights.velocity, layout.num_configurations),
            "task": (weights.task, layout.num_rows),
            "gains": (weights.gains, layout.num_rows),
        }
        for name, (values, size) in sizes.items():
            values = np.asarray(values, float)
            if values.shape != (size,):
                raise ValueError(f"{where}weights.{name} must have {size} entries, got {values.shape}")
            if not np.all(np.isfinite(values)) or np.any(values < 0):
                raise ValueError(f"{where}weights.{name} must be finite and >= 0, got {values.tolist()}")
        for row in range(layout.num_constraints):
            if weights.gains[row] != 0:
                raise ValueError(
                    f"{where}feedback_gains[{row}] (the non-holonomic row) must be 0: it is not integrable"
                )
        active_rows = int(np.count_nonzero(weights.task))
        # Even with singularity-robust damping: far from singularities it is zero, and a
        # non-square J with W_v = 0 has no unique solution there.
        if not np.any(weights.velocity) and active_rows != layout.num_configurations:
            raise ValueError(
                f"{where}with W_v = 0 the Jacobian must be square: {active_rows} rows with a positive weight "
                f"for {layout.num_configurations} unknowns; give W_v a positive entry or change the tasks"
            )

    def task_vector(self, q: np.ndarray) -> np.ndarray:
        """``X = [x_e, y_e, z_1 .. z_r]`` at ``q`` (also for AutoDiffXd arrays)."""
        q = np.asarray(q)
        position, _ = self._arm.tip_position_and_jacobian(q, self.layout)
        values = [task.value(self.robot, q) for task in self.tasks]
        return np.concatenate([position, np.array(values, dtype=q.dtype)])

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """The stacked ``J`` at float ``q``."""
        return self._task_and_jacobian(np.asarray(q, float))[1]

    def _task_and_jacobian(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        layout = self.layout
        jacobian = self._jacobian_template.copy()
        self._drive.write_constraint_rows(q, jacobian[layout.constraint_rows])
        task = np.empty(layout.num_tasks)
        task[layout.end_effector] = self._arm.write_tip_jacobian(q, layout, jacobian[layout.end_effector_rows])
        if len(self._affine):
            task[self._affine_slots] = self._affine_offsets + self._affine_rows @ q
        first_entry, first_row = layout.extra_tasks.start, layout.task_rows.start
        for k in self._general:
            task[first_entry + k] = self.tasks[k].value(self.robot, q)
            jacobian[first_row + k] = self.tasks[k].jacobian(self.robot, q)
        return task, jacobian

    def right_hand_side(
        self, q: np.ndarray, desired_task: np.ndarray, desired_task_rate: np.ndarray, gains: np.ndarray
    ) -> np.ndarray:
        """``Xdot_d + K (X_d - X)``, zero on the constraint rows (one entry per row of ``J``); on the orientation
        rows of a pose task ``X_d - X`` is ``log(R_d R^T)`` (:meth:`~roverarm_drake.model.arm.TipTask.error`)."""
        task, _ = self._task_and_jacobian(np.asarray(q, float))
        return self._rhs(task, desired_task, desired_task_rate, gains)

    def _rhs(self, task: np.ndarray, desired_task, desired_task_rate, gains) -> np.ndarray:
        layout = self.layout
        rhs = np.empty(layout.num_rows)
        rhs[layout.constraint_rows] = 0.0
        if self._tip_error is None:
            rows = layout.task_in_rows
            rhs[rows] = desired_task_rate + gains[rows] * (desired_task - task)
            return rhs
        # The end effector's rows with its own error, the extra tasks' rows with X_d - X (entry by entry the
        # values of the formula above).
        entries, tip_rows = layout.end_effector, layout.end_effector_rows
        error = self._tip_error(desired_task[entries], task[entries])
        rhs[tip_rows] = desired_task_rate[entries] + gains[tip_rows] * error
        if layout.num_extra_tasks:
            extra, rows = layout.extra_tasks, layout.task_rows
            rhs[rows] = desired_task_rate[extra] + gains[rows] * (desired_task[extra] - task[extra])
        return rhs

    def active_system(
        self, q: np.ndarray, desired_task: np.ndarray, desired_task_rate: np.ndarray, weights: ControlWeights
    ) -> ActiveSystem:
        """The rows of ``J`` and ``rhs`` whose task weight is positive, at ``q``."""
        task, full_jacobian = self._task_and_jacobian(np.asarray(q, float))
        return self._active_system(task, full_jacobian, desired_task, desired_task_rate, weights)

    def active_system_of(
        self, solution: RateSolution, desired_task: np.ndarray, desired_task_rate: np.ndarray, weights: ControlWeights
    ) -> ActiveSystem:
        """:meth:`active_system` at the ``q`` of ``solution``, a solve of eq. 25 there (its ``X`` and ``J``, not
        computed again)."""
        return self._active_system(solution.task, solution.full_jacobian, desired_task, desired_task_rate, weights)

    def _active_system(
        self, task: np.ndarray, full_jacobian: np.ndarray, desired_task, desired_task_rate, weights: ControlWeights
    ) -> ActiveSystem:
        rhs = self._rhs(task, desired_task, desired_task_rate, weights.gains)
        active = weights.active_rows
        if active is None:
            return ActiveSystem(full_jacobian, full_jacobian, rhs, weights.task, task)
        return ActiveSystem(full_jacobian, full_jacobian[active], rhs[active], weights.task[active], task)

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
            SingularJacobianError: no damping and ``J`` singular (Hadamard ratio
                below ``singular_tolerance``) or not square.
        """
        q = np.asarray(q, dtype=float)
        full_jacobian, jacobian, rhs, task_weights, task = self.active_system(
            q, desired_task, desired_task_rate, weights
        )
        values = normal_factor = None
        damping = 0.0
        if robustness is not None:
            values = singular_values(jacobian)
            damping = robustness.damping(float(values[-1]))
        if weights.undamped and damping == 0.0:
            # LAPACK directly: numpy.linalg.solve costs several times more on these small systems.
            if jacobian.shape[0] != jacobian.shape[1]:
                raise SingularJacobianError(self._singular_message(q, jacobian))
            lu_factors, _, rates, info = lapack.dgesv(jacobian, rhs)
            ratio = (
                self._hadamard_ratio(jacobian, lu_factors)
                if weights.active_rows is None
                else hadamard_ratio(jacobian, lu_factors)
            )
            if info != 0 or not ratio >= self.singular_tolerance:
                raise SingularJacobianError(self._singular_message(q, jacobian))
        else:
            weighted_transpose = jacobian.T * task_weights
            # np.dot: the BLAS calls of @ with less set-up.
            normal_matrix = np.dot(weighted_transpose, jacobian) + weights.velocity_diagonal
            if damping:
                normal_matrix += damping * np.eye(len(q))
            normal_factor, rates, info = lapack.dposv(normal_matrix, np.dot(weighted_transpose, rhs))
            if info != 0:
                raise SingularJacobianError(self._singular_message(q, jacobian))
        return RateSolution(
            rates, full_jacobian, jacobian, damping, values, task, self.layout.constraint_rows, normal_factor
        )

    def jacobian_any_scalar(self, q: np.ndarray) -> np.ndarray:
        """The stacked ``J`` at ``q`` of any scalar type (object arrays of ``AutoDiffXd``), from the
        same kinematics and task functions as the float path."""
        q = np.asarray(q)
        _, end_effector = self._arm.tip_position_and_jacobian(q, self.layout)
        rows = [*self._drive.constraint_rows(q, self.layout.num_configurations), *end_effector]
        rows += [np.asarray(task.jacobian(self.robot, q), dtype=q.dtype) for task in self.tasks]
        return np.array(rows, dtype=q.dtype)

    def solve_any_scalar(
        self,
        q: np.ndarray,
        desired_task: np.ndarray,
        desired_task_rate: np.ndarray,
        velocity_weights: np.ndarray,
        task_weights: np.ndarray,
        gains: np.ndarray,
    ) -> np.ndarray:
        """Eq. 25 at ``q`` of any scalar type (``AutoDiffXd``: the weights and gains may carry
        derivatives too), without singularity-robust damping: rows whose task weight is zero drop
        out; with ``W_v = 0`` and a square ``J`` it solves ``J qdot = rhs`` (:func:`pydrake.math.inv`).

        Raises:
            SingularJacobianError: ``W_v = 0`` and the active ``J`` not square.
        """
        q = np.asarray(q)
        layout = self.layout
        jacobian = self.jacobian_any_scalar(q)
        task = self.task_vector(q)
        error = desired_task - task
        if self._tip_error is not None:
            error[layout.end_effector] = self._tip_error(desired_task[layout.end_effector], task[layout.end_effector])
        feedback = desired_task_rate + gains[layout.task_in_rows] * error
        rhs = np.concatenate([[0.0 * q[0]] * layout.num_constraints, feedback])
        values = np.array([float(getattr(w, "value", lambda w=w: w)()) for w in task_weights])
        active = values > 0
        jacobian, rhs, task_weights = jacobian[active], rhs[active], np.asarray(task_weights)[active]
        undamped = not any(float(getattr(w, "value", lambda w=w: w)()) for w in velocity_weights)
        if undamped:
            if jacobian.shape[0] != jacobian.shape[1]:
                raise SingularJacobianError(f"J has {jacobian.shape[0]} active rows for {jacobian.shape[1]} unknowns")
            return inv(jacobian) @ rhs
        weighted_transpose = jacobian.T * task_weights
        normal_matrix = weighted_transpose @ jacobian + np.diag(velocity_weights)
        return inv(normal_matrix) @ (weighted_transpose @ rhs)

    def _hadamard_ratio(self, jacobian: np.ndarray, lu_factors: np.ndarray) -> float:
        """:func:`hadamard_ratio` of the full square ``J`` (every row active), with the norms of its
        fixed rows known: only the end-effector and general task rows are summed."""
        return _ratio_from_rows(lu_factors, jacobian[self._varying_rows].tolist(), self._fixed_row_norms_squared)

    def _singular_message(self, q: np.ndarray, jacobian: np.ndarray) -> str:
        where = f"at q = {np.array2string(q, precision=5, separator=', ')}"
        in_vehicle_frame = getattr(self._arm, "tip_in_vehicle_frame", None)
        if in_vehicle_frame is not None:
            tip = in_vehicle_frame(q, self.layout)
            where += f"; tip in vehicle frame {np.array2string(tip, precision=5)} m"
        if jacobian.shape[0] != jacobian.shape[1]:
            return f"J has {jacobian.shape[0]} active rows for {jacobian.shape[1]} unknowns with W_v = 0 {where}"
        diagnostics = RateSolution(np.zeros(len(q)), jacobian)
        return (
            f"singular Jacobian (smallest singular value {diagnostics.singularity_measure:.3g}, "
            f"det J = {diagnostics.jacobian_determinant:.3g}) with W_v = 0 and no singularity-robust damping {where}"
        )


def command_from_rates(controls: Sequence, configuration_rate: np.ndarray, layout: Layout) -> np.ndarray:
    """The command: the drive's ``controls`` (``[v, gamma]``, ``[v, omega]``, ``[v_x, v_y, omega]``) and
    the arm rates of ``qdot``."""
    # The arm rates end qdot: copy its tail from where the command starts and overwrite the controls
    # (one allocation).
    start = layout.num_base - layout.num_controls
    command = configuration_rate[start:].copy()
    command[: layout.num_controls] = controls
    return command
