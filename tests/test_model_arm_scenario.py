"""Scenarios that name an arm of a model file (``robot.arm: !ModelArm``): loading, sizes, refusals, runs."""

from __future__ import annotations

import importlib.metadata
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from pydrake.common.eigen_geometry import Quaternion
from pydrake.math import RotationMatrix
from pydrake.systems.analysis import Simulator_

from roverarm_drake import load_scenario, make_kinematic_diagram, simulate
from roverarm_drake.apps.cli import main
from roverarm_drake.model.arm import ArmOutline
from roverarm_drake.model.multibody_arm import MultibodyArm, installed_packages, planar_arm_urdf
from roverarm_drake.model.rotations import rotation_matrix
from roverarm_drake.run.plan import make_control_plan
from roverarm_drake.run.results import trajectory_columns
from roverarm_drake.scenario.schema import ScenarioError, parse_scenario
from roverarm_drake.testing import assert_within_limits

try:
    importlib.metadata.distribution("example-robot-data")
    HAVE_ROBOTS = True
except importlib.metadata.PackageNotFoundError:
    HAVE_ROBOTS = False
needs_robots = pytest.mark.skipif(not HAVE_ROBOTS, reason="example-robot-data is not installed")

#: The paper's scenario with its arm named as a model file (written next to the scenario by ``_write``).
PAPER_WITH_MODEL_ARM = """
robot:
  rover_length: 0.20
  arm: !ModelArm
    file: models/arm.urdf
    base_frame: base
    tip_frame: tip
    joints: [joint1, joint2]
initial_configuration: [0.30, 0.15, 0.0, -1.3089969390, 2.6179938780]
extra_tasks: [!RoverHeading {}, !ElbowAngle {joint: 2}]
motion:
  duration: 1.0
  end_effector_target: [0.6518, 0.45]
  extra_task_target: [0.5235987756, 1.5707963268]
weights:
  rover_rates: [0.0, 0.0, 0.0]
  arm_rates: [0.0, 0.0]
  nonholonomic: 1.0
  end_effector: [1.0, 1.0]
  extra_tasks: [1.0, 1.0]
feedback_gains: [0.0, 0.1, 0.1, 0.0, 0.0]
simulator_config: {integration_scheme: runge_kutta3, max_step_size: 0.01, accuracy: 1.0e-6, use_error_control: true}
simulation_duration: 3.0
log_period: 0.01
"""


def _write(folder: Path, text: str = PAPER_WITH_MODEL_ARM, **replacements: str) -> Path:
    """The scenario ``text`` (with ``old=new`` replacements, given as a dict) in ``folder``, its URDF in models/."""
    (folder / "models").mkdir(exist_ok=True)
    (folder / "models" / "arm.urdf").write_text(planar_arm_urdf([0.1, 0.1]), encoding="utf-8")
    for old, new in replacements.get("changes", {}).items():
        assert old in text, old
        text = text.replace(old, new)
    path = folder / "scenario.yaml"
    path.write_text(text, encoding="utf-8")
    return path


def _changed(folder: Path, changes: dict[str, str]) -> Path:
    return _write(folder, changes=changes)


def test_a_model_arm_scenario_is_sized_without_the_parser_and_planned_with_it(tmp_path):
    scenario = load_scenario(_write(tmp_path))
    # The file is taken relative to the scenario file's folder.
    assert Path(scenario.model_arm.file) == tmp_path / "models" / "arm.urdf"
    assert isinstance(scenario.geometry.arm, ArmOutline)
    assert scenario.geometry.layout == load_scenario("paper").geometry.layout
    with pytest.raises(TypeError, match="built by the planning step"):
        scenario.geometry.tip_position_and_jacobian(np.zeros(5))
    plan = make_control_plan(scenario)
    assert isinstance(plan.robot.arm, MultibodyArm) and plan.robot.arm.joint_names == ("joint1", "joint2")


def test_the_paper_run_with_the_arm_as_a_model_file_is_the_paper_run(tmp_path):
    paper = simulate(load_scenario("paper"), duration=1.0)
    model = simulate(load_scenario(_write(tmp_path)), duration=1.0)
    assert model.completed and isinstance(model.plan.robot.arm, MultibodyArm)
    # Round-off of the two kinematics, integrated over 1 s of error-controlled RK3: 1e-9 (m, rad).
    for name in ("configuration", "end_effector_position", "command"):
        np.testing.assert_allclose(model.signals[name], paper.signals[name], rtol=0, atol=1e-9, err_msg=name)


def test_the_planar_arm_has_a_long_form():
    paper = load_scenario("paper")
    text = PAPER_WITH_MODEL_ARM.replace(
        PAPER_WITH_MODEL_ARM[PAPER_WITH_MODEL_ARM.index("  arm:") : PAPER_WITH_MODEL_ARM.index("initial_")],
        "  arm: !PlanarArm {link_lengths: [0.1, 0.1]}\n",
    )
    scenario = parse_scenario(text)
    assert scenario.geometry == paper.geometry and scenario.model_arm is None


def test_a_3d_tip_task_sizes_the_targets_weights_and_gains(tmp_path):
    changes = {
        "joints: [joint1, joint2]": "joints: [joint1, joint2]\n    tip_task: position",
        "end_effector_target: [0.6518, 0.45]": "end_effector_target: [0.6518, 0.45, 0.0]",
        "end_effector: [1.0, 1.0]": "end_effector: [1.0, 1.0, 1.0]",
        "feedback_gains: [0.0, 0.1, 0.1, 0.0, 0.0]": "feedback_gains: [0.0, 0.1, 0.1, 0.1, 0.0, 0.0]",
        "rover_rates: [0.0, 0.0, 0.0]": "rover_rates: [0.1, 0.1, 0.1]",
    }
    scenario = load_scenario(_changed(tmp_path, changes))
    assert scenario.geometry.layout.num_end_effector == 3
    # Two numbers are refused, naming the field and what the three are.
    short = dict(changes, **{"end_effector_target: [0.6518, 0.45]": "end_effector_target: [0.6518, 0.45]"})
    with pytest.raises(ScenarioError, match=r"^motion.end_effector_target: expected 3 entries \(x_e, y_e, z_e in m\)"):
        load_scenario(_changed(tmp_path, short))


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"  arm: !ModelArm": "  link_lengths: [0.1, 0.1]\n  arm: !ModelArm"}, r"^robot.arm: give robot.link_lengths"),
        (
            {"  arm: !ModelArm": "  arm: !Gripper"},
            r"^robot.arm: unknown arm !Gripper \(allowed: !PlanarArm, !ModelArm\)",
        ),
        ({"    file: models/arm.urdf\n": ""}, r"^robot.arm.file: required key is missing"),
        ({"    base_frame: base\n": "    base_frame: base\n    colour: red\n"}, r"^robot.arm.colour: unknown key"),
        (
            {"joints: [joint1, joint2]": "joints: [joint1, joint1]"},
            r"^robot.arm.joints: each joint once; repeated: joint1",
        ),
        ({"joints: [joint1, joint2]": "joints: []"}, r"^robot.arm.joints: name at least one"),
        (
            {"joints: [joint1, joint2]": "joints: [joint1, joint2]\n    tip_task: wrench"},
            r"^robot.arm.tip_task: 'wrench' is not one of planar_position, position, pose, position_and_axis$",
        ),
        (
            {"joints: [joint1, joint2]": "joints: [joint1, joint2]\n    tip_offset: [0.1]"},
            r"^robot.arm.tip_offset: expected 3 entries",
        ),
        (
            {"joints: [joint1, joint2]": "joints: [joint1, joint2]\n    locked: {joint2: 0.1}"},
            r"^robot.arm.locked.joint2: is also among robot.arm.joints",
        ),
        (
            {"joints: [joint1, joint2]": "joints: [joint1, joint2]\n    locked: {joint3: [1, 2]}"},
            r"^robot.arm.locked.joint3: expected a number",
        ),
        (
            {"joints: [joint1, joint2]": "joints: [joint1, joint2]\n    packages: {a: 1.5}"},
            r"^robot.arm.packages.a: expected a name",
        ),
        (
            {"joints: [joint1, joint2]": "joints: [joint1, joint2]\n    mount: {xyz: [0, 0, -0.1]}"},
            r"^robot.arm.mount.xyz: z = -0.1 m puts the arm's base under the ground",
        ),
        (
            {"joints: [joint1, joint2]": "joints: [joint1, joint2]\n    mount: {rpy: [0, 0]}"},
            r"^robot.arm.mount.rpy: expected 3 entries",
        ),
        (
            {"arm_rates: [0.0, 0.0]": "arm_rates: [0.0]"},
            r"^weights.arm_rates: expected 2 entries \(one per robot.arm.joints entry",
        ),
    ],
)
def test_what_the_schema_sees_is_refused_at_load(tmp_path, changes, message):
    with pytest.raises(ScenarioError, match=message) as raised:
        load_scenario(_changed(tmp_path, changes))
    assert "\n" not in str(raised.value)


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"file: models/arm.urdf": "file: models/missing.urdf"}, r"^robot.arm.file: '.*missing.urdf' is not a file$"),
        (
            {"file: models/arm.urdf": "file: package://nowhere/arm.urdf"},
            r"^robot.arm.file: 'package://nowhere/arm.urdf': no package 'nowhere'",
        ),
        (
            {"tip_frame: tip": "tip_frame: foo"},
            r"^robot.arm.tip_frame: 'foo' is not a frame of the model; its frames: base, link1",
        ),
        ({"base_frame: base": "base_frame: chassis"}, r"^robot.arm.base_frame: 'chassis' is not a frame of the model"),
        (
            {"joints: [joint1, joint2]": "joints: [joint1, elbow]"},
            r"^robot.arm.joints: 'elbow' is not a joint of the model; its joints: joint1, joint2, tip_joint",
        ),
        (
            {"joints: [joint1, joint2]": "joints: [joint1, tip_joint]"},
            r"^robot.arm.joints: 'tip_joint' is a weld joint; a controlled joint must be",
        ),
        (
            {"joints: [joint1, joint2]": "joints: [joint1, joint2]\n    locked: {wrist: 0.1}"},
            r"^robot.arm.locked: 'wrist' is not a joint of the model",
        ),
        (
            {"joints: [joint1, joint2]": "joints: [joint1, joint2]\n    packages: {mine: nowhere}"},
            r"^robot.arm.packages: 'mine' -> '.*nowhere' is not a folder",
        ),
    ],
)
def test_what_needs_the_parser_is_refused_by_the_plan(tmp_path, changes, message):
    scenario = load_scenario(_changed(tmp_path, changes))  # the schema reads no model file
    with pytest.raises(ScenarioError, match=message) as raised:
        make_control_plan(scenario)
    assert "\n" not in str(raised.value)


def test_a_task_the_model_arm_cannot_have_is_refused_by_the_plan(tmp_path):
    changes = {
        "!ElbowAngle {joint: 2}": "!Manipulability {}",
        "rover_rates: [0.0, 0.0, 0.0]": "rover_rates: [0.1, 0.1, 0.1]",
        "extra_task_target: [0.5235987756, 1.5707963268]": "extra_task_target: [0.5235987756, 0.005]",
    }
    with pytest.raises(ScenarioError, match=r"^extra_tasks\[1\]: Manipulability needs the planar arm"):
        make_control_plan(load_scenario(_changed(tmp_path, changes)))


def test_the_cli_refuses_a_bad_model_arm_in_one_line_with_status_2(tmp_path, capsys):
    path = _changed(tmp_path, {"tip_frame: tip": "tip_frame: foo"})
    out = tmp_path / "out"
    status = main(["simulate", str(path), "--out", str(out), "--no-figures"])
    err = capsys.readouterr().err
    assert status == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "error: robot.arm.tip_frame: 'foo' is not a frame" in lines[0], err
    assert not out.exists()


@needs_robots
def test_the_example_robot_data_package_is_known_without_a_path():
    root = installed_packages()["example-robot-data"]
    assert (root / "robots" / "panda_description" / "urdf" / "panda.urdf").is_file()
    arm = MultibodyArm(
        "package://example-robot-data/robots/panda_description/urdf/panda.urdf",
        "panda_link0",
        "panda_hand",
        [f"panda_joint{k}" for k in range(1, 8)],
    )
    assert arm.num_joints == 7
    # Drake's warnings about the file's tags it ignores are kept on the arm, not logged.
    assert all("unsupported" in warning for warning in arm.parse_warnings)
    with pytest.raises(ValueError, match=r"^model_file: 'package://example-robot-data/nothing.urdf' is not a file of"):
        MultibodyArm("package://example-robot-data/nothing.urdf", "a", "b", ["c"])


@needs_robots
def test_a_package_model_is_read_from_the_command_line(tmp_path):
    """The CLI as a user runs it: the package URL resolves, and the refusal is the one line of the plan."""
    path = _changed(
        tmp_path,
        {"file: models/arm.urdf": "file: package://example-robot-data/robots/panda_description/urdf/panda.urdf"},
    )
    completed = subprocess.run(
        [sys.executable, "-m", "roverarm_drake", "simulate", str(path), "--no-figures", "--out", str(tmp_path / "o")],
        capture_output=True,
        text=True,
        timeout=300,
    )
    # The Panda has no joint1: the plan's refusal, with the Panda's joints listed.
    assert completed.returncode == 2, completed.stderr
    lines = completed.stderr.strip().splitlines()
    assert len(lines) == 1 and "robot.arm.base_frame: 'base' is not a frame" in lines[0] and "panda_link0" in lines[0]


# A 3-D end effector: the planar URDF arm stood up on the rover (its plane vertical), tip_task position.

STANDING_ARM = """
robot:
  rover_length: 0.20
  arm: !ModelArm
    file: models/arm.urdf
    base_frame: base
    tip_frame: tip
    joints: [joint1, joint2, joint3]
    mount: {xyz: [0.0, 0.0, 0.05], rpy: [1.5707963267948966, 0.0, 0.0]}
    tip_task: position
initial_configuration: [0.0, 0.0, 0.0, 0.6, 0.9, -0.6]
extra_tasks: []
motion:
  duration: 1.0
  end_effector_target: [0.4, 0.2, 0.12]
  extra_task_target: []
  time_scaling: quintic
weights:
  rover_rates: [1.0e-4, 1.0e-4, 1.0e-4]
  arm_rates: [1.0e-4, 1.0e-4, 1.0e-4]
  nonholonomic: 1.0
  end_effector: [1.0, 1.0, 1.0]
  extra_tasks: []
feedback_gains: [0.0, 10.0, 10.0, 10.0]
controller: {solver: qp}
simulator_config: {integration_scheme: runge_kutta3, max_step_size: 0.01, accuracy: 1.0e-8, use_error_control: true}
simulation_duration: 2.0
log_period: 0.01
"""


def _standing(folder: Path) -> Path:
    (folder / "models").mkdir(exist_ok=True)
    (folder / "models" / "arm.urdf").write_text(planar_arm_urdf([0.1, 0.1, 0.1]), encoding="utf-8")
    path = folder / "standing.yaml"
    path.write_text(STANDING_ARM, encoding="utf-8")
    return path


def test_a_3d_end_effector_reaches_its_target_and_the_outputs_have_its_z(tmp_path):
    from roverarm_drake.run.results import read_trajectory_csv

    out = tmp_path / "out"
    assert main(["simulate", str(_standing(tmp_path)), "--out", str(out)]) == 0
    columns = read_trajectory_csv(out / "trajectory.csv")
    names = list(columns)
    # The joints are named after the file's; the end effector has z_e and its desired value.
    assert names[4:7] == ["joint1", "joint2", "joint3"]
    assert names[7:13] == ["x_e", "y_e", "z_e", "x_e_desired", "y_e_desired", "z_e_desired"]
    final = np.array([columns[name][-1] for name in ("x_e", "y_e", "z_e")])
    # K = 10 1/s for 1 s after a 1 s motion; the rate weights W_v = 1e-4 slow the last micrometres: 1e-5 m.
    np.testing.assert_allclose(final, [0.4, 0.2, 0.12], rtol=0, atol=1e-5)
    assert np.ptp(columns["z_e"]) > 0.01  # not vacuous: the tip moved up or down
    summary = json.loads((out / "summary.json").read_text())
    assert summary["success"] and summary["at_final_time"]["end_effector_error"] < 1e-5
    assert len(summary["at_final_time"]["end_effector_position"]) == 3
    # The QP holds the no-slip row as an equality: round-off of its solution, 1e-9 m/s.
    assert summary["max_abs_nonholonomic_residual"] < 1e-9
    for name in ("fig3a_end_effector_path.png", "fig3b_extra_tasks.png", "fig3d_joint_angles.png"):
        assert (out / name).stat().st_size > 1000


@needs_robots
def test_the_panda_on_the_rover_reaches_its_pick_pose():
    from roverarm_drake.run.results import summarize

    scenario = load_scenario("panda_on_rover")
    result = simulate(scenario)
    summary = summarize(result)
    assert result.success, result.failure_reason
    at_tau = summary["at_motion_end"]
    # At t = tau, with the feedforward of the slerp and the quintic line: 1 mm and 1 mrad.
    assert at_tau["end_effector_error"] < 1e-3 and at_tau["end_effector_orientation_error"] < 1e-3
    assert len(at_tau["end_effector_position"]) == 6
    # The QP holds the no-slip row as an equality: its residual is round-off, 1e-9 m/s.
    assert summary["max_abs_nonholonomic_residual"] < 1e-9
    assert summary["max_abs_speed"] > 0.1  # not vacuous: the rover drove to the pose
    # The Panda's joint limits of panda.urdf (the scenario has no limits: section) held at every sample.
    assert scenario.limits is None
    arm = result.plan.robot.arm
    columns = trajectory_columns(result)
    # The orientation as a unit quaternion (w >= 0) beside its rotation vector: the same rotation, to 1e-12.
    for suffix in ("", "_desired"):
        wxyz = np.column_stack([columns[f"{name}{suffix}"] for name in ("qw_e", "qx_e", "qy_e", "qz_e")])
        vectors = np.column_stack([columns[f"{name}{suffix}"] for name in ("rx_e", "ry_e", "rz_e")])
        np.testing.assert_allclose(np.linalg.norm(wxyz, axis=1), 1.0, atol=1e-12)
        assert np.all(wxyz[:, 0] >= 0.0)
        for quaternion, vector in zip(wxyz[::50], vectors[::50], strict=True):
            from_quaternion = RotationMatrix(Quaternion(quaternion)).matrix()
            np.testing.assert_allclose(from_quaternion, rotation_matrix(vector), atol=1e-12)
    joints = np.column_stack([columns[f"panda_joint{k}"] for k in range(1, 8)])
    assert np.all(joints >= arm.joint_position_limits.lower - 1e-9)
    assert np.all(joints <= arm.joint_position_limits.upper + 1e-9)
    rates = np.abs(result.signals["command"][:, result.plan.robot.layout.arm_command])
    assert np.all(rates <= arm.joint_velocity_limits.upper + 1e-9)
    assert_within_limits(result)


@needs_robots
def test_tiago_turns_drives_and_reaches_the_pose_behind_it_within_its_limits():
    from roverarm_drake.run.results import summarize

    scenario = load_scenario("tiago_reach")
    result = simulate(scenario)
    summary = summarize(result)
    assert result.success, result.failure_reason
    at_tau = summary["at_motion_end"]
    assert scenario.simulation_duration == scenario.motion.duration  # the success criterion judges the end: tau
    # At t = tau: the tool point within 1 mm and the tool frame within 1 mrad of the target pose.
    assert at_tau["end_effector_error"] < 1e-3 and at_tau["end_effector_orientation_error"] < 1e-3
    # The file's joint limits, the torso's (m, m/s) included, at every logged sample: no limits: entry for them.
    arm, layout = result.plan.robot.arm, result.plan.robot.layout
    assert scenario.limits.joint_lower is None and scenario.limits.max_joint_rates is None
    joints = result.signals["configuration"][:, layout.arm]
    rates = result.signals["command"][:, layout.arm_command]
    assert np.all(joints >= arm.joint_position_limits.lower) and np.all(joints <= arm.joint_position_limits.upper)
    assert np.all(rates >= arm.joint_velocity_limits.lower) and np.all(rates <= arm.joint_velocity_limits.upper)
    assert_within_limits(result, tolerance=0.0)
    # The differential drive's no-slip row: eq. 25 with W_r / W_v = 1e12 holds it to round-off, 1e-9 m/s.
    assert summary["max_abs_nonholonomic_residual"] <= 1e-9
    # Not vacuous: the base reversed, turned past 90 deg and drove; the torso and the arm moved.
    command, q = result.signals["command"], result.signals["configuration"]
    assert command[:, 0].min() < -0.1 and command[:, 0].max() > 0.3
    assert q[-1, layout.heading] > np.pi / 2 and np.hypot(q[-1, layout.x], q[-1, layout.y]) > 1.0
    assert np.ptp(joints[:, 0]) > 0.05 and np.all(np.ptp(joints[:, 1:], axis=0) > 0.05)


def _tip_pose_at(diagram, scalar, q0: np.ndarray, end_time: float) -> np.ndarray:
    """The end-effector task (tool point and rotation vector) at ``end_time`` of a run from ``q0``, fixed-step
    RK3 of 0.01 s (the Simulator's default integrator; the scenario's error-controlled steps would depend on q0)."""
    simulator = Simulator_[scalar](diagram)
    integrator = simulator.get_mutable_integrator()
    integrator.set_fixed_step_mode(True)
    integrator.set_maximum_step_size(0.01)
    context = simulator.get_mutable_context()
    plant = diagram.GetSubsystemByName("nonholonomic_rover_arm_plant")
    plant.GetMyMutableContextFromRoot(context).SetContinuousState(q0)
    simulator.Initialize()
    simulator.AdvanceTo(end_time)
    return plant.GetOutputPort("end_effector_position").Eval(plant.GetMyContextFromRoot(context))


@needs_robots
def test_the_autodiff_gradient_of_tiagos_tip_pose_agrees_with_central_differences():
    """d (tip pose at 0.5 s) / d q0 through ToAutoDiffXd of the kinematic diagram (the MultibodyArm's AutoDiffXd
    plant, eq. 25 with the limits' scaling, the slerp), against central differences of float runs."""
    from pydrake.autodiffutils import AutoDiffXd, ExtractGradient, InitializeAutoDiff

    scenario = load_scenario("tiago_reach")
    diagram = make_kinematic_diagram(scenario).diagram
    q0 = np.asarray(scenario.initial_configuration, float)
    end_time = 0.5  # shortened: the run's first 0.5 s of its 10 s
    pose = _tip_pose_at(diagram.ToAutoDiffXd(), AutoDiffXd, InitializeAutoDiff(q0).ravel(), end_time)
    gradient = ExtractGradient(pose)
    assert gradient.shape == (6, len(q0))
    # h = 1e-5: the float runs' round-off (1e-14) over 2h stays near 1e-9, the h^2 term below it.
    h, differences = 1e-5, np.zeros_like(gradient)
    for k in range(len(q0)):
        for sign in (1.0, -1.0):
            shifted = q0.copy()
            shifted[k] += sign * h
            differences[:, k] += sign * _tip_pose_at(diagram, float, shifted, end_time) / (2 * h)
    # 1e-6 relative to the largest entry (some entries are 0 to round-off).
    np.testing.assert_allclose(gradient, differences, rtol=1e-6, atol=1e-6 * np.abs(differences).max())
    # Not vacuous: the pose at 0.5 s depends on the start of the base and of the torso and arm joints.
    assert np.abs(gradient[:, :3]).max() > 0.01 and np.abs(gradient[:, 3:]).max() > 0.01
