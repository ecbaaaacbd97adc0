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
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
from pydrake.systems.framework import Diagram, EventStatus

from roverarm_drake.builders import RoverArmDiagram, make_kinematic_diagram
from roverarm_drake.scenario import Scenario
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
        wall_time: seconds spent in ``AdvanceTo``.
        num_steps: integrator steps taken.
        num_derivative_evaluations: derivative evaluations of the integrator.
        diagram: the root Diagram that ran.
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


def simulate(
    scenario: Scenario,
    *,
    name: str = "scenario",
    plant: str = "kinematic",
    duration: float | None = None,
    make_diagram: Callable[[Scenario], RoverArmDiagram] | None = None,
    max_steps: int | None = None,
) -> SimulationResult:
    """Simulate ``scenario`` and return its logs.

    Args:
        scenario: a validated scenario.
        name: the scenario's name, for the summary.
        plant: label of the plant, for the summary.
        duration: simulated time (s); the scenario's ``simulation_duration`` when None.
        make_diagram: builds the diagram; :func:`make_kinematic_diagram` when None.
        max_steps: stop the run as failed after this many integrator steps (None: no limit).
    """
    built = (make_diagram or make_kinematic_diagram)(scenario)
    simulator = Simulator(built.diagram)
    ApplySimulatorConfig(scenario.simulator_config, simulator)
    if max_steps is not None:

        def monitor(context):
            if simulator.get_num_steps_taken() < max_steps:
                return EventStatus.Succeeded()
            return EventStatus.Failed(None, f"step limit: {max_steps} integrator steps")

        simulator.set_monitor(monitor)
    root = simulator.get_mutable_context()
    controller_context = built.controller.GetMyContextFromRoot(root)
    task_port = built.controller.GetOutputPort("task")
    end_time = scenario.simulation_duration if duration is None else duration

    # Stop at the end of the first motion and at each phase's end to read the task there.
    phase_ends = [phase.start_time for phase in scenario.phases] + [end_time]
    checkpoints = sorted({min(scenario.motion.duration, end_time), *(min(t, end_time) for t in phase_ends)})
    tasks_at: dict[float, np.ndarray] = {}
    failure_reason = None
    wall_time = 0.0
    try:
        simulator.Initialize()
        for checkpoint in checkpoints:
            start = time.perf_counter()
            simulator.AdvanceTo(checkpoint)
            wall_time += time.perf_counter() - start
            tasks_at[checkpoint] = task_port.Eval(controller_context).copy()
            state = root.get_continuous_state_vector().CopyToVector()
            if not np.all(np.isfinite(state)):
                raise FloatingPointError(f"the state is no longer finite at t = {root.get_time():.4f} s")
    except (RuntimeError, FloatingPointError, np.linalg.LinAlgError) as error:
        failure_reason = f"stopped at t = {root.get_time():.4f} s: {_one_line(error)}"

    logs = {signal: logger.FindLog(root) for signal, logger in built.loggers.items()}
    count = min(log.num_samples() for log in logs.values())
    times = next(iter(logs.values())).sample_times()[:count].copy()
    signals = {signal: log.data()[:, :count].T.copy() for signal, log in logs.items()}
    try:
        final_task = task_port.Eval(controller_context).copy()
    except RuntimeError:
        final_task = signals["task"][-1] if count else np.full(task_port.size(), np.nan)
    integrator = simulator.get_integrator()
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
    )
