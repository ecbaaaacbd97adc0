"""The benchmark behind ``roverarm-drake bench``: measuring, nothing else.

Every figure is the median of repeated runs with their min and max, and all
figures of one :func:`run_benchmark` come from the same process, so their
ratios hold on a noisy machine. Port and derivative evaluations are timed on
a live context whose input or state changes through the proper API before
each call (cycling between two values), so the cache is invalidated and a
cache hit is never what is timed; the cached evaluation is measured too, to
show the difference. Reporting (table, targets, plot, JSON) is in
:mod:`roverarm_drake.apps.bench_report`.
"""

from __future__ import annotations

import importlib.metadata
import math
import os
import platform
import sys
import time
from collections import Counter
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from contextlib import closing
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np
from distributed import Client
from pydrake.solvers import MathematicalProgram, Solve
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import TrajectorySource
from pydrake.trajectories import Trajectory

from roverarm_drake.apps.bench_floor import measure_floor
from roverarm_drake.apps.plain_loop import PlainClosedLoop, solve_with_scipy
from roverarm_drake.apps.study.child import RunProcess, retire_run_process
from roverarm_drake.apps.study.engine import (
    THREADS_PER_WORKER,
    Recycling,
    batch_size,
    batches,
    completed_rows,
    dask_client,
    default_workers,
    map_runs,
    run_on_worker,
    run_process_memory,
    worker_rss,
)
from roverarm_drake.apps.study.runner import TIMING_FIELDS
from roverarm_drake.apps.study.spec import SweepSpec, parse_spec
from roverarm_drake.apps.timing import Candidate, Figure, time_call, time_candidates
from roverarm_drake.control.law import ConfigurationControlLaw, ControlWeights, RateSolution
from roverarm_drake.control.qp import solve_limited_rates
from roverarm_drake.model.kinematics import RoverArmGeometry
from roverarm_drake.model.multibody_arm import installed_packages
from roverarm_drake.model.tasks import ElbowAngle, RoverHeading
from roverarm_drake.multibody.diagram import sampled_commands
from roverarm_drake.multibody.plant import make_multibody_plant
from roverarm_drake.run.builders import RoverArmDiagram, make_controller, make_kinematic_diagram
from roverarm_drake.run.plan import build_robot, make_control_plan
from roverarm_drake.run.results import summarize
from roverarm_drake.run.simulation import integrator_label, simulate
from roverarm_drake.scenario.schema import Scenario, ScenarioError, load_scenario, parse_scenario
from roverarm_drake.systems.configuration_controller import ConfigurationController
from roverarm_drake.systems.obstacle_distances import ENTRIES_PER_OBSTACLE

#: Arm sizes of the controller-step figures.
LINK_COUNTS = (2, 3, 5, 7, 10, 20)
#: The kinematic paper scenarios run to their 3 s.
PAPER_SCENARIOS = ("paper", "paper_euler")
#: Time of the closed-loop derivative evaluation (s): inside the paper's motion.
DERIVATIVE_TIME = 0.5
#: The derivative of the diagram and of the plain function must agree to this.
DERIVATIVE_TOLERANCE = 1e-12
#: Rate bounds of the bounded QP are this many times the solution's largest rate, plus 1: never active.
QP_BOUND_FACTOR = 10.0
#: Links of the long arm of the whole-run figures (r = n), and its simulated time (s).
LONG_ARM_LINKS = 20
LONG_ARM_DURATION = 2.0
#: The solve_ivp yardstick and the diagram must end in the same state to this (m, rad).
YARDSTICK_TOLERANCE = 1e-6
#: Logged states at which the isolated derivative evaluation is timed, spread over the run.
ISOLATED_STATES = 16
#: The scenario of the solver-cost figures (the paper's motion under a speed, a steering and joint rate limits).
SOLVER_COST_SCENARIO = "limits_qp"
#: The controller's prepared QP and the plain form must give the same rates to this (rad/s, m/s): the plain
#: form's interior-point solver stops this close to an active bound at most.
QP_FORMS_TOLERANCE = 1e-3


@dataclass(frozen=True)
class BenchSettings:
    """How long and how often to measure.

    Attributes:
        link_counts: arm sizes n of the controller-step figures.
        repeats: repeats of each per-call figure.
        batch_seconds: length of one repeat of a per-call figure (s).
        simulation_repeats: runs of each kinematic paper scenario, and of each whole run against solve_ivp.
        multibody_repeats: runs of the multibody paper scenario.
        sweep_count: random reaching tasks of the sweep's throughput figures.
        sweep_duration: simulated time of each (s).
        sweep_block: runs of one block: one process, 1 Dask worker and ``workers`` take turns on blocks.
        sweep_seed: seed of the reaching tasks.
        workers: Dask worker processes of the parallel sweep.
        sweep_memory_runs: runs per worker between the two RSS readings of the memory figure.
        sweep_memory_duration: simulated time of each of those runs (s): short, the diagram is built each run.
        sweep_memory_budget_mb: the run processes' memory budget during those runs (MB): past it, one is replaced.
        quick: the few-repeats, tiny-sweep setting of the test.
    """

    link_counts: tuple[int, ...] = LINK_COUNTS
    repeats: int = 11
    batch_seconds: float = 0.015
    simulation_repeats: int = 4
    multibody_repeats: int = 3
    sweep_count: int = 400
    sweep_duration: float = 1.0
    sweep_block: int = 200
    sweep_seed: int = 0
    workers: int = field(default_factory=default_workers)
    sweep_memory_runs: int = 500
    sweep_memory_duration: float = 0.1
    sweep_memory_budget_mb: float = 800.0
    quick: bool = False

    @classmethod
    def quick_settings(cls) -> BenchSettings:
        """Few repeats and a tiny sweep: for the test, not for numbers."""
        return cls(
            repeats=3,
            batch_seconds=0.002,
            simulation_repeats=1,
            multibody_repeats=1,
            sweep_count=4,
            sweep_duration=0.5,
            sweep_memory_runs=5,
            quick=True,
        )


def machine_info() -> dict[str, object]:
    """CPU count and model, platform, Python, Drake and numpy versions, the measured package's path."""
    model = platform.processor() or "unknown"
    cpuinfo = Path("/proc/cpuinfo")
    if cpuinfo.exists():
        names = [
            line.split(":", 1)[1].strip() for line in cpuinfo.read_text().splitlines() if line.startswith("model name")
        ]
        model = names[0] if names else model
    return {
        "cpu_count": os.cpu_count(),
        "cpu_model": model,
        "platform": platform.platform(),
        "python": sys.version.split()[0],
        "drake": importlib.metadata.version("drake"),
        "numpy": np.__version__,
        "package": str(Path(__file__).resolve().parents[1]),
        "date_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
    }


@dataclass(frozen=True)
class ControllerCase:
    """A square controller for n links and two inputs to alternate between.

    Attributes:
        law: the control law (tasks: heading and elbow angles 2..n).
        weights: ``W_v = 0``, ``W_t = I``, ``K = diag(0, 1, ..)``.
        configurations: two non-singular configurations.
        desired_task: ``X_d``, size n + 2.
        desired_task_rate: ``Xdot_d``, size n + 2.
    """

    law: ConfigurationControlLaw
    weights: ControlWeights
    configurations: tuple[np.ndarray, np.ndarray]
    desired_task: np.ndarray
    desired_task_rate: np.ndarray

    def make_controller(self) -> ConfigurationController:
        """The ConfigurationController of this case."""
        return ConfigurationController(self.law.robot, self.law.tasks, self.weights)


def controller_case(num_links: int) -> ControllerCase:
    """The controller step for ``num_links`` links with a square ``J``, far from singularities.

    The arm (20 cm rover, 10 cm links) points forward in a zigzag, so the tip's
    vehicle-frame x (``det J`` up to scale) stays well away from zero.
    """
    n = num_links
    geometry = RoverArmGeometry(0.2, (0.1,) * n)
    law = ConfigurationControlLaw(geometry, [RoverHeading()] + [ElbowAngle(k) for k in range(2, n + 1)])
    weights = ControlWeights(np.zeros(n + 3), np.ones(n + 3), np.array([0.0, 1.0, 1.0, *([1.0] * n)]))
    zigzag = 0.4 * (-1.0) ** np.arange(n)
    first = np.array([0.3, 0.15, 0.1, *zigzag])
    second = first + 1e-3 * np.arange(1, n + 4)
    desired_task = law.task_vector(first) + 0.01
    desired_task_rate = np.linspace(0.05, 0.15, n + 2)
    return ControllerCase(law, weights, (first, second), desired_task, desired_task_rate)


def _qp_step(case: ControllerCase, q: np.ndarray, bounds: np.ndarray | None) -> tuple[np.ndarray, str]:
    """The step as the QP a user would otherwise write: a fresh MathematicalProgram, Drake's default solver.

    ``min |J qdot - rhs|^2_{W_t}`` (``J`` square and non-singular: no regularisation
    needed), with ``|qdot_i| <= bounds_i`` as a bounding box when ``bounds`` is given.
    """
    system = case.law.active_system(q, case.desired_task, case.desired_task_rate, case.weights)
    program = MathematicalProgram()
    rates = program.NewContinuousVariables(system.jacobian.shape[1], "qdot")
    scale = np.sqrt(system.task_weights)
    program.Add2NormSquaredCost(scale[:, np.newaxis] * system.jacobian, scale * system.rhs, rates)
    if bounds is not None:
        program.AddBoundingBoxConstraint(-bounds, bounds, rates)
    result = Solve(program)
    if not result.is_success():
        raise RuntimeError(f"the benchmark QP failed: {result.get_solution_result()}")
    return result.GetSolution(rates), result.get_solver_id().name()


def measure_controller_step(num_links: int, settings: BenchSettings) -> dict[str, object]:
    """Pure solve, command-port evaluation and both QPs of one step, for ``num_links`` links (us per call).

    Raises:
        RuntimeError: the port does not change with its input (a cache hit would be timed),
            or a QP disagrees with eq. 25.
    """
    case = controller_case(num_links)
    law, weights = case.law, case.weights
    pure = [law.solve(q, case.desired_task, case.desired_task_rate, weights) for q in case.configurations]
    if min(s.singularity_measure for s in pure) < 1e-3:
        raise RuntimeError(f"the n = {num_links} benchmark configuration is too close to a singularity")

    controller = case.make_controller()
    context = controller.CreateDefaultContext()
    fixed = controller.GetInputPort("configuration").FixValue(context, case.configurations[0])
    controller.GetInputPort("desired_task").FixValue(context, case.desired_task)
    controller.GetInputPort("desired_task_rate").FixValue(context, case.desired_task_rate)
    command = controller.GetOutputPort("command")

    def set_configuration(q: np.ndarray) -> None:
        # GetMutableData notifies the dependents of the input: the cached solve is invalidated.
        fixed.GetMutableData().get_mutable_value().SetFromVector(q)

    def evaluate_port(q: np.ndarray) -> None:
        set_configuration(q)
        command.Eval(context)

    commands = []
    for q in case.configurations:
        evaluate_port(q)
        commands.append(command.Eval(context).copy())
    if np.array_equal(commands[0], commands[1]):
        raise RuntimeError("the command port did not change with its input: the timing would be a cache hit")

    bounds = QP_BOUND_FACTOR * np.max(np.abs([s.configuration_rate for s in pure]), axis=0) + 1.0
    solvers, qp_errors = {}, {}
    for label, box in (("qp_unconstrained", None), ("qp_bounded", bounds)):
        solutions = [_qp_step(case, q, box) for q in case.configurations]
        solvers[label] = solutions[0][1]
        qp_errors[label] = max(
            float(np.max(np.abs(rates - s.configuration_rate))) for (rates, _), s in zip(solutions, pure, strict=True)
        )
    if max(qp_errors.values()) > 1e-6:
        raise RuntimeError(f"the QP does not reproduce eq. 25 for n = {num_links}: {qp_errors}")

    configurations = case.configurations
    figures = time_candidates(
        {
            "pure_solve": Candidate(
                lambda q: law.solve(q, case.desired_task, case.desired_task_rate, weights), configurations
            ),
            "port_evaluation": Candidate(evaluate_port, configurations),
            "input_update_only": Candidate(set_configuration, configurations),
            "port_evaluation_cached": Candidate(lambda _: command.Eval(context), configurations[:1]),
            "qp_unconstrained": Candidate(lambda q: _qp_step(case, q, None), configurations),
            "qp_bounded": Candidate(lambda q: _qp_step(case, q, bounds), configurations),
        },
        repeats=settings.repeats,
        batch_seconds=settings.batch_seconds,
    )
    return {
        "num_links": num_links,
        "figures": figures,
        "qp_solvers": solvers,
        "qp_max_abs_rate_difference": qp_errors,
        "singularity_measure": min(s.singularity_measure for s in pure),
    }


def _controller_inputs(scenario: Scenario, count: int) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """``(q, X_d, Xdot_d)`` at ``count`` logged samples of the scenario's run, spread over it: the
    controller's inputs there."""
    run = simulate(scenario, name=SOLVER_COST_SCENARIO)
    if not run.success:
        raise RuntimeError(f"the {SOLVER_COST_SCENARIO} run failed: {run.failure_reason}")
    built = make_kinematic_diagram(scenario)
    context = built.diagram.CreateDefaultContext()
    controller = built.controller
    own = controller.GetMyContextFromRoot(context)
    inputs = []
    for k in np.linspace(0, len(run.times) - 1, count).astype(int):
        context.SetTime(float(run.times[k]))
        context.SetContinuousState(run.signals["configuration"][k])
        inputs.append(tuple(controller.GetInputPort(name).Eval(own).copy() for name in CONTROLLER_INPUTS))
    return inputs


#: The controller's input ports, in the order of :func:`_controller_inputs`.
CONTROLLER_INPUTS = ("configuration", "desired_task", "desired_task_rate")


def _command_port(scenario: Scenario, inputs: list[tuple[np.ndarray, ...]]):
    """The scenario's controller alone, its inputs fixed: ``(evaluate, controller, context)``, where
    ``evaluate(k)`` sets the inputs to ``inputs[k]`` (which invalidates the cache) and evaluates the command."""
    controller = make_kinematic_diagram(scenario).controller
    context = controller.CreateDefaultContext()
    fixed = [
        controller.GetInputPort(name).FixValue(context, value)
        for name, value in zip(CONTROLLER_INPUTS, inputs[0], strict=True)
    ]
    command = controller.GetOutputPort("command")

    def evaluate(k: int) -> np.ndarray:
        for port_value, value in zip(fixed, inputs[k], strict=True):
            port_value.GetMutableData().get_mutable_value().SetFromVector(value)
        return command.Eval(context)

    return evaluate, controller, context


def measure_solver_cost(settings: BenchSettings) -> dict[str, object]:
    """A ``qp`` evaluation of the controller against a ``dls`` one on the same states, with and without a
    steering limit.

    The states are :data:`ISOLATED_STATES` logged samples of the qp run of :data:`SOLVER_COST_SCENARIO`
    (with the desired task and rate the source gives there). For its limits, and for the same limits
    without ``max_steering_angle``: the command port of a controller alone (its inputs changed to the
    next state, then ``Eval``; the driving direction at its default, forward) with ``solver: dls`` and
    with ``solver: qp`` (the prepared QP), and the plain form of the QP
    (:func:`~roverarm_drake.control.qp.solve_limited_rates`, a ``MathematicalProgram`` per solve) as a
    function call on the same states; the six timed interleaved.

    Raises:
        RuntimeError: the controller's QP and the plain form differ by more than :data:`QP_FORMS_TOLERANCE`.
    """
    scenario = load_scenario(SOLVER_COST_SCENARIO)
    inputs = _controller_inputs(scenario, ISOLATED_STATES)
    states = list(range(len(inputs)))
    candidates, differences = {}, {}
    for case, limits in (
        ("steering_limit", scenario.limits),
        ("no_steering_limit", replace(scenario.limits, max_steering_angle=None)),
    ):
        limited = replace(scenario, limits=limits)
        for solver in ("dls", "qp"):
            evaluate, controller, context = _command_port(
                replace(limited, controller=replace(limited.controller, solver=solver)), inputs
            )
            candidates[f"{solver}_{case}"] = Candidate(evaluate, states)
        # The qp controller's (the last made): its law, weights and limits, and its solved rates.
        law, weights = controller.law, controller.weights(context)
        fast = controller.GetOutputPort("configuration_rate")

        def plain(k: int, law=law, weights=weights, limits=controller.limits, robustness=controller.robustness):
            return solve_limited_rates(law, *inputs[k], weights, limits, 1, robustness)[0]

        candidates[f"qp_plain_{case}"] = Candidate(plain, states)
        difference = 0.0
        for k in states:
            evaluate(k)
            rates = fast.Eval(context)
            difference = max(difference, float(np.max(np.abs(rates - plain(k).configuration_rate))))
        if difference > QP_FORMS_TOLERANCE:
            raise RuntimeError(f"the controller's QP and the plain form differ by {difference:.3g} ({case})")
        differences[case] = difference
    figures = time_candidates(candidates, repeats=settings.repeats, batch_seconds=settings.batch_seconds)
    return {
        "scenario": SOLVER_COST_SCENARIO,
        "states": len(inputs),
        "figures": figures,
        "qp_max_abs_rate_difference_to_plain": differences,
    }


def measure_closed_loop(settings: BenchSettings) -> dict[str, object]:
    """One closed-loop derivative evaluation of the kinematic paper diagram against the plain numpy function.

    The diagram's figure is ``SetContinuousState`` (alternating between two
    states, which invalidates every cache downstream) then ``EvalTimeDerivatives``
    on the root context at t = :data:`DERIVATIVE_TIME`, with the other state at its default.

    Raises:
        RuntimeError: the two disagree by more than :data:`DERIVATIVE_TOLERANCE`.
    """
    scenario = load_scenario("paper")
    diagram = make_kinematic_diagram(scenario).diagram
    context = diagram.CreateDefaultContext()
    context.SetTime(DERIVATIVE_TIME)
    plain = PlainClosedLoop(scenario)
    first = np.asarray(scenario.initial_configuration, float)
    states = (first, first + np.array([0.01, -0.02, 0.05, 0.03, -0.04]))

    def evaluate_diagram(x: np.ndarray) -> object:
        context.SetContinuousState(x)
        return diagram.EvalTimeDerivatives(context)

    difference = 0.0
    derivatives = []
    for x in states:
        derivative = evaluate_diagram(x).CopyToVector()
        derivatives.append(derivative)
        difference = max(difference, float(np.max(np.abs(derivative - plain.time_derivatives(DERIVATIVE_TIME, x)))))
    if difference > DERIVATIVE_TOLERANCE or np.array_equal(*derivatives):
        raise RuntimeError(f"diagram and plain derivatives differ by {difference:.3g} (or do not change with x)")

    figures = time_candidates(
        {
            "diagram": Candidate(evaluate_diagram, states),
            "plain": Candidate(lambda x: plain.time_derivatives(DERIVATIVE_TIME, x), states),
            "state_update_only": Candidate(context.SetContinuousState, states),
            "diagram_cached": Candidate(lambda _: diagram.EvalTimeDerivatives(context), states[:1]),
        },
        repeats=settings.repeats,
        batch_seconds=settings.batch_seconds,
    )
    return {"time": DERIVATIVE_TIME, "figures": figures, "max_abs_difference": difference}


def _simulation_figures(
    name: str, repeats: int, plant: str = "kinematic", make_diagram: Callable[[Scenario], RoverArmDiagram] | None = None
) -> dict[str, object]:
    """Wall time (of ``AdvanceTo``), real-time factor, steps and derivative evaluations of full runs."""
    scenario = load_scenario(name)
    results = [simulate(scenario, name=name, plant=plant, make_diagram=make_diagram) for _ in range(repeats)]
    return _run_figures(name, scenario, plant, results)


def _run_figures(name: str, scenario: Scenario, plant: str, results: list) -> dict[str, object]:
    """The figures of :func:`_simulation_figures` from runs already made."""
    last = results[-1]
    return {
        "scenario": name,
        "plant": plant,
        "integrator": integrator_label(scenario, plant),
        "success": all(r.success for r in results),
        "failure_reason": last.failure_reason,
        "simulated_time": last.final_time,
        "wall_time": Figure.from_samples([r.wall_time for r in results], "s"),
        "real_time_factor": Figure.from_samples([r.real_time_factor for r in results], "x"),
        "num_steps": last.num_steps,
        "num_derivative_evaluations": last.num_derivative_evaluations,
        "summary_multibody": summarize(last).get("multibody"),
    }


def measure_paper_simulations(settings: BenchSettings) -> list[dict[str, object]]:
    """The kinematic paper scenario to 3 s, with RK3 at 1e-6 and with the paper's Euler at 0.01 s."""
    return [_simulation_figures(name, settings.simulation_repeats) for name in PAPER_SCENARIOS]


#: The arm of a model file the bench sets against the paper's planar arm (needs the robots extra).
MODEL_ARM_SCENARIO = "tiago_reach"
#: Its simulated time in the quick setting (s): the per-second figure of a shortened run.
QUICK_MODEL_ARM_DURATION = 0.5


def _controller_evaluation(scenario: Scenario) -> Candidate:
    """The command-port evaluation of a scenario's planned controller (Jacobian, solve, limits), at its start
    and at a start 1e-3 away in every coordinate, alternating (each input change invalidates the cache)."""
    plan = make_control_plan(scenario)
    controller = make_controller(scenario, plan)
    context = controller.CreateDefaultContext()
    first = np.asarray(scenario.initial_configuration, float)
    configurations = (first, first + 1e-3)
    desired = controller.law.task_vector(first) + 0.01
    fixed = controller.GetInputPort("configuration").FixValue(context, first)
    controller.GetInputPort("desired_task").FixValue(context, desired)
    controller.GetInputPort("desired_task_rate").FixValue(context, np.full(len(desired), 0.05))
    command = controller.GetOutputPort("command")
    commands = []
    for q in configurations:
        fixed.GetMutableData().get_mutable_value().SetFromVector(q)
        commands.append(command.Eval(context).copy())
    if np.array_equal(*commands):
        raise RuntimeError("the command port did not change with its input: the timing would be a cache hit")

    def evaluate(q: np.ndarray) -> None:
        fixed.GetMutableData().get_mutable_value().SetFromVector(q)
        command.Eval(context)

    return Candidate(evaluate, configurations)


def measure_model_arm(settings: BenchSettings) -> dict[str, object]:
    """TIAGo (:data:`MODEL_ARM_SCENARIO`) against the paper's planar arm, in the same run: one controller
    evaluation (the command port: the Jacobian from the arm's ``MultibodyPlant``, eq. 25, the limits) against the
    paper's, timed interleaved, and the whole run's wall time per simulated second (``simulate``, logging
    included) against the paper run's, run by run in turns. ``skipped`` says why when the model's package is
    not installed."""
    paper, name = load_scenario("paper"), MODEL_ARM_SCENARIO
    try:
        model_arm = load_scenario(name)
        build_robot(model_arm)
    except ScenarioError as error:
        return {"scenario": name, "skipped": str(error)}
    figures = time_candidates(
        {"paper": _controller_evaluation(paper), "model_arm": _controller_evaluation(model_arm)},
        repeats=settings.repeats,
        batch_seconds=settings.batch_seconds,
    )
    duration = QUICK_MODEL_ARM_DURATION if settings.quick else None
    paper_runs, model_arm_runs = [], []
    for _ in range(settings.simulation_repeats):
        paper_runs.append(simulate(paper, name="paper"))
        model_arm_runs.append(simulate(model_arm, name=name, duration=duration))
    last = model_arm_runs[-1]
    return {
        "scenario": name,
        "num_joints": model_arm.geometry.num_links,
        "tip_task": model_arm.model_arm.tip_task,
        "solver": model_arm.controller.solver,
        "controller_evaluation": figures,
        "paper_run_per_simulated_second": Figure.from_samples([r.wall_time / r.final_time for r in paper_runs], "s/s"),
        "model_arm_run_per_simulated_second": Figure.from_samples(
            [r.wall_time / r.final_time for r in model_arm_runs], "s/s"
        ),
        "model_arm_simulated_time": last.final_time,
        "model_arm_steps": last.num_steps,
        "model_arm_derivative_evaluations": last.num_derivative_evaluations,
        "paper_derivative_evaluations_per_second": paper_runs[-1].num_derivative_evaluations
        / paper_runs[-1].final_time,
        "model_arm_success": bool(last.success) if duration is None else None,
    }


#: The scenario of the obstacle figures: a post on the straight path of the tip, its distance rows active.
OBSTACLE_SCENARIO = "obstacle_course"


def _obstacle_states(scenario: Scenario) -> tuple[float, list[np.ndarray]]:
    """The time of the logged sample of the scenario's run nearest an obstacle, and the configurations there
    and at the next sample (the distance rows active at both)."""
    run = simulate(scenario, name=OBSTACLE_SCENARIO)
    if not run.success:
        raise RuntimeError(f"the {OBSTACLE_SCENARIO} run failed: {run.failure_reason}")
    nearest = np.min(np.asarray(run.signals["obstacle_distances"], float)[:, ::ENTRIES_PER_OBSTACLE], axis=1)
    k = min(int(np.argmin(nearest)), len(run.times) - 2)
    return float(run.times[k]), [np.asarray(run.signals["configuration"][j], float) for j in (k, k + 1)]


def _diagram_port(scenario: Scenario, time: float, system: str, port: str, states: list[np.ndarray]) -> Candidate:
    """The kinematic diagram's ``port`` of its subsystem ``system`` evaluated at the time ``time`` and each of
    ``states`` in turn (setting the plant's state invalidates everything that depends on ``q``)."""
    built = make_kinematic_diagram(scenario)
    context = built.diagram.CreateDefaultContext()
    context.SetTime(time)
    subsystem = built.diagram.GetSubsystemByName(system)
    own = subsystem.GetMyContextFromRoot(context)
    output = subsystem.GetOutputPort(port)

    def evaluate(q: np.ndarray, built: RoverArmDiagram = built) -> object:
        # ``built`` held by the function: the diagram outlives the context that is timed.
        context.SetContinuousState(q)
        return output.Eval(own)

    return Candidate(evaluate, states)


def measure_obstacles(settings: BenchSettings) -> dict[str, object]:
    """The cost of the obstacle path in :data:`OBSTACLE_SCENARIO`, in the same run, at the logged sample
    nearest the post and the next one (its distance rows active): the kinematic diagram's command evaluation
    with the obstacles (the plant's output, the SceneGraph's poses and signed-distance query, the rows of
    :class:`~roverarm_drake.systems.obstacle_distances.ObstacleDistances`, the solve with the rows), the
    ``distance_rows`` output alone (query and rows), and the same scenario's command evaluation without
    obstacles, on the same states, timed interleaved.

    Raises:
        RuntimeError: no distance row is active at the states (the figure would not measure the rows).
    """
    scenario = load_scenario(OBSTACLE_SCENARIO)
    time, states = _obstacle_states(scenario)
    controller = "configuration_controller"
    candidates = {
        "with_obstacles": _diagram_port(scenario, time, controller, "command", states),
        "distance_rows": _diagram_port(scenario, time, "obstacle_distances", "distance_rows", states),
        "without_obstacles": _diagram_port(replace(scenario, obstacles=[]), time, controller, "command", states),
    }
    rows = [candidates["distance_rows"].function(q) for q in states]
    settings_of = make_control_plan(scenario).avoidance
    if not all(np.any(settings_of.weight(found.distances)) for found in rows):
        raise RuntimeError(f"no distance row is active at the {OBSTACLE_SCENARIO} states of the bench")
    figures = time_candidates(candidates, repeats=settings.repeats, batch_seconds=settings.batch_seconds)
    return {
        "scenario": OBSTACLE_SCENARIO,
        "time": time,
        "rows": [len(found.distances) for found in rows],
        "figures": figures,
    }


#: The multibody plant block alone runs under this fixed command ``[v, gamma or omega]`` (arm at rest) ...
PLANT_BLOCK_COMMAND = (0.05, 0.1)
#: ... for this long (s).
PLANT_BLOCK_DURATION = 1.0
#: The controller's sample period of the 1 kHz multibody figure (s).
FAST_CONTROLLER_PERIOD = 1e-3
#: The differential-drive multibody scenario of the bench.
DIFF_DRIVE_MULTIBODY = "diff_drive_multibody"
#: The arm of a model file on a multibody rover: the Panda (example-robot-data) on the differential drive.
MODEL_ARM_MULTIBODY = "panda_on_diff_drive_multibody"
#: The model package it needs, and why its figures are missing without it.
MODEL_ARM_PACKAGE = "example-robot-data"
MODEL_ARM_SKIPPED = f"not measured: needs {MODEL_ARM_PACKAGE} (pip install '.[robots]')"


def plant_block_simulator(scenario: Scenario, command: Sequence[float] | Trajectory = PLANT_BLOCK_COMMAND) -> Simulator:
    """The multibody plant block alone (MultibodyPlant, servo loop, measurement), not yet initialized.

    ``command`` is either the fixed ``[v, gamma or omega]`` on the block's input (arm at rest), or
    a trajectory of whole commands that a C++ ``TrajectorySource`` plays
    (:func:`~roverarm_drake.multibody.diagram.sampled_commands`: the run's own motion).
    """
    block = make_multibody_plant(scenario).diagram
    if isinstance(command, Trajectory):
        builder = DiagramBuilder()
        builder.AddSystem(block)
        source = builder.AddSystem(TrajectorySource(command))
        builder.Connect(source.get_output_port(), block.GetInputPort("command"))
        return Simulator(builder.Build())
    context = block.CreateDefaultContext()
    port = block.GetInputPort("command")
    port.FixValue(context, [*command, *([0.0] * (port.size() - len(command)))])
    return Simulator(block, context)


def plant_block_step_time(
    scenario: Scenario,
    duration: float = PLANT_BLOCK_DURATION,
    command: Sequence[float] | Trajectory = PLANT_BLOCK_COMMAND,
) -> float:
    """Wall seconds per plant step of the multibody plant block alone (:func:`plant_block_simulator`).

    By default under :data:`PLANT_BLOCK_COMMAND`; ``command`` may be a trajectory of whole commands
    (the run's own). ``Initialize`` and ``AdvanceTo(duration)`` are timed, as
    :func:`~roverarm_drake.simulate` times a run.
    """
    simulator = plant_block_simulator(scenario, command)
    start = time.perf_counter()
    simulator.Initialize()
    simulator.AdvanceTo(duration)
    return (time.perf_counter() - start) / simulator.get_num_steps_taken()


def long_arm_scenario(num_links: int = LONG_ARM_LINKS) -> Scenario:
    """A square task set on a long arm: the rover heading and every elbow angle (``r = n``).

    The arm of :func:`controller_case` (20 cm rover, 10 cm links in a forward zigzag) moves
    its tip 10 cm forward and 10 cm left, turns the rover by 0.2 rad and opens every elbow by
    0.1 rad in 1 s, then holds; RK3 at 1e-6 with the paper's logging, gains and weights.
    """
    n = num_links
    case = controller_case(n)
    start = case.configurations[0]
    task = case.law.task_vector(start)
    target = task + np.array([0.1, 0.1, 0.2, *([0.1] * (n - 1))])
    numbers = lambda values: "[" + ", ".join(f"{float(v)!r}" for v in values) + "]"  # noqa: E731
    elbows = ", ".join(f"!ElbowAngle {{joint: {k}}}" for k in range(2, n + 1))
    return parse_scenario(
        f"""robot: {{rover_length: 0.2, link_lengths: {numbers([0.1] * n)}}}
initial_configuration: {numbers(start)}
extra_tasks: [!RoverHeading {{}}, {elbows}]
motion: {{duration: 1.0, end_effector_target: {numbers(target[:2])}, extra_task_target: {numbers(target[2:])}}}
weights:
  rover_rates: [0.0, 0.0, 0.0]
  arm_rates: {numbers([0.0] * n)}
  nonholonomic: 1.0
  end_effector: [1.0, 1.0]
  extra_tasks: {numbers([1.0] * n)}
feedback_gains: {numbers([0.0, 0.1, 0.1, *([0.0] * n)])}
simulator_config: {{integration_scheme: runge_kutta3, max_step_size: 0.01, accuracy: 1.0e-6, use_error_control: true}}
simulation_duration: {LONG_ARM_DURATION!r}
log_period: 0.01
"""
    )


#: What the logging figures log: every signal, the configuration alone, nothing.
LOGGING_CASES = {"all": None, "configuration": ("configuration",), "none": ()}


def advance_time(scenario: Scenario, logged_ports: tuple[str, ...] | None = None) -> tuple[float, int]:
    """Wall seconds of ``Initialize`` and ``AdvanceTo`` (to ``tau``, then to the end) of the kinematic
    diagram that logs ``logged_ports`` (all when None), without ``simulate``'s monitor and results;
    and its integrator steps (a step ends at every log sample)."""
    built = make_kinematic_diagram(scenario, logged_ports=logged_ports)
    simulator = Simulator(built.diagram)
    ApplySimulatorConfig(scenario.simulator_config, simulator)
    start = time.perf_counter()
    simulator.Initialize()
    simulator.AdvanceTo(min(scenario.motion.duration, scenario.simulation_duration))
    simulator.AdvanceTo(scenario.simulation_duration)
    return time.perf_counter() - start, simulator.get_num_steps_taken()


def measure_whole_run(name: str, scenario: Scenario, settings: BenchSettings) -> dict[str, object]:
    """A whole kinematic run against ``scipy.integrate.solve_ivp`` on the plain function, and its
    derivative evaluations against isolated ones.

    Interleaved, repeat by repeat: :func:`~roverarm_drake.run.simulation.simulate` of ``scenario``
    (its ``wall_time``: ``Initialize`` and ``AdvanceTo`` with the scenario's logging) and
    :func:`~roverarm_drake.apps.plain_loop.solve_with_scipy` (RK23 at the same tolerance, the same
    log times, the motion split at ``tau``), and :func:`advance_time` of the diagram with all its
    logs, with the configuration's alone and with none (what logging costs). Then ``SetTime``,
    ``SetContinuousState`` and ``EvalTimeDerivatives`` on the root context of a fresh diagram, cycling through
    :data:`ISOLATED_STATES` logged states of the run, so that no evaluation finds a cached value, interleaved
    with the plain function at the same states; and the framework's floor at those states
    (:func:`~roverarm_drake.apps.bench_floor.measure_floor`).

    Raises:
        RuntimeError: the run failed, or the two final states differ by more than
            :data:`YARDSTICK_TOLERANCE`.
    """
    runs, yardstick = [], []
    logged: dict[str, list[float]] = {case: [] for case in LOGGING_CASES}
    logged_steps: dict[str, int] = {}
    for _ in range(settings.simulation_repeats):
        runs.append(simulate(scenario, name=name))
        seconds, (times, states, evaluations) = time_call(lambda: solve_with_scipy(scenario))
        yardstick.append(seconds)
        for case, ports in LOGGING_CASES.items():
            seconds, logged_steps[case] = advance_time(scenario, ports)
            logged[case].append(seconds)
    last = runs[-1]
    if not last.success:
        raise RuntimeError(f"the {name} run failed: {last.failure_reason}")
    difference = float(np.max(np.abs(states[-1] - last.signals["configuration"][-1])))
    if difference > YARDSTICK_TOLERANCE or not np.array_equal(times, last.times):
        raise RuntimeError(f"solve_ivp and the {name} diagram end {difference:.3g} apart (or log other times)")

    built = make_kinematic_diagram(scenario)
    diagram = built.diagram
    context = diagram.CreateDefaultContext()
    picks = np.linspace(0, len(last.times) - 1, ISOLATED_STATES).astype(int)
    samples = [(float(last.times[k]), last.signals["configuration"][k]) for k in picks]
    plain = PlainClosedLoop(scenario)

    def evaluate(sample: tuple[float, np.ndarray]) -> object:
        context.SetTime(sample[0])
        context.SetContinuousState(sample[1])
        return diagram.EvalTimeDerivatives(context)

    jacobians = [built.controller.law.jacobian(state) for _, state in samples]

    def diagnostics_math(jacobian: np.ndarray) -> float:
        # What the logged diagnostics compute beyond the solve: the smallest singular value and det J.
        solution = RateSolution(np.zeros(jacobian.shape[1]), jacobian)
        return solution.singularity_measure + solution.jacobian_determinant

    per_call = time_candidates(
        {
            "isolated_derivative": Candidate(evaluate, samples),
            "plain": Candidate(lambda sample: plain.time_derivatives(*sample), samples),
            "diagnostics_math": Candidate(diagnostics_math, jacobians),
        },
        repeats=settings.repeats,
        batch_seconds=settings.batch_seconds,
    )
    floor = measure_floor(
        scenario.geometry.num_configurations,
        built.controller.law.num_tasks,
        built.plant.GetInputPort("command").size(),
        samples,
        repeats=settings.repeats,
        batch_seconds=settings.batch_seconds,
    )
    return {
        "scenario": name,
        "num_links": scenario.geometry.num_links,
        "simulated_time": last.final_time,
        "diagram": Figure.from_samples([r.wall_time for r in runs], "s"),
        "solve_ivp": Figure.from_samples(yardstick, "s"),
        "num_steps": last.num_steps,
        "num_derivative_evaluations": last.num_derivative_evaluations,
        "solve_ivp_evaluations": evaluations,
        "final_state_difference": difference,
        "isolated_derivative": per_call["isolated_derivative"],
        "floor": {
            "evaluation": floor["evaluation"],
            "python_port": floor["python_port"],
            "plain_evaluation": per_call["plain"],
            "diagnostics_math": per_call["diagnostics_math"],
            # Every logger but the configuration's reads a Python port (the configuration is the state).
            "python_loggers": sum(1 for name in built.loggers if name != "configuration"),
            "log_samples": len(last.times),
        },
        "logging": {
            case: {"advance": Figure.from_samples(logged[case], "s"), "num_steps": logged_steps[case]}
            for case in LOGGING_CASES
        },
    }


def measure_whole_runs(settings: BenchSettings) -> list[dict[str, object]]:
    """:func:`measure_whole_run` of the kinematic paper scenario (3 s) and of the long arm (2 s)."""
    return [
        measure_whole_run("paper", load_scenario("paper"), settings),
        measure_whole_run(f"long_arm_{LONG_ARM_LINKS}", long_arm_scenario(), settings),
    ]


def measure_multibody(settings: BenchSettings) -> dict[str, object]:
    """Whole runs of the multibody scenarios, and the plant block alone; repeats interleaved.

    The paper scenario's full run (real-time factor at its own plant step, and wall time per
    plant step), the plant block alone under a fixed command (per plant step, the yardstick of
    the whole run's) and replaying the run's own sampled commands (the run's physics without the
    rest of the diagram), the paper scenario with the controller sampled at 1 kHz, and the
    differential-drive scenario's full run, and the Panda on the differential drive (an arm of a model
    file, per plant step against the paper run's; skipped, saying why, without example-robot-data).
    """
    paper = load_scenario("paper_multibody")
    fast = replace(paper, controller=replace(paper.controller, sample_period=FAST_CONTROLLER_PERIOD))
    diff_drive = load_scenario(DIFF_DRIVE_MULTIBODY)
    model_arm = load_scenario(MODEL_ARM_MULTIBODY) if MODEL_ARM_PACKAGE in installed_packages() else None
    runs: dict[str, list] = {"paper": [], "controller_1khz": [], "diff_drive": [], "model_arm": []}
    block_steps, replayed_steps = [], []
    commands = sampled_commands(paper)
    for _ in range(settings.multibody_repeats):
        runs["paper"].append(simulate(paper, name="paper_multibody", plant="multibody"))
        block_steps.append(plant_block_step_time(paper))
        replayed_steps.append(plant_block_step_time(paper, paper.simulation_duration, commands))
        runs["controller_1khz"].append(simulate(fast, name="paper_multibody", plant="multibody"))
        runs["diff_drive"].append(simulate(diff_drive, name=DIFF_DRIVE_MULTIBODY, plant="multibody"))
        if model_arm is not None:
            runs["model_arm"].append(simulate(model_arm, name=MODEL_ARM_MULTIBODY, plant="multibody"))
    figures = _run_figures("paper_multibody", paper, "multibody", runs["paper"])
    figures["time_step"] = figures.pop("summary_multibody")["time_step"]
    figures["step_time"] = Figure.from_samples([1e3 * r.wall_time / r.num_steps for r in runs["paper"]], "ms")
    figures["plant_block"] = {
        "command": list(PLANT_BLOCK_COMMAND),
        "simulated_time": PLANT_BLOCK_DURATION,
        "step_time": Figure.from_samples([1e3 * seconds for seconds in block_steps], "ms"),
        # The same block replaying the run's own sampled commands (the run's motion, no Python).
        "replayed_run_step_time": Figure.from_samples([1e3 * seconds for seconds in replayed_steps], "ms"),
    }
    for key, scenario, label in (
        ("controller_1khz", fast, f"paper_multibody, controller at {1 / FAST_CONTROLLER_PERIOD:g} Hz"),
        ("diff_drive", diff_drive, DIFF_DRIVE_MULTIBODY),
    ):
        figures[key] = _run_figures(label, scenario, "multibody", runs[key])
        figures[key]["time_step"] = figures[key].pop("summary_multibody")["time_step"]
    if model_arm is None:
        figures["model_arm"] = {"scenario": MODEL_ARM_MULTIBODY, "skipped": MODEL_ARM_SKIPPED}
        return figures
    figures["model_arm"] = _run_figures(MODEL_ARM_MULTIBODY, model_arm, "multibody", runs["model_arm"])
    figures["model_arm"]["time_step"] = figures["model_arm"].pop("summary_multibody")["time_step"]
    figures["model_arm"]["step_time"] = Figure.from_samples(
        [1e3 * r.wall_time / r.num_steps for r in runs["model_arm"]], "ms"
    )
    return figures


def reaching_sweep_spec(count: int, seed: int, duration: float) -> SweepSpec:
    """The benchmark's study: ``count`` random reaching tasks of ``duration`` simulated seconds, one variant."""
    return parse_spec(f"generator: reaching\nsamples: {count}\nseed: {seed}\nsimulation_duration: {duration!r}\n")


def _comparable(rows: list[dict]) -> list[dict]:
    """Rows without what depends on the machine's load (the run's wall time, its control step's timings)."""
    return [{key: value for key, value in row.items() if key not in TIMING_FIELDS} for row in rows]


def _megabytes(rss: dict[str, int]) -> list[float]:
    return [value / 2**20 for _, value in sorted(rss.items())]


def _ratios(numerators: list[float], denominators: list[float], unit: str) -> Figure:
    """The figure of the block-by-block ratios."""
    return Figure.from_samples([a / b for a, b in zip(numerators, denominators, strict=True)], unit)


def _run_process_megabytes(client: Client) -> list[float]:
    """Resident memory of each worker's run process (MB), by worker address (0 for a worker without one)."""
    return [sum(sizes) / 2**20 for _, sizes in sorted(run_process_memory(client).items())]


def run_serially(process: RunProcess, spec: SweepSpec, runs: list[tuple[int, str]]) -> list[dict]:
    """The runs one after the other in ``process``, a run process fed directly (no Dask): their rows, in
    order. Two threads feed it, as a worker's task threads do, so the next run waits in its input."""
    with ThreadPoolExecutor(max_workers=THREADS_PER_WORKER) as feeders:
        return [row for row, _ in feeders.map(lambda run: process.run(spec, *run), runs)]


def _rows(answers: list[list[tuple]]) -> list[dict]:
    """The rows of the batches' answers of :func:`~roverarm_drake.apps.study.engine.run_on_worker`, in order."""
    return [row for batch in answers for row, *_ in batch]


def _start_run_processes(client: Client, spec: SweepSpec, run: tuple[int, str]) -> None:
    """Every worker runs ``run`` once: its run process is started, has imported the package and built a diagram."""
    addresses = sorted(client.scheduler_info(n_workers=-1)["workers"])
    client.gather([client.submit(run_on_worker, spec, [run], math.inf, workers=[a], pure=False) for a in addresses])


def measure_sweep(settings: BenchSettings) -> dict[str, object]:
    """Runs per second of the reaching sweep: serially in one process, on 1 Dask worker and on ``workers``; memory.

    The reference is a run process (:class:`~roverarm_drake.apps.study.child.RunProcess`, the
    process a Dask worker hands its runs to) fed directly, with no Dask: it runs the runs one
    after the other (:func:`run_serially`); the Dask paths run the same runs through the sweep's
    tasks, so their cost over it is Dask's: on one cluster of ``workers`` workers, by its first worker
    alone (the tasks pinned to it) and by all of them. The three are up at once (every worker's run
    process started and warm, timed apart as the cluster start) and take turns on blocks of
    ``sweep_block`` runs, in a rotating order, so each block's three times share the machine's
    load: the cost of the Dask path and the speed-up are the medians of the blocks' ratios.

    Memory: ``sweep_memory_runs`` more runs on each worker, from new run processes (the
    throughput runs, which run without a budget, are retired with theirs), run as a sweep runs
    them (a run process past ``sweep_memory_budget_mb`` after a run is replaced); the resident
    memory of every worker's run process (which holds the diagrams) and of the worker process
    itself at the start (after one run) and at the end, the largest run process memory after a
    run, the replacements and the runs lost.
    """
    spec = reaching_sweep_spec(settings.sweep_count, settings.sweep_seed, settings.sweep_duration)
    runs = [(k, "base") for k in range(spec.num_samples)]
    blocks = [runs[k : k + settings.sweep_block] for k in range(0, len(runs), settings.sweep_block)]
    memory_spec = reaching_sweep_spec(
        settings.sweep_memory_runs * settings.workers, settings.sweep_seed, settings.sweep_memory_duration
    )
    seconds: dict[str, list[float]] = {"in_process": [], "serial": [], "parallel": []}
    rows: dict[str, list[dict]] = {label: [] for label in seconds}
    start = time.perf_counter()
    reference = RunProcess()
    with closing(reference), dask_client(workers=settings.workers) as many:
        many.wait_for_workers(settings.workers)
        first = sorted(many.scheduler_info(n_workers=-1)["workers"])[:1]
        run_serially(reference, spec, runs[:1])
        _start_run_processes(many, spec, runs[0])
        cluster_start = time.perf_counter() - start
        # The runs go in the batches a sweep of one block would send to that many workers.
        size = {count: batch_size(settings.sweep_block, count) for count in (1, settings.workers)}
        engines = {
            "in_process": lambda block: run_serially(reference, spec, block),
            "serial": lambda block: _rows(many.gather(map_runs(many, spec, batches(block, size[1], 1), workers=first))),
            "parallel": lambda block: _rows(
                many.gather(map_runs(many, spec, batches(block, size[settings.workers], settings.workers)))
            ),
        }
        for k, block in enumerate(blocks):
            labels = list(engines)
            for label in labels[k % 3 :] + labels[: k % 3]:
                elapsed, block_rows = time_call(lambda b=block, run=engines[label]: run(b))
                seconds[label].append(elapsed)
                rows[label] += block_rows
        # Memory: from new run processes (the throughput runs grew the first worker's past the budget:
        # they run with none), after one run, and after sweep_memory_runs more on each worker.
        many.run(retire_run_process)
        _start_run_processes(many, memory_spec, (0, "base"))
        before, workers_before = _run_process_megabytes(many), _megabytes(worker_rss(many))
        recycling = Recycling(settings.sweep_memory_budget_mb * 2**20)
        memory_runs = [(k, "base") for k in range(memory_spec.num_samples)]
        memory_rows = sum(1 for _ in completed_rows(many, memory_spec, memory_runs, recycling))
        after, workers_after = _run_process_megabytes(many), _megabytes(worker_rss(many))
    serial = rows["in_process"]
    sizes = [len(block) for block in blocks]
    return {
        "count": len(runs),
        "seed": settings.sweep_seed,
        "simulated_time_each": settings.sweep_duration,
        "workers": settings.workers,
        "blocks": sizes,
        **{label: _ratios(sizes, times, "1/s") for label, times in seconds.items()},
        # Per block: 1 Dask worker's time over one process's; 1 worker's time over ``workers``' (the speed-up).
        "dask_time_over_serial": _ratios(seconds["serial"], seconds["in_process"], "x"),
        "parallel_speed_up": _ratios(seconds["serial"], seconds["parallel"], "x"),
        "cluster_start": Figure.from_samples([cluster_start], "s"),
        "completed": sum(r["failure_kind"] in (None, "not reached") for r in serial),
        "failures": dict(Counter(r["failure_kind"] for r in serial if not r["success"])),
        "targets_reached": sum(r["success"] for r in serial),
        "same_outcomes_serial_and_parallel": _comparable(serial)
        == _comparable(rows["serial"])
        == _comparable(rows["parallel"]),
        "total_steps": sum(r["num_steps"] or 0 for r in serial),
        "total_simulated_time": sum(r["final_time"] or 0.0 for r in serial),
        "memory": {
            "runs_per_worker": settings.sweep_memory_runs,
            "simulated_time_each": settings.sweep_memory_duration,
            "rss_at_start_mb": before,
            "rss_at_end_mb": after,
            "worker_rss_at_start_mb": workers_before,
            "worker_rss_at_end_mb": workers_after,
            "budget_mb": settings.sweep_memory_budget_mb,
            "largest_rss_after_a_run_mb": recycling.peak / 2**20,
            "replacements": recycling.replacements,
            "resubmissions": recycling.resubmissions,
            "rows": memory_rows,
            "lost": recycling.lost,
        },
    }


def _plain(value: object) -> object:
    """``value`` with every Figure as a dict, for JSON."""
    if isinstance(value, Figure):
        return value.as_dict()
    if isinstance(value, dict):
        return {key: _plain(item) for key, item in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(item) for item in value]
    return value


def run_benchmark(
    settings: BenchSettings, progress: Callable[[str], object] | None = None, collected: dict | None = None
) -> dict[str, object]:
    """Every figure of the benchmark, in one process, as plain JSON-ready data.

    Args:
        settings: how long and how often to measure.
        progress: called with a short message before each part (e.g. ``print``), or None.
        collected: filled part by part as the parts are measured (plain data), so that a
            caller interrupted midway still has the parts measured so far; or None.
    """
    say = progress or (lambda message: None)
    parts = {} if collected is None else collected
    parts.update(machine=_plain(machine_info()), settings=_plain(asdict(settings)))
    say("controller step ...")
    parts["controller_step"] = []
    for n in settings.link_counts:
        parts["controller_step"].append(_plain(measure_controller_step(n, settings)))
    controller = parts["controller_step"]
    say("solver cost: qp against dls ...")
    solver_cost = parts["solver_cost"] = _plain(measure_solver_cost(settings))
    say("closed-loop derivative ...")
    closed_loop = parts["closed_loop_derivative"] = _plain(measure_closed_loop(settings))
    say("paper simulations ...")
    simulations = measure_paper_simulations(settings)
    parts["paper_simulations"] = _plain(
        [{k: v for k, v in run.items() if k != "summary_multibody"} for run in simulations]
    )
    say("whole runs against solve_ivp ...")
    whole_runs = parts["whole_runs"] = _plain(measure_whole_runs(settings))
    say("multibody ...")
    multibody = parts["multibody"] = _plain(measure_multibody(settings))
    say(f"{MODEL_ARM_SCENARIO} against the paper ...")
    model_arm = parts["model_arm"] = _plain(measure_model_arm(settings))
    say(f"{OBSTACLE_SCENARIO}: distance queries and rows ...")
    obstacles = parts["obstacles"] = _plain(measure_obstacles(settings))
    say(f"sweep of {settings.sweep_count} reaching tasks ...")
    sweep = parts["sweep"] = _plain(measure_sweep(settings))
    for run in simulations:
        run.pop("summary_multibody")
    return _plain(
        {
            "machine": machine_info(),
            "settings": asdict(settings),
            "controller_step": controller,
            "solver_cost": solver_cost,
            "closed_loop_derivative": closed_loop,
            "paper_simulations": simulations,
            "whole_runs": whole_runs,
            "multibody": multibody,
            "model_arm": model_arm,
            "obstacles": obstacles,
            "sweep": sweep,
        }
    )
