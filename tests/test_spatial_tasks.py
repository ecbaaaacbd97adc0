"""The tip task position_and_axis and the spatial extra tasks on arms of model files (TIAGo, the Panda).

Every row against the autodiff gradient of its value and against central differences, the schema's
acceptance and refusals of each tag, a run that reaches a target approach axis and one on TIAGo with joint
centering and heading toward a point as weighted extra tasks.
"""

from __future__ import annotations

import re

import numpy as np
import pytest
from pydrake.autodiffutils import ExtractGradient, ExtractValue, InitializeAutoDiff

from roverarm_drake import simulate
from roverarm_drake.model.rotations import rotation_matrix, swing_direction, swing_entries, swing_rate_rows
from roverarm_drake.model.spatial_tasks import (
    JointCentering,
    JointLimitMargin,
    SpatialManipulability,
    SwivelAngle,
    TorsoHeight,
)
from roverarm_drake.model.tasks import TASK_TYPES, HeadingToward
from roverarm_drake.run.plan import build_robot, make_control_plan
from roverarm_drake.run.results import summarize, trajectory_columns
from roverarm_drake.scenario.schema import ScenarioError, load_scenario, parse_scenario

from .conftest import SCENARIOS, missing_model_packages

TIAGO, PANDA = "tiago_reach", "panda_on_rover"
needs_robots = pytest.mark.skipif(
    bool(missing_model_packages(SCENARIOS / f"{TIAGO}.yaml")), reason="needs example-robot-data (the robots extra)"
)
#: The shoulder, elbow and wrist frames of each robot's swivel angle.
SWIVEL_FRAMES = {
    TIAGO: ("arm_2_link", "arm_4_link", "arm_6_link"),
    PANDA: ("panda_link2", "panda_link4", "panda_link6"),
}
#: A frame whose height is the torso's (TIAGo's torso link; a link of the Panda's upper arm).
HEIGHT_FRAMES = {TIAGO: "torso_lift_link", PANDA: "panda_link3"}


def _text(name: str) -> str:
    return (SCENARIOS / f"{name}.yaml").read_text(encoding="utf-8")


def _parse(text: str):
    return parse_scenario(text, SCENARIOS.resolve())


@pytest.fixture(scope="module", params=[TIAGO, PANDA])
def robot_and_start(request):
    """A shipped robot (its arm of a model file built) and a configuration near its start."""
    if missing_model_packages(SCENARIOS / f"{request.param}.yaml"):
        pytest.skip("needs example-robot-data (the robots extra)")
    scenario = load_scenario(request.param)
    robot = build_robot(scenario)
    q = np.asarray(scenario.initial_configuration) + np.random.default_rng(7).uniform(
        -0.2, 0.2, robot.num_configurations
    )
    return request.param, robot, q


def _tasks_of(name: str, robot):
    names = robot.arm.joint_names
    tasks = [
        JointCentering(joints=list(names[1:4]), nominal=[0.1, -0.2, 0.3]),
        JointCentering(nominal=[0.0] * len(names)),
        SwivelAngle(*SWIVEL_FRAMES[name]),
        SwivelAngle(*SWIVEL_FRAMES[name], reference=[1.0, 0.0, 0.5]),
        SpatialManipulability(),
        JointLimitMargin(),
        JointLimitMargin(joints=list(names[2:5]), lower=[-1.0, -2.0, -3.0], upper=[1.0, 2.5, 3.0], sharpness=10.0),
        TorsoHeight(frame=HEIGHT_FRAMES[name]),
        HeadingToward(target=[1.0, 2.0]),
    ]
    if name == TIAGO:
        tasks.append(TorsoHeight(joint="torso_lift_joint"))
    return tasks


def _central_differences(function, q: np.ndarray, step: float = 1e-6) -> np.ndarray:
    columns = [(function(q + step * e) - function(q - step * e)) / (2 * step) for e in np.eye(len(q))]
    return np.array(columns).T


def test_every_spatial_task_is_a_yaml_tag():
    for kind in (JointCentering, SwivelAngle, SpatialManipulability, JointLimitMargin, TorsoHeight):
        assert kind in TASK_TYPES


@needs_robots
def test_the_rows_are_the_gradients_of_the_values(robot_and_start):
    name, robot, q = robot_and_start
    seeded = InitializeAutoDiff(q).ravel()
    for task in _tasks_of(name, robot):
        task.validate(robot)
        row = task.jacobian(robot, q)
        assert row.shape == (robot.num_configurations,)
        # The autodiff gradient of the value (through the AutoDiffXd plant): round-off, 1e-9.
        gradient = ExtractGradient(np.atleast_1d(task.value(robot, seeded))).ravel()
        np.testing.assert_allclose(row, gradient, rtol=0, atol=1e-9, err_msg=task.label)
        # Central differences of the float value, step 1e-6: truncation and round-off below 1e-6.
        differences = _central_differences(lambda x, task=task: np.atleast_1d(task.value(robot, x)), q).ravel()
        np.testing.assert_allclose(row, differences, rtol=0, atol=1e-6, err_msg=task.label)
        if isinstance(task, SpatialManipulability):  # its row is the autodiff gradient: float q only
            with pytest.raises(TypeError, match="float q only"):
                task.jacobian(robot, seeded)
        else:  # the row on AutoDiffXd is the float row
            np.testing.assert_allclose(ExtractValue(np.asarray(task.jacobian(robot, seeded))).ravel(), row, atol=1e-15)


@needs_robots
def test_the_values_follow_their_definitions(robot_and_start):
    name, robot, q = robot_and_start
    layout, arm = robot.layout, robot.arm
    # The torso's height is its frame's world z; for TIAGo's torso link it rises with the lift joint one to one.
    frame = HEIGHT_FRAMES[name]
    assert TorsoHeight(frame=frame).value(robot, q) == pytest.approx(arm.frame_kinematics(q, layout, frame)[0][2])
    if name == TIAGO:
        lifted = q.copy()
        lifted[layout.joint(1)] += 0.05
        rise = TorsoHeight(frame=frame).value(robot, lifted) - TorsoHeight(frame=frame).value(robot, q)
        assert rise == pytest.approx(0.05, abs=1e-12)
    # The swivel angle turns with the arm's plane: rotating the first joint of the Panda (about its base's
    # vertical, through the shoulder) turns the shoulder-wrist axis, not the plane's angle from the vertical.
    if name == PANDA:
        turned = q.copy()
        turned[layout.joint(1)] += 0.3
        swivel = SwivelAngle(*SWIVEL_FRAMES[name])
        assert swivel.value(robot, turned) == pytest.approx(swivel.value(robot, q), abs=1e-9)
        # ... and the rover's heading turns the base frame, with the reference in it: no change either.
        headed = q.copy()
        headed[layout.heading] += 0.7
        assert swivel.value(robot, headed) == pytest.approx(swivel.value(robot, q), abs=1e-9)
    # The 6-D manipulability is sqrt(det(J J^T)) of the arm's spatial Jacobian (numpy's, on floats).
    jacobian = arm.arm_spatial_jacobian(q, layout)
    expected = np.sqrt(np.linalg.det(jacobian @ jacobian.T))
    assert SpatialManipulability().value(robot, q) == pytest.approx(expected, rel=1e-9)
    # The joint-limit margin lies within log(N) / beta above the smallest 1 - s_i^2 over the limited joints.
    limits = arm.joint_position_limits
    finite = np.isfinite(limits.lower) & np.isfinite(limits.upper)
    offsets = (q[layout.arm] - 0.5 * (limits.lower + limits.upper)) / (0.5 * (limits.upper - limits.lower))
    smallest = float(np.min(1.0 - offsets[finite] ** 2))
    margin = JointLimitMargin(sharpness=50.0).value(robot, q)
    assert smallest <= margin <= smallest + np.log(np.count_nonzero(finite)) / 50.0
    # Joint centering is the distance of the named joints from their nominal positions.
    nominal = [0.1, -0.2, 0.3]
    centering = JointCentering(joints=list(arm.joint_names[1:4]), nominal=nominal).value(robot, q)
    assert centering == pytest.approx(np.linalg.norm(q[layout.joint(2) : layout.joint(2) + 3] - nominal), rel=1e-15)


def test_the_swing_entries_and_their_rates():
    rng = np.random.default_rng(11)
    for _ in range(10):
        direction = rng.normal(size=3)
        direction /= np.linalg.norm(direction)
        entries = swing_entries(direction)
        # The inverse: round-off, 1e-15.
        np.testing.assert_allclose(swing_direction(entries), direction, rtol=0, atol=1e-15)
        # The rates under an angular velocity omega: central differences of a turn by +-h omega (1e-8).
        omega, step = rng.normal(size=3), 1e-6
        ahead, behind = rotation_matrix(step * omega) @ direction, rotation_matrix(-step * omega) @ direction
        differences = (swing_entries(ahead) - swing_entries(behind)) / (2 * step)
        np.testing.assert_allclose(swing_rate_rows(direction) @ omega, differences, rtol=0, atol=1e-8)
        # A turn about the axis itself does not move it.
        np.testing.assert_allclose(swing_rate_rows(direction) @ direction, 0.0, atol=1e-15)
    # Straight down is (0, 0), along +x (0, -pi/2), along +y (pi/2, 0); the derivative is finite straight down.
    np.testing.assert_allclose(swing_entries(np.array([0.0, 0.0, -1.0])), [0.0, 0.0], atol=0)
    np.testing.assert_allclose(swing_entries(np.array([1.0, 0.0, 0.0])), [0.0, -np.pi / 2], atol=1e-15)
    np.testing.assert_allclose(swing_entries(np.array([0.0, 1.0, 0.0])), [np.pi / 2, 0.0], atol=1e-15)
    down = InitializeAutoDiff(np.array([0.0, 0.0, -1.0])).ravel()
    np.testing.assert_allclose(ExtractGradient(swing_entries(down)), [[0, 1, 0], [-1, 0, 0]], atol=1e-15)


def _axis_scenario_text(name: str, axis_target: list[float], tip_axis: str = "") -> str:
    """The shipped scenario ``name`` with tip_task position_and_axis (5 rows) and the axis target given."""
    text = _text(name).replace("    tip_task: pose\n", f"    tip_task: position_and_axis{tip_axis}\n")
    position = re.search(r"end_effector_target: \[([^,]+), ([^,]+), ([^,]+),", text).groups()
    target = ", ".join([*position, *(repr(v) for v in axis_target)])
    text = re.sub(r"end_effector_target: \[.*\]", f"end_effector_target: [{target}]", text)
    text = text.replace("end_effector: [1.0, 1.0, 1.0, 1.0, 1.0, 1.0]", "end_effector: [1.0, 1.0, 1.0, 1.0, 1.0]")
    return text.replace(
        "feedback_gains: [0.0, 5.0, 5.0, 5.0, 5.0, 5.0, 5.0]", "feedback_gains: [0.0, 5.0, 5.0, 5.0, 5.0, 5.0]"
    )


@needs_robots
@pytest.mark.parametrize("name", [TIAGO, PANDA])
def test_the_axis_rows_are_the_rates_of_the_swing_entries(name):
    tip_axis = "\n    tip_axis: [1.0, 0.0, 0.0]" if name == TIAGO else ""  # TIAGo's tool approaches along its x
    scenario = _parse(_axis_scenario_text(name, [0.0, -0.5], tip_axis))
    robot = build_robot(scenario)
    arm, layout = robot.arm, robot.layout
    assert layout.num_end_effector == 5 and arm.tip_task.axis == ((1.0, 0.0, 0.0) if name == TIAGO else (0.0, 0.0, 1.0))
    start = np.asarray(scenario.initial_configuration)
    for q in [start, start + np.random.default_rng(5).uniform(-0.3, 0.3, robot.num_configurations)]:
        value, jacobian = arm.tip_position_and_jacobian(q, layout)
        # The entries: the tool point's position and the swing of R_WT a_T.
        rotation, tool = arm.tip_pose(q, layout)
        np.testing.assert_allclose(value, [*tool, *swing_entries(rotation @ np.array(arm.tip_task.axis))], atol=1e-15)
        # The fast path writes the same rows and values (round-off, 1e-14).
        fast = np.zeros_like(jacobian)
        np.testing.assert_allclose(arm.write_tip_jacobian(q, layout, fast), value, rtol=0, atol=1e-14)
        np.testing.assert_allclose(fast, jacobian, rtol=0, atol=1e-14)
        # The rows are the entries' exact derivatives: autodiff to 1e-12, central differences to 1e-6.
        entries, _ = arm.tip_position_and_jacobian(InitializeAutoDiff(q).ravel(), layout)
        np.testing.assert_allclose(ExtractGradient(entries), jacobian, rtol=0, atol=1e-12)
        differences = _central_differences(lambda x: arm.tip_position_and_jacobian(x, layout)[0], q)
        np.testing.assert_allclose(differences, jacobian, rtol=0, atol=1e-6)


@needs_robots
def test_the_panda_reaches_a_tilted_approach_axis():
    # The tool's z axis from straight down to 30 deg from it toward world +x: the swing (0, -pi/6).
    scenario = _parse(_axis_scenario_text(PANDA, [0.0, -np.pi / 6]))
    result = simulate(scenario)
    assert result.success, result.failure_reason
    summary = summarize(result)
    at_tau = summary["at_motion_end"]
    # At t = tau with the quintic line's feedforward: the tool point within 1 mm, the axis within 1e-4 rad.
    assert at_tau["end_effector_error"] < 1e-3 and at_tau["end_effector_axis_error"] < 1e-4
    columns = trajectory_columns(result)
    axis = np.array([columns[f"axis_{c}_e"][-1] for c in "xyz"])
    np.testing.assert_allclose(axis, [0.5, 0.0, -np.sqrt(3) / 2], atol=1e-4)
    # The desired axis moves with the time scaling: straight down at the start, halfway at tau / 2.
    desired = np.column_stack([columns[f"swing_{c}_e_desired"] for c in "xy"])
    np.testing.assert_allclose(desired[0], [0.0, 0.0], atol=1e-6)
    halfway = int(np.argmin(np.abs(columns["t"] - scenario.motion.duration / 2)))
    np.testing.assert_allclose(desired[halfway], [0.0, -np.pi / 12], atol=1e-9)  # quintic: s(1/2) = 1/2
    assert_unit = np.linalg.norm(np.column_stack([columns[f"axis_{c}_e_desired"] for c in "xyz"]), axis=1)
    np.testing.assert_allclose(assert_unit, 1.0, atol=1e-12)


def test_the_schema_sizes_and_refuses_the_axis_task():
    scenario = _parse(_axis_scenario_text(PANDA, [0.0, 0.0]))
    assert scenario.geometry.layout.num_end_effector == 5
    tilted = _axis_scenario_text(PANDA, [0.0, 0.0], "\n    tip_axis: [0.0, 1.0, 0.0]")
    assert _parse(tilted).model_arm.tip_axis == [0.0, 1.0, 0.0]
    for text, message in [
        (
            _text(PANDA).replace("    tip_task: pose\n", "    tip_task: pose\n    tip_axis: [0, 0, 1]\n"),
            r"^robot.arm.tip_axis: only",
        ),
        (_axis_scenario_text(PANDA, [0.0, 0.0], "\n    tip_axis: [0, 0, 0]"), r"^robot.arm.tip_axis: must have"),
        (_axis_scenario_text(PANDA, [0.0, 0.0], "\n    tip_axis: [0, 1]"), r"^robot.arm.tip_axis: expected 3"),
        (
            _axis_scenario_text(PANDA, [0.0]),
            r"^motion.end_effector_target: expected 5 entries \(x_e, y_e, z_e in m, then",
        ),
    ]:
        with pytest.raises(ScenarioError, match=message) as raised:
            _parse(text)
        assert "\n" not in str(raised.value)


#: Each tag with good fields, on TIAGo's scenario (its joints by name).
GOOD_TAGS = [
    "!JointCentering {nominal: [0.2, 0.9, 0.2, -1.5, 1.8, 0.0, -0.4, 0.0]}",
    "!JointCentering {joints: [arm_1_joint, arm_4_joint], nominal: [0.0, 1.5]}",
    "!SwivelAngle {shoulder: arm_2_link, elbow: arm_4_link, wrist: arm_6_link}",
    "!SwivelAngle {shoulder: arm_2_link, elbow: arm_4_link, wrist: arm_6_link, reference: [1, 0, 0]}",
    "!SpatialManipulability {}",
    "!JointLimitMargin {}",
    "!JointLimitMargin {joints: [arm_2_joint], lower: [-1.0], upper: [1.0], sharpness: 20.0}",
    "!TorsoHeight {frame: torso_lift_link}",
    "!TorsoHeight {joint: torso_lift_joint}",
    "!HeadingToward {target: [2.0, 1.0]}",
]


def _with_task(tag: str) -> str:
    text = _text(TIAGO).replace("extra_tasks: []\nmotion", f"extra_tasks: [{tag}]\nmotion")
    text = text.replace("extra_task_target: []", "extra_task_target: [0.1]").replace(
        "  extra_tasks: []", "  extra_tasks: [1.0]"
    )
    return text.replace(
        "feedback_gains: [0.0, 5.0, 5.0, 5.0, 5.0, 5.0, 5.0]",
        "feedback_gains: [0.0, 5.0, 5.0, 5.0, 5.0, 5.0, 5.0, 1.0]",
    )


@pytest.mark.parametrize("tag", GOOD_TAGS)
def test_the_schema_accepts_each_tag(tag):
    scenario = _parse(_with_task(tag))  # no model file read
    assert type(scenario.tasks[0]).__name__ == tag.split()[0].removeprefix("!")


@pytest.mark.parametrize(
    ("tag", "message"),
    [
        ("!SwivelAngle {shoulder: a, elbo: b, wrist: c}", r"^extra_tasks\[0\]\.elbo: unknown key \(allowed: shoulder,"),
        ("!SwivelAngle {shoulder: a, wrist: c}", r"^extra_tasks\[0\]: SwivelAngle.elbow must name a frame"),
        (
            "!SwivelAngle {shoulder: a, elbow: b, wrist: c, reference: [0, 0, 0]}",
            r"^extra_tasks\[0\]: SwivelAngle.reference must",
        ),
        ("!JointCentering {nominal: [0.0]}", r"^extra_tasks\[0\]: JointCentering.nominal must be 8 finite numbers"),
        (
            "!JointCentering {joints: [elbow], nominal: [0.0]}",
            r"^extra_tasks\[0\]: JointCentering.joints: 'elbow' is not a joint",
        ),
        (
            "!JointLimitMargin {sharpness: -1.0}",
            r"^extra_tasks\[0\]: JointLimitMargin.sharpness must be a finite number > 0",
        ),
        (
            "!JointLimitMargin {lower: [0.0], upper: [1.0]}",
            r"^extra_tasks\[0\]: JointLimitMargin.lower and .upper must have 8",
        ),
        (
            "!TorsoHeight {frame: torso_lift_link, joint: torso_lift_joint}",
            r"^extra_tasks\[0\]: TorsoHeight takes exactly one",
        ),
        (
            "!TorsoHeight {joint: arm_1_joint}",
            r"^extra_tasks\[0\]: TorsoHeight.joint: 'arm_1_joint' is a revolute joint",
        ),
        ("!TorsoHeight {height: 1.0}", r"^extra_tasks\[0\]\.height: unknown key"),
    ],
)
def test_the_schema_refuses_bad_fields_in_one_line(tag, message):
    if "revolute" in message and missing_model_packages(SCENARIOS / f"{TIAGO}.yaml"):
        pytest.skip("the joint's type is the model file's: needs example-robot-data")
    with pytest.raises(ScenarioError, match=message) as raised:
        make_control_plan(_parse(_with_task(tag)))  # the schema, or the plan for what needs the model
    assert "\n" not in str(raised.value)


@pytest.mark.parametrize(
    ("tag", "message"),
    [
        ("!SwivelAngle {shoulder: a, elbow: b, wrist: c}", r"SwivelAngle needs an arm of a model file"),
        ("!SpatialManipulability {}", r"SpatialManipulability needs an arm of a model file"),
        ("!TorsoHeight {frame: a}", r"TorsoHeight needs an arm of a model file"),
        (
            "!TorsoHeight {joint: theta_1}",
            r"TorsoHeight.joint needs a prismatic joint; this robot's arm is a PlanarArm",
        ),
    ],
)
def test_a_spatial_task_refuses_the_planar_arm_in_one_line(tag, message):
    text = _text("paper").replace("!RoverHeading {}", tag)
    with pytest.raises(ScenarioError, match=rf"^extra_tasks\[0\]: {message}") as raised:
        _parse(text)
    assert "\n" not in str(raised.value)


def test_joint_centering_and_the_limit_margin_run_on_the_planar_arm():
    # The paper's arm, its joints named theta_1, theta_2 as in trajectory.csv: the rows on a planar arm too.
    scenario = load_scenario("paper")
    robot = scenario.geometry
    q = np.asarray(scenario.initial_configuration)
    centering = JointCentering(joints=["theta_2"], nominal=[1.0])
    margin = JointLimitMargin(lower=[-3.0, -3.0], upper=[3.0, 3.0])
    for task in (centering, margin):
        task.validate(robot)
        differences = _central_differences(lambda x, task=task: np.atleast_1d(task.value(robot, x)), q).ravel()
        np.testing.assert_allclose(task.jacobian(robot, q), differences, rtol=0, atol=1e-6)
    assert centering.value(robot, q) == pytest.approx(abs(q[robot.layout.joint(2)] - 1.0), rel=1e-15)
    with pytest.raises(ValueError, match="JointLimitMargin needs lower and upper"):
        JointLimitMargin().validate(robot)


@needs_robots
def test_an_unknown_frame_is_refused_by_the_plan_in_one_line():
    scenario = _parse(_with_task("!SwivelAngle {shoulder: arm_2_link, elbow: elbow, wrist: arm_6_link}"))
    with pytest.raises(ScenarioError, match=r"^extra_tasks\[0\]: SwivelAngle.elbow: 'elbow' is not a frame") as raised:
        make_control_plan(scenario)
    assert "\n" not in str(raised.value)


@needs_robots
def test_tiago_recentres_its_arm_while_turning_toward_a_point():
    # TIAGo's start, the base turning in place to face (2, 1) (heading error atan2(1, 2) at the start) while
    # joint arm_3 is drawn 0.3 rad back to its nominal position; both extra tasks weighted 1, the hand free
    # (its weights 0), W_v = 1e-4.
    nominal = [0.2, 0.9, 0.2, -1.2, 1.8, 0.0, -0.4, 0.0]
    tasks = f"[!JointCentering {{nominal: {nominal}}}, !HeadingToward {{target: [2.0, 1.0]}}]"
    text = _text(TIAGO).replace("extra_tasks: []\nmotion", f"extra_tasks: {tasks}\nmotion")
    for old, new in {
        "extra_task_target: []": "extra_task_target: [0.0, 0.0]",
        "  extra_tasks: []": "  extra_tasks: [1.0, 1.0]",
        "end_effector: [1.0, 1.0, 1.0, 1.0, 1.0, 1.0]": "end_effector: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]",
        "feedback_gains: [0.0, 5.0, 5.0, 5.0, 5.0, 5.0, 5.0]": f"feedback_gains: [0.0{', 5.0' * 6}, 2.0, 5.0]",
        "\n  duration: 10.0": "\n  duration: 2.0",
        "simulation_duration: 10.0": "simulation_duration: 3.0",
        "success:\n  tolerance: 0.001": "success:\n  tolerance: 0.001\n  held_short: [end_effector]",
    }.items():
        assert old in text, old
        text = text.replace(old, new)
    scenario = _parse(text)
    result = simulate(scenario)
    assert result.completed and result.success, result.failure_reason
    columns = trajectory_columns(result)
    centering, heading = columns["JointCentering"], columns["HeadingToward"]
    # The start: arm_3 0.3 rad from its nominal position, the heading atan2(1, 2) short of facing the point.
    assert centering[0] == pytest.approx(0.3, abs=1e-12)
    assert heading[0] == pytest.approx(-np.arctan2(1.0, 2.0), abs=1e-12)
    # Halfway through the 2 s motion both are halfway along their straight lines to 0 (tracking within 1e-4).
    halfway = int(np.argmin(np.abs(columns["t"] - 1.0)))
    assert centering[halfway] == pytest.approx(0.15, abs=1e-4)
    assert heading[halfway] == pytest.approx(-0.5 * np.arctan2(1.0, 2.0), abs=1e-4)
    # At the end both within 1e-4 of 0: the joints at their nominal positions, the rover facing the point.
    assert abs(centering[-1]) < 1e-4 and abs(heading[-1]) < 1e-4
    layout = result.plan.robot.layout
    q = result.signals["configuration"][-1]
    np.testing.assert_allclose(q[layout.arm], nominal, atol=1e-4)
    bearing = np.arctan2(1.0 - q[layout.y], 2.0 - q[layout.x])
    assert q[layout.heading] == pytest.approx(bearing, abs=1e-4)
    assert q[layout.heading] > 0.4  # not vacuous: the base turned
