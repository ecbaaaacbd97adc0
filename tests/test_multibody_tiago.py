"""TIAGo's own base as the multibody plant (``multibody.own_base``): the whole model of the file floating on
its own wheels and casters, contact spheres in place of their collision shapes, the wheels' radius and track
read from the file, and the reach of tiago_reach_multibody.yaml to its targets without slipping."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from pydrake.geometry import Role, Sphere
from pydrake.systems.analysis import Simulator

from roverarm_drake.model.rotations import orientation_error
from roverarm_drake.multibody.diagram import make_multibody_diagram
from roverarm_drake.multibody.plant import make_multibody_plant
from roverarm_drake.run.plan import build_robot
from roverarm_drake.run.results import summarize
from roverarm_drake.run.visualization import start_quiet_meshcat
from roverarm_drake.scenario.schema import load_scenario

from .conftest import SCENARIOS, missing_model_packages
from .test_bad_input import assert_refused, run_main

TIAGO = "tiago_reach_multibody"
TEXT = (SCENARIOS / f"{TIAGO}.yaml").read_text()
WHEELS = ("wheel_left_link", "wheel_right_link")
CASTERS = tuple(f"caster_{end}_{side}_2_link" for end in ("front", "back") for side in ("left", "right"))

pytestmark = pytest.mark.skipif(
    bool(missing_model_packages(SCENARIOS / f"{TIAGO}.yaml")),
    reason="needs example-robot-data (pip install '.[robots]')",
)


@pytest.fixture(scope="module")
def tiago():
    return load_scenario(TIAGO)


@pytest.fixture(scope="module")
def rover(tiago):
    return make_multibody_plant(tiago)


@pytest.fixture(scope="module")
def tiago_run(simulate_scenario):
    result = simulate_scenario(TIAGO)  # on the plant it names, multibody; shared with the session's other tests
    assert result.plant == "multibody"
    return result, summarize(result)


def test_contact_spheres_replace_the_wheels_and_casters_collision_shapes_and_nothing_else_collides(rover):
    plant, inspector = rover.plant, rover.scene_graph.model_inspector()
    instance = rover.mounted_arm.instance
    contact = {}
    for body in plant.GetBodyIndices(instance):
        frame = plant.GetBodyFrameIdIfExists(body)
        for geometry in inspector.GetGeometries(frame, Role.kProximity):
            contact.setdefault(plant.get_body(body).name(), []).append(geometry)
    assert sorted(contact) == sorted((*WHEELS, *CASTERS))
    for link, geometries in contact.items():
        (geometry,) = geometries
        shape = inspector.GetShape(geometry)
        friction = inspector.GetProximityProperties(geometry).GetProperty("material", "coulomb_friction")
        assert isinstance(shape, Sphere)
        # The file's wheel cylinders (radius 0.0985 m) and caster spheres (0.025 m), at their centres.
        assert shape.radius() == pytest.approx(0.0985 if link in WHEELS else 0.025, abs=1e-12)
        assert np.linalg.norm(inspector.GetPoseInFrame(geometry).translation()) < 1e-12
        assert friction.static_friction() == (1.0 if link in WHEELS else 0.001)


def test_the_servos_are_the_rovers_and_none_of_the_files_transmissions(rover):
    plant, instance = rover.plant, rover.mounted_arm.instance
    gains = {}
    for index in plant.GetJointActuatorIndices(instance):
        actuator = plant.get_joint_actuator(index)
        gains[actuator.joint().name()] = (actuator.get_controller_gains().p, actuator.get_controller_gains().d)
    arm = [f"arm_{k}_joint" for k in range(1, 8)]
    assert sorted(gains) == sorted(["torso_lift_joint", *arm, "head_1_joint", "head_2_joint", *WHEELS_JOINTS])
    assert {gains[name] for name in WHEELS_JOINTS} == {(0.0, 20.0)}  # speed loops
    assert {gains[name] for name in gains if name not in WHEELS_JOINTS} == {(1000.0, 50.0)}
    assert rover.mounted_arm.held == {"head_1_joint": 0.0, "head_2_joint": 0.0}


WHEELS_JOINTS = ("wheel_left_joint", "wheel_right_joint")


def test_the_start_is_the_models_and_a_zero_command_holds_tiago_still(tiago, rover):
    diagram = rover.diagram
    context = diagram.CreateDefaultContext()
    diagram.GetInputPort("command").FixValue(context, np.zeros(tiago.geometry.layout.num_commands))
    q0 = np.asarray(tiago.initial_configuration)
    modelled = build_robot(tiago).arm.tip_position_and_jacobian(q0, tiago.geometry.layout)[0]
    start = diagram.GetOutputPort("end_effector_position").Eval(context).copy()
    np.testing.assert_allclose(start, modelled, atol=1e-12)
    np.testing.assert_allclose(diagram.GetOutputPort("configuration").Eval(context), q0, atol=1e-12)
    Simulator(diagram, context).AdvanceTo(0.5)
    # Settled on its six contacts, gravity compensated: the tool point within 1 mm and 1 mrad of its start.
    held = diagram.GetOutputPort("end_effector_position").Eval(context)
    assert np.max(np.abs(held[:3] - start[:3])) < 1e-3  # m
    assert np.max(np.abs(orientation_error(start[3:], held[3:]))) < 1e-3  # rad


def test_tiago_on_its_own_base_reaches_its_target_without_slipping(tiago, tiago_run):
    result, summary = tiago_run
    assert summary["success"], summary["failure_reason"]
    # Measured: 0.80 mm, 6.98 mm, slip ratio 0.070 %, lateral speed 0.23 mm/s.
    assert summary["end_effector_error_1s_after_motion"] < 0.002  # m
    assert summary["max_end_effector_tracking_error_during_motion"] < 0.01  # m
    assert summary["multibody"]["max_rear_axle_lateral_slip_ratio"] < 0.002
    assert summary["multibody"]["max_abs_rear_axle_lateral_speed_after_settling"] < 1e-3  # m/s
    tip = result.signals["end_effector_position"][-1]
    target = np.asarray(tiago.motion.end_effector_target)
    assert np.max(np.abs(tip[:3] - target[:3])) < 0.002  # m, each axis
    assert np.max(np.abs(orientation_error(target[3:], tip[3:]))) < 0.002  # rad, each axis


def test_the_wheels_turn_at_the_differential_drives_set_points(tiago, tiago_run):
    result, _ = tiago_run
    command = result.signals["command"]
    drive = tiago.drive
    wanted = np.array([drive.wheel_speeds(v, omega) for v, omega in command[:, :2]])
    measured = result.signals["wheel_speeds"]
    peak = np.max(np.abs(wanted))
    assert peak > 5.0  # rad/s: the base drives (about 0.6 m/s)
    # Measured: within 1.4 % of the peak after the first 0.1 s (the speed loops' lag on the held command).
    late = result.times > 0.1
    assert np.max(np.abs(measured[late] - wanted[late])) < 0.05 * peak


def _refused(tmp_path: Path, capsys, old: str, new: str, field: str) -> None:
    assert old in TEXT
    path = tmp_path / "tiago.yaml"
    path.write_text(TEXT.replace(old, new))
    code, _, err = run_main(["simulate", str(path), "--out", str(tmp_path / "out")], capsys)
    assert_refused(code, err, field)
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize(
    ("old", "new", "field"),
    [
        ("track_width: 0.4044", "track_width: 0.5", "robot.drive.track_width: the model's wheels"),
        ("wheel_radius: 0.0985", "wheel_radius: 0.1", "robot.drive.wheel_radius: the model's wheel centres stand"),
        ("[wheel_left_joint, wheel_right_joint]", "[wheel_right_joint, wheel_left_joint]", "wheels: left first"),
        ("[wheel_left_joint, wheel_right_joint]", "[wheel_left_joint, head_1_joint]", "'head_1_joint' spins about"),
        ("[wheel_left_joint, wheel_right_joint]", "[wheel_left_joint, arm_1_joint]", "'arm_1_joint' is controlled"),
        ("casters: [caster_front_left_2_link", "casters: [base_link", "multibody.own_base: the collision geometry of"),
        ("caster_friction: 0.001", "caster_friction: 0.001\n  caster_radius: 0.02", "multibody.caster_radius"),
        ("wheels: [wheel_left_joint, wheel_right_joint]", "wheels: [wheel_left_joint]", "multibody.own_base.wheels"),
    ],
    ids=["track", "radius", "swapped", "not_a_wheel", "controlled", "mesh_caster", "generated_key", "one_wheel"],
)
def test_what_the_own_base_cannot_be_is_refused_in_one_line(tmp_path, capsys, old, new, field):
    _refused(tmp_path, capsys, old, new, field)


def test_the_own_base_of_a_planar_arm_is_refused_in_one_line(tmp_path, capsys):
    text = (SCENARIOS / "diff_drive_multibody.yaml").read_text()
    section = "\nmultibody:"
    assert text.count(section) == 1
    path = tmp_path / "planar.yaml"
    path.write_text(text.replace(section, f"{section}\n  own_base: {{wheels: [left, right], casters: [caster]}}\n#"))
    code, _, err = run_main(["simulate", str(path), "--out", str(tmp_path / "out")], capsys)
    assert_refused(code, err, "multibody.own_base: the base comes from robot.arm's model file")


def test_meshcat_draws_every_link_of_tiago_from_its_stl_visuals(tiago):
    meshcat = start_quiet_meshcat()
    built = make_multibody_diagram(tiago, meshcat=meshcat)
    built.diagram.ForcedPublish(built.diagram.CreateDefaultContext())
    plant, inspector = built.plant.GetSubsystemByName("plant"), built.plant.GetSubsystemByName("scene_graph")
    inspector = inspector.model_inspector()
    drawn = []
    for body in plant.GetBodyIndices(plant.GetModelInstanceByName("tiago")):
        frame = plant.GetBodyFrameIdIfExists(body)
        for geometry in [] if frame is None else inspector.GetGeometries(frame, Role.kIllustration):
            source = getattr(inspector.GetShape(geometry), "source", lambda: None)()
            if source is not None:  # a mesh: every one is TIAGo's .stl, now an in-memory .obj
                assert source.is_in_memory() and source.extension() == ".obj"
                assert source.in_memory().mesh_file.filename_hint().endswith(".stl")
                drawn.append(plant.get_body(body).name())
    for link in ("base_link", "torso_lift_link", "arm_1_link", "arm_6_link", *WHEELS):
        assert link in drawn and meshcat.HasPath(f"/drake/visualizer/tiago/{link}")
