"""An arm of a model file on the physical rover: welded at the mount, servoed with gravity compensated,
its meshes drawn, what the rover cannot carry refused; the Panda on the differential-drive rover."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from pydrake.geometry import Role
from pydrake.systems.analysis import Simulator

from roverarm_drake.model.rotations import orientation_error
from roverarm_drake.multibody.diagram import make_multibody_diagram
from roverarm_drake.multibody.plant import make_multibody_plant
from roverarm_drake.run.plan import build_robot
from roverarm_drake.run.results import summarize
from roverarm_drake.run.simulation import simulate
from roverarm_drake.run.visualization import start_quiet_meshcat
from roverarm_drake.scenario.schema import load_scenario

from .conftest import SCENARIOS, missing_model_packages
from .test_bad_input import assert_refused, run_main

PANDA = "panda_on_diff_drive_multibody"
#: A two-link arm whose joints turn about horizontal axes (gravity loads them), a held wrist, a visual mesh
#: by a relative path and a collision mesh Drake's proximity engine cannot read (the rover drops it).
ARM_URDF = """<?xml version="1.0"?>
<robot name="test_arm">
  <link name="base">
    <inertial><mass value="0.2"/><inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial>
    <visual><geometry><mesh filename="{mesh}"/></geometry></visual>
    <collision><geometry><mesh filename="base_collision.stl"/></geometry></collision>
  </link>
  <link name="link1">
    <inertial><origin xyz="0.1 0 0"/><mass value="0.5"/>
      <inertia ixx="1e-4" ixy="0" ixz="0" iyy="2e-3" iyz="0" izz="2e-3"/></inertial>
    <visual><origin xyz="0.1 0 0"/><geometry><box size="0.2 0.02 0.02"/></geometry></visual>
  </link>
  <joint name="joint1" type="revolute">
    <parent link="base"/><child link="link1"/><origin xyz="0 0 0.05"/><axis xyz="0 1 0"/>
    <limit lower="-3" upper="3" effort="10" velocity="3"/>
  </joint>
  <link name="link2">
    <inertial><origin xyz="0.1 0 0"/><mass value="0.3"/>
      <inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial>
    <visual><origin xyz="0.1 0 0"/><geometry><box size="0.2 0.02 0.02"/></geometry></visual>
  </link>
  <joint name="joint2" type="revolute">
    <parent link="link1"/><child link="link2"/><origin xyz="0.2 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-3" upper="3" effort="10" velocity="3"/>
  </joint>
  <link name="wrist">
    <inertial><origin xyz="0.02 0 0.01"/><mass value="0.05"/>
      <inertia ixx="1e-5" ixy="0" ixz="0" iyy="1e-5" iyz="0" izz="1e-5"/></inertial>
  </link>
  <joint name="wrist_joint" type="revolute">
    <parent link="link2"/><child link="wrist"/><origin xyz="0.2 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-3" upper="3" effort="10" velocity="3"/>
  </joint>
  <link name="tip"/>
  <joint name="tip_joint" type="fixed"><parent link="wrist"/><child link="tip"/><origin xyz="0.05 0 0"/></joint>
</robot>
"""
#: A tetrahedron, the base's visual mesh.
TETRAHEDRON_OBJ = "v 0 0 0\nv 0.05 0 0\nv 0 0.05 0\nv 0 0 0.05\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n"
SCENARIO = """plant: multibody
robot:
  drive: !DifferentialDrive {{axle_offset: 0.05, track_width: 0.3, wheel_radius: 0.05}}
  arm: !ModelArm
    file: arm.urdf
    base_frame: base
    tip_frame: tip
    joints: [joint1, joint2]
    locked: {{wrist_joint: 0.3}}
    mount: {{xyz: [0.0, 0.0, {mount_z}]}}
    tip_task: position
initial_configuration: [0.0, 0.0, 0.0, -0.5, 1.0]
extra_tasks: []
motion:
  duration: 1.0
  end_effector_target: [0.4, 0.0, 0.2]
  extra_task_target: []
  time_scaling: quintic
weights:
  rover_rates: [1.0e-3, 1.0e-3, 1.0e-3]
  arm_rates: [1.0e-3, 1.0e-3]
  nonholonomic: 1.0
  end_effector: [1.0, 1.0, 1.0]
  extra_tasks: []
feedback_gains: [0.0, 5.0, 5.0, 5.0]
controller: {{sample_period: 0.01}}
simulator_config: {{integration_scheme: runge_kutta3, max_step_size: 0.01, accuracy: 1.0e-6, use_error_control: true}}
simulation_duration: 1.5
log_period: 0.02
multibody:
  chassis_mass: 5.0
  arm_gains: {{p: 50.0, d: 2.0}}
{extra}"""


def write_arm_scenario(folder: Path, *, mount_z: float = 0.1, mesh: str = "tetrahedron.obj", extra: str = "") -> Path:
    (folder / "tetrahedron.obj").write_text(TETRAHEDRON_OBJ)
    (folder / "arm.urdf").write_text(ARM_URDF.format(mesh=mesh))
    path = folder / "scenario.yaml"
    path.write_text(SCENARIO.format(mount_z=mount_z, extra=extra))
    return path


@pytest.fixture(scope="module")
def arm_scenario(tmp_path_factory):
    return load_scenario(write_arm_scenario(tmp_path_factory.mktemp("arm")))


@pytest.fixture(scope="module")
def arm_rover(arm_scenario):
    return make_multibody_plant(arm_scenario)


def test_the_arm_is_welded_at_the_mount_and_measured_as_its_model_has_it(arm_scenario, arm_rover):
    block = arm_rover.diagram
    context = block.CreateDefaultContext()
    block.GetInputPort("command").FixValue(context, np.zeros(4))
    q0 = np.asarray(arm_scenario.initial_configuration)
    np.testing.assert_allclose(block.GetOutputPort("configuration").Eval(context), q0, atol=1e-12)
    # At the default state the chassis stands level at its axle height, so the tip is the model's (1e-12 m).
    robot = build_robot(arm_scenario)
    expected = robot.arm.tip_position_and_jacobian(q0, robot.layout)[0]
    np.testing.assert_allclose(block.GetOutputPort("end_effector_position").Eval(context), expected, atol=1e-12)


def test_the_arm_has_its_visual_mesh_and_no_collision_geometry(arm_rover):
    plant, inspector = arm_rover.plant, arm_rover.scene_graph.model_inspector()
    instance = arm_rover.mounted_arm.instance

    def geometries(role):
        frames = [plant.GetBodyFrameIdIfExists(body) for body in plant.GetBodyIndices(instance)]
        return [g for frame in frames if frame is not None for g in inspector.GetGeometries(frame, role)]

    assert geometries(Role.kProximity) == []
    meshes = [inspector.GetShape(g) for g in geometries(Role.kIllustration) if hasattr(inspector.GetShape(g), "source")]
    assert [Path(mesh.source().path()).name for mesh in meshes] == ["tetrahedron.obj"]
    assert Path(meshes[0].source().path()).is_absolute()  # the relative path, resolved against the file's folder


def test_gravity_is_compensated_at_the_arm_joints(arm_rover):
    plant = arm_rover.plant
    block = arm_rover.diagram
    context = block.CreateDefaultContext()
    block.GetInputPort("command").FixValue(context, np.zeros(4))
    compensation = block.GetSubsystemByName("arm_gravity_forces")
    forces = compensation.get_output_port().Eval(compensation.GetMyContextFromRoot(context))
    plant_context = plant.GetMyContextFromRoot(context)
    gravity = plant.CalcGravityGeneralizedForces(plant_context)
    instance = arm_rover.mounted_arm.instance
    joints = [plant.get_joint_actuator(k).joint() for k in plant.GetJointActuatorIndices(instance)]
    np.testing.assert_allclose(forces, [-gravity[joint.velocity_start()] for joint in joints], atol=1e-12)
    assert abs(forces[0]) > 0.5  # N m: joint 1 holds both links against gravity


def test_with_a_zero_command_the_servo_holds_the_arm_still(arm_scenario, arm_rover):
    block = arm_rover.diagram
    simulator = Simulator(block)
    context = simulator.get_mutable_context()
    block.GetInputPort("command").FixValue(context, np.zeros(4))
    simulator.AdvanceTo(0.5)
    q = block.GetOutputPort("configuration").Eval(context)
    q0 = np.asarray(arm_scenario.initial_configuration)
    np.testing.assert_allclose(q[3:], q0[3:], atol=1e-3)  # rad: gravity compensated, the rover settling on its wheels
    plant = arm_rover.plant
    wrist = plant.GetJointByName("wrist_joint", arm_rover.mounted_arm.instance)
    assert wrist.get_angle(plant.GetMyContextFromRoot(context)) == pytest.approx(0.3, abs=1e-3)  # held (rad)


def test_the_small_arm_reaches_its_target_on_the_rover(arm_scenario):
    result = simulate(arm_scenario, plant="multibody", make_diagram=make_multibody_diagram)
    summary = summarize(result)
    assert summary["completed"]
    assert summary["end_effector_error_1s_after_motion"] is None  # the run ends 0.5 s after the motion
    robot = result.plan.robot
    q = result.signals["configuration"][-1]
    modelled = robot.arm.tip_position_and_jacobian(q, robot.layout)[0]
    np.testing.assert_allclose(modelled, [0.4, 0.0, 0.2], atol=1e-3)  # m: the controller's tip, at the measured q
    # The measured tip also has the chassis's tilt (the arm leans it onto the caster): a rotation about P
    # moves the tip by at most its distance from P times the angle, plus P's sink into the ground (within
    # the plant's penetration allowance, 1 mm).
    measured = result.signals["end_effector_position"][-1]
    tilt = np.abs(result.signals["chassis_tilt"][-1]).sum()
    reach = np.linalg.norm(measured - [q[0], q[1], arm_scenario.drive.wheel_radius])
    assert np.linalg.norm(measured - modelled) <= reach * tilt + 1e-3
    assert tilt > 1e-3  # rad: the tilt is there to see


@pytest.mark.parametrize(
    ("options", "field"),
    [
        ({"mount_z": 0.05}, "robot.arm.mount: the arm's base frame must sit on or above the chassis top"),
        ({"extra": "  arm_height: 0.2\n"}, "multibody.arm_height: an arm of a model file stands at"),
    ],
)
def test_what_the_rover_cannot_carry_is_refused_in_one_line(tmp_path, capsys, options, field):
    path = write_arm_scenario(tmp_path, **options)
    code, _, err = run_main(["simulate", str(path), "--out", str(tmp_path / "out")], capsys)
    assert_refused(code, err, field)
    assert not (tmp_path / "out").exists()


TETRAHEDRON_FACES = [
    ("0 0 0", "0 0.05 0", "0.05 0 0"),
    ("0 0 0", "0.05 0 0", "0 0 0.05"),
    ("0 0 0", "0 0 0.05", "0 0.05 0"),
    ("0.05 0 0", "0 0.05 0", "0 0 0.05"),
]
TETRAHEDRON_STL = (
    "solid t\n"
    + "".join(
        "facet normal 0 0 0\nouter loop\n" + "".join(f"vertex {v}\n" for v in face) + "endloop\nendfacet\n"
        for face in TETRAHEDRON_FACES
    )
    + "endsolid t\n"
)


def test_an_stl_visual_mesh_is_drawn_from_an_in_memory_obj_of_its_triangles(tmp_path):
    (tmp_path / "base.stl").write_text(TETRAHEDRON_STL)
    scenario = load_scenario(write_arm_scenario(tmp_path, mesh="base.stl"))
    meshcat = start_quiet_meshcat()
    built = make_multibody_diagram(scenario, meshcat=meshcat)
    built.diagram.ForcedPublish(built.diagram.CreateDefaultContext())
    assert meshcat.HasPath("/drake/visualizer/test_arm/base")
    plant = built.plant.GetSubsystemByName("plant")  # the MultibodyPlant inside the block
    inspector = built.plant.GetSubsystemByName("scene_graph").model_inspector()
    frame = plant.GetBodyFrameIdOrThrow(plant.GetBodyByName("base").index())
    (geometry,) = inspector.GetGeometries(frame, Role.kIllustration)
    source = inspector.GetShape(geometry).source()
    assert source.is_in_memory() and source.extension() == ".obj"
    obj = source.in_memory().mesh_file.contents().decode()
    vertices = np.array([line.split()[1:] for line in obj.splitlines() if line.startswith("v ")], dtype=float)
    # The STL's 12 corners are the tetrahedron's 4 vertices, exactly (its text has them to 2 digits).
    np.testing.assert_array_equal(np.unique(vertices, axis=0), [[0, 0, 0], [0, 0, 0.05], [0, 0.05, 0], [0.05, 0, 0]])
    assert sum(line.startswith("f ") for line in obj.splitlines()) == 4


@pytest.mark.parametrize(
    ("mesh", "text", "why"),
    [
        ("base.stl", "solid base\nendsolid base\n", "holds no triangles"),
        ("base.ply", "ply\n", "is not one of .obj, .gltf, .glb, .dae, .stl"),
    ],
)
def test_a_visual_mesh_meshcat_cannot_draw_is_refused_in_one_line_naming_it(tmp_path, capsys, mesh, text, why):
    (tmp_path / mesh).write_text(text)
    path = write_arm_scenario(tmp_path, mesh=mesh)
    html = tmp_path / "animation.html"
    args = ["simulate", str(path), "--out", str(tmp_path / "out"), "--html", str(html), "--no-figures"]
    code, _, err = run_main(args, capsys)
    assert_refused(code, err, f"robot.arm.file: the visual mesh {tmp_path / mesh} {why}")
    assert not html.exists()


def drawn_paths(scenario, paths: list[str]) -> list[bool]:
    """Whether Meshcat has each of ``paths`` after the diagram of ``scenario`` with a Meshcat publishes once."""
    meshcat = start_quiet_meshcat()
    built = make_multibody_diagram(scenario, meshcat=meshcat)
    built.diagram.ForcedPublish(built.diagram.CreateDefaultContext())
    return [meshcat.HasPath(path) for path in paths]


def test_meshcat_draws_the_arm_of_a_model_file(arm_scenario):
    links = [f"/drake/visualizer/test_arm/{link}" for link in ("base", "link1", "link2")]
    assert drawn_paths(arm_scenario, [*links, "/drake/visualizer/rover_arm/chassis"]) == [True] * 4


def test_html_records_the_arm_of_a_model_file(tmp_path, capsys):
    path = write_arm_scenario(tmp_path)
    html = tmp_path / "animation.html"
    args = ["simulate", str(path), "--duration", "0.1", "--out", str(tmp_path / "out"), "--html", str(html)]
    code, out, err = run_main([*args, "--no-figures"], capsys)
    assert code == 1, err  # 0.1 s of a 1 s motion: the target is not reached yet
    assert html.read_text().startswith("<!DOCTYPE html>") and f"animation in {html}" in out


needs_panda = pytest.mark.skipif(
    bool(missing_model_packages(SCENARIOS / f"{PANDA}.yaml")),
    reason="needs example-robot-data (pip install '.[robots]')",
)


@pytest.fixture(scope="module")
def panda_run():
    result = simulate(load_scenario(PANDA), name=PANDA, plant="multibody", make_diagram=make_multibody_diagram)
    return result, summarize(result)


@needs_panda
def test_the_panda_on_the_differential_drive_meets_its_targets(panda_run):
    result, summary = panda_run
    assert summary["success"], summary["failure_reason"]
    assert summary["end_effector_error_1s_after_motion"] < 0.002  # m
    assert summary["max_end_effector_tracking_error_during_motion"] < 0.01  # m
    assert summary["multibody"]["max_rear_axle_lateral_slip_ratio"] < 0.01
    assert summary["multibody"]["slip_within_threshold"]
    # The hand ends pointing down as asked: its orientation within 2 mrad on every axis, log(R_d R^T).
    tip = result.signals["end_effector_position"][-1]
    target = np.asarray(load_scenario(PANDA).motion.end_effector_target)
    assert np.max(np.abs(orientation_error(target[3:], tip[3:]))) < 0.002  # rad


@needs_panda
def test_the_panda_is_drawn_with_its_meshes():
    links = [f"/drake/visualizer/panda/{link}" for link in ("panda_link0", "panda_link7", "panda_hand")]
    assert drawn_paths(load_scenario(PANDA), links) == [True] * 3
