"""The same weighted problem as eq. 25, solved as a QP with the limits as inequalities.

Minimise ``|J qdot - rhs|^2_{W_t} + |qdot|^2_{W_v}`` subject to

- the non-holonomic row as an equality (the rover cannot slip sideways),
- the drive's rate constraints (:meth:`~roverarm_drake.model.DriveModel.rate_constraints`).
  For the car-like rover: the steering cone ``|w| <= tan(gamma_max) d s`` for P's forward
  speed ``s`` and lateral speed ``w``, with the driving direction ``d = +1`` (forward) or
  ``-1`` (reverse): the set of feasible rover rates is two convex cones, so
  the QP is solved once per direction and the cheaper one is taken, with
  hysteresis so the rover does not chatter between the two near ``v = 0`` (the controller
  asks for the choice at its memory update and solves the remembered direction alone in
  between: ``switch_direction``); and
  the speed limit as a polygon around the arc of feasible headings. For the
  differential drive: bounds on ``v``, ``omega`` and both wheel speeds,
- joint rate bounds from the rate and position limits (see :mod:`roverarm_drake.model.limits`).

Two forms of the same QP. :func:`solve_limited_rates` is the plain form: a new Drake
``MathematicalProgram`` per solve, with Drake's default solver (Clarabel, an interior-point
method). :class:`LimitedRatesQP`, what the controller calls, is prepared once per controller
and hands the same problem to DAQP, a dense dual active-set solver made for small QPs: the
constraint rows at heading 0 are built once and turned with the heading, and with a steering
limit the other driving direction is solved only when a rate constraint of the drive is
active (otherwise the solution minimises over a set that holds the other direction's feasible
set, so the other direction cannot cost less). A test holds the two forms equal.
"""

from __future__ import annotations

import math

import daqp
import numpy as np
from pydrake.solvers import MathematicalProgram, Solve, SolverOptions

from roverarm_drake.control.law import (
    ActiveSystem,
    ConfigurationControlLaw,
    ControlWeights,
    RateSolution,
    SingularityRobustness,
    singular_values,
)
from roverarm_drake.model.drives import DIRECTION_SWITCH_SPEED, DriveModel, X, Y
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
    options: SolverOptions | None = None,
    inequalities: tuple[np.ndarray, np.ndarray] | None = None,
) -> tuple[np.ndarray, float] | None:
    """The QP with the rover driving in ``direction`` (+1 forward, -1 reverse); None if infeasible.
    ``inequalities`` ``(A, b)`` adds ``A qdot >= b`` (the velocity dampers of obstacles)."""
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
    if inequalities is not None and len(inequalities[1]):
        damped, lower = inequalities
        program.AddLinearConstraint(damped, lower, np.full(len(lower), np.inf), rates)
    result = Solve(program, None, options)
    if not result.is_success():
        return None
    return result.GetSolution(rates), float(result.get_optimal_cost())


def takes_other_direction(
    chosen: tuple[np.ndarray, float] | None, other: tuple[np.ndarray, float] | None, phi: float, layout: Layout
) -> bool:
    """Whether the other driving direction's ``(rates, cost)`` replaces the chosen one's: it is feasible, and
    the chosen one is not, or it costs at least ``DIRECTION_HYSTERESIS`` less and moves P faster than
    ``DIRECTION_SWITCH_SPEED``."""
    if other is None:
        return False
    if chosen is None:
        return True
    rates = other[0]
    return (
        other[1] < (1.0 - DIRECTION_HYSTERESIS) * chosen[1]
        and abs(math.cos(phi) * rates[layout.x] + math.sin(phi) * rates[layout.y]) > DIRECTION_SWITCH_SPEED
    )


def solve_limited_rates(
    law: ConfigurationControlLaw,
    q: np.ndarray,
    desired_task: np.ndarray,
    desired_task_rate: np.ndarray,
    weights: ControlWeights,
    limits: RateLimits,
    previous_direction: int = 1,
    robustness: SingularityRobustness | None = None,
    options: SolverOptions | None = None,
    inequalities: tuple[np.ndarray, np.ndarray] | None = None,
    *,
    switch_direction: bool = True,
) -> tuple[RateSolution, int]:
    """The constrained counterpart of :meth:`ConfigurationControlLaw.solve`: the plain form.

    With a steering limit and ``switch_direction`` both driving directions are solved; the other one
    is taken only when it costs at least ``DIRECTION_HYSTERESIS`` less and
    moves P faster than ``DIRECTION_SWITCH_SPEED``. Without ``switch_direction`` only
    ``previous_direction`` is solved (the controller's continuous evaluations: it decides the direction at
    its discrete updates, so that the rates are smooth within an integrator step). With ``robustness``, the
    singularity-robust ``lambda^2`` of the active ``J``'s smallest singular value
    is added to ``W_v``, as in the damped least squares. ``options`` go to Drake's ``Solve``
    (for example tighter tolerances of its default solver). ``inequalities`` ``(A, b)`` adds ``A qdot >= b``
    (:func:`~roverarm_drake.control.avoidance.velocity_dampers`).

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
    chosen = _solve_direction(*arguments, direction, drive, layout, options, inequalities)
    if switch_direction and drive.solves_both_directions(limits):
        other = _solve_direction(*arguments, -direction, drive, layout, options, inequalities)
        if takes_other_direction(chosen, other, phi, layout):
            chosen, direction = other, -direction
    if chosen is None:
        raise InfeasibleRatesError(f"no rates satisfy the limits at q = {np.array2string(q, precision=5)}")
    rates = chosen[0]
    solution = RateSolution(
        rates, system.full_jacobian, system.jacobian, damping, singular_values, system.task, layout.constraint_rows
    )
    return solution, direction


#: DAQP's exit flags: an optimum, and no point inside the constraints (its other flags, such as an
#: iteration limit, hand the direction to the plain form).
_DAQP_OPTIMAL, _DAQP_INFEASIBLE = 1, -1
#: DAQP's sense flag of an equality row.
_DAQP_EQUALITY = 5
#: DAQP's primal feasibility tolerance (m/s, rad/s): how far a constraint outside the active set may
#: be passed (DAQP's default is 1e-6).
DAQP_PRIMAL_TOLERANCE = 1e-9
#: Headings (rad) at which the prepared rows of the drive's rate constraints, turned, are checked
#: against the drive's own rows.
_CHECK_HEADINGS = (0.7, -2.1, 2.9)


class _Direction:
    """The prepared parts of one driving direction: the drive's rows at heading 0 and the bounds of
    every constraint as DAQP takes them (simple bounds on every rate, then the constraint rows as
    equalities, then the drive's rows)."""

    def __init__(self, drive: DriveModel, layout: Layout, limits: RateLimits, direction: int) -> None:
        size, count = layout.num_configurations, layout.num_constraints
        self.direction = direction
        rows, bounds = drive.rate_constraints(0.0, size, limits, direction)
        self.rows = np.array(rows, float).reshape(len(rows), size)
        self.num_rows = len(rows)
        self.upper = np.concatenate([np.full(size, math.inf), np.zeros(count), np.array(bounds, float)])
        self.lower = np.concatenate([np.full(size, -math.inf), np.zeros(count), np.full(len(rows), -math.inf)])
        self.sense = np.zeros(size + count + len(rows), dtype=np.int32)
        self.sense[size : size + count] = _DAQP_EQUALITY
        # The drive's rows turn with the heading (they are made of P's forward and lateral axes and of
        # fixed rows): checked here, else they are asked of the drive at every solve.
        self.turns = all(self._turned_equals_drive(drive, size, limits, phi) for phi in _CHECK_HEADINGS)
        self._drive, self._size, self._limits = drive, size, limits

    def _turned_equals_drive(self, drive: DriveModel, size: int, limits: RateLimits, phi: float) -> bool:
        rows, bounds = drive.rate_constraints(phi, size, limits, self.direction)
        rows = np.array(rows, float).reshape(len(rows), size)
        return np.array_equal(np.array(bounds, float), self.upper[len(self.upper) - self.num_rows :]) and bool(
            np.allclose(self.turned(math.cos(phi), math.sin(phi)), rows, rtol=0.0, atol=1e-12)
        )

    def turned(self, cos_phi: float, sin_phi: float) -> np.ndarray:
        """The drive's rows at the heading of ``cos_phi``, ``sin_phi``: P's rates turned by it."""
        rows = self.rows.copy()
        x, y = self.rows[:, X], self.rows[:, Y]
        rows[:, X] = cos_phi * x - sin_phi * y
        rows[:, Y] = sin_phi * x + cos_phi * y
        return rows

    def drive_rows(self, phi: float) -> np.ndarray:
        """The drive's rate-constraint rows at heading ``phi``."""
        if self.turns:
            return self.turned(math.cos(phi), math.sin(phi))
        rows, _ = self._drive.rate_constraints(phi, self._size, self._limits, self.direction)
        return np.array(rows, float).reshape(self.num_rows, self._size)


class LimitedRatesQP:
    """:func:`solve_limited_rates` prepared once for one control law, its limits and its damping: the
    fast form, what the controller calls.

    The same QP, halved (``H = J^T W_t J + W_v + eps I``, ``f = -J^T W_t rhs``), is handed to DAQP
    (``daqp.solve``, a dual active-set method: its optimum is exact up to rounding and
    :data:`DAQP_PRIMAL_TOLERANCE`). The rows of the drive's rate constraints are made once at
    heading 0 for each driving direction and turned with the heading. With a steering limit the
    other direction is solved only when one of the drive's rows is active at the first one's
    optimum: otherwise that optimum minimises the cost over the rates that keep only the no-slip row
    and the joint bounds, a set that holds the other direction's feasible set, so the other
    direction costs no less and would not be taken. A direction DAQP neither solves nor finds
    infeasible is solved by the plain form.

    Args:
        law: the control law.
        limits: the rover and arm limits.
        robustness: singularity-robust damping added to ``W_v``, or None.
    """

    def __init__(
        self, law: ConfigurationControlLaw, limits: RateLimits, robustness: SingularityRobustness | None = None
    ) -> None:
        self._law, self._limits, self._robustness = law, limits, robustness
        self._drive, self._layout = law.robot.drive, law.layout
        self._both = self._drive.solves_both_directions(limits)
        self._directions = {d: _Direction(self._drive, self._layout, limits, d) for d in (1, -1)}
        self._regularisation = _REGULARISATION * np.eye(self._layout.num_configurations)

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
        """The solution and the driving direction, as :func:`solve_limited_rates` gives them (``switch_direction``
        as there); ``inequalities`` ``(A, b)`` adds ``A qdot >= b`` (the velocity dampers of obstacles) after the
        drive's rows.

        Raises:
            InfeasibleRatesError: no direction admits rates inside the limits.
        """
        q = np.asarray(q, dtype=float)
        law, layout = self._law, self._layout
        system = law.active_system(q, desired_task, desired_task_rate, weights)
        jacobian, rhs, task_weights = system.jacobian, system.rhs, system.task_weights
        values, damping = None, 0.0
        if self._robustness is not None:
            values = singular_values(jacobian)
            damping = self._robustness.damping(float(values[-1]))
        weighted_transpose = jacobian.T * task_weights
        hessian = weighted_transpose @ jacobian + self._regularisation
        # Its diagonal as a strided view (numpy's diag_indices_from costs more than the addition).
        hessian.ravel()[:: len(hessian) + 1] += weights.velocity + damping
        linear = -(weighted_transpose @ rhs)
        constant = float(rhs @ (task_weights * rhs))
        phi = float(q[layout.heading])
        lower_rate, upper_rate = self._limits.joint_rate_bounds(q[layout.arm])
        constraint_rows = system.full_jacobian[layout.constraint_rows]
        velocity_weights = np.asarray(weights.velocity, float) + damping
        damped = inequalities is not None and len(inequalities[1]) > 0

        def solve(direction: int) -> tuple[tuple[np.ndarray, float] | None, bool]:
            """``(rates, cost)`` or None, and whether a drive row may be active there."""
            prepared = self._directions[direction]
            upper, lower = prepared.upper.copy(), prepared.lower.copy()
            upper[layout.arm], lower[layout.arm] = upper_rate, lower_rate
            rows = np.concatenate([constraint_rows, prepared.drive_rows(phi)])
            sense, drive_end = prepared.sense, len(upper)
            if damped:
                rows = np.concatenate([rows, inequalities[0]])
                upper = np.concatenate([upper, np.full(len(inequalities[1]), math.inf)])
                lower = np.concatenate([lower, inequalities[1]])
                sense = np.concatenate([sense, np.zeros(len(inequalities[1]), dtype=np.int32)])
            rates, value, flag, info = daqp.solve(
                hessian, linear, rows, upper, lower, sense, primal_tol=DAQP_PRIMAL_TOLERANCE
            )
            if flag == _DAQP_OPTIMAL:
                active = bool(info["lam"][drive_end - prepared.num_rows : drive_end].any())
                return (rates, 2.0 * value + constant), active
            if flag == _DAQP_INFEASIBLE:
                return None, True
            plain = _solve_direction(
                system,
                velocity_weights,
                phi,
                q[layout.arm],
                self._limits,
                direction,
                self._drive,
                layout,
                inequalities=inequalities,
            )
            return plain, True

        direction = previous_direction
        chosen, active = solve(direction)
        if switch_direction and self._both and active:
            other, _ = solve(-direction)
            if takes_other_direction(chosen, other, phi, layout):
                chosen, direction = other, -direction
        if chosen is None:
            raise InfeasibleRatesError(f"no rates satisfy the limits at q = {np.array2string(q, precision=5)}")
        solution = RateSolution(
            chosen[0], system.full_jacobian, jacobian, damping, values, system.task, layout.constraint_rows
        )
        return solution, direction
