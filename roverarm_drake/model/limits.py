"""Rover and arm limits, and the scaling that keeps a command inside them.

A command ``[v, gamma, thetadot]`` that exceeds a rate limit is scaled as a
whole by one factor ``alpha`` in (0, 1], so the motion keeps its direction in
configuration space and hence in task space (as Drake's differential IK does);
only its speed changes. The steering angle does not change under scaling, so
a steering limit clips ``gamma`` (forwards and in reverse). Joint position
limits become rate limits over a look-ahead ``position_horizon``: a joint may
move at most the remaining distance to its limit in that time.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np


@dataclass(frozen=True)
class RateLimits:
    """Limits of the rover and the arm (SI). ``None`` or ``inf`` means no limit.

    Attributes:
        max_speed: largest ``|v|`` (m/s).
        max_steering_angle: largest ``|gamma|`` (rad), below pi/2 (car-like rover).
        max_yaw_rate: largest ``|omega|`` (rad/s) (differential drive).
        max_wheel_speed: largest speed of each driven wheel (rad/s) (differential drive).
        max_joint_rates: largest ``|thetadot_k|`` (rad/s), size n.
        joint_lower, joint_upper: joint position limits (rad), size n.
        position_horizon: look-ahead (s) that turns position limits into rate limits.
    """

    max_speed: float = math.inf
    max_steering_angle: float = math.pi / 2
    max_yaw_rate: float = math.inf
    max_wheel_speed: float = math.inf
    max_joint_rates: np.ndarray | None = None
    joint_lower: np.ndarray | None = None
    joint_upper: np.ndarray | None = None
    position_horizon: float = 0.1

    @property
    def unlimited(self) -> bool:
        """Whether no limit is set (the command passes through unchanged)."""
        return (
            math.isinf(self.max_speed)
            and self.max_steering_angle >= math.pi / 2
            and math.isinf(self.max_yaw_rate)
            and math.isinf(self.max_wheel_speed)
            and self.max_joint_rates is None
            and self.joint_lower is None
            and self.joint_upper is None
        )

    def joint_rate_bounds(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper bounds on ``thetadot`` (rad/s) from the rate and position limits at ``theta``."""
        n = len(theta)
        upper = np.full(n, math.inf) if self.max_joint_rates is None else np.asarray(self.max_joint_rates, float)
        lower = -upper
        if self.joint_upper is not None:
            upper = np.minimum(upper, np.maximum(np.asarray(self.joint_upper) - theta, 0.0) / self.position_horizon)
        if self.joint_lower is not None:
            lower = np.maximum(lower, np.minimum(np.asarray(self.joint_lower) - theta, 0.0) / self.position_horizon)
        return lower, upper


class LimitedCommand(NamedTuple):
    """A command after the limits.

    Attributes:
        command: ``[v, gamma, thetadot]`` inside the limits.
        scaling: the factor ``alpha`` applied to ``v`` and ``thetadot`` (1 when nothing was exceeded).
        steering_clipped: whether ``gamma`` was clipped to the steering limit.
    """

    command: np.ndarray
    scaling: float
    steering_clipped: bool


def command_array(command) -> np.ndarray:
    """A copy of ``command`` to scale: floats, or an object array of ``AutoDiffXd`` kept as such."""
    command = np.asarray(command)
    return np.array(command, dtype=object if command.dtype == object else float)


def scalar_value(x) -> float:
    """The value of an ``AutoDiffXd`` (or a float): for branches decided on values, on any scalar type."""
    return x.value() if hasattr(x, "value") else float(x)


def limit_command(command: np.ndarray, theta: np.ndarray, limits: RateLimits) -> LimitedCommand:
    """Scale ``command = [v, gamma, thetadot]`` by one factor into the rate limits; clip ``gamma``.

    Floats, or ``AutoDiffXd`` entries: the scaling then carries the derivatives of the entry that
    decides it, and a clipped ``gamma`` is the limit, a constant.

    Args:
        command: the solved command.
        theta: the arm joint angles now (rad), for the position limits.
        limits: the limits.
    """
    command = command_array(command)
    speed, arm_rates = command[0], command[2:]
    ratios = [1.0]
    if abs(speed) > limits.max_speed:
        ratios.append(limits.max_speed / abs(speed))
    lower, upper = limits.joint_rate_bounds(theta)
    for rate, low, high in zip(arm_rates, lower, upper, strict=True):
        if rate > high:
            ratios.append(high / rate)
        elif rate < low:
            ratios.append(low / rate)
    scaling = max(0.0, min(ratios))
    command[0] *= scaling
    command[2:] *= scaling
    clipped = abs(command[1]) > limits.max_steering_angle
    if clipped:
        command[1] = math.copysign(limits.max_steering_angle, scalar_value(command[1])) + 0.0 * command[1]
    return LimitedCommand(command, scaling, bool(clipped))
