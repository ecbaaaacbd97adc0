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

from roverarm_drake.control.law import ActiveSystem, RateSolution, SingularJacobianError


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

    def weight(self, distances: np.ndarray) -> np.ndarray:
        """``w(d)`` of each distance (the module's schedule)."""
        d_s, d_i = self.safety_distance, self.influence_distance
        # minimum of maximum: np.clip's dispatch costs more than the two on these few entries.
        u = np.minimum(np.maximum((d_i - np.asarray(distances, float)) / (d_i - d_s), 0.0), 1.0)
        return self.max_weight * u * u * (3.0 - 2.0 * u)

    def slowest_approach(self, distances: np.ndarray) -> np.ndarray:
        """``-k (d - d_s)``: the fastest rate at which a row lets its distance fall (m/s)."""
        return -self.gain * (np.asarray(distances, float) - self.safety_distance)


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
    targets = np.maximum(settings.slowest_approach(rows.distances), np.dot(rows.jacobian, free_rates))
    # The active rows of J and the distance rows stacked, each with its weight: one product each way.
    stacked = np.concatenate((system.jacobian, rows.jacobian))
    weighted_transpose = stacked.T * np.concatenate((system.task_weights, weights))
    normal_matrix = np.dot(weighted_transpose, stacked)
    normal_matrix.flat[:: len(free_rates) + 1] += velocity_weights + free.damping
    rhs = np.dot(weighted_transpose, np.concatenate((system.rhs, targets)))
    _, rates, info = lapack.dposv(normal_matrix, rhs)
    if info != 0:
        raise SingularJacobianError("the normal matrix with the distance rows is not positive definite")
    return RateSolution(
        rates, system.full_jacobian, system.jacobian, free.damping, None, system.task, free.constraint_rows
    )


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
