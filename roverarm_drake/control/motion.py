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
#: [0, 1], lowest first (``linear``: ``s = u``; ``step``: ``s = 1``, the target from the motion's start with
#: no feed-forward: a set-point, which the feedback ``K (X_d - X)`` alone servoes to, as a position-based
#: servo does).
TIME_SCALINGS: dict[str, tuple[float, ...]] = {"linear": (0.0, 1.0), "quintic": QUINTIC, "step": (1.0,)}


def time_scaling_progress(time_scaling: str, fraction: float) -> tuple[float, float]:
    """Progress ``s(u)`` along a straight-line motion and ``ds/du`` at ``u`` in [0, 1].

    The polynomial of :data:`TIME_SCALINGS`: ``linear``: ``s = u`` (read directly, the same values);
    ``quintic``: ``s = 10 u^3 - 15 u^4 + 6 u^5`` (:data:`QUINTIC`). Both polynomials by Horner's rule on
    floats: the operations of ``numpy.polynomial.polynomial.polyval`` on a float, without its array set-up
    (``tests/test_pose_task.py`` holds the two equal bit for bit).
    """
    if time_scaling == "linear":
        return fraction, 1.0
    fraction = float(fraction)
    return _horner(TIME_SCALINGS[time_scaling], fraction), _horner(_DERIVATIVES[time_scaling], fraction)


def _horner(coefficients: tuple[float, ...], x: float) -> float:
    """``polyval(x, coefficients)`` (lowest first) on a float, as numpy evaluates it: ``c_n + 0 x``, then
    ``c_k + value x`` downwards."""
    value = coefficients[-1] + x * 0
    for coefficient in coefficients[-2::-1]:
        value = coefficient + value * x
    return value


#: ``ds/du`` of each time scaling, lowest first: ``polyder`` of :data:`TIME_SCALINGS` (exact integers).
_DERIVATIVES = {name: tuple(polynomial.polyder(c).tolist()) for name, c in TIME_SCALINGS.items()}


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

    def from_start(self, start: np.ndarray) -> MotionFromStart:
        """This motion from a float ``start``: :meth:`desired` and :meth:`desired_rate` with what depends on the
        start alone computed once (the float source's fast path; the same values)."""
        return MotionFromStart(self, np.array(start, float))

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


class MotionFromStart:
    """A :class:`PhaseMotion` from one float start: the float fast path of its :meth:`~PhaseMotion.desired` and
    :meth:`~PhaseMotion.desired_rate` (their plain forms, which ``tests/test_pose_task.py`` holds equal to these
    bit for bit).

    What the plain forms compute at every call from the start alone is kept: ``X_1 - X_0``, and for an
    orientation the turn ``log(R_1 R_0^T)`` and ``R_0``; the rest is the same operations in the same order.

    Attributes:
        motion: the motion.
        start: ``X_0`` (read-only).
    """

    def __init__(self, motion: PhaseMotion, start: np.ndarray) -> None:
        self.motion = motion
        self.start = start
        start.setflags(write=False)
        self._change = motion.target - start
        self._all_active = bool(np.all(motion.active))
        orientation = motion.orientation
        if orientation is not None:
            self._turn = orientation_error(motion.target[orientation], start[orientation])
            self._start_rotation = rotation_matrix(start[orientation])

    def desired(self, time: float) -> np.ndarray:
        """:meth:`PhaseMotion.desired` at ``time``."""
        motion = self.motion
        progress, _ = motion._progress(time)
        desired = self.start + progress * self._change
        if not self._all_active:
            desired = np.where(motion.active, desired, self.start)
        if motion.orientation is not None:
            turned = np.dot(rotation_matrix(progress * self._turn), self._start_rotation)
            desired[motion.orientation] = rotation_vector(turned)
        return desired

    def desired_rate(self, time: float) -> np.ndarray:
        """:meth:`PhaseMotion.desired_rate` at ``time`` (inside the motion, ends included)."""
        motion = self.motion
        _, rate = motion._progress(time)
        rates = rate * self._change / motion.duration
        if not self._all_active:
            rates = np.where(motion.active, rates, 0.0)
        if motion.orientation is not None:
            rates[motion.orientation] = rate * self._turn / motion.duration
        return rates
