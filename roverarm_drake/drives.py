"""Drive models: how the rover's base moves, as one protocol and two models.

Seraji's framework covers any base whose no-slip condition is one row of ``J``. Both models
here have the row ``[sin phi, -cos phi, c, 0 .. 0]``, with ``c`` the distance from the
midpoint R of the axle that cannot slip sideways to the arm's mount P
(:attr:`DriveModel.lever`): the rover length ``l`` of the car-like rover, the axle offset
``d`` of a differential drive. What differs is the command and its conversions:

- :class:`Ackermann`: ``[v, gamma, thetadot]``, eq. 8 and eq. 9 (front-wheel speed and
  steering angle); at rest and on a slow reversal the controller's memory holds ``gamma``.
- :class:`DifferentialDrive`: ``[v, omega, thetadot]`` with ``v`` the forward speed of R and
  ``omega`` the yaw rate; ``xdot_P = v cos phi - d omega sin phi``,
  ``ydot_P = v sin phi + d omega cos phi``, ``phidot = omega``; the wheel speeds are
  ``(v -/+ omega w / 2) / rho``.

Each class's name is its YAML tag (``robot.drive: !DifferentialDrive {...}``). This module
imports no scenario schema and no systems. (No ``from __future__ import annotations``: the
YAML loader reads the field types.)
"""

import math
from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np

from roverarm_drake.kinematics import (
    RoverArmGeometry,
    configuration_rate_from_command,
    controls_from_rover_rates,
)
from roverarm_drake.limits import LimitedCommand, RateLimits, limit_command

_REQUIRED = {"required": True}


@runtime_checkable
class DriveModel(Protocol):
    """What the plant, the controller and the QP need to know about the base."""

    #: Names of the two rover entries of the command (``("v", "gamma")``, ``("v", "omega")``).
    command_names: tuple[str, str]
    #: Whether the command holds a steering angle that the controller's memory keeps at rest.
    steers: bool

    @property
    def lever(self) -> float:
        """``c`` of the no-slip row ``[sin phi, -cos phi, c, 0..]``: from R to P along the axis (m)."""

    def configuration_rate(self, phi: float, command: np.ndarray) -> np.ndarray:
        """``qdot`` from the command (eq. 8 or its analogue), the arm rates as they are."""

    def controls(self, phi: float, rates: np.ndarray, deadband: float) -> tuple[float, float]:
        """The two rover entries of the command for the rover rates ``qdot[:3]`` (eq. 9 or its analogue)."""

    def limit(self, command: np.ndarray, theta: np.ndarray, limits: RateLimits) -> LimitedCommand:
        """Scale the command into the drive's and the arm's limits, keeping its direction."""

    def rate_constraints(
        self, phi: float, size: int, limits: RateLimits, direction: int
    ) -> tuple[list[np.ndarray], list[float]]:
        """Rows ``a`` and bounds ``b`` of the QP's inequalities ``a . qdot <= b`` from the rover limits."""

    def solves_both_directions(self, limits: RateLimits) -> bool:
        """Whether the feasible rover rates are two cones, one per driving direction (the QP solves both)."""


def _axes(phi: float, size: int) -> tuple[np.ndarray, np.ndarray]:
    """Rows that take the forward and the lateral speed of P out of ``qdot``."""
    forward, lateral = np.zeros(size), np.zeros(size)
    forward[:2] = [math.cos(phi), math.sin(phi)]
    lateral[:2] = [-math.sin(phi), math.cos(phi)]
    return forward, lateral


#: Sides of the polygon that stands for the speed circle in the QP.
SPEED_POLYGON_SIDES = 8


@dataclass(unsafe_hash=True)
class Ackermann:
    """The car-like rover: steered front axle at P, rear axle at R, ``rover_length`` ``l`` (m) apart.

    Eq. 8 and eq. 9 (:func:`~roverarm_drake.kinematics.configuration_rate_from_command`,
    :func:`~roverarm_drake.kinematics.controls_from_rover_rates`); limits ``max_speed`` and
    ``max_steering_angle``.
    """

    rover_length: float = field(default=math.nan, metadata=_REQUIRED)

    command_names = ("v", "gamma")
    steers = True

    @property
    def lever(self) -> float:
        """``l`` (m)."""
        return self.rover_length

    def configuration_rate(self, phi: float, command: np.ndarray) -> np.ndarray:
        """Eq. 8."""
        return configuration_rate_from_command(phi, command, self.rover_length)

    def controls(self, phi: float, rates: np.ndarray, deadband: float) -> tuple[float, float]:
        """Eq. 9 (generalised to reverse driving), ``gamma = 0`` at rest (the controller's memory decides)."""
        return controls_from_rover_rates(phi, rates, self.rover_length, 0.0, deadband)

    def limit(self, command: np.ndarray, theta: np.ndarray, limits: RateLimits) -> LimitedCommand:
        """:func:`~roverarm_drake.limits.limit_command`: one factor on ``v`` and ``thetadot``, ``gamma`` clipped."""
        return limit_command(command, theta, limits)

    def solves_both_directions(self, limits: RateLimits) -> bool:
        """With a steering limit the feasible rates are a cone forward and one in reverse."""
        return limits.max_steering_angle < math.pi / 2

    def rate_constraints(
        self, phi: float, size: int, limits: RateLimits, direction: int
    ) -> tuple[list[np.ndarray], list[float]]:
        """The steering cone ``|w| <= tan(gamma_max) d s`` and the speed polygon around its arc of headings."""
        forward, lateral = _axes(phi, size)
        rows: list[np.ndarray] = []
        bounds: list[float] = []
        if limits.max_steering_angle < math.pi / 2:
            slope = math.tan(limits.max_steering_angle)
            rows += [
                -direction * forward,
                lateral - slope * direction * forward,
                -lateral - slope * direction * forward,
            ]
            bounds += [0.0, 0.0, 0.0]
            if math.isfinite(limits.max_speed):
                # Tangents to the speed circle across the arc of feasible headings; the few per mil
                # the polygon's corners allow above max_speed are scaled away by limit_command.
                for angle in np.linspace(
                    -limits.max_steering_angle, limits.max_steering_angle, SPEED_POLYGON_SIDES + 1
                ):
                    rows.append(direction * math.cos(angle) * forward + math.sin(angle) * lateral)
                    bounds.append(limits.max_speed)
        elif math.isfinite(limits.max_speed):
            rows = [forward, -forward, lateral, -lateral]
            bounds = [limits.max_speed] * 4
        return rows, bounds


@dataclass(unsafe_hash=True)
class DifferentialDrive:
    """Two driven wheels on one axle (midpoint R), the arm mounted at P, ``axle_offset`` ahead of R.

    Attributes:
        axle_offset: ``d >= 0`` (m), from R to P along the rover's axis; ``d = 0`` turns in place.
        track_width: ``w > 0`` (m), between the wheel centres.
        wheel_radius: ``rho > 0`` (m).
    """

    axle_offset: float = field(default=math.nan, metadata=_REQUIRED)
    track_width: float = field(default=math.nan, metadata=_REQUIRED)
    wheel_radius: float = field(default=math.nan, metadata=_REQUIRED)

    command_names = ("v", "omega")
    steers = False

    @property
    def lever(self) -> float:
        """``d`` (m)."""
        return self.axle_offset

    def configuration_rate(self, phi: float, command: np.ndarray) -> np.ndarray:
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

    def controls(self, phi: float, rates: np.ndarray, deadband: float) -> tuple[float, float]:
        """``v = xdot_P cos phi + ydot_P sin phi``, ``omega = phidot`` (``deadband`` is not needed: no memory)."""
        if np.asarray(rates).dtype == object:  # AutoDiffXd
            return rates[0] * np.cos(phi) + rates[1] * np.sin(phi), rates[2]
        return float(rates[0]) * math.cos(phi) + float(rates[1]) * math.sin(phi), float(rates[2])

    def wheel_speeds(self, speed: float, yaw_rate: float) -> tuple[float, float]:
        """Left and right wheel speeds ``(v -/+ omega w / 2) / rho`` (rad/s)."""
        half = 0.5 * self.track_width * yaw_rate
        return (speed - half) / self.wheel_radius, (speed + half) / self.wheel_radius

    def limit(self, command: np.ndarray, theta: np.ndarray, limits: RateLimits) -> LimitedCommand:
        """One factor on the whole command ``[v, omega, thetadot]`` into ``max_speed``, ``max_yaw_rate``,
        ``max_wheel_speed`` and the joint limits: the motion keeps its direction."""
        command = np.array(command, dtype=float)
        ratios = [1.0]
        left, right = self.wheel_speeds(command[0], command[1])
        for value, bound in (
            (command[0], limits.max_speed),
            (command[1], limits.max_yaw_rate),
            (left, limits.max_wheel_speed),
            (right, limits.max_wheel_speed),
        ):
            if abs(value) > bound:
                ratios.append(bound / abs(value))
        lower, upper = limits.joint_rate_bounds(theta)
        for rate, low, high in zip(command[2:], lower, upper, strict=True):
            if rate > high:
                ratios.append(high / rate)
            elif rate < low:
                ratios.append(low / rate)
        scaling = max(0.0, min(ratios))
        return LimitedCommand(command * scaling, scaling, False)

    def solves_both_directions(self, limits: RateLimits) -> bool:
        """No steering cone: one convex set of rates."""
        return False

    def rate_constraints(
        self, phi: float, size: int, limits: RateLimits, direction: int
    ) -> tuple[list[np.ndarray], list[float]]:
        """``|v| <= max_speed``, ``|omega| <= max_yaw_rate``, ``|v -/+ omega w / 2| <= rho max_wheel_speed``."""
        forward, _ = _axes(phi, size)
        yaw = np.zeros(size)
        yaw[2] = 1.0
        rows: list[np.ndarray] = []
        bounds: list[float] = []
        half = 0.5 * self.track_width
        for row, bound in (
            (forward, limits.max_speed),
            (yaw, limits.max_yaw_rate),
            (forward - half * yaw, self.wheel_radius * limits.max_wheel_speed),
            (forward + half * yaw, self.wheel_radius * limits.max_wheel_speed),
        ):
            if math.isfinite(bound):
                rows += [row, -row]
                bounds += [bound, bound]
        return rows, bounds


#: The drive models a scenario can name (``robot.drive``), by YAML tag.
DRIVE_TYPES = (Ackermann, DifferentialDrive)


def drive_of(geometry: RoverArmGeometry) -> DriveModel:
    """The geometry's drive: its ``drive``, or the car-like rover of its ``rover_length``."""
    return geometry.drive if geometry.drive is not None else Ackermann(geometry.rover_length)


def geometry_on(drive: DriveModel, link_lengths: tuple[float, ...] | list[float]) -> RoverArmGeometry:
    """A :class:`~roverarm_drake.kinematics.RoverArmGeometry` of an arm on ``drive`` (its lever as the length)."""
    return RoverArmGeometry(drive.lever, tuple(link_lengths), drive)
