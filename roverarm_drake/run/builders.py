"""Builder functions: a scenario in, a wired and named Drake Diagram out."""

from __future__ import annotations

from collections.abc import Collection, Sequence
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
from pydrake.geometry import GeometryId, Meshcat, SceneGraph
from pydrake.systems.framework import Context, Diagram, DiagramBuilder, OutputPort, System
from pydrake.systems.primitives import LogVectorOutput, VectorLogSink
from pydrake.trajectories import PiecewisePolynomial

from roverarm_drake.control.law import ConfigurationControlLaw
from roverarm_drake.model.robot import RoverArm
from roverarm_drake.run.plan import ControlPlan, make_control_plan
from roverarm_drake.scenario.schema import Scenario
from roverarm_drake.systems.configuration_controller import ConfigurationController
from roverarm_drake.systems.obstacle_distances import ObstacleDistances
from roverarm_drake.systems.phased_task_source import PhasedTaskSource
from roverarm_drake.systems.robot_geometry_poses import RobotGeometryPoses
from roverarm_drake.systems.rover_arm_plant import NonholonomicRoverArmPlant
from roverarm_drake.systems.task_trajectory_source import TaskTrajectorySource, straight_line_task_trajectory

#: Ports every plant block offers, kinematic or multibody; the drive model declares the others its plants
#: add (``DriveModel.plant_outputs``: ``rear_axle_lateral_speed`` of a no-slip axle, ``wheel_speeds``),
#: logged where the plant has them.
PLANT_OUTPUTS = ("configuration", "end_effector_position")
#: Controller outputs that the diagram logs: the command, and the ``diagnostics`` vector, which holds
#: the signals ``task``, ``nonholonomic_residual``, ``jacobian_determinant``, ``singularity_measure``,
#: ``damping``, ``limit_scaling`` and ``active_phase`` (one evaluation per log sample).
CONTROLLER_LOGS = ("command", "diagnostics")


@dataclass
class RoverArmDiagram:
    """A built diagram and the handles callers need.

    Attributes:
        diagram: the root Diagram.
        source: the TaskTrajectorySource (a PhasedTaskSource when the scenario has phases).
        controller: the ConfigurationController.
        plant: the plant block (kinematic, or a multibody Diagram with the same ports).
        loggers: one VectorLogSink per logged port, by port name
            (``configuration``, ``end_effector_position``, the drive's plant outputs
            (``rear_axle_lateral_speed`` of a drive with a no-slip axle, a differential drive's
            ``wheel_speeds``), ``desired_task``, and the controller's outputs in ``CONTROLLER_LOGS``;
            a multibody diagram adds its plant's extra outputs). :meth:`logged_signals` splits the
            ``diagnostics`` log into its signals.
        visualizer: the MeshcatVisualizer, when a Meshcat was given.
        plan: the control plan the source and controller were built from (made once per build).
        scene_graph: the SceneGraph of the robot's primitives and the obstacles, when the scenario has obstacles.
        obstacle_distances: the ObstacleDistances system reading it (its ``obstacle_distances`` is logged).
    """

    diagram: Diagram
    source: TaskTrajectorySource | PhasedTaskSource
    controller: ConfigurationController
    plant: System
    loggers: dict[str, VectorLogSink] = field(default_factory=dict)
    visualizer: System | None = None
    plan: ControlPlan | None = None
    scene_graph: SceneGraph | None = None
    obstacle_distances: ObstacleDistances | None = None

    def logged_signals(self, root_context: Context) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """The sample times and every logged signal, shape (samples, size), by signal name: each
        logged port, with ``diagnostics`` split into the controller's signals (the controller's
        ``diagnostics_layout``). Only the samples that every logger holds are kept.
        """
        logs = {name: logger.FindLog(root_context) for name, logger in self.loggers.items()}
        if not logs:
            return np.zeros(0), {}
        count = min(log.num_samples() for log in logs.values())
        times = next(iter(logs.values())).sample_times()[:count].copy()
        signals = {}
        for name, log in logs.items():
            data = log.data()[:, :count].T
            if name == "diagnostics":
                signals.update(
                    {signal: data[:, cut].copy() for signal, cut in self.controller.diagnostics_layout.items()}
                )
            else:
                signals[name] = data.copy()
        return times, signals


def _initial_task(scenario: Scenario, plan: ControlPlan) -> np.ndarray:
    law = ConfigurationControlLaw(plan.robot, plan.tasks)
    return law.task_vector(np.asarray(scenario.initial_configuration, float))


def make_task_trajectory(scenario: Scenario, plan: ControlPlan | None = None) -> PiecewisePolynomial:
    """Eq. 30 for the scenario: from the start's task vector to the targets over ``motion.duration``,
    with the scenario's ``motion.time_scaling``; ``plan`` is made from ``scenario`` when None.

    Raises:
        ValueError: the end effector has an orientation, which moves by slerp, not on a straight line.
    """
    plan = plan or make_control_plan(scenario)
    motion = plan.phase_motions[0]
    if motion.orientation is not None:
        raise ValueError("a pose task's orientation moves by slerp: use make_task_source (a PhasedTaskSource)")
    return straight_line_task_trajectory(
        _initial_task(scenario, plan), motion.target, motion.duration, time_scaling=motion.time_scaling
    )


def make_tip_path(scenario: Scenario, plan: ControlPlan | None = None) -> PiecewisePolynomial:
    """The desired tip position's path of the first motion: :func:`make_task_trajectory`'s rows of the tip's
    position, for any end-effector task (a pose task's position moves on the line too).

    ``plan`` is made from ``scenario`` when None."""
    plan = plan or make_control_plan(scenario)
    motion = plan.phase_motions[0]
    if motion.orientation is None:
        return make_task_trajectory(scenario, plan)
    p = motion.orientation.start
    start = _initial_task(scenario, plan)[:p]
    return straight_line_task_trajectory(start, motion.target[:p], motion.duration, time_scaling=motion.time_scaling)


def make_task_source(scenario: Scenario, plan: ControlPlan | None = None) -> TaskTrajectorySource | PhasedTaskSource:
    """A TaskTrajectorySource for one motion; a PhasedTaskSource when the scenario has phases or its end
    effector has an orientation (a pose task, moved by slerp: :class:`~roverarm_drake.control.motion.PhaseMotion`).

    ``plan`` is made from ``scenario`` when None."""
    plan = plan or make_control_plan(scenario)
    if not scenario.phases and plan.phase_motions[0].orientation is None:
        return TaskTrajectorySource(make_task_trajectory(scenario, plan))
    return PhasedTaskSource(plan.phase_motions, _initial_task(scenario, plan))


def make_controller(scenario: Scenario, plan: ControlPlan | None = None) -> ConfigurationController:
    """The scenario's ConfigurationController: the plan's robot, tasks, weights and gains of every phase,
    limits, solver.

    ``plan`` is made from ``scenario`` when None."""
    plan = plan or make_control_plan(scenario)
    return ConfigurationController(
        plan.robot,
        plan.tasks,
        plan.phase_weights[0],
        weight_schedule=plan.weight_schedule,
        robustness=plan.robustness,
        limits=plan.limits,
        solver=plan.solver,
        sample_period=plan.sample_period,
        solver_settings=plan.solver_settings,
        avoidance=plan.avoidance,
    )


def make_kinematic_plant(scenario: Scenario, robot: RoverArm | None = None) -> NonholonomicRoverArmPlant:
    """The kinematic plant of ``robot`` (the scenario's ``geometry`` when None), starting at the scenario's
    initial configuration."""
    robot = robot or scenario.geometry
    plant = NonholonomicRoverArmPlant(robot, np.asarray(scenario.initial_configuration, float))
    plant.set_name("nonholonomic_rover_arm_plant")
    return plant


def add_obstacle_scene(
    builder: DiagramBuilder, plan: ControlPlan, configuration: OutputPort
) -> tuple[SceneGraph, ObstacleDistances]:
    """The SceneGraph beside the kinematic plant: the robot's primitives posed from ``configuration`` and the
    plan's obstacles (:class:`RobotGeometryPoses`), and the :class:`ObstacleDistances` reading its query port."""
    scene_graph = builder.AddNamedSystem("scene_graph", SceneGraph())
    poses = builder.AddNamedSystem(
        "robot_geometry_poses",
        RobotGeometryPoses(plan.robot, plan.collision_geometry, scene_graph, plan.obstacles, plan.self_collision_pairs),
    )
    builder.Connect(configuration, poses.GetInputPort("configuration"))
    builder.Connect(poses.GetOutputPort("geometry_pose"), scene_graph.get_source_pose_port(poses.source_id))
    distances = add_obstacle_distances(builder, plan, poses, configuration, scene_graph.get_query_output_port())
    return scene_graph, distances


class ObstacleGeometryIds(Protocol):
    """The geometry of the robot's primitives and the obstacles in a SceneGraph, as ``ObstacleDistances`` reads it."""

    robot_geometry_ids: Sequence[GeometryId]
    primitive_frames: Sequence[int]
    primitive_names: Sequence[str]
    obstacle_geometry_ids: Sequence[GeometryId]


def add_obstacle_distances(
    builder: DiagramBuilder,
    plan: ControlPlan,
    registered: ObstacleGeometryIds,
    configuration: OutputPort,
    query: OutputPort,
) -> ObstacleDistances:
    """The :class:`ObstacleDistances` of the plan's obstacles on the ``query`` port of the SceneGraph that holds
    them: ``registered`` names the geometry there (``robot_geometry_ids``, ``primitive_frames``,
    ``primitive_names``, ``obstacle_geometry_ids``: a :class:`RobotGeometryPoses` beside the kinematic plant,
    a multibody plant's ``PlantObstacleGeometry``)."""
    influence = plan.avoidance.influence_distance if plan.avoidance is not None else 0.0
    distances = builder.AddNamedSystem(
        "obstacle_distances",
        ObstacleDistances(
            plan.robot,
            registered.robot_geometry_ids,
            registered.primitive_frames,
            registered.primitive_names,
            registered.obstacle_geometry_ids,
            [obstacle.name for obstacle in plan.obstacles],
            influence,
            self_collision=bool(plan.self_collision_pairs),
            self_collision_rows=plan.self_collision_rows,
        ),
    )
    builder.Connect(configuration, distances.GetInputPort("configuration"))
    builder.Connect(query, distances.GetInputPort("query"))
    return distances


def build_rover_arm_diagram(
    scenario: Scenario,
    plant: System | None = None,
    *,
    log_period: float | None = None,
    name: str = "rover_arm_configuration_control",
    builder: DiagramBuilder | None = None,
    plan: ControlPlan | None = None,
    logged_ports: Collection[str] | None = None,
    extra_plant_logs: Sequence[str] = (),
    meshcat: Meshcat | None = None,
    plant_obstacles: ObstacleGeometryIds | None = None,
) -> RoverArmDiagram:
    """Wire source, controller and plant in a DiagramBuilder, with loggers.

    Args:
        scenario: a validated scenario.
        plant: any block with an input port ``command`` and output ports
            ``configuration``, ``end_effector_position``, ``rear_axle_lateral_speed``;
            the kinematic plant of the plan's robot when None.
        log_period: logger period (s); the scenario's ``log_period`` when None.
        name: the root diagram's name.
        builder: a builder to add to (e.g. one that already holds ``plant`` and a visualizer).
        plan: the scenario's control plan; made here when None (once per build, handed to the
            source and the controller). A plan made for another robot
            (``make_control_plan(scenario, robot)``) builds the loop of that robot.
        logged_ports: the ports to log, by name (see ``loggers``); all of them when None. Each
            logged port costs its evaluation at every log sample (``simulate`` needs them all).
        extra_plant_logs: further plant output ports to log, after the controller's (the
            multibody plant's measurements).
        meshcat: with obstacles, a MeshcatVisualizer of the SceneGraph beside the kinematic plant draws the
            robot's primitives and the obstacles there, with the desired end-effector path
            (:func:`~roverarm_drake.run.visualization.add_meshcat_visualizer`); unused without obstacles.
        plant_obstacles: with obstacles, the plant holds them in a SceneGraph of its own (the multibody plant:
            its ``PlantObstacleGeometry``): the distances read the plant's ``query_object`` port instead of a
            SceneGraph beside it.

    Raises:
        ValueError: ``logged_ports`` names a port that is not logged.

    Returns:
        The built diagram and its parts.
    """
    builder = builder or DiagramBuilder()
    plan = plan or make_control_plan(scenario)
    plant = plant or make_kinematic_plant(scenario, plan.robot)
    source = builder.AddNamedSystem("task_trajectory_source", make_task_source(scenario, plan))
    controller = builder.AddNamedSystem("configuration_controller", make_controller(scenario, plan))
    if isinstance(source, PhasedTaskSource):
        builder.Connect(controller.GetOutputPort("task"), source.GetInputPort("task"))
    if not plant.get_name():
        plant.set_name("plant")
    if not any(system is plant for system in builder.GetSystems()):
        # A caller may have added the plant already, to wire a visualizer or loggers to its other ports.
        builder.AddSystem(plant)
    builder.Connect(source.GetOutputPort("desired_task"), controller.GetInputPort("desired_task"))
    builder.Connect(source.GetOutputPort("desired_task_rate"), controller.GetInputPort("desired_task_rate"))
    builder.Connect(plant.GetOutputPort("configuration"), controller.GetInputPort("configuration"))
    builder.Connect(controller.GetOutputPort("command"), plant.GetInputPort("command"))
    scene_graph = distances = None
    if plan.obstacles and plant_obstacles is not None:
        configuration = plant.GetOutputPort("configuration")
        query = plant.GetOutputPort("query_object")
        distances = add_obstacle_distances(builder, plan, plant_obstacles, configuration, query)
    elif plan.obstacles:
        scene_graph, distances = add_obstacle_scene(builder, plan, plant.GetOutputPort("configuration"))
    if distances is not None and plan.avoidance is not None:
        builder.Connect(distances.GetOutputPort("distance_rows"), controller.GetInputPort("distance_rows"))
    visualizer = None
    if scene_graph is not None and meshcat is not None:
        from roverarm_drake.run.visualization import add_meshcat_visualizer  # only with a Meshcat

        visualizer = add_meshcat_visualizer(
            builder,
            scene_graph.get_query_output_port(),
            meshcat,
            make_tip_path(scenario, plan),
            line_height=plan.collision_geometry.arm_height,
        )

    period = scenario.log_period if log_period is None else log_period
    # The drive's own outputs where the plant has them (a plant of one's own may leave out its extras).
    drive_outputs = [port for port in scenario.drive.plant_outputs if plant.HasOutputPort(port)]
    ports = {port: plant.GetOutputPort(port) for port in (*PLANT_OUTPUTS, *drive_outputs)}
    ports["desired_task"] = source.GetOutputPort("desired_task")
    ports.update({port: controller.GetOutputPort(port) for port in CONTROLLER_LOGS})
    ports.update({port: plant.GetOutputPort(port) for port in extra_plant_logs})
    if distances is not None:
        ports["obstacle_distances"] = distances.GetOutputPort("obstacle_distances")
        if distances.HasOutputPort("self_collision_distance"):
            ports["self_collision_distance"] = distances.GetOutputPort("self_collision_distance")
    if logged_ports is not None:
        unknown = sorted(set(logged_ports) - set(ports))
        if unknown:
            raise ValueError(f"logged_ports: {', '.join(unknown)} not among {', '.join(ports)}")
        ports = {name: port for name, port in ports.items() if name in logged_ports}
    loggers = {}
    for signal, port in ports.items():
        logger = LogVectorOutput(port, builder, publish_period=period)
        logger.set_name(f"log_{signal}")
        loggers[signal] = logger
    diagram = builder.Build()
    diagram.set_name(name)
    return RoverArmDiagram(
        diagram,
        source,
        controller,
        plant,
        loggers,
        visualizer=visualizer,
        plan=plan,
        scene_graph=scene_graph,
        obstacle_distances=distances,
    )


def make_kinematic_diagram(scenario: Scenario, **kwargs) -> RoverArmDiagram:
    """The paper's diagram: source, controller and the kinematic non-holonomic plant (of the robot of
    ``kwargs["plan"]`` when given: :func:`build_rover_arm_diagram`)."""
    return build_rover_arm_diagram(scenario, None, **kwargs)
