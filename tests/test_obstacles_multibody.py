"""Obstacles on the multibody plant: the post as anchored contact geometry of the MultibodyPlant, the robot's
collision primitives on its bodies, the distances and rows from the plant's own SceneGraph equal to the
kinematic path's at the same configuration, obstacle_course_multibody with and without avoidance, refusals."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from pydrake.geometry import Role

from roverarm_drake import load_scenario, make_kinematic_diagram, simulate
from roverarm_drake.multibody.diagram import make_multibody_diagram
from roverarm_drake.run.results import summarize, trajectory_columns

from .conftest import SCENARIOS, missing_model_packages
from .test_bad_input import assert_refused, run_main

NAME = "obstacle_course_multibody"
TARGET = [0.995, 0.298]
#: The robot's collision primitives (the model's: the body box, a capsule a link).
PRIMITIVES = {"body", "link_1", "link_2"}


def _course(enabled: bool = True):
    scenario = load_scenario(NAME)
    return dataclasses.replace(scenario, avoidance=dataclasses.replace(scenario.avoidance, enabled=enabled))


@pytest.fixture(scope="module")
def course():
    return simulate(_course())


@pytest.fixture(scope="module")
def course_without_avoidance():
    return simulate(_course(enabled=False))


def test_the_course_on_the_multibody_plant_reaches_its_target_and_keeps_the_safety_margin(course):
    summary = summarize(course)
    assert course.plant == "multibody"
    assert course.success and summary["success"] and summary["failure_kind"] is None
    np.testing.assert_allclose(course.signals["end_effector_position"][-1], TARGET, atol=1e-3)
    obstacles = summary["obstacles"]
    assert obstacles["avoidance"] is True
    assert obstacles["safety_distance"] == 0.02 and obstacles["influence_distance"] == 0.12
    post = obstacles["per_obstacle"]["post"]
    assert set(post) == {"min_signed_distance", "time", "robot_part", "point"}
    # The smallest signed distance over the run stays above the safety distance, 2 cm.
    assert post["min_signed_distance"] >= 0.02
    assert np.min(course.signals["obstacle_distances"][:, 0]) == pytest.approx(post["min_signed_distance"], abs=0)
    assert post["robot_part"] in {"body", "link_1", "link_2"} and 0 < post["time"] < course.final_time
    assert len(post["point"]) == 2
    assert len(obstacles["max_command_step"]) == course.plan.robot.layout.num_commands
    columns = trajectory_columns(course)
    np.testing.assert_array_equal(columns["distance_post"], course.signals["obstacle_distances"][:, 0])


def test_without_avoidance_the_multibody_course_collides(course_without_avoidance):
    result = course_without_avoidance
    summary = summarize(result)
    assert not result.success and summary["failure_kind"] == "collision"
    assert summary["failure_reason"].startswith("collision: link_2 touches post at (")
    assert summary["obstacles"]["avoidance"] is False
    # The post is contact geometry: link 2 presses into it (a negative signed distance), it does not pass through.
    assert -0.02 < summary["obstacles"]["per_obstacle"]["post"]["min_signed_distance"] < 0


def test_the_post_is_anchored_geometry_of_the_plants_own_scene_graph():
    built = make_multibody_diagram(load_scenario(NAME))
    names = [system.get_name() for system in built.diagram.GetSystems()]
    assert "scene_graph" not in names and "robot_geometry_poses" not in names  # no SceneGraph beside the plant
    inner = built.plant.GetSubsystemByName("plant")
    assert built.scene_graph is built.plant.GetSubsystemByName("scene_graph")
    inspector = built.scene_graph.model_inspector()
    world = inner.GetBodyFrameIdOrThrow(inner.world_body().index())
    post = [gid for gid in inspector.GetGeometries(world) if inspector.GetName(gid).endswith("obstacle_post")]
    roles = {
        role for gid in post for role in (Role.kProximity, Role.kIllustration) if inspector.GetProperties(gid, role)
    }
    assert roles == {Role.kProximity, Role.kIllustration}
    # The distances read the plant block's query port.
    port = built.obstacle_distances.GetInputPort("query")
    assert built.diagram.connection_map()[(built.obstacle_distances, port.get_index())] == (
        built.plant,
        built.plant.GetOutputPort("query_object").get_index(),
    )


def _multibody_rows(scenario, q: np.ndarray):
    """The distance rows of the multibody diagram with the plant's state at ``q``: P at the wheels' radius above
    the ground, level, the arm at ``q``'s angles, at rest."""
    built = make_multibody_diagram(scenario)
    context = built.diagram.CreateDefaultContext()
    inner = built.plant.GetSubsystemByName("plant")
    plant_context = inner.GetMyMutableContextFromRoot(context)
    layout = scenario.geometry.layout
    floating = inner.GetJointByName("chassis_floating")
    radius = floating.get_default_translation()[2]
    floating.SetTranslation(plant_context, [q[layout.x], q[layout.y], radius])
    floating.set_angles(plant_context, [0.0, 0.0, q[layout.heading]])
    for k in range(scenario.geometry.num_links):
        inner.GetJointByName(f"arm_joint_{k + 1}").set_angle(plant_context, q[layout.joint(k + 1)])
    distances = built.obstacle_distances
    own = distances.GetMyContextFromRoot(context)
    return distances.GetOutputPort("distance_rows").Eval(own), distances.GetOutputPort("obstacle_distances").Eval(own)


def _kinematic_rows(scenario, q: np.ndarray):
    kinematic = dataclasses.replace(scenario, plant="kinematic")
    built = make_kinematic_diagram(kinematic)
    context = built.diagram.CreateDefaultContext()
    built.plant.GetMyMutableContextFromRoot(context).SetContinuousState(q)
    distances = built.obstacle_distances
    own = distances.GetMyContextFromRoot(context)
    return distances.GetOutputPort("distance_rows").Eval(own), distances.GetOutputPort("obstacle_distances").Eval(own)


def _diff_drive_course():
    """The post beside diff_drive_multibody's arm at its start: the body's box and the arm plane of its rover."""
    from roverarm_drake.multibody.bases import base_of
    from roverarm_drake.scenario.obstacles_config import AvoidanceConfig, Cylinder, ObstaclePose

    scenario = load_scenario("diff_drive_multibody")
    height = base_of(scenario.geometry, scenario.multibody).config.arm_height
    post = Cylinder(name="post", radius=0.02, length=0.3, pose=ObstaclePose(xyz=[0.40, 0.12, 0.15]))
    avoidance = AvoidanceConfig(body_length=0.2, arm_height=height, influence_distance=0.3)
    return dataclasses.replace(scenario, obstacles=[post], avoidance=avoidance)


@pytest.mark.parametrize("which", ["car", "differential_drive"])
def test_the_multibody_rows_equal_the_kinematic_rows_at_the_same_configuration(which):
    """The plant's SceneGraph holds the model's primitives on its bodies: at a level, resting state the distances
    and rows (the robot model's point Jacobians) equal the kinematic path's to 1e-9 (m, m per unit of q)."""
    if which == "car":
        scenario = load_scenario(NAME)
        q = np.array([0.55, 0.17, 0.0, 0.9, 0.8])  # link 2 about 3 cm from the post, the body 10 cm
    else:
        scenario = _diff_drive_course()
        q = np.asarray(scenario.initial_configuration, float)
    rows, nearest = _multibody_rows(scenario, q)
    expected, expected_nearest = _kinematic_rows(scenario, q)
    # The same pairs (the SceneGraphs may list them in another order), each with its distance and row.
    assert len(expected.pairs) == 3 and sorted(rows.pairs) == sorted(expected.pairs)
    order = [rows.pairs.index(pair) for pair in expected.pairs]
    np.testing.assert_allclose(rows.distances[order], expected.distances, atol=1e-9)
    np.testing.assert_allclose(rows.jacobian[order], expected.jacobian, atol=1e-9)
    np.testing.assert_allclose(nearest, expected_nearest, atol=1e-9)


def test_a_model_arm_with_obstacles_on_the_multibody_plant_is_refused_in_one_line(tmp_path, capsys):
    path = SCENARIOS / "tiago_shelf.yaml"
    if missing_model_packages(path):
        pytest.skip(f"needs {', '.join(missing_model_packages(path))} (pip install '.[robots]')")
    out = tmp_path / "out"
    status, _, err = run_main(
        ["simulate", str(path), "--out", str(out), "--plant", "multibody", "--no-figures"], capsys
    )
    assert_refused(status, err, "obstacles")
    assert "planar arm" in err and not out.exists()


def test_an_avoidance_arm_height_off_the_rovers_arm_plane_is_refused_in_one_line(tmp_path, capsys):
    text = (SCENARIOS / f"{NAME}.yaml").read_text()
    old = "  gain: 1.0 "
    assert old in text
    path = tmp_path / "course.yaml"
    path.write_text(text.replace(old, "  arm_height: 0.08\n" + old))
    out = tmp_path / "out"
    for args in (["simulate", str(path), "--out", str(out), "--no-figures"], ["compare", str(path), "--out", str(out)]):
        status, _, err = run_main(args, capsys)
        assert_refused(status, err, "avoidance.arm_height")
        assert not out.exists()


def test_a_multibody_course_diagram_with_meshcat_draws_the_post():
    from pydrake.systems.analysis import Simulator

    from roverarm_drake.run.visualization import DESIRED_PATH, start_quiet_meshcat

    meshcat = start_quiet_meshcat()
    built = make_multibody_diagram(load_scenario(NAME), meshcat=meshcat)
    Simulator(built.diagram).AdvanceTo(0.02)
    assert built.visualizer is not None and meshcat.HasPath(DESIRED_PATH)
    # The plant's illustration geometry: the post on the world body; the robot's primitives have the proximity
    # role only (the rover's own visuals draw it).
    assert meshcat.HasPath("/drake/visualizer/obstacle_post")
    inspector = built.scene_graph.model_inspector()
    primitives = [gid for gid in inspector.GetAllGeometryIds() if inspector.GetName(gid).split("::")[-1] in PRIMITIVES]
    assert len(primitives) == len(PRIMITIVES)
    assert all(inspector.GetProperties(gid, Role.kProximity) is not None for gid in primitives)
    assert all(inspector.GetProperties(gid, Role.kIllustration) is None for gid in primitives)
