"""What a run with obstacles adds to its results: the smallest signed distance to each obstacle and when,
the largest step of the command from one logged sample to the next, and a collision as a failure."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from roverarm_drake.model.collision import collision_primitives
from roverarm_drake.systems.obstacle_distances import ENTRIES_PER_OBSTACLE

if TYPE_CHECKING:
    from roverarm_drake.run.simulation import SimulationResult

#: The failure kind of a run whose signed distance to an obstacle fell below zero.
COLLISION = "collision"


def _table(result: SimulationResult) -> np.ndarray:
    """The logged ``obstacle_distances``: shape (samples, obstacles, [d, primitive, x, y])."""
    logged = result.signals["obstacle_distances"]
    return logged.reshape(len(logged), -1, ENTRIES_PER_OBSTACLE)


def _primitive_names(result: SimulationResult) -> list[str]:
    return [p.name for p in collision_primitives(result.plan.robot, result.plan.collision_geometry)]


def obstacle_distance_columns(result: SimulationResult) -> dict[str, np.ndarray]:
    """``trajectory.csv``'s columns ``distance_<obstacle>``: the smallest signed distance to each (m)."""
    table = _table(result)
    return {f"distance_{o.name}": table[:, k, 0] for k, o in enumerate(result.plan.obstacles)}


def obstacle_metrics(result: SimulationResult) -> dict:
    """Per obstacle (by name): the smallest signed distance to the robot over the logged samples (m), when
    (s), the robot's primitive there and its witness point (m); ``avoidance``: whether the controller
    avoided them, with the safety and influence distances; ``max_command_step``: the largest change of each
    command entry from one logged sample to the next (the command's unit)."""
    plan, table, times = result.plan, _table(result), result.times
    names = _primitive_names(result)
    per_obstacle = {}
    for k, obstacle in enumerate(plan.obstacles):
        if not len(times):
            per_obstacle[obstacle.name] = None
            continue
        at = int(np.argmin(table[:, k, 0]))
        distance, primitive, x, y = table[at, k]
        per_obstacle[obstacle.name] = {
            "min_signed_distance": float(distance),
            "time": float(times[at]),
            "robot_part": names[int(primitive)],
            "point": [float(x), float(y)],
        }
    scenario = result.scenario
    command = result.signals["command"]
    steps = np.abs(np.diff(command, axis=0)).max(axis=0) if len(command) > 1 else np.full(command.shape[1], np.nan)
    return {
        "avoidance": scenario.avoidance.enabled,
        "safety_distance": scenario.avoidance.safety_distance,
        "influence_distance": scenario.avoidance.influence_distance,
        "per_obstacle": per_obstacle,
        "max_command_step": [float(s) for s in steps],
    }


def collision(result: SimulationResult) -> str | None:
    """A collision, when a logged signed distance fell below zero: the pair, where and when it first did,
    and the deepest; None otherwise."""
    table = _table(result)
    if not len(table) or not np.any(table[:, :, 0] < 0):
        return None
    names = _primitive_names(result)
    sample, obstacle = (int(i) for i in np.argwhere(table[:, :, 0] < 0)[0])
    _, primitive, x, y = table[sample, obstacle]
    deepest = float(table[:, :, 0].min())
    return (
        f"{COLLISION}: {names[int(primitive)]} touches {result.plan.obstacles[obstacle].name} at "
        f"({x:.4f}, {y:.4f}) m, t = {result.times[sample]:.4g} s (signed distance down to {deepest:.4g} m)"
    )
