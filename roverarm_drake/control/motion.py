"""Eq. 30, written once: a straight-line task motion from a start over a duration, then held.

:class:`PhaseMotion` evaluates it (for
:class:`~roverarm_drake.systems.phased_task_source.PhasedTaskSource` and
:mod:`roverarm_drake.apps.plain_loop`) and gives it as polynomials of time
(:meth:`PhaseMotion.polynomial_coefficients`), which the single-motion source wraps into a Drake
``PiecewisePolynomial`` (:func:`~roverarm_drake.systems.task_trajectory_source.straight_line_task_trajectory`).
Both read the time scaling's polynomial ``s(u)`` from :data:`TIME_SCALINGS`. The orientation
entries of a pose task move by slerp with the same progress (:class:`PhaseMotion`). This module
imports no scenario schema.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.polynomial import polynomial

from roverarm_drake.model.rotations import orientation_error, rotation_matrix, rotation_vector

#: Coefficients of the quintic time scaling ``s(u) = 10 u^3 - 15 u^4 + 6 u^5``, u in [0, 1], lowest first.
QUINTIC = (0.0, 0.0, 0.0, 10.0, -15.0, 6.0)
#: Time scalings of a straight-line motion: name -> the coefficients of its progress ``s(u)``, u in
#: [0, 1], lowest first (``linear``: ``s = u``).
TIME_SCALINGS: dict[str, tuple[float, ...]] = {"linear": (0.0, 1.0), "quintic": QUINTIC}


def time_scaling_progress(time_scaling: str, fraction: float) -> tuple[float, float]:
    """Progress ``s(u)`` along a straight-line motion and ``ds/du`` at ``u`` in [0, 1].

    The polynomial of :data:`TIME_SCALINGS`: ``linear``: ``s = u`` (read directly, the same values);
    ``quintic``: ``s = 10 u^3 - 15 u^4 + 6 u^5`` (:data:`QUINTIC`).
    """
    if time_scaling == "linear":
        return fraction, 1.0
    coefficients = TIME_SCALINGS[time_scaling]
    return float(polynomial.polyval(fraction, coefficients)), float(
        polynomial.polyval(fraction, polynomial.polyder(coefficients))
    )


@dataclass(frozen=True)
class PhaseMotion:
    """The straight-line motion of one phase (eq. 30), over the union of tasks.

    Attributes:
        start_time: when the phase starts (s).
        duration: how long its motion lasts (s), > 0.
        target: ``[x_e, y_e, z_1..z_r]`` targets; entries of inactive tasks are unused.
        active: which entries the phase drives (the end effector always).
        time_scaling: ``linear`` or ``quintic`` progress along the line.
        orientation: the entries that are an orientation as a rotation vector (a pose task's), or None:
            they move by slerp, ``R(s) = exp(s log(R_1 R_0^T)) R_0`` with the same progress ``s``, and
            their rate is the angular velocity ``ds/dt log(R_1 R_0^T)`` (world frame).
    """

    start_time: float
    duration: float
    target: np.ndarray
    active: np.ndarray
    time_scaling: str = "linear"
    orientation: slice | None = None

    def _progress(self, time: float) -> tuple[float, float]:
        fraction = min(max((time - self.start_time) / self.duration, 0.0), 1.0)
        return time_scaling_progress(self.time_scaling, fraction)

    def inside(self, time: float) -> bool:
        """Whether ``time`` lies in ``[start_time, start_time + duration]`` (ends included)."""
        return 0.0 <= time - self.start_time <= self.duration

    def desired(self, start: np.ndarray, time: float) -> np.ndarray:
        """``X_d`` at ``time``: active entries on the line from ``start`` to the target, the others held."""
        progress, _ = self._progress(time)
        desired = np.where(self.active, start + progress * (self.target - start), start)
        if self.orientation is not None:
            turn = orientation_error(self.target[self.orientation], start[self.orientation])
            desired[self.orientation] = rotation_vector(
                rotation_matrix(progress * turn) @ rotation_matrix(start[self.orientation])
            )
        return desired

    def desired_rate(self, start: np.ndarray, time: float) -> np.ndarray:
        """``Xdot_d`` at ``time`` inside the motion (ends included): the line's rate on active entries."""
        _, rate = self._progress(time)
        rates = np.where(self.active, rate * (self.target - start) / self.duration, 0.0)
        if self.orientation is not None:
            turn = orientation_error(self.target[self.orientation], start[self.orientation])
            rates[self.orientation] = rate * turn / self.duration
        return rates

    def polynomial_coefficients(self, start: np.ndarray) -> np.ndarray:
        """``X_d`` inside the motion as polynomials of the time ``t - start_time`` (the same line as
        :meth:`desired`): ``X_0 + (X_1 - X_0) s(tau / duration)`` expanded, one row per entry,
        coefficients lowest first, shape (entries, degree of ``s`` + 1); inactive entries are held.

        Raises:
            ValueError: the motion turns an orientation (slerp is no polynomial).
        """
        if self.orientation is not None:
            raise ValueError("an orientation moves by slerp: its desired pose is no polynomial of time")
        scaling = np.asarray(TIME_SCALINGS[self.time_scaling])
        start = np.asarray(start, float)
        change = np.where(self.active, np.asarray(self.target, float) - start, 0.0)
        coefficients = change[:, np.newaxis] * scaling / self.duration ** np.arange(len(scaling))
        coefficients[:, 0] += start
        return coefficients

    def at(self, start: np.ndarray, time: float) -> tuple[np.ndarray, np.ndarray]:
        """``(X_d, Xdot_d)`` at ``time``; the rate is zero outside the motion."""
        rate = self.desired_rate(start, time) if self.inside(time) else np.zeros(len(start))
        return self.desired(start, time), rate
