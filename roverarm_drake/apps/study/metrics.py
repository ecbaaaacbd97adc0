"""What a sweep measures on a run besides its success: the hold and no-progress rules that end it early,
the base's path, the arm's smallest manipulability, joint-limit violations and the controller's compute
time per control step. Each means the same on every scenario kind (the judged tasks, the plan's limits,
the controller the run was built with)."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from roverarm_drake.model.arm import TipTask
from roverarm_drake.model.tasks import Manipulability
from roverarm_drake.run.results import task_errors
from roverarm_drake.run.simulation import SimulationResult
from roverarm_drake.systems.configuration_controller import ConfigurationController

#: A run is watched every this many seconds of simulated time (the generator's log period).
WATCH_PERIOD = 0.05
#: ``no progress``: the largest judged error must fall by more than this fraction over the window.
PROGRESS_FRACTION = 0.01
#: ``stalled``: the pace of the integrator's steps is measured over windows of this much simulated time (s)
#: (a window of steps would count the short first steps of every run, and the last steps of a run that
#: nears a singular ``J`` and stops there for that reason); at 0.1 s it stopped 3 of the first 100 QP
#: runs with limits of reaching_planar.yaml that reach at 0.2 s ...
PACE_WINDOW = 0.2
#: ... and a run stops after this many windows in a row at whose pace it would pass its step limit.
PACE_WINDOWS = 2
#: Logged samples at most at which the controller's compute time is measured after a run ...
TIMED_SAMPLES = 30
#: ... each this many times, the least kept (what other processes on the machine add is left out).
TIMED_REPEATS = 3


@dataclass
class ReachWatch:
    """The sweep's early ends of a run, after its last motion has ended (the target no longer moves).

    - held: every judged task has stayed within ``hold_tolerance`` for ``hold_time`` s: the run ends
      there and is judged on its errors then (the loop holds a reached target: K > 0 on a still target);
    - stalled (at any time): over :data:`PACE_WINDOWS` windows of :data:`PACE_WINDOW` s in a row, the
      integrator's pace would take the run past ``max_steps`` before ``end_time`` (its step size
      collapsed: the QP at a singular or over-constrained ``J``): the run ends there as failed, where it
      would otherwise run to its step limit;
    - no progress: the largest judged error, above ``hold_tolerance``, fell by less than
      :data:`PROGRESS_FRACTION` of itself over the last ``no_progress_time`` s: the run ends there, judged
      on its errors then (a settled loop that will come no closer: a stall that would otherwise run to
      its time or step limit).

    Attributes:
        target: the last phase's task targets ``X_d`` (its end values).
        judged: which entries of the task vector are judged.
        settled_after: when the last motion ends (s).
        hold_tolerance: the tolerance of the hold (m or rad): the smallest the sweep judges.
        hold_time: seconds within it before the run ends, None: no hold rule.
        no_progress_time: the window of the no-progress rule (s), None: no such rule.
        max_steps: the run's step limit, None: no pace rule.
        end_time: the run's end (s).
        ended: ``held``, ``no progress`` or ``stalled`` once the watch ended the run, else None.
    """

    target: np.ndarray
    judged: np.ndarray
    settled_after: float
    hold_tolerance: float
    hold_time: float | None
    no_progress_time: float | None
    max_steps: int | None = None
    end_time: float = math.inf
    period: float = WATCH_PERIOD
    ended: str | None = None
    tip: TipTask | None = None
    _within_since: float | None = None
    _history: list[tuple[float, float]] = field(default_factory=list)
    _pace: list = field(default_factory=lambda: [0.0, 0, 0])  # window start (s), its steps, slow windows

    def _stalled(self, now: float, steps: int) -> str | None:
        """The pace rule: why the run is stalled, or None."""
        start, start_steps, slow = self._pace
        if self.max_steps is None or now - start < PACE_WINDOW - 1e-9:
            return None
        pace = (steps - start_steps) / (now - start)
        needed = steps + pace * (self.end_time - now)
        slow = slow + 1 if needed > self.max_steps else 0
        self._pace[:] = [now, steps, slow]
        if slow < PACE_WINDOWS:
            return None
        self.ended = "stalled"
        return (
            f"stalled: {PACE_WINDOWS} windows of {PACE_WINDOW:g} s in a row at a pace of {pace:.0f} integrator "
            f"steps a second: the {self.end_time - now:.3g} s left would need {needed - steps:.0f} steps, more than "
            f"the {self.max_steps - steps} left of max_steps ({self.max_steps})"
        )

    def __call__(self, now: float, task: np.ndarray, steps: int = 0) -> str | None:
        stalled = self._stalled(now, steps)
        if stalled is not None:
            return stalled
        if now < self.settled_after:
            return None
        error = float(np.max(np.abs(judged_errors(self.tip, task, self.target))[self.judged]))
        if not math.isfinite(error):
            return None
        if error <= self.hold_tolerance:
            self._within_since = now if self._within_since is None else self._within_since
            if self.hold_time is not None and now - self._within_since >= self.hold_time - 1e-9:
                self.ended = "held"
                return f"held: every judged task within {self.hold_tolerance:g} for {self.hold_time:g} s"
            return None
        self._within_since = None
        if self.no_progress_time is None:
            return None
        self._history.append((now, error))
        start = now - self.no_progress_time
        while len(self._history) > 1 and self._history[1][0] <= start + 1e-9:
            self._history.pop(0)
        then, earlier = self._history[0]
        if now - then >= self.no_progress_time - 1e-9 and error > (1.0 - PROGRESS_FRACTION) * earlier:
            self.ended = "no progress"
            return (
                f"no progress: the largest judged task error {error:.3g} fell by less than "
                f"{PROGRESS_FRACTION:.0%} in {self.no_progress_time:g} s (from {earlier:.3g})"
            )
        return None


def judged_errors(tip: TipTask | None, task: np.ndarray, target: np.ndarray) -> np.ndarray:
    """``X - X_target`` of a task vector (or of logged rows of them), on a pose task's orientation entries the
    components of ``log(R R_target^T)`` (:func:`~roverarm_drake.run.results.task_errors`), not the difference of
    two rotation vectors (which flips near a half turn); ``tip`` None: entry by entry."""
    task = np.asarray(task, float)
    if tip is None or not tip.orientation:
        return task - target
    if task.ndim == 1:
        return task_errors(tip, task, target)
    return np.array([task_errors(tip, row, target) for row in task]).reshape(task.shape)


def base_path_length(result: SimulationResult) -> float:
    """The length of P's logged path in the plane (m)."""
    q = result.signals["configuration"]
    layout = result.plan.robot.layout
    if len(q) < 2:
        return 0.0
    return float(np.sum(np.hypot(np.diff(q[:, layout.x]), np.diff(q[:, layout.y]))))


def smallest_manipulability(result: SimulationResult) -> float | None:
    """The smallest :class:`~roverarm_drake.model.tasks.Manipulability` of the arm over the logged samples
    (m^2); None for an arm that has none (one link, an arm of a model file)."""
    robot, task = result.plan.robot, Manipulability()
    try:
        task.validate(robot)
    except ValueError:
        return None
    q = result.signals["configuration"]
    return float(min(task.value(robot, row) for row in q)) if len(q) else None


def joint_limit_violations(result: SimulationResult, slack: float = 1e-9) -> int | None:
    """Logged samples at which a joint lies outside the run's position limits by more than ``slack`` (rad);
    None when the run has no joint position limits."""
    limits = result.plan.limits
    if limits.joint_lower is None and limits.joint_upper is None:
        return None
    arm = result.signals["configuration"][:, result.plan.robot.layout.arm]
    lower = -np.inf if limits.joint_lower is None else np.asarray(limits.joint_lower, float)
    upper = np.inf if limits.joint_upper is None else np.asarray(limits.joint_upper, float)
    return int(np.sum(np.any((arm < lower - slack) | (arm > upper + slack), axis=1)))


def control_step_times(result: SimulationResult, samples: int = TIMED_SAMPLES) -> np.ndarray:
    """The controller's compute time per control step (s): one evaluation of its command (the solve, the
    drive's controls, the limits) at each of up to ``samples`` logged states of the run, evenly spread, on
    a context of its own, after the run (its inputs fixed to the logged ``q`` and ``X_d``, ``Xdot_d = 0``);
    each state is timed in each of :data:`TIMED_REPEATS` passes over them (each evaluation at another
    ``q`` than the one before it, so that the solve runs), and its least time is kept. The first state is
    left out. Empty when the run logged fewer than two samples."""
    controllers = [s for s in result.diagram.GetSystems() if isinstance(s, ConfigurationController)]
    q, desired = result.signals["configuration"], result.signals["desired_task"]
    if not controllers or len(q) < 2:
        return np.zeros(0)
    controller = controllers[0]
    context = controller.CreateDefaultContext()
    ports = [controller.GetInputPort(name) for name in ("configuration", "desired_task", "desired_task_rate")]
    command = controller.GetOutputPort("command")
    ports[2].FixValue(context, np.zeros(desired.shape[1]))
    picked = np.unique(np.linspace(0, len(q) - 1, min(samples, len(q)) + 1).astype(int))
    least = np.full(len(picked), math.inf)
    # Fixed once, then set in place (cheaper than a new fixed value per evaluation; either invalidates
    # the controller's cached values, so each timed evaluation solves).
    fixed_q = ports[0].FixValue(context, q[picked[0]]).GetMutableData
    fixed_desired = ports[1].FixValue(context, desired[picked[0]]).GetMutableData
    for _ in range(TIMED_REPEATS):  # passes over the states: each evaluation is at another q than the last
        for k, index in enumerate(picked):
            fixed_q().get_mutable_value().SetFromVector(q[index])
            fixed_desired().get_mutable_value().SetFromVector(desired[index])
            start = time.perf_counter()
            try:
                command.Eval(context)
            except (RuntimeError, ArithmeticError, ValueError, np.linalg.LinAlgError):
                continue  # a state the controller refuses (a singular J): no step to time
            least[k] = min(least[k], time.perf_counter() - start)
    times = least[np.isfinite(least)]
    return np.asarray(times[1:], float)
