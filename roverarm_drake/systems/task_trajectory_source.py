"""TaskTrajectorySource: the desired task vector and its rate, from a Drake Trajectory."""

from __future__ import annotations

import sys

import numpy as np
from pydrake.polynomial import Polynomial
from pydrake.systems.framework import Context, DiscreteValues, EventStatus, LeafSystem_
from pydrake.systems.scalar_conversion import TemplateSystem
from pydrake.trajectories import PiecewisePolynomial, Trajectory

from roverarm_drake.control.motion import TIME_SCALINGS, PhaseMotion
from roverarm_drake.systems.events import declare_discrete_update_at


def straight_line_task_trajectory(
    initial_task: np.ndarray,
    target_task: np.ndarray,
    duration: float,
    start_time: float = 0.0,
    time_scaling: str = "linear",
) -> PiecewisePolynomial:
    """Eq. 30: every task coordinate moves on a straight line from ``initial_task``
    to ``target_task`` over ``duration`` seconds (held by the source afterwards).

    ``time_scaling`` is how it runs along the line: ``linear`` (the paper's
    constant rate, which jumps at both ends) or ``quintic``
    (``X_0 + (X_1 - X_0) s(t / duration)`` with ``s(u) = 10 u^3 - 15 u^4 + 6 u^5``:
    value, rate and acceleration continuous, rate and acceleration zero at both
    ends, peak rate 1.875 times the linear one). Either is one exact polynomial
    segment: :meth:`~roverarm_drake.control.motion.PhaseMotion.polynomial_coefficients`, the
    motion of eq. 30 written once.
    """
    if not duration > 0:
        raise ValueError(f"motion.duration must be > 0 s, got {duration}")
    if time_scaling not in TIME_SCALINGS:
        raise ValueError(f"motion.time_scaling must be {' or '.join(TIME_SCALINGS)}, got {time_scaling!r}")
    initial, target = np.asarray(initial_task, float), np.asarray(target_task, float)
    motion = PhaseMotion(start_time, duration, target, np.ones(initial.size, bool), time_scaling)
    # PiecewisePolynomial segments are polynomials of the time since the segment's start: eq. 30's.
    polynomials = np.array([[Polynomial(row)] for row in motion.polynomial_coefficients(initial)], dtype=object)
    return PiecewisePolynomial([polynomials], [start_time, start_time + duration])


@TemplateSystem.define("TaskTrajectorySource_", scope=sys.modules[__name__])
def TaskTrajectorySource_(T):  # noqa: N803 - Drake's template naming
    """The source for one scalar type ``T`` (float, ``AutoDiffXd``, ``Expression``); the trajectory
    stays a float ``Trajectory`` (its values are constants of the converted system)."""

    class Impl(LeafSystem_[T]):
        """Desired task ``X_d(t)`` and rate ``Xdot_d(t)`` from any Drake ``Trajectory``.

        Inside ``[start_time, end_time]`` of the trajectory the outputs are its value and
        first derivative; outside they hold the end value with zero rate, so a
        motion ends at rest (eq. 30: "then hold").

        The rate jumps at ``end_time``. A discrete update event at ``end_time``
        flips one discrete state (``motion_finished``) so that the integrator step
        that ends there still sees the motion's rate and the step that starts
        there sees zero: neither step straddles the jump. (The state is read only
        at ``end_time`` itself; before it the rate is the motion's, after it zero.)

        Output ports:
            desired_task: ``X_d = [x_e, y_e, z_1 .. z_r]`` (m, m, task units), size 2 + r.
            desired_task_rate: ``Xdot_d``, same size, per second.
        """

        def _construct(self, trajectory: Trajectory, converter=None) -> None:
            LeafSystem_[T].__init__(self, converter)
            self._is_float = T is float
            if trajectory.cols() != 1:
                raise ValueError(f"the task trajectory must be a column vector, got {trajectory.cols()} columns")
            self._trajectory = trajectory.Clone()
            self._rate = trajectory.MakeDerivative(1)
            # As floats: the calc functions run at every derivative evaluation.
            self._start_time, self._end_time = trajectory.start_time(), trajectory.end_time()
            size = trajectory.rows()
            self._finished_index = self.DeclareDiscreteState(1)
            declare_discrete_update_at(self, trajectory.end_time(), self._finish_motion)
            time_and_state = {self.time_ticket(), self.xd_ticket()}
            # Float: the calcs (run at every derivative evaluation) with the trajectories bound once.
            task, rate = self._make_float_calcs() if self._is_float else (None, None)
            self._desired_task_port = self.DeclareVectorOutputPort(
                "desired_task", size, task or self._calc_desired_task, prerequisites_of_calc=time_and_state
            )
            self._desired_task_rate_port = self.DeclareVectorOutputPort(
                "desired_task_rate", size, rate or self._calc_desired_task_rate, prerequisites_of_calc=time_and_state
            )

        def _construct_copy(self, other, converter=None) -> None:
            Impl._construct(self, other._trajectory, converter=converter)

        def _make_float_calcs(self):
            """:meth:`_calc_desired_task` and :meth:`_calc_desired_task_rate` for float, with the
            trajectories, the times and the state's index bound once."""
            value, rate = self._trajectory.value, self._rate.value
            start, end, finished_index = self._start_time, self._end_time, self._finished_index

            # The trajectory's (rows, 1) value set as it is: Eigen takes a column for a vector.
            def task(context: Context, output) -> None:
                output.SetFromVector(value(min(max(context.get_time(), start), end)))

            def task_rate(context: Context, output) -> None:
                time = context.get_time()
                if start <= time < end or (
                    time == end and not context.get_discrete_state(finished_index).GetAtIndex(0) > 0
                ):
                    output.SetFromVector(rate(time))
                else:
                    output.SetZero()

            return task, task_rate

        def _time(self, context: Context) -> float:
            time = context.get_time()
            return time if self._is_float else time.value()

        def _out(self, values: np.ndarray) -> np.ndarray:
            return values if self._is_float else np.array([T(v) for v in values])

        @property
        def trajectory(self) -> Trajectory:
            """A copy of the task trajectory."""
            return self._trajectory.Clone()

        def _calc_desired_task(self, context: Context, output) -> None:
            time = min(max(self._time(context), self._start_time), self._end_time)
            output.SetFromVector(self._out(self._trajectory.value(time)[:, 0]))

        def _calc_desired_task_rate(self, context: Context, output) -> None:
            time = self._time(context)
            if self._start_time <= time < self._end_time or (time == self._end_time and not self._finished(context)):
                output.SetFromVector(self._out(self._rate.value(time)[:, 0]))
            else:
                output.SetZero()

        def _finished(self, context: Context) -> bool:
            return context.get_discrete_state(self._finished_index).GetAtIndex(0) > 0

        def _finish_motion(self, context: Context, discrete_state: DiscreteValues) -> EventStatus:
            discrete_state.get_mutable_vector(self._finished_index).SetAtIndex(0, T(1.0))
            return EventStatus.Succeeded()

    return Impl


#: The float source (``TaskTrajectorySource_[float]``).
TaskTrajectorySource = TaskTrajectorySource_[None]
