"""The task library: analytic values and Jacobians against autodiff, hand values, validation, scenarios, closed loop.

Tolerances: analytic Jacobians agree with autodiff to ``atol = 1e-14`` plus
``rtol = 1e-13`` (the measured worst case is about 5e-16 for unit-size
entries; HeadingToward's entries grow like 1 / |target - P|); the same
functions on ``AutoDiffXd`` and on floats agree to 1e-15; hand-computed
values to 1e-15 relative. Closed-loop runs use the paper's RK3 at accuracy
1e-6, and their tolerances are stated at each assertion.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose
from pydrake.autodiffutils import ExtractGradient, ExtractValue, InitializeAutoDiff

from roverarm_drake.control.law import ConfigurationControlLaw
from roverarm_drake.model.kinematics import (
    RoverArmGeometry,
    arm_jacobian,
    arm_jacobian_derivatives,
    end_effector_position,
)
from roverarm_drake.model.tasks import (
    TASK_TYPES,
    ElbowAngle,
    ElbowSide,
    ExtraTask,
    HeadingToward,
    JointLimitDistance,
    Manipulability,
    RoverHeading,
    RoverPosition,
    maximize_manipulability,
    maximum_manipulability,
)
from roverarm_drake.run.plotting import _task_scale
from roverarm_drake.run.simulation import SimulationResult, simulate
from roverarm_drake.scenario.schema import Scenario, ScenarioError, parse_scenario

GEOMETRIES = [
    RoverArmGeometry(0.2, (0.1,)),
    RoverArmGeometry(0.2, (0.1, 0.1)),
    RoverArmGeometry(0.25, (0.12, 0.1, 0.08)),
    RoverArmGeometry(0.3, (0.1, 0.09, 0.08, 0.07, 0.06)),
]
PAPER_ARM = RoverArmGeometry(0.2, (0.1, 0.1))
PAPER_TASKS = "[!RoverHeading {}, !ElbowAngle {joint: 2}]"
PAPER_TARGET = "extra_task_target: [0.5235987756, 1.5707963268]"
END_EFFECTOR_TARGET = np.array([0.6518, 0.45])


def library_tasks(geometry: RoverArmGeometry) -> list[ExtraTask]:
    """Every new task kind that fits ``geometry``, on every joint."""
    joints = range(1, geometry.num_links + 1)
    tasks: list[ExtraTask] = [RoverPosition("x"), RoverPosition("y"), HeadingToward([0.7, -0.4])]
    tasks += [JointLimitDistance(k, -1.0, 2.0) for k in joints] + [ElbowSide(k) for k in joints]
    if geometry.num_links >= 2:
        tasks.append(Manipulability())
    return tasks


def random_configurations(geometry: RoverArmGeometry, count: int, seed: int) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-np.pi, np.pi, size=(count, geometry.num_configurations))


def autodiff(q: np.ndarray) -> np.ndarray:
    return InitializeAutoDiff(q)[:, 0]


@pytest.mark.parametrize("geometry", GEOMETRIES, ids=lambda g: f"n={g.num_links}")
def test_task_jacobians_match_autodiff(geometry):
    for q in random_configurations(geometry, 20, seed=11):
        for task in library_tasks(geometry):
            value = np.atleast_1d(task.value(geometry, autodiff(q)))
            assert_allclose(ExtractValue(value)[0, 0], task.value(geometry, q), rtol=1e-15, atol=1e-15)
            assert_allclose(
                task.jacobian(geometry, q), ExtractGradient(value)[0], rtol=1e-13, atol=1e-14, err_msg=task.label
            )


@pytest.mark.parametrize("geometry", GEOMETRIES, ids=lambda g: f"n={g.num_links}")
def test_task_jacobians_run_on_autodiff_and_are_gradients(geometry):
    """``jacobian`` on AutoDiffXd gives the float row, and its own derivative (the Hessian) is symmetric."""
    for q in random_configurations(geometry, 5, seed=12):
        for task in library_tasks(geometry):
            row = task.jacobian(geometry, autodiff(q))
            assert row.shape == (geometry.num_configurations,)
            if row.dtype != object:  # a constant row (RoverPosition)
                assert_allclose(row, task.jacobian(geometry, q), atol=0)
                continue
            assert_allclose(ExtractValue(row)[:, 0], task.jacobian(geometry, q), rtol=1e-15, atol=1e-15)
            hessian = ExtractGradient(row)
            assert_allclose(hessian, hessian.T, rtol=1e-12, atol=1e-13, err_msg=task.label)


@pytest.mark.parametrize("geometry", GEOMETRIES, ids=lambda g: f"n={g.num_links}")
def test_arm_jacobian_and_its_derivatives_match_autodiff(geometry):
    n = geometry.num_links
    for q in random_configurations(geometry, 20, seed=13):
        tip = end_effector_position(autodiff(q), geometry)
        assert_allclose(arm_jacobian(q, geometry), ExtractGradient(tip)[:, geometry.layout.arm], atol=1e-15)
        jacobian = arm_jacobian(autodiff(q), geometry)
        expected = ExtractGradient(jacobian.reshape(-1)).reshape(2, n, -1).transpose(2, 0, 1)
        assert_allclose(arm_jacobian_derivatives(q, geometry), expected, atol=1e-15)


def test_manipulability_of_the_paper_arm():
    l1, l2 = PAPER_ARM.link_lengths
    task = Manipulability()
    for theta_2, expected in ((90.0, l1 * l2), (150.0, 0.5 * l1 * l2), (-90.0, l1 * l2), (-30.0, 0.5 * l1 * l2)):
        q = np.array([0.3, 0.15, 0.4, -1.3, np.radians(theta_2)])
        assert_allclose(task.value(PAPER_ARM, q), expected, rtol=1e-15)
    for q in random_configurations(PAPER_ARM, 20, seed=14):
        theta_2 = q[4]
        assert_allclose(task.value(PAPER_ARM, q), l1 * l2 * abs(np.sin(theta_2)), rtol=1e-14)
        gradient = np.zeros(5)
        gradient[4] = l1 * l2 * np.cos(theta_2) * np.sign(np.sin(theta_2))
        assert_allclose(task.jacobian(PAPER_ARM, q), gradient, atol=1e-16)


@pytest.mark.parametrize("geometry", GEOMETRIES[1:], ids=lambda g: f"n={g.num_links}")
def test_manipulability_is_the_square_root_of_the_gram_determinant(geometry):
    for q in random_configurations(geometry, 20, seed=15):
        jacobian = arm_jacobian(q, geometry)
        expected = np.sqrt(np.linalg.det(jacobian @ jacobian.T))
        assert_allclose(Manipulability().value(geometry, q), expected, rtol=1e-12)


@pytest.mark.parametrize("geometry", GEOMETRIES[1:], ids=lambda g: f"n={g.num_links}")
def test_manipulability_of_a_straight_arm_is_zero(geometry):
    q = np.concatenate([[0.3, 0.1, 0.5, 0.7], np.zeros(geometry.num_links - 1)])
    # Zero up to round-off (1e-15 of reach^2); the row is exactly zero on x_f, y_f, phi, theta_1, and on the
    # joints it is a one-sided gradient of the kink: bounded (n reach^2), not the 1 / w of a division by round-off.
    assert Manipulability().value(geometry, q) < 1e-15 * geometry.reach**2
    row = Manipulability().jacobian(geometry, q)
    assert np.all(np.isfinite(row)) and np.linalg.norm(row) < geometry.num_links * geometry.reach**2
    assert np.all(row[:4] == 0.0)


def test_maximum_manipulability():
    assert maximum_manipulability(PAPER_ARM) == pytest.approx(0.01, rel=1e-15)
    assert maximum_manipulability(RoverArmGeometry(0.2, (0.3, 0.05))) == pytest.approx(0.015, rel=1e-15)
    task = Manipulability()
    for geometry in GEOMETRIES[2:]:
        best = maximum_manipulability(geometry)
        sampled = max(task.value(geometry, q) for q in random_configurations(geometry, 2000, seed=16))
        # Above every sampled configuration, and within 10 % of the best sample (measured: 0.1 % n = 3, 6 % n = 5).
        assert sampled <= best <= 1.1 * sampled
        # Below the bound sqrt(a00 a11) <= (sum of squared column norms) / 2 <= n reach^2 / 2.
        assert best < geometry.num_links * geometry.reach**2 / 2


@pytest.mark.parametrize("geometry", GEOMETRIES[1:], ids=lambda g: f"n={g.num_links}")
def test_the_manipulability_maximiser_is_a_local_maximum(geometry):
    best, angles = maximize_manipulability(geometry)
    q = np.concatenate([[0.3, 0.1, 0.5], angles])
    task = Manipulability()
    assert_allclose(task.value(geometry, q), best, rtol=1e-15)
    # Stationary (the ascent's stopping rule, 1e-10 of the reach) and above every nearby configuration.
    assert np.linalg.norm(task.jacobian(geometry, q)) < 1e-10 * geometry.reach
    rng = np.random.default_rng(17)
    for _ in range(200):
        nearby = q + np.concatenate([rng.normal(scale=0.3, size=3), rng.normal(scale=0.05, size=geometry.num_links)])
        assert task.value(geometry, nearby) <= best


def test_rover_position_and_heading_toward_values():
    q = np.array([0.3, -0.2, np.pi / 4, 0.1, 0.2])
    assert RoverPosition("x").value(PAPER_ARM, q) == 0.3
    assert RoverPosition("y").value(PAPER_ARM, q) == -0.2
    assert_allclose(RoverPosition("y").jacobian(PAPER_ARM, q), [0, 1, 0, 0, 0], atol=0)
    assert RoverPosition.unit == "m"
    # P faces (1.3, 0.8) along 45 deg: error 0. A point straight to the left (+y of P at phi = 0): -90 deg.
    assert_allclose(HeadingToward([1.3, 0.8]).value(PAPER_ARM, q), 0.0, atol=1e-15)
    q_east = np.array([0.0, 0.0, 0.0, 0.1, 0.2])
    assert_allclose(HeadingToward([0.0, 2.0]).value(PAPER_ARM, q_east), -np.pi / 2, atol=1e-15)
    assert_allclose(HeadingToward([0.0, 2.0]).jacobian(PAPER_ARM, q_east), [-0.5, 0.0, 1.0, 0, 0], atol=1e-16)
    # Wrapped into (-pi, pi]: heading 3.0 rad, bearing -3.0 rad gives 6 - 2 pi, not 6.
    q_back = np.array([0.0, 0.0, 3.0, 0.1, 0.2])
    target = [np.cos(-3.0), np.sin(-3.0)]
    assert_allclose(HeadingToward(target).value(PAPER_ARM, q_back), 6.0 - 2 * np.pi, atol=1e-15)


def test_rover_position_with_the_heading_is_singular_across_the_axis():
    """|det J| = |sin phi| |det J_a| for y_f, |cos phi| |det J_a| for x_f (J_a: l1 l2 sin theta_2)."""
    l1, l2 = PAPER_ARM.link_lengths
    for axis, factor in (("y", np.sin), ("x", np.cos)):
        law = ConfigurationControlLaw(PAPER_ARM, [RoverHeading(), RoverPosition(axis)])
        for q in random_configurations(PAPER_ARM, 10, seed=18):
            expected = abs(factor(q[2])) * l1 * l2 * abs(np.sin(q[4]))
            assert_allclose(abs(np.linalg.det(law.jacobian(q))), expected, rtol=1e-12, atol=1e-17)


def test_joint_limit_distance_and_elbow_side_values():
    task = JointLimitDistance(2, lower=-0.5, upper=2.5)  # middle 1.0, half range 1.5
    for theta_2, expected in ((1.0, 0.0), (-0.5, 1.0), (2.5, 1.0), (1.75, 0.25), (4.0, 4.0)):
        q = np.array([0.0, 0.0, 0.0, 0.3, theta_2])
        assert_allclose(task.value(PAPER_ARM, q), expected, rtol=1e-15, atol=1e-16)
    q = np.array([0.0, 0.0, 0.0, 0.3, 1.75])
    assert_allclose(task.jacobian(PAPER_ARM, q), [0, 0, 0, 0, 2 * 0.5 / 1.5], rtol=1e-15)
    for theta_2, expected in ((150.0, 0.5), (-150.0, -0.5), (90.0, 1.0), (0.0, 0.0)):
        q = np.array([0.0, 0.0, 0.0, 0.3, np.radians(theta_2)])
        assert_allclose(ElbowSide(2).value(PAPER_ARM, q), expected, atol=1e-15)
        assert_allclose(ElbowSide(2).jacobian(PAPER_ARM, q)[4], np.cos(np.radians(theta_2)), atol=1e-15)
    assert (JointLimitDistance.unit, ElbowSide.unit, Manipulability.unit, HeadingToward.unit) == (
        "1",
        "1",
        "m^2",
        "rad",
    )


@pytest.mark.parametrize(
    ("task", "geometry", "names"),
    [
        (RoverPosition("z"), PAPER_ARM, ["extra_tasks", "RoverPosition.axis", "'x' or 'y'", "'z'"]),
        (HeadingToward([1.0]), PAPER_ARM, ["extra_tasks", "HeadingToward.target", "two finite numbers"]),
        (HeadingToward([1.0, math.nan]), PAPER_ARM, ["extra_tasks", "HeadingToward.target", "[x, y]"]),
        (HeadingToward(), PAPER_ARM, ["extra_tasks", "HeadingToward.target"]),
        (Manipulability(), GEOMETRIES[0], ["extra_tasks", "Manipulability", "link_lengths", "at least 2"]),
        (JointLimitDistance(2, 1.0, 1.0), PAPER_ARM, ["extra_tasks", "JointLimitDistance.lower", "lower < upper"]),
        (JointLimitDistance(2, 2.0, -1.0), PAPER_ARM, ["extra_tasks", "JointLimitDistance.upper", "lower < upper"]),
        (JointLimitDistance(2), PAPER_ARM, ["extra_tasks", "JointLimitDistance.lower", "finite"]),
        (JointLimitDistance(3, -1.0, 1.0), PAPER_ARM, ["extra_tasks", "JointLimitDistance.joint", "1..2"]),
        (ElbowSide(0), PAPER_ARM, ["extra_tasks", "ElbowSide.joint", "1..2"]),
        (ElbowSide(3), PAPER_ARM, ["extra_tasks", "ElbowSide.joint", "1..2"]),
    ],
    ids=lambda x: x.label if isinstance(x, ExtraTask) else None,
)
def test_validation_names_the_field_and_what_is_allowed(task, geometry, names):
    with pytest.raises(ValueError) as error:
        task.validate(geometry)
    for name in names:
        assert name in str(error.value), str(error.value)


def test_the_new_kinds_are_yaml_tags():
    names = {kind.__name__ for kind in TASK_TYPES}
    assert {"RoverPosition", "HeadingToward", "Manipulability", "JointLimitDistance", "ElbowSide"} <= names


def test_task_units_in_figures():
    assert _task_scale("rad") == (pytest.approx(180 / np.pi), "deg")
    assert _task_scale("m") == (100.0, "cm")
    assert _task_scale("m^2") == (1e4, "cm^2")
    assert _task_scale("1") == (1.0, "1")


def scenario_text(
    paper_yaml: str,
    tasks: str,
    target: str,
    *,
    initial_heading: float | None = None,
    gains: str | None = None,
    rover_rates: str | None = None,
    duration: float | None = None,
) -> str:
    """The paper's scenario with the task list, its target and optionally more replaced."""
    edits = [(PAPER_TASKS, tasks), (PAPER_TARGET, f"extra_task_target: {target}")]
    if initial_heading is not None:
        edits.append(("[0.30, 0.15, 0.0,", f"[0.30, 0.15, {initial_heading},"))
    if gains is not None:
        edits.append(("feedback_gains: [0.0, 0.1, 0.1, 0.0, 0.0]", f"feedback_gains: {gains}"))
    if rover_rates is not None:
        edits.append(("rover_rates: [0.0, 0.0, 0.0]", f"rover_rates: {rover_rates}"))
    if duration is not None:
        edits.append(("simulation_duration: 3.0", f"simulation_duration: {duration}"))
    for old, new in edits:
        assert paper_yaml.count(old) == 1, old
        paper_yaml = paper_yaml.replace(old, new)
    return paper_yaml


@pytest.mark.parametrize(
    ("tasks", "expected"),
    [
        ("[!RoverPosition {axis: y}, !ElbowAngle {joint: 2}]", [RoverPosition("y"), ElbowAngle(2)]),
        ("[!RoverHeading {}, !RoverPosition {axis: x}]", [RoverHeading(), RoverPosition("x")]),
        ("[!HeadingToward {target: [1.0, 0.55]}, !ElbowAngle {joint: 2}]", [HeadingToward([1.0, 0.55]), ElbowAngle(2)]),
        ("[!RoverHeading {}, !Manipulability {}]", [RoverHeading(), Manipulability()]),
        (
            "[!RoverHeading {}, !JointLimitDistance {joint: 2, lower: 0, upper: 3.0}]",
            [RoverHeading(), JointLimitDistance(2, 0.0, 3.0)],
        ),
        ("[!RoverHeading {}, !ElbowSide {joint: 2}]", [RoverHeading(), ElbowSide(2)]),
    ],
    ids=lambda x: x.split("!")[2].split()[0] if isinstance(x, str) else None,
)
def test_scenarios_with_the_new_tags_load(paper_yaml, tasks, expected):
    # W_v = 0 in the paper's scenario: n = 2 tasks make J square.
    scenario = parse_scenario(scenario_text(paper_yaml, tasks, "[0.1, 0.2]"))
    assert list(scenario.tasks) == expected
    assert scenario.tasks[1].label == repr(expected[1])


@pytest.mark.parametrize(
    ("tasks", "field"),
    [
        ("[!RoverHeading {}, !RoverPosition {axis: z}]", "RoverPosition.axis"),
        ("[!RoverHeading {}, !HeadingToward {target: [1.0]}]", "HeadingToward.target"),
        ("[!RoverHeading {}, !JointLimitDistance {joint: 2, lower: 1.0, upper: 0.5}]", "JointLimitDistance.lower"),
        ("[!RoverHeading {}, !ElbowSide {joint: 4}]", "ElbowSide.joint"),
        ("[!RoverHeading {}, !ElbowSide {joint: 2, side: up}]", "side"),
    ],
)
def test_bad_new_tags_in_a_scenario_name_the_field(paper_yaml, tasks, field):
    with pytest.raises(ScenarioError) as error:
        parse_scenario(scenario_text(paper_yaml, tasks, "[0.1, 0.2]"))
    assert field in str(error.value), str(error.value)
    assert "\n" not in str(error.value)


def test_manipulability_on_a_one_link_arm_is_a_scenario_error(paper_yaml):
    text = scenario_text(paper_yaml, "[!Manipulability {}]", "[0.005]")
    text = text.replace("link_lengths: [0.10, 0.10]", "link_lengths: [0.10]")
    text = text.replace("-1.3089969390, 2.6179938780]", "-1.3089969390]")
    text = text.replace("arm_rates: [0.0, 0.0]", "arm_rates: [0.0]").replace(
        "  extra_tasks: [1.0, 1.0]", "  extra_tasks: [1.0]"
    )
    text = text.replace("feedback_gains: [0.0, 0.1, 0.1, 0.0, 0.0]", "feedback_gains: [0.0, 0.1, 0.1, 0.0]")
    with pytest.raises(ScenarioError, match=r"extra_tasks\[0\]: Manipulability needs robot.link_lengths"):
        parse_scenario(text)


def run(paper_yaml: str, tasks: str, target: str, **edits) -> tuple[Scenario, SimulationResult]:
    scenario = parse_scenario(scenario_text(paper_yaml, tasks, target, **edits))
    result = simulate(scenario)
    assert result.success, result.failure_reason
    return scenario, result


def assert_end_effector_at_target(result: SimulationResult, tolerance: float) -> None:
    for task in (result.motion_end_task, result.final_task):
        assert np.linalg.norm(task[:2] - END_EFFECTOR_TARGET) < tolerance


def test_closed_loop_rover_position_y(paper_yaml):
    _, result = run(paper_yaml, "[!RoverPosition {axis: y}, !ElbowAngle {joint: 2}]", "[0.4, 1.5707963268]")
    # RK3 at accuracy 1e-6 and K = 0 on the extra rows: every task within 1e-6 (m, rad) at tau and at 3 s.
    assert_end_effector_at_target(result, 1e-6)
    for task in (result.motion_end_task, result.final_task):
        assert_allclose(task[2:], [0.4, np.pi / 2], atol=1e-6)
    assert_allclose(result.signals["configuration"][-1][1], 0.4, atol=1e-6)


def test_closed_loop_rover_position_x(paper_yaml):
    # From phi = 30 deg (at phi = 0 the rows x_f, psi and the no-slip row leave J singular).
    _, result = run(
        paper_yaml, "[!RoverPosition {axis: x}, !ElbowAngle {joint: 2}]", "[0.55, 1.5707963268]", initial_heading=0.5236
    )
    assert_end_effector_at_target(result, 1e-6)
    for task in (result.motion_end_task, result.final_task):
        assert_allclose(task[2:], [0.55, np.pi / 2], atol=1e-6)
    assert_allclose(result.signals["configuration"][-1][0], 0.55, atol=1e-6)


def test_closed_loop_heading_toward_faces_the_point(paper_yaml):
    _, result = run(paper_yaml, "[!HeadingToward {target: [1.0, 0.55]}, !ElbowAngle {joint: 2}]", "[0.0, 1.5707963268]")
    assert_end_effector_at_target(result, 1e-6)
    # The start heading error is -atan2(0.40, 0.70) = -29.7 deg; it is 0 within 1e-6 rad at tau and at 3 s.
    assert_allclose(result.signals["task"][0, 2], -np.arctan2(0.40, 0.70), atol=1e-9)
    for task in (result.motion_end_task, result.final_task):
        assert_allclose(task[2:], [0.0, np.pi / 2], atol=1e-6)
    # Independently: the rover's axis through P points at the target (1e-6 rad), about 28 deg from the start.
    x_f, y_f, phi = result.signals["configuration"][-1][:3]
    assert_allclose(phi, np.arctan2(0.55 - y_f, 1.0 - x_f), atol=1e-6)
    assert np.degrees(phi) > 20


def test_closed_loop_manipulability_climbs_to_its_maximum(paper_yaml):
    """Gradient projection: the arm climbs w to l1 l2 (theta_2 -> 90 deg) while the tip holds its path.

    The row grad w vanishes at the maximum, so the rover rates carry a small
    damping (W_a = 1e-4) and the gains are 5 / s; 5 s in all.
    """
    target = maximum_manipulability(PAPER_ARM)
    _, result = run(
        paper_yaml,
        "[!RoverHeading {}, !Manipulability {}]",
        f"[0.5235987756, {target}]",
        gains="[0.0, 5.0, 5.0, 5.0, 5.0]",
        rover_rates="[1.0e-4, 1.0e-4, 1.0e-4]",
        duration=5.0,
    )
    w = result.signals["task"][:, 3]
    assert_allclose(w[0], 0.005, rtol=1e-9)  # theta_2 = 150 deg at the start
    assert target - result.final_task[3] < 1e-5  # within 0.1 % of l1 l2 = 0.01 m^2
    assert np.all(np.diff(w[result.times > 1.0]) >= -1e-12)  # still climbing, never back, after tau
    assert abs(np.degrees(result.signals["configuration"][-1][4]) - 90) < 2  # measured 1.0 deg
    assert np.linalg.norm(result.final_task[:2] - END_EFFECTOR_TARGET) < 1e-6
    assert_allclose(result.final_task[2], np.radians(30), atol=1e-5)


def test_closed_loop_joint_limit_distance(paper_yaml):
    # Joint 2 in [0, 3] rad: start 150 deg is ((2.618 - 1.5) / 1.5)^2 = 0.555 from the middle; target 0.1.
    _, result = run(
        paper_yaml,
        "[!RoverHeading {}, !JointLimitDistance {joint: 2, lower: 0.0, upper: 3.0}]",
        "[0.5235987756, 0.1]",
    )
    assert_allclose(result.signals["task"][0, 3], ((np.radians(150) - 1.5) / 1.5) ** 2, rtol=1e-9)
    assert_end_effector_at_target(result, 1e-6)
    for task in (result.motion_end_task, result.final_task):
        assert_allclose(task[2:], [np.radians(30), 0.1], atol=1e-6)
    # It stays on the upper side of the middle: theta_2 = 1.5 + 1.5 sqrt(0.1).
    assert_allclose(result.signals["configuration"][-1][4], 1.5 + 1.5 * np.sqrt(0.1), atol=1e-5)


def test_closed_loop_elbow_side_keeps_the_elbow_on_its_side(paper_yaml):
    _, result = run(paper_yaml, "[!RoverHeading {}, !ElbowSide {joint: 2}]", "[0.5235987756, 0.9]")
    assert_end_effector_at_target(result, 1e-6)
    for task in (result.motion_end_task, result.final_task):
        assert_allclose(task[2:], [np.radians(30), 0.9], atol=1e-6)
    theta_2 = result.signals["configuration"][:, 4]
    assert np.all((theta_2 > 0) & (theta_2 < np.pi))  # the elbow never crosses over
    assert_allclose(theta_2[-1], np.pi - np.arcsin(0.9), atol=1e-5)  # the branch of the start, 150 deg


def test_heading_toward_without_a_target_faces_the_end_effector_target(paper_yaml):
    text = paper_yaml.replace("!RoverHeading {}", "!HeadingToward {}").replace(
        "extra_task_target: [0.5235987756, 1.5707963268]", "extra_task_target: [0.0, 1.5707963268]"
    )
    scenario = parse_scenario(text)
    assert scenario.extra_tasks[0] == HeadingToward(target=[0.6518, 0.45])
    result = simulate(scenario, name="heading_toward_target")
    x_f, y_f, phi = result.signals["configuration"][-1][:3]
    assert result.success, result.failure_reason
    assert_allclose(phi, np.arctan2(0.45 - y_f, 0.6518 - x_f), atol=1e-6)  # the rover faces the tip's target
