"""Obstacle avoidance as inequality rows of the control law: a signed distance ``d >= d_s``.

A robot-obstacle pair closer than the influence distance ``d_i`` gives one row: its signed
distance ``d`` and its Jacobian ``n^T J_C`` (``d dot = n^T J_C q dot``, the witness point's
Jacobian along the normal). The damped least squares of eq. 25 takes each row as a one-sided
weighted task (:func:`solve_with_distance_rows`):

- its weight ``w(d) = w_max s(u)``, ``u = (d_i - d) / (d_i - d_s)`` clipped to ``[0, 1]``,
  ``s(u) = 3 u^2 - 2 u^3``: 0 at ``d_i`` with zero slope, ``w_max`` from ``d_s`` down
  (:meth:`AvoidanceSettings.weight`), so a row enters and leaves without a jump in the command;
- it costs only an approach faster than ``d dot = -k (d - d_s)``, the rate that reaches ``d_s``
  asymptotically: ``w max(0, -k (d - d_s) - n^T J_C q dot)^2``. A pair that the motion leaves, or
  approaches slowly enough, costs nothing and leaves the solve as it is; one approached too fast is
  slowed down towards that rate. The rates minimize eq. 25's cost plus these terms, a strictly convex
  function of ``q dot`` with a continuous gradient (:func:`one_sided_least_squares`), so they are
  continuous in ``q``, and so is the command.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from scipy.linalg import lapack

from roverarm_drake.control.law import (
    ActiveSystem,
    ConfigurationControlLaw,
    ControlWeights,
    RateSolution,
    SingularJacobianError,
)


class DistanceRows(NamedTuple):
    """The robot-obstacle pairs inside the influence distance at one ``q``.

    Attributes:
        distances: signed distances ``d`` (m), one a pair.
        jacobian: ``d d / d q`` of each pair, shape (pairs, size of q).
        pairs: each pair's ``(robot primitive, obstacle)`` names.
    """

    distances: np.ndarray
    jacobian: np.ndarray
    pairs: tuple[tuple[str, str], ...]


def no_distance_rows(size: int) -> DistanceRows:
    """No pair inside the influence distance, for ``q`` of ``size`` entries."""
    return DistanceRows(np.zeros(0), np.zeros((0, size)), ())


@dataclass(frozen=True)
class AvoidanceSettings:
    """The distance rows' schedule.

    Attributes:
        safety_distance: ``d_s`` (m), the smallest signed distance the rows keep.
        influence_distance: ``d_i > d_s`` (m): a pair farther than this has no row.
        max_weight: ``w_max``, the row's task weight at and below ``d_s``.
        gain: ``k`` (1/s), the fastest approach ``-k (d - d_s)`` a row allows.
        damper_speed: ``xi`` (m/s), the QP's velocity damper's scale (:func:`velocity_dampers`).
    """

    safety_distance: float = 0.02
    influence_distance: float = 0.1
    max_weight: float = 1e3
    gain: float = 2.0
    damper_speed: float = 0.1

    def __post_init__(self) -> None:
        if not 0 <= self.safety_distance < self.influence_distance:
            raise ValueError(
                f"avoidance.influence_distance: must exceed safety_distance ({self.safety_distance} m), "
                f"got {self.influence_distance}"
            )

    def weight_of(self, distance: float) -> float:
        """``w(d)`` of one distance (the module's schedule)."""
        d_s, d_i = self.safety_distance, self.influence_distance
        u = min(max((d_i - distance) / (d_i - d_s), 0.0), 1.0)
        return self.max_weight * u * u * (3.0 - 2.0 * u)

    def weight(self, distances: np.ndarray) -> np.ndarray:
        """``w(d)`` of each distance (:meth:`weight_of` entry by entry: the rows are few, numpy's calls on
        them cost more than the floats)."""
        distances = np.asarray(distances, float)
        weight_of = self.weight_of
        return np.array([weight_of(d) for d in distances.ravel().tolist()]).reshape(distances.shape)

    def slowest_approach_of(self, distance: float) -> float:
        """``-k (d - d_s)``: the fastest rate at which a row lets its distance ``d`` fall (m/s)."""
        return -self.gain * (distance - self.safety_distance)

    def slowest_approach(self, distances: np.ndarray) -> np.ndarray:
        """:meth:`slowest_approach_of` of each distance."""
        distances = np.asarray(distances, float)
        approach_of = self.slowest_approach_of
        return np.array([approach_of(d) for d in distances.ravel().tolist()]).reshape(distances.shape)


#: Most Newton steps of :func:`one_sided_least_squares` (each one a Cholesky solve).
MAX_NEWTON_STEPS = 50


def _line_minimum(
    slope: float, curvature: float, shortfalls: np.ndarray, changes: np.ndarray, weights: np.ndarray
) -> float:
    """The ``alpha >= 0`` where ``phi'(alpha) = slope + alpha curvature - sum w max(0, r - alpha c) c`` is zero
    (``slope`` and ``curvature`` those of the quadratic part along the step, ``r`` the rows' ``shortfalls``,
    ``c`` their ``changes`` along it): the minimum of the convex, piecewise quadratic cost along the step.
    ``phi'`` is continuous, nondecreasing and linear between the breakpoints ``r / c``; ``phi'(0) < 0``."""

    def derivative(alpha: float) -> float:
        short = np.maximum(shortfalls - alpha * changes, 0.0)
        return slope + alpha * curvature - float(np.sum(weights * short * changes))

    with np.errstate(divide="ignore", invalid="ignore"):
        breaks = shortfalls / changes
    breaks = np.sort(breaks[np.isfinite(breaks) & (breaks > 0.0)])
    low, low_value = 0.0, derivative(0.0)
    for alpha in breaks:
        value = derivative(float(alpha))
        if value >= 0.0:
            return low + (float(alpha) - low) * (-low_value) / (value - low_value)
        low, low_value = float(alpha), value
    # Past the last breakpoint phi' is linear: its slope from one more point.
    value = derivative(low + 1.0)
    return low + (-low_value) / max(value - low_value, 1e-300)


def one_sided_least_squares(
    hessian: np.ndarray,
    gradient_offset: np.ndarray,
    rows: np.ndarray,
    weights: np.ndarray,
    targets: np.ndarray,
    start: np.ndarray,
) -> np.ndarray:
    """The ``x`` that minimizes ``1/2 x^T H x - b^T x + 1/2 sum_i w_i max(0, t_i - a_i x)^2``.

    ``H`` (``hessian``) symmetric positive definite, ``b`` the ``gradient_offset``, ``a_i`` the ``rows``,
    ``w_i >= 0`` the ``weights``, ``t_i`` the ``targets``. The function is strictly convex with a continuous,
    piecewise linear gradient, so its minimizer is unique and continuous in the data. Newton's method on
    it from ``start``: each step solves the quadratic of the rows short of their targets at the current
    ``x``, then goes to the minimum of the function on the line towards that solution (exact: the line's
    function is a convex piecewise quadratic), until the rows short of their targets are those the step
    assumed (then the step's solution is the minimizer), at most :data:`MAX_NEWTON_STEPS` steps.

    Raises:
        SingularJacobianError: a step's matrix is not positive definite.
    """
    x = np.asarray(start, float)
    for _ in range(MAX_NEWTON_STEPS):
        short = (targets - rows @ x > 0.0) & (weights > 0.0)
        weighted = rows[short].T * weights[short]
        _, newton, info = lapack.dposv(hessian + weighted @ rows[short], gradient_offset + weighted @ targets[short])
        if info != 0:
            raise SingularJacobianError("the normal matrix with the distance rows is not positive definite")
        if np.array_equal((targets - rows @ newton > 0.0) & (weights > 0.0), short):
            return newton
        step = newton - x
        shortfalls, changes = targets - rows @ x, rows @ step
        slope = float(step @ (hessian @ x - gradient_offset))
        if slope - float(np.sum(weights * np.maximum(shortfalls, 0.0) * changes)) >= 0.0:
            return x  # no descent left: x is the minimizer to round-off
        x = x + _line_minimum(slope, float(step @ hessian @ step), shortfalls, changes, weights) * step
    return x


def solve_with_distance_rows(
    system: ActiveSystem,
    velocity_weights: np.ndarray,
    free: RateSolution,
    rows: DistanceRows,
    settings: AvoidanceSettings,
) -> RateSolution:
    """Eq. 25 with the distance rows as one-sided weighted tasks (the module's schedule): the rates minimize
    ``|J qdot - rhs|^2_{W_t} + qdot^T (W_v + lambda^2 I) qdot + sum_i w(d_i) max(0, -k (d_i - d_s) - a_i qdot)^2``
    (:func:`one_sided_least_squares`), ``a_i`` a row's Jacobian, ``free`` the solve without the rows (its
    damping ``lambda^2`` kept, and the start). ``free`` itself when no row has a weight or none is
    approached faster than its rate.

    Raises:
        SingularJacobianError: the normal matrix is not positive definite.
    """
    weights = settings.weight(rows.distances)
    if not weights.any():
        return free
    free_rates = free.configuration_rate
    targets = settings.slowest_approach(rows.distances)
    if not np.any((targets - rows.jacobian @ free_rates > 0.0) & (weights > 0.0)):
        return free
    jacobian = system.jacobian
    weighted_transpose = jacobian.T * system.task_weights
    hessian = weighted_transpose @ jacobian + np.diag(velocity_weights)
    if free.damping:
        hessian += free.damping * np.eye(len(free_rates))
    rates = one_sided_least_squares(
        hessian, weighted_transpose @ system.rhs, rows.jacobian, weights, targets, free_rates
    )
    return RateSolution(rates, system.full_jacobian, jacobian, free.damping, None, system.task, free.constraint_rows)


def solve_adding_distance_rows(
    law: ConfigurationControlLaw,
    free: RateSolution,
    desired_task: np.ndarray,
    desired_task_rate: np.ndarray,
    weights: ControlWeights,
    rows: DistanceRows,
    settings: AvoidanceSettings,
) -> RateSolution:
    """:func:`solve_with_distance_rows` at the ``q`` of ``free``, a solve of eq. 25 by ``law`` there, from the
    Cholesky factor of the normal matrix ``N`` that ``free`` solved with
    (:attr:`~roverarm_drake.control.law.RateSolution.normal_factor`, its ``lambda^2`` in it), the active system not
    built again.

    The first Newton step of :func:`one_sided_least_squares` from ``qdot_0`` (``free``'s rates) solves the
    quadratic of the rows short of their targets there; by the Woodbury identity its solution is
    ``qdot_0 + U M^-1 (t - J_d qdot_0)``, ``U = N^-1 J_d^T`` (one solve with the factor), ``M = W_d^-1 + J_d U``
    (as many rows and columns as short rows). Where the rows short at that solution are the same ones, it is the
    minimizer (as the plain form concludes); otherwise, and where ``free`` has no factor (a square
    ``J qdot = rhs``, another solver), the plain form on
    :meth:`~roverarm_drake.control.law.ConfigurationControlLaw.active_system_of`. Equal to the plain form to
    rounding.

    Raises:
        SingularJacobianError: the normal matrix is not positive definite.
    """

    def plain() -> RateSolution:
        system = law.active_system_of(free, desired_task, desired_task_rate, weights)
        return solve_with_distance_rows(system, weights.velocity, free, rows, settings)

    factor = free.normal_factor
    if factor is None:
        return plain()
    distances = rows.distances.tolist()
    weight_of, approach_of = settings.weight_of, settings.slowest_approach_of
    row_weights = [weight_of(d) for d in distances]
    if not any(row_weights):
        return free
    free_rates = free.configuration_rate
    approaches = np.dot(rows.jacobian, free_rates).tolist()
    targets = [approach_of(d) for d in distances]
    short = [w > 0.0 and t - a > 0.0 for w, t, a in zip(row_weights, targets, approaches, strict=True)]
    if not any(short):
        return free  # every weighted row approached no faster than its rate: it costs nothing
    kept = [k for k, is_short in enumerate(short) if is_short]
    jacobian = rows.jacobian[kept]
    spread, info = lapack.dpotrs(factor, jacobian.T)
    if info != 0:
        raise SingularJacobianError("the normal matrix with the distance rows is not positive definite")
    shortfalls = [targets[k] - approaches[k] for k in kept]
    coupling = np.dot(jacobian, spread)
    if len(kept) == 1:
        rates = free_rates + spread[:, 0] * (shortfalls[0] / (1.0 / row_weights[kept[0]] + coupling.item()))
    else:
        coupling.flat[:: len(kept) + 1] += [1.0 / row_weights[k] for k in kept]
        rates = free_rates + np.dot(spread, np.linalg.solve(coupling, shortfalls))
    after = np.dot(rows.jacobian, rates).tolist()
    if [w > 0.0 and t - a > 0.0 for w, t, a in zip(row_weights, targets, after, strict=True)] != short:
        return plain()  # the step changed which rows are short: Newton's further steps
    return RateSolution(rates, free.full_jacobian, free.jacobian, free.damping, None, free.task, free.constraint_rows)


#: The fastest approach (m/s) a velocity damper is kept for; a row allowing more is left out of the QP.
MAX_DAMPED_APPROACH = 10.0


def velocity_dampers(rows: DistanceRows, settings: AvoidanceSettings) -> tuple[np.ndarray, np.ndarray]:
    """The QP's inequalities ``n^T J_C qdot >= -xi (d - d_s) / (d_i - d)``, as ``(A, b)`` of ``A qdot >= b``.

    NEO's velocity damper bounds the approach by ``xi (d - d_s) / (d_i - d_s)``; here the denominator is
    ``d_i - d``, so that the bound falls to ``-inf`` towards the influence distance and a row enters the QP
    inactive (no jump in the command), tightens to 0 at ``d_s`` and pushes out below it. A row is in the
    QP once its bound is above ``-MAX_DAMPED_APPROACH`` (the solver does not meet the huge bounds just
    inside ``d_i``), still inactive there for any slower approach."""
    d = np.asarray(rows.distances, float)
    room = np.maximum(settings.influence_distance - d, 1e-12)
    bounds = -settings.damper_speed * (d - settings.safety_distance) / room
    kept = bounds > -MAX_DAMPED_APPROACH
    return rows.jacobian[kept], bounds[kept]


def neo_velocity_dampers(rows: DistanceRows, settings: AvoidanceSettings) -> tuple[np.ndarray, np.ndarray]:
    """NEO's velocity dampers, the holistic QP's: ``n^T J_C qdot >= -xi (d - d_s) / (d_i - d_s)`` for every row
    (the approach ``-d dot`` at most ``xi`` at ``d_i``, 0 at ``d_s``), as ``(A, b)`` of ``A qdot >= b``. Unlike
    :func:`velocity_dampers` a row is in the QP as soon as it is inside ``d_i``: its bound there is ``-xi``."""
    d = np.asarray(rows.distances, float)
    span = settings.influence_distance - settings.safety_distance
    return rows.jacobian, -settings.damper_speed * (d - settings.safety_distance) / span
