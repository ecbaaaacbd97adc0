"""The ``reaching`` generator's ``obstacles`` setting: random upright cylinders near each task's tip line.

``reaching.obstacles: {count, radius, along, lateral, clearance}`` (SI) asks for ``count`` cylinders per
task, each of a radius uniform in ``radius = [low, high]`` (m), its centre on the straight line from the
start tip to the target at a fraction uniform in ``along = [low, high]`` of its length, moved across it
by up to ``lateral`` (m) either way; ``clearance`` (m) is the smallest gap each keeps from the robot's
start and from the target point (:func:`~roverarm_drake.apps.study.reaching.draw_obstacles`). The
keys are checked here, before the fixed keys are read, so that a refusal names the field.
"""

import math
from dataclasses import dataclass, field

#: Most obstacles a task may ask for.
MAX_OBSTACLES = 20


@dataclass
class ReachingObstacles:
    """The ``reaching.obstacles`` setting (SI; module docstring).

    Attributes:
        count: cylinders per task (0: none).
        radius: ``[low, high]`` of each cylinder's radius (m).
        along: ``[low, high]`` of where its centre lies on the start tip's line to the target (fraction
            of the line's length, within [0, 1]).
        lateral: the largest offset of its centre across that line (m).
        clearance: the smallest gap to the robot's start footprint and to the target point (m); at
            least the variants' ``avoidance.safety_distance``.
    """

    count: int = 2
    radius: list[float] = field(default_factory=lambda: [0.03, 0.08])
    along: list[float] = field(default_factory=lambda: [0.3, 0.8])
    lateral: float = 0.05
    clearance: float = 0.05


def _number(value: object) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)


def _pair(raw: dict, key: str, low: float, high: float, strict_low: bool, unit: str) -> str | None:
    """Why ``raw[key]`` is no ``[low, high]`` within the bounds, or None."""
    value = raw.get(key)
    if key not in raw:
        return None
    bound = f"({low:g}" if strict_low else f"[{low:g}"
    allowed = f"[low, high] with {bound}, {high:g}] {unit} and low <= high"
    if not (isinstance(value, list) and len(value) == 2 and all(_number(v) for v in value)):
        return f"reaching.obstacles.{key}: expected {allowed}, got {value!r}"
    a, b = value
    if (a <= low if strict_low else a < low) or b > high or a > b:
        return f"reaching.obstacles.{key}: expected {allowed}, got {value!r}"
    return None


def obstacle_options_error(raw: object) -> str | None:
    """Why the raw ``reaching.obstacles`` mapping is refused (one line naming the field), or None."""
    if raw is None:
        return None
    if not isinstance(raw, dict):
        return f"reaching.obstacles: expected a mapping of count, radius, along, lateral, clearance, got {raw!r}"
    allowed = list(ReachingObstacles.__dataclass_fields__)
    for key in raw:
        if key not in allowed:
            return f"reaching.obstacles.{key}: unknown key (allowed: {', '.join(allowed)})"
    count = raw.get("count", 0)
    if isinstance(count, bool) or not isinstance(count, int) or not 0 <= count <= MAX_OBSTACLES:
        return f"reaching.obstacles.count: expected an integer in [0, {MAX_OBSTACLES}], got {count!r}"
    for key, low, high, strict, unit in (("radius", 0.0, 1.0, True, "m"), ("along", 0.0, 1.0, False, "(fraction)")):
        error = _pair(raw, key, low, high, strict, unit)
        if error is not None:
            return error
    for key in ("lateral", "clearance"):
        if key in raw and not (_number(raw[key]) and 0 <= raw[key] <= 1.0):
            return f"reaching.obstacles.{key}: expected a number in [0, 1] m, got {raw[key]!r}"
    return None


def obstacle_draw_key(options: ReachingObstacles | None) -> tuple | None:
    """The setting as a hashable tuple ``(count, radius, along, lateral, clearance)`` (None: no obstacles)."""
    if options is None or options.count == 0:
        return None
    return (
        int(options.count),
        (float(options.radius[0]), float(options.radius[1])),
        (float(options.along[0]), float(options.along[1])),
        float(options.lateral),
        float(options.clearance),
    )
