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
    """``trajectory.csv``'s columns ``distance_<obstacle>``: the smallest signed distance to each (m); then
    ``distance_self_collision``, that of the robot's own watched pairs, when they are."""
    table = _table(result)
    columns = {f"distance_{o.name}": table[:, k, 0] for k, o in enumerate(result.plan.obstacles)}
    if "self_collision_distance" in result.signals:
        columns["distance_self_collision"] = result.signals["self_collision_distance"][:, 0]
    return columns


def obstacle_metrics(result: SimulationResult) -> dict:
    """Per obstacle (by name): the smallest signed distance to the robot over the logged samples (m), when
    (s), the robot's primitive there and its witness point (m); ``self_collision`` (with the robot's own pairs
    watched): the smallest signed distance of those pairs (m), when (s), the two parts and the pairs' count;
    ``avoidance``: whether the controller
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
    metrics = {}
    own = result.signals.get("self_collision_distance")
    if own is not None and len(times):
        at = int(np.argmin(own[:, 0]))
        metrics["self_collision"] = {
            "min_signed_distance": float(own[at, 0]),
            "time": float(times[at]),
            "robot_parts": [names[int(own[at, 1])], names[int(own[at, 2])]],
            "pairs": len(plan.self_collision_pairs),
        }
    command = result.signals["command"]
    steps = np.abs(np.diff(command, axis=0)).max(axis=0) if len(command) > 1 else np.full(command.shape[1], np.nan)
    return {
        "avoidance": scenario.avoidance.enabled,
        "safety_distance": scenario.avoidance.safety_distance,
        "influence_distance": scenario.avoidance.influence_distance,
        "per_obstacle": per_obstacle,
        "max_command_step": [float(s) for s in steps],
        **metrics,
    }


def smallest_signed_distance(result: SimulationResult) -> float | None:
    """The smallest logged signed distance between the robot and any obstacle (m), None without a logged
    sample."""
    table = _table(result)
    return float(table[:, :, 0].min()) if table.size else None


def collision(result: SimulationResult) -> str | None:
    """A collision, when a logged signed distance fell below zero: the pair, where and when it first did,
    and the deepest; None otherwise."""
    table = _table(result)
    names = _primitive_names(result)
    own = result.signals.get("self_collision_distance")
    if own is not None and np.any(own[:, 0] < 0) and not (len(table) and np.any(table[:, :, 0] < 0)):
        sample = int(np.argwhere(own[:, 0] < 0)[0, 0])
        a, b = (names[int(k)] for k in own[sample, 1:])
        return (
            f"{COLLISION}: {a} touches {b} (self-collision), t = {result.times[sample]:.4g} s (signed distance "
            f"down to {float(own[:, 0].min()):.4g} m)"
        )
    if not len(table) or not np.any(table[:, :, 0] < 0):
        return None
    sample, obstacle = (int(i) for i in np.argwhere(table[:, :, 0] < 0)[0])
    _, primitive, x, y = table[sample, obstacle]
    deepest = float(table[:, :, 0].min())
    return (
        f"{COLLISION}: {names[int(primitive)]} touches {result.plan.obstacles[obstacle].name} at "
        f"({x:.4f}, {y:.4f}) m, t = {result.times[sample]:.4g} s (signed distance down to {deepest:.4g} m)"
    )
