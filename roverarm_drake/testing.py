"""A pytest plugin for tests on simulation outputs: one run per scenario and session, and assertions.

Installing the package registers this module through the ``pytest11`` entry point
``roverarm_drake``, so every pytest run has the fixture; without the installed entry
point, load it with ``pytest -p roverarm_drake.testing`` or ``pytest_plugins =
["roverarm_drake.testing"]`` in the top-level ``conftest.py``.

Fixture:
    simulate_scenario: session-scoped factory
        ``simulate_scenario(name_or_path, *, plant=None, duration=None, overrides=None)``
        that runs a scenario (see :func:`run_scenario`) once per session and returns the
        same :class:`~roverarm_drake.run.simulation.SimulationResult` to every test that asks
        for the same scenario, plant, duration and overrides.

Assertions (plain functions; each failure message names the quantity, its worst value,
the time it happened and the tolerance):
    :func:`assert_reaches`, :func:`assert_nonholonomic`, :func:`assert_within_limits`,
    :func:`assert_no_slip`.

Example::

    from roverarm_drake.testing import assert_nonholonomic, assert_reaches

    def test_paper(simulate_scenario):
        result = simulate_scenario("paper")
        assert_reaches(result, tolerance=1e-5)
        assert_nonholonomic(result, tolerance=1e-12)

The module imports Drake only when a scenario runs, so loading the plugin costs nothing.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pytest

if TYPE_CHECKING:
    from roverarm_drake.run.simulation import SimulationResult
    from roverarm_drake.scenario.schema import LimitsConfig, Scenario


def with_overrides(scenario: Scenario, overrides: Mapping[str, object]) -> Scenario:
    """A copy of ``scenario`` with values replaced by dotted key, checked like a file.

    Args:
        scenario: the scenario to start from.
        overrides: dotted key -> value, for example ``{"multibody.friction": 0.001,
            "controller.solver": "qp"}``.

    Raises:
        ScenarioError: an unknown key, or a value the scenario refuses (one line naming the field).
    """
    from roverarm_drake.scenario.schema import ScenarioError

    def replaced(instance: object, keys: list[str], value: object, path: str) -> object:
        names = [item.name for item in dataclasses.fields(instance)]
        if keys[0] not in names:
            raise ScenarioError(f"overrides: unknown key {path + keys[0]!r} (allowed: {', '.join(names)})")
        if len(keys) > 1:
            inner = getattr(instance, keys[0])
            if not dataclasses.is_dataclass(inner):
                raise ScenarioError(f"overrides: {path + keys[0]!r} has no keys below it here (it is {inner!r})")
            value = replaced(inner, keys[1:], value, f"{path}{keys[0]}.")
        return dataclasses.replace(instance, **{keys[0]: value})

    for key, value in overrides.items():
        scenario = replaced(scenario, key.split("."), value, "")
    return scenario


def run_scenario(
    name_or_path: str | Path,
    *,
    plant: str | None = None,
    duration: float | None = None,
    overrides: Mapping[str, object] | None = None,
) -> SimulationResult:
    """Load a scenario (a built-in name or a file), apply ``overrides`` and simulate it.

    Args:
        name_or_path: a built-in scenario name (``paper``) or a YAML file.
        plant: ``kinematic`` or ``multibody``; the scenario's ``plant`` when None.
        duration: simulated time (s); the scenario's ``simulation_duration`` when None.
            Checked like the command line's ``--duration``: a finite number > 0 whose run
            logs at most 1e7 samples and takes at most 1e8 steps.
        overrides: dotted key -> value, see :func:`with_overrides`.

    Raises:
        ScenarioError: a bad name, override, plant or duration (one line naming it).
    """
    from roverarm_drake.multibody.diagram import make_multibody_diagram
    from roverarm_drake.run.builders import make_kinematic_diagram
    from roverarm_drake.run.simulation import simulate
    from roverarm_drake.scenario.schema import ScenarioError, check_run_cost, load_scenario, resolve_scenario_path

    scenario = with_overrides(load_scenario(name_or_path), overrides or {})
    plant = scenario.plant if plant is None else plant
    builders = {"kinematic": make_kinematic_diagram, "multibody": make_multibody_diagram}
    if plant not in builders:
        raise ScenarioError(f"plant: {plant!r} is not one of {', '.join(builders)}")
    if duration is not None:
        check_run_cost(scenario, duration, "duration")
    name = resolve_scenario_path(name_or_path).stem
    return simulate(scenario, name=name, plant=plant, duration=duration, make_diagram=builders[plant])


@pytest.fixture(scope="session")
def simulate_scenario() -> Callable[..., SimulationResult]:
    """Factory ``simulate_scenario(name_or_path, *, plant=None, duration=None, overrides=None)``: a
    :func:`run_scenario` result, run once per session for each set of arguments and then shared
    (the same object for every test: read it, do not change it)."""
    cache: dict[tuple, SimulationResult] = {}

    def simulate_once(
        name_or_path: str | Path,
        *,
        plant: str | None = None,
        duration: float | None = None,
        overrides: Mapping[str, object] | None = None,
    ) -> SimulationResult:
        settings = tuple(sorted((key, repr(value)) for key, value in (overrides or {}).items()))
        key = (str(name_or_path), plant, duration, settings)
        if key not in cache:
            cache[key] = run_scenario(name_or_path, plant=plant, duration=duration, overrides=overrides)
        return cache[key]

    return simulate_once


def _at(result: SimulationResult, index: int) -> str:
    return f"t = {result.times[index]:.4g} s"


def _check_tolerance(value: object, check: str, name: str) -> None:
    """A tolerance is a finite real number >= 0: a bool, a string or None is refused, not taken as a number."""
    __tracebackhide__ = True
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        raise TypeError(f"{check}: {name} must be a number, got {value!r}")
    if not (math.isfinite(value) and value >= 0):
        raise ValueError(f"{check}: {name} must be a finite number >= 0, got {value!r}")


def _require_samples(result: SimulationResult, check: str) -> None:
    __tracebackhide__ = True
    if len(result.times) == 0:
        raise AssertionError(f"{check}: the run logged no samples ({result.failure_reason or 'no reason given'})")


def assert_reaches(result: SimulationResult, tolerance: float) -> None:
    """The run ended at its targets: every active task of the last phase within ``tolerance``.

    The end-effector error is the distance ``|(x_e, y_e) - target|`` (m; with ``z_e`` for a 3-D tip); each extra task's
    error is ``|z_k - target_k|`` in its own unit. A run that stopped early fails.

    Raises:
        AssertionError: naming the worst task error, its value, the time and the tolerance.
    """
    __tracebackhide__ = True
    _check_tolerance(tolerance, "assert_reaches", "tolerance")
    target = result.plan.phase_motions[-1]  # the plan the run's diagram was built from
    from roverarm_drake.model.arm import tip_task_of

    errors = result.final_task - target.target
    tip = tip_task_of(result.plan.robot.arm)
    named = [("end-effector position error", float(np.linalg.norm(errors[: tip.num_position])), "m")]
    named += [
        (f"{task.label} error", abs(float(error)), task.unit)
        for task, error, active in zip(
            result.tasks, errors[tip.dimension :], target.active[tip.dimension :], strict=True
        )
        if active
    ]
    label, worst, unit = max(named, key=lambda entry: entry[1] if math.isfinite(entry[1]) else math.inf)
    where = f"at the final time t = {result.final_time:.4g} s"
    if not result.completed:
        raise AssertionError(
            f"assert_reaches: the run stopped early ({result.stop_reason}); {label} {where}: "
            f"{worst:.3g} {unit} (tolerance {tolerance:g})"
        )
    if not worst <= tolerance:
        raise AssertionError(f"assert_reaches: {label} {where} is {worst:.3g} {unit}, above tolerance {tolerance:g}")


def assert_nonholonomic(result: SimulationResult, tolerance: float) -> None:
    """The rear axle never moved sideways: ``|rear-axle lateral speed|`` and the controller's
    ``|non-holonomic residual|`` (both m/s) within ``tolerance`` at every logged sample.

    Raises:
        AssertionError: naming the quantity, its largest value, the time and the tolerance.
    """
    __tracebackhide__ = True
    _check_tolerance(tolerance, "assert_nonholonomic", "tolerance")
    _require_samples(result, "assert_nonholonomic")
    failures = []
    for signal, label in (
        ("rear_axle_lateral_speed", "rear-axle lateral speed"),
        ("nonholonomic_residual", "non-holonomic residual of the solved rates"),
    ):
        values = np.abs(result.signals[signal][:, 0])
        worst = int(np.argmax(np.where(np.isnan(values), np.inf, values)))
        if not values[worst] <= tolerance:
            failures.append(f"|{label}| reached {values[worst]:.3g} m/s at {_at(result, worst)}")
    if failures:
        raise AssertionError(f"assert_nonholonomic: {'; '.join(failures)}; tolerance {tolerance:g} m/s")


def assert_within_limits(result: SimulationResult, limits: LimitsConfig | None = None, tolerance: float = 1e-6) -> None:
    """The command and the joint angles stayed inside every limit the scenario format has.

    Checked at the logged samples against the scenario's ``limits`` (or ``limits``, to check a
    run against other limits), each within ``tolerance`` in the limit's unit: every limit of the
    drive (its ``limit_checks``) and of the arm:

    - ``max_speed``: ``|v|`` (m/s), the controller's ``command`` (P's speed ``|(v_x, v_y)|`` on a holonomic base);
    - ``max_steering_angle`` (a car-like rover): ``|gamma|`` (rad);
    - ``max_yaw_rate`` (a differential drive, a holonomic base): ``|omega|`` (rad/s);
    - ``max_wheel_speed`` (a differential drive): each commanded wheel speed ``|(v -/+ omega w / 2) / rho|``
      (rad/s), as the controller limits it;
    - ``max_joint_rates``: each ``|thetadot_k|`` (rad/s);
    - ``joint_lower``, ``joint_upper``: each ``theta_k`` (rad).

    An arm of a model file (``robot.arm: !ModelArm``) has its file's joint position and velocity limits
    (m and m/s for a prismatic joint), as the controller does: the file's, unless ``limits`` tightens them
    (``roverarm_drake.run.plan.model_file_joint_limits``), so they are checked also without a ``limits:`` section.

    Raises:
        AssertionError: one entry per limit exceeded: the quantity, its worst value, the time, the limit.
        ValueError: neither the scenario, nor the call, nor a model file gives limits, limits that do not belong
            to the run's drive or widen a model file's (as a scenario file would be refused), or a negative or
            non-finite ``tolerance``.
        TypeError: a ``tolerance`` that is not a number.
    """
    __tracebackhide__ = True
    from roverarm_drake.run.results import limit_violations

    _check_tolerance(tolerance, "assert_within_limits", "tolerance")
    config = result.scenario.limits if limits is None else limits
    if config is None and result.plan.limits.unlimited:
        raise ValueError("assert_within_limits: the scenario has no limits; pass limits=LimitsConfig(...)")
    _require_samples(result, "assert_within_limits")
    failures = limit_violations(result, config, tolerance)
    if failures:
        raise AssertionError(f"assert_within_limits: {'; '.join(failures)} (tolerance {tolerance:g})")


def assert_no_slip(result: SimulationResult, ratio: float) -> None:
    """The rear axle of a multibody run did not skid: ``|lateral| / |forward|`` speed of R at most
    ``ratio``, judged at t >= 0.1 s while R moves at >= 10 % of its peak forward speed (as
    ``summary.json``'s ``max_rear_axle_lateral_slip_ratio``).

    Raises:
        AssertionError: naming the largest ratio, its time and ``ratio``, or saying R never moved.
        ValueError: the run did not log ``rear_axle_forward_speed`` (a kinematic run cannot slip).
    """
    __tracebackhide__ = True
    from roverarm_drake.run.results import rear_axle_slip_ratios

    _check_tolerance(ratio, "assert_no_slip", "ratio")
    if "rear_axle_forward_speed" not in result.signals:
        raise ValueError(f"assert_no_slip: needs a multibody run; the {result.plant} plant logs no forward speed")
    times, ratios = rear_axle_slip_ratios(result)
    if ratios.size == 0:
        raise AssertionError("assert_no_slip: R never moved after t = 0.1 s: there is no slip ratio to judge")
    worst = int(np.argmax(np.where(np.isnan(ratios), np.inf, ratios)))
    if not ratios[worst] <= ratio:
        raise AssertionError(
            f"assert_no_slip: rear-axle lateral / forward speed reached {ratios[worst]:.3g} at "
            f"t = {times[worst]:.4g} s, above the allowed ratio {ratio:g}"
        )
