"""The same weighted problem as eq. 25, solved as a QP with the limits as inequalities.

Minimise ``|J qdot - rhs|^2_{W_t} + |qdot|^2_{W_v}`` subject to

- the non-holonomic row as an equality (the rover cannot slip sideways),
- the drive's rate constraints (:meth:`~roverarm_drake.model.DriveModel.rate_constraints`).
  For the car-like rover: the steering cone ``|w| <= tan(gamma_max) d s`` for P's forward
  speed ``s`` and lateral speed ``w``, with the driving direction ``d = +1`` (forward) or
  ``-1`` (reverse): the set of feasible rover rates is two convex cones, so
  the QP is solved once per direction and the cheaper one is taken, with
  hysteresis so the rover does not chatter between the two near ``v = 0``; and
  the speed limit as a polygon around the arc of feasible headings. For the
  differential drive: bounds on ``v``, ``omega`` and both wheel speeds,
- joint rate bounds from the rate and position limits (see :mod:`roverarm_drake.model.limits`).

Built on Drake's ``MathematicalProgram`` with its default solver.
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.solvers import MathematicalProgram, Solve

from roverarm_drake.control.law import (
    ActiveSystem,
    ConfigurationControlLaw,
    ControlWeights,
    RateSolution,
    SingularityRobustness,
)
from roverarm_drake.model.drives import DIRECTION_SWITCH_SPEED, DriveModel
from roverarm_drake.model.layout import Layout
from roverarm_drake.model.limits import RateLimits

#: A direction switch needs the other direction's cost lower by this fraction (hysteresis), and a
#: forward speed of P of at least ``DIRECTION_SWITCH_SPEED`` (m/s).
DIRECTION_HYSTERESIS = 0.05
#: Regularisation that makes the QP strictly convex when W_v = 0 (1/s^2 units of the cost).
_REGULARISATION = 1e-10


class InfeasibleRatesError(RuntimeError):
    """No rates satisfy the limits (for example a joint already outside its position limits)."""


def _solve_direction(
    system: ActiveSystem,
    velocity_weights: np.ndarray,
    phi: float,
    theta: np.ndarray,
    limits: RateLimits,
    direction: int,
    drive: DriveModel,
    layout: Layout,
) -> tuple[np.ndarray, float] | None:
    """The QP with the rover driving in ``direction`` (+1 forward, -1 reverse); None if infeasible."""
    jacobian, rhs, task_weights = system.jacobian, system.rhs, system.task_weights
    size = jacobian.shape[1]
    program = MathematicalProgram()
    rates = program.NewContinuousVariables(size, "qdot")
    weighted_transpose = jacobian.T * task_weights
    hessian = 2.0 * (weighted_transpose @ jacobian + np.diag(velocity_weights) + _REGULARISATION * np.eye(size))
    program.AddQuadraticCost(hessian, -2.0 * weighted_transpose @ rhs, float(rhs @ (task_weights * rhs)), rates, True)
    constraints = system.full_jacobian[layout.constraint_rows]
    if len(constraints):
        program.AddLinearEqualityConstraint(constraints, np.zeros(len(constraints)), rates)

    rows, bounds = drive.rate_constraints(phi, size, limits, direction)
    if rows:
        program.AddLinearConstraint(np.array(rows), np.full(len(rows), -np.inf), np.array(bounds), rates)
    lower_rate, upper_rate = limits.joint_rate_bounds(theta)
    program.AddBoundingBoxConstraint(lower_rate, upper_rate, rates[layout.arm])
    result = Solve(program)
    if not result.is_success():
        return None
    return result.GetSolution(rates), float(result.get_optimal_cost())


def solve_limited_rates(
    law: ConfigurationControlLaw,
    q: np.ndarray,
    desired_task: np.ndarray,
    desired_task_rate: np.ndarray,
    weights: ControlWeights,
    limits: RateLimits,
    previous_direction: int = 1,
    robustness: SingularityRobustness | None = None,
) -> tuple[RateSolution, int]:
    """The constrained counterpart of :meth:`ConfigurationControlLaw.solve`.

    With a steering limit both driving directions are solved; the other one
    is taken only when it costs at least ``DIRECTION_HYSTERESIS`` less and
    moves P faster than ``DIRECTION_SWITCH_SPEED``. With ``robustness``, the
    singularity-robust ``lambda^2`` of the active ``J``'s smallest singular value
    is added to ``W_v``, as in the damped least squares.

    Returns:
        The solution and the driving direction chosen (+1 forward, -1 reverse).

    Raises:
        InfeasibleRatesError: no direction admits rates inside the limits.
    """
    q = np.asarray(q, dtype=float)
    system = law.active_system(q, desired_task, desired_task_rate, weights)
    singular_values, damping = None, 0.0
    if robustness is not None:
        singular_values = np.linalg.svd(system.jacobian, compute_uv=False)
        damping = robustness.damping(float(singular_values[-1]))
    velocity_weights = np.asarray(weights.velocity, float) + damping
    drive, layout = law.robot.drive, law.layout
    phi = q[layout.heading]
    arguments = (system, velocity_weights, phi, q[layout.arm], limits)
    direction = previous_direction
    chosen = _solve_direction(*arguments, direction, drive, layout)
    if drive.solves_both_directions(limits):
        other = _solve_direction(*arguments, -direction, drive, layout)
        if other is not None and (
            chosen is None
            or (
                other[1] < (1.0 - DIRECTION_HYSTERESIS) * chosen[1]
                and abs(math.cos(phi) * other[0][layout.x] + math.sin(phi) * other[0][layout.y])
                > DIRECTION_SWITCH_SPEED
            )
        ):
            chosen, direction = other, -direction
    if chosen is None:
        raise InfeasibleRatesError(f"no rates satisfy the limits at q = {np.array2string(q, precision=5)}")
    rates = chosen[0]
    solution = RateSolution(
        rates, system.full_jacobian, system.jacobian, damping, singular_values, system.task, layout.constraint_rows
    )
    return solution, direction
