"""Rover and arm limits, and the scaling that keeps a command inside them.

A command that exceeds a rate limit is scaled as a whole by one factor ``alpha`` in (0, 1],
so the motion keeps its direction in configuration space and hence in task space (as Drake's
differential IK does); only its speed changes. Joint position limits become rate limits over a
look-ahead ``position_horizon``: a joint may move at most the remaining distance to its limit in
that time.

:class:`RateLimits` holds the arm's limits and the drive's own: a :class:`DriveLimits` of the
drive's class (``DriveModel.limits_type``, defined in the drive's module beside the drive, with
the drive's ``limit``, ``rate_constraints`` and ``limit_checks`` that read it).
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass
from typing import ClassVar, NamedTuple

import numpy as np


@dataclass(frozen=True)
class DriveLimits:
    """The limits of one drive: a frozen dataclass of floats, one field per ``limits:`` key of the drive.

    A field's default means no limit. Its ``metadata`` tells the schema the values allowed:
    ``{"open_range": (low, high), "range_text": "(0, pi/2) rad"}`` for an open interval, else a
    finite number > 0.
    """

    @classmethod
    def names(cls) -> tuple[str, ...]:
        """The ``limits:`` keys of the drive, in order."""
        return tuple(item.name for item in dataclasses.fields(cls))

    @property
    def unlimited(self) -> bool:
        """Whether every field is at its default (no limit)."""
        return all(getattr(self, item.name) == item.default for item in dataclasses.fields(self))


@dataclass(frozen=True)
class RateLimits:
    """Limits of the rover and the arm (SI). ``None`` or ``inf`` means no limit.

    Attributes:
        drive: the drive's limits (its ``limits_type``), or None for none.
        max_joint_rates: largest ``|thetadot_k|`` (rad/s), size n.
        joint_lower, joint_upper: joint position limits (rad), size n.
        position_horizon: look-ahead (s) that turns position limits into rate limits.
        clamp_joints: the ``dls`` solver clamps a joint that would cross its position or rate limit and
            solves eq. 25 again for the rest (:mod:`roverarm_drake.control.joint_clamping`); False: the whole
            command is scaled into the joint limits with the others.
    """

    drive: DriveLimits | None = None
    max_joint_rates: np.ndarray | None = None
    joint_lower: np.ndarray | None = None
    joint_upper: np.ndarray | None = None
    position_horizon: float = 0.1
    clamp_joints: bool = False

    #: The fields that are the arm's (the ``limits:`` keys besides the drive's).
    arm_fields: ClassVar[tuple[str, ...]] = (
        "max_joint_rates",
        "joint_lower",
        "joint_upper",
        "position_horizon",
        "clamp_joints",
    )

    @property
    def unlimited(self) -> bool:
        """Whether no limit is set (the command passes through unchanged)."""
        return (
            (self.drive is None or self.drive.unlimited)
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

    def joint_rate_ratios(self, arm_rates, theta: np.ndarray) -> list:
        """The factors that bring each arm rate inside its rate and position limits (those exceeded); float arrays
        take the fast path on Python floats (the controller asks at every evaluation), any other scalar
        :meth:`joint_rate_ratios_any_scalar`, the plain form, which ``tests/test_limits.py`` holds equal to it bit
        for bit."""
        if (
            type(arm_rates) is np.ndarray
            and type(theta) is np.ndarray
            and arm_rates.dtype == np.float64
            and theta.dtype == np.float64
        ):
            return self._joint_rate_ratios_of_floats(arm_rates.tolist(), theta.tolist())
        return self.joint_rate_ratios_any_scalar(arm_rates, theta)

    @functools.cached_property
    def _float_bounds(self) -> tuple:
        """``max_joint_rates``, ``joint_upper`` and ``joint_lower`` as lists of floats (None where not set)."""
        return tuple(
            None if values is None else np.asarray(values, float).tolist()
            for values in (self.max_joint_rates, self.joint_upper, self.joint_lower)
        )

    def _joint_rate_ratios_of_floats(self, arm_rates: list[float], theta: list[float]) -> list[float]:
        """:meth:`joint_rate_ratios_any_scalar` on lists of floats: the bounds of :meth:`joint_rate_bounds` joint by
        joint, the same operations on floats."""
        rates, upper_limits, lower_limits = self._float_bounds
        horizon = self.position_horizon
        ratios = []
        for k, (rate, angle) in enumerate(zip(arm_rates, theta, strict=True)):
            high = math.inf if rates is None else rates[k]
            low = -high
            # min(a, b) and max(a, b) written out (a unless b is smaller / larger), as numpy's minimum and maximum.
            if upper_limits is not None:
                room = upper_limits[k] - angle
                bound = (0.0 if room < 0.0 else room) / horizon
                high = bound if bound < high else high
            if lower_limits is not None:
                room = lower_limits[k] - angle
                bound = (0.0 if room > 0.0 else room) / horizon
                low = bound if bound > low else low
            if rate > high:
                ratios.append(high / rate)
            elif rate < low:
                ratios.append(low / rate)
        return ratios

    def joint_rate_ratios_any_scalar(self, arm_rates, theta: np.ndarray) -> list:
        """:meth:`joint_rate_ratios` on any scalar (the plain form)."""
        ratios = []
        lower, upper = self.joint_rate_bounds(theta)
        for rate, low, high in zip(arm_rates, lower, upper, strict=True):
            if rate > high:
                ratios.append(high / rate)
            elif rate < low:
                ratios.append(low / rate)
        return ratios


class LimitCheck(NamedTuple):
    """One limit of a drive checked on a run's logged commands.

    Attributes:
        name: the quantity in a few words (``speed``, ``steering angle``).
        label: the quantity with its symbol, for messages (``speed |v|``).
        unit: its unit.
        values: its value at each sample (>= 0).
        bound: the limit.
        clipped: whether the controller clips the quantity to the bound (an angle) rather than scales it.
    """

    name: str
    label: str
    unit: str
    values: np.ndarray
    bound: float
    clipped: bool = False

    def at_limit(self) -> np.ndarray:
        """The samples where the quantity is at its limit: within 1e-6 of it when clipped, else within a
        factor 1 - 1e-6."""
        if self.clipped:
            return self.values >= self.bound - 1e-6
        return self.values >= (1 - 1e-6) * self.bound


class LimitedCommand(NamedTuple):
    """A command after the limits.

    Attributes:
        command: the drive's controls and the arm rates, inside the limits.
        scaling: the factor ``alpha`` applied to the command (1 when nothing was exceeded).
        steering_clipped: whether an angle of the command (the car's ``gamma``) was clipped to its limit.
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
    if type(x) is float:
        return x  # the controller's float path: no attribute look-up that fails
    return x.value() if hasattr(x, "value") else float(x)
