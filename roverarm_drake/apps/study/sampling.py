"""The scenario of one run of a sweep: its draws and dotted-path overrides applied to the base's YAML.

Sample index ``k`` of a spec whose grid has ``G`` points is random draw ``k // G`` at
grid point ``k % G``: the grid points of a draw are consecutive, so raising ``samples``
only adds indices (new draws at every grid point) and never moves a stored one. Every
grid point sees the same random draws, and every variant the same sample, so
comparisons are paired. A draw depends only on the seed and its index.
"""

from __future__ import annotations

import dataclasses
import random
import typing

from pydrake.common.yaml import yaml_dump

from roverarm_drake.apps.study.obstacle_options import obstacle_draw_key
from roverarm_drake.apps.study.reaching import reaching_parameters, reaching_task_at
from roverarm_drake.apps.study.spatial_reaching import spatial_parameters, spatial_task_at
from roverarm_drake.apps.study.spec import SweepSpec, path_annotation
from roverarm_drake.scenario.schema import ScenarioError
from roverarm_drake.scenario.yaml_data import load_yaml_data


def set_path(document: dict, path: str, value: object) -> None:
    """Set the dotted ``path`` of a YAML mapping to ``value``, creating missing (or null) mappings on the way.

    Raises:
        ScenarioError: a part of the way holds a value that is not a mapping.
    """
    parts = path.split(".")
    node = document
    for depth, part in enumerate(parts[:-1]):
        if node.get(part) is None:
            node[part] = {}
        node = node[part]
        if not isinstance(node, dict):
            raise ScenarioError(f"{'.'.join(parts[: depth + 1])}: is not a mapping, cannot set {path}")
    node[parts[-1]] = value


def get_path(document: dict, path: str) -> object:
    """The value at the dotted ``path``, or None where the way ends."""
    node: object = document
    for part in path.split("."):
        if not isinstance(node, dict):
            return None
        node = node.get(part)
    return node


def draw_index(spec: SweepSpec, sample: int) -> int:
    """The random draw of sample index ``sample``: ``sample // grid_size``."""
    return sample // spec.grid_size


def grid_point(spec: SweepSpec, sample: int) -> dict[str, object]:
    """The grid values of sample index ``sample`` (empty without a grid): point ``sample % grid_size`` of
    the cross product in ``itertools.product`` order (the last grid key varies fastest), found without
    listing the product."""
    point, values = sample % spec.grid_size, {}
    for distribution in reversed(spec.grid):
        point, option = divmod(point, len(distribution.values))
        values[distribution.path] = distribution.values[option]
    return {d.path: values[d.path] for d in spec.grid}


def _draw(spec: SweepSpec, draw: int, document: dict) -> dict[str, object]:
    """The random (``uniform`` and ``choice``) values of draw ``draw``, in spec order."""
    rng = random.Random(f"vary/{spec.seed}/{draw}")
    values: dict[str, object] = {}
    for distribution in spec.vary:
        if distribution.kind == "choice":
            values[distribution.path] = distribution.values[rng.randrange(len(distribution.values))]
        elif distribution.kind == "uniform_each":
            values[distribution.path] = [rng.uniform(low, high) for low, high in distribution.values]
        elif distribution.kind == "uniform":
            low, high = distribution.values[0]
            annotation, _ = path_annotation(distribution.path)
            if typing.get_origin(annotation) is list:
                current = get_path(document, distribution.path)
                if not isinstance(current, list):
                    raise ScenarioError(
                        f"vary.{distribution.path}.uniform: the base sets no list to draw entry by entry; "
                        "give one [low, high] per entry"
                    )
                values[distribution.path] = [rng.uniform(low, high) for _ in current]
            else:
                values[distribution.path] = rng.uniform(low, high)
    return values


#: The scenario keys that the ``reaching`` generator's settings become, and the spec key of each.
REACHING_KEYS = {
    "motion.duration": "reaching.motion_duration",
    "motion.time_scaling": "reaching.time_scaling",
    "feedback_gains": "reaching.feedback_gain",
    "log_period": "reaching.log_period",
    "controller.sample_period": "reaching.sample_period",
}


def reaching_error(message: str) -> str:
    """A refusal of a generated scenario, with the generator's scenario key named by its spec key
    (``motion.duration: ...`` gives ``reaching.motion_duration: ...``)."""
    key, colon, rest = message.partition(":")
    return f"{REACHING_KEYS[key]}{colon}{rest}" if key in REACHING_KEYS else message


def _spatial_text(spec: SweepSpec, robot_text: str, draw: int, parameters: dict[str, object]) -> str:
    """The ``spatial_reaching`` generator's scenario of draw ``draw`` on the robot of ``robot_text``; its draws go
    into ``parameters``."""
    options = spec.spatial_reaching
    task, text = spatial_task_at(
        robot_text,
        spec.seed,
        draw,
        options.base_radius,
        spec.simulation_duration or 10.0,
        motion_duration=options.motion_duration,
        feedback_gain=options.feedback_gain,
        log_period=options.log_period,
    )
    parameters.update(spatial_parameters(task))
    return text


def run_scenario_text(
    spec: SweepSpec, sample: int, variant: str | None, *, drawn: bool = True
) -> tuple[str, dict[str, object]]:
    """The scenario YAML of ``sample`` under ``variant`` (None: no variant's overrides), and the drawn
    parameters (JSON-ready).

    With ``drawn`` False, no ``vary`` value is applied: the base (the generator's task of the sample)
    with the spec's ``simulation_duration`` and the variant's overrides.

    Raises:
        ScenarioError: an override cannot be applied, or every draw of the generator's task was refused
            (the scenario itself is validated by the caller).
    """
    draw = draw_index(spec, sample)
    overrides = spec.variants[variant] if variant is not None else {}
    parameters: dict[str, object] = {}
    if spec.generator == "reaching":
        # A variant's reaching.KEY overrides the generator's setting (its mode, its motion...).
        settings = {path.removeprefix("reaching."): v for path, v in overrides.items() if path.startswith("reaching.")}
        overrides = {path: v for path, v in overrides.items() if not path.startswith("reaching.")}
        options = dataclasses.replace(spec.reaching, **settings)
        try:
            task, text = reaching_task_at(
                spec.seed,
                draw,
                spec.simulation_duration or 3.0,
                mode=options.mode,
                target_radius=options.target_radius,
                obstacles=obstacle_draw_key(options.obstacles),
                motion_duration=options.motion_duration,
                time_scaling=options.time_scaling,
                feedback_gain=options.feedback_gain,
                log_period=options.log_period,
                sample_period=options.sample_period,
            )
        except ScenarioError as error:
            raise ScenarioError(reaching_error(str(error))) from None
        parameters.update(reaching_parameters(task))
        if (not spec.vary or not drawn) and not overrides:
            # Nothing to change (no grid either: a grid is part of vary): the generator's text, whose
            # simulation_duration is the spec's, and which its check has parsed already.
            return text, parameters
    elif spec.generator == "spatial_reaching":
        # A variant's spatial_reaching.robot takes its robot from another scenario (a Panda on another drive).
        overrides = {path: v for path, v in overrides.items() if not path.startswith("spatial_reaching.")}
        robot_text = spec.variant_robot_texts.get(variant or "", spec.robot_text or "")
        text = _spatial_text(spec, robot_text, draw, parameters)
        if (not spec.vary or not drawn) and not overrides:
            return text, parameters
    else:
        text = spec.base_text or ""
    document = load_yaml_data(text)
    if spec.simulation_duration is not None:
        document["simulation_duration"] = spec.simulation_duration
    values = {**grid_point(spec, sample), **_draw(spec, draw, document)} if drawn else {}
    for path, value in values.items():
        set_path(document, path, value)
    for path, value in overrides.items():
        set_path(document, path, value)
    parameters.update(values)
    return yaml_dump(document), parameters
