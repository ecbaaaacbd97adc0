"""Run a scenario through Drake's Simulator and collect what the loggers saw.

A simulation that fails midway (a singular Jacobian with no damping, a
diverging plant) does not raise: the result keeps every logged sample up to
the failure and says why in ``failure_reason``.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator, SimulatorStatus
from pydrake.systems.framework import Context, Diagram, EventStatus, System

from roverarm_drake.builders import RoverArmDiagram, make_kinematic_diagram
from roverarm_drake.run_control import RunControl
from roverarm_drake.scenario import MAX_STEPS, Scenario
from roverarm_drake.tasks import ExtraTask


@dataclass
class SimulationResult:
    """Logged signals and bookkeeping of one run.

    Attributes:
        scenario_name: the scenario's name (file stem or built-in name).
        plant: ``"kinematic"`` or ``"multibody"``.
        scenario: the scenario that ran.
        times: sample times (s), one per ``log_period`` from t = 0.
        signals: logged signal name -> array of shape (num_samples, size).
        tasks: the extra tasks of the task vector (with phases: of all phases).
        motion_end_task: task vector ``[x_e, y_e, z..]`` at t = ``motion.duration``
            (None if the run failed before).
        phase_end_tasks: task vector at the end of each phase (just before the next one
            starts, or at the last time), None where the run failed before.
        final_task: task vector at the last simulated time.
        final_time: last simulated time (s).
        success: whether the run reached ``simulation_duration``.
        failure_reason: why it stopped early, or None.
        wall_time: seconds spent in ``Initialize`` and ``AdvanceTo`` (measured however the run ended).
        num_steps: integrator steps taken.
        num_derivative_evaluations: derivative evaluations of the integrator.
        diagram: the root Diagram that ran.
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
    final_time: float
    success: bool
    failure_reason: str | None
    wall_time: float
    num_steps: int
    num_derivative_evaluations: int
    diagram: Diagram
    interrupted: bool = False

    @property
    def real_time_factor(self) -> float:
        """Simulated seconds per wall-clock second."""
        return self.final_time / self.wall_time if self.wall_time > 0 else math.inf


def integrator_label(scenario: Scenario, plant: str) -> str:
    """How a run advances time: the integrator of a kinematic run, the plant's step of a multibody one."""
    if plant == "multibody":
        config = scenario.multibody
        return f"discrete MultibodyPlant ({config.discrete_contact_approximation}, step {config.time_step:g} s)"
    config = scenario.simulator_config
    control = (
        f"error control, accuracy {config.accuracy:g}"
        if config.use_error_control
        else f"fixed {config.max_step_size:g} s"
    )
    return f"{config.integration_scheme} ({control})"


def _one_line(text: object) -> str:
    return " ".join(str(text).split())


def _state_owner(system: System, index: int, count: Callable[[System], int]) -> str:
    """Which leaf system holds entry ``index`` of ``system``'s state, counted by ``count``."""
    if isinstance(system, Diagram):
        for child in system.GetSystems():
            size = count(child)
            if index < size:
                return _state_owner(child, index, count)
            index -= size
    return f"entry {index} of {system.get_name()}"


def _first_non_finite_state(diagram: Diagram, context: Context) -> str | None:
    """Where the state of ``context`` first stops being finite (continuous, then discrete), or None."""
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


def _monitor(diagram: Diagram, control: RunControl | None, stop: dict) -> Callable[[Context], EventStatus]:
    """The Simulator monitor: ends the run at the first step after a stop request or a non-finite state.

    The reason goes into ``stop["reason"]``, and ``stop["interrupted"]`` says whether it was a
    stop request (the monitor's return value only ends ``AdvanceTo``).
    """

    def monitor(context: Context) -> EventStatus:
        if control is not None:
            if control.stop_reason is not None:
                stop.update(reason=f"{control.stop_reason} at t = {context.get_time():.4f} s", interrupted=True)
                return EventStatus.ReachedTermination(diagram, control.stop_reason)
            control.report(context.get_time())
        where = _first_non_finite_state(diagram, context)
        if where is not None:
            stop.update(reason=f"the state is no longer finite at t = {context.get_time():.6g} s: {where}")
            return EventStatus.ReachedTermination(diagram, stop["reason"])
        return EventStatus.Succeeded()

    return monitor


def simulate(
    scenario: Scenario,
    *,
    name: str = "scenario",
    plant: str = "kinematic",
    duration: float | None = None,
    make_diagram: Callable[[Scenario], RoverArmDiagram] | None = None,
    control: RunControl | None = None,
) -> SimulationResult:
    """Simulate ``scenario`` and return its logs.

    A monitor checks the state after every step and ends the run at the first non-finite
    entry (named in ``failure_reason``), and at the first step after ``control`` asks to stop
    (``interrupted``); both keep what was logged until then.

    Args:
        scenario: a validated scenario.
        name: the scenario's name, for the summary.
        plant: label of the plant, for the summary.
        duration: simulated time (s); the scenario's ``simulation_duration`` when None.
        make_diagram: builds the diagram; :func:`make_kinematic_diagram` when None.
        control: a stop flag and progress report (:class:`RunControl`), or None.
    """
    built = (make_diagram or make_kinematic_diagram)(scenario)
    simulator = Simulator(built.diagram)
    ApplySimulatorConfig(scenario.simulator_config, simulator)
    root = simulator.get_mutable_context()
    controller_context = built.controller.GetMyContextFromRoot(root)
    task_port = built.controller.GetOutputPort("task")
    end_time = scenario.simulation_duration if duration is None else duration
    stop = {"reason": None, "interrupted": False}
    simulator.set_monitor(_monitor(built.diagram, control, stop))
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
    tasks_at: dict[float, np.ndarray] = {}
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
            tasks_at[checkpoint] = task_port.Eval(controller_context).copy()
    except (RuntimeError, ArithmeticError, ValueError, np.linalg.LinAlgError) as error:
        # A step that made the state non-finite fails in the first evaluation after it: name the cause.
        where = _first_non_finite_state(built.diagram, root)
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
    logs = {signal: logger.FindLog(root) for signal, logger in built.loggers.items()}
    count = min(log.num_samples() for log in logs.values())
    times = next(iter(logs.values())).sample_times()[:count].copy()
    signals = {signal: log.data()[:, :count].T.copy() for signal, log in logs.items()}
    try:
        final_task = task_port.Eval(controller_context).copy()
    except RuntimeError:
        final_task = signals["task"][-1] if count else np.full(task_port.size(), np.nan)
    return SimulationResult(
        scenario_name=name,
        plant=plant,
        scenario=scenario,
        times=times,
        signals=signals,
        tasks=built.controller.law.tasks,
        motion_end_task=tasks_at.get(scenario.motion.duration),
        phase_end_tasks=[tasks_at.get(min(t, end_time)) for t in phase_ends],
        final_task=final_task,
        final_time=root.get_time(),
        success=failure_reason is None,
        failure_reason=failure_reason,
        wall_time=wall_time,
        num_steps=simulator.get_num_steps_taken(),
        num_derivative_evaluations=integrator.get_num_derivative_evaluations(),
        diagram=built.diagram,
        interrupted=bool(stop["interrupted"]),
    )
