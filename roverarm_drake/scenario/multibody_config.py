"""The optional ``multibody:`` section of a scenario: physical settings with defaults.

Every value is SI (m, kg, s, rad; gains in N m / rad and N m s / rad).
:func:`validate_multibody_config` raises :class:`~roverarm_drake.scenario.schema.ScenarioError`
with one line naming the field.

The keys of one drive's rover only (:func:`drive_specific_keys`: the car's wheel sizes,
knuckles and steering, the differential drive's caster) default to None, so that a key
set for a drive whose rover does not use it can be told apart and refused; each drive's
rover (:mod:`roverarm_drake.multibody.bases`) fills in its own defaults.
"""

import math
from dataclasses import dataclass, field, fields

#: Contact approximations that honour the actuators' PD gains (TAMSI ignores them).
CONTACT_APPROXIMATIONS = ("sap", "lagged", "similar")
#: Contact models the generated model supports (it has no hydroelastic properties).
CONTACT_MODELS = ("point",)


class MultibodyConfigError(ValueError):
    """A multibody setting that cannot run; the message is one line naming the field."""


@dataclass
class PdGains:
    """Gains of a joint actuator's PD controller inside the plant.

    Attributes:
        p: proportional gain (N m / rad).
        d: derivative gain (N m s / rad).
    """

    p: float = 0.0
    d: float = 0.0


@dataclass
class OwnBaseConfig:
    """The robot's own base from the arm's model file (``robot.arm: !ModelArm`` on a ``!DifferentialDrive``):
    the whole model is the plant, its base frame floating on the ground, instead of the generated rover.

    Attributes:
        wheels: the model's two drive-wheel joints, left first (continuous or revolute, spin axis along the
            base's y axis); each wheel link's collision cylinder (or sphere) gives the radius of the contact
            sphere put in its place, with ``multibody.friction``.
        casters: links of the model whose collision spheres are the casters' contact points, with
            ``multibody.caster_friction``; every other collision element of the model is dropped.
    """

    wheels: list[str] = field(default_factory=list)
    casters: list[str] = field(default_factory=list)


@dataclass
class MultibodyConfig:
    """Physical rover, contact and low-level control settings.

    Attributes:
        time_step: the MultibodyPlant's discrete step (s).
        discrete_contact_approximation: ``sap``, ``lagged`` or ``similar``.
        contact_model: ``point`` (the wheels are spheres on a box ground).
        friction: Coulomb friction coefficient of wheels and ground (static = dynamic).
        chassis_mass: chassis with the arm's turret (kg).
        wheel_mass: one wheel (kg).
        steering_knuckle_mass: one front steering knuckle of the car (kg; 0.01 when None).
        arm_link_mass: one arm link (kg).
        wheel_radius: the car's wheels (m; 0.03 when None): the wheel centres, the axles
            and P are this high at rest. A differential drive's is ``robot.drive.wheel_radius``.
        wheel_width: (m).
        track_width: lateral distance between the car's left and right wheel centres (m;
            0.14 when None). A differential drive's is ``robot.drive.track_width``.
        caster_radius: a differential drive's ball caster (m; 0.01 when None).
        caster_offset: from the differential drive's axle forward to the caster (m; 0.12 when None).
        caster_friction: Coulomb friction coefficient of the caster (static = dynamic; 0.01 when None).
        arm_height: height of the arm's plane above the ground at rest (m; the drive's rover sets it when
            None: 0.09 on the car, 2 cm above the wheel tops on a differential drive).
        steering_gains: PD gains of the car's two steering joints (p 5, d 0.1 when None).
        drive_gains: PD gains of the two driven wheels (``p = 0`` makes a speed loop).
        arm_gains: PD gains of every arm joint.
        tip_over_angle: the run stops when the chassis rolls or pitches beyond this (rad).
        max_slip_ratio: a run whose rear axle slips sideways by more than this fraction
            of its forward speed (``max_rear_axle_lateral_slip_ratio`` in the summary) is
            not a success; in (0, 1].
        own_base: the robot's own base from the arm's model file (:class:`OwnBaseConfig`); None: the
            generated rover of ``robot.drive``.
    """

    time_step: float = 1e-3
    discrete_contact_approximation: str = "sap"
    contact_model: str = "point"
    friction: float = 1.0
    chassis_mass: float = 1.0
    wheel_mass: float = 0.05
    steering_knuckle_mass: float | None = None
    arm_link_mass: float = 0.05
    wheel_radius: float | None = None
    wheel_width: float = 0.02
    track_width: float | None = None
    arm_height: float | None = None
    caster_radius: float | None = None
    caster_offset: float | None = None
    caster_friction: float | None = None
    steering_gains: PdGains | None = None
    drive_gains: PdGains = field(default_factory=lambda: PdGains(0.0, 1.0))
    arm_gains: PdGains = field(default_factory=lambda: PdGains(5.0, 0.2))
    tip_over_angle: float = 0.7853981634
    max_slip_ratio: float = 0.01
    own_base: OwnBaseConfig | None = None


def drive_specific_keys() -> tuple[str, ...]:
    """The keys that only some drive's rover uses: those whose default is None (``own_base`` aside, which
    replaces the generated rover)."""
    return tuple(entry.name for entry in fields(MultibodyConfig) if entry.default is None and entry.name != "own_base")


def _positive(value: float, name: str) -> None:
    if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
        raise MultibodyConfigError(f"multibody.{name}: must be a finite number > 0, got {value}")


def _nonnegative(value: float, name: str) -> None:
    if not (isinstance(value, int | float) and math.isfinite(value) and value >= 0):
        raise MultibodyConfigError(f"multibody.{name}: must be a finite number >= 0, got {value}")


def validate_multibody_config(config: MultibodyConfig) -> None:
    """Check signs, choices and the rover's proportions (geometry-free checks only).

    Raises:
        MultibodyConfigError: one line naming the field and what is allowed.
    """
    for name in (
        "time_step",
        "friction",
        "chassis_mass",
        "wheel_mass",
        "steering_knuckle_mass",
        "arm_link_mass",
        "wheel_radius",
        "wheel_width",
        "track_width",
        "arm_height",
        "caster_radius",
        "caster_offset",
        "caster_friction",
        "tip_over_angle",
        "max_slip_ratio",
    ):
        if getattr(config, name) is not None:  # a drive-specific key left to its rover's default
            _positive(getattr(config, name), name)
    if config.time_step > 0.01:
        raise MultibodyConfigError(f"multibody.time_step: must be <= 0.01 s for stable contact, got {config.time_step}")
    if config.discrete_contact_approximation not in CONTACT_APPROXIMATIONS:
        raise MultibodyConfigError(
            f"multibody.discrete_contact_approximation: {config.discrete_contact_approximation!r} is not one of "
            f"{', '.join(CONTACT_APPROXIMATIONS)} (tamsi ignores the actuators' PD gains)"
        )
    if config.contact_model not in CONTACT_MODELS:
        raise MultibodyConfigError(
            f"multibody.contact_model: {config.contact_model!r} is not one of {', '.join(CONTACT_MODELS)}"
        )
    if config.tip_over_angle >= math.pi / 2:
        raise MultibodyConfigError(f"multibody.tip_over_angle: must be < pi/2 rad, got {config.tip_over_angle}")
    if config.max_slip_ratio > 1:
        raise MultibodyConfigError(f"multibody.max_slip_ratio: must be in (0, 1], got {config.max_slip_ratio}")
    if config.track_width is not None and config.track_width <= config.wheel_width:
        raise MultibodyConfigError(
            f"multibody.track_width: must exceed wheel_width ({config.wheel_width} m), got {config.track_width}"
        )
    if config.own_base is not None:
        _validate_own_base(config.own_base)
    for name in ("steering_gains", "drive_gains", "arm_gains"):
        gains = getattr(config, name)
        if gains is None:
            continue
        _nonnegative(gains.p, f"{name}.p")
        _nonnegative(gains.d, f"{name}.d")
        if gains.p == 0 and gains.d == 0:
            raise MultibodyConfigError(f"multibody.{name}: p and d are both 0, the joint would not be driven")


def _validate_own_base(own_base: OwnBaseConfig) -> None:
    wheels, casters = own_base.wheels, own_base.casters
    if len(wheels) != 2 or len(set(wheels)) != 2:
        raise MultibodyConfigError(
            f"multibody.own_base.wheels: the two drive-wheel joints of the model, left first, got {wheels}"
        )
    if not casters or len(set(casters)) != len(casters):
        raise MultibodyConfigError(
            f"multibody.own_base.casters: one or more distinct links with a collision sphere, got {casters}"
        )
