"""Random reaching tasks, seeded and reproducible: the ``generator: reaching`` base of a sweep.

Two modes (``reaching.mode``):

- ``fixed_tasks``: a random rover (1 to 3 links) must move its arm tip by up to
  30 cm in x and y, turn by up to 0.5 rad and change each elbow angle by up to
  0.3 rad, with ``W_v = 0`` and a square ``J`` (heading and elbow angles as extra
  tasks). :func:`reaching_scenario_yaml` turns one task into scenario YAML;
  :func:`random_reaching_task` draws one from a ``random.Random`` (the property
  tests draw the same fields with hypothesis).
- ``tip_only``: the same random rover must bring its tip to a point drawn
  anywhere in a disc of ``target_radius`` around P (behind the rover, and beyond
  the arm's reach, so that the base must drive); only the tip's target is named,
  and the redundancy goes to the default soft tasks of
  :mod:`roverarm_drake.model.reaching_tasks` (:func:`tip_only_scenario_yaml`,
  :func:`random_tip_only_task`).

In either mode ``reaching.obstacles`` adds upright cylinders near the straight line of the tip's motion
(:func:`draw_obstacles`), drawn after the task from the task's own generator: the same for every variant
of a sample. Each scenario then has ``avoidance: {enabled: false}``; a variant turns it on.
"""

from __future__ import annotations

import dataclasses
import functools
import random
from collections.abc import Sequence

import numpy as np

from roverarm_drake.apps.study.parsed import parse_scenario_once
from roverarm_drake.model.collision import Obstacle, nearest_pair_at
from roverarm_drake.model.kinematics import RoverArmGeometry, end_effector_position
from roverarm_drake.model.reaching_tasks import TIP_ONLY_WEIGHTS, tip_only_soft_tasks
from roverarm_drake.run.plan import make_control_plan
from roverarm_drake.scenario.obstacles_config import AvoidanceConfig, Cylinder, ObstaclePose, to_obstacle
from roverarm_drake.scenario.schema import ScenarioError, parse_scenario

#: Ranges of the random draws (closed intervals).
MAX_LINKS = 3
LINK_LENGTH_RANGE = (0.05, 0.2)
ROVER_LENGTH_RANGE = (0.1, 0.4)
POSITION_RANGE = (-1.0, 1.0)
ANGLE_RANGE = (-2.5, 2.5)
HEADING_OFFSET_RANGE = (-0.5, 0.5)
ELBOW_OFFSET_RANGE = (-0.3, 0.3)
END_EFFECTOR_OFFSET_RANGE = (-0.3, 0.3)
#: The generator's modes: the heading and elbow angles fixed (``J`` square), or the tip's target alone.
MODES = ("fixed_tasks", "tip_only")
#: ``tip_only``: no target nearer to P than this (m): the heading toward a point is undefined on it.
MIN_TARGET_DISTANCE = 0.05
#: Draws in a row that may be refused before a task is given up (a refused draw is drawn again): a
#: singular start is rare, so only settings that refuse every draw reach it.
MAX_DRAWS = 100
#: ``reaching.obstacles``: each cylinder's height (m), standing on the ground: above the arm's plane
#: (``avoidance.arm_height``, 9 cm by default).
OBSTACLE_HEIGHT = 0.3
#: ... and the draws of one cylinder that may be refused before the task is drawn again.
MAX_OBSTACLE_DRAWS = 20

_TEMPLATE = """
robot: {{rover_length: {rover_length!r}, link_lengths: {links}}}
initial_configuration: {q0}
extra_tasks: {tasks}
motion:
  {{duration: {motion_duration!r}, time_scaling: {time_scaling},
   end_effector_target: {ee_target}, extra_task_target: {task_target}}}
weights: {{rover_rates: [0, 0, 0], arm_rates: {zeros}, nonholonomic: 1, end_effector: [1, 1], extra_tasks: {ones}}}
feedback_gains: {gains}
simulator_config: {{integration_scheme: runge_kutta3, max_step_size: 0.01, accuracy: 1.0e-6, use_error_control: true}}
simulation_duration: {simulation_duration!r}
log_period: {log_period!r}
"""


@dataclasses.dataclass(frozen=True)
class ReachingTask:
    """The random draws of one reaching task.

    Attributes:
        rover_length: ``l`` (m).
        link_lengths: ``l_1 .. l_n`` (m), 1 to 3 links.
        initial_configuration: ``q0 = [x_f, y_f, phi, theta_1..n]`` (m, rad).
        heading_offset: target heading minus the initial one (rad).
        elbow_offsets: for joints 2..n, target elbow angle minus ``pi - theta_k`` at the start (rad).
        end_effector_offset: target tip position minus the initial one (m).
        tip_target: ``tip_only``: the tip's target ``[x, y]`` in the world (m); None for ``fixed_tasks``
            (whose heading and elbow offsets the ``tip_only`` mode leaves at 0).
        obstacles: upright cylinders, each ``(x, y, radius)`` of its axis and radius (m); empty: none.
    """

    rover_length: float
    link_lengths: tuple[float, ...]
    initial_configuration: tuple[float, ...]
    heading_offset: float
    elbow_offsets: tuple[float, ...]
    end_effector_offset: tuple[float, float]
    tip_target: tuple[float, float] | None = None
    obstacles: tuple[tuple[float, float, float], ...] = ()


def _floats(values: Sequence[float]) -> str:
    """A YAML flow list that round-trips every float exactly."""
    return "[" + ", ".join(repr(float(v)) for v in values) + "]"


def reaching_scenario_yaml(
    task: ReachingTask,
    simulation_duration: float = 3.0,
    motion_duration: float = 1.0,
    *,
    time_scaling: str = "linear",
    feedback_gain: float = 1.0,
    log_period: float = 0.05,
    sample_period: float | None = None,
) -> str:
    """Scenario YAML for ``task``: heading and elbow angles as extra tasks, ``W_v = 0``, RK3 at 1e-6.

    Args:
        task: the drawn task.
        simulation_duration: simulated time (s).
        motion_duration: ``tau``, the time of the straight-line motion (s).
        time_scaling: ``linear`` or ``quintic`` progress along the line.
        feedback_gain: every entry of ``K`` but the non-holonomic row's (1/s).
        log_period: logging period (s).
        sample_period: the controller's sample period (s), or None for a continuous one.
    """
    n = len(task.link_lengths)
    q0 = np.asarray(task.initial_configuration, float)
    geometry = RoverArmGeometry(task.rover_length, task.link_lengths)
    tasks = ["!RoverHeading {}"] + [f"!ElbowAngle {{joint: {k}}}" for k in range(2, n + 1)]
    heading_target = q0[2] + task.heading_offset
    elbow_targets = [np.pi - q0[2 + k] + offset for k, offset in zip(range(2, n + 1), task.elbow_offsets, strict=True)]
    ee_target = end_effector_position(q0, geometry) + np.asarray(task.end_effector_offset, float)
    text = _TEMPLATE.format(
        rover_length=float(task.rover_length),
        links=_floats(task.link_lengths),
        q0=_floats(q0),
        tasks="[" + ", ".join(tasks) + "]",
        motion_duration=float(motion_duration),
        ee_target=_floats(ee_target),
        task_target=_floats([heading_target, *elbow_targets]),
        zeros=[0] * n,
        ones=[1] * n,
        gains=_floats([0.0, *([feedback_gain] * (n + 2))]),
        simulation_duration=float(simulation_duration),
        time_scaling=time_scaling,
        log_period=float(log_period),
    )
    text += obstacles_yaml(task)
    if sample_period is not None:
        text += f"controller: {{sample_period: {float(sample_period)!r}}}\n"
    return text


_TIP_ONLY_TEMPLATE = """
robot: {{rover_length: {rover_length!r}, link_lengths: {links}}}
initial_configuration: {q0}
extra_tasks: {tasks}
motion:
  {{duration: {motion_duration!r}, time_scaling: {time_scaling},
   end_effector_target: {ee_target}, extra_task_target: {task_target}}}
weights:
  {{rover_rates: {rover_rates}, arm_rates: {arm_rates}, nonholonomic: 1, end_effector: [1, 1],
   extra_tasks: {task_weights}}}
feedback_gains: {gains}
simulator_config: {{integration_scheme: runge_kutta3, max_step_size: 0.02, accuracy: 1.0e-3, use_error_control: true}}
simulation_duration: {simulation_duration!r}
log_period: {log_period!r}
"""


def tip_only_scenario_yaml(
    task: ReachingTask,
    simulation_duration: float = 10.0,
    motion_duration: float = 1.0,
    *,
    time_scaling: str = "linear",
    feedback_gain: float = 1.0,
    log_period: float = 0.05,
    sample_period: float | None = None,
) -> str:
    """Scenario YAML for a ``tip_only`` ``task``: the tip's target and the default soft tasks
    (:func:`~roverarm_drake.model.reaching_tasks.tip_only_soft_tasks`), RK3 at an accuracy of 1e-3 with
    steps up to 20 ms (a tenth of the cost of 1e-6 and 10 ms; the closed loop corrects what the
    integration errs, and each of the first 30 tasks ends within 1 mm of its target either way).

    The arguments are those of :func:`reaching_scenario_yaml`; ``feedback_gain`` is the tip rows' ``K``
    (the soft tasks have their own).
    """
    if task.tip_target is None:
        raise ValueError("tip_only_scenario_yaml: the task has no tip_target (a fixed_tasks draw)")
    n = len(task.link_lengths)
    geometry = RoverArmGeometry(task.rover_length, task.link_lengths)
    soft = tip_only_soft_tasks(geometry, task.tip_target)
    tags = ["!HeadingToward {}"] + ["!Manipulability {}"] * (len(soft.tasks) - 1)
    rates = TIP_ONLY_WEIGHTS.rates
    text = _TIP_ONLY_TEMPLATE.format(
        rover_length=float(task.rover_length),
        links=_floats(task.link_lengths),
        q0=_floats(task.initial_configuration),
        tasks="[" + ", ".join(tags) + "]",
        motion_duration=float(motion_duration),
        time_scaling=time_scaling,
        ee_target=_floats(task.tip_target),
        task_target=_floats(soft.targets),
        rover_rates=_floats([rates] * 3),
        arm_rates=_floats([rates] * n),
        task_weights=_floats(soft.weights),
        gains=_floats([0.0, feedback_gain, feedback_gain, *soft.gains]),
        simulation_duration=float(simulation_duration),
        log_period=float(log_period),
    )
    text += obstacles_yaml(task)
    if sample_period is not None:
        text += f"controller: {{sample_period: {float(sample_period)!r}}}\n"
    return text


def obstacles_yaml(task: ReachingTask) -> str:
    """The scenario's ``obstacles:`` of ``task`` (cylinders ``obstacle_<k>``) and ``avoidance: {enabled: false}``;
    "" without obstacles."""
    if not task.obstacles:
        return ""
    lines = ["obstacles:"]
    for k, (x, y, radius) in enumerate(task.obstacles):
        pose = _floats([x, y, 0.5 * OBSTACLE_HEIGHT])
        lines.append(
            f"  - !Cylinder {{name: obstacle_{k}, radius: {float(radius)!r}, length: {OBSTACLE_HEIGHT!r}, "
            f"pose: {{xyz: {pose}}}}}"
        )
    return "\n".join([*lines, "avoidance: {enabled: false}", ""])


def task_tip_target(task: ReachingTask) -> np.ndarray:
    """The tip's target of ``task`` in the world (m): ``tip_target``, or the start tip plus the offset."""
    if task.tip_target is not None:
        return np.asarray(task.tip_target, float)
    geometry = RoverArmGeometry(task.rover_length, task.link_lengths)
    start = end_effector_position(np.asarray(task.initial_configuration, float), geometry)
    return start + np.asarray(task.end_effector_offset, float)


def _cylinder(name: str, x: float, y: float, radius: float) -> Obstacle:
    config = Cylinder(radius=radius, length=OBSTACLE_HEIGHT, pose=ObstaclePose(xyz=[x, y, 0.5 * OBSTACLE_HEIGHT]))
    return dataclasses.replace(to_obstacle(config, 0), name=name)


def draw_obstacles(
    rng: random.Random, task: ReachingTask, draw: tuple
) -> tuple[tuple[tuple[float, float, float], ...] | None, str]:
    """Upright cylinders for ``task`` from ``rng`` (``draw``: the setting's
    :func:`~roverarm_drake.apps.study.obstacle_options.obstacle_draw_key`), or None and why when one of
    them found no place.

    Each cylinder's radius is uniform in its range, its centre on the straight line from the start tip to
    the target at a uniform fraction of ``along``, moved across the line by a uniform offset within
    ``lateral``. A draw is refused, and drawn again (at most :data:`MAX_OBSTACLE_DRAWS` times a cylinder), when the
    cylinder comes closer than ``clearance`` to the robot at its start (the signed distance of a
    ``SceneGraph``: :func:`~roverarm_drake.model.collision.nearest_pair_at`, with the scenario's default
    collision geometry) or than ``clearance`` plus a link's radius to the target point. Cylinders may
    overlap each other.
    """
    count, radius_range, along_range, lateral, clearance = draw
    geometry = AvoidanceConfig().collision_geometry()
    robot = RoverArmGeometry(task.rover_length, task.link_lengths)
    q0 = np.asarray(task.initial_configuration, float)
    start = end_effector_position(q0, robot)
    target = task_tip_target(task)
    line = target - start
    length = float(np.hypot(*line))
    across = np.array([-line[1], line[0]]) / length if length > 0 else np.zeros(2)
    placed: list[tuple[float, float, float]] = []
    for k in range(count):
        for _ in range(MAX_OBSTACLE_DRAWS):
            radius = rng.uniform(*radius_range)
            centre = start + rng.uniform(*along_range) * line + rng.uniform(-lateral, lateral) * across
            if np.hypot(*(centre - target)) - radius < clearance + geometry.link_radius:
                continue
            cylinder = _cylinder(f"obstacle_{k}", float(centre[0]), float(centre[1]), radius)
            if nearest_pair_at(robot, geometry, [cylinder], q0)[0] < clearance:
                continue
            placed.append((float(centre[0]), float(centre[1]), float(radius)))
            break
        else:
            return None, (
                f"reaching.obstacles: obstacle_{k} found no place {clearance:g} m clear of the start and the target "
                f"in {MAX_OBSTACLE_DRAWS} draws"
            )
    return tuple(placed), ""


def random_tip_only_task(rng: random.Random, target_radius: float) -> ReachingTask:
    """Draw one ``tip_only`` task from ``rng``: the rover and start of :func:`random_reaching_task` (the
    same draws), then the tip's target uniform over the disc of ``target_radius`` (m) around P, less
    the :data:`MIN_TARGET_DISTANCE` around P."""
    task = random_reaching_task(rng)
    distance = np.sqrt(rng.uniform(MIN_TARGET_DISTANCE**2, max(target_radius, MIN_TARGET_DISTANCE) ** 2))
    bearing = rng.uniform(-np.pi, np.pi)  # from the rover's axis
    x, y, heading = task.initial_configuration[:3]
    target = (x + distance * np.cos(heading + bearing), y + distance * np.sin(heading + bearing))
    return dataclasses.replace(
        task,
        heading_offset=0.0,
        elbow_offsets=(0.0,) * len(task.elbow_offsets),
        end_effector_offset=(0.0, 0.0),
        tip_target=(float(target[0]), float(target[1])),
    )


def random_reaching_task(rng: random.Random) -> ReachingTask:
    """Draw one reaching task from ``rng`` (uniform in the module's ranges)."""
    n = rng.randint(1, MAX_LINKS)
    links = tuple(rng.uniform(*LINK_LENGTH_RANGE) for _ in range(n))
    rover_length = rng.uniform(*ROVER_LENGTH_RANGE)
    q0 = (
        rng.uniform(*POSITION_RANGE),
        rng.uniform(*POSITION_RANGE),
        rng.uniform(*ANGLE_RANGE),
        *(rng.uniform(*ANGLE_RANGE) for _ in range(n)),
    )
    return ReachingTask(
        rover_length=rover_length,
        link_lengths=links,
        initial_configuration=q0,
        heading_offset=rng.uniform(*HEADING_OFFSET_RANGE),
        elbow_offsets=tuple(rng.uniform(*ELBOW_OFFSET_RANGE) for _ in range(n - 1)),
        end_effector_offset=(rng.uniform(*END_EFFECTOR_OFFSET_RANGE), rng.uniform(*END_EFFECTOR_OFFSET_RANGE)),
    )


def random_reaching_scenarios(count: int, seed: int = 0, simulation_duration: float = 3.0) -> list[str]:
    """``count`` scenario YAML texts of random reaching tasks that validate, reproducible from ``seed``.

    Draws that :func:`~roverarm_drake.scenario.schema.parse_scenario` refuses (a
    start where ``J`` is singular) are skipped and drawn again, so the same
    seed always gives the same list.

    Raises:
        ScenarioError: :data:`MAX_DRAWS` draws in a row were refused (the last refusal, and that count).
    """
    rng = random.Random(seed)
    texts: list[str] = []
    refused = 0
    while len(texts) < count:
        text = reaching_scenario_yaml(random_reaching_task(rng), simulation_duration)
        try:
            make_control_plan(parse_scenario(text))  # the plan refuses a singular start
        except ScenarioError as error:
            refused += 1
            if refused == MAX_DRAWS:
                raise ScenarioError(f"{error} ({MAX_DRAWS} draws refused in a row)") from None
            continue
        refused = 0
        texts.append(text)
    return texts


#: Tasks kept by :func:`reaching_task_at`: a sweep sends a sample's variants one after the other
#: (``engine.pending_runs`` orders the runs by sample), so they draw it once.
KEPT_TASKS = 8


@functools.lru_cache(maxsize=KEPT_TASKS)
def reaching_task_at(
    seed: int,
    index: int,
    simulation_duration: float = 3.0,
    mode: str = "fixed_tasks",
    target_radius: float = 1.0,
    obstacles: tuple | None = None,
    **options: object,
) -> tuple[ReachingTask, str]:
    """Task ``index`` of the study seeded ``seed``, and its scenario YAML: the same for the same pair, anywhere.

    Each index has its own generator (seeded by ``seed`` and ``index``), which
    draws again while :func:`~roverarm_drake.scenario.schema.parse_scenario` refuses the
    task (a start where ``J`` is singular), so no task depends on another. The last
    few tasks are kept (the variants of a sample ask for the same one).

    Raises:
        ScenarioError: each of :data:`MAX_DRAWS` draws was refused (the last refusal, and that count).

    Args:
        seed: the study's seed.
        index: the task's index.
        simulation_duration: simulated time (s).
        mode: ``fixed_tasks`` or ``tip_only`` (:data:`MODES`); task ``index`` of both has the same rover and
            start (the same draws), unless a draw was refused.
        target_radius: ``tip_only``: the radius of the targets' disc around P (m).
        obstacles: cylinders drawn after the task from its generator (:func:`draw_obstacles`; the setting's
            :func:`~roverarm_drake.apps.study.obstacle_options.obstacle_draw_key`), None: none. A task
            whose cylinders find no place is drawn again.
        **options: further keyword arguments of :func:`reaching_scenario_yaml`.
    """
    rng = random.Random(f"reaching/{seed}/{index}")
    for _ in range(MAX_DRAWS):
        task = random_tip_only_task(rng, target_radius) if mode == "tip_only" else random_reaching_task(rng)
        if obstacles is not None:
            placed, why = draw_obstacles(rng, task, obstacles)
            if placed is None:
                refusal = ScenarioError(why)
                continue
            task = dataclasses.replace(task, obstacles=placed)
        if mode == "tip_only":
            text = tip_only_scenario_yaml(task, simulation_duration, **options)
        else:
            text = reaching_scenario_yaml(task, simulation_duration, **options)
        try:
            make_control_plan(parse_scenario_once(text))  # the plan refuses a singular start
        except ScenarioError as error:
            refusal = error
            continue
        return task, text
    raise ScenarioError(f"{refusal} (each of the {MAX_DRAWS} draws of reaching task {index} was refused)")


def obstacle_gap(task: ReachingTask) -> float:
    """The smallest gap between the straight line from the start tip to the target and an obstacle's
    surface (m; negative where the line crosses one)."""
    start = end_effector_position(
        np.asarray(task.initial_configuration, float), RoverArmGeometry(task.rover_length, task.link_lengths)
    )
    line = task_tip_target(task) - start
    gaps = []
    for x, y, radius in task.obstacles:
        offset = np.array([x, y]) - start
        along = float(np.clip(offset @ line / max(float(line @ line), 1e-300), 0.0, 1.0))
        gaps.append(float(np.hypot(*(offset - along * line))) - radius)
    return min(gaps)


def reaching_parameters(task: ReachingTask) -> dict[str, float | int]:
    """The draws of ``task`` a study bins its success rate by: links, offsets (m, rad); for a ``tip_only``
    task the target's distance from P and its bearing from the rover's axis, ``|bearing|`` (rad); with
    obstacles their smallest gap to the tip's straight line (m, :func:`obstacle_gap`)."""
    parameters = _task_parameters(task)
    if task.obstacles:
        parameters["reaching.obstacle_gap"] = obstacle_gap(task)
    return parameters


def _task_parameters(task: ReachingTask) -> dict[str, float | int]:
    if task.tip_target is not None:
        x, y, heading = task.initial_configuration[:3]
        dx, dy = task.tip_target[0] - x, task.tip_target[1] - y
        bearing = np.arctan2(np.sin(np.arctan2(dy, dx) - heading), np.cos(np.arctan2(dy, dx) - heading))
        return {
            "reaching.num_links": len(task.link_lengths),
            "reaching.target_distance": float(np.hypot(dx, dy)),
            "reaching.target_bearing": float(abs(bearing)),
            "reaching.rover_length": float(task.rover_length),
        }
    return {
        "reaching.num_links": len(task.link_lengths),
        "reaching.end_effector_distance": float(np.hypot(*task.end_effector_offset)),
        "reaching.heading_offset": float(task.heading_offset),
        "reaching.rover_length": float(task.rover_length),
    }
