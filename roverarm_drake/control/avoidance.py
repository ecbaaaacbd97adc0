"""Obstacle avoidance as inequality rows of the control law: a signed distance ``d >= d_s``.

A robot-obstacle pair closer than the influence distance ``d_i`` gives one row: its signed
distance ``d`` and its Jacobian ``n^T J_C`` (``d dot = n^T J_C q dot``, the witness point's
Jacobian along the normal). The damped least squares of eq. 25 takes each row as a weighted
task (:func:`solve_with_distance_rows`):

- its weight ``w(d) = w_max s(u)``, ``u = (d_i - d) / (d_i - d_s)`` clipped to ``[0, 1]``,
  ``s(u) = 3 u^2 - 2 u^3``: 0 at ``d_i`` with zero slope, ``w_max`` from ``d_s`` down
  (:meth:`AvoidanceSettings.weight`), so a row enters and leaves without a jump in the command;
- its target is the safety distance, approached no faster than ``d dot = -k (d - d_s)``: the row
  asks for ``max(-k (d - d_s), n^T J_C q dot_0)``, ``q dot_0`` the solve without the rows. A pair
  the free motion leaves, or approaches slowly enough, asks for what that motion does already,
  which leaves it the optimum; a pair approached too fast is slowed down to the rate that reaches
  ``d_s`` only asymptotically. Both terms are continuous in ``q``, so is the command.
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


def solve_with_distance_rows(
    system: ActiveSystem,
    velocity_weights: np.ndarray,
    free: RateSolution,
    rows: DistanceRows,
    settings: AvoidanceSettings,
) -> RateSolution:
    """Eq. 25 with the distance rows as weighted tasks (the module's schedule): the normal equations
    ``(J^T W_t J + W_v + lambda^2 I + J_d^T W_d J_d) qdot = J^T W_t rhs + J_d^T W_d rhs_d``, ``free`` the
    solve without them (its damping ``lambda^2`` kept). ``free`` itself when no row has a weight.

    Raises:
        SingularJacobianError: the normal matrix is not positive definite.
    """
    weights = settings.weight(rows.distances)
    if not weights.any():
        return free
    free_rates = free.configuration_rate
    targets = np.maximum(settings.slowest_approach(rows.distances), rows.jacobian @ free_rates)
    jacobian = system.jacobian
    weighted_transpose = jacobian.T * system.task_weights
    rows_transpose = rows.jacobian.T * weights
    normal_matrix = weighted_transpose @ jacobian + rows_transpose @ rows.jacobian + np.diag(velocity_weights)
    if free.damping:
        normal_matrix += free.damping * np.eye(len(free_rates))
    _, rates, info = lapack.dposv(normal_matrix, weighted_transpose @ system.rhs + rows_transpose @ targets)
    if info != 0:
        raise SingularJacobianError("the normal matrix with the distance rows is not positive definite")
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
    built again: by the Woodbury identity the rows' solve is ``qdot_0 + U M^-1 (rhs_d - J_d qdot_0)``, ``U =
    N^-1 J_d^T`` (one solve with the factor), ``M = W_d^-1 + J_d U`` (as many rows and columns as rows with a
    weight). The plain form on :meth:`~roverarm_drake.control.law.ConfigurationControlLaw.active_system_of` where
    ``free`` has no factor (a square ``J qdot = rhs``, another solver). Equal to the plain form to rounding.

    Raises:
        SingularJacobianError: the normal matrix is not positive definite.
    """
    factor = free.normal_factor
    if factor is None:
        system = law.active_system_of(free, desired_task, desired_task_rate, weights)
        return solve_with_distance_rows(system, weights.velocity, free, rows, settings)
    distances = rows.distances.tolist()
    weight_of, approach_of = settings.weight_of, settings.slowest_approach_of
    row_weights = [weight_of(d) for d in distances]
    if not any(row_weights):
        return free
    jacobian = rows.jacobian
    if not all(row_weights):  # a row at the influence distance adds nothing: left out
        kept = [k for k, w in enumerate(row_weights) if w]
        jacobian, distances, row_weights = jacobian[kept], [distances[k] for k in kept], [row_weights[k] for k in kept]
    free_rates = free.configuration_rate
    spread, info = lapack.dpotrs(factor, jacobian.T)
    if info != 0:
        raise SingularJacobianError("the normal matrix with the distance rows is not positive definite")
    approaches = np.dot(jacobian, free_rates).tolist()
    # Each row's target less the free motion's rate: max(-k (d - d_s), n^T J_C qdot_0) - n^T J_C qdot_0.
    shortfalls = [max(approach_of(d), a) - a for d, a in zip(distances, approaches, strict=True)]
    coupling = np.dot(jacobian, spread)
    if len(shortfalls) == 1:
        rates = free_rates + spread[:, 0] * (shortfalls[0] / (1.0 / row_weights[0] + coupling.item()))
    else:
        coupling.flat[:: len(shortfalls) + 1] += [1.0 / w for w in row_weights]
        rates = free_rates + np.dot(spread, np.linalg.solve(coupling, shortfalls))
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
