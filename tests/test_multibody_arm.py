"""MultibodyArm: an arm whose kinematics come from a MultibodyPlant, against the paper's PlanarArm and autodiff."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from pydrake.autodiffutils import AutoDiffXd, ExtractGradient, ExtractValue, InitializeAutoDiff
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.systems.analysis import Simulator_

from roverarm_drake import load_scenario, make_kinematic_diagram, simulate
from roverarm_drake.model.arm import ArmKinematics
from roverarm_drake.model.drives.ackermann import Ackermann
from roverarm_drake.model.multibody_arm import MultibodyArm, planar_arm_urdf
from roverarm_drake.model.planar_arm import PlanarArm
from roverarm_drake.model.robot import RoverArm
from roverarm_drake.model.tasks import Manipulability
from roverarm_drake.run.plan import make_control_plan

LENGTHS = (0.1, 0.07, 0.12)


def _planar(lengths=LENGTHS, **options) -> MultibodyArm:
    joints = [f"joint{k}" for k in range(1, len(lengths) + 1)]
    return MultibodyArm.from_text(planar_arm_urdf(lengths), "urdf", "base", "tip", joints, **options)


@pytest.fixture(scope="module")
def planar_urdf_arm() -> MultibodyArm:
    return _planar()


def _layout(arm) -> object:
    return RoverArm(Ackermann(0.2), arm).layout


def _random_configurations(size: int, count: int = 6) -> np.ndarray:
    return np.random.default_rng(7).uniform(-np.pi, np.pi, size=(count, size))


def test_it_is_an_arm_of_the_interface(planar_urdf_arm):
    assert isinstance(planar_urdf_arm, ArmKinematics)
    assert planar_urdf_arm.num_joints == 3 and planar_urdf_arm.tip_dimension == 2
    assert planar_urdf_arm.joint_names == ("joint1", "joint2", "joint3")
    assert planar_urdf_arm.reach == pytest.approx(sum(LENGTHS), abs=1e-15)


def test_the_urdf_planar_arm_has_the_planar_arms_tip_and_jacobian(planar_urdf_arm):
    planar = PlanarArm(LENGTHS)
    layout = _layout(planar)
    for q in _random_configurations(layout.num_configurations):
        want_position, want_jacobian = planar.tip_position_and_jacobian(q, layout)
        position, jacobian = planar_urdf_arm.tip_position_and_jacobian(q, layout)
        # Round-off of sums of three products of 0.1 m lengths: 1e-15 m.
        np.testing.assert_allclose(position, want_position, rtol=0, atol=1e-15)
        np.testing.assert_allclose(jacobian, want_jacobian, rtol=0, atol=1e-15)
        rotation = planar_urdf_arm.tip_orientation(q, layout)
        angle = q[layout.heading] + q[layout.arm].sum()
        np.testing.assert_allclose(rotation, RotationMatrix.MakeZRotation(angle).matrix(), rtol=0, atol=1e-15)


def test_autodiff_derivatives_of_the_tip_are_its_jacobian(planar_urdf_arm):
    planar = PlanarArm(LENGTHS)
    layout = _layout(planar)
    for q in _random_configurations(layout.num_configurations):
        position, jacobian = planar_urdf_arm.tip_position_and_jacobian(InitializeAutoDiff(q).ravel(), layout)
        assert position.dtype == object and isinstance(position[0], AutoDiffXd)
        want_position, want_jacobian = planar.tip_position_and_jacobian(q, layout)
        np.testing.assert_allclose(ExtractValue(position).ravel(), want_position, rtol=0, atol=1e-15)
        np.testing.assert_allclose(ExtractGradient(position), want_jacobian, rtol=0, atol=1e-15)
        values = np.array([float(getattr(x, "value", lambda x=x: x)()) for x in jacobian.flat]).reshape(jacobian.shape)
        np.testing.assert_allclose(values, want_jacobian, rtol=0, atol=1e-15)


def test_the_fast_path_writes_what_the_plain_path_returns(planar_urdf_arm):
    layout = _layout(planar_urdf_arm)
    for q in _random_configurations(layout.num_configurations):
        position, jacobian = planar_urdf_arm.tip_position_and_jacobian(q, layout)
        written = np.full((2, layout.num_configurations), np.nan)
        returned = planar_urdf_arm.write_tip_jacobian(q, layout, written)
        # One spatial Jacobian against the translational one and a product order of their own: round-off, 1e-15.
        np.testing.assert_allclose(written, jacobian, rtol=0, atol=1e-15)
        np.testing.assert_allclose(returned, position, rtol=0, atol=1e-15)
    with pytest.raises(ValueError, match=r"jacobian must have shape \(2, 6\)"):
        planar_urdf_arm.write_tip_jacobian(q, layout, np.zeros((3, 6)))


@pytest.mark.parametrize("tip_task", ["position", "pose"])
def test_the_fast_path_of_a_mounted_3d_arm_writes_what_the_plain_path_returns(tip_task):
    mount = RigidTransform(RollPitchYaw(np.pi / 2, 0.3, -0.4), [0.05, -0.02, 0.3])
    arm = _planar(mount=mount, tip_task=tip_task, tip_offset=[0.01, 0.02, -0.03])
    layout = _layout(arm)
    for q in _random_configurations(layout.num_configurations):
        position, jacobian = arm.tip_position_and_jacobian(q, layout)
        written = np.full(jacobian.shape, np.nan)
        returned = arm.write_tip_jacobian(q, layout, written)
        # Round-off of two orders of the same products, 1e-15 (m, rad; m and rad per unit of q).
        np.testing.assert_allclose(written, jacobian, rtol=0, atol=1e-15)
        np.testing.assert_allclose(returned, position, rtol=0, atol=1e-15)


@pytest.mark.parametrize("tip_task", ["planar_position", "position", "pose", "position_and_axis"])
@pytest.mark.parametrize("turned", [False, True])
def test_the_fast_path_picks_the_controlled_columns_past_a_held_joint(tip_task, turned):
    # joint2 held between controlled ones: the plant's Jacobian columns of the controlled joints are not consecutive.
    mount = RigidTransform(RollPitchYaw(0.2, 0.3, -0.4), [0.05, -0.02, 0.3]) if turned else RigidTransform([0, 0, 0.3])
    text, joints = planar_arm_urdf((0.1, 0.07, 0.12, 0.05)), ["joint1", "joint3", "joint4"]
    # The tip's x axis as the approach axis: its z axis stays vertical on the upright mount (a swing of a half turn).
    axis = {"tip_axis": [1.0, 0.0, 0.0]} if tip_task == "position_and_axis" else {}
    arm = MultibodyArm.from_text(
        text, "urdf", "base", "tip", joints, locked={"joint2": 0.4}, mount=mount, tip_task=tip_task, **axis
    )
    layout = _layout(arm)
    for q in _random_configurations(layout.num_configurations):
        position, jacobian = arm.tip_position_and_jacobian(q, layout)
        written = np.full(jacobian.shape, np.nan)
        returned = arm.write_tip_jacobian(q, layout, written)
        # Round-off of two orders of the same products, 1e-15 (m, rad; m and rad per unit of q).
        np.testing.assert_allclose(written, jacobian, rtol=0, atol=1e-15)
        np.testing.assert_allclose(returned, position, rtol=0, atol=1e-15)
        assert np.abs(written[:, layout.arm]).max(axis=0).min() > 1e-3  # not vacuous: every joint column is written


def test_a_mounted_arm_in_3d_has_the_autodiff_jacobian_of_its_position():
    # The arm stands up (its plane vertical), turned and offset on the rover: every base and joint column
    # against the derivatives of the position, and the rotation composed from the mount.
    mount = RigidTransform(RollPitchYaw(np.pi / 2, 0.3, -0.4), [0.05, -0.02, 0.3])
    arm = _planar(mount=mount, tip_task="position", tip_offset=[0.01, 0.02, -0.03])
    assert arm.tip_dimension == 3
    layout = _layout(arm)
    assert layout.num_end_effector == 3
    for q in _random_configurations(layout.num_configurations):
        position, _ = arm.tip_position_and_jacobian(InitializeAutoDiff(q).ravel(), layout)
        float_position, float_jacobian = arm.tip_position_and_jacobian(q, layout)
        np.testing.assert_allclose(ExtractValue(position).ravel(), float_position, rtol=0, atol=1e-15)
        np.testing.assert_allclose(ExtractGradient(position), float_jacobian, rtol=0, atol=1e-15)
        rover = RigidTransform(RotationMatrix.MakeZRotation(q[layout.heading]), [q[layout.x], q[layout.y], 0.0])
        rotation = (rover @ mount).rotation().matrix() @ RotationMatrix.MakeZRotation(q[layout.arm].sum()).matrix()
        np.testing.assert_allclose(arm.tip_orientation(q, layout), rotation, rtol=0, atol=1e-15)
        assert np.abs(float_jacobian[2, layout.arm]).max() > 1e-3  # not vacuous: the joints move the tip in z
    # P -> joint 1 is the mount's offset; then the links and the tool point's offset from the last link's end.
    tool = np.linalg.norm([LENGTHS[-1] + 0.01, 0.02, -0.03]) - LENGTHS[-1]
    assert arm.reach == pytest.approx(np.linalg.norm([0.05, -0.02, 0.3]) + sum(LENGTHS) + tool, abs=1e-15)


def test_a_locked_joint_holds_its_angle():
    # Joint 2 locked at 0.4 rad: joints 1 and 3 move the tip as the three-joint planar arm's do at theta_2 = 0.4.
    arm = MultibodyArm.from_text(
        planar_arm_urdf(LENGTHS), "urdf", "base", "tip", ["joint1", "joint3"], locked={"joint2": 0.4}
    )
    planar = PlanarArm(LENGTHS)
    layout, planar_layout = _layout(arm), _layout(planar)
    for q in _random_configurations(layout.num_configurations):
        full = np.insert(q, layout.joint(2), 0.4)
        want_position, want_jacobian = planar.tip_position_and_jacobian(full, planar_layout)
        position, jacobian = arm.tip_position_and_jacobian(q, layout)
        np.testing.assert_allclose(position, want_position, rtol=0, atol=1e-15)
        np.testing.assert_allclose(
            jacobian, np.delete(want_jacobian, planar_layout.joint(2), axis=1), rtol=0, atol=1e-15
        )


LIMITED = """<?xml version="1.0"?>
<robot name="limited">
  <link name="base"/>
  <link name="upper"><inertial><mass value="0.5"/><inertia {INERTIA}/></inertial></link>
  <link name="slider"><inertial><mass value="0.2"/><inertia {INERTIA}/></inertial></link>
  <link name="sled"><inertial><mass value="0.1"/><inertia {INERTIA}/></inertial></link>
  <link name="free"><inertial><mass value="0.1"/><inertia {INERTIA}/></inertial></link>
  <joint name="shoulder" type="revolute">
    <parent link="base"/><child link="upper"/><axis xyz="0 1 0"/>
    <limit lower="-1.5" upper="2.0" effort="10" velocity="1.25"/>
  </joint>
  <joint name="extension" type="prismatic">
    <parent link="upper"/><child link="slider"/><origin xyz="0 0 0.3"/><axis xyz="0 0 1"/>
    <limit lower="0.0" upper="0.25" effort="50" velocity="0.1"/>
  </joint>
  <joint name="loose" type="planar"><parent link="slider"/><child link="sled"/><axis xyz="0 0 1"/></joint>
  <joint name="unsupported" type="floating"><parent link="sled"/><child link="free"/></joint>
</robot>
""".replace("{INERTIA}", 'ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"')


def test_the_limits_of_the_controlled_joints_are_read_from_the_file():
    arm = MultibodyArm.from_text(LIMITED, "urdf", "base", "slider", ["shoulder", "extension"], tip_task="position")
    assert arm.joint_types == ("revolute", "prismatic")
    np.testing.assert_array_equal(arm.joint_position_limits.lower, [-1.5, 0.0])
    np.testing.assert_array_equal(arm.joint_position_limits.upper, [2.0, 0.25])
    np.testing.assert_array_equal(arm.joint_velocity_limits.lower, [-1.25, -0.1])
    np.testing.assert_array_equal(arm.joint_velocity_limits.upper, [1.25, 0.1])
    # The prismatic column is the slider's axis, turned by the shoulder and the heading.
    layout = _layout(arm)
    q = np.array([0.1, 0.2, 0.3, 0.5, 0.05])
    position, jacobian = arm.tip_position_and_jacobian(q, layout)
    axis = RotationMatrix.MakeZRotation(0.3).matrix() @ RotationMatrix.MakeYRotation(0.5).matrix() @ [0, 0, 1]
    np.testing.assert_allclose(jacobian[:, layout.joint(2)], axis, rtol=0, atol=1e-15)
    np.testing.assert_allclose(position, [0.1, 0.2, 0.0] + 0.35 * axis, rtol=0, atol=1e-15)


def test_a_model_file_is_read_from_its_path(tmp_path: Path):
    path = tmp_path / "arm.urdf"
    path.write_text(planar_arm_urdf(LENGTHS), encoding="utf-8")
    arm = MultibodyArm(path, "base", "tip", ["joint1", "joint2", "joint3"])
    assert arm.reach == pytest.approx(sum(LENGTHS), abs=1e-15)
    with pytest.raises(ValueError, match=r"^model_file: .*missing\.urdf' is not a file$"):
        MultibodyArm(tmp_path / "missing.urdf", "base", "tip", ["joint1"])


@pytest.mark.parametrize(
    ("arguments", "message"),
    [
        ({"base_frame": "chassis"}, r"^base_frame: 'chassis' is not a frame of the model; its frames: .*base, upper"),
        ({"tip_frame": "hand"}, r"^tip_frame: 'hand' is not a frame of the model; its frames: .*slider"),
        ({"joints": ["shoulder", "elbow"]}, r"^joints: 'elbow' is not a joint of the model; its joints: shoulder, "),
        ({"joints": ["shoulder", "loose"]}, r"^joints: 'loose' is a planar joint; a controlled joint must be"),
        # URDF's floating joint leaves its child a free body, whose joint Drake names after it.
        ({"joints": ["free"]}, r"^joints: 'free' is a quaternion_floating joint; a controlled joint must be"),
        ({"joints": ["shoulder", "shoulder"]}, r"^joints: each joint once"),
        ({"locked": {"wrist": 0.1}}, r"^locked: 'wrist' is not a joint of the model; its joints: shoulder, "),
        ({"locked": {"shoulder": 0.1}}, r"^locked: 'shoulder' is also among the controlled joints"),
        ({"locked": {"extension": [0.1, 0.2]}}, r"^locked: 'extension' \(prismatic\) takes 1 finite position"),
        (
            {"tip_task": "wrench"},
            r"^tip_task: 'wrench' is not one of planar_position, position, pose, position_and_axis$",
        ),
        ({"tip_offset": [0.1, 0.2]}, r"^tip_offset: three finite numbers"),
    ],
)
def test_bad_arguments_are_refused_in_one_line_naming_the_field(arguments, message):
    settings = {"base_frame": "base", "tip_frame": "slider", "joints": ["shoulder"], **arguments}
    with pytest.raises(ValueError, match=message) as raised:
        MultibodyArm.from_text(
            LIMITED, "urdf", settings.pop("base_frame"), settings.pop("tip_frame"), settings.pop("joints"), **settings
        )
    assert "\n" not in str(raised.value)


BALL = """<?xml version="1.0"?>
<sdf version="1.9">
  <model name="ball_arm">
    <link name="base"/>
    <link name="link"><inertial><mass>0.1</mass></inertial></link>
    <joint name="socket" type="ball"><parent>base</parent><child>link</child></joint>
  </model>
</sdf>
"""


def test_a_ball_joint_is_refused_as_a_controlled_joint():
    with pytest.raises(
        ValueError, match=r"^joints: 'socket' is a ball_rpy joint; a controlled joint must be a single-DOF"
    ):
        MultibodyArm.from_text(BALL, "sdf", "base", "link", ["socket"])


def test_a_base_frame_the_model_already_joins_to_the_world_is_refused():
    welded = LIMITED.replace('<link name="base"/>', '<link name="base"/><link name="world"/>').replace(
        "</robot>", '<joint name="anchor" type="fixed"><parent link="world"/><child link="base"/></joint></robot>'
    )
    with pytest.raises(ValueError, match=r"^base_frame: 'base' cannot be welded to the world: ") as raised:
        MultibodyArm.from_text(welded, "urdf", "base", "slider", ["shoulder"])
    assert "\n" not in str(raised.value)


def test_a_model_that_does_not_parse_is_refused_in_one_line():
    with pytest.raises(ValueError, match=r"^model_text: ") as raised:
        MultibodyArm.from_text("<robot name='x'><link></robot>", "urdf", "base", "tip", ["joint1"])
    assert "\n" not in str(raised.value)


def test_expression_is_refused(planar_urdf_arm):
    from pydrake.symbolic import Variable

    layout = _layout(planar_urdf_arm)
    q = np.array([Variable(f"q{k}") for k in range(layout.num_configurations)], dtype=object)
    with pytest.raises(TypeError, match="Expression is not supported"):
        planar_urdf_arm.tip_position_and_jacobian(q, layout)


def test_the_planar_only_tasks_refuse_a_multibody_arm(planar_urdf_arm):
    robot = RoverArm(Ackermann(0.2), planar_urdf_arm)
    with pytest.raises(ValueError, match=r"^extra_tasks: Manipulability needs the planar arm .* MultibodyArm$"):
        Manipulability().validate(robot)


# The paper's run with its arm written as a URDF.


@pytest.fixture(scope="module")
def paper_and_urdf_robot():
    paper = load_scenario("paper")
    geometry = paper.geometry
    return paper, RoverArm(geometry.drive, _planar(geometry.link_lengths))


def test_the_paper_run_with_the_urdf_arm_logs_the_planar_arms_trajectory(paper_and_urdf_robot):
    paper, robot = paper_and_urdf_robot
    planar = simulate(paper)
    urdf = simulate(paper, make_diagram=lambda s: make_kinematic_diagram(s, plan=make_control_plan(s, robot)))
    assert urdf.plan.robot is robot and urdf.diagram.GetSubsystemByName("configuration_controller").law.robot is robot
    assert planar.completed and urdf.completed and urdf.success
    np.testing.assert_array_equal(urdf.times, planar.times)
    assert urdf.signals.keys() == planar.signals.keys()
    for name, values in planar.signals.items():
        np.testing.assert_allclose(urdf.signals[name], values, rtol=0, atol=1e-9, err_msg=name)


def test_a_plan_for_a_robot_of_another_layout_is_refused(paper_and_urdf_robot):
    paper, _ = paper_and_urdf_robot
    with pytest.raises(ValueError, match=r"^robot: its layout .* differs from the scenario's"):
        make_control_plan(paper, RoverArm(paper.drive, _planar(LENGTHS)))


def _tip_gradient(diagram, q0: np.ndarray, end_time: float) -> np.ndarray:
    """d tip(end_time) / d q0 through the diagram's ToAutoDiffXd, fixed-step RK3 of 0.01 s."""
    converted = diagram.ToAutoDiffXd()
    simulator = Simulator_[AutoDiffXd](converted)
    integrator = simulator.get_mutable_integrator()
    integrator.set_fixed_step_mode(True)
    integrator.set_maximum_step_size(0.01)
    context = simulator.get_mutable_context()
    plant = converted.GetSubsystemByName("nonholonomic_rover_arm_plant")
    plant.GetMyMutableContextFromRoot(context).SetContinuousState(InitializeAutoDiff(q0).ravel())
    simulator.Initialize()
    simulator.AdvanceTo(end_time)
    tip = plant.GetOutputPort("end_effector_position").Eval(plant.GetMyContextFromRoot(context))
    return ExtractGradient(tip)


def test_the_autodiff_loop_of_the_urdf_arm_has_the_planar_arms_gradient(paper_and_urdf_robot):
    paper, robot = paper_and_urdf_robot
    q0 = np.asarray(paper.initial_configuration, float)
    planar = _tip_gradient(make_kinematic_diagram(paper).diagram, q0, 0.5)
    urdf = _tip_gradient(make_kinematic_diagram(paper, plan=make_control_plan(paper, robot)).diagram, q0, 0.5)
    assert np.abs(planar).max() > 0.1  # not vacuous: the tip depends on where the run starts
    np.testing.assert_allclose(urdf, planar, rtol=0, atol=1e-9)


# A real arm, when its package is installed.


def _panda_urdf() -> Path | None:
    import sys

    for entry in sys.path:
        path = Path(entry) / "cmeel.prefix/share/example-robot-data/robots/panda_description/urdf/panda.urdf"
        if path.is_file():
            return path
    return None


@pytest.mark.skipif(_panda_urdf() is None, reason="example-robot-data is not installed")
def test_the_panda_loads_and_its_jacobian_is_its_positions_gradient():
    joints = [f"panda_joint{k}" for k in range(1, 8)]
    arm = MultibodyArm(
        _panda_urdf(), "panda_link0", "panda_hand", joints, tip_task="position", locked={"panda_finger_joint1": 0.02}
    )
    layout = _layout(arm)
    assert arm.num_joints == 7 and layout.num_configurations == 10
    assert np.all(np.isfinite(arm.joint_position_limits.lower)) and np.all(arm.joint_velocity_limits.upper > 0)
    q = np.concatenate([[0.1, -0.2, 0.3], 0.5 * (arm.joint_position_limits.lower + arm.joint_position_limits.upper)])
    position, _ = arm.tip_position_and_jacobian(InitializeAutoDiff(q).ravel(), layout)
    np.testing.assert_allclose(
        ExtractGradient(position), arm.tip_position_and_jacobian(q, layout)[1], rtol=0, atol=1e-14
    )
    assert 0.5 < arm.reach < 1.5


def test_the_closed_loops_linearization_is_the_planar_arms(paper_and_urdf_robot):
    from roverarm_drake import closed_loop_jacobian

    paper, robot = paper_and_urdf_robot
    loops = [make_kinematic_diagram(paper).diagram]
    loops.append(make_kinematic_diagram(paper, plan=make_control_plan(paper, robot)).diagram)
    (rates, matrix), (urdf_rates, urdf_matrix) = (closed_loop_jacobian(d, d.CreateDefaultContext()) for d in loops)
    assert np.abs(matrix).max() > 0.1  # not vacuous
    # Round-off of the two kinematics through one solve of J: 1e-12 of entries of order 1.
    np.testing.assert_allclose(urdf_rates, rates, rtol=0, atol=1e-12)
    np.testing.assert_allclose(urdf_matrix, matrix, rtol=0, atol=1e-12)


@pytest.mark.parametrize("tip_task", ["planar_position", "position", "pose", "position_and_axis"])
def test_the_tip_value_is_the_first_result_of_the_tip_and_jacobian_bit_for_bit(tip_task):
    mount = RigidTransform(RollPitchYaw(0.2, 0.3, -0.4), [0.05, -0.02, 0.3])
    arm = _planar(mount=mount, tip_task=tip_task, tip_offset=[0.01, 0.02, -0.03])
    robot = RoverArm(Ackermann(0.2), arm)
    for q in _random_configurations(robot.layout.num_configurations):
        # The same operations without the Jacobians: equal, not merely close.
        np.testing.assert_array_equal(robot.tip_value(q), robot.tip_position_and_jacobian(q)[0])
        autodiff = InitializeAutoDiff(q).ravel()
        value, want = robot.tip_value(autodiff), robot.tip_position_and_jacobian(autodiff)[0]
        np.testing.assert_array_equal(ExtractValue(value), ExtractValue(want))
        np.testing.assert_array_equal(ExtractGradient(value), ExtractGradient(want))
    planar = RoverArm(Ackermann(0.2), PlanarArm(LENGTHS))  # an arm without tip_value: the same call's first result
    q = _random_configurations(planar.layout.num_configurations)[0]
    np.testing.assert_array_equal(planar.tip_value(q), planar.tip_position_and_jacobian(q)[0])
