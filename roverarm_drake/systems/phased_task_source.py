"""PhasedTaskSource: desired task motions that change at phase switches during one run."""

from __future__ import annotations

import sys
from collections.abc import Sequence

import numpy as np
from pydrake.autodiffutils import AutoDiffXd
from pydrake.systems.framework import BasicVector_, Context, DiscreteValues, EventStatus, LeafSystem_
from pydrake.systems.scalar_conversion import TemplateSystem

from roverarm_drake.control.motion import MotionFromStart, PhaseMotion
from roverarm_drake.model.limits import scalar_value
from roverarm_drake.systems.events import declare_discrete_update_at


@TemplateSystem.define("PhasedTaskSource_", T_list=[float, AutoDiffXd], scope=sys.modules[__name__])
def PhasedTaskSource_(T):  # noqa: N803 - Drake's template naming
    """The phased source for one scalar type ``T`` (float or ``AutoDiffXd``): the motions' times and
    targets are constants; the start of a phase, read from the ``task`` input at its switch, carries
    the derivatives of the actual task."""

    class Impl(LeafSystem_[T]):
        """Straight-line task motions (eq. 30, with each phase's time scaling), one per phase,
        switched by timed events.

        Phase k starts at ``start_time_k`` from where phase k-1's desired motion
        stands then, and moves its active entries to its targets over its
        duration, then holds. A task that becomes active in phase k starts from
        its actual value, read from the ``task`` input at the switch. Between
        switches the outputs depend only on time and discrete state (no direct
        feedthrough from ``task``).

        Input ports:
            task: the actual task vector ``X(q)`` (size 2 + r), sampled at switches.

        Output ports:
            desired_task: ``X_d = [x_e, y_e, z_1..r]``, size 2 + r.
            desired_task_rate: ``Xdot_d``, same size.
        """

        def _construct(self, motions: Sequence[PhaseMotion], initial_task: np.ndarray, converter=None) -> None:
            LeafSystem_[T].__init__(self, converter)
            self._motions = tuple(motions)
            self._initial_task = np.asarray(initial_task, float)
            size = len(initial_task)
            self._is_float = T is float
            #: The float fast path of each motion (by id: its motions are held here) from its last start.
            self._kept_starts: dict[int, tuple[bytes, MotionFromStart]] = {}
            self._task_port = self.DeclareVectorInputPort("task", size)
            self._start_index = self.DeclareDiscreteState(BasicVector_[T]([T(v) for v in self._initial_task]))
            self._phase_index = self.DeclareDiscreteState(1)
            self._finished_index = self.DeclareDiscreteState(1)
            ends = [m.start_time for m in self._motions[1:]] + [np.inf]
            for phase, (motion, next_start) in enumerate(zip(self._motions, ends, strict=True)):
                if phase > 0:
                    declare_discrete_update_at(self, motion.start_time, self._make_switch(phase))
                if motion.start_time + motion.duration < next_start:
                    declare_discrete_update_at(self, motion.start_time + motion.duration, self._finish)
            time_and_state = {self.time_ticket(), self.xd_ticket()}
            self.DeclareVectorOutputPort("desired_task", size, self._calc_desired_task, time_and_state)
            self.DeclareVectorOutputPort("desired_task_rate", size, self._calc_desired_task_rate, time_and_state)

        def _construct_copy(self, other, converter=None) -> None:
            Impl._construct(self, other._motions, other._initial_task, converter=converter)

        def _time(self, context: Context) -> float:
            """The time as a float: the motions are functions of time with constant targets."""
            return context.get_time() if self._is_float else scalar_value(context.get_time())

        def _phase(self, context: Context) -> tuple[PhaseMotion, np.ndarray]:
            phase = int(scalar_value(context.get_discrete_state(self._phase_index).GetAtIndex(0)))
            return self._motions[phase], context.get_discrete_state(self._start_index).CopyToVector()

        def _from_start(self, motion: PhaseMotion, start: np.ndarray) -> MotionFromStart:
            """The float fast path of ``motion`` from ``start``: made once for each start a phase has (a phase's
            start changes only at its switch), the same values as ``motion.desired`` and ``motion.desired_rate``."""
            key = start.tobytes()
            kept = self._kept_starts.get(id(motion))
            if kept is None or kept[0] != key:
                kept = self._kept_starts[id(motion)] = (key, motion.from_start(start))
            return kept[1]

        def _calc_desired_task(self, context: Context, output: BasicVector_[T]) -> None:
            motion, start = self._phase(context)
            if self._is_float:
                output.SetFromVector(self._from_start(motion, start).desired(context.get_time()))
                return
            output.SetFromVector(motion.desired(start, self._time(context)))

        def _calc_desired_task_rate(self, context: Context, output: BasicVector_[T]) -> None:
            motion, start = self._phase(context)
            finished = scalar_value(context.get_discrete_state(self._finished_index).GetAtIndex(0)) > 0
            time = self._time(context)
            if finished or not motion.inside(time):
                output.SetZero()
                return
            if self._is_float:
                output.SetFromVector(self._from_start(motion, start).desired_rate(time))
                return
            output.SetFromVector(motion.desired_rate(start, time))

        def _make_switch(self, phase: int):
            def switch(context: Context, discrete_state: DiscreteValues) -> EventStatus:
                previous, start = self._phase(context)
                desired = previous.desired(start, self._time(context))
                actual = self._task_port.Eval(context)
                discrete_state.get_mutable_vector(self._start_index).SetFromVector(
                    np.where(previous.active, desired, actual)
                )
                discrete_state.get_mutable_vector(self._phase_index).SetAtIndex(0, phase)
                discrete_state.get_mutable_vector(self._finished_index).SetAtIndex(0, 0.0)
                return EventStatus.Succeeded()

            return switch

        def _finish(self, context: Context, discrete_state: DiscreteValues) -> EventStatus:
            discrete_state.get_mutable_vector(self._finished_index).SetAtIndex(0, 1.0)
            return EventStatus.Succeeded()

    return Impl


#: The float phased source (``PhasedTaskSource_[float]``).
PhasedTaskSource = PhasedTaskSource_[None]
