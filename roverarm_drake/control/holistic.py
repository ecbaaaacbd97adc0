"""The holistic QP of Haviland, Suenderhauf and Corke ("A Holistic Approach to Reactive Mobile
Manipulation", IEEE RA-L 7(2), 2022; their code: github.com/jhavl/holistic), on this package's robots.

Its variables are the reduced velocities ``u`` of the base and arm (:mod:`~roverarm_drake.model.base_velocities`,
``qdot = S(q) u``: the base never slips) and a slack ``delta`` of one entry per active task row. It minimises

    ``1/2 u^T W_u u + 1/(2 e) |delta|^2 + c^T u``  subject to  ``J S u + delta = nu``

with the P-servo ``nu = Xdot_d + k_s (X_d - X)`` on the task rows whose weight ``W_t`` is positive (the
orientation rows of a pose tip at ``1.3 k_s``), ``e`` the tip's position error (its 1-norm, m, floored at
``min_error``), ``W_u = lambda diag(1/e on the base, 1 on the arm)``, and the linear term ``c``: minus
the gradient of the arm's manipulability ``sqrt(det(J_a J_a^T))`` (``J_a`` the tip rows' arm columns) on the arm
rates and ``-k_eps theta_eps`` on the yaw rate, ``theta_eps`` the angle of the tip seen from P in the
rover's frame (so the base turns to face the tip). As the error shrinks the slack costs more and the
base less, so that the tip converges and the arm does the last of the motion. The inequalities: a
velocity damper on each limited joint (``thetadot <= xi (rho - rho_s) / (rho_i - rho_s)`` within ``rho_i`` of a
limit, ``rho`` the distance to it), the joint rate limits, ``|delta| <= slack_bound``, and the drive's rate
constraints on ``S u`` (:meth:`~roverarm_drake.model.DriveModel.rate_constraints`; with a steering limit both
driving directions are solved and the cheaper is taken, with the hysteresis of the limited QP, where
``switch_direction`` allows it: the controller's memory update).

Two forms of the same QP: :class:`HolisticQP`, prepared once per controller and solved by DAQP, and
:func:`solve_holistic_plain`, a Drake ``MathematicalProgram`` per solve; a test holds the two equal.
The parameters and their sources are in docs/baselines.md.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import NamedTuple

import daqp
import numpy as np
from pydrake.solvers import MathematicalProgram, Solve, SolverOptions

from roverarm_drake.control.law import ConfigurationControlLaw, ControlWeights, RateSolution, singular_values
from roverarm_drake.control.qp import DAQP_PRIMAL_TOLERANCE, InfeasibleRatesError, takes_other_direction
from roverarm_drake.model.arm import tip_task_of
from roverarm_drake.model.base_velocities import num_reduced_velocities, reduced_velocity_basis
from roverarm_drake.model.layout import Layout
from roverarm_drake.model.limits import RateLimits

#: DAQP's exit flags (an optimum; no point inside the constraints) and its sense flag of an equality row.
_DAQP_OPTIMAL, _DAQP_INFEASIBLE, _DAQP_EQUALITY = 1, -1, 5
#: Step (rad) of the central differences of the manipulability.
_GRADIENT_STEP = 1e-6


@dataclass(frozen=True)
class HolisticParameters:
    """The holistic QP's parameters; the defaults are those of Haviland et al.'s code (docs/baselines.md).

    Attributes:
        velocity_weight: ``lambda``, the weight of the joint rates (their ``Y = 0.01``).
        servo_gain: ``k_s`` of the P-servo (1/s; their ``p_servo`` gain 1.5).
        angular_gain_factor: the P-servo's factor on the orientation rows of a pose tip (their 1.3).
        base_angle_gain: ``k_eps`` of the base-angle term (1/s; their 0.5).
        damper_stop: ``rho_s`` (rad), the closest a joint may come to a limit (their 0.1).
        damper_influence: ``rho_i`` (rad), where the damper starts acting (their 0.9).
        damper_gain: ``xi`` (1/s; the toolbox's ``joint_velocity_damper`` default 1.0).
        slack_bound: ``|delta_i|`` at most this (m/s, rad/s; their 10).
        min_error: the floor of ``e`` (m; this package's: their loop stops at 0.02 m, this one holds the target).
    """

    velocity_weight: float = 0.01
    servo_gain: float = 1.5
    angular_gain_factor: float = 1.3
    base_angle_gain: float = 0.5
    damper_stop: float = 0.1
    damper_influence: float = 0.9
    damper_gain: float = 1.0
    slack_bound: float = 10.0
    min_error: float = 1e-4

    def __post_init__(self) -> None:
        for item in dataclasses.fields(self):
            value = getattr(self, item.name)
            positive = item.name != "base_angle_gain"
            if not math.isfinite(value) or value < 0 or (positive and value == 0):
                raise ValueError(f"HolisticParameters.{item.name}: expected a finite number > 0, got {value!r}")
        if not self.damper_influence > self.damper_stop:
            raise ValueError(
                f"HolisticParameters.damper_influence: must exceed damper_stop ({self.damper_stop}), "
                f"got {self.damper_influence}"
            )


def manipulability(law: ConfigurationControlLaw, q: np.ndarray) -> float:
    """``sqrt(det(J_a J_a^T))`` of the tip rows' arm columns ``J_a`` at float ``q`` (0 when they have more rows
    than the arm has joints, or are singular): the arm's float fast path, no other row of ``J``."""
    layout = law.layout
    return _manipulability_into(
        law, np.asarray(q, float), np.zeros((layout.num_end_effector, layout.num_configurations))
    )


def _manipulability_into(law: ConfigurationControlLaw, q: np.ndarray, jacobian: np.ndarray) -> float:
    """:func:`manipulability` at float ``q``, the tip rows written into ``jacobian`` (every entry overwritten)."""
    layout = law.layout
    law.robot.arm.write_tip_jacobian(q, layout, jacobian)
    arm = jacobian[:, layout.arm]
    if arm.shape[0] > arm.shape[1]:
        return 0.0
    # The product of J_a's singular values (LAPACK directly: a determinant through numpy costs more).
    return math.prod(singular_values(arm).tolist())


def manipulability_gradient(law: ConfigurationControlLaw, q: np.ndarray) -> np.ndarray:
    """The gradient of :func:`manipulability` in the arm joints (central differences of step 1e-6 rad, any arm)."""
    layout = law.layout
    q = np.asarray(q, float)
    gradient = np.zeros(layout.num_joints)
    if layout.num_end_effector > layout.num_joints:
        return gradient  # the measure is 0 at every configuration
    jacobian = np.zeros((layout.num_end_effector, layout.num_configurations))  # one buffer for every evaluation
    for k, index in enumerate(range(layout.arm.start, layout.arm.stop)):
        ahead, behind = q.copy(), q.copy()
        ahead[index] += _GRADIENT_STEP
        behind[index] -= _GRADIENT_STEP
        gradient[k] = (_manipulability_into(law, ahead, jacobian) - _manipulability_into(law, behind, jacobian)) / (
            2 * _GRADIENT_STEP
        )
    return gradient


def damper_scales(arm: object, limits: RateLimits, num_joints: int) -> np.ndarray:
    """Each arm joint's factor on the damper's ``rho_s``, ``rho_i`` and ``xi``: 1 on a revolute joint (their
    values are radians), ``range / (2 pi)`` on a prismatic joint with both position limits (its travel plays
    a revolute joint's full turn, so the damper keeps the same fractions of it and the same slope
    ``xi / (rho_i - rho_s)``; TIAGo's 0.35 m torso: 5.6 mm and 50 mm), 1 on a prismatic joint without two (an arm
    that gives no ``joint_types``, a planar one, is revolute)."""
    types = getattr(arm, "joint_types", None)
    scales = np.ones(num_joints)
    if types is None or limits.joint_lower is None or limits.joint_upper is None:
        return scales
    travel = np.asarray(limits.joint_upper, float) - np.asarray(limits.joint_lower, float)
    for k, kind in enumerate(types):
        if kind == "prismatic" and math.isfinite(travel[k]) and travel[k] > 0:
            scales[k] = travel[k] / (2 * math.pi)
    return scales


def damper_bounds(
    theta: np.ndarray, limits: RateLimits, parameters: HolisticParameters, scales: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper bounds on ``thetadot`` (rad/s, m/s): the joint rate limits and the velocity dampers,
    their ``rho_s``, ``rho_i`` and ``xi`` times ``scales`` (:func:`damper_scales`; default 1 on each joint)."""
    n = len(theta)
    upper = np.full(n, math.inf) if limits.max_joint_rates is None else np.asarray(limits.max_joint_rates, float)
    lower = -upper
    scales = np.ones(n) if scales is None else np.asarray(scales, float)
    gain, stop = parameters.damper_gain * scales, parameters.damper_stop * scales
    influence = parameters.damper_influence * scales
    span = influence - stop
    if limits.joint_upper is not None:
        distance = np.asarray(limits.joint_upper, float) - theta
        near = distance < influence
        upper = np.where(near, np.minimum(upper, gain * (distance - stop) / span), upper)
    if limits.joint_lower is not None:
        distance = theta - np.asarray(limits.joint_lower, float)
        near = distance < influence
        lower = np.where(near, np.maximum(lower, -gain * (distance - stop) / span), lower)
    return lower, upper


class HolisticData(NamedTuple):
    """One holistic QP, ``x = [u, delta]``: cost ``1/2 x^T diag(hessian) x + linear . x``, equalities
    ``equality x = nu``, bounds ``lower <= x <= upper``; the drive's rows (in ``qdot``) come per direction.

    Attributes:
        hessian: the diagonal of the cost's Hessian.
        linear: the linear term.
        equality: ``[J S, I]`` on the active task rows.
        nu: the P-servo's velocity on them.
        lower, upper: the bounds of ``x``.
        basis: ``S(q)``.
        full_jacobian, jacobian, task: ``J`` at ``q``, its active task rows, ``X(q)``.
        constant: ``1/2 sum(linear^2 / hessian)``: added to the cost, it makes the unconstrained minimum 0
            (the costs of the two driving directions are compared with a relative hysteresis).
    """

    hessian: np.ndarray
    linear: np.ndarray
    equality: np.ndarray
    nu: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    basis: np.ndarray
    full_jacobian: np.ndarray
    jacobian: np.ndarray
    task: np.ndarray
    constant: float


def servo_gains(law: ConfigurationControlLaw, parameters: HolisticParameters) -> np.ndarray:
    """The P-servo's gain on each row of ``J``: 0 on the constraint rows, ``k_s`` on the others, times the
    angular factor on the orientation rows of a pose tip."""
    layout = law.layout
    gains = np.full(layout.num_rows, parameters.servo_gain)
    gains[layout.constraint_rows] = 0.0
    orientation = tip_task_of(law.robot.arm).orientation_entries
    if orientation is not None:
        start = layout.end_effector_rows.start
        gains[start + orientation.start : start + orientation.stop] *= parameters.angular_gain_factor
    return gains


def holistic_data(
    law: ConfigurationControlLaw,
    parameters: HolisticParameters,
    limits: RateLimits,
    q: np.ndarray,
    desired_task: np.ndarray,
    desired_task_rate: np.ndarray,
    servo_weights: ControlWeights,
) -> HolisticData:
    """The holistic QP at ``q``; ``servo_weights`` are the problem's task weights (zero on the constraint
    rows) with the P-servo's gains (:func:`servo_gains`)."""
    layout = law.layout
    system = law.active_system(q, desired_task, desired_task_rate, servo_weights)
    jacobian, nu, task = system.jacobian, system.rhs, system.task
    rows = np.zeros((layout.num_constraints, layout.num_configurations))
    law.robot.drive.write_constraint_rows(q, rows)
    basis = reduced_velocity_basis(rows, layout)
    size, slack = basis.shape[1], len(nu)
    num_base = size - layout.num_joints
    tip = tip_task_of(law.robot.arm)
    position = layout.end_effector.start + np.arange(tip.num_position)
    error = max(float(np.sum(np.abs(desired_task[position] - task[position]))), parameters.min_error)
    weight = parameters.velocity_weight
    hessian = np.empty(size + slack)
    hessian[:num_base], hessian[num_base:size], hessian[size:] = weight / error, weight, 1.0 / error
    linear = np.zeros(size + slack)
    linear[num_base:size] = -manipulability_gradient(law, q)
    phi = float(q[layout.heading])
    # The first two entries of every tip task are the tip's world x and y.
    dx, dy = task[0] - q[layout.x], task[1] - q[layout.y]
    theta_eps = math.atan2(-math.sin(phi) * dx + math.cos(phi) * dy, math.cos(phi) * dx + math.sin(phi) * dy)
    linear[num_base - 1] = -parameters.base_angle_gain * theta_eps
    equality = np.zeros((slack, size + slack))
    equality[:, :size] = jacobian @ basis
    equality[:, size:].flat[:: slack + 1] = 1.0  # [J S, I]
    lower_rate, upper_rate = damper_bounds(
        q[layout.arm], limits, parameters, damper_scales(law.robot.arm, limits, layout.num_joints)
    )
    bound = parameters.slack_bound
    lower, upper = np.empty(size + slack), np.empty(size + slack)
    lower[:num_base], lower[num_base:size], lower[size:] = -math.inf, lower_rate, -bound
    upper[:num_base], upper[num_base:size], upper[size:] = math.inf, upper_rate, bound
    constant = 0.5 * float(np.sum(linear * linear / hessian))
    return HolisticData(
        hessian, linear, equality, nu, lower, upper, basis, system.full_jacobian, jacobian, task, constant
    )


def drive_rows(
    law: ConfigurationControlLaw, data: HolisticData, q: np.ndarray, limits: RateLimits, direction: int
) -> tuple[np.ndarray, np.ndarray]:
    """The drive's rate constraints ``A qdot <= b`` in ``x``: ``[A S, 0] x <= b``."""
    layout = law.layout
    rows, bounds = law.robot.drive.rate_constraints(
        float(q[layout.heading]), layout.num_configurations, limits, direction
    )
    rows = np.array(rows, float).reshape(len(rows), layout.num_configurations) @ data.basis
    padded = np.hstack([rows, np.zeros((len(rows), len(data.nu)))])
    return padded, np.array(bounds, float)


def damper_rows(
    data: HolisticData, inequalities: tuple[np.ndarray, np.ndarray] | None
) -> tuple[np.ndarray, np.ndarray]:
    """The velocity dampers ``A qdot >= b`` of obstacles in ``x`` as ``[-A S, 0] x <= -b`` (none: no rows)."""
    width = data.basis.shape[1] + len(data.nu)
    if inequalities is None or not len(inequalities[1]):
        return np.zeros((0, width)), np.zeros(0)
    rows = -np.asarray(inequalities[0], float) @ data.basis
    return np.hstack([rows, np.zeros((len(rows), len(data.nu)))]), -np.asarray(inequalities[1], float)


def active_rows_of(full_jacobian: np.ndarray, weights: ControlWeights) -> np.ndarray:
    """The rows of ``J`` whose weight is positive, as the ``dls`` and ``qp`` solvers report them (the
    diagnostics' determinant and smallest singular value are of these)."""
    return full_jacobian if weights.active_rows is None else full_jacobian[weights.active_rows]


def _solution(
    law: ConfigurationControlLaw,
    data: HolisticData,
    chosen: tuple[np.ndarray, float] | None,
    q: np.ndarray,
    direction: int,
    weights: ControlWeights,
) -> tuple[RateSolution, int]:
    if chosen is None:
        raise InfeasibleRatesError(f"no rates satisfy the limits at q = {np.array2string(q, precision=5)}")
    full, layout = data.full_jacobian, law.layout
    solution = RateSolution(
        chosen[0], full, active_rows_of(full, weights), 0.0, None, data.task, layout.constraint_rows
    )
    return solution, direction


def _choose(
    law: ConfigurationControlLaw,
    limits: RateLimits,
    q: np.ndarray,
    data: HolisticData,
    previous_direction: int,
    weights: ControlWeights,
    solve,
    switch_direction: bool = True,
) -> tuple[RateSolution, int]:
    """The solve in the previous driving direction, and with ``switch_direction`` in the other one when the
    drive's feasible rates are two cones, ``solve(direction) -> (qdot, cost) | None``; the other taken as the
    limited QP takes it (:func:`~roverarm_drake.control.qp.solve_limited_rates`)."""
    direction = previous_direction
    chosen = solve(direction)
    if switch_direction and law.robot.drive.solves_both_directions(limits):
        other = solve(-direction)
        if takes_other_direction(chosen, other, float(q[law.layout.heading]), law.layout):
            chosen, direction = other, -direction
    return _solution(law, data, chosen, q, direction, weights)


def _servo_weights(weights: ControlWeights, gains: np.ndarray, layout: Layout) -> ControlWeights:
    task = np.array(weights.task, float)
    task[layout.constraint_rows] = 0.0
    return ControlWeights(weights.velocity, task, gains)


def _plain_direction(
    law: ConfigurationControlLaw,
    data: HolisticData,
    q: np.ndarray,
    limits: RateLimits,
    direction: int,
    options: SolverOptions | None = None,
    inequalities: tuple[np.ndarray, np.ndarray] | None = None,
) -> tuple[np.ndarray, float] | None:
    """One driving direction of the holistic QP as a ``MathematicalProgram``: ``(qdot, cost)``, or None if
    infeasible; ``inequalities`` ``(A, b)`` adds ``A qdot >= b`` (:func:`damper_rows`)."""
    program = MathematicalProgram()
    x = program.NewContinuousVariables(len(data.hessian), "x")
    program.AddQuadraticCost(np.diag(data.hessian), data.linear, data.constant, x, True)
    if len(data.nu):
        program.AddLinearEqualityConstraint(data.equality, data.nu, x)
    rows, bounds = drive_rows(law, data, q, limits, direction)
    dampers, damper_upper = damper_rows(data, inequalities)
    rows, bounds = np.vstack([rows, dampers]), np.concatenate([bounds, damper_upper])
    if len(rows):
        program.AddLinearConstraint(rows, np.full(len(rows), -np.inf), bounds, x)
    program.AddBoundingBoxConstraint(data.lower, data.upper, x)
    result = Solve(program, None, options)
    if not result.is_success():
        return None
    u = result.GetSolution(x)[: data.basis.shape[1]]
    return data.basis @ u, float(result.get_optimal_cost())


def solve_holistic_plain(
    law: ConfigurationControlLaw,
    q: np.ndarray,
    desired_task: np.ndarray,
    desired_task_rate: np.ndarray,
    weights: ControlWeights,
    limits: RateLimits,
    previous_direction: int = 1,
    parameters: HolisticParameters | None = None,
    options: SolverOptions | None = None,
    inequalities: tuple[np.ndarray, np.ndarray] | None = None,
    *,
    switch_direction: bool = True,
) -> tuple[RateSolution, int]:
    """The holistic QP as a Drake ``MathematicalProgram`` per solve (Drake's default solver, ``options`` to
    ``Solve``): the plain form of :class:`HolisticQP`. ``inequalities`` ``(A, b)`` adds ``A qdot >= b``, the
    velocity dampers of obstacles (:func:`~roverarm_drake.control.avoidance.neo_velocity_dampers`);
    ``switch_direction`` as in :func:`~roverarm_drake.control.qp.solve_limited_rates`.

    Returns:
        The solution (``qdot = S u``) and the driving direction.

    Raises:
        InfeasibleRatesError: no rates satisfy the limits and dampers.
    """
    parameters = parameters or HolisticParameters()
    q = np.asarray(q, float)
    servo = _servo_weights(weights, servo_gains(law, parameters), law.layout)
    data = holistic_data(law, parameters, limits, q, desired_task, desired_task_rate, servo)

    def solve(direction: int) -> tuple[np.ndarray, float] | None:
        return _plain_direction(law, data, q, limits, direction, options, inequalities)

    return _choose(law, limits, q, data, previous_direction, weights, solve, switch_direction)


class HolisticQP:
    """The holistic QP prepared once for one control law, its limits and its parameters, solved by DAQP
    (a dual active-set method: exact up to rounding and ``DAQP_PRIMAL_TOLERANCE``): the form the
    controller calls, ``(q, X_d, Xdot_d, weights, previous direction) -> (solution, direction)``.

    Args:
        law: the control law.
        limits: the rover and arm limits.
        parameters: the QP's parameters (default: Haviland et al.'s).
    """

    def __init__(
        self, law: ConfigurationControlLaw, limits: RateLimits, parameters: HolisticParameters | None = None
    ) -> None:
        self._law, self._limits = law, limits
        self._parameters = parameters or HolisticParameters()
        self._layout = law.layout
        self._gains = servo_gains(law, self._parameters)
        self._size = num_reduced_velocities(law.layout)
        self._servo: tuple[ControlWeights, ControlWeights] | None = None

    def _servo_weights(self, weights: ControlWeights) -> ControlWeights:
        # The phase's weights are the same object from one solve to the next: converted once.
        if self._servo is None or self._servo[0] is not weights:
            self._servo = (weights, _servo_weights(weights, self._gains, self._layout))
        return self._servo[1]

    def __call__(
        self,
        q: np.ndarray,
        desired_task: np.ndarray,
        desired_task_rate: np.ndarray,
        weights: ControlWeights,
        previous_direction: int = 1,
        inequalities: tuple[np.ndarray, np.ndarray] | None = None,
        *,
        switch_direction: bool = True,
    ) -> tuple[RateSolution, int]:
        """The solution and the driving direction, as :func:`solve_holistic_plain` gives them (``inequalities``
        and ``switch_direction`` as there).

        Raises:
            InfeasibleRatesError: no rates satisfy the limits and dampers.
        """
        q = np.asarray(q, float)
        law, limits = self._law, self._limits
        data = holistic_data(
            law, self._parameters, limits, q, desired_task, desired_task_rate, self._servo_weights(weights)
        )
        hessian = np.diag(data.hessian)
        slack = len(data.nu)
        dampers, damper_upper = damper_rows(data, inequalities)

        def solve(direction: int) -> tuple[np.ndarray, float] | None:
            rows, bounds = drive_rows(law, data, q, limits, direction)
            rows, bounds = np.vstack([rows, dampers]), np.concatenate([bounds, damper_upper])
            constraints = np.vstack([data.equality, rows]) if len(rows) else data.equality
            upper = np.concatenate([data.upper, data.nu, bounds])
            lower = np.concatenate([data.lower, data.nu, np.full(len(bounds), -math.inf)])
            sense = np.zeros(len(upper), dtype=np.int32)
            sense[len(data.upper) : len(data.upper) + slack] = _DAQP_EQUALITY
            x, value, flag, _ = daqp.solve(
                hessian,
                data.linear,
                np.ascontiguousarray(constraints),
                upper,
                lower,
                sense,
                primal_tol=DAQP_PRIMAL_TOLERANCE,
            )
            if flag == _DAQP_OPTIMAL:
                return data.basis @ x[: self._size], float(value) + data.constant
            if flag == _DAQP_INFEASIBLE:
                return None
            # Another exit (an iteration limit): the plain form solves this direction.
            return _plain_direction(law, data, q, limits, direction, inequalities=inequalities)

        return _choose(law, limits, q, data, previous_direction, weights, solve, switch_direction)
