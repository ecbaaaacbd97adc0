"""Scenario files: typed YAML (SI units) loaded strictly with ``yaml_load_typed``.

See the README's "Scenario format" for every key. The text is first read
within bounds (:mod:`roverarm_drake.scenario.safe_yaml`: size, UTF-8, aliases, depth,
duplicate keys). Unknown keys are errors, required keys must be present, and
:func:`validate_scenario` checks sizes, signs, magnitudes and finiteness and
:func:`check_run_cost` the predicted cost of the run, raising
:class:`ScenarioError` with a one-line message that names the field (see
``docs/input_and_outputs.md``).
"""

import contextlib
import contextvars
import dataclasses
import math
import numbers
import os
import typing
from collections.abc import Iterator
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import numpy as np
import yaml
from pydrake.common.yaml import yaml_load_typed
from pydrake.systems.analysis import GetIntegrationSchemes, SimulatorConfig

from roverarm_drake.control.motion import TIME_SCALINGS
from roverarm_drake.model.arm import TIP_TASKS, ArmOutline
from roverarm_drake.model.drives import DRIVES, DriveModel
from roverarm_drake.model.drives.ackermann import Ackermann
from roverarm_drake.model.kinematics import end_effector_position_and_jacobian
from roverarm_drake.model.limits import RateLimits
from roverarm_drake.model.robot import RoverArm, planar_rover_arm
from roverarm_drake.model.tasks import TASK_TYPES, ExtraTask, HeadingToward, task_column_names
from roverarm_drake.scenario.arm_config import ARM_TYPES, ArmConfig, ModelArm, MountConfig, PlanarArm
from roverarm_drake.scenario.multibody_config import MultibodyConfig, MultibodyConfigError, validate_multibody_config
from roverarm_drake.scenario.obstacles_config import (
    MULTIBODY_MODEL_ARM_REFUSAL,
    OBSTACLE_TYPES,
    AvoidanceConfig,
    ObstacleConfig,
    validate_obstacles,
)
from roverarm_drake.scenario.safe_yaml import (
    MAX_FILE_BYTES,
    YamlInputError,
    check_yaml_text,
    one_line,
    read_text_file,
    shown,
)
from roverarm_drake.scenario.yaml_data import load_yaml_data

#: A task entry of a scenario: one of the tagged task kinds (``!RoverHeading {}``...).
ExtraTaskConfig = typing.Union[TASK_TYPES]  # noqa: UP007 - yaml_load_typed reads typing.Union
#: The drive models a scenario can name, from the drive registry.
DRIVE_TYPES = tuple(DRIVES.values())
#: The drive of a scenario: one of the tagged drive models (``!Ackermann {...}``, ``!DifferentialDrive {...}``,
#: ``!Omnidirectional {}``).
DriveConfig = typing.Union[DRIVE_TYPES]  # noqa: UP007 - yaml_load_typed reads typing.Union

_REQUIRED = {"required": True}
#: Longest scenario text parsed (characters), as for files.
MAX_FILE_CHARACTERS = MAX_FILE_BYTES
#: Most entries of a list of numbers (an arm of this many links is far beyond any use).
MAX_LIST_ENTRIES = 1000
#: Largest magnitude of any length, position or target (m): keeps products of lengths far from overflow.
MAX_LENGTH = 1e6
#: Smallest link and rover length (m): shorter ones make J singular to round-off.
MIN_LENGTH = 1e-6
#: Largest magnitude of other numbers (weights, gains, times): squares stay finite and exact enough.
MAX_MAGNITUDE = 1e12
#: Shortest duration, log period and gap between phase starts (s): time breaks closer than this are
#: no longer distinct in a trajectory's double-precision times over a long run.
MIN_TIME = 1e-6
#: Most samples a run may log (duration / log_period).
MAX_LOG_SAMPLES = 10**7
#: Most steps a run may take at its largest step (duration / max_step_size, or / time_step, / sample_period).
MAX_STEPS = 10**8
#: Longest wall-clock time (s) a ``simulator_config.target_realtime_rate`` may pace a run to (a day).
MAX_PACED_WALL_TIME = 86400.0
#: Smallest integrator accuracy: below it the error control asks for more than double precision gives.
MIN_ACCURACY = 1e-12
#: Largest ``K h`` of a fixed-step explicit integrator: the error e' = -K e of a task row decays only
#: for ``|1 - K h| < 1`` with explicit Euler and RK2 (K h < 2); RK3 and RK5 reach 2.5 and 3.2, so 2 holds for all.
MAX_FIXED_STEP_GAIN = 2.0
#: Largest ``K h`` of an explicit integrator with error control: beyond ``K h`` of about 2.5 its steps are
#: held near 2.5 / K by stability, not by accuracy, so at 100 a run takes some 40 times the steps it asks for.
MAX_STIFF_GAIN = 100.0
#: Integration schemes without a stability limit on ``K h`` (implicit).
IMPLICIT_SCHEMES = ("cenic", "implicit_euler", "radau1", "radau3", "velocity_implicit_euler")
#: Integration schemes without error estimation: always fixed steps of ``max_step_size``.
FIXED_STEP_SCHEMES = ("explicit_euler", "semi_explicit_euler", "runge_kutta2")
#: Plants a scenario can name (``plant``): the bicycle model, or the physical rover of ``multibody:``.
PLANT_NAMES = ("kinematic", "multibody")


class ScenarioError(ValueError):
    """A scenario that cannot run; the message is one line naming the field."""


@dataclass
class RobotConfig:
    """The rover and its arm: ``drive`` (a tagged drive model) or, as the short form of
    ``!Ackermann {rover_length: l}``, ``rover_length`` l from R to P (m); ``arm`` (a tagged arm:
    ``!PlanarArm {link_lengths}`` or ``!ModelArm {..}``, an arm of a model file) or, as the short form of
    ``!PlanarArm {link_lengths: [..]}``, ``link_lengths`` l_1..l_n (m). Exactly one of ``rover_length`` and
    ``drive``, and one of ``link_lengths`` and ``arm``."""

    rover_length: float | None = None
    drive: DriveConfig | None = None
    link_lengths: list[float] = field(default_factory=list)
    arm: ArmConfig | None = None


@dataclass
class MotionConfig:
    """Eq. 30: straight lines in task space from the start over ``duration`` (s), then hold.

    ``time_scaling`` (optional) is how the motion runs along its line: ``linear``
    (the paper's constant rate, a step of speed at both ends), ``quintic``
    (``10 s^3 - 15 s^4 + 6 s^5``: zero rate and acceleration at both ends) or ``step`` (the target
    from the start, no feed-forward: a set-point that the feedback gains alone servo to, as a
    position-based servo does; ``duration`` then only marks when the motion counts as done).
    """

    duration: float = field(default=math.nan, metadata=_REQUIRED)
    end_effector_target: list[float] = field(default_factory=list, metadata=_REQUIRED)
    extra_task_target: list[float] = field(default_factory=list, metadata=_REQUIRED)
    time_scaling: str = "linear"


@dataclass
class WeightsConfig:
    """Diagonals of ``W_v = diag(W_a, W_b)`` and ``W_t = diag(W_r, W_e, W_c)``; ``nonholonomic`` (``W_r``)
    is required for a drive with a no-slip row and refused for a holonomic base, which has none."""

    rover_rates: list[float] = field(default_factory=list, metadata=_REQUIRED)
    arm_rates: list[float] = field(default_factory=list, metadata=_REQUIRED)
    nonholonomic: float | None = None
    end_effector: list[float] = field(default_factory=list, metadata=_REQUIRED)
    extra_tasks: list[float] = field(default_factory=list, metadata=_REQUIRED)


@dataclass
class SingularityRobustConfig:
    """Damping ``lambda^2 = max_damping (1 - (sigma_min / threshold)^2)`` below ``threshold``."""

    threshold: float = 0.02
    max_damping: float = 1e-3


@dataclass
class ControllerConfig:
    """How the controller solves: ``solver`` ``dls`` (eq. 25, then scaling into the limits),
    ``qp`` (limits as inequalities), or the baselines ``holistic`` and ``diffik`` (docs/baselines.md);
    optional singularity-robust damping; optional
    ``sample_period`` (s) of a digital implementation: the multibody block samples the
    command at that period, and the controller's memory follows those samples."""

    solver: str = "dls"
    singularity_robust: SingularityRobustConfig | None = None
    sample_period: float | None = None


@dataclass
class LimitsConfig:
    """Rover and arm limits (SI); a missing key means no limit. The rover's keys belong to its drive:
    they are the fields of the drive's limits (``limits_type``, ``limit_names``), which the planning
    step builds from them: ``max_speed`` to every drive, ``max_steering_angle`` to the car-like rover,
    ``max_yaw_rate`` (rad/s) to a differential drive and a holonomic base, ``max_wheel_speed``
    (rad/s, each wheel) to a differential drive. A drive with a limit of a new name adds its key here."""

    max_speed: float | None = None
    max_steering_angle: float | None = None
    max_yaw_rate: float | None = None
    max_wheel_speed: float | None = None
    max_joint_rates: list[float] | None = None
    joint_lower: list[float] | None = None
    joint_upper: list[float] | None = None
    position_horizon: float = 0.1
    clamp_joints: bool = False


#: What the end-effector entries of a task vector are, by their number (an arm of a model file's ``tip_task``).
END_EFFECTOR_ENTRIES = {
    2: "x_e, y_e in m",
    3: "x_e, y_e, z_e in m",
    5: "x_e, y_e, z_e in m, then the approach axis's swing from the world's down, x and y, in rad",
    6: "x_e, y_e, z_e in m, then the tip frame's world orientation as a rotation vector in rad",
}
#: The stops a scenario's success criterion can expect (``success.expect_stop``).
EXPECTED_STOPS = ("singular_jacobian",)
#: The task name of the end effector in ``success`` (its two entries, ``x_e`` and ``y_e``).
END_EFFECTOR_TASK = "end_effector"


@dataclass
class TaskTolerance:
    """A tolerance of its own for one task (``task``: a task column name of ``trajectory.csv``, or
    ``end_effector``), in the task's unit (m or rad)."""

    task: str = field(default="", metadata=_REQUIRED)
    tolerance: float = field(default=math.nan, metadata=_REQUIRED)


@dataclass
class SuccessConfig:
    """What a success of this scenario is (its verdict, ``summary.json``'s ``success_criterion``).

    Without it: the run completes and every active task of the last phase ends within 1e-3 (m or
    rad) of its target. A scenario that shows a capability states its own:

    Attributes:
        tolerance: the largest error of every active task at the end (m or rad).
        task_tolerances: tolerances of their own for some tasks.
        held_short: tasks the scenario expects a limit to hold short of their targets: not judged
            on reaching (``within_limits`` then says which limit must hold).
        within_limits: every limit of the scenario holds at every logged sample.
        max_joint_rate: every ``|thetadot_k|`` stays at or below this over the run (rad/s): bounded rates.
        max_tracking_error: the tip's position stays within this distance of its desired position while
            the motions run (m; ``summary.json``'s ``max_end_effector_tracking_error_during_motion``).
        expect_stop: the run is expected to stop early, of this kind (``singular_jacobian``): it is a
            success exactly when it stops so.
    """

    tolerance: float = 1e-3
    task_tolerances: list[TaskTolerance] = field(default_factory=list)
    held_short: list[str] = field(default_factory=list)
    within_limits: bool = False
    max_joint_rate: float | None = None
    max_tracking_error: float | None = None
    expect_stop: str | None = None


@dataclass
class PhaseConfig:
    """A later phase of the run, from ``start_time`` (s): new targets, and optionally new
    extra tasks, weights and gains (both required when the tasks change)."""

    start_time: float = field(default=math.nan, metadata=_REQUIRED)
    motion: MotionConfig = field(default_factory=MotionConfig, metadata=_REQUIRED)
    extra_tasks: list[ExtraTaskConfig] | None = None
    weights: WeightsConfig | None = None
    feedback_gains: list[float] | None = None


@dataclass
class Scenario:
    """One simulation: robot, start, tasks, motion, weights, gains, integrator;
    optionally controller settings, limits, later phases, multibody settings and the plant.

    A Scenario built in Python (``Scenario(...)``, ``dataclasses.replace(scenario, ...)``)
    is checked as a file is: bad values raise :class:`ScenarioError` with one line
    naming the field. Assigning to an attribute afterwards is not checked; call
    :func:`validate_scenario` then, or build a new one with ``dataclasses.replace``.

    ``plant`` names the plant the scenario is meant for: ``kinematic`` (default) or
    ``multibody``; the CLI follows it unless ``--plant`` says otherwise.
    """

    robot: RobotConfig = field(default_factory=RobotConfig, metadata=_REQUIRED)
    initial_configuration: list[float] = field(default_factory=list, metadata=_REQUIRED)
    extra_tasks: list[ExtraTaskConfig] = field(default_factory=list, metadata=_REQUIRED)
    motion: MotionConfig = field(default_factory=MotionConfig, metadata=_REQUIRED)
    weights: WeightsConfig = field(default_factory=WeightsConfig, metadata=_REQUIRED)
    feedback_gains: list[float] = field(default_factory=list, metadata=_REQUIRED)
    simulator_config: SimulatorConfig = field(default_factory=SimulatorConfig, metadata=_REQUIRED)
    simulation_duration: float = field(default=math.nan, metadata=_REQUIRED)
    log_period: float = field(default=math.nan, metadata=_REQUIRED)
    controller: ControllerConfig = field(default_factory=ControllerConfig)
    limits: LimitsConfig | None = None
    phases: list[PhaseConfig] = field(default_factory=list)
    multibody: MultibodyConfig = field(default_factory=MultibodyConfig)
    plant: str = "kinematic"
    success: SuccessConfig = field(default_factory=SuccessConfig)
    obstacles: list[ObstacleConfig] = field(default_factory=list)
    avoidance: AvoidanceConfig = field(default_factory=AvoidanceConfig)

    def __post_init__(self) -> None:
        """Check a scenario built in Python: the kind of every value, then :func:`validate_scenario`.

        Raises:
            ScenarioError: one line naming the field.
        """
        if _LOADING.get():
            return  # yaml_load_typed fills a default instance; parse_scenario checks it once filled
        _check_built(self, "")
        _aim_headings_at_the_targets(self)
        validate_scenario(self)

    @property
    def drive(self) -> DriveModel:
        """The drive model: ``robot.drive``, or the car-like rover of ``robot.rover_length``."""
        drive = self.robot.drive
        return Ackermann(self.robot.rover_length) if drive is None else drive

    @property
    def model_arm(self) -> ModelArm | None:
        """``robot.arm`` when it is an arm of a model file (``!ModelArm``), else None."""
        return self.robot.arm if isinstance(self.robot.arm, ModelArm) else None

    @property
    def geometry(self) -> RoverArm:
        """The robot model (:class:`~roverarm_drake.model.robot.RoverArm`) of the drive and the planar arm; for
        an arm of a model file (``!ModelArm``) the drive and the arm's :class:`~roverarm_drake.model.arm.ArmOutline`
        (its sizes, no kinematics: the planning step builds the arm, ``make_control_plan(scenario).robot``)."""
        arm = self.robot.arm
        if isinstance(arm, ModelArm):
            return RoverArm(self.drive, ArmOutline(tuple(arm.joints), arm.tip_task))
        return planar_rover_arm(self.drive, arm.link_lengths if isinstance(arm, PlanarArm) else self.robot.link_lengths)

    @property
    def tasks(self) -> tuple[ExtraTask, ...]:
        """The extra tasks, in row order."""
        return tuple(self.extra_tasks)


#: True while ``yaml_load_typed`` builds a Scenario field by field (see :func:`_loading`).
_LOADING = contextvars.ContextVar("roverarm_drake_loading_scenario", default=False)


@contextlib.contextmanager
def _loading() -> Iterator[None]:
    """Defer the check of ``Scenario.__post_init__``: the loader starts from a default instance."""
    token = _LOADING.set(True)
    try:
        yield
    finally:
        _LOADING.reset(token)


def _built_value(value: object, annotation: object, name: str) -> object:
    """A scalar or a list of numbers given in Python, checked; arrays and tuples become lists of floats."""
    options = [a for a in typing.get_args(annotation) if a is not type(None)]
    if value is None and type(None) in typing.get_args(annotation):
        return None
    kind = options[0] if type(None) in typing.get_args(annotation) and len(options) == 1 else annotation
    real = isinstance(value, numbers.Real) and not isinstance(value, bool)
    if kind is float and not real:
        raise ScenarioError(f"{name}: expected a number, got {shown(value)}")
    if kind is int and not (isinstance(value, numbers.Integral) and not isinstance(value, bool)):
        raise ScenarioError(f"{name}: expected an integer, got {shown(value)}")
    if kind is str and not isinstance(value, str):
        raise ScenarioError(f"{name}: expected a string, got {shown(value)}")
    if kind is bool and not isinstance(value, bool):
        raise ScenarioError(f"{name}: expected true or false, got {shown(value)}")
    if typing.get_origin(kind) is list and typing.get_args(kind) == (str,):
        if not isinstance(value, list | tuple) or not all(isinstance(v, str) for v in value):
            raise ScenarioError(f"{name}: expected a list of names, got {shown(value)}")
        return list(value)
    if typing.get_origin(kind) is dict:
        entry_kind = typing.get_args(kind)[1]
        if not isinstance(value, dict) or not all(isinstance(k, str) for k in value):
            raise ScenarioError(f"{name}: expected a mapping of names, got {shown(value)}")
        for key, entry in value.items():
            _built_value(entry, entry_kind, f"{name}.{key}")
        return {key: float(entry) if entry_kind is float else entry for key, entry in value.items()}
    if typing.get_origin(kind) is list and typing.get_args(kind) == (float,):
        entries = list(value) if isinstance(value, list | tuple | np.ndarray) and np.ndim(value) == 1 else None
        if entries is None or not all(isinstance(v, numbers.Real) and not isinstance(v, bool) for v in entries):
            raise ScenarioError(f"{name}: expected a list of numbers, got {shown(value)}")
        return [float(v) for v in entries]
    return value


def _check_built(instance: object, path: str) -> None:
    """The kind of every field of a dataclass built in Python, nested ones too, naming the field's path."""
    hints = typing.get_type_hints(type(instance))
    if isinstance(instance, RobotConfig) and instance.rover_length is None and instance.drive is None:
        raise ScenarioError(f"{path}.rover_length: required key is missing")
    for item in dataclasses.fields(instance):
        name = f"{path}.{item.name}" if path else item.name
        value, annotation = getattr(instance, item.name), hints[item.name]
        optional = type(None) in typing.get_args(annotation)
        if value is None and optional:
            continue
        if item.metadata.get("required") and isinstance(value, float) and math.isnan(value):
            raise ScenarioError(f"{name}: required key is missing")
        if annotation is SimulatorConfig:
            if not isinstance(value, SimulatorConfig):
                raise ScenarioError(f"{name}: expected a SimulatorConfig, got {shown(value)}")
            continue
        if _is_drive(annotation):
            if not isinstance(value, DRIVE_TYPES):
                allowed = ", ".join(kind.__name__ for kind in DRIVE_TYPES)
                raise ScenarioError(f"{name}: expected a drive ({allowed}), got {shown(value)}")
            _check_built(value, name)
            continue
        if _is_arm(annotation):
            if not isinstance(value, ARM_TYPES):
                allowed = ", ".join(kind.__name__ for kind in ARM_TYPES)
                raise ScenarioError(f"{name}: expected an arm ({allowed}), got {shown(value)}")
            _check_built(value, name)
            continue
        if _is_obstacle_list(annotation):
            if not isinstance(value, list | tuple) or not all(isinstance(entry, OBSTACLE_TYPES) for entry in value):
                allowed = ", ".join(kind.__name__ for kind in OBSTACLE_TYPES)
                raise ScenarioError(f"{name}: expected a list of obstacles ({allowed}), got {shown(value)}")
            setattr(instance, item.name, list(value))
            for k, entry in enumerate(value):
                _check_built(entry, f"{name}[{k}]")
            continue
        if _is_task_list(annotation):
            if not isinstance(value, list | tuple) or not all(isinstance(task, TASK_TYPES) for task in value):
                allowed = ", ".join(kind.__name__ for kind in TASK_TYPES)
                raise ScenarioError(f"{name}: expected a list of tasks ({allowed}), got {shown(value)}")
            setattr(instance, item.name, list(value))
            continue
        nested, is_list = _nested_schema(annotation)
        if nested is None:
            setattr(instance, item.name, _built_value(value, annotation, name))
        elif is_list:
            if not isinstance(value, list | tuple) or not all(isinstance(entry, nested) for entry in value):
                raise ScenarioError(f"{name}: expected a list of {nested.__name__}, got {shown(value)}")
            setattr(instance, item.name, list(value))
            for k, entry in enumerate(value):
                _check_built(entry, f"{name}[{k}]")
        elif not isinstance(value, nested):
            raise ScenarioError(f"{name}: expected a {nested.__name__}, got {shown(value)}")
        else:
            _check_built(value, name)


def _nested_schema(annotation: object) -> tuple[type | None, bool]:
    """The dataclass inside ``annotation`` (``X``, ``X | None``, ``list[X]``), and whether it is a list."""
    if dataclasses.is_dataclass(annotation):
        return annotation, False
    arguments = [a for a in typing.get_args(annotation) if a is not type(None)]
    if typing.get_origin(annotation) is list and arguments and dataclasses.is_dataclass(arguments[0]):
        return arguments[0], True
    if len(arguments) == 1 and dataclasses.is_dataclass(arguments[0]):
        return arguments[0], False
    return None, False


def _is_number(value: object) -> bool:
    if isinstance(value, str):
        # YAML 1.1 reads 1e-05 (no dot) as a string; yaml_load_typed reads it as the number it is.
        try:
            float(value)
        except ValueError:
            return False
        return True
    return isinstance(value, int | float) and not isinstance(value, bool)


def _check_value(value: object, annotation: object, name: str) -> None:
    """Scalars and lists of numbers: the right kind of YAML value, or one line naming the field."""
    optional = type(None) in typing.get_args(annotation)
    if value is None and optional:
        return
    arguments = [a for a in typing.get_args(annotation) if a is not type(None)]
    kind = arguments[0] if optional and len(arguments) == 1 else annotation
    if kind is float and not _is_number(value):
        raise ScenarioError(f"{name}: expected a number, got {shown(value)}")
    if kind is int and not (isinstance(value, int) and not isinstance(value, bool)):
        raise ScenarioError(f"{name}: expected an integer, got {shown(value)}")
    if kind is bool and not isinstance(value, bool):
        raise ScenarioError(f"{name}: expected true or false, got {shown(value)}")
    if kind is str and not isinstance(value, str):
        raise ScenarioError(f"{name}: expected a string, got {shown(value)}")
    names = typing.get_origin(kind) is list and typing.get_args(kind) == (str,)
    if names and not (
        isinstance(value, list) and len(value) <= MAX_LIST_ENTRIES and all(isinstance(v, str) for v in value)
    ):
        raise ScenarioError(f"{name}: expected a list of at most {MAX_LIST_ENTRIES} names, got {shown(value)}")
    if typing.get_origin(kind) is dict:
        entry_kind = typing.get_args(kind)[1]
        good = (lambda v: isinstance(v, str)) if entry_kind is str else _is_number
        what = "names" if entry_kind is str else "numbers"
        if not (isinstance(value, dict) and len(value) <= MAX_LIST_ENTRIES and all(isinstance(k, str) for k in value)):
            raise ScenarioError(f"{name}: expected a mapping of names to {what}, got {shown(value)}")
        for key, entry in value.items():
            if not good(entry):
                raise ScenarioError(f"{one_line(f'{name}.{key}', 80)}: expected a {what[:-1]}, got {shown(entry)}")
    if typing.get_origin(kind) is list and typing.get_args(kind) == (float,):
        if not isinstance(value, list):
            raise ScenarioError(f"{name}: expected a list of numbers, got {shown(value)}")
        if len(value) > MAX_LIST_ENTRIES:
            raise ScenarioError(f"{name}: expected at most {MAX_LIST_ENTRIES} numbers, got {len(value)}")
        if not all(_is_number(v) for v in value):
            raise ScenarioError(f"{name}: expected a list of numbers, got {shown(value)}")


def _check_simulator_config(raw: object, path: str) -> None:
    """``simulator_config``: Drake's ``SimulatorConfig`` keys, each of the kind its field holds."""
    if not isinstance(raw, dict):
        raise ScenarioError(f"{path}: expected a mapping of keys, got {type(raw).__name__}")
    kinds = {item.name: item.type for item in SimulatorConfig.__fields__}
    for key, value in raw.items():
        if key not in kinds:
            raise ScenarioError(f"{one_line(f'{path}.{key}', 80)}: unknown key (allowed: {', '.join(kinds)})")
        _check_value(value, kinds[key], f"{path}.{key}")


def _is_task_list(annotation: object) -> bool:
    """Whether ``annotation`` is ``list[ExtraTaskConfig]`` (or that ``| None``)."""
    options = [a for a in typing.get_args(annotation) if a is not type(None)]
    if type(None) in typing.get_args(annotation) and len(options) == 1:
        annotation = options[0]
    return typing.get_origin(annotation) is list and typing.get_args(annotation) == (ExtraTaskConfig,)


def _is_obstacle_list(annotation: object) -> bool:
    """Whether ``annotation`` is ``list[ObstacleConfig]``."""
    return typing.get_origin(annotation) is list and typing.get_args(annotation) == (ObstacleConfig,)


def _is_drive(annotation: object) -> bool:
    """Whether ``annotation`` is ``DriveConfig | None``."""
    return set(typing.get_args(annotation)) == {*DRIVE_TYPES, type(None)}


def _is_arm(annotation: object) -> bool:
    """Whether ``annotation`` is ``ArmConfig | None``."""
    return set(typing.get_args(annotation)) == {*ARM_TYPES, type(None)}


def _check_tagged_entry(raw: object, name: str, types: tuple[type, ...], what: str) -> None:
    """One tagged entry (a drive model, an extra task): a known tag of ``types`` and that kind's own keys."""
    kinds = {kind.__name__: kind for kind in types}
    tag = raw.get("_tag", "") if isinstance(raw, dict) else ""
    kind = kinds.get(tag.lstrip("!"))
    if kind is None:
        given = shown(tag)[1:-1] if tag else "an untagged entry"
        raise ScenarioError(f"{name}: unknown {what} {given} (allowed: {', '.join('!' + k for k in kinds)})")
    _check_keys({key: value for key, value in raw.items() if key != "_tag"}, kind, name)


def _check_drive_entry(raw: object, name: str) -> None:
    """One tagged drive model: a known tag and that drive's own keys."""
    _check_tagged_entry(raw, name, DRIVE_TYPES, "drive")


def _check_task_entry(raw: object, name: str) -> None:
    """One tagged extra task: a known tag and that task's own keys."""
    _check_tagged_entry(raw, name, TASK_TYPES, "task")


def _check_keys(raw: object, schema: type, path: str) -> None:
    """Unknown and missing keys, and the kind of each value, with the field's path in the message.

    ``yaml_load_typed`` checks the same, but its messages do not name nested fields.
    """
    if not isinstance(raw, dict):
        raise ScenarioError(f"{path or 'scenario'}: expected a mapping of keys, got {type(raw).__name__}")
    if schema is SimulatorConfig:
        _check_simulator_config(raw, path)
        return
    fields = {item.name: item for item in dataclasses.fields(schema)}
    for key in raw:
        if key not in fields:
            where = f"{path}.{key}" if path else str(key)
            raise ScenarioError(f"{one_line(where, 80)}: unknown key (allowed: {', '.join(fields)})")
    hints = typing.get_type_hints(schema)
    if schema is RobotConfig and "rover_length" not in raw and "drive" not in raw:
        raise ScenarioError(f"{path}.rover_length: required key is missing (or give {path}.drive)")
    if schema is RobotConfig and "link_lengths" not in raw and "arm" not in raw:
        raise ScenarioError(f"{path}.link_lengths: required key is missing (or give {path}.arm)")
    for item in fields.values():
        name = f"{path}.{item.name}" if path else item.name
        if item.metadata.get("required") and item.name not in raw:
            raise ScenarioError(f"{name}: required key is missing")
        if item.name not in raw:
            continue
        value, annotation = raw[item.name], hints[item.name]
        if annotation is SimulatorConfig:
            _check_keys(value, SimulatorConfig, name)
            continue
        optional = type(None) in typing.get_args(annotation)
        if value is None and not optional and (_is_task_list(annotation) or _nested_schema(annotation)[0]):
            raise ScenarioError(f"{name}: must not be empty (null); give its keys or entries")
        if _is_drive(annotation):
            if value is not None:
                _check_drive_entry(value, name)
            continue
        if _is_arm(annotation):
            if value is not None:
                _check_tagged_entry(value, name, ARM_TYPES, "arm")
            continue
        if _is_obstacle_list(annotation):
            if not isinstance(value, list):
                raise ScenarioError(f"{name}: expected a list of tagged obstacles, got {shown(value)}")
            for k, entry in enumerate(value):
                _check_tagged_entry(entry, f"{name}[{k}]", OBSTACLE_TYPES, "obstacle")
            continue
        if _is_task_list(annotation):
            if value is None:
                continue
            if not isinstance(value, list):
                raise ScenarioError(f"{name}: expected a list of tagged tasks, got {shown(value)}")
            for k, entry in enumerate(value):
                _check_task_entry(entry, f"{name}[{k}]")
            continue
        nested, is_list = _nested_schema(annotation)
        if nested is None:
            _check_value(value, annotation, name)
        elif value is None:
            continue
        elif is_list:
            if not isinstance(value, list):
                raise ScenarioError(f"{name}: expected a list, got {type(value).__name__}")
            for k, entry in enumerate(value):
                _check_keys(entry, nested, f"{name}[{k}]")
        else:
            _check_keys(value, nested, name)


def builtin_scenario_names() -> list[str]:
    """Names the CLI knows without a file (``paper``, ...)."""
    folder = resources.files("roverarm_drake") / "scenarios"
    return sorted(Path(str(entry)).stem for entry in folder.iterdir() if str(entry).endswith(".yaml"))


def looks_like_a_path(name_or_path: str | Path) -> bool:
    """Whether a scenario argument names a file rather than a built-in: it has a folder or a YAML suffix."""
    text = str(name_or_path)
    return "/" in text or os.sep in text or text.endswith((".yaml", ".yml"))


def resolve_scenario_path(name_or_path: str | Path) -> Path:
    """A scenario file path, from a built-in name or a path.

    A built-in name (``paper``) wins over a file or folder of that name in the current
    folder unless the argument is a :class:`~pathlib.Path` or looks like one (``./paper``,
    ``paper.yaml``).

    Raises:
        ScenarioError: empty, neither a built-in name nor an existing file.
    """
    text = str(name_or_path)
    if not text:
        raise ScenarioError(f"scenario: empty name (allowed: {builtin_names_in_short()}, or a file)")
    is_path = isinstance(name_or_path, Path) or looks_like_a_path(text)
    if not is_path and text in builtin_scenario_names():
        return Path(str(resources.files("roverarm_drake") / "scenarios" / f"{text}.yaml"))
    path = Path(text)
    try:
        exists = os.path.lexists(path)
    except (OSError, ValueError) as error:
        raise ScenarioError(f"scenario: cannot read {shown(text)}: {getattr(error, 'strerror', error)}") from None
    if exists or is_path:
        return path
    raise ScenarioError(
        f"scenario: {shown(text)} is neither a file nor a built-in name (allowed: {builtin_names_in_short()})"
    )


def builtin_names_in_short(most: int = 8) -> str:
    """The built-in scenario names for a one-line refusal: all of them, or the first ``most`` and where the rest
    are listed."""
    names = sorted(builtin_scenario_names(), key=lambda name: name != "paper")  # the paper's first
    if len(names) <= most:
        return "built-in names " + ", ".join(names)
    shown_names = ", ".join(names[:most])
    return f"built-in names {shown_names} and {len(names) - most} more, all in 'roverarm-drake simulate --help'"


def parse_scenario(text: str, folder: str | os.PathLike | None = None) -> Scenario:
    """Parse and validate scenario YAML text.

    The text is checked first for bounded size, aliases and nesting, and for duplicate keys. A relative
    ``robot.arm.file`` or ``robot.arm.packages`` folder of an arm of a model file is taken relative to
    ``folder`` (the scenario file's folder; the current folder when None) and stored so.

    Raises:
        ScenarioError: bad YAML, duplicate, unknown or missing keys, wrong types or values.
    """
    if len(text) > MAX_FILE_CHARACTERS:
        raise ScenarioError(f"scenario: {len(text)} characters, more than the limit of {MAX_FILE_CHARACTERS}")
    try:
        check_yaml_text(text)
    except YamlInputError as error:
        raise ScenarioError(str(error)) from None
    try:
        raw = load_yaml_data(text)
    except yaml.YAMLError as error:
        raise ScenarioError(f"scenario: invalid YAML: {one_line(error)}") from None
    _check_keys(raw, Scenario, "")
    try:
        with _loading():
            scenario = yaml_load_typed(schema=Scenario, data=text)
    except (RuntimeError, TypeError, ValueError, ArithmeticError, KeyError, AttributeError) as error:
        raise ScenarioError(f"scenario: {one_line(error)}") from None
    _aim_headings_at_the_targets(scenario)
    validate_scenario(scenario)
    if folder is not None and scenario.model_arm is not None:
        _resolve_model_paths(scenario.model_arm, Path(folder))
    return scenario


def _resolve_model_paths(arm: ModelArm, folder: Path) -> None:
    """``file`` (unless a ``package://`` URL) and the ``packages`` folders, relative ones from ``folder``."""
    if not arm.is_package_url:
        arm.file = os.fspath(folder / os.path.expanduser(arm.file))
    arm.packages = {name: os.fspath(folder / os.path.expanduser(path)) for name, path in arm.packages.items()}


def _aim_headings_at_the_targets(scenario: Scenario) -> None:
    """``!HeadingToward {}`` without a ``target`` faces its stage's end-effector target."""

    def filled(tasks: list[ExtraTask], motion: MotionConfig) -> list[ExtraTask]:
        return [
            HeadingToward(target=list(motion.end_effector_target[:2]))
            if isinstance(task, HeadingToward) and not np.all(np.isfinite(np.asarray(task.target, float)))
            else task
            for task in tasks
        ]

    scenario.extra_tasks = filled(scenario.extra_tasks, scenario.motion)
    for phase in scenario.phases:
        if phase.extra_tasks is not None:
            phase.extra_tasks = filled(phase.extra_tasks, phase.motion)


def load_scenario(name_or_path: str | Path) -> Scenario:
    """Load and validate a scenario from a YAML file or a built-in name (``paper``); an arm's model file is
    found relative to the scenario file's folder (:func:`parse_scenario`)."""
    path = resolve_scenario_path(name_or_path)
    try:
        text = read_text_file(path)
    except YamlInputError as error:
        raise ScenarioError(str(error)) from None
    return parse_scenario(text, Path(os.path.abspath(path)).parent)


def _vector(
    values: object,
    name: str,
    size: int | None = None,
    nonnegative: bool = False,
    why: str = "",
    limit: float = MAX_MAGNITUDE,
) -> np.ndarray:
    try:
        array = np.asarray(values, dtype=float)
    except (TypeError, ValueError, OverflowError):
        raise ScenarioError(f"{name}: expected a list of numbers, got {shown(values)}") from None
    if array.ndim > 1:
        raise ScenarioError(f"{name}: expected a flat list of numbers, got {shown(values)}")
    if size is not None and array.shape != (size,):
        raise ScenarioError(f"{name}: expected {size} entries{f' ({why})' if why else ''}, got {array.size}")
    if not np.all(np.isfinite(array)):
        raise ScenarioError(f"{name}: entries must be finite numbers (no NaN or inf), got {shown(array.tolist())}")
    if np.any(np.abs(array) > limit):
        raise ScenarioError(f"{name}: entries must be within +-{limit:g}, got {shown(array.tolist())}")
    if nonnegative and np.any(array < 0):
        raise ScenarioError(f"{name}: entries must be >= 0, got {shown(array.tolist())}")
    return array


def _positive(value: float, name: str, limit: float = MAX_MAGNITUDE) -> None:
    if isinstance(value, bool):  # True is not 1 s
        raise ScenarioError(f"{name}: expected a number, got {shown(value)}")
    try:
        good = math.isfinite(value) and 0 < value <= limit
    except (TypeError, ValueError, OverflowError):
        raise ScenarioError(f"{name}: expected a number, got {shown(value)}") from None
    if not good:
        raise ScenarioError(f"{name}: must be a finite number > 0 and <= {limit:g}, got {shown(value)}")


def _time(value: float, name: str) -> None:
    """A duration (s): finite, at least :data:`MIN_TIME`, at most :data:`MAX_MAGNITUDE`."""
    _positive(value, name)
    if value < MIN_TIME:
        raise ScenarioError(f"{name}: must be at least {MIN_TIME:g} s, got {value:g}")


def _validate_stage(
    prefix: str,
    geometry: RoverArm,
    tasks: list[ExtraTask],
    motion: MotionConfig,
    weights: WeightsConfig,
    gains: list[float],
) -> None:
    """The tasks, motion, weights and gains of the base scenario (``prefix`` "") or of one phase."""
    n, r = geometry.num_links, len(tasks)
    layout = geometry.with_tasks(r)
    constrained = layout.num_constraints > 0
    joints_field = "robot.arm.joints" if isinstance(geometry.arm, ArmOutline) else "robot.link_lengths"
    per_link = f"one per {joints_field} entry, n = {n}"
    per_task = f"one per {prefix}extra_tasks entry, r = {r}"
    for k, task in enumerate(tasks):
        try:
            task.validate(geometry)
        except ValueError as error:
            message = str(error).removeprefix("extra_tasks: ")
            raise ScenarioError(f"{prefix}extra_tasks[{k}]: {message}") from None
    _time(motion.duration, f"{prefix}motion.duration")
    _vector(
        motion.end_effector_target,
        f"{prefix}motion.end_effector_target",
        layout.num_end_effector,
        why=END_EFFECTOR_ENTRIES.get(layout.num_end_effector, ""),
        limit=MAX_LENGTH,
    )
    _vector(motion.extra_task_target, f"{prefix}motion.extra_task_target", r, why=per_task, limit=MAX_LENGTH)
    if motion.time_scaling not in TIME_SCALINGS:
        raise ScenarioError(
            f"{prefix}motion.time_scaling: {shown(motion.time_scaling)} is not one of {', '.join(TIME_SCALINGS)}"
        )
    _vector(weights.rover_rates, f"{prefix}weights.rover_rates", layout.num_base, nonnegative=True)
    _vector(weights.arm_rates, f"{prefix}weights.arm_rates", n, nonnegative=True, why=per_link)
    if constrained and weights.nonholonomic is None:
        raise ScenarioError(f"{prefix}weights.nonholonomic: required key is missing")
    if not constrained and weights.nonholonomic is not None:
        raise ScenarioError(
            f"{prefix}weights.nonholonomic: a {geometry.drive.label} has no no-slip row to weight; remove it"
        )
    if constrained:
        _vector([weights.nonholonomic], f"{prefix}weights.nonholonomic", 1, nonnegative=True)
    _vector(weights.end_effector, f"{prefix}weights.end_effector", layout.num_end_effector, nonnegative=True)
    _vector(weights.extra_tasks, f"{prefix}weights.extra_tasks", r, nonnegative=True, why=per_task)
    rows_why = f"rows of J: {layout.num_constraints} no-slip + {layout.num_end_effector} end-effector + {per_task}"
    gain_values = _vector(gains, f"{prefix}feedback_gains", layout.num_rows, nonnegative=True, why=rows_why)
    for k in range(layout.num_constraints):
        if gain_values[k] != 0:
            raise ScenarioError(
                f"{prefix}feedback_gains[{k}]: the non-holonomic row has no position to correct; "
                f"must be 0, got {gain_values[k]}"
            )
    if not any(weights.rover_rates) and not any(weights.arm_rates):
        if layout.num_rows != layout.num_configurations:
            square = layout.num_configurations - layout.num_constraints - layout.num_end_effector
            raise ScenarioError(
                f"{prefix}extra_tasks: with zero rover_rates and arm_rates weights (W_v = 0) J must be square, "
                f"so an arm of {n} links on a {geometry.drive.label} needs exactly {square} extra tasks, got {r}"
            )
        row_weights = [*([weights.nonholonomic] if constrained else []), *weights.end_effector, *weights.extra_tasks]
        if min(row_weights) <= 0:
            raise ScenarioError(
                f"{prefix}weights: with W_v = 0 every task weight (nonholonomic, end_effector, extra_tasks) must be > 0"
            )


def _validate_phases(scenario: Scenario) -> None:
    """Start times in order and inside the run; each phase's sizes against its own task set."""
    geometry = scenario.geometry
    tasks, weights, gains = list(scenario.extra_tasks), scenario.weights, scenario.feedback_gains
    previous_start = 0.0
    for k, phase in enumerate(scenario.phases):
        prefix = f"phases[{k}]."
        _positive(phase.start_time, f"{prefix}start_time")
        if phase.start_time < previous_start + MIN_TIME:
            raise ScenarioError(
                f"{prefix}start_time: phases must start in order, {MIN_TIME:g} s or more after {previous_start} s; "
                f"got {phase.start_time}"
            )
        if phase.start_time >= scenario.simulation_duration:
            raise ScenarioError(
                f"{prefix}start_time: must be before simulation_duration ({scenario.simulation_duration} s), "
                f"got {phase.start_time}"
            )
        previous_start = phase.start_time
        changed = phase.extra_tasks is not None and list(phase.extra_tasks) != tasks
        if changed and (phase.weights is None or phase.feedback_gains is None):
            missing = "weights" if phase.weights is None else "feedback_gains"
            raise ScenarioError(f"{prefix}{missing}: required when the phase changes extra_tasks")
        tasks = list(phase.extra_tasks) if phase.extra_tasks is not None else tasks
        weights = phase.weights or weights
        gains = phase.feedback_gains if phase.feedback_gains is not None else gains
        _validate_stage(prefix, geometry, tasks, phase.motion, weights, gains)


#: The ``limits:`` keys of the arm; the others are the rover's, each belonging to the drives whose
#: limits (``DriveModel.limits_type``) have a field of that name.
ARM_LIMITS = RateLimits.arm_fields


def rover_limit_names() -> tuple[str, ...]:
    """The ``limits:`` keys of a rover: every key of the format that is not the arm's."""
    return tuple(item.name for item in dataclasses.fields(LimitsConfig) if item.name not in ARM_LIMITS)


def _validate_drive_limit(name: str, value: float, limits_type: type) -> None:
    """One of the drive's limits: inside its field's ``open_range`` where it has one, else > 0."""
    metadata = {item.name: item.metadata for item in dataclasses.fields(limits_type)}[name]
    if "open_range" not in metadata:
        _positive(value, f"limits.{name}")
        return
    low, high = metadata["open_range"]
    if not low < value < high:
        raise ScenarioError(f"limits.{name}: must be in {metadata['range_text']}, got {value}")


def _validate_limits(limits: LimitsConfig, geometry: RoverArm, initial_configuration: list[float]) -> None:
    drive, n = geometry.drive, geometry.num_links
    for name in rover_limit_names():
        if getattr(limits, name) is not None and name not in drive.limit_names:
            raise ScenarioError(
                f"limits.{name}: does not belong to a {drive.label} (its limits: {', '.join(drive.limit_names)}); "
                "remove it"
            )
    for name in drive.limit_names:
        if getattr(limits, name) is not None:
            _validate_drive_limit(name, getattr(limits, name), drive.limits_type)
    if limits.max_joint_rates is not None:
        rates = _vector(limits.max_joint_rates, "limits.max_joint_rates", n, why="one per arm joint")
        if np.any(rates <= 0):
            raise ScenarioError(f"limits.max_joint_rates: entries must be > 0 rad/s, got {shown(rates.tolist())}")
    _positive(limits.position_horizon, "limits.position_horizon")
    theta = np.asarray(initial_configuration, float)[geometry.layout.arm]
    lower = upper = None
    if limits.joint_lower is not None:
        lower = _vector(limits.joint_lower, "limits.joint_lower", n, why="one per arm joint")
        if np.any(theta < lower):
            raise ScenarioError(
                f"limits.joint_lower: the initial joint angles {shown(theta.tolist())} "
                f"are below it ({shown(lower.tolist())})"
            )
    if limits.joint_upper is not None:
        upper = _vector(limits.joint_upper, "limits.joint_upper", n, why="one per arm joint")
        if np.any(theta > upper):
            raise ScenarioError(
                f"limits.joint_upper: the initial joint angles {shown(theta.tolist())} "
                f"are above it ({shown(upper.tolist())})"
            )
    if lower is not None and upper is not None and np.any(lower >= upper):
        raise ScenarioError(
            f"limits.joint_lower: must be below limits.joint_upper entry by entry, got {shown(lower.tolist())} "
            f"and {shown(upper.tolist())}"
        )


def _validate_plant(scenario: Scenario) -> None:
    plant = scenario.plant
    if plant not in PLANT_NAMES:
        raise ScenarioError(f"plant: {shown(plant)} is not one of {', '.join(PLANT_NAMES)}")


def _validate_controller(config: ControllerConfig) -> None:
    if config.sample_period is not None:
        _positive(config.sample_period, "controller.sample_period")
    robust = config.singularity_robust
    if robust is not None:
        _positive(robust.threshold, "controller.singularity_robust.threshold")
        _positive(robust.max_damping, "controller.singularity_robust.max_damping")


def _length(value: float, name: str) -> None:
    _positive(value, name, limit=MAX_LENGTH)
    if value < MIN_LENGTH:
        raise ScenarioError(f"{name}: must be at least {MIN_LENGTH:g} m, got {value:g}")


def _validate_drive(robot: RobotConfig) -> None:
    """Exactly one of ``rover_length`` and ``drive``, and the drive's lengths."""
    drive = robot.drive
    if drive is None:
        if robot.rover_length is None:
            raise ScenarioError("robot.rover_length: required key is missing")
        _length(robot.rover_length, "robot.rover_length")
        return
    if robot.rover_length is not None:
        raise ScenarioError(
            "robot.drive: give robot.rover_length (the short form of !Ackermann) or robot.drive, not both"
        )
    for name, zero_allowed in drive.dimensions.items():
        value = getattr(drive, name)
        if not zero_allowed:
            _length(value, f"robot.drive.{name}")
            continue
        try:
            good = math.isfinite(value) and 0 <= value <= MAX_LENGTH
        except TypeError:
            good = False
        if not good:
            raise ScenarioError(f"robot.drive.{name}: must be a finite number >= 0 m, got {shown(value)}")


def validate_run_settings(scenario: Scenario) -> None:
    """Check ``simulator_config``, ``simulation_duration`` and ``log_period``: the settings that
    :func:`~roverarm_drake.run.simulation.simulate` checks again before it runs (a field edited in place,
    ``scenario.log_period = 0``, would otherwise reach Drake).

    Raises:
        ScenarioError: one line naming the field and what is allowed.
    """
    config = scenario.simulator_config
    schemes = GetIntegrationSchemes()
    if config.integration_scheme not in schemes:
        raise ScenarioError(
            f"simulator_config.integration_scheme: {shown(config.integration_scheme)} "
            f"is not one of {', '.join(schemes)}"
        )
    _positive(config.max_step_size, "simulator_config.max_step_size")
    _positive(config.accuracy, "simulator_config.accuracy")
    if config.start_time != 0:
        raise ScenarioError(
            "simulator_config.start_time: must be 0 (motions and phases are timed from t = 0), "
            f"got {config.start_time:g}"
        )
    if not (math.isfinite(config.target_realtime_rate) and config.target_realtime_rate >= 0):
        raise ScenarioError(
            "simulator_config.target_realtime_rate: must be 0 (as fast as possible) or a finite number > 0, "
            f"got {config.target_realtime_rate:g}"
        )
    _time(scenario.simulation_duration, "simulation_duration")
    _time(scenario.log_period, "log_period")
    if scenario.log_period > scenario.simulation_duration:
        raise ScenarioError(
            f"log_period: must not exceed simulation_duration ({scenario.simulation_duration} s), "
            f"got {scenario.log_period}"
        )


def validate_scenario(scenario: Scenario) -> None:
    """Check every size, sign and value of ``scenario``.

    Raises:
        ScenarioError: one line naming the field and what is allowed.
    """
    robot = scenario.robot
    _validate_drive(robot)
    _validate_arm(robot)
    geometry = scenario.geometry
    _vector(
        scenario.initial_configuration,
        "initial_configuration",
        geometry.num_configurations,
        why=f"x_f, y_f, phi and {_per_joint(scenario)}",
        limit=MAX_LENGTH,
    )
    _validate_stage(
        "", geometry, list(scenario.extra_tasks), scenario.motion, scenario.weights, scenario.feedback_gains
    )

    validate_run_settings(scenario)
    _validate_controller(scenario.controller)
    _validate_plant(scenario)
    if scenario.limits is not None:
        _validate_limits(scenario.limits, geometry, scenario.initial_configuration)
    _validate_phases(scenario)
    try:
        validate_multibody_config(scenario.multibody)
    except MultibodyConfigError as error:
        raise ScenarioError(str(error)) from None

    _check_tasks_defined_at_start(scenario)
    _validate_success(scenario)
    _validate_obstacles(scenario)
    check_run_cost(scenario)


def _validate_obstacles(scenario: Scenario) -> None:
    """``obstacles`` and ``avoidance``: sizes, poses, the settings; the robot's collision geometry needs the
    planar arm and a body of some length, or an arm of a URDF file (its links' collision geometry) on the
    kinematic plant."""
    try:
        validate_obstacles(scenario.obstacles, scenario.avoidance)
    except ValueError as error:
        raise ScenarioError(str(error)) from None
    if not scenario.obstacles:
        return
    model_arm = scenario.model_arm
    if model_arm is not None and not model_arm.file.lower().endswith(".urdf"):
        raise ScenarioError(
            f"obstacles: a model arm's collision geometry is read from its .urdf file, got {model_arm.file!r}"
        )
    if scenario.plant == "multibody" and model_arm is not None:
        raise ScenarioError(MULTIBODY_MODEL_ARM_REFUSAL)
    if scenario.avoidance.enabled and scenario.controller.solver not in ("dls", "qp", "holistic"):
        raise ScenarioError(
            "avoidance.enabled: the distance rows need controller.solver dls, qp or holistic, "
            f"got {scenario.controller.solver}"
        )
    if model_arm is None and not scenario.avoidance.collision_geometry().length_of_body(scenario.geometry) > 0:
        raise ScenarioError("avoidance.body_length: the drive has no lever (R to P); give the body's length (m)")


def _per_joint(scenario: Scenario) -> str:
    """How a message names the arm's joints: one per link length, or per joint of the model file's arm."""
    arm = scenario.robot.arm
    field_name = (
        "robot.arm.joints" if isinstance(arm, ModelArm) else "robot.arm.link_lengths" if arm else "robot.link_lengths"
    )
    return f"one per {field_name} entry, n = {scenario.geometry.num_links}"


def _validate_link_lengths(values: list[float], name: str) -> None:
    lengths = _vector(values, name, limit=MAX_LENGTH)
    if len(lengths) < 1:
        raise ScenarioError(f"{name}: expected at least one link length (m)")
    if len(lengths) > MAX_LIST_ENTRIES:
        raise ScenarioError(f"{name}: at most {MAX_LIST_ENTRIES} links, got {len(lengths)}")
    if np.any(lengths < MIN_LENGTH):
        raise ScenarioError(f"{name}: entries must be at least {MIN_LENGTH:g} m, got {shown(lengths.tolist())}")


def _validate_arm(robot: RobotConfig) -> None:
    """Exactly one of ``link_lengths`` and ``arm``; what an arm says that needs no parser (its file, frames and
    joints are checked where the planning step reads the model)."""
    arm = robot.arm
    if arm is None:
        _validate_link_lengths(robot.link_lengths, "robot.link_lengths")
        return
    if robot.link_lengths:
        raise ScenarioError("robot.arm: give robot.link_lengths (the short form of !PlanarArm) or robot.arm, not both")
    if isinstance(arm, PlanarArm):
        _validate_link_lengths(arm.link_lengths, "robot.arm.link_lengths")
        return
    for name in ("file", "base_frame", "tip_frame"):
        if not getattr(arm, name).strip():
            raise ScenarioError(f"robot.arm.{name}: must not be empty")
    if not arm.joints:
        raise ScenarioError("robot.arm.joints: name at least one controlled joint of the model")
    repeated = sorted({joint for joint in arm.joints if arm.joints.count(joint) > 1})
    if repeated:
        raise ScenarioError(f"robot.arm.joints: each joint once; repeated: {', '.join(repeated)}")
    if arm.tip_task not in TIP_TASKS:
        raise ScenarioError(f"robot.arm.tip_task: {shown(arm.tip_task)} is not one of {', '.join(TIP_TASKS)}")
    if arm.tip_axis is not None:
        if TIP_TASKS[arm.tip_task].axis is None:
            raise ScenarioError(f"robot.arm.tip_axis: only tip_task position_and_axis has one, not {arm.tip_task}")
        axis = _vector(arm.tip_axis, "robot.arm.tip_axis", 3, why="x, y, z in the tip frame", limit=MAX_LENGTH)
        if not np.linalg.norm(axis) > 1e-9:
            raise ScenarioError(f"robot.arm.tip_axis: must have a length > 0, got {axis.tolist()}")
    if arm.tip_offset is not None:
        _vector(arm.tip_offset, "robot.arm.tip_offset", 3, why="x, y, z in the tip frame, m", limit=MAX_LENGTH)
    for joint, value in arm.locked.items():
        _vector([value], f"robot.arm.locked.{one_line(joint, 80)}", 1, limit=MAX_LENGTH)
        if joint in arm.joints:
            raise ScenarioError(f"robot.arm.locked.{one_line(joint, 80)}: is also among robot.arm.joints")
    mount = arm.mount or MountConfig()
    xyz = _vector(mount.xyz, "robot.arm.mount.xyz", 3, why="x, y, z of the base frame from P, m", limit=MAX_LENGTH)
    _vector(mount.rpy, "robot.arm.mount.rpy", 3, why="roll, pitch, yaw, rad", limit=MAX_LENGTH)
    if xyz[2] < 0:
        raise ScenarioError(
            f"robot.arm.mount.xyz: z = {xyz[2]:g} m puts the arm's base under the ground; it must be >= 0"
        )


def _validate_success(scenario: Scenario) -> None:
    """The success criterion: positive tolerances, known task names, limits to hold, a known stop."""
    success = scenario.success
    _positive(success.tolerance, "success.tolerance")
    union: list[ExtraTask] = []
    for tasks in [scenario.extra_tasks, *(p.extra_tasks for p in scenario.phases if p.extra_tasks is not None)]:
        union.extend(task for task in tasks if task not in union)
    names = [END_EFFECTOR_TASK, *task_column_names(union)]
    for k, entry in enumerate(success.task_tolerances):
        if entry.task not in names:
            raise ScenarioError(
                f"success.task_tolerances[{k}].task: {shown(entry.task)} is not one of {', '.join(names)}"
            )
        _positive(entry.tolerance, f"success.task_tolerances[{k}].tolerance")
    for k, task in enumerate(success.held_short):
        if task not in names:
            raise ScenarioError(f"success.held_short[{k}]: {shown(task)} is not one of {', '.join(names)}")
    if success.within_limits and scenario.limits is None and scenario.model_arm is None:
        # An arm of a model file has the file's joint limits: the planning step checks there are some.
        raise ScenarioError("success.within_limits: the scenario has no limits to hold; add limits or remove it")
    if success.max_joint_rate is not None:
        _positive(success.max_joint_rate, "success.max_joint_rate")
    if success.max_tracking_error is not None:
        _positive(success.max_tracking_error, "success.max_tracking_error")
    if success.expect_stop is not None and success.expect_stop not in EXPECTED_STOPS:
        raise ScenarioError(
            f"success.expect_stop: {shown(success.expect_stop)} is not one of {', '.join(EXPECTED_STOPS)}"
        )


def _check_tasks_defined_at_start(scenario: Scenario) -> None:
    """:func:`check_tasks_defined_at_start` on the scenario's robot; for an arm of a model file the planning
    step runs it on the arm it builds."""
    if scenario.model_arm is None:
        check_tasks_defined_at_start(scenario, scenario.geometry)


def check_tasks_defined_at_start(scenario: Scenario, robot: RoverArm) -> None:
    """Every row of ``X`` and ``J`` of ``robot`` finite at ``initial_configuration`` (a heading toward P is not).

    Raises:
        ScenarioError: one line naming ``initial_configuration`` or the task.
    """
    q = np.asarray(scenario.initial_configuration, float)
    tip_rows = robot.layout.num_end_effector
    with np.errstate(all="ignore"):
        try:
            position, jacobian = end_effector_position_and_jacobian(q, robot)
            rows = [np.append(jacobian[k], position[k]) for k in range(tip_rows)]
            rows += [np.append(task.jacobian(robot, q), task.value(robot, q)) for task in scenario.tasks]
        except (ArithmeticError, ValueError, np.linalg.LinAlgError) as error:
            raise ScenarioError(f"extra_tasks: not defined at initial_configuration: {one_line(error)}") from None
    bad = [k for k in range(len(rows)) if not np.all(np.isfinite(rows[k]))]
    if not bad:
        return
    if bad[0] < tip_rows:
        raise ScenarioError("initial_configuration: the end-effector position or its Jacobian is not finite")
    k = bad[0] - tip_rows
    raise ScenarioError(
        f"extra_tasks[{k}]: {type(scenario.tasks[k]).__name__} is not defined at initial_configuration "
        "(its value or Jacobian row is not finite there)"
    )


def check_run_length(
    scenario: Scenario, duration: float | None = None, duration_name: str = "simulation_duration"
) -> None:
    """Refuse a run too long for its settings, naming the field to change: more than
    :data:`MAX_LOG_SAMPLES` log samples, more than :data:`MAX_PACED_WALL_TIME` of paced wall-clock
    time, or more than :data:`MAX_STEPS` steps at the largest step size
    (``simulator_config.max_step_size``, ``multibody.time_step``, ``controller.sample_period``).

    Args:
        scenario: the scenario (its sizes and signs already valid).
        duration: the simulated time (s); the scenario's ``simulation_duration`` when None.
        duration_name: how the message names the duration (``--duration`` from the CLI).

    Raises:
        ScenarioError: one line naming the field and the limit; also for a duration that is not
            a finite number > 0.
    """
    end = scenario.simulation_duration if duration is None else duration
    if not (isinstance(end, int | float) and not isinstance(end, bool) and math.isfinite(end) and end > 0):
        raise ScenarioError(f"{duration_name}: must be a finite number > 0 s, got {end!r}")
    samples = end / scenario.log_period
    if samples > MAX_LOG_SAMPLES:
        raise ScenarioError(
            f"log_period: {scenario.log_period:g} s over {duration_name} {end:g} s logs {samples:.3g} samples, "
            f"more than {MAX_LOG_SAMPLES:.0e}; raise log_period or shorten the run"
        )
    config = scenario.simulator_config
    if config.target_realtime_rate > 0 and end / config.target_realtime_rate > MAX_PACED_WALL_TIME:
        raise ScenarioError(
            f"simulator_config.target_realtime_rate: {config.target_realtime_rate:g} paces {duration_name} {end:g} s "
            f"to {end / config.target_realtime_rate:.3g} s of wall-clock time, more than {MAX_PACED_WALL_TIME:g} s"
        )
    periods = [
        ("simulator_config.max_step_size", config.max_step_size),
        ("multibody.time_step", scenario.multibody.time_step),
    ]
    if scenario.controller.sample_period is not None:
        periods.append(("controller.sample_period", scenario.controller.sample_period))
    for name, period in periods:
        if period is not None and end / period > MAX_STEPS:
            raise ScenarioError(
                f"{name}: {period:g} s over {duration_name} {end:g} s takes {end / period:.3g} steps, "
                f"more than {MAX_STEPS:.0e}; raise {name} or shorten the run"
            )


def check_run_cost(
    scenario: Scenario, duration: float | None = None, duration_name: str = "simulation_duration"
) -> None:
    """Refuse a run whose predicted cost is absurd, naming the field to change.

    Limits: the run's length (:func:`check_run_length`); ``simulator_config.accuracy`` at least
    :data:`MIN_ACCURACY`; and with fixed steps of an explicit scheme, ``max(K) * max_step_size`` at most
    :data:`MAX_FIXED_STEP_GAIN` (beyond it the loop ``e' = -K e`` diverges at that step), and with
    error control at most :data:`MAX_STIFF_GAIN` (beyond it stability, not accuracy, sets the steps).

    Args:
        scenario: the scenario (its sizes and signs already valid).
        duration: the simulated time (s); the scenario's ``simulation_duration`` when None.
        duration_name: how the message names the duration (``--duration`` from the CLI).

    Raises:
        ScenarioError: one line naming the field and the limit.
    """
    check_run_length(scenario, duration, duration_name)
    config = scenario.simulator_config
    if config.accuracy < MIN_ACCURACY:
        raise ScenarioError(
            f"simulator_config.accuracy: must be at least {MIN_ACCURACY:g} (double precision), got {config.accuracy:g}"
        )
    gains = [*scenario.feedback_gains, *(g for phase in scenario.phases for g in (phase.feedback_gains or []))]
    if config.integration_scheme in IMPLICIT_SCHEMES or not gains:
        return
    fixed = not config.use_error_control or config.integration_scheme in FIXED_STEP_SCHEMES
    product = max(gains) * config.max_step_size
    if fixed and product > MAX_FIXED_STEP_GAIN:
        raise ScenarioError(
            f"feedback_gains: max K * simulator_config.max_step_size = {product:.3g} exceeds "
            f"{MAX_FIXED_STEP_GAIN:g}, where fixed explicit steps diverge; lower K or the step"
        )
    if product > MAX_STIFF_GAIN:
        raise ScenarioError(
            f"feedback_gains: max K * simulator_config.max_step_size = {product:.3g} exceeds {MAX_STIFF_GAIN:g}: "
            f"the loop is too stiff for explicit {config.integration_scheme}; lower K or use an implicit scheme"
        )
