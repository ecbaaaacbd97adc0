"""Scenario files: typed YAML (SI units) loaded strictly with ``yaml_load_typed``.

See the README's "Scenario format" for every key. Unknown keys are errors,
required keys must be present, and :func:`validate_scenario` checks sizes,
signs and finiteness, raising :class:`ScenarioError` with a one-line message
that names the field.
"""

import dataclasses
import math
import typing
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import numpy as np
import yaml
from pydrake.common.yaml import yaml_load, yaml_load_typed
from pydrake.systems.analysis import GetIntegrationSchemes, SimulatorConfig

from roverarm_drake.control import ConfigurationControlLaw, ControlWeights
from roverarm_drake.kinematics import RoverArmGeometry
from roverarm_drake.multibody.config import MultibodyConfig, MultibodyConfigError, validate_multibody_config
from roverarm_drake.tasks import TASK_TYPES, ExtraTask

#: A task entry of a scenario: one of the tagged task kinds (``!RoverHeading {}``...).
ExtraTaskConfig = typing.Union[TASK_TYPES]  # noqa: UP007 - yaml_load_typed reads typing.Union

_REQUIRED = {"required": True}
#: Time scalings of the straight-line motion (``motion.time_scaling``).
TIME_SCALINGS = ("linear", "quintic")


class ScenarioError(ValueError):
    """A scenario that cannot run; the message is one line naming the field."""


@dataclass
class RobotConfig:
    """Lengths (m): ``rover_length`` l from R to P, ``link_lengths`` l_1..l_n."""

    rover_length: float = field(default=math.nan, metadata=_REQUIRED)
    link_lengths: list[float] = field(default_factory=list, metadata=_REQUIRED)


@dataclass
class MotionConfig:
    """Eq. 30: straight lines in task space from the start over ``duration`` (s), then hold.

    ``time_scaling`` (optional) is how the motion runs along its line: ``linear``
    (the paper's constant rate, a step of speed at both ends) or ``quintic``
    (``10 s^3 - 15 s^4 + 6 s^5``: zero rate and acceleration at both ends).
    """

    duration: float = field(default=math.nan, metadata=_REQUIRED)
    end_effector_target: list[float] = field(default_factory=list, metadata=_REQUIRED)
    extra_task_target: list[float] = field(default_factory=list, metadata=_REQUIRED)
    time_scaling: str = "linear"


@dataclass
class WeightsConfig:
    """Diagonals of ``W_v = diag(W_a, W_b)`` and ``W_t = diag(W_r, W_e, W_c)``."""

    rover_rates: list[float] = field(default_factory=list, metadata=_REQUIRED)
    arm_rates: list[float] = field(default_factory=list, metadata=_REQUIRED)
    nonholonomic: float = field(default=math.nan, metadata=_REQUIRED)
    end_effector: list[float] = field(default_factory=list, metadata=_REQUIRED)
    extra_tasks: list[float] = field(default_factory=list, metadata=_REQUIRED)


@dataclass
class Scenario:
    """One simulation: robot, start, tasks, motion, weights, gains, integrator."""

    robot: RobotConfig = field(default_factory=RobotConfig, metadata=_REQUIRED)
    initial_configuration: list[float] = field(default_factory=list, metadata=_REQUIRED)
    extra_tasks: list[ExtraTaskConfig] = field(default_factory=list, metadata=_REQUIRED)
    motion: MotionConfig = field(default_factory=MotionConfig, metadata=_REQUIRED)
    weights: WeightsConfig = field(default_factory=WeightsConfig, metadata=_REQUIRED)
    feedback_gains: list[float] = field(default_factory=list, metadata=_REQUIRED)
    simulator_config: SimulatorConfig = field(default_factory=SimulatorConfig, metadata=_REQUIRED)
    simulation_duration: float = field(default=math.nan, metadata=_REQUIRED)
    log_period: float = field(default=math.nan, metadata=_REQUIRED)
    multibody: MultibodyConfig = field(default_factory=MultibodyConfig)

    @property
    def geometry(self) -> RoverArmGeometry:
        """The robot's lengths as a :class:`RoverArmGeometry`."""
        return RoverArmGeometry(self.robot.rover_length, tuple(self.robot.link_lengths))

    @property
    def tasks(self) -> tuple[ExtraTask, ...]:
        """The extra tasks, in row order."""
        return tuple(self.extra_tasks)

    @property
    def control_weights(self) -> ControlWeights:
        """``W_v``, ``W_t`` and ``K`` as the controller takes them."""
        w = self.weights
        return ControlWeights(
            velocity=np.array([*w.rover_rates, *w.arm_rates], float),
            task=np.array([w.nonholonomic, *w.end_effector, *w.extra_tasks], float),
            gains=np.array(self.feedback_gains, float),
        )


def _one_line(text: str) -> str:
    return " ".join(str(text).split())


def _check_required(raw: object, schema: type, path: str) -> None:
    """Every field marked required must be present in the YAML mapping."""
    if not isinstance(raw, dict):
        raise ScenarioError(f"{path or 'scenario'}: expected a mapping of keys, got {type(raw).__name__}")
    for item in dataclasses.fields(schema):
        name = f"{path}.{item.name}" if path else item.name
        if item.metadata.get("required") and item.name not in raw:
            raise ScenarioError(f"{name}: required key is missing")
        if item.name in raw and dataclasses.is_dataclass(item.type) and item.type is not SimulatorConfig:
            _check_required(raw[item.name], item.type, name)


def builtin_scenario_names() -> list[str]:
    """Names the CLI knows without a file (``paper``, ...)."""
    folder = resources.files("roverarm_drake") / "scenarios"
    return sorted(Path(str(entry)).stem for entry in folder.iterdir() if str(entry).endswith(".yaml"))


def resolve_scenario_path(name_or_path: str | Path) -> Path:
    """A scenario file path, from a path or a built-in name."""
    path = Path(name_or_path)
    if path.suffix in (".yaml", ".yml") or path.exists():
        if not path.is_file():
            raise ScenarioError(f"scenario: no such file {str(path)!r}")
        return path
    if str(name_or_path) in builtin_scenario_names():
        return Path(str(resources.files("roverarm_drake") / "scenarios" / f"{name_or_path}.yaml"))
    raise ScenarioError(
        f"scenario: {str(name_or_path)!r} is neither a file nor a built-in name "
        f"(allowed names: {', '.join(builtin_scenario_names())})"
    )


def parse_scenario(text: str) -> Scenario:
    """Parse and validate scenario YAML text.

    Raises:
        ScenarioError: bad YAML, unknown or missing keys, wrong types or values.
    """
    try:
        raw = yaml_load(data=text)
    except yaml.YAMLError as error:
        raise ScenarioError(f"scenario: invalid YAML: {_one_line(error)}") from None
    _check_required(raw, Scenario, "")
    try:
        scenario = yaml_load_typed(schema=Scenario, data=text)
    except RuntimeError as error:
        raise ScenarioError(f"scenario: {_one_line(error)}") from None
    validate_scenario(scenario)
    return scenario


def load_scenario(name_or_path: str | Path) -> Scenario:
    """Load and validate a scenario from a YAML file or a built-in name (``paper``)."""
    path = resolve_scenario_path(name_or_path)
    return parse_scenario(path.read_text())


def _vector(values: object, name: str, size: int | None = None, nonnegative: bool = False, why: str = "") -> np.ndarray:
    array = np.asarray(values, dtype=float)
    if size is not None and array.shape != (size,):
        raise ScenarioError(f"{name}: expected {size} entries{f' ({why})' if why else ''}, got {array.size}")
    if not np.all(np.isfinite(array)):
        raise ScenarioError(f"{name}: entries must be finite numbers (no NaN or inf), got {array.tolist()}")
    if nonnegative and np.any(array < 0):
        raise ScenarioError(f"{name}: entries must be >= 0, got {array.tolist()}")
    return array


def _positive(value: float, name: str) -> None:
    if not (math.isfinite(value) and value > 0):
        raise ScenarioError(f"{name}: must be a finite number > 0, got {value}")


def validate_scenario(scenario: Scenario) -> None:
    """Check every size, sign and value of ``scenario``.

    Raises:
        ScenarioError: one line naming the field and what is allowed.
    """
    robot = scenario.robot
    _positive(robot.rover_length, "robot.rover_length")
    if len(robot.link_lengths) < 1:
        raise ScenarioError("robot.link_lengths: expected at least one link length (m)")
    lengths = _vector(robot.link_lengths, "robot.link_lengths")
    if np.any(lengths <= 0):
        raise ScenarioError(f"robot.link_lengths: entries must be > 0 m, got {lengths.tolist()}")
    geometry = scenario.geometry
    n, r = geometry.num_links, len(scenario.extra_tasks)

    per_link = f"one per robot.link_lengths entry, n = {n}"
    per_task = f"one per extra_tasks entry, r = {r}"
    _vector(scenario.initial_configuration, "initial_configuration", n + 3, why=f"x_f, y_f, phi and {per_link}")
    for k, task in enumerate(scenario.extra_tasks):
        try:
            task.validate(geometry)
        except ValueError as error:
            raise ScenarioError(f"extra_tasks[{k}]: {error}") from None

    motion = scenario.motion
    _positive(motion.duration, "motion.duration")
    _vector(motion.end_effector_target, "motion.end_effector_target", 2)
    _vector(motion.extra_task_target, "motion.extra_task_target", r, why=per_task)
    if motion.time_scaling not in TIME_SCALINGS:
        raise ScenarioError(f"motion.time_scaling: {motion.time_scaling!r} is not one of {', '.join(TIME_SCALINGS)}")

    weights = scenario.weights
    _vector(weights.rover_rates, "weights.rover_rates", 3, nonnegative=True)
    _vector(weights.arm_rates, "weights.arm_rates", n, nonnegative=True, why=per_link)
    _vector([weights.nonholonomic], "weights.nonholonomic", 1, nonnegative=True)
    _vector(weights.end_effector, "weights.end_effector", 2, nonnegative=True)
    _vector(weights.extra_tasks, "weights.extra_tasks", r, nonnegative=True, why=per_task)
    gains = _vector(
        scenario.feedback_gains, "feedback_gains", r + 3, nonnegative=True, why=f"rows of J: 3 + {per_task}"
    )
    if gains[0] != 0:
        raise ScenarioError(
            f"feedback_gains[0]: the non-holonomic row has no position to correct; must be 0, got {gains[0]}"
        )
    control = scenario.control_weights
    if not np.any(control.velocity):
        if r != n:
            raise ScenarioError(
                f"extra_tasks: with zero rover_rates and arm_rates weights (W_v = 0) J must be square, "
                f"so an arm of {n} links needs exactly {n} extra tasks, got {r}"
            )
        if np.any(control.task <= 0):
            raise ScenarioError(
                "weights: with W_v = 0 every task weight (nonholonomic, end_effector, extra_tasks) must be > 0"
            )

    config = scenario.simulator_config
    schemes = GetIntegrationSchemes()
    if config.integration_scheme not in schemes:
        raise ScenarioError(
            f"simulator_config.integration_scheme: {config.integration_scheme!r} is not one of {', '.join(schemes)}"
        )
    _positive(config.max_step_size, "simulator_config.max_step_size")
    _positive(config.accuracy, "simulator_config.accuracy")
    _positive(scenario.simulation_duration, "simulation_duration")
    _positive(scenario.log_period, "log_period")
    if scenario.log_period > scenario.simulation_duration:
        raise ScenarioError(
            f"log_period: must not exceed simulation_duration ({scenario.simulation_duration} s), "
            f"got {scenario.log_period}"
        )

    try:
        validate_multibody_config(scenario.multibody)
    except MultibodyConfigError as error:
        raise ScenarioError(str(error)) from None

    law = ConfigurationControlLaw(geometry, scenario.tasks)
    if not np.any(control.velocity):
        determinant = np.linalg.det(law.jacobian(np.asarray(scenario.initial_configuration, float)))
        if abs(determinant) < law.singular_tolerance:
            raise ScenarioError(
                f"initial_configuration: J is singular at the start (det J = {determinant:.3g}) and W_v = 0; "
                "move the arm tip off the rover's lateral axis or add rover_rates / arm_rates damping"
            )
