"""A holonomic base (a gantry, mecanum or omni wheels): ``x_P``, ``y_P`` and ``phi`` move freely.

There is no constraint row: the paper's introduction treats such a base as three more joints.
The command is ``[v_x, v_y, omega, thetadot]``: P's velocity in the rover frame (forward and to
the left, m/s) and the yaw rate (rad/s), so ``xdot_P = v_x cos phi - v_y sin phi``,
``ydot_P = v_x sin phi + v_y cos phi``, ``phidot = omega``. Limits (:class:`OmnidirectionalLimits`):
``max_speed`` on P's speed ``|(v_x, v_y)|`` and ``max_yaw_rate``; scaling keeps the motion's direction
as for the other drives.

(No ``from __future__ import annotations``: the YAML loader reads the field types.)
"""

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from roverarm_drake.model.drives import HEADING, DriveModel, X, Y, planar_axes, register_drive, scaled_into
from roverarm_drake.model.limits import DriveLimits, LimitCheck, LimitedCommand, RateLimits, command_array

#: Sides of the polygon that stands for the speed circle in the QP.
SPEED_POLYGON_SIDES = 8


@dataclass(frozen=True)
class OmnidirectionalLimits(DriveLimits):
    """A holonomic base's limits (SI); the defaults limit nothing.

    Attributes:
        max_speed: largest speed of P, ``|(v_x, v_y)|`` (m/s).
        max_yaw_rate: largest ``|omega|`` (rad/s).
    """

    max_speed: float = math.inf
    max_yaw_rate: float = math.inf


@register_drive
@dataclass(unsafe_hash=True)
class Omnidirectional(DriveModel):
    """A holonomic base: P moves in any direction and the base turns about P, with no constraint row."""

    num_constraints: ClassVar[int] = 0
    command_names: ClassVar[tuple[str, ...]] = ("v_x", "v_y", "omega")
    limits_type: ClassVar[type[DriveLimits]] = OmnidirectionalLimits

    @property
    def label(self) -> str:
        return "holonomic base (!Omnidirectional)"

    def configuration_rate(self, phi, command: np.ndarray) -> np.ndarray:
        """``[v_x cos phi - v_y sin phi, v_x sin phi + v_y cos phi, omega, thetadot]`` (any scalar)."""
        if command.dtype != np.float64:
            forward, left, yaw_rate = command[0], command[1], command[2]
            rover = [forward * np.cos(phi) - left * np.sin(phi), forward * np.sin(phi) + left * np.cos(phi), yaw_rate]
            return np.array([*rover, *command[3:]], dtype=object)
        forward, left, yaw_rate, *arm_rates = command.tolist()
        cos_phi, sin_phi = math.cos(phi), math.sin(phi)
        return np.array((forward * cos_phi - left * sin_phi, forward * sin_phi + left * cos_phi, yaw_rate, *arm_rates))

    def controls(self, phi, rates: np.ndarray, memory, deadband: float) -> tuple:
        """P's world velocity turned into the rover frame, and ``phidot`` (no memory needed)."""
        if np.asarray(rates).dtype == object:  # AutoDiffXd
            cos_phi, sin_phi = np.cos(phi), np.sin(phi)
            return (
                rates[X] * cos_phi + rates[Y] * sin_phi,
                -rates[X] * sin_phi + rates[Y] * cos_phi,
                rates[HEADING],
            )
        xdot, ydot = float(rates[X]), float(rates[Y])
        cos_phi, sin_phi = math.cos(phi), math.sin(phi)
        return xdot * cos_phi + ydot * sin_phi, -xdot * sin_phi + ydot * cos_phi, float(rates[HEADING])

    def remembered(self, command, memory) -> tuple:
        """Nothing to remember: a holonomic base has no steering and no driving direction."""
        return memory[0], memory[1]

    def limit(self, command: np.ndarray, theta: np.ndarray, limits: RateLimits) -> LimitedCommand:
        """One factor on the whole command into ``max_speed`` (P's speed), ``max_yaw_rate`` and the joint limits."""
        own = self.own_limits(limits)
        command = command_array(command)
        bounded = (
            (np.sqrt(command[0] * command[0] + command[1] * command[1]), own.max_speed),
            (command[2], own.max_yaw_rate),
        )
        return scaled_into(command, bounded, slice(3, None), theta, limits)

    def limit_checks(self, commands: np.ndarray, limits: RateLimits) -> list[LimitCheck]:
        """P's speed ``|(v_x, v_y)|`` and ``|omega|`` against their limits."""
        own = self.own_limits(limits)
        checks = []
        if math.isfinite(own.max_speed):
            speed = np.hypot(commands[:, 0], commands[:, 1])
            checks.append(LimitCheck("speed", "speed |(v_x, v_y)|", "m/s", speed, own.max_speed))
        if math.isfinite(own.max_yaw_rate):
            checks.append(LimitCheck("yaw rate", "yaw rate |omega|", "rad/s", np.abs(commands[:, 2]), own.max_yaw_rate))
        return checks

    def rate_constraints(
        self, phi: float, size: int, limits: RateLimits, direction: int
    ) -> tuple[list[np.ndarray], list[float]]:
        """P's speed inside a polygon around the speed circle (its sides tangent to it), and ``|omega|``."""
        own = self.own_limits(limits)
        forward, lateral = planar_axes(phi, size)
        rows: list[np.ndarray] = []
        bounds: list[float] = []
        if math.isfinite(own.max_speed):
            for angle in np.linspace(0.0, 2 * math.pi, SPEED_POLYGON_SIDES, endpoint=False):
                rows.append(math.cos(angle) * forward + math.sin(angle) * lateral)
                bounds.append(own.max_speed)
        if math.isfinite(own.max_yaw_rate):
            yaw = np.zeros(size)
            yaw[HEADING] = 1.0
            rows += [yaw, -yaw]
            bounds += [own.max_yaw_rate, own.max_yaw_rate]
        return rows, bounds
