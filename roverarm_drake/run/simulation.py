"""Run a scenario through Drake's Simulator and collect what the loggers saw.

A simulation that fails midway (a singular Jacobian with no damping, a
diverging plant) does not raise: the result keeps every logged sample up to
the failure and says why in ``stop_reason``. Every logged signal is scanned
after the run: the logs end before the first sample where any signal is not
finite, and the run counts as stopped there (``completed`` False). The result's
``success`` is the run's verdict (:func:`~roverarm_drake.run.results.assess`): it
completed, reached its targets and, on the multibody plant, kept its rear axle
within the slip threshold.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator, SimulatorStatus
from pydrake.systems.framework import Context, Diagram, EventStatus, System

from roverarm_drake.model.tasks import ExtraTask
from roverarm_drake.multibody.diagram import make_multibody_diagram
from roverarm_drake.run.builders import CONTROLLER_LOGS, PLANT_OUTPUTS, RoverArmDiagram, make_kinematic_diagram
from roverarm_drake.run.plan import ControlPlan, make_control_plan
from roverarm_drake.run.results import assess
from roverarm_drake.run.results import integrator_label as integrator_label
from roverarm_drake.run.run_control import RunControl
from roverarm_drake.scenario.schema import MAX_STEPS, Scenario, check_run_length, validate_run_settings
from roverarm_drake.systems.rover_arm_plant import NonholonomicRoverArmPlant

#: The plants :func:`simulate` can drive, and the builder of each one's diagram.
PLANTS: dict[str, Callable[[Scenario], RoverArmDiagram]] = {
    "kinematic": make_kinematic_diagram,
    "multibody": make_multibody_diagram,
}


@dataclass
class SimulationResult:
    """Logged signals and bookkeeping of one run.

    Attributes:
        scenario_name: the scenario's name (file stem or built-in name).
        plant: ``"kinematic"`` or ``"multibody"``.
        scenario: the scenario that ran.
        times: sample times (s), one per ``log_period`` from t = 0, and for a run that
            stopped early one more at the instant it stopped (when its signals can be
            evaluated there), up to the last sample where every logged signal is finite.
        signals: logged signal name -> array of shape (num_samples, size), all finite.
        tasks: the extra tasks of the task vector (with phases: of all phases).
        motion_end_task: task vector ``[x_e, y_e, z..]`` at t = ``motion.duration``
            (None if the run failed before).
        phase_end_tasks: task vector at the end of each phase (just before the next one
            starts, or at the last time), None where the run failed before.
        motion_end_position, phase_end_positions, final_position: the plant's
            ``end_effector_position`` output (m) at the same instants as the task vectors.
        final_task: task vector at the last simulated time (at the last logged
            sample when the run stopped early).
        final_time: last simulated time (s); when the logs were cut at a
            non-finite value, the time of the last finite sample.
        completed: whether the run reached its end time with every logged signal finite.
        stop_reason: why it stopped early (with the time, and the signal when one
            stopped being finite), or None.
        success: the verdict: completed, every active task within
            ``results.TARGET_TOLERANCE`` of its target at the end and, on the multibody
            plant, the rear-axle slip within ``multibody.max_slip_ratio``.
        failure_reason: None on success, else why not: the stop, or the task error left with
            the first evidence of what held the run back, and the slip beyond its threshold.
        wall_time: seconds spent in ``Initialize`` and ``AdvanceTo`` (measured however the run ended).
        interrupted: whether a stop request (SIGINT, SIGTERM or :class:`RunControl`) ended the run.
        num_steps: integrator steps taken.
        num_derivative_evaluations: derivative evaluations of the integrator.
        diagram: the root Diagram that ran.
        plan: the control plan the diagram was built from (tasks, phases, weights, limits).
        interrupted: whether a stop request (SIGINT, SIGTERM) ended the run early.
    """

    scenario_name: str
    plant: str
    scenario: Scenario
    times: np.ndarray
    signals: dict[str, np.ndarray]
    tasks: tuple[ExtraTask, ...]
    motion_end_task: np.ndarray | None
    phase_end_tasks: list[np.ndarray | None]
    final_task: np.ndarray
    motion_end_position: np.ndarray | None
    phase_end_positions: list[np.ndarray | None]
    final_position: np.ndarray
    final_time: float
    completed: bool
    stop_reason: str | None
    wall_time: float
    num_steps: int
    num_derivative_evaluations: int
    diagram: Diagram
    plan: ControlPlan
    interrupted: bool = False
    success: bool = field(init=False)
    failure_reason: str | None = field(init=False)

    def __post_init__(self) -> None:
        verdict = assess(self)
        self.success, self.failure_reason = verdict.success, verdict.failure_reason

    def __repr__(self) -> str:
        """A few lines: scenario, plant, outcome, final time, samples and each signal's size; no arrays."""
        outcome = "success" if self.success else f"failed: {self.failure_reason}"
        if self.success and not self.completed:  # a stop the scenario's criterion expects
            outcome = f"success (an expected stop): {self.stop_reason}"
        if len(outcome) > 100:
            outcome = outcome[:97] + "..."
        sizes = ", ".join(f"{name}[{np.shape(values)[-1]}]" for name, values in self.signals.items())
        return (
            f"SimulationResult(scenario={self.scenario_name!r}, plant={self.plant!r},\n"
            f"  {outcome}, final_time={self.final_time:g} s, {len(self.times)} samples,\n"
            f"  signals: {sizes})"
        )

    @property
    def real_time_factor(self) -> float | None:
        """Simulated seconds per wall-clock second; None when no wall time was measured."""
        return self.final_time / self.wall_time if self.wall_time > 0 else None


def _one_line(text: object) -> str:
    return " ".join(str(text).split())


def first_non_finite(signals: dict[str, np.ndarray]) -> tuple[int, str] | None:
    """The first sample index where a logged signal is not finite, and that signal's name; None if all are."""
    found = None
    for signal, values in signals.items():
        bad = np.flatnonzero(~np.all(np.isfinite(values), axis=1))
        if bad.size and (found is None or bad[0] < found[0]):
            found = (int(bad[0]), signal)
    return found


def _plant_kind(built: RoverArmDiagram) -> str:
    """Which plant a built diagram drives."""
    return "kinematic" if isinstance(built.plant, NonholonomicRoverArmPlant) else "multibody"


def _state_owner(system: System, index: int, count: Callable[[System], int]) -> str:
    """Which leaf system holds entry ``index`` of ``system``'s state, counted by ``count``."""
    if isinstance(system, Diagram):
        for child in system.GetSystems():
            size = count(child)
            if index < size:
                return _state_owner(child, index, count)
            index -= size
    return f"entry {index} of {system.get_name()}"


def _surely_finite(context: Context) -> bool:
    """True when the sum of every state entry is finite (then each entry is). False does not prove a
    non-finite entry (finite entries may overflow the sum). Plain Python on lists: the monitor calls it
    between steps that leave the caches cold, where each numpy call costs several microseconds."""
    total = sum(context.get_continuous_state_vector().CopyToVector().tolist())
    discrete = context.get_discrete_state()
    for group in range(discrete.num_groups()):
        total += sum(discrete.get_vector(group).value().tolist())
    return math.isfinite(total)


def first_non_finite_state(diagram: Diagram, context: Context) -> str | None:
    """Where the state of ``context`` first stops being finite (continuous, then discrete), or None."""
    if _surely_finite(context):
        return None
    continuous = context.get_continuous_state_vector().CopyToVector()
    if not np.isfinite(continuous).all():
        index = int(np.flatnonzero(~np.isfinite(continuous))[0])
        owner = _state_owner(diagram, index, lambda system: system.num_continuous_states())
        return f"continuous state x[{index}] = {continuous[index]} ({owner})"
    discrete = context.get_discrete_state()
    for group in range(discrete.num_groups()):
        values = discrete.get_vector(group).value()
        if not np.isfinite(values).all():
            index = int(np.flatnonzero(~np.isfinite(values))[0])
            owner = _state_owner(diagram, group, lambda system: system.num_discrete_state_groups())
            return f"discrete state group {group} entry {index} = {values[index]} (group {owner})"
    return None


def log_the_last_state(built: RoverArmDiagram, root: Context) -> None:
    """One more sample of every logger at the root context's time (a forced publish), unless the
    logs hold that instant already: the state at which a run stopped, between two log samples.

    A logger whose signal cannot be evaluated there (the controller at a singular ``J``) gets no
    sample, and :meth:`RoverArmDiagram.logged_signals` keeps only the samples every logger holds.
    """
    now = root.get_time()
    for logger in built.loggers.values():
        context = logger.GetMyContextFromRoot(root)
        log = logger.GetLog(context)
        if log.num_samples() and log.sample_times()[-1] >= now:
            continue
        try:
            logger.ForcedPublish(context)
        except (RuntimeError, ArithmeticError, ValueError, np.linalg.LinAlgError):
            return  # the loggers after it get no sample either: they would be cut


#: Integrator steps between two checks of the state's finiteness by the run's monitor.
FINITE_CHECK_EVERY = 8
#: With a step limit, the run's pace is measured over blocks of this many integrator steps ...
STALL_WINDOW = 50
#: ... a block is slow when at its pace the time left needs more than this many times the steps left ...
STALL_FACTOR = 100
#: ... and a run stops as ``stalled`` after this many slow blocks in a row. One slow block is common
#: (the first steps, a run that slows towards a singular ``J`` and stops there); a stall stays slow.
STALL_BLOCKS = 3


def _slow_block(time: float, block_start: float, end_time: float, steps: int, max_steps: int) -> str | None:
    """Why the block of :data:`STALL_WINDOW` steps that went from ``block_start`` to ``time`` (s) is
    slow: at its pace the time left needs more than :data:`STALL_FACTOR` times the steps left. None if not."""
    advanced, left_time, left_steps = time - block_start, end_time - time, max_steps - steps
    if left_time <= 0 or advanced * STALL_FACTOR * left_steps >= STALL_WINDOW * left_time:
        return None
    needed = f"{STALL_WINDOW * left_time / advanced:.2g}" if advanced > 0 else "endless"
    return (
        f"stalled: {STALL_BLOCKS} blocks of {STALL_WINDOW} integrator steps in a row too slow to end within "
        f"max_steps ({max_steps}), the last one advanced {advanced:.3g} s: at that pace the {left_time:.3g} s "
        f"left need {needed} steps, over {STALL_FACTOR} times the {left_steps} left"
    )


class RunWatch(Protocol):
    """What :func:`simulate`'s ``watch`` is: every ``period`` s of simulated time (at the first integrator
    step at or after it), called with the time (s), the task vector ``X`` the controller computes and the
    integrator steps taken; a returned text ends the run there, as its ``stop_reason``."""

    period: float

    def __call__(self, time: float, task: np.ndarray, steps: int) -> str | None: ...


def _monitor(
    diagram: Diagram,
    control: RunControl | None,
    stop: dict,
    simulator: Simulator,
    max_steps: int | None,
    end_time: float = math.inf,
    watch: Callable[[Context], str | None] | None = None,
) -> Callable[[Context], EventStatus]:
    """The Simulator monitor: ends the run at the first step after a stop request or ``max_steps``
    integrator steps, within ``FINITE_CHECK_EVERY`` steps of a non-finite state and, with
    ``max_steps``, at the end of the :data:`STALL_BLOCKS`-th slow block of :data:`STALL_WINDOW` steps
    in a row (:func:`_slow_block`: its pace cannot reach ``end_time`` within them).

    ``watch`` (of the root context) ends the run when it returns a reason.

    The reason goes into ``stop["reason"]``, and ``stop["interrupted"]`` says whether it was a
    stop request (the monitor's return value only ends ``AdvanceTo``).
    """
    block = {"steps": 0, "start": 0.0, "slow": 0}

    def monitor(context: Context) -> EventStatus:
        if control is not None:
            if control.stop_reason is not None:
                stop.update(reason=f"{control.stop_reason} at t = {context.get_time():.4f} s", interrupted=True)
                return EventStatus.ReachedTermination(diagram, control.stop_reason)
            control.report(context.get_time())
        if max_steps is not None and simulator.get_num_steps_taken() >= max_steps:
            stop.update(reason=f"stopped at t = {context.get_time():.4g} s: step limit: {max_steps} integrator steps")
            return EventStatus.ReachedTermination(diagram, stop["reason"])
        steps = simulator.get_num_steps_taken()
        if max_steps is not None and steps >= block["steps"] + STALL_WINDOW:
            stalled = _slow_block(context.get_time(), block["start"], end_time, steps, max_steps)
            block.update(steps=steps, start=context.get_time(), slow=block["slow"] + 1 if stalled else 0)
            if block["slow"] >= STALL_BLOCKS:
                stop.update(reason=f"stopped at t = {context.get_time():.4g} s: {stalled}")
                return EventStatus.ReachedTermination(diagram, stop["reason"])
        if watch is not None:
            ended = watch(context)
            if ended is not None:
                stop.update(reason=f"stopped at t = {context.get_time():.4g} s: {ended}")
                return EventStatus.ReachedTermination(diagram, stop["reason"])
        # The state is checked every FINITE_CHECK_EVERY steps (a Python walk over its groups costs
        # several microseconds a step); the logs are checked sample by sample after the run.
        if simulator.get_num_steps_taken() % FINITE_CHECK_EVERY:
            return EventStatus.Succeeded()
        where = first_non_finite_state(diagram, context)
        if where is not None:
            stop.update(reason=f"the state is no longer finite at t = {context.get_time():.6g} s: {where}")
            return EventStatus.ReachedTermination(diagram, stop["reason"])
        return EventStatus.Succeeded()

    return monitor


def simulate(
    scenario: Scenario,
    *,
    name: str = "scenario",
    plant: str | None = None,
    duration: float | None = None,
    make_diagram: Callable[[Scenario], RoverArmDiagram] | None = None,
    control: RunControl | None = None,
    max_steps: int | None = None,
    watch: RunWatch | None = None,
) -> SimulationResult:
    """Simulate ``scenario`` and return its logs.

    A monitor checks the state after every step and ends the run at the first non-finite
    entry (named in ``failure_reason``), and at the first step after ``control`` asks to stop
    (``interrupted``); both keep what was logged until then.

    Args:
        scenario: a validated scenario.
        name: the scenario's name, for the summary.
        plant: which plant to drive, ``"kinematic"`` or ``"multibody"`` (see ``PLANTS``);
            the scenario's ``plant`` when None.
        duration: simulated time (s); the scenario's ``simulation_duration`` when None.
        make_diagram: builds the diagram instead of ``PLANTS[plant]`` (for example with a
            Meshcat); it must build a diagram around the plant that ``plant`` names.
        control: a stop flag and progress report (:class:`RunControl`), or None.
        max_steps: stop the run as failed after this many integrator steps (None: no limit), or
            sooner as ``stalled`` once the pace of each of :data:`STALL_BLOCKS` blocks of
            :data:`STALL_WINDOW` steps in a row needs more than :data:`STALL_FACTOR` times the steps
            it has left to reach its end.
        watch: a :class:`RunWatch` that may end the run early (a sweep's hold and no-progress rules),
            its reason the run's ``stop_reason``; None: none.

    Returns:
        A :class:`SimulationResult`. A run that stops early returns too, with ``completed``
        False and the reason in ``stop_reason``. Its main fields:

        - ``times``: sample times (s), shape (N,), one per ``log_period`` from t = 0.
        - ``signals``: logged signal name -> array of shape (N, size), one row per time:
          ``configuration`` q = [x_f, y_f, phi, theta_1..theta_n] (m, rad);
          ``end_effector_position`` [x_e, y_e] (m); ``rear_axle_lateral_speed`` (m/s);
          ``desired_task`` [x_e, y_e, z..]; the controller's ``command`` [v, gamma,
          thetadot_1..n] (m/s, rad, rad/s), ``task``, ``nonholonomic_residual``,
          ``jacobian_determinant``, ``singularity_measure``, ``damping``,
          ``limit_scaling`` [scaling, steering clipped], ``active_phase``; a multibody
          run adds ``rear_axle_forward_speed`` (m/s) and ``chassis_tilt`` (rad).
        - ``completed`` and ``stop_reason``: whether the run reached its end time, and why not.
        - ``success`` and ``failure_reason``: the verdict (completed, targets reached, slip
          within its threshold), and why not.
        - ``final_time``, ``final_task``, ``motion_end_task``, ``phase_end_tasks``: where it ended.
        - ``scenario_name``, ``plant``, ``scenario``, ``tasks``, ``diagram``: what ran.
        - ``wall_time``, ``num_steps``, ``num_derivative_evaluations``, ``real_time_factor``: its cost.

    Raises:
        ScenarioError: run settings that do not validate (fields edited in place are checked again, by
            :func:`~roverarm_drake.scenario.schema.validate_run_settings`: a ``log_period`` or ``max_step_size``
            of 0 or NaN, an unknown integration scheme ...), a run too long for its settings
            (:func:`~roverarm_drake.scenario.schema.check_run_length`), or a duration that is not a finite
            number > 0 (a bool is not one).
        ValueError: ``plant`` is not one of ``PLANTS``, or ``make_diagram`` built the other plant or
            a diagram that does not log every signal.
    """
    plant = scenario.plant if plant is None else plant
    if plant not in PLANTS:
        raise ValueError(f"plant: {plant!r} is not one of {', '.join(PLANTS)}")
    # Settings edited in place are checked as at load time, and the duration like --duration.
    validate_run_settings(scenario)
    check_run_length(scenario, duration, "simulation_duration" if duration is None else "duration")
    built = (make_diagram or PLANTS[plant])(scenario)
    if _plant_kind(built) != plant:
        raise ValueError(f"plant: {plant!r} contradicts make_diagram, which built the {_plant_kind(built)} plant")
    unlogged = [port for port in (*PLANT_OUTPUTS, "desired_task", *CONTROLLER_LOGS) if port not in built.loggers]
    if unlogged:
        raise ValueError(f"make_diagram: the diagram does not log {', '.join(unlogged)}; simulate reads every signal")
    simulator = Simulator(built.diagram)
    ApplySimulatorConfig(scenario.simulator_config, simulator)
    root = simulator.get_mutable_context()
    controller_context = built.controller.GetMyContextFromRoot(root)
    task_port = built.controller.GetOutputPort("task")
    plant_context = built.plant.GetMyContextFromRoot(root)
    position_port = built.plant.GetOutputPort("end_effector_position")

    def read_task_and_position() -> tuple[np.ndarray, np.ndarray]:
        return task_port.Eval(controller_context).copy(), position_port.Eval(plant_context).copy()

    end_time = scenario.simulation_duration if duration is None else duration
    stop = {"reason": None, "interrupted": False}
    watched = None
    if watch is not None:
        next_check = [0.0]

        def watched(context: Context) -> str | None:
            now = context.get_time()
            if now < next_check[0]:
                return None
            next_check[0] = now + watch.period
            return watch(now, task_port.Eval(controller_context), simulator.get_num_steps_taken())

    simulator.set_monitor(_monitor(built.diagram, control, stop, simulator, max_steps, end_time, watched))
    # Error control may shrink the steps without end (a stiff or near-singular loop): below a step
    # a thousand times shorter than one that spends the whole step budget on this run, it throws instead.
    integrator = simulator.get_mutable_integrator()
    minimum_step = end_time / MAX_STEPS / 1000
    if not integrator.get_fixed_step_mode():  # true also for integrators without error estimation
        integrator.set_requested_minimum_step_size(min(minimum_step, scenario.simulator_config.max_step_size))
        integrator.set_throw_on_minimum_step_size_violation(True)

    # Stop at the end of the first motion and at each phase's end to read the task there.
    phase_ends = [phase.start_time for phase in scenario.phases] + [end_time]
    checkpoints = sorted({min(scenario.motion.duration, end_time), *(min(t, end_time) for t in phase_ends)})
    tasks_at: dict[float, tuple[np.ndarray, np.ndarray]] = {}
    failure_reason = None
    start = time.perf_counter()
    if control is not None:
        control.start(root.get_time(), end_time)
    try:
        simulator.Initialize()
        for checkpoint in checkpoints:
            status = simulator.AdvanceTo(checkpoint)
            if status.reason() == SimulatorStatus.ReturnReason.kReachedTerminationCondition:
                break
            tasks_at[checkpoint] = read_task_and_position()
    except (RuntimeError, ArithmeticError, ValueError, np.linalg.LinAlgError) as error:
        # A step that made the state non-finite fails in the first evaluation after it: name the cause.
        where = first_non_finite_state(built.diagram, root)
        cause = f"the state is no longer finite: {where}; then " if where else ""
        message = _one_line(error)
        if "smaller than minimum allowed" in message:
            message = (
                f"error control asked for steps below {minimum_step:.3g} s (the run in 1000 x {MAX_STEPS:.0e} steps): "
                "the loop is too stiff, or too close to a singularity"
            )
        failure_reason = f"stopped at t = {root.get_time():.4g} s: {cause}{message}"
    finally:
        wall_time = time.perf_counter() - start
    failure_reason = failure_reason or stop["reason"]
    if failure_reason is not None:
        log_the_last_state(built, root)
    times, signals = built.logged_signals(root)
    count = len(times)
    final_time = root.get_time()
    try:
        final_task, final_position = read_task_and_position()
    except RuntimeError:
        final_task = signals["task"][-1] if count else np.full(task_port.size(), np.nan)
        final_position = signals["end_effector_position"][-1] if count else np.full(2, np.nan)
    cut = first_non_finite(signals)
    if cut is not None:
        # The logs end at the last finite sample; a task read after that point is dropped.
        index, signal = cut
        reason = f"stopped at t = {times[index]:.4f} s: the logged signal {signal!r} is no longer finite"
        # A stop found in the run (the monitor's non-finite state, an exception) names the cause;
        # logs that went non-finite well before it come first.
        if failure_reason is None:
            failure_reason = reason
        elif times[index] < root.get_time() - 1.5 * scenario.log_period:
            failure_reason = f"{reason}; then {failure_reason}"
        times = times[:index]
        signals = {name: values[:index] for name, values in signals.items()}
        final_time = float(times[-1]) if index else 0.0
        final_task = signals["task"][-1] if index else np.full(task_port.size(), np.nan)
        final_position = signals["end_effector_position"][-1] if index else np.full(2, np.nan)
        tasks_at = {t: read for t, read in tasks_at.items() if t <= final_time and np.all(np.isfinite(read[0]))}

    def at(when: float, part: int) -> np.ndarray | None:
        return tasks_at[when][part] if when in tasks_at else None

    integrator = simulator.get_integrator()
    return SimulationResult(
        scenario_name=name,
        plant=plant,
        scenario=scenario,
        times=times,
        signals=signals,
        tasks=built.controller.law.tasks,
        motion_end_task=at(scenario.motion.duration, 0),
        phase_end_tasks=[at(min(t, end_time), 0) for t in phase_ends],
        final_task=final_task,
        motion_end_position=at(scenario.motion.duration, 1),
        phase_end_positions=[at(min(t, end_time), 1) for t in phase_ends],
        final_position=final_position,
        final_time=final_time,
        completed=failure_reason is None,
        stop_reason=failure_reason,
        wall_time=wall_time,
        num_steps=simulator.get_num_steps_taken(),
        num_derivative_evaluations=integrator.get_num_derivative_evaluations(),
        diagram=built.diagram,
        plan=built.plan if built.plan is not None else make_control_plan(scenario),
        interrupted=bool(stop["interrupted"]),
    )
