"""A differential drive: two driven wheels on one axle (midpoint R), the arm mounted at P, ``d`` ahead of R.

Command ``[v, omega, thetadot]``, ``v`` the forward speed of R and ``omega`` the yaw rate:
``xdot_P = v cos phi - d omega sin phi``, ``ydot_P = v sin phi + d omega cos phi``,
``phidot = omega``; one no-slip row ``[sin phi, -cos phi, d, 0..]``; wheel speeds
``(v -/+ omega w / 2) / rho``; limits :class:`DifferentialDriveLimits` (``max_speed``, ``max_yaw_rate``
and ``max_wheel_speed``).

(No ``from __future__ import annotations``: the YAML loader reads the field types.)
"""

import math
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from roverarm_drake.model.drives import HEADING, X, Y, planar_axes, register_drive, scaled_into
from roverarm_drake.model.drives.ackermann import LeverDrive
from roverarm_drake.model.limits import DriveLimits, LimitCheck, LimitedCommand, RateLimits, command_array

_REQUIRED = {"required": True}


@dataclass(frozen=True)
class DifferentialDriveLimits(DriveLimits):
    """A differential drive's limits (SI); the defaults limit nothing.

    Attributes:
        max_speed: largest ``|v|``, R's forward speed (m/s).
        max_yaw_rate: largest ``|omega|`` (rad/s).
        max_wheel_speed: largest speed of each driven wheel (rad/s).
    """

    max_speed: float = math.inf
    max_yaw_rate: float = math.inf
    max_wheel_speed: float = math.inf


@register_drive
@dataclass(unsafe_hash=True)
class DifferentialDrive(LeverDrive):
    """Two driven wheels on one axle (midpoint R), the arm mounted at P, ``axle_offset`` ahead of R.

    Attributes:
        axle_offset: ``d >= 0`` (m), from R to P along the rover's axis; ``d = 0`` turns in place.
        track_width: ``w > 0`` (m), between the wheel centres.
        wheel_radius: ``rho > 0`` (m).
    """

    axle_offset: float = field(default=math.nan, metadata=_REQUIRED)
    track_width: float = field(default=math.nan, metadata=_REQUIRED)
    wheel_radius: float = field(default=math.nan, metadata=_REQUIRED)

    command_names: ClassVar[tuple[str, ...]] = ("v", "omega")
    limits_type: ClassVar[type[DriveLimits]] = DifferentialDriveLimits
    dimensions: ClassVar[dict[str, bool]] = {"axle_offset": True, "track_width": False, "wheel_radius": False}
    plant_outputs: ClassVar[dict[str, int]] = {"rear_axle_lateral_speed": 1, "wheel_speeds": 2}

    @property
    def label(self) -> str:
        return "differential drive"

    @property
    def lever(self) -> float:
        """``d`` (m)."""
        return self.axle_offset

    def configuration_rate(self, phi, command: np.ndarray) -> np.ndarray:
        """``[v cos phi - d omega sin phi, v sin phi + d omega cos phi, omega, thetadot]`` (also for
        object arrays of ``AutoDiffXd`` or ``Expression``)."""
        if command.dtype != np.float64:
            speed, yaw_rate = command[0], command[1]
            offset = self.axle_offset * yaw_rate
            rover = [speed * np.cos(phi) - offset * np.sin(phi), speed * np.sin(phi) + offset * np.cos(phi), yaw_rate]
            return np.array([*rover, *command[2:]], dtype=object)
        speed, yaw_rate, *arm_rates = command.tolist()
        cos_phi, sin_phi = math.cos(phi), math.sin(phi)
        offset = self.axle_offset * yaw_rate
        return np.array((speed * cos_phi - offset * sin_phi, speed * sin_phi + offset * cos_phi, yaw_rate, *arm_rates))

    def controls(self, phi, rates: np.ndarray, memory, deadband: float) -> tuple:
        """``v = xdot_P cos phi + ydot_P sin phi``, ``omega = phidot`` (no memory needed)."""
        if np.asarray(rates).dtype == object:  # AutoDiffXd
            return rates[X] * np.cos(phi) + rates[Y] * np.sin(phi), rates[HEADING]
        return float(rates[X]) * math.cos(phi) + float(rates[Y]) * math.sin(phi), float(rates[HEADING])

    def wheel_speeds(self, speed: float, yaw_rate: float) -> tuple[float, float]:
        """Left and right wheel speeds ``(v -/+ omega w / 2) / rho`` (rad/s)."""
        half = 0.5 * self.track_width * yaw_rate
        return (speed - half) / self.wheel_radius, (speed + half) / self.wheel_radius

    def plant_output(self, name: str, phi, rates: np.ndarray, command: np.ndarray) -> list:
        if name == "wheel_speeds":
            return list(self.wheel_speeds(command[0], command[1]))
        return super().plant_output(name, phi, rates, command)

    def limit(self, command: np.ndarray, theta: np.ndarray, limits: RateLimits) -> LimitedCommand:
        """One factor on the whole command ``[v, omega, thetadot]`` into ``max_speed``, ``max_yaw_rate``,
        ``max_wheel_speed`` and the joint limits: the motion keeps its direction."""
        own = self.own_limits(limits)
        command = command_array(command)
        left, right = self.wheel_speeds(command[0], command[1])
        bounded = (
            (command[0], own.max_speed),
            (command[1], own.max_yaw_rate),
            (left, own.max_wheel_speed),
            (right, own.max_wheel_speed),
        )
        return scaled_into(command, bounded, slice(2, None), theta, limits)

    def limit_checks(self, commands: np.ndarray, limits: RateLimits) -> list[LimitCheck]:
        """``|v|``, ``|omega|`` and each commanded wheel speed against their limits."""
        own = self.own_limits(limits)
        checks = []
        if math.isfinite(own.max_speed):
            checks.append(LimitCheck("speed", "speed |v|", "m/s", np.abs(commands[:, 0]), own.max_speed))
        if math.isfinite(own.max_yaw_rate):
            checks.append(LimitCheck("yaw rate", "yaw rate |omega|", "rad/s", np.abs(commands[:, 1]), own.max_yaw_rate))
        if math.isfinite(own.max_wheel_speed):
            wheels = np.abs(np.array([self.wheel_speeds(v, omega) for v, omega in commands[:, :2]])).reshape(-1, 2)
            for side, column in (("left", 0), ("right", 1)):
                label = f"{side} wheel speed (commanded)"
                checks.append(LimitCheck(f"{side} wheel speed", label, "rad/s", wheels[:, column], own.max_wheel_speed))
        return checks

    def rate_constraints(
        self, phi: float, size: int, limits: RateLimits, direction: int
    ) -> tuple[list[np.ndarray], list[float]]:
        """``|v| <= max_speed``, ``|omega| <= max_yaw_rate``, ``|v -/+ omega w / 2| <= rho max_wheel_speed``."""
        own = self.own_limits(limits)
        forward, _ = planar_axes(phi, size)
        yaw = np.zeros(size)
        yaw[HEADING] = 1.0
        rows: list[np.ndarray] = []
        bounds: list[float] = []
        half = 0.5 * self.track_width
        for row, bound in (
            (forward, own.max_speed),
            (yaw, own.max_yaw_rate),
            (forward - half * yaw, self.wheel_radius * own.max_wheel_speed),
            (forward + half * yaw, self.wheel_radius * own.max_wheel_speed),
        ):
            if math.isfinite(bound):
                rows += [row, -row]
                bounds += [bound, bound]
        return rows, bounds
