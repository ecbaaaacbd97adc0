"""Drive models: what differs between rover bases, behind one interface, and the registry that finds them.

A drive model owns its base's share of every layer: the number of base coordinates and its
constraint rows of ``J`` (the no-slip row of a car-like rover or a differential drive, none for
a holonomic base), its command and the conversions between command and ``qdot``, the memory its
command needs, its limits (a :class:`~roverarm_drake.model.limits.DriveLimits` of its own, whose
fields are the ``limits:`` keys that belong to it), the scaling into them, its rate constraints for
the QP, the checks of a run against them and the plant outputs it declares. Each drive is one
module of this package, whose class registers itself with :func:`register_drive`; the schema, the
plan, the builders and the multibody bases find a drive by its type through :data:`DRIVES`.

The drives here: :class:`~roverarm_drake.model.drives.ackermann.Ackermann` (the paper's car-like
rover), :class:`~roverarm_drake.model.drives.differential_drive.DifferentialDrive` and
:class:`~roverarm_drake.model.drives.omnidirectional.Omnidirectional`. docs/development.md shows
how to add one.
"""

from __future__ import annotations

import abc
import dataclasses
import math
from collections.abc import Callable, Sequence
from typing import Any, ClassVar, TypeVar

import numpy as np

from roverarm_drake.model.layout import Layout
from roverarm_drake.model.limits import DriveLimits, LimitCheck, LimitedCommand, RateLimits, scalar_value

#: Every drive's base pose ``[x_P, y_P, phi]``: indices in ``q``.
X, Y, HEADING = Layout.x, Layout.y, Layout.heading
#: A reversal of the driving direction needs a forward speed of at least this much (m/s): slower
#: corrections wait in the current direction instead of reversing the rover back and forth near v = 0.
DIRECTION_SWITCH_SPEED = 1e-3

#: The controller's memory of a drive's command: ``[last steering angle, driving direction]``.
INITIAL_MEMORY = (0.0, 1.0)


class DriveModel(abc.ABC):
    """What the plant, the controller, the QP and the outputs need to know about one base.

    Class attributes:
        num_coordinates: base coordinates at the front of ``q`` (``x_P, y_P, phi`` for every drive here).
        num_constraints: the drive's constraint rows at the top of ``J``.
        command_names: names of the drive's entries of the command, in order.
        limits_type: the drive's limits (a frozen :class:`DriveLimits` dataclass in the drive's module).
        limit_names: the ``limits:`` keys that belong to this drive (besides the arm's): the fields of
            ``limits_type``, set from it.
        dimensions: the drive's lengths (its dataclass fields, m), name -> whether 0 is allowed; the
            schema checks each is finite and positive (or >= 0).
        plant_outputs: the kinematic plant's outputs this drive adds, name -> size.
    """

    num_coordinates: ClassVar[int] = 3
    num_constraints: ClassVar[int]
    command_names: ClassVar[tuple[str, ...]]
    limits_type: ClassVar[type[DriveLimits]]
    limit_names: ClassVar[tuple[str, ...]]
    dimensions: ClassVar[dict[str, bool]] = {}
    plant_outputs: ClassVar[dict[str, int]] = {}

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        if "limits_type" in cls.__dict__:
            cls.limit_names = cls.limits_type.names()

    def own_limits(self, limits: RateLimits) -> DriveLimits:
        """The drive's limits in ``limits`` (none set: its ``limits_type()``, which limits nothing).

        Raises:
            TypeError: ``limits.drive`` is another drive's limits.
        """
        own = limits.drive
        if own is None:
            return self.limits_type()
        if type(own) is not self.limits_type:
            raise TypeError(
                f"limits.drive: a {type(own).__name__} does not belong to a {self.label}; "
                f"give a {self.limits_type.__name__}"
            )
        return own

    def with_own_limits(self, limits: RateLimits) -> RateLimits:
        """``limits`` with the drive's limits filled in (checked to be the drive's)."""
        own = self.own_limits(limits)
        return limits if own is limits.drive else dataclasses.replace(limits, drive=own)

    @property
    def num_controls(self) -> int:
        """The drive's entries at the front of the command."""
        return len(self.command_names)

    @property
    def label(self) -> str:
        """How messages name the drive (``robot.drive: !Label``)."""
        return type(self).__name__

    def constraint_rows(self, q: np.ndarray, size: int) -> np.ndarray:
        """The constraint rows at ``q``, shape (num_constraints, size), of ``q``'s scalar type; ``rows . qdot = 0``
        for every motion the base can make."""
        return np.zeros((0, size), dtype=np.result_type(np.asarray(q).dtype, float))

    def write_constraint_rows(self, q: np.ndarray, out: np.ndarray) -> None:  # noqa: B027 - none by default
        """Float fast path of :meth:`constraint_rows`: write them into ``out`` (zeroed rows of a float array)."""

    @property
    def constraint_row_norms_squared(self) -> float:
        """Product of the squared norms of the constraint rows (constant for every drive here)."""
        return 1.0

    @abc.abstractmethod
    def configuration_rate(self, phi, command: np.ndarray) -> np.ndarray:
        """``qdot`` from the command: the base rates from the drive's controls, the arm rates as they are
        (floats, or object arrays of ``AutoDiffXd`` / ``Expression``)."""

    def configuration_rate_function(self) -> Callable[[Any, np.ndarray], np.ndarray]:
        """:meth:`configuration_rate` as a function of ``(phi, command)``, which the plant binds once and
        calls at every derivative evaluation (a drive may bind its own function, without the method's
        frame; a test holds the two equal)."""
        return self.configuration_rate

    @abc.abstractmethod
    def controls(self, phi, rates: np.ndarray, memory: Sequence, deadband: float) -> tuple:
        """The drive's entries of the command for the solved rates ``qdot`` (the base entries are read).

        Args:
            phi: the heading (rad).
            rates: ``qdot`` (float or ``AutoDiffXd`` entries).
            memory: the controller's memory ``[last steering angle, driving direction]``.
            deadband: speed below which the base is at rest (m/s).
        """

    def float_command(self, phi: float, rates: np.ndarray, memory: Sequence, deadband: float) -> np.ndarray:
        """The controller's command for float solved rates ``qdot``: :meth:`controls`, then the arm rates
        (``qdot``'s entries after the base ``x, y, phi``), one float array: the command path without
        limits. A drive may give a fused form (the car-like rover does); this is the plain one, and a
        test holds every drive's to ``command_from_rates`` of its :meth:`controls`."""
        return np.array([*self.controls(phi, rates, memory, deadband), *rates[HEADING + 1 :].tolist()])

    def direction(self, controls: Sequence, previous: int) -> int:
        """The driving direction (+1 forward, -1 reverse) after ``controls``: the sign of the forward speed,
        kept at rest."""
        speed = controls[0]
        return previous if speed == 0.0 else (1 if speed > 0 else -1)

    def remembered(self, command: Sequence, memory: Sequence) -> tuple:
        """The memory after ``command`` was sent: its second entry and the driving direction."""
        return command[1], float(self.direction(command, int(scalar_value(memory[1]))))

    @abc.abstractmethod
    def limit(self, command: np.ndarray, theta: np.ndarray, limits: RateLimits) -> LimitedCommand:
        """Scale the command into the drive's (:meth:`own_limits`) and the arm's limits, keeping its direction."""

    @abc.abstractmethod
    def limit_checks(self, commands: np.ndarray, limits: RateLimits) -> list[LimitCheck]:
        """Every limit of the drive that is set, as the quantity it bounds at each of the ``commands``
        (shape (samples, command size)): what a run's results and the pytest plugin check."""

    @abc.abstractmethod
    def rate_constraints(
        self, phi: float, size: int, limits: RateLimits, direction: int
    ) -> tuple[list[np.ndarray], list[float]]:
        """Rows ``a`` and bounds ``b`` of the QP's inequalities ``a . qdot <= b`` from the drive's limits."""

    def solves_both_directions(self, limits: RateLimits) -> bool:
        """Whether the feasible base rates are two cones, one per driving direction (the QP solves both)."""
        return False

    def plant_output(self, name: str, phi, rates: np.ndarray, command: np.ndarray) -> list:
        """The value of one of :attr:`plant_outputs` for the rates the command makes."""
        raise KeyError(name)


def planar_axes(phi: float, size: int) -> tuple[np.ndarray, np.ndarray]:
    """Rows that take the forward and the lateral speed of P out of ``qdot``."""
    forward, lateral = np.zeros(size), np.zeros(size)
    forward[X], forward[Y] = math.cos(phi), math.sin(phi)
    lateral[X], lateral[Y] = -math.sin(phi), math.cos(phi)
    return forward, lateral


def scaled_into(
    command: np.ndarray, bounded: Sequence[tuple[float, float]], arm: slice, theta, limits
) -> LimitedCommand:
    """One factor on the whole command that brings every ``(value, bound)`` and every arm rate inside its limit."""
    ratios = [1.0, *(bound / abs(value) for value, bound in bounded if abs(value) > bound)]
    ratios += limits.joint_rate_ratios(command[arm], theta)
    scaling = max(0.0, min(ratios))
    return LimitedCommand(command * scaling, scaling, False)


def lever_row(phi, lever: float, size: int, dtype) -> np.ndarray:
    """The no-side-slip row ``[sin phi, -cos phi, c, 0 .. 0]`` of an axle ``c`` behind P (eq. 6), any scalar."""
    row = np.zeros(size, dtype=dtype)
    row[X] = np.sin(phi)
    row[Y] = -np.cos(phi)
    row[HEADING] = lever
    return row


#: The drive models a scenario can name (``robot.drive: !Tag {...}``), by tag.
DRIVES: dict[str, type[DriveModel]] = {}

_Drive = TypeVar("_Drive", bound=type[DriveModel])


def register_drive(cls: _Drive) -> _Drive:
    """Class decorator: make a drive model available to scenario files, its class name as its YAML tag."""
    if cls.__name__ in DRIVES and DRIVES[cls.__name__] is not cls:
        raise ValueError(f"a drive model named {cls.__name__} is registered already")
    DRIVES[cls.__name__] = cls
    return cls


# The shipped drives register themselves on import (after the registry exists).
from roverarm_drake.model.drives import ackermann, differential_drive, omnidirectional  # noqa: E402, F401
