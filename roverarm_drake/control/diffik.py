"""Drake's differential inverse kinematics (``DoDifferentialInverseKinematics``, the overload that takes
``q``, ``v``, ``V``, ``J``, its parameters and the maps ``N``, ``N+``) on the base's reduced velocities.

The generalised velocity ``v`` is ``u`` of :mod:`~roverarm_drake.model.base_velocities` (``qdot = S(q) u``:
``N = S``, ``N+`` its pseudo-inverse), so every answer keeps the drive's no-slip rows. The Jacobian is
``J S`` on the task rows whose weight ``W_t`` is positive, and the desired velocity ``V`` their
``Xdot_d + K (X_d - X)`` (the gains ``K`` of the weights, as eq. 25 has them). Drake solves

    ``max alpha`` (cost ``-100 alpha``), then ``min |P (u - N+ K_c (q_nominal - q))|^2`` in the null space of
    ``J S``, subject to ``J S u = alpha V``, ``0 <= alpha <= 1``, ``q + S u dt`` within the joint position
    limits and ``u`` within its velocity limits,

with ``dt`` the limits' ``position_horizon`` (the look-ahead that turns position limits into rate limits
here too), the velocity limits the joint rate limits and those of the drive's limits that are bounds on
one reduced velocity (a differential drive's ``max_speed`` and ``max_yaw_rate``), and the joint centering
``K_c`` (``centering_gain`` on each joint with both position limits, toward their midpoint; none on the
others). The drive's other limits (a speed circle, a steering angle, wheel speeds) are kept as the
``dls`` solver keeps them: the controller scales the command into them. Drake's end-effector velocity
flag selects rows in its ``MultibodyPlant`` overloads only; here the rows are selected by ``W_t``.
Drake solves the QP with OSQP, with :data:`OSQP_OPTIONS` (a fixed ``rho``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pydrake.multibody.inverse_kinematics import (
    DifferentialInverseKinematicsParameters,
    DifferentialInverseKinematicsStatus,
    DoDifferentialInverseKinematics,
)
from pydrake.solvers import OsqpSolver

from roverarm_drake.control.holistic import active_rows_of
from roverarm_drake.control.law import ConfigurationControlLaw, ControlWeights, RateSolution
from roverarm_drake.control.qp import InfeasibleRatesError
from roverarm_drake.model.base_velocities import num_reduced_velocities, reduced_velocity_basis
from roverarm_drake.model.limits import RateLimits


@dataclass(frozen=True)
class DiffIkSettings:
    """The settings of the differential IK that the scenario does not give.

    Attributes:
        centering_gain: ``K_c`` (1/s) on each joint with both position limits (Drake's default is 0: none).
    """

    centering_gain: float = 1.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.centering_gain) and self.centering_gain >= 0):
            raise ValueError(
                f"DiffIkSettings.centering_gain: expected a finite number >= 0, got {self.centering_gain!r}"
            )


def reduced_velocity_bounds(
    law: ConfigurationControlLaw, q: np.ndarray, basis: np.ndarray, limits: RateLimits
) -> tuple[np.ndarray, np.ndarray]:
    """Bounds on ``u``: the joint rate limits, and each of the drive's rate constraints that is a bound on
    one entry of ``u`` (a row of ``A S`` with one non-zero entry) in both driving directions (the car's
    steering cone, one per direction, bounds no entry: ``diffik`` drives either way)."""
    layout = law.layout
    size = basis.shape[1]
    lower, upper = np.full(size, -math.inf), np.full(size, math.inf)
    if limits.max_joint_rates is not None:
        rates = np.asarray(limits.max_joint_rates, float)
        arm = slice(size - layout.num_joints, size)
        lower[arm], upper[arm] = -rates, rates
    phi, drive = float(q[layout.heading]), law.robot.drive
    rows, bounds = drive.rate_constraints(phi, layout.num_configurations, limits, 1)
    reverse = list(zip(*drive.rate_constraints(phi, layout.num_configurations, limits, -1), strict=True))
    for row, bound in zip(rows, bounds, strict=True):
        if not any(other == bound and np.array_equal(row, other_row) for other_row, other in reverse):
            continue  # a row of one driving direction only
        reduced = np.asarray(row, float) @ basis
        entries = np.flatnonzero(np.abs(reduced) > 1e-12 * max(1.0, float(np.max(np.abs(reduced)))))
        if len(entries) != 1:
            continue
        k = int(entries[0])
        value = bound / reduced[k]
        if reduced[k] > 0:
            upper[k] = min(upper[k], value)
        else:
            lower[k] = max(lower[k], value)
    return lower, upper


#: OSQP's options for Drake's QP: a fixed ``rho`` (OSQP's default adapts it on a timer, which makes it vary from
#: run to run and, on TIAGo near a singular ``J S``, cycle through the same values until its 4000 iterations are
#: spent, so that Drake reports no solution where ``u = 0, alpha = 0`` is feasible) and up to 40000 iterations.
OSQP_OPTIONS: dict[str, int] = {"adaptive_rho": 0, "max_iter": 40000}


class DifferentialIk:
    """Drake's ``DoDifferentialInverseKinematics`` on the reduced velocities, its parameters made once per
    controller (the position limits, the nominal posture, the centering gain and the time step); the
    velocity bounds are set at each solve (the drive's rows turn with the heading). Called as
    ``(q, X_d, Xdot_d, weights, previous direction) -> (solution, direction)``; the direction is passed
    through (the controller takes it from the command).

    Args:
        law: the control law.
        limits: the rover and arm limits.
        settings: the centering gain.
    """

    def __init__(
        self, law: ConfigurationControlLaw, limits: RateLimits, settings: DiffIkSettings | None = None
    ) -> None:
        self._law, self._limits = law, limits
        settings = settings or DiffIkSettings()
        layout = law.layout
        size, nq = num_reduced_velocities(layout), layout.num_configurations
        parameters = DifferentialInverseKinematicsParameters(nq, size)
        parameters.set_time_step(limits.position_horizon)
        for name, value in OSQP_OPTIONS.items():
            parameters.get_mutable_solver_options().SetOption(OsqpSolver.id(), name, value)
        lower, upper = np.full(nq, -math.inf), np.full(nq, math.inf)
        if limits.joint_lower is not None:
            lower[layout.arm] = limits.joint_lower
        if limits.joint_upper is not None:
            upper[layout.arm] = limits.joint_upper
        if np.isfinite(lower).any() or np.isfinite(upper).any():
            parameters.set_joint_position_limits((lower, upper))
        centred = np.isfinite(lower) & np.isfinite(upper)
        nominal = np.where(centred, 0.5 * (np.where(centred, lower, 0.0) + np.where(centred, upper, 0.0)), 0.0)
        parameters.set_nominal_joint_position(nominal)
        parameters.set_joint_centering_gain(np.diag(np.where(centred, settings.centering_gain, 0.0)))
        self._parameters = parameters
        self._servo: tuple[ControlWeights, ControlWeights] | None = None

    def _task_weights(self, weights: ControlWeights) -> ControlWeights:
        # The constraint rows dropped (J S has zeros there); the phase's weights object is kept between solves.
        if self._servo is None or self._servo[0] is not weights:
            task = np.array(weights.task, float)
            task[self._law.layout.constraint_rows] = 0.0
            self._servo = (weights, ControlWeights(weights.velocity, task, weights.gains))
        return self._servo[1]

    def __call__(
        self,
        q: np.ndarray,
        desired_task: np.ndarray,
        desired_task_rate: np.ndarray,
        weights: ControlWeights,
        previous_direction: int = 1,
    ) -> tuple[RateSolution, int]:
        """The rates ``qdot = S u`` of Drake's answer.

        Raises:
            InfeasibleRatesError: Drake finds no solution (no rates inside the limits).
        """
        law, layout = self._law, self._law.layout
        q = np.asarray(q, float)
        system = law.active_system(q, desired_task, desired_task_rate, self._task_weights(weights))
        rows = np.zeros((layout.num_constraints, layout.num_configurations))
        law.robot.drive.write_constraint_rows(q, rows)
        basis = reduced_velocity_basis(rows, layout)
        self._parameters.set_joint_velocity_limits(reduced_velocity_bounds(law, q, basis, self._limits))
        result = DoDifferentialInverseKinematics(
            q,
            np.zeros(basis.shape[1]),
            system.rhs,
            system.jacobian @ basis,
            self._parameters,
            np.asfortranarray(basis),
            np.asfortranarray(np.linalg.pinv(basis)),
        )
        if result.status == DifferentialInverseKinematicsStatus.kNoSolutionFound:
            raise InfeasibleRatesError(f"differential IK found no rates at q = {np.array2string(q, precision=5)}")
        rates = basis @ np.asarray(result.joint_velocities, float)
        full = system.full_jacobian
        solution = RateSolution(
            rates, full, active_rows_of(full, weights), 0.0, None, system.task, layout.constraint_rows
        )
        return solution, previous_direction
