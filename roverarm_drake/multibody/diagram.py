"""The full multibody diagram: trajectory source, the unchanged controller, the physical rover."""

from __future__ import annotations

import numpy as np
from pydrake.geometry import Meshcat
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.trajectories import PiecewisePolynomial

from roverarm_drake.model.arm import tip_task_of
from roverarm_drake.multibody.bases import base_of
from roverarm_drake.multibody.obstacles import check_multibody_obstacles
from roverarm_drake.multibody.plant import EXTRA_OUTPUTS, make_multibody_plant, rover_config
from roverarm_drake.run.builders import RoverArmDiagram, build_rover_arm_diagram, make_tip_path
from roverarm_drake.run.plan import make_control_plan
from roverarm_drake.scenario.schema import Scenario


def make_multibody_diagram(
    scenario: Scenario, *, meshcat: Meshcat | None = None, log_period: float | None = None, **kwargs
) -> RoverArmDiagram:
    """Source, :class:`~roverarm_drake.ConfigurationController` and the multibody plant block.

    Args:
        scenario: a validated scenario (its ``multibody:`` section, or the defaults).
        meshcat: when given, a MeshcatVisualizer draws the rover live there, with
            the desired end-effector path as a line.
        log_period: logger period (s); the scenario's when None.
        kwargs: passed to :func:`~roverarm_drake.build_rover_arm_diagram` (``name``, ``logged_ports``).

    Returns:
        The built diagram; its loggers also hold ``rear_axle_forward_speed`` and ``chassis_tilt``. With
        obstacles they are in the plant's own SceneGraph (``scene_graph``, :mod:`~roverarm_drake.multibody.obstacles`),
        whose query port the ``obstacle_distances`` read.

    Raises:
        ScenarioError: the geometry and the ``multibody:`` section do not fit together, or the scenario has
            obstacles that do not fit the rover (:func:`~roverarm_drake.multibody.obstacles.check_multibody_obstacles`).
    """
    check_multibody_obstacles(scenario)
    builder = DiagramBuilder()
    plan = make_control_plan(scenario)
    rover = make_multibody_plant(scenario, plan.robot, check_meshes=meshcat is not None, plan=plan)
    plant = builder.AddSystem(rover.diagram)
    visualizer = None
    if meshcat is not None:
        # Local import: visualization is only needed with a Meshcat.
        from roverarm_drake.run.visualization import add_meshcat_visualizer

        tip_task = tip_task_of(plan.robot.arm)
        spatial = 2 in tip_task.position_rows  # the path's own height, else the planar arm's plane
        visualizer = add_meshcat_visualizer(
            builder,
            plant.GetOutputPort("query_object"),
            meshcat,
            make_tip_path(scenario, plan),
            line_height=None if spatial else base_of(scenario.geometry, rover_config(scenario)).config.arm_height,
            height_row=tip_task.position_rows.index(2) if spatial else None,
        )
    built = build_rover_arm_diagram(
        scenario,
        plant,
        builder=builder,
        log_period=log_period,
        plan=plan,
        extra_plant_logs=EXTRA_OUTPUTS,
        plant_obstacles=rover.obstacle_geometry,
        **kwargs,
    )
    built.visualizer = visualizer
    if rover.obstacle_geometry is not None:
        built.scene_graph = rover.scene_graph
    return built


def sampled_commands(scenario: Scenario) -> PiecewisePolynomial:
    """The commands the plant block held in a whole run of ``scenario``, as a zero-order hold.

    The diagram runs to ``simulation_duration`` logging only the controller's command, at the block's
    sample period (the controller's, else the plant step), so that each log sample is the value the
    block's ZeroOrderHold latched at that time. A ``TrajectorySource`` of the result drives the plant
    block alone through the same motion as the run (the bench's yardstick of the run's own physics).
    """
    period = scenario.controller.sample_period or scenario.multibody.time_step
    built = make_multibody_diagram(scenario, log_period=period, logged_ports=("command",))
    simulator = Simulator(built.diagram)
    simulator.AdvanceTo(scenario.simulation_duration)
    log = built.loggers["command"].FindLog(simulator.get_context())
    times, values = log.sample_times(), log.data()
    # One more break after the end: the last sample is held for the rest of the run.
    return PiecewisePolynomial.ZeroOrderHold(np.append(times, times[-1] + period), np.hstack([values, values[:, -1:]]))
