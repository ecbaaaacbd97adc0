"""Sweep specs: typed YAML loaded strictly, like scenarios (``yaml_load_typed`` for the fixed keys).

A spec names a base (a scenario, or ``generator: reaching``), how many samples
and the seed, the scenario keys to ``vary`` by dotted path with a distribution
each, and named ``variants`` (dotted-path overrides) that every sample runs
under. Unknown keys, wrong kinds and bad sizes raise :class:`SpecError` with one
line naming the field. Whether a dotted path and its values fit the scenario
schema is checked here too, against the :class:`~roverarm_drake.scenario.schema.Scenario`
dataclasses (the schema, no algorithm).
"""

import dataclasses
import hashlib
import json
import math
import typing
from dataclasses import dataclass, field
from pathlib import Path

import yaml
from pydrake.common.yaml import yaml_load, yaml_load_typed
from pydrake.systems.analysis import SimulatorConfig

from roverarm_drake.apps.study.obstacle_options import ReachingObstacles, obstacle_options_error
from roverarm_drake.run.simulation import STALL_BLOCKS, STALL_FACTOR, STALL_WINDOW
from roverarm_drake.scenario.safe_yaml import YamlInputError, check_yaml_text, read_text_file
from roverarm_drake.scenario.schema import Scenario

#: Plants a sweep can drive.
PLANTS = ("kinematic", "multibody")
#: Random bases a sweep can draw from instead of a scenario.
GENERATORS = ("reaching", "spatial_reaching")
#: What a sweep's success judges: every active task, or the tip's entries alone.
JUDGED = ("all", "end_effector")
#: Distributions of a ``vary`` entry.
DISTRIBUTIONS = ("uniform", "choice", "grid")
_REQUIRED = {"required": True}
#: Most runs a spec may ask for (samples x grid points x variants).
MAX_RUNS = 1_000_000


class SpecError(ValueError):
    """A sweep spec that cannot run; the message is one line naming the field."""


@dataclass
class ReachingOptions:
    """Settings of the ``reaching`` generator's scenarios (SI).

    ``feedback_gain`` is every entry of ``K`` but the non-holonomic row's (1/s; in ``tip_only`` the
    tip rows', the soft tasks have their own); ``sample_period`` (s) samples the controller, None for a
    continuous one. ``mode`` is ``fixed_tasks`` (heading and elbow angles prescribed, ``J`` square) or
    ``tip_only`` (the tip's target alone, anywhere within ``target_radius`` (m) of P). ``obstacles``
    draws upright cylinders near each task's tip line
    (:class:`~roverarm_drake.apps.study.obstacle_options.ReachingObstacles`), None: none.
    """

    motion_duration: float = 1.0
    time_scaling: str = "linear"
    feedback_gain: float = 1.0
    log_period: float = 0.05
    sample_period: float | None = None
    mode: str = "fixed_tasks"
    target_radius: float = 1.0
    obstacles: ReachingObstacles | None = None


@dataclass
class SpatialReachingOptions:
    """Settings of the ``spatial_reaching`` generator's scenarios (SI;
    :mod:`~roverarm_drake.apps.study.spatial_reaching`).

    ``robot`` is a scenario whose arm is a model file with a pose tip task (a built-in name such as
    ``tiago_reach`` or ``panda_on_rover``, or a path relative to the spec's folder): the robot, its
    limits and its controller. ``base_radius`` is the radius of the disc of the target's base positions
    (m), ``motion_duration`` the quintic motion's time (s), ``feedback_gain`` the tip rows' ``K`` (1/s).
    """

    robot: str = "tiago_reach"
    base_radius: float = 1.5
    motion_duration: float = 5.0
    feedback_gain: float = 5.0
    log_period: float = 0.05


@dataclass
class _FixedKeys:
    """The keys of a spec that ``yaml_load_typed`` reads (``vary`` and ``variants`` are free-form)."""

    samples: int = field(default=0, metadata=_REQUIRED)
    seed: int = 0
    base: str | None = None
    generator: str | None = None
    reaching: ReachingOptions | None = None
    spatial_reaching: SpatialReachingOptions | None = None
    plant: str | None = None
    tolerance: float = 1e-3
    strict_tolerance: float | None = None
    judged: str = "all"
    hold_time: float | None = None
    no_progress_time: float | None = None
    simulation_duration: float | None = None
    max_steps: int = 2000
    paired: list[str] | None = None


@dataclass(frozen=True)
class Distribution:
    """How one dotted path is drawn.

    Attributes:
        path: the scenario key, e.g. ``limits.max_steering_angle``.
        kind: ``uniform``, ``choice`` or ``grid``.
        values: ``uniform``: ``(low, high)`` or one such pair per list entry;
            ``choice`` and ``grid``: the options.
    """

    path: str
    kind: str
    values: tuple


@dataclass(frozen=True)
class SweepSpec:
    """A validated sweep spec.

    Attributes:
        samples: random draws (the grid, if any, multiplies them).
        seed: every run is reproducible from it and the run's sample index.
        base: the base scenario's name or path, or None with a generator.
        base_text: the base scenario's YAML text (None with a generator).
        generator: ``reaching``, ``spatial_reaching`` or None.
        reaching: the generator's settings.
        plant: ``kinematic`` or ``multibody``: the spec's ``plant``, else the base scenario's, else
            ``kinematic``; every run drives it, whatever its scenario's ``plant`` says.
        tolerance: largest error of every judged task at the end for success (m or rad).
        strict_tolerance: a second, stricter tolerance whose success the rows and the report also give
            (m or rad), or None.
        judged: which tasks success judges: ``all`` (every active task) or ``end_effector`` (the tip's
            entries alone: a tip-only study, whose soft tasks are no requirement).
        hold_time: a run ends once every judged task has stayed within the smallest tolerance for this
            long after its last motion (s), or None (:class:`~roverarm_drake.apps.study.metrics.ReachWatch`).
        no_progress_time: a run ends once its largest judged error, outside the smallest tolerance, fell
            by less than 1 % over this long after its last motion (s), or None.
        simulation_duration: overrides the base's simulated time (s), or None.
        max_steps: integrator steps after which a run stops as failed (``step limit``); a run whose
            step size collapses stops sooner, as ``stalled``, once its pace cannot reach its end within
            them (:func:`~roverarm_drake.run.simulation.simulate`).
        vary: the drawn keys, in spec order.
        variants: name -> dotted path -> value, in spec order.
        paired: the two variants of the paired time-to-target plot.
    """

    samples: int
    seed: int
    base: str | None
    base_text: str | None
    generator: str | None
    reaching: ReachingOptions
    plant: str
    tolerance: float
    simulation_duration: float | None
    max_steps: int
    vary: tuple[Distribution, ...]
    variants: dict[str, dict[str, object]]
    paired: tuple[str, ...]
    strict_tolerance: float | None = None
    judged: str = "all"
    hold_time: float | None = None
    no_progress_time: float | None = None
    spatial_reaching: SpatialReachingOptions | None = None
    robot_text: str | None = None
    variant_robot_texts: dict[str, str] = field(default_factory=dict)

    @property
    def tolerances(self) -> tuple[float, ...]:
        """The tolerances the sweep judges: ``tolerance``, then ``strict_tolerance`` if any."""
        return (self.tolerance,) if self.strict_tolerance is None else (self.tolerance, self.strict_tolerance)

    @property
    def grid(self) -> tuple[Distribution, ...]:
        """The ``grid`` entries of ``vary``."""
        return tuple(d for d in self.vary if d.kind == "grid")

    @property
    def grid_size(self) -> int:
        """Points of the grid's cross product (1 without a grid)."""
        return math.prod(len(d.values) for d in self.grid)

    @property
    def num_samples(self) -> int:
        """Sample indices: ``samples`` times the grid's points."""
        return self.samples * self.grid_size

    @property
    def num_runs(self) -> int:
        """Runs of the whole sweep: every sample under every variant."""
        return self.num_samples * len(self.variants)

    def fingerprint(self) -> str:
        """A hash of everything that decides a run's outcome; ``samples`` is left out, so raising it extends a
        sweep (it only adds sample indices, see :mod:`~roverarm_drake.apps.study.sampling`)."""
        content = {
            "seed": self.seed,
            "base_text": self.base_text,
            "generator": self.generator,
            "reaching": _reaching_content(self.reaching) if self.generator == "reaching" else None,
            "plant": self.plant,
            "tolerance": self.tolerance,
            "simulation_duration": self.simulation_duration,
            "max_steps": self.max_steps,
            "vary": [[d.path, d.kind, d.values] for d in self.vary],
            "variants": self.variants,
        }
        # A run's stop rules decide its row too: a stall stops a run sooner than its step limit.
        content["stall"] = [STALL_WINDOW, STALL_FACTOR, STALL_BLOCKS]
        # The settings a sweep stored before they existed did not have: in the fingerprint when set.
        for key in ("strict_tolerance", "hold_time", "no_progress_time"):
            if getattr(self, key) is not None:
                content[key] = getattr(self, key)
        if self.generator == "spatial_reaching":
            content["spatial_reaching"] = dataclasses.asdict(self.spatial_reaching or SpatialReachingOptions())
            content["robot_text"] = self.robot_text
            content["variant_robot_texts"] = self.variant_robot_texts
        if self.judged != "all":
            content["judged"] = self.judged
        if self.hold_time is not None or self.no_progress_time is not None:
            # Local import: the watch's module imports the systems (this one is read by the run processes).
            from roverarm_drake.apps.study import metrics

            rules = (metrics.WATCH_PERIOD, metrics.PACE_WINDOW, metrics.PACE_WINDOWS, metrics.PROGRESS_FRACTION)
            content["watch"] = list(rules)
        if self.grid:
            # Sample k is draw k // grid_size at grid point k % grid_size; a sweep stored when sample k
            # was grid point k // samples holds other parameter sets under the same keys: another sweep.
            content["grid_order"] = "draw-major"
        return hashlib.sha256(json.dumps(content, sort_keys=True, default=str).encode()).hexdigest()[:16]


def _reaching_content(options: ReachingOptions) -> dict[str, object]:
    """The generator's settings in a fingerprint: a setting at its default is left out, so a sweep stored
    before the setting existed keeps its fingerprint."""
    defaults = dataclasses.asdict(ReachingOptions())
    content = dataclasses.asdict(options)
    return {key: value for key, value in content.items() if key in _FINGERPRINTED or value != defaults[key]}


#: The generator's settings that every fingerprint holds (the others only away from their defaults).
_FINGERPRINTED = ("motion_duration", "time_scaling", "feedback_gain", "log_period", "sample_period")


def count_pending(spec: SweepSpec, done: set[tuple[int, str]]) -> int:
    """How many runs of ``spec`` are not in ``done`` (the stored ``(sample, variant)`` pairs), without
    listing the spec's runs."""
    return spec.num_runs - sum(1 for s, v in done if s < spec.num_samples and v in spec.variants)


def _one_line(text: object) -> str:
    return " ".join(str(text).split())


def _is_number(value: object) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)


def _strip_optional(annotation: object) -> tuple[object, bool]:
    options = [a for a in typing.get_args(annotation) if a is not type(None)]
    if type(None) in typing.get_args(annotation) and len(options) == 1:
        return options[0], True
    return annotation, False


def path_annotation(path: str) -> tuple[object, bool]:
    """The type of the scenario key at the dotted ``path``, and whether it may be null.

    Raises:
        SpecError: a part of ``path`` is not a key of the scenario schema.
    """
    schema: object = Scenario
    annotation: object = Scenario
    optional = False
    parts = path.split(".")
    for depth, part in enumerate(parts):
        where = ".".join(parts[: depth + 1])
        if dataclasses.is_dataclass(schema):
            hints = typing.get_type_hints(schema)
            if part not in hints:
                allowed = ", ".join(f.name for f in dataclasses.fields(schema))
                raise SpecError(f"vary: {where!r} is not a scenario key (allowed there: {allowed})")
            annotation, optional = _strip_optional(hints[part])
        elif schema is SimulatorConfig:
            default = SimulatorConfig()
            if part.startswith("_") or not hasattr(default, part):
                allowed = ", ".join(f.name for f in SimulatorConfig.__fields__)
                raise SpecError(f"vary: {where!r} is not a scenario key (allowed there: {allowed})")
            annotation, optional = type(getattr(default, part)), False
        else:
            raise SpecError(f"vary: {where!r} is not a scenario key ({'.'.join(parts[:depth])!r} has no sub-keys)")
        schema = annotation
    return annotation, optional


def check_value(path: str, value: object, where: str, size: int | None = None) -> None:
    """``value`` fits the scenario key at ``path`` (its kind, and its size if ``size`` is known).

    Raises:
        SpecError: one line naming ``where``.
    """
    annotation, optional = path_annotation(path)
    if value is None:
        if not optional:
            raise SpecError(f"{where}: {path} may not be null")
        return
    if annotation is float and not _is_number(value):
        raise SpecError(f"{where}: {path} takes a number, got {value!r}")
    if annotation is int and not (isinstance(value, int) and not isinstance(value, bool)):
        raise SpecError(f"{where}: {path} takes an integer, got {value!r}")
    if annotation is bool and not isinstance(value, bool):
        raise SpecError(f"{where}: {path} takes true or false, got {value!r}")
    if annotation is str and not isinstance(value, str):
        raise SpecError(f"{where}: {path} takes a string, got {value!r}")
    if typing.get_origin(annotation) is list:
        if not isinstance(value, list):
            raise SpecError(f"{where}: {path} takes a list, got {value!r}")
        if typing.get_args(annotation) == (float,) and not all(_is_number(v) for v in value):
            raise SpecError(f"{where}: {path} takes a list of numbers, got {value!r}")
        if size is not None and len(value) != size:
            raise SpecError(f"{where}: {path} takes {size} entries (as in the base scenario), got {len(value)}")
    if (dataclasses.is_dataclass(annotation) or annotation is SimulatorConfig) and not isinstance(value, dict):
        raise SpecError(f"{where}: {path} takes a mapping of keys, got {value!r}")


def _base_size(path: str, base_raw: dict | None) -> int | None:
    """The length of the list at ``path`` in the base scenario, if the base sets it."""
    node: object = base_raw
    for part in path.split("."):
        if not isinstance(node, dict) or part not in node:
            return None
        node = node[part]
    return len(node) if isinstance(node, list) else None


def _refuse_plant(path: str, where: str) -> None:
    """The plant is the spec's ``plant`` (every run drives it): a scenario's ``plant`` is not an override."""
    if path == "plant":
        raise SpecError(f"{where}: the plant of every run is the spec's plant key ({' or '.join(PLANTS)}); not varied")


def _distribution(path: str, raw: object, base_raw: dict | None) -> Distribution:
    where = f"vary.{path}"
    _refuse_plant(path, where)
    path_annotation(path)
    if not isinstance(raw, dict) or len(raw) != 1 or next(iter(raw)) not in DISTRIBUTIONS:
        raise SpecError(f"{where}: expected one of {', '.join(f'{k}: [...]' for k in DISTRIBUTIONS)}, got {raw!r}")
    kind, values = next(iter(raw.items()))
    if not isinstance(values, list) or not values:
        raise SpecError(f"{where}.{kind}: expected a non-empty list, got {values!r}")
    size = _base_size(path, base_raw)
    annotation, _ = path_annotation(path)
    if kind in ("choice", "grid"):
        for k, option in enumerate(values):
            check_value(path, option, f"{where}.{kind}[{k}]", size)
        return Distribution(path, kind, tuple(values))
    pair = len(values) == 2 and all(_is_number(v) for v in values)
    pairs = all(isinstance(v, list) and len(v) == 2 and all(_is_number(x) for x in v) for v in values)
    is_list = typing.get_origin(annotation) is list and typing.get_args(annotation) == (float,)
    if annotation is not float and not is_list:
        raise SpecError(f"{where}.uniform: {path} is not a number or a list of numbers; use choice or grid")
    if annotation is float and not pair:
        raise SpecError(f"{where}.uniform: expected [low, high] for the number {path}, got {values!r}")
    if is_list and not (pair or pairs):
        raise SpecError(f"{where}.uniform: expected [low, high] or one [low, high] per entry, got {values!r}")
    if is_list and pairs and size is not None and len(values) != size:
        raise SpecError(f"{where}.uniform: {path} has {size} entries in the base scenario, got {len(values)} ranges")
    ranges = [values] if pair else values
    if any(low > high for low, high in ranges):
        raise SpecError(f"{where}.uniform: every low must be <= its high, got {values!r}")
    stored = (tuple(values),) if pair else tuple(tuple(v) for v in values)
    return Distribution(path, "uniform" if pair else "uniform_each", stored)


def _check_generator_setting(path: str, value: object, where: str, generator: str | None) -> None:
    """A variant's ``reaching.KEY``: a setting of the generator, of its kind (a mode of :data:`MODES`)."""
    # Local import: the generator's module imports this one's neighbours (sampling, runner).
    from roverarm_drake.apps.study.reaching import MODES

    key = path.removeprefix("reaching.")
    options = {f.name: f for f in dataclasses.fields(ReachingOptions)}
    if generator != "reaching":
        raise SpecError(f"{where}: {path} is a setting of the reaching generator; needs generator: reaching")
    if key not in options:
        raise SpecError(f"{where}: {path!r} is not a reaching setting (allowed: {', '.join(options)})")
    if key == "obstacles":
        raise SpecError(f"{where}: reaching.obstacles is the same for every variant; set it under reaching")
    if key == "mode" and value not in MODES:
        raise SpecError(f"{where}: reaching.mode takes one of {', '.join(MODES)}, got {value!r}")
    if key in ("mode", "time_scaling") and not isinstance(value, str):
        raise SpecError(f"{where}: {path} takes a string, got {value!r}")
    if key not in ("mode", "time_scaling") and not (_is_number(value) or (key == "sample_period" and value is None)):
        raise SpecError(f"{where}: {path} takes a number, got {value!r}")


def _variants(raw: object, base_raw: dict | None, generator: str | None = None) -> dict[str, dict[str, object]]:
    if raw is None:
        return {"base": {}}
    if not isinstance(raw, dict) or not raw:
        raise SpecError(f"variants: expected a mapping of names to overrides, got {raw!r}")
    variants = {}
    for name, overrides in raw.items():
        if not isinstance(name, str) or not name or not name.replace("_", "").replace("-", "").isalnum():
            raise SpecError(f"variants: {name!r} is not a name (letters, digits, _ and -)")
        overrides = {} if overrides is None else overrides
        if not isinstance(overrides, dict):
            raise SpecError(f"variants.{name}: expected a mapping of dotted scenario keys to values, got {overrides!r}")
        for path, value in overrides.items():
            _refuse_plant(str(path), f"variants.{name}.plant")
            if str(path).startswith("reaching."):
                _check_generator_setting(str(path), value, f"variants.{name}", generator)
                continue
            if str(path).startswith("spatial_reaching."):
                if generator != "spatial_reaching" or path != "spatial_reaching.robot" or not isinstance(value, str):
                    raise SpecError(
                        f"variants.{name}: {path} may only be spatial_reaching.robot (a scenario name or path), "
                        "with generator: spatial_reaching"
                    )
                continue
            try:
                check_value(str(path), value, f"variants.{name}", _base_size(str(path), base_raw))
            except SpecError as error:
                raise SpecError(str(error).replace("vary: ", f"variants.{name}: ", 1)) from None
        variants[name] = dict(overrides)
    return variants


def _resolve_base(base: str, folder: Path) -> str:
    """The base scenario's text: a path relative to the spec's folder or the working one, or a built-in name."""
    # Local import: resolving built-in names reads the package's scenario folder.
    from roverarm_drake.scenario.schema import ScenarioError, resolve_scenario_path

    beside = folder / base
    try:
        path = beside if beside.is_file() else resolve_scenario_path(base)
    except ScenarioError as error:
        raise SpecError(f"base: {str(error).removeprefix('scenario: ')}") from None
    try:
        text = read_text_file(path, "base")
        check_yaml_text(text, "base")
    except YamlInputError as error:
        raise SpecError(str(error)) from None
    return text


def _spatial_options(fixed: _FixedKeys, folder: Path) -> tuple[SpatialReachingOptions | None, str | None]:
    """The ``spatial_reaching`` generator's settings and its robot scenario's text (None, None without it).

    Raises:
        SpecError: settings without the generator, a number out of range, a robot that is no scenario.
    """
    options = fixed.spatial_reaching
    if fixed.generator != "spatial_reaching":
        if options is not None:
            raise SpecError("spatial_reaching: settings of that generator; needs generator: spatial_reaching")
        return None, None
    options = options or SpatialReachingOptions()
    if not (math.isfinite(options.base_radius) and 0 <= options.base_radius <= 100.0):
        raise SpecError(
            f"spatial_reaching.base_radius: must be a finite number in [0, 100] m, got {options.base_radius}"
        )
    for key in ("motion_duration", "feedback_gain", "log_period"):
        value = getattr(options, key)
        if not (math.isfinite(value) and value > 0):
            raise SpecError(f"spatial_reaching.{key}: must be a finite number > 0, got {value}")
    return options, _robot_text(options.robot, folder)


def _robot_text(robot: str, folder: Path, where: str = "") -> str:
    """The text of the robot scenario ``robot`` (a built-in name or a path); refused as
    ``{where}spatial_reaching.robot``."""
    try:
        return _resolve_base(robot, folder)
    except SpecError as error:
        raise SpecError(f"{where}spatial_reaching.robot{str(error).removeprefix('base')}") from None


def parse_spec(text: str, folder: Path | None = None) -> SweepSpec:
    """Parse and validate sweep spec YAML text.

    Args:
        text: the spec's YAML.
        folder: where a relative ``base`` path is looked up first (the spec file's folder).

    Raises:
        SpecError: bad YAML, unknown or missing keys, wrong kinds or values, bad vary paths, or runs
            that can never run (:func:`~roverarm_drake.apps.study.runner.check_runnable`).
    """
    try:
        check_yaml_text(text, "spec")  # size of the expanded aliases, nesting, duplicate keys, huge integers
        raw = yaml_load(data=text)
    except YamlInputError as error:
        raise SpecError(str(error)) from None
    except yaml.YAMLError as error:
        raise SpecError(f"spec: invalid YAML: {_one_line(error)}") from None
    if not isinstance(raw, dict):
        raise SpecError(f"spec: expected a mapping of keys, got {type(raw).__name__}")
    allowed = [f.name for f in dataclasses.fields(_FixedKeys)] + ["vary", "variants"]
    for key in raw:
        if key not in allowed:
            raise SpecError(f"{key}: unknown key (allowed: {', '.join(allowed)})")
    fixed_raw = {key: value for key, value in raw.items() if key not in ("vary", "variants")}
    if not isinstance(fixed_raw.get("samples"), int) or isinstance(fixed_raw.get("samples"), bool):
        raise SpecError(f"samples: expected an integer > 0, got {fixed_raw.get('samples')!r}")
    for name, kind in (("reaching", ReachingOptions), ("spatial_reaching", SpatialReachingOptions)):
        if isinstance(fixed_raw.get(name), dict):
            options = [f.name for f in dataclasses.fields(kind)]
            for key in fixed_raw[name]:
                if key not in options:
                    raise SpecError(f"{name}.{key}: unknown key (allowed: {', '.join(options)})")
    if isinstance(fixed_raw.get("reaching"), dict):
        error = obstacle_options_error(fixed_raw["reaching"].get("obstacles"))
        if error is not None:
            raise SpecError(error)
    try:
        fixed = yaml_load_typed(schema=_FixedKeys, data=yaml.safe_dump(fixed_raw))
    except (RuntimeError, TypeError, ValueError) as error:
        raise SpecError(f"spec: {_one_line(error)}") from None
    if fixed.samples <= 0:
        raise SpecError(f"samples: must be an integer > 0, got {fixed.samples}")
    if (fixed.base is None) == (fixed.generator is None):
        raise SpecError(
            f"base: give exactly one of base (a scenario name or path) and generator ({', '.join(GENERATORS)})"
        )
    if fixed.generator is not None and fixed.generator not in GENERATORS:
        raise SpecError(f"generator: {fixed.generator!r} is not one of {', '.join(GENERATORS)}")
    if fixed.reaching is not None and fixed.generator != "reaching":
        raise SpecError("reaching: settings of the reaching generator; needs generator: reaching")
    if fixed.reaching is not None:
        # Local import: the generator's module imports this one's neighbours (sampling, runner).
        from roverarm_drake.apps.study.reaching import MIN_TARGET_DISTANCE, MODES

        if fixed.reaching.mode not in MODES:
            raise SpecError(f"reaching.mode: {fixed.reaching.mode!r} is not one of {', '.join(MODES)}")
        radius = fixed.reaching.target_radius
        if not (math.isfinite(radius) and MIN_TARGET_DISTANCE < radius <= 100.0):
            raise SpecError(
                f"reaching.target_radius: must be a finite number in ({MIN_TARGET_DISTANCE:g}, 100] m, got {radius}"
            )
    if fixed.plant is not None and fixed.plant not in PLANTS:
        raise SpecError(f"plant: {fixed.plant!r} is not one of {', '.join(PLANTS)}")
    if not (math.isfinite(fixed.tolerance) and fixed.tolerance > 0):
        raise SpecError(f"tolerance: must be a finite number > 0 (m or rad), got {fixed.tolerance}")
    duration = fixed.simulation_duration
    if duration is not None and not (math.isfinite(duration) and duration > 0):
        raise SpecError(f"simulation_duration: must be a finite number > 0 s, got {duration}")
    if fixed.max_steps <= 0:
        raise SpecError(f"max_steps: must be an integer > 0, got {fixed.max_steps}")
    if fixed.strict_tolerance is not None and not (0 < fixed.strict_tolerance <= fixed.tolerance):
        raise SpecError(
            f"strict_tolerance: must be a number > 0 and <= tolerance ({fixed.tolerance:g}), "
            f"got {fixed.strict_tolerance}"
        )
    if fixed.judged not in JUDGED:
        raise SpecError(f"judged: {fixed.judged!r} is not one of {', '.join(JUDGED)}")
    for key in ("hold_time", "no_progress_time"):
        value = getattr(fixed, key)
        if value is not None and not (math.isfinite(value) and value > 0):
            raise SpecError(f"{key}: must be a finite number > 0 s, got {value}")
    base_text = _resolve_base(fixed.base, folder or Path.cwd()) if fixed.base is not None else None
    spatial, robot_text = _spatial_options(fixed, folder or Path.cwd())
    try:
        base_raw = yaml_load(data=base_text) if base_text is not None else None
    except yaml.YAMLError as error:
        raise SpecError(f"base: invalid YAML: {_one_line(error)}") from None
    base_plant = base_raw.get("plant") if isinstance(base_raw, dict) else None
    plant = fixed.plant or (base_plant if base_plant in PLANTS else "kinematic")

    vary_raw = raw.get("vary") or {}
    if not isinstance(vary_raw, dict):
        raise SpecError(f"vary: expected a mapping of dotted scenario keys to distributions, got {vary_raw!r}")
    vary = tuple(_distribution(str(path), value, base_raw) for path, value in vary_raw.items())
    variants = _variants(raw.get("variants"), base_raw, fixed.generator)
    paired = tuple(fixed.paired) if fixed.paired is not None else tuple(list(variants)[:2])
    if fixed.paired is not None and (len(paired) != 2 or any(name not in variants for name in paired)):
        raise SpecError(f"paired: expected two of the variants ({', '.join(variants)}), got {list(paired)}")
    spec = SweepSpec(
        samples=fixed.samples,
        seed=fixed.seed,
        base=fixed.base,
        base_text=base_text,
        generator=fixed.generator,
        reaching=fixed.reaching or ReachingOptions(),
        plant=plant,
        tolerance=fixed.tolerance,
        simulation_duration=duration,
        max_steps=fixed.max_steps,
        vary=vary,
        variants=variants,
        paired=paired,
        strict_tolerance=fixed.strict_tolerance,
        judged=fixed.judged,
        hold_time=fixed.hold_time,
        no_progress_time=fixed.no_progress_time,
        spatial_reaching=spatial,
        robot_text=robot_text,
        variant_robot_texts={
            name: _robot_text(str(overrides["spatial_reaching.robot"]), folder or Path.cwd(), f"variants.{name}.")
            for name, overrides in variants.items()
            if "spatial_reaching.robot" in overrides
        },
    )
    if spec.num_runs > MAX_RUNS:
        raise SpecError(
            f"samples: {spec.samples} samples x {spec.grid_size} grid points x {len(variants)} variants "
            f"= {spec.num_runs} runs, more than {MAX_RUNS}; lower samples or the grid"
        )
    # Local import: the check builds runs' scenarios (sampling and runner import this module).
    from roverarm_drake.apps.study.runner import check_runnable

    check_runnable(spec)
    return spec


def load_spec(path: str | Path) -> SweepSpec:
    """Load and validate a sweep spec file.

    Raises:
        SpecError: no such file, a folder or device, over 1 MB, not UTF-8 text, or what
            :func:`parse_spec` refuses.
    """
    file = Path(path)
    try:
        text = read_text_file(file, "spec")  # a regular UTF-8 file of at most 1 MB
    except YamlInputError as error:
        raise SpecError(str(error)) from None
    return parse_spec(text, file.parent)
