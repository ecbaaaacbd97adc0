"""Random reaching tasks, seeded and reproducible, and running many of them.

A reaching task is a random rover (1 to 3 links) that must move its arm tip
by up to 30 cm in x and y, turn by up to 0.5 rad and change each elbow angle
by up to 0.3 rad, with ``W_v = 0`` and a square ``J`` (heading and elbow
angles as extra tasks). :func:`reaching_scenario_yaml` turns one task into
scenario YAML; :func:`random_reaching_task` draws one from a
``random.Random`` (the property tests draw the same fields with hypothesis).
"""

from __future__ import annotations

import os
import random
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass

import numpy as np

from roverarm_drake.kinematics import RoverArmGeometry, end_effector_position
from roverarm_drake.plan import make_control_plan
from roverarm_drake.results import summarize
from roverarm_drake.scenario import ScenarioError, parse_scenario
from roverarm_drake.simulation import simulate

#: Ranges of the random draws (closed intervals).
MAX_LINKS = 3
LINK_LENGTH_RANGE = (0.05, 0.2)
ROVER_LENGTH_RANGE = (0.1, 0.4)
POSITION_RANGE = (-1.0, 1.0)
ANGLE_RANGE = (-2.5, 2.5)
HEADING_OFFSET_RANGE = (-0.5, 0.5)
ELBOW_OFFSET_RANGE = (-0.3, 0.3)
END_EFFECTOR_OFFSET_RANGE = (-0.3, 0.3)

_TEMPLATE = """
robot: {{rover_length: {rover_length!r}, link_lengths: {links}}}
initial_configuration: {q0}
extra_tasks: {tasks}
motion: {{duration: {motion_duration!r}, end_effector_target: {ee_target}, extra_task_target: {task_target}}}
weights: {{rover_rates: [0, 0, 0], arm_rates: {zeros}, nonholonomic: 1, end_effector: [1, 1], extra_tasks: {ones}}}
feedback_gains: {gains}
simulator_config: {{integration_scheme: runge_kutta3, max_step_size: 0.01, accuracy: 1.0e-6, use_error_control: true}}
simulation_duration: {simulation_duration!r}
log_period: 0.05
"""


@dataclass(frozen=True)
class ReachingTask:
    """The random draws of one reaching task.

    Attributes:
        rover_length: ``l`` (m).
        link_lengths: ``l_1 .. l_n`` (m), 1 to 3 links.
        initial_configuration: ``q0 = [x_f, y_f, phi, theta_1..n]`` (m, rad).
        heading_offset: target heading minus the initial one (rad).
        elbow_offsets: for joints 2..n, target elbow angle minus ``pi - theta_k`` at the start (rad).
        end_effector_offset: target tip position minus the initial one (m).
    """

    rover_length: float
    link_lengths: tuple[float, ...]
    initial_configuration: tuple[float, ...]
    heading_offset: float
    elbow_offsets: tuple[float, ...]
    end_effector_offset: tuple[float, float]


def _floats(values: Sequence[float]) -> str:
    """A YAML flow list that round-trips every float exactly."""
    return "[" + ", ".join(repr(float(v)) for v in values) + "]"


def reaching_scenario_yaml(task: ReachingTask, simulation_duration: float = 3.0, motion_duration: float = 1.0) -> str:
    """Scenario YAML for ``task``: heading and elbow angles as extra tasks, ``W_v = 0``, RK3 at 1e-6.

    Args:
        task: the drawn task.
        simulation_duration: simulated time (s).
        motion_duration: ``tau``, the time of the straight-line motion (s).
    """
    n = len(task.link_lengths)
    q0 = np.asarray(task.initial_configuration, float)
    geometry = RoverArmGeometry(task.rover_length, task.link_lengths)
    tasks = ["!RoverHeading {}"] + [f"!ElbowAngle {{joint: {k}}}" for k in range(2, n + 1)]
    heading_target = q0[2] + task.heading_offset
    elbow_targets = [np.pi - q0[2 + k] + offset for k, offset in zip(range(2, n + 1), task.elbow_offsets, strict=True)]
    ee_target = end_effector_position(q0, geometry) + np.asarray(task.end_effector_offset, float)
    return _TEMPLATE.format(
        rover_length=float(task.rover_length),
        links=_floats(task.link_lengths),
        q0=_floats(q0),
        tasks="[" + ", ".join(tasks) + "]",
        motion_duration=float(motion_duration),
        ee_target=_floats(ee_target),
        task_target=_floats([heading_target, *elbow_targets]),
        zeros=[0] * n,
        ones=[1] * n,
        gains=[0, 1, 1, *([1] * n)],
        simulation_duration=float(simulation_duration),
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

    Draws that :func:`~roverarm_drake.scenario.parse_scenario` or the planning step
    (:func:`~roverarm_drake.plan.make_control_plan`: a start where ``J`` is singular) refuse
    are skipped and drawn again, so the same seed always gives the same list.
    """
    rng = random.Random(seed)
    texts: list[str] = []
    while len(texts) < count:
        text = reaching_scenario_yaml(random_reaching_task(rng), simulation_duration)
        try:
            make_control_plan(parse_scenario(text))
        except ScenarioError:
            continue
        texts.append(text)
    return texts


@dataclass(frozen=True)
class SweepOutcome:
    """How one simulation of a sweep ended.

    Attributes:
        success: the run reached its final time.
        targets_reached: every active task ended within tolerance of its target.
        num_steps: integrator steps.
        final_time: last simulated time (s): the scenario's duration, or when the run stopped.
        failure_reason: why it stopped early, or None.
    """

    success: bool
    targets_reached: bool
    num_steps: int
    final_time: float
    failure_reason: str | None = None

    @property
    def failure_kind(self) -> str | None:
        """The reason without time and numbers, e.g. ``singular Jacobian``; None on success."""
        if self.failure_reason is None:
            return None
        return self.failure_reason.split(": ", 1)[-1].split(" (")[0]


def run_reaching_scenario(text: str) -> SweepOutcome:
    """Parse, build and simulate one scenario (the diagram is built in the calling process)."""
    result = simulate(parse_scenario(text), name="sweep")
    targets_reached = bool(summarize(result)["targets_reached"])
    return SweepOutcome(result.completed, targets_reached, result.num_steps, result.final_time, result.stop_reason)


def run_sweep(texts: Sequence[str], max_workers: int = 1) -> list[SweepOutcome]:
    """Simulate every scenario; in this process when ``max_workers`` is 1, else in a process pool.

    Each worker process builds its own diagrams. Outcomes are in the order of ``texts``.
    """
    if max_workers == 1:
        return [run_reaching_scenario(text) for text in texts]
    chunksize = max(1, len(texts) // (4 * max_workers))
    with ProcessPoolExecutor(max_workers=max_workers) as pool:
        return list(pool.map(run_reaching_scenario, texts, chunksize=chunksize))


def default_workers() -> int:
    """All cores: ``os.cpu_count()`` (1 if unknown)."""
    return os.cpu_count() or 1
