"""From a validated scenario to what the systems take: tasks, per-phase weights and motions, limits.

A scenario with phases may switch extra tasks on and off. The controller and
the source then work on the union of every phase's tasks (in order of first
appearance); in each phase a task outside that phase's list has weight and
gain zero, so its row drops out of ``J``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.math import RigidTransform, RollPitchYaw

from roverarm_drake.control.avoidance import AvoidanceSettings
from roverarm_drake.control.law import (
    ConfigurationControlLaw,
    ControlWeights,
    RateSolution,
    SingularityRobustness,
    hadamard_ratio,
)
from roverarm_drake.control.motion import PhaseMotion
from roverarm_drake.control.solvers import SolverSettings, SolverSettingsError
from roverarm_drake.model.arm import tip_task_of
from roverarm_drake.model.collision import CollisionGeometry, Obstacle, nearest_pair_at, self_collision_pairs
from roverarm_drake.model.limits import RateLimits
from roverarm_drake.model.multibody_arm import MultibodyArm
from roverarm_drake.model.robot import RoverArm
from roverarm_drake.model.tasks import ExtraTask
from roverarm_drake.scenario.arm_config import MountConfig
from roverarm_drake.scenario.obstacles_config import to_obstacle
from roverarm_drake.scenario.schema import (
    LimitsConfig,
    MotionConfig,
    Scenario,
    ScenarioError,
    WeightsConfig,
    check_tasks_defined_at_start,
)


@dataclass(frozen=True)
class ControlPlan:
    """Everything the source and controller need, resolved from a scenario.

    Attributes:
        tasks: the union of the extra tasks of all phases.
        phase_weights: one ``ControlWeights`` per phase over the union.
        phase_motions: one ``PhaseMotion`` per phase.
        robustness: singularity-robust damping, or None.
        limits: rover and arm limits.
        solver: the name of an entry of :data:`~roverarm_drake.control.solvers.SOLVERS` (``"dls"``, ``"qp"``,
            ``"holistic"``, ``"diffik"``).
        robot: the robot model the controller, the source and the kinematic plant are built on: the
            scenario's ``geometry``, or the robot given to :func:`make_control_plan` (an arm of a model file).
        sample_period: the controller's sample period (s), or None.
        solver_settings: the solver with the weights, damping and limits it was checked to honour
            (the controller takes them as they are).
        obstacles: the scenario's obstacles (none: no SceneGraph in the loop).
        collision_geometry: the sizes of the robot's collision primitives, with obstacles.
        avoidance: the distance rows' settings, when the controller avoids the obstacles
            (``avoidance.enabled``).
        self_collision_pairs: the robot's own pairs of collision primitives (indices) whose distances are
            watched (an arm of a model file with ``avoidance.self_collision``: ``self_collision_pairs``).
        self_collision_rows: whether their rows join the controller's (``avoidance.self_collision: rows``).
    """

    tasks: tuple[ExtraTask, ...]
    phase_weights: tuple[ControlWeights, ...]
    phase_motions: tuple[PhaseMotion, ...]
    robustness: SingularityRobustness | None
    limits: RateLimits
    solver: str
    robot: RoverArm
    sample_period: float | None = None
    solver_settings: SolverSettings | None = None
    obstacles: tuple[Obstacle, ...] = ()
    collision_geometry: CollisionGeometry | None = None
    avoidance: AvoidanceSettings | None = None
    self_collision_pairs: tuple[tuple[int, int], ...] = ()
    self_collision_rows: bool = False

    @property
    def weight_schedule(self) -> list[tuple[float, ControlWeights]]:
        """``(start_time, weights)`` of the phases after the first."""
        return [(m.start_time, w) for m, w in zip(self.phase_motions[1:], self.phase_weights[1:], strict=True)]


def _rate_limits(scenario: Scenario, robot: RoverArm) -> RateLimits:
    """The scenario's ``limits:`` as the model's limits: the drive's keys into the drive's own limits, and the
    arm's joint limits: the scenario's, or for an arm of a model file the file's as the scenario tightens them
    (:func:`model_file_joint_limits`)."""
    drive = scenario.geometry.drive
    limits = scenario.limits or LimitsConfig()

    def array(values: list[float] | None) -> np.ndarray | None:
        return None if values is None else np.asarray(values, float)

    arm_limits = {name: array(getattr(limits, name)) for name in ("max_joint_rates", "joint_lower", "joint_upper")}
    if isinstance(robot.arm, MultibodyArm):
        arm_limits = model_file_joint_limits(limits, robot.arm)
        _check_start_inside(scenario, robot.arm, arm_limits)
    own = {name: getattr(limits, name) for name in drive.limit_names if getattr(limits, name) is not None}
    rate_limits = RateLimits(
        drive=drive.limits_type(**own),
        **arm_limits,
        position_horizon=limits.position_horizon,
        clamp_joints=limits.clamp_joints,
    )
    if limits.clamp_joints and all(
        getattr(rate_limits, name) is None for name in ("joint_lower", "joint_upper", "max_joint_rates")
    ):
        raise ScenarioError(
            "limits.clamp_joints: there are no joint limits to clamp at (no limits.joint_lower, joint_upper or "
            "max_joint_rates, and no model file's); add them or remove clamp_joints"
        )
    if limits.clamp_joints and scenario.controller.solver != "dls":
        raise ScenarioError(
            f"limits.clamp_joints: applies to controller.solver: dls, not {scenario.controller.solver!r} "
            "(the other solvers hold the position limits themselves); remove it"
        )
    if scenario.success.within_limits and rate_limits.unlimited:
        raise ScenarioError(
            "success.within_limits: the scenario has no limits to hold (no limits:, and the model file gives "
            "its controlled joints none); add limits or remove it"
        )
    return rate_limits


def _joint_unit(arm: MultibodyArm, k: int, rate: bool = False) -> str:
    """The unit of joint ``k``'s position (rad or m) or rate (rad/s or m/s)."""
    unit = "m" if arm.joint_types[k] == "prismatic" else "rad"
    return f"{unit}/s" if rate else unit


def model_file_joint_limits(limits: LimitsConfig, arm: MultibodyArm) -> dict[str, np.ndarray | None]:
    """The joint limits of an arm of a model file: ``max_joint_rates``, ``joint_lower`` and ``joint_upper``.

    The rule: the file's limits apply (its ``joint_position_limits``, and as ``max_joint_rates`` the smaller
    magnitude of its ``joint_velocity_limits``' lower and upper ends); a key of the scenario's ``limits:``
    replaces the file's limits of that key, entry by entry, and may only tighten them: an entry outside the
    file's (a lower limit below the file's, an upper limit or a rate above it) is refused. A key whose limits are
    all infinite (the file gives none, as for a continuous joint, and the scenario none) is None: no limit.

    Raises:
        ScenarioError: one line naming the entry of ``limits``, its joint and the file's limit.
    """
    velocity = arm.joint_velocity_limits
    from_file = {
        "max_joint_rates": np.minimum(-velocity.lower, velocity.upper),
        "joint_lower": np.asarray(arm.joint_position_limits.lower, float),
        "joint_upper": np.asarray(arm.joint_position_limits.upper, float),
    }
    merged: dict[str, np.ndarray | None] = {}
    for name, file_values in from_file.items():
        values = file_values
        own = getattr(limits, name)
        if own is not None:
            values = np.asarray(own, float)
            wider = values < file_values if name == "joint_lower" else values > file_values
            for k in np.flatnonzero(wider)[:1]:
                unit = _joint_unit(arm, int(k), rate=name == "max_joint_rates")
                raise ScenarioError(
                    f"limits.{name}[{k}]: {values[k]:.6g} {unit} is {'below' if name == 'joint_lower' else 'above'} "
                    f"the model file's limit {file_values[k]:.6g} {unit} of {arm.joint_names[k]}; "
                    "limits may tighten the file's joint limits, not widen them"
                )
        merged[name] = None if np.all(np.isinf(values)) else values
    return merged


def _check_start_inside(scenario: Scenario, arm: MultibodyArm, limits: dict[str, np.ndarray | None]) -> None:
    """The start inside the joint position limits of the model file (the schema checks the scenario's own)."""
    theta = np.asarray(scenario.initial_configuration, float)[scenario.geometry.layout.arm]
    lower, upper = limits["joint_lower"], limits["joint_upper"]
    lower = np.full(len(theta), -np.inf) if lower is None else lower
    upper = np.full(len(theta), np.inf) if upper is None else upper
    for k in np.flatnonzero((theta < lower) | (theta > upper))[:1]:
        unit = _joint_unit(arm, int(k))
        raise ScenarioError(
            f"initial_configuration: {arm.joint_names[k]} starts at {theta[k]:.6g} {unit}, outside the model "
            f"file's limits [{lower[k]:.6g}, {upper[k]:.6g}] {unit}"
        )


#: The names of :class:`~roverarm_drake.model.multibody_arm.MultibodyArm`'s arguments in a scenario's ``robot.arm``.
_ARM_FIELDS = {"model_file": "file"}


def build_robot(scenario: Scenario) -> RoverArm:
    """The robot a scenario names: its ``geometry``, or, for an arm of a model file (``robot.arm: !ModelArm``),
    the drive with the :class:`~roverarm_drake.model.multibody_arm.MultibodyArm` read from that file.

    Raises:
        ScenarioError: one line naming the field of ``robot.arm``: a file that is missing or does not parse,
            an unknown package, frame or joint (listing the model's), a joint that cannot be controlled.
    """
    arm = scenario.model_arm
    if arm is None:
        return scenario.geometry
    mount = arm.mount or MountConfig()
    try:
        model = MultibodyArm(
            arm.file,
            arm.base_frame,
            arm.tip_frame,
            arm.joints,
            packages=arm.packages,
            tip_offset=arm.tip_offset,
            locked=arm.locked,
            mount=RigidTransform(RollPitchYaw(mount.rpy), mount.xyz),
            tip_task=arm.tip_task,
            tip_axis=arm.tip_axis,
        )
    except ValueError as error:
        name, _, message = str(error).partition(": ")
        raise ScenarioError(f"robot.arm.{_ARM_FIELDS.get(name, name)}: {message}") from None
    return RoverArm(scenario.drive, model)


def _check_tasks_on(scenario: Scenario, robot: RoverArm) -> None:
    """The checks of the extra tasks that need the arm's kinematics, on the arm of a model file."""
    for prefix, tasks in [
        ("", scenario.extra_tasks),
        *((f"phases[{k}].", p.extra_tasks) for k, p in enumerate(scenario.phases)),
    ]:
        for k, task in enumerate(tasks or []):
            try:
                task.validate(robot)
            except ValueError as error:
                raise ScenarioError(f"{prefix}extra_tasks[{k}]: {str(error).removeprefix('extra_tasks: ')}") from None
    check_tasks_defined_at_start(scenario, robot)


def check_regular_start(scenario: Scenario, robot: RoverArm | None = None) -> None:
    """With ``W_v = 0`` and no singularity-robust damping, ``J`` must be regular at the start
    (of ``robot``, the scenario's ``geometry`` when None).

    Raises:
        ScenarioError: one line naming ``initial_configuration``.
    """
    weights = scenario.weights
    if any(weights.rover_rates) or any(weights.arm_rates) or scenario.controller.singularity_robust is not None:
        return
    law = ConfigurationControlLaw(robot or scenario.geometry, scenario.tasks)
    jacobian = law.jacobian(np.asarray(scenario.initial_configuration, float))
    try:
        ratio = hadamard_ratio(jacobian)
    except ZeroDivisionError:  # a row of zeros
        ratio = 0.0
    if ratio < law.singular_tolerance:
        determinant = RateSolution(np.zeros(jacobian.shape[1]), jacobian).jacobian_determinant
        raise ScenarioError(
            f"initial_configuration: J is singular at the start (det J = {determinant:.3g}) and W_v = 0; "
            "move the arm tip off the rover's lateral axis, add rover_rates / arm_rates damping "
            "or controller.singularity_robust"
        )


def check_start_clear(
    scenario: Scenario, robot: RoverArm, geometry: CollisionGeometry, obstacles: tuple[Obstacle, ...]
) -> None:
    """The robot must start outside every obstacle (a signed distance > 0).

    Raises:
        ScenarioError: one line naming ``initial_configuration``, the pair and its distance.
    """
    start = np.asarray(scenario.initial_configuration, float)
    distance, primitive, obstacle = nearest_pair_at(robot, geometry, obstacles, start)
    if not distance > 0:
        raise ScenarioError(
            f"initial_configuration: the robot starts inside obstacle {obstacle} ({primitive} at signed distance "
            f"{distance:.4g} m); move the start or the obstacle"
        )


def make_control_plan(scenario: Scenario, robot: RoverArm | None = None) -> ControlPlan:
    """Resolve the phases of a validated scenario over the union of its tasks.

    This is the planning step: it also runs the checks that need the control law
    (:func:`check_regular_start`), builds the robot of an arm of a model file (:func:`build_robot`) and
    checks the extra tasks on it, and the solver registry (``controller.solver`` names an entry
    of :data:`~roverarm_drake.control.solvers.SOLVERS` that can honour every setting).

    Args:
        scenario: a validated scenario.
        robot: the robot to control instead of the scenario's (:func:`build_robot`; for example the same drive
            with a :class:`~roverarm_drake.model.multibody_arm.MultibodyArm`); its layout must equal the
            scenario's, which sized and checked every vector of the file.

    Raises:
        ScenarioError: one line naming the field (a singular start, an unknown solver, a setting
            the solver cannot honour).
        ValueError: ``robot``'s layout differs from the scenario's.
    """
    geometry = scenario.geometry
    if robot is None:
        robot = build_robot(scenario)
        if scenario.model_arm is not None:
            _check_tasks_on(scenario, robot)
    elif robot.layout != geometry.layout:
        raise ValueError(f"robot: its layout {robot.layout} differs from the scenario's {geometry.layout}")
    check_regular_start(scenario, robot)
    stages: list[tuple[float, list[ExtraTask], MotionConfig, WeightsConfig, list[float]]] = []
    tasks, weights, gains = list(scenario.extra_tasks), scenario.weights, scenario.feedback_gains
    stages.append((0.0, tasks, scenario.motion, weights, gains))
    for phase in scenario.phases:
        tasks = list(phase.extra_tasks) if phase.extra_tasks is not None else tasks
        weights = phase.weights or weights
        gains = phase.feedback_gains if phase.feedback_gains is not None else gains
        stages.append((phase.start_time, tasks, phase.motion, weights, gains))

    union: list[ExtraTask] = []
    for _, stage_tasks, *_ in stages:
        union.extend(task for task in stage_tasks if task not in union)

    layout = robot.with_tasks(len(union))
    constraints, end_effector = layout.constraint_rows, layout.end_effector_rows
    orientation = tip_task_of(robot.arm).orientation_entries  # a pose task's, moved by slerp
    phase_weights, phase_motions = [], []
    for start_time, stage_tasks, motion, stage_weights, stage_gains in stages:
        slots = [union.index(task) for task in stage_tasks]
        stage_layout = robot.with_tasks(len(stage_tasks))
        task_weights = np.zeros(layout.num_rows)
        task_weights[constraints] = stage_weights.nonholonomic if layout.num_constraints else []
        task_weights[end_effector] = stage_weights.end_effector
        row_gains = np.zeros(layout.num_rows)
        row_gains[: end_effector.stop] = stage_gains[: stage_layout.end_effector_rows.stop]
        target = np.zeros(layout.num_tasks)
        target[layout.end_effector] = motion.end_effector_target
        active = np.zeros(layout.num_tasks, bool)
        active[layout.end_effector] = True
        first_row, first_entry = layout.task_rows.start, layout.extra_tasks.start
        for k, slot in enumerate(slots):
            task_weights[first_row + slot] = stage_weights.extra_tasks[k]
            row_gains[first_row + slot] = stage_gains[stage_layout.task_rows.start + k]
            target[first_entry + slot] = motion.extra_task_target[k]
            active[first_entry + slot] = True
        velocity = np.array([*stage_weights.rover_rates, *stage_weights.arm_rates], float)
        phase_weights.append(ControlWeights(velocity, task_weights, row_gains))
        phase_motions.append(PhaseMotion(start_time, motion.duration, target, active, motion.time_scaling, orientation))

    robust = scenario.controller.singularity_robust
    robustness = None if robust is None else SingularityRobustness(robust.threshold, robust.max_damping)
    limits = _rate_limits(scenario, robot)
    phase_weights = tuple(phase_weights)
    try:
        solver_settings = SolverSettings(
            scenario.controller.solver, phase_weights, robustness, limits, layout.constraint_rows
        )
    except SolverSettingsError as error:
        raise ScenarioError(str(error)) from None
    obstacles = tuple(to_obstacle(obstacle, k) for k, obstacle in enumerate(scenario.obstacles))
    collision_geometry = scenario.avoidance.collision_geometry() if obstacles else None
    if obstacles:
        check_start_clear(scenario, robot, collision_geometry, obstacles)
    config = scenario.avoidance
    self_pairs = (
        self_collision_pairs(
            robot, collision_geometry, np.asarray(scenario.initial_configuration, float), config.safety_distance
        )
        if obstacles and config.self_collision != "off"
        else ()
    )
    avoidance = (
        AvoidanceSettings(
            config.safety_distance, config.influence_distance, config.max_weight, config.gain, config.damper_speed
        )
        if obstacles and config.enabled
        else None
    )
    return ControlPlan(
        obstacles=obstacles,
        collision_geometry=collision_geometry,
        avoidance=avoidance,
        self_collision_pairs=self_pairs,
        self_collision_rows=config.self_collision == "rows",
        tasks=tuple(union),
        phase_weights=phase_weights,
        phase_motions=tuple(phase_motions),
        robustness=robustness,
        limits=limits,
        solver=scenario.controller.solver,
        robot=robot,
        sample_period=scenario.controller.sample_period,
        solver_settings=solver_settings,
    )
