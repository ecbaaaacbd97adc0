"""Random spatial reaching tasks for a robot of a model file: the ``generator: spatial_reaching`` base of a sweep.

The robot comes from a scenario whose arm is a model file (``robot.arm: !ModelArm`` with
``tip_task: pose``): a built-in name (``tiago_reach``, ``panda_on_rover``) or a path. A task is drawn
the way Holistic (Haviland et al.) and MMC draw theirs, so that the target is reachable:

- the target: the tip pose (the tool point and the rotation vector of ``R_WT``) of a random arm
  configuration, each joint uniform within its position limits (the model file's, tightened by the
  scenario's ``limits:``) less :data:`JOINT_MARGIN` at each end, with the base at a
  pose uniform in a disc of ``base_radius`` around the start's P (its heading uniform in
  ``(-pi, pi]``). A draw whose tool point is below :data:`MIN_TIP_HEIGHT` (under the ground), or whose
  rotation angle is within :data:`ROTATION_MARGIN` of pi (where the rotation vector that the logs compare
  flips sign), is drawn again;
- the start: another random arm configuration within the same limits, the base at the origin,
  heading 0.

Only the tip's pose is prescribed. The redundancy (TIAGo: 11 coordinates against the no-slip row
and 6 pose rows) goes to the soft tasks of :class:`SpatialSoftTasks`, weighted far below the tip,
with ``W_v`` damping. The robot scenario keeps its drive, arm, ``limits:``, ``controller:`` and
no-slip weight; the rest of the scenario is the task's (the integrator :data:`SIMULATOR_CONFIG`).
"""

from __future__ import annotations

import functools
import math
import random
from dataclasses import dataclass

import numpy as np
from pydrake.common.yaml import yaml_dump, yaml_load

from roverarm_drake.apps.study.parsed import parse_scenario_once
from roverarm_drake.model.robot import RoverArm
from roverarm_drake.run.plan import build_robot, make_control_plan, model_file_joint_limits
from roverarm_drake.scenario.schema import LimitsConfig, ScenarioError

#: Each joint's draw keeps this far from each limit (rad, or m for a prismatic joint): the stop distance
#: ``rho_s`` of the ``holistic`` solver's velocity dampers, so that no drawn start is one they refuse.
JOINT_MARGIN = 0.1
#: A target's tool point at least this high above the ground (m).
MIN_TIP_HEIGHT = 0.05
#: A target's rotation angle at most pi minus this (rad).
ROTATION_MARGIN = 0.1
#: A joint without finite limits (a continuous joint) is drawn in ``[-pi, pi]``.
UNLIMITED_RANGE = (-math.pi, math.pi)
#: Draws of a task that may be refused (the tool point under the ground...) before it is given up.
MAX_DRAWS = 100
#: The integrator of every task: RK3 at an accuracy of 1e-3 with steps up to 20 ms, as the planar tip-only
#: tasks (the closed loop corrects what the integration errs).
SIMULATOR_CONFIG = {
    "integration_scheme": "runge_kutta3",
    "max_step_size": 0.02,
    "accuracy": 1.0e-3,
    "use_error_control": True,
}
#: Tasks kept by :func:`spatial_task_at` (the variants of a sample ask for the same one).
KEPT_TASKS = 8


@dataclass(frozen=True)
class SpatialSoftTasks:
    """The soft tasks of a spatial reaching scenario and ``W_v``, against the tip rows' weight 1.

    A task of weight 0 is left out. By default only the joint-limit margin is written:

    - ``JointLimitMargin`` over every arm joint (the model file's limits), target
      :attr:`limit_margin_target` (1: every joint centred), weight :attr:`limit_margin`, gain
      :attr:`limit_margin_gain`, sharpness :attr:`limit_margin_sharpness`: the joints nearest their
      limits are pushed inward, so that the tip's motion does not run one into its limit (where eq. 25's
      command is scaled to nothing);
    - ``JointCentering`` of every arm joint toward the middle of its drawn range (target 0 rad; a
      prismatic joint's metres count as radians), weight :attr:`centering`, gain :attr:`centering_gain`;
    - ``HeadingToward`` the target's tool point (target 0 rad), weight :attr:`heading`, gain
      :attr:`heading_gain`;
    - ``W_v``: :attr:`rates` on each rover rate, :attr:`arm_rates` on each revolute arm joint's,
      :attr:`prismatic_rates` on a prismatic joint's (TIAGo's torso lift, slow: tiago_reach.yaml's 30 times).

    Attributes:
        centering, heading, limit_margin: ``W_c`` of each task (per rad^2, or per unit^2 of the margin,
            against the tip's per m^2).
        centering_gain, heading_gain, limit_margin_gain: their ``K`` (1/s).
        limit_margin_target: the margin's target (1 centred, 0 at a limit).
        limit_margin_sharpness: the margin's soft-minimum sharpness ``beta``.
        rates, arm_rates, prismatic_rates: ``W_v`` entries.
    """

    centering: float = 0.0
    centering_gain: float = 1.0
    heading: float = 0.0
    heading_gain: float = 1.0
    limit_margin: float = 1.0e-2
    limit_margin_target: float = 1.0
    limit_margin_gain: float = 1.0
    limit_margin_sharpness: float = 50.0
    rates: float = 1.0e-4
    arm_rates: float = 1.0e-4
    prismatic_rates: float = 3.0e-3


#: The soft tasks the generator writes.
SPATIAL_SOFT_TASKS = SpatialSoftTasks()


@dataclass(frozen=True)
class SpatialTask:
    """The draws of one spatial reaching task.

    Attributes:
        initial_configuration: ``q0 = [x, y, phi, theta_1..n]`` (m, rad; a prismatic joint in m).
        target_configuration: the configuration whose tip pose is the target (m, rad).
        target: the tip's target ``[x, y, z, r_x, r_y, r_z]`` (m; the rotation vector of ``R_WT``, rad).
        nominal: the middle of each arm joint's drawn range (rad or m).
    """

    initial_configuration: tuple[float, ...]
    target_configuration: tuple[float, ...]
    target: tuple[float, ...]
    nominal: tuple[float, ...]


@dataclass(frozen=True)
class _Robot:
    """A robot scenario's document, its robot and the drawn joint ranges."""

    document: dict
    robot: RoverArm
    joint_names: tuple[str, ...]
    low: np.ndarray
    high: np.ndarray


@functools.lru_cache(maxsize=4)
def _robot_of(robot_text: str) -> _Robot:
    """The robot of a robot scenario's text and its drawn joint ranges.

    Raises:
        ScenarioError: the scenario does not validate, its arm is not a model file or its tip task not a pose.
    """
    scenario = parse_scenario_once(robot_text)
    if scenario.model_arm is None:
        raise ScenarioError("spatial_reaching.robot: the generator needs an arm of a model file (robot.arm: !ModelArm)")
    if scenario.model_arm.tip_task != "pose":
        raise ScenarioError(
            f"spatial_reaching.robot: the generator needs robot.arm.tip_task: pose, got {scenario.model_arm.tip_task!r}"
        )
    robot = build_robot(scenario)
    limits = model_file_joint_limits(scenario.limits or LimitsConfig(), robot.arm)
    n = len(robot.arm.joint_names)
    lower = np.full(n, -np.inf) if limits["joint_lower"] is None else np.asarray(limits["joint_lower"], float)
    upper = np.full(n, np.inf) if limits["joint_upper"] is None else np.asarray(limits["joint_upper"], float)
    lower = np.where(np.isfinite(lower), lower, UNLIMITED_RANGE[0])
    upper = np.where(np.isfinite(upper), upper, UNLIMITED_RANGE[1])
    return _Robot(
        yaml_load(data=robot_text), robot, tuple(robot.arm.joint_names), lower + JOINT_MARGIN, upper - JOINT_MARGIN
    )


def _tip_pose(robot: RoverArm, q: np.ndarray) -> np.ndarray:
    """``[p_WE, r]``: the tool point (m) and the rotation vector of ``R_WT`` (rad) at ``q``."""
    value, _ = robot.arm.tip_position_and_jacobian(q, robot.layout)
    return np.asarray(value, float)


def random_spatial_task(rng: random.Random, robot_text: str, base_radius: float) -> SpatialTask | None:
    """Draw one task from ``rng``, or None when the draw is refused (the tool point under
    :data:`MIN_TIP_HEIGHT`, a rotation angle within :data:`ROTATION_MARGIN` of pi)."""
    model = _robot_of(robot_text)

    def posture() -> list[float]:
        return [rng.uniform(low, high) for low, high in zip(model.low, model.high, strict=True)]

    radius, angle = base_radius * math.sqrt(rng.random()), rng.uniform(-math.pi, math.pi)
    heading = rng.uniform(-math.pi, math.pi)
    target_q = np.array([radius * math.cos(angle), radius * math.sin(angle), heading, *posture()])
    start_q = np.array([0.0, 0.0, 0.0, *posture()])
    pose = _tip_pose(model.robot, target_q)
    if pose[2] < MIN_TIP_HEIGHT or np.linalg.norm(pose[3:]) > math.pi - ROTATION_MARGIN:
        return None
    return SpatialTask(
        initial_configuration=tuple(float(v) for v in start_q),
        target_configuration=tuple(float(v) for v in target_q),
        target=tuple(float(v) for v in pose),
        nominal=tuple(float(v) for v in 0.5 * (model.low + model.high)),
    )


def spatial_scenario_yaml(
    task: SpatialTask,
    robot_text: str,
    simulation_duration: float = 10.0,
    motion_duration: float = 5.0,
    *,
    feedback_gain: float = 5.0,
    log_period: float = 0.05,
    soft: SpatialSoftTasks = SPATIAL_SOFT_TASKS,
) -> str:
    """Scenario YAML for ``task`` on the robot of ``robot_text``: the tip's pose target reached along a
    quintic in ``motion_duration`` (s), the soft tasks of ``soft``, ``K`` = ``feedback_gain`` (1/s) on the tip
    rows, the integrator :data:`SIMULATOR_CONFIG`.

    The robot scenario's ``robot``, ``limits``, ``controller``, ``plant`` and no-slip weight are kept; the rest
    (its start, motion, tasks, weights, ``success``, ``phases``, ``obstacles``) is the task's or dropped (a
    sweep judges its own success).
    """
    model = _robot_of(robot_text)
    document = {
        key: value for key, value in model.document.items() if key in ("robot", "limits", "controller", "plant")
    }
    arm_types = model.robot.arm.joint_types
    tasks: list[dict] = []
    targets: list[float] = []
    weights: list[float] = []
    gains: list[float] = []
    if soft.centering > 0:
        tasks.append({"_tag": "!JointCentering", "joints": list(model.joint_names), "nominal": list(task.nominal)})
        targets.append(0.0)
        weights.append(soft.centering)
        gains.append(soft.centering_gain)
    if soft.heading > 0:
        tasks.append({"_tag": "!HeadingToward", "target": [task.target[0], task.target[1]]})
        targets.append(0.0)
        weights.append(soft.heading)
        gains.append(soft.heading_gain)
    if soft.limit_margin > 0:
        tasks.append(
            {"_tag": "!JointLimitMargin", "joints": list(model.joint_names), "sharpness": soft.limit_margin_sharpness}
        )
        targets.append(soft.limit_margin_target)
        weights.append(soft.limit_margin)
        gains.append(soft.limit_margin_gain)
    arm_rates = [soft.prismatic_rates if kind == "prismatic" else soft.arm_rates for kind in arm_types]
    document.update(
        initial_configuration=list(task.initial_configuration),
        extra_tasks=tasks,
        motion={
            "duration": float(motion_duration),
            "time_scaling": "quintic",
            "end_effector_target": list(task.target),
            "extra_task_target": targets,
        },
        weights={
            "rover_rates": [soft.rates] * 3,
            "arm_rates": arm_rates,
            "nonholonomic": float(model.document.get("weights", {}).get("nonholonomic", 1.0)),
            "end_effector": [1.0] * 6,
            "extra_tasks": weights,
        },
        feedback_gains=[0.0, *([float(feedback_gain)] * 6), *gains],
        simulator_config=dict(SIMULATOR_CONFIG),
        simulation_duration=float(simulation_duration),
        log_period=float(log_period),
    )
    return yaml_dump(document)


@functools.lru_cache(maxsize=KEPT_TASKS)
def spatial_task_at(
    robot_text: str,
    seed: int,
    index: int,
    base_radius: float = 1.5,
    simulation_duration: float = 10.0,
    **options: object,
) -> tuple[SpatialTask, str]:
    """Task ``index`` of the study seeded ``seed`` on the robot of ``robot_text``, and its scenario YAML: the
    same for the same arguments, anywhere (each index has its own generator, seeded by ``seed`` and ``index``).

    Args:
        robot_text: the robot scenario's YAML.
        seed: the study's seed.
        index: the task's index.
        base_radius: the radius of the disc of the target's base positions around the start's P (m).
        simulation_duration: simulated time (s).
        **options: further keyword arguments of :func:`spatial_scenario_yaml`.

    Raises:
        ScenarioError: the robot scenario cannot give a spatial task, or each of :data:`MAX_DRAWS` draws was
            refused, or the task's scenario does not validate.
    """
    rng = random.Random(f"spatial_reaching/{seed}/{index}")
    for _ in range(MAX_DRAWS):
        task = random_spatial_task(rng, robot_text, base_radius)
        if task is None:
            continue
        text = spatial_scenario_yaml(task, robot_text, simulation_duration, **options)
        make_control_plan(parse_scenario_once(text))
        return task, text
    raise ScenarioError(
        f"spatial_reaching.robot: each of the {MAX_DRAWS} draws of task {index} put the tool point under "
        f"{MIN_TIP_HEIGHT} m or its rotation within {ROTATION_MARGIN} rad of pi"
    )


def spatial_parameters(task: SpatialTask) -> dict[str, float]:
    """The draws of ``task`` a study bins its success rate by (m, rad)."""
    start, goal = np.asarray(task.initial_configuration), np.asarray(task.target_configuration)
    return {
        "spatial_reaching.base_distance": float(np.hypot(goal[0] - start[0], goal[1] - start[1])),
        "spatial_reaching.heading_change": float(abs(math.remainder(goal[2] - start[2], 2 * math.pi))),
        "spatial_reaching.tip_height": float(task.target[2]),
    }
