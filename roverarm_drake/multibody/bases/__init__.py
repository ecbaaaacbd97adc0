"""What each drive model adds to the physical rover: its chassis, wheels and casters, checks, servo set-points.

A drive model with a physical rover has a module here that defines ``make_base(drive, config) ->
RoverBase`` and ``DEFAULTS``, the drive-specific ``multibody:`` keys its rover uses
(:func:`~roverarm_drake.scenario.multibody_config.drive_specific_keys`) with their defaults (a value, or a
function of the drive model: the arm's height above a differential drive's wheels), and one entry
in :data:`BASES`, keyed by the drive model's type (the registry of
:mod:`roverarm_drake.model.drives` names the types). :func:`base_of` finds the module by the
drive's type, fills in those defaults and refuses any other drive-specific key the scenario sets.
"""

from __future__ import annotations

import copy
import dataclasses
from types import ModuleType
from typing import Protocol

import numpy as np
from pydrake.symbolic import Expression

from roverarm_drake.model.robot import RoverArm
from roverarm_drake.multibody.sdf import RoverDimensions
from roverarm_drake.scenario.multibody_config import MultibodyConfig, MultibodyConfigError, drive_specific_keys


class RoverBase(Protocol):
    """The drive-specific part of the generated rover and of its plant block.

    Attributes:
        config: the multibody settings with this base's defaults filled in and its wheel sizes
            (a differential drive takes its wheel radius and track width from ``robot.drive``).
        angle_joints: joints whose PD set-point is an angle, in the order of
            :meth:`wheel_setpoints` (the Ackermann steering).
        rate_joints: joints whose PD set-point is a rate, after the angles (the drives).
        measured_wheels: joints whose rates are the ``wheel_speeds`` output (none: no port).
        track_width_field: where the scenario sets the track width (for messages).
    """

    config: MultibodyConfig
    angle_joints: tuple[str, ...]
    rate_joints: tuple[str, ...]
    measured_wheels: tuple[str, ...]
    track_width_field: str

    def check(self, geometry: RoverArm) -> None:
        """Raise :class:`~roverarm_drake.scenario.multibody_config.MultibodyConfigError` if it cannot be built."""

    def links(self, size: RoverDimensions) -> str:
        """SDFormat of the chassis (with the turret and the frame ``P``), wheels, casters and their joints."""

    def wheel_setpoints(self, speed: float, second: float) -> np.ndarray:
        """The wheel set-points (angles, then rates) for the command's two rover entries."""

    def wheel_setpoint_matrix(self) -> np.ndarray | None:
        """The matrix of :meth:`wheel_setpoints` on the two rover entries when it is linear, else None.

        A linear drive's set-points then come from a Drake ``MatrixGain`` (no Python at a sample);
        a test holds the two equal.
        """

    def wheel_setpoint_expressions(self, speed: Expression, second: Expression) -> list[Expression] | None:
        """:meth:`wheel_setpoints` as symbolic expressions of the two rover entries, or None (no such form,
        or a matrix). They then come from a Drake ``SymbolicVectorSystem`` (C++ at a sample); a test holds
        the two equal.
        """

    def mass(self) -> float:
        """The base's mass without the arm (kg)."""


def _bases() -> dict[type, ModuleType]:
    """The physical rover module of each drive model type that has one."""
    from roverarm_drake.model.drives.ackermann import Ackermann
    from roverarm_drake.model.drives.differential_drive import DifferentialDrive
    from roverarm_drake.multibody.bases import ackermann, differential_drive

    return {Ackermann: ackermann, DifferentialDrive: differential_drive}


def has_multibody_rover(drive: object) -> bool:
    """Whether the drive model has a physical rover here."""
    return type(drive) in _bases()


def base_of(geometry: RoverArm, config: MultibodyConfig) -> RoverBase:
    """The physical base of ``geometry``'s drive model.

    Raises:
        MultibodyConfigError: no physical rover exists for that drive model.
    """
    drive = geometry.drive
    module = _bases().get(type(drive))
    if module is None:
        raise MultibodyConfigError(
            f"robot.drive: {type(drive).__name__} has no multibody rover; run it on the kinematic plant"
        )
    defaults = module.DEFAULTS
    for key in drive_specific_keys():
        if key not in defaults and getattr(config, key) is not None:
            instead = getattr(module, "FROM_DRIVE", {}).get(key)
            raise MultibodyConfigError(
                f"multibody.{key}: does not apply to the {type(drive).__name__} rover"
                + (f" (its {key} is {instead})" if instead else "")
                + f"; remove it (its own keys: {', '.join(defaults) or 'none'})"
            )
    unset = {
        key: value(drive) if callable(value) else copy.copy(value)
        for key, value in defaults.items()
        if getattr(config, key) is None
    }
    return module.make_base(drive, dataclasses.replace(config, **unset))
