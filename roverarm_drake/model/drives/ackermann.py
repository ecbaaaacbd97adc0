"""The car-like rover of the paper: front-wheel drive and steering at P, rear axle at R, ``l`` behind P.

Command ``[v, gamma, thetadot]``: eq. 8 (``qdot`` from the controls) and eq. 9 generalised to reverse
driving (the controls from the solved ``qdot``); one no-slip row ``[sin phi, -cos phi, l, 0..]``;
its limits :class:`AckermannLimits` (``max_speed``, ``max_steering_angle``). At rest, and on a reversal slower than
``DIRECTION_SWITCH_SPEED``, the controller's memory holds ``gamma`` and the driving direction.

(No ``from __future__ import annotations``: the YAML loader reads the field types.)
"""

import functools
import math
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from roverarm_drake.model.drives import (
    DIRECTION_SWITCH_SPEED,
    HEADING,
    DriveModel,
    X,
    Y,
    lever_row,
    planar_axes,
    register_drive,
)
from roverarm_drake.model.limits import (
    DriveLimits,
    LimitCheck,
    LimitedCommand,
    RateLimits,
    command_array,
    scalar_value,
)

_REQUIRED = {"required": True}
#: Sides of the polygon that stands for the speed circle in the QP.
SPEED_POLYGON_SIDES = 8


def configuration_rate_from_command(phi, command: np.ndarray, rover_length: float) -> np.ndarray:
    """``qdot`` from the command ``[v, gamma, thetadot_1..n]``: eq. 8 for the rover, the arm rates as they are.

    What the kinematic plant integrates (one array from scalars: it runs at every derivative).
    A float command takes the scalar ``math`` path; an object array (``AutoDiffXd``,
    ``Expression``) the same formula in numpy, with ``qdot`` of that type.
    """
    if command.dtype != np.float64:
        speed, steering_angle = command[0], command[1]
        heading = phi + steering_angle
        rover = [speed * np.cos(heading), speed * np.sin(heading), speed * np.sin(steering_angle) / rover_length]
        return np.array([*rover, *command[2:]], dtype=object)
    speed, steering_angle, *arm_rates = command.tolist()
    return np.array((*_rover_rates(phi, speed, steering_angle, rover_length), *arm_rates))


def rover_rates_from_controls(phi: float, speed: float, steering_angle: float, rover_length: float) -> np.ndarray:
    """Eq. 8: ``[xdot_f, ydot_f, phidot]`` from front-wheel speed ``v`` (m/s) and steering ``gamma`` (rad)."""
    return np.array(_rover_rates(phi, speed, steering_angle, rover_length))


def _rover_rates(phi: float, speed: float, steering_angle: float, rover_length: float) -> tuple[float, float, float]:
    heading = phi + steering_angle
    return (
        speed * math.cos(heading),
        speed * math.sin(heading),
        speed * math.sin(steering_angle) / rover_length,
    )


def controls_from_rover_rates(
    phi: float,
    rover_rates: np.ndarray,
    rover_length: float,
    previous_steering_angle: float = 0.0,
    speed_deadband: float = 1e-9,
) -> tuple[float, float]:
    """Front-wheel speed ``v`` and steering ``gamma`` for rover rates (eq. 9, generalised).

    The rates the rover can make, for heading ``phi``, are ``s a + w n_`` for P
    (``a`` the main axis, ``n_`` the lateral axis) with ``phidot = w / l``.
    The solved rates need not lie exactly in that set, so ``w`` is the
    nearest feasible one in the metric ``(xdot_f, ydot_f, l phidot)``: the
    mean of P's lateral speed and ``l phidot``. Then ``v cos gamma = s`` and
    ``v sin gamma = w`` with ``gamma`` in (-pi/2, pi/2]:
    ``v < 0`` drives backwards. Below ``speed_deadband`` (m/s) the rover is at
    rest, ``v = 0`` and ``gamma`` keeps ``previous_steering_angle``.

    Args:
        phi: heading (rad).
        rover_rates: ``[xdot_f, ydot_f, phidot]``; only the first three entries are read, so a
            whole ``qdot`` may be passed.
        rover_length: ``l`` (m).
        previous_steering_angle: ``gamma`` to keep at rest (rad).
        speed_deadband: speed below which the rover is at rest (m/s).

    Returns:
        ``(v, gamma)`` in m/s and rad.
    """
    rover_rates = np.asarray(rover_rates)
    if rover_rates.dtype == object:
        return _controls_any_scalar(phi, rover_rates, rover_length, previous_steering_angle, speed_deadband)
    # One list (cheaper than three numpy scalars): the same floats.
    values = rover_rates.tolist()
    xdot, ydot, phidot = float(values[X]), float(values[Y]), float(values[HEADING])
    return _controls_of_floats(phi, xdot, ydot, phidot, rover_length, previous_steering_angle, speed_deadband)


def _controls_of_floats(
    phi: float,
    xdot: float,
    ydot: float,
    phidot: float,
    rover_length: float,
    previous_steering_angle: float,
    speed_deadband: float,
) -> tuple[float, float]:
    """Eq. 9 of :func:`controls_from_rover_rates` on float rates, in scalar math."""
    cos_phi, sin_phi = math.cos(phi), math.sin(phi)
    forward = xdot * cos_phi + ydot * sin_phi
    lateral = 0.5 * ((-xdot * sin_phi + ydot * cos_phi) + rover_length * phidot)
    magnitude = math.hypot(forward, lateral)
    if magnitude < speed_deadband:
        return 0.0, float(previous_steering_angle)
    if abs(forward) <= 1e-12 * magnitude:
        # Front wheels across the main axis: only gamma = +pi/2 is in the range, v carries the sign.
        return lateral, float(np.pi / 2)
    return math.copysign(magnitude, forward), math.atan(lateral / forward)


def _controls_any_scalar(phi, rover_rates, rover_length, previous_steering_angle, speed_deadband):
    """:func:`controls_from_rover_rates` for ``AutoDiffXd`` entries: the same formula and branches
    (decided on the values), with numpy functions that carry the derivatives."""
    xdot, ydot, phidot = rover_rates[X], rover_rates[Y], rover_rates[HEADING]
    forward = xdot * np.cos(phi) + ydot * np.sin(phi)
    lateral = 0.5 * ((-xdot * np.sin(phi) + ydot * np.cos(phi)) + rover_length * phidot)
    magnitude = np.sqrt(forward * forward + lateral * lateral)
    if magnitude < speed_deadband:
        return 0.0 * magnitude, previous_steering_angle
    if abs(forward) <= 1e-12 * magnitude:
        return lateral, 0.0 * magnitude + np.pi / 2
    return (magnitude if forward > 0 else -magnitude), np.arctan(lateral / forward)


def hold_at_rest(speed, steering, memory) -> tuple:
    """The car-like rover near rest (``|v|`` below ``DIRECTION_SWITCH_SPEED``), from the memory
    ``[last steering angle, driving direction]``: at rest ``gamma`` keeps its last value, and a slow
    reversal waits at ``v = 0``, so that the rover does not chatter between forward and reverse."""
    if not -DIRECTION_SWITCH_SPEED < scalar_value(speed) < DIRECTION_SWITCH_SPEED:
        return speed, steering
    previous_steering, direction = memory[0], scalar_value(memory[1])
    if speed == 0.0 or scalar_value(speed) * direction < 0:
        return (0.0 if isinstance(speed, float) else 0.0 * speed), previous_steering
    return speed, steering


def rear_axle_lateral_speed(phi, rover_rates: np.ndarray, lever: float):
    """Sideways speed of the midpoint R of the axle that cannot slip, positive to the rover's left (m/s).

    It is minus the no-slip residual ``xdot_f sin phi - ydot_f cos phi + c phidot``:
    zero when the wheels on that axle do not slip.
    """
    xdot, ydot, phidot = rover_rates[X], rover_rates[Y], rover_rates[HEADING]
    return -(xdot * np.sin(phi) - ydot * np.cos(phi) + lever * phidot)


def ackermann_front_wheels(
    speed: float, steering_angle: float, rover_length: float, track_width: float
) -> tuple[np.ndarray, np.ndarray]:
    """Steering angles and ground speeds of the left and right front wheels (Ackermann).

    Eq. 8 gives P the velocity ``v (cos gamma, sin gamma)`` in the vehicle frame and
    the rover the rate ``phidot = v sin(gamma) / l``; a front wheel at ``(0, s)``
    (``s = +w/2`` left, ``-w/2`` right) then moves with
    ``(v / l) (l cos gamma - s sin gamma, l sin gamma)``. Each wheel points along
    its own velocity, so neither tyre slips sideways and the rear axle turns
    about the same point (its speed sign flips when it would point backwards).

    Args:
        speed: ``v``, P's speed (m/s).
        steering_angle: ``gamma`` (rad), in (-pi/2, pi/2].
        rover_length: ``l`` (m).
        track_width: lateral distance between the front wheel centres (m).

    Returns:
        ``(angles, speeds)``: ``[left, right]`` steering angles (rad) and ground
        speeds (m/s) of the wheel centres.
    """
    angles, speeds = [], []
    cos_gamma, sin_gamma = math.cos(steering_angle), math.sin(steering_angle)
    lateral = rover_length * sin_gamma
    for offset in (0.5 * track_width, -0.5 * track_width):
        forward = rover_length * cos_gamma - offset * sin_gamma
        direction = -1.0 if forward < 0 else 1.0
        angles.append(math.atan2(lateral * direction, abs(forward)))
        speeds.append(direction * math.hypot(forward, lateral) * speed / rover_length)
    return np.array(angles), np.array(speeds)


@dataclass(frozen=True)
class AckermannLimits(DriveLimits):
    """The car-like rover's limits (SI); the defaults limit nothing.

    Attributes:
        max_speed: largest ``|v|``, the front axle's speed (m/s).
        max_steering_angle: largest ``|gamma|`` (rad), in (0, pi/2).
    """

    max_speed: float = math.inf
    max_steering_angle: float = field(
        default=math.pi / 2, metadata={"open_range": (0.0, math.pi / 2), "range_text": "(0, pi/2) rad"}
    )


def limit_command(command: np.ndarray, theta: np.ndarray, limits: RateLimits) -> LimitedCommand:
    """Scale the car's command ``[v, gamma, thetadot]`` by one factor into the rate limits; clip ``gamma``.

    The steering angle does not change under scaling, so a steering limit clips ``gamma`` (forwards
    and in reverse). Floats, or ``AutoDiffXd`` entries: the scaling then carries the derivatives of
    the entry that decides it, and a clipped ``gamma`` is the limit, a constant.

    Args:
        command: the solved command.
        theta: the arm joint angles now (rad), for the position limits.
        limits: the limits, their drive's an :class:`AckermannLimits` (or None).
    """
    own = limits.drive if limits.drive is not None else _NO_LIMITS
    command = command_array(command)
    speed, arm_rates = command[0], command[2:]
    ratios = [1.0]
    if abs(speed) > own.max_speed:
        ratios.append(own.max_speed / abs(speed))
    ratios += limits.joint_rate_ratios(arm_rates, theta)
    scaling = max(0.0, min(ratios))
    command[0] *= scaling
    command[2:] *= scaling
    clipped = abs(command[1]) > own.max_steering_angle
    if clipped:
        command[1] = math.copysign(own.max_steering_angle, scalar_value(command[1])) + 0.0 * command[1]
    return LimitedCommand(command, scaling, bool(clipped))


_NO_LIMITS = AckermannLimits()


class LeverDrive(DriveModel):
    """A base with one axle that cannot slip sideways, its midpoint R a lever ``c`` behind P along the
    rover's axis: the no-slip row ``[sin phi, -cos phi, c, 0..]`` and the plant's
    ``rear_axle_lateral_speed`` (R's sideways speed)."""

    num_constraints: ClassVar[int] = 1
    plant_outputs: ClassVar[dict[str, int]] = {"rear_axle_lateral_speed": 1}

    @property
    def lever(self) -> float:
        """``c`` of the no-slip row: from R to P along the axis (m)."""
        raise NotImplementedError

    def constraint_rows(self, q: np.ndarray, size: int) -> np.ndarray:
        q = np.asarray(q)
        return lever_row(q[HEADING], self.lever, size, np.result_type(q.dtype, float))[np.newaxis]

    def write_constraint_rows(self, q: np.ndarray, out: np.ndarray) -> None:
        row = out[0]
        phi = q[HEADING]
        row[X], row[Y], row[HEADING] = math.sin(phi), -math.cos(phi), self.lever

    @property
    def constraint_row_norms_squared(self) -> float:
        """``1 + c^2``: the norm of ``[sin phi, -cos phi, c]`` squared."""
        return 1.0 + self.lever**2

    def plant_output(self, name: str, phi, rates: np.ndarray, command: np.ndarray) -> list:
        if name == "rear_axle_lateral_speed":
            return [rear_axle_lateral_speed(phi, rates, self.lever)]
        return super().plant_output(name, phi, rates, command)


@register_drive
@dataclass(unsafe_hash=True)
class Ackermann(LeverDrive):
    """The car-like rover: steered front axle at P, rear axle at R, ``rover_length`` ``l`` (m) apart.

    Eq. 8 and eq. 9 (:func:`configuration_rate_from_command`, :func:`controls_from_rover_rates`);
    limits :class:`AckermannLimits`.
    """

    rover_length: float = field(default=math.nan, metadata=_REQUIRED)

    command_names: ClassVar[tuple[str, ...]] = ("v", "gamma")
    limits_type: ClassVar[type[DriveLimits]] = AckermannLimits
    dimensions: ClassVar[dict[str, bool]] = {"rover_length": False}

    @property
    def label(self) -> str:
        return "car-like rover (robot.rover_length or !Ackermann)"

    @property
    def lever(self) -> float:
        """``l`` (m)."""
        return self.rover_length

    def configuration_rate(self, phi, command: np.ndarray) -> np.ndarray:
        """Eq. 8."""
        return configuration_rate_from_command(phi, command, self.rover_length)

    def configuration_rate_function(self):
        """Eq. 8 (:func:`configuration_rate_from_command`) with this rover's length bound."""
        return functools.partial(configuration_rate_from_command, rover_length=self.rover_length)

    def controls(self, phi, rates: np.ndarray, memory, deadband: float) -> tuple:
        """Eq. 9 (generalised to reverse driving); near rest the memory decides (:func:`hold_at_rest`)."""
        speed, steering = controls_from_rover_rates(phi, rates, self.rover_length, 0.0, deadband)
        return hold_at_rest(speed, steering, memory)

    def float_command(self, phi: float, rates: np.ndarray, memory, deadband: float) -> np.ndarray:
        """The fused float form: qdot read as one list, eq. 9 in scalar math, the memory asked only near
        rest (where :func:`hold_at_rest` reads it), the command built as one array."""
        xdot, ydot, phidot, *arm_rates = rates.tolist()
        speed, steering = _controls_of_floats(phi, xdot, ydot, phidot, self.rover_length, 0.0, deadband)
        if -DIRECTION_SWITCH_SPEED < speed < DIRECTION_SWITCH_SPEED:
            speed, steering = hold_at_rest(speed, steering, memory)
        return np.array([speed, steering, *arm_rates])

    def limit(self, command: np.ndarray, theta: np.ndarray, limits: RateLimits) -> LimitedCommand:
        """One factor on ``v`` and ``thetadot``, ``gamma`` clipped (:func:`limit_command`)."""
        self.own_limits(limits)
        return limit_command(command, theta, limits)

    def limit_checks(self, commands: np.ndarray, limits: RateLimits) -> list[LimitCheck]:
        """``|v|`` against ``max_speed``, ``|gamma|`` against ``max_steering_angle``."""
        own = self.own_limits(limits)
        checks = []
        if math.isfinite(own.max_speed):
            checks.append(LimitCheck("speed", "speed |v|", "m/s", np.abs(commands[:, 0]), own.max_speed))
        if own.max_steering_angle < math.pi / 2:
            steering = np.abs(commands[:, 1])
            checks.append(
                LimitCheck("steering angle", "steering angle |gamma|", "rad", steering, own.max_steering_angle, True)
            )
        return checks

    def solves_both_directions(self, limits: RateLimits) -> bool:
        """With a steering limit the feasible rates are a cone forward and one in reverse."""
        return self.own_limits(limits).max_steering_angle < math.pi / 2

    def rate_constraints(
        self, phi: float, size: int, limits: RateLimits, direction: int
    ) -> tuple[list[np.ndarray], list[float]]:
        """The steering cone ``|w| <= tan(gamma_max) d s`` and the speed polygon around its arc of headings."""
        own = self.own_limits(limits)
        forward, lateral = planar_axes(phi, size)
        rows: list[np.ndarray] = []
        bounds: list[float] = []
        if own.max_steering_angle < math.pi / 2:
            slope = math.tan(own.max_steering_angle)
            rows += [
                -direction * forward,
                lateral - slope * direction * forward,
                -lateral - slope * direction * forward,
            ]
            bounds += [0.0, 0.0, 0.0]
            if math.isfinite(own.max_speed):
                # Tangents to the speed circle across the arc of feasible headings; the few per mil
                # the polygon's corners allow above max_speed are scaled away by limit_command.
                for angle in np.linspace(-own.max_steering_angle, own.max_steering_angle, SPEED_POLYGON_SIDES + 1):
                    rows.append(direction * math.cos(angle) * forward + math.sin(angle) * lateral)
                    bounds.append(own.max_speed)
        elif math.isfinite(own.max_speed):
            rows = [forward, -forward, lateral, -lateral]
            bounds = [own.max_speed] * 4
        return rows, bounds
