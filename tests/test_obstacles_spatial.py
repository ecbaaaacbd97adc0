"""Obstacles for an arm of a model file: TIAGo's links' collision shapes in a SceneGraph (meshes replaced by
their bounding boxes), the spatial distance rows against central differences, and tiago_shelf run with and
without avoidance."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from pydrake.geometry import Box, Cylinder, Sphere
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import PassThrough

pytest.importorskip("trimesh", reason="needs the robots extra (trimesh)")
pytest.importorskip("collada", reason="needs the robots extra (pycollada)")

from roverarm_drake import load_scenario, simulate
from roverarm_drake.model.collision import collision_primitives, frame_poses
from roverarm_drake.model.file_collision import link_shapes
from roverarm_drake.run.builders import add_obstacle_scene
from roverarm_drake.run.plan import make_control_plan
from roverarm_drake.run.results import summarize

from .conftest import SCENARIOS, missing_model_packages

pytestmark = pytest.mark.skipif(
    bool(missing_model_packages(SCENARIOS / "tiago_shelf.yaml")),
    reason="needs example-robot-data (pip install '.[robots]')",
)

#: TIAGo's hand in the shelf's compartment, its arm 3.7 cm from the top board (the shelf of tiago_shelf).
Q_NEAR = np.array([0.3, 0.02, 0.05, 0.02, 0.9, 0.1, -1.5, 1.8, 0.0, -0.2, 0.3])


@pytest.fixture(scope="module")
def plan():
    return make_control_plan(load_scenario("tiago_shelf"))


class Scene:
    """The SceneGraph of TIAGo's collision shapes and the shelf, ``q`` an exported input."""

    def __init__(self, plan, influence: float = 10.0, self_collision: bool = False) -> None:
        # The builders' own wiring (add_obstacle_scene), of the plan with its influence distance and its own
        # pairs' rows as asked.
        plan = dataclasses.replace(
            plan,
            avoidance=dataclasses.replace(plan.avoidance, influence_distance=influence),
            self_collision_pairs=plan.self_collision_pairs if self_collision else (),
            self_collision_rows=self_collision,
        )
        builder = DiagramBuilder()
        configuration = builder.AddSystem(PassThrough(plan.robot.num_configurations))
        builder.ExportInput(configuration.get_input_port(), "configuration")
        self.scene_graph, self.distances = add_obstacle_scene(builder, plan, configuration.get_output_port())
        self.robot_names = set(builder.GetSubsystemByName("robot_geometry_poses").primitive_names)
        self.diagram = builder.Build()
        self.context = self.diagram.CreateDefaultContext()

    def rows(self, q: np.ndarray):
        self.diagram.get_input_port(0).FixValue(self.context, q)
        return self.distances.GetOutputPort("distance_rows").Eval(self.distances.GetMyContextFromRoot(self.context))

    def scene_graph_distances(self, q: np.ndarray) -> tuple[dict[tuple[str, str], float], dict[str, object]]:
        """SceneGraph's own signed distances by (robot shape, obstacle), and every geometry's shape by name."""
        self.diagram.get_input_port(0).FixValue(self.context, q)
        query = self.scene_graph.get_query_output_port().Eval(self.scene_graph.GetMyContextFromRoot(self.context))
        inspector = query.inspector()
        found, shapes = {}, {}
        for pair in query.ComputeSignedDistancePairwiseClosestPoints(math.inf):
            a, b = inspector.GetName(pair.id_A), inspector.GetName(pair.id_B)
            shapes[a], shapes[b] = inspector.GetShape(pair.id_A), inspector.GetShape(pair.id_B)
            found[(a, b) if a in self.robot_names else (b, a)] = pair.distance
        return found, shapes


@pytest.fixture(scope="module")
def scene(plan) -> Scene:
    return Scene(plan)


@pytest.fixture(scope="module")
def self_scene(plan) -> Scene:
    return Scene(plan, self_collision=True)


def _central_differences(values, q: np.ndarray, step: float) -> np.ndarray:
    columns = []
    for i in range(len(q)):
        e = np.zeros(len(q))
        e[i] = step
        columns.append((values(q + e) - values(q - e)) / (2 * step))
    return np.array(columns).T


def test_tiagos_collision_shapes_are_primitives_with_meshes_as_boxes(plan):
    shapes = link_shapes(plan.robot.arm)
    meshes = [s for s in shapes if s.mesh is not None]
    # tiago_no_hand.urdf: 26 collision elements, 12 of them .stl / .dae meshes, each now a box.
    assert len(shapes) == 26 and len(meshes) == 12
    assert all(isinstance(s.shape, Box) for s in meshes)
    assert all(isinstance(s.shape, Box | Cylinder | Sphere) for s in shapes)
    names = [p.name for p in collision_primitives(plan.robot, plan.collision_geometry)]
    assert len(set(names)) == len(names) and {"arm_4_link", "torso_lift_link_0", "base_link"} <= set(names)


def test_the_bounding_boxes_hold_their_meshes(plan):
    import trimesh

    from roverarm_drake.model.file_collision import _mesh_path

    arm = plan.robot.arm
    from pydrake.multibody.parsing import Parser
    from pydrake.multibody.plant import MultibodyPlant

    from roverarm_drake.model.multibody_arm import _add_packages

    parser = Parser(MultibodyPlant(0.0))
    _add_packages(parser, None)
    for shape in link_shapes(arm):
        if shape.mesh is None:
            continue
        vertices = np.asarray(trimesh.load(str(_mesh_path(shape.mesh, None, parser)), force="mesh").vertices)
        # The file's mesh elements have no origin offset: the box's pose in the link is its pose in the mesh.
        local = np.array([shape.pose_in_link.inverse() @ v for v in vertices])
        half = 0.5 * shape.shape.size()
        assert np.all(np.abs(local) <= half + 1e-9), shape.name


def test_frame_poses_follow_the_arms_kinematics(plan):
    robot = plan.robot
    names = [p.name for p in collision_primitives(robot, plan.collision_geometry)]
    poses = frame_poses(robot, Q_NEAR)
    tool = poses[[*dict.fromkeys(s.link for s in link_shapes(robot.arm))].index("arm_tool_link")]
    np.testing.assert_allclose(tool.translation(), robot.arm.tip_pose(Q_NEAR, robot.layout)[1], atol=1e-12)
    assert "arm_tool_link" in names


def _closed_form_rows_against_scene_graph(scene: Scene, own: bool) -> None:
    """The closed-form pairs (box beside box, sphere beside anything) within 12 cm (the robot's own pairs
    when ``own``, else the robot-board pairs): their rows ``n^T (J_Ca - J_Cb)`` against central differences
    of SceneGraph's distances, to 1e-6."""
    rows = scene.rows(Q_NEAR)
    found, shapes = scene.scene_graph_distances(Q_NEAR)
    found = {p: d for p, d in found.items() if (p[1] in scene.robot_names) == own}
    pairs = sorted(
        p
        for p, d in found.items()
        if d < 0.12
        and (
            (isinstance(shapes[p[0]], Box) and isinstance(shapes[p[1]], Box))
            or Sphere in map(type, (shapes[p[0]], shapes[p[1]]))
        )
    )
    assert len(pairs) >= 3, pairs

    def drake_distances(q):
        found, _ = scene.scene_graph_distances(q)
        return np.array([found[p] for p in pairs])

    numeric = _central_differences(drake_distances, Q_NEAR, 1e-6)
    analytic = np.array([rows.jacobian[rows.pairs.index(p)] for p in pairs])
    assert np.abs(analytic).max() > 0.1
    np.testing.assert_allclose(analytic, numeric, atol=1e-6)


def test_spatial_distance_rows_match_central_differences_of_scene_graph_distances(scene):
    _closed_form_rows_against_scene_graph(scene, own=False)


def test_self_collision_rows_match_central_differences_of_scene_graph_distances(self_scene):
    """The robot's own pairs (non-adjacent links): ``n^T (J_Ca - J_Cb)``, both witness points moving."""
    _closed_form_rows_against_scene_graph(self_scene, own=True)


def test_self_collision_pairs_are_non_adjacent_links_that_move_apart(plan):
    names = [p.name for p in collision_primitives(plan.robot, plan.collision_geometry)]
    pairs = {(names[a], names[b]) for a, b in plan.self_collision_pairs}
    assert len(pairs) == 217
    assert ("head_1_link", "arm_4_link") in pairs and ("arm_1_link", "arm_4_link") in pairs
    # Adjacent links (a joint between them), links that no controlled joint moves apart, and pairs within the
    # safety distance at the start (a box beside the next link's but one) are left out.
    assert not pairs & {("arm_3_link", "arm_4_link"), ("base_link", "torso_fixed_link_0"), ("arm_5_link", "arm_6_link")}
    assert ("base_link", "arm_1_link") in pairs


def test_spatial_distance_rows_match_central_differences_of_the_rows_distances(scene):
    """Every pair, the GJK ones (a cylinder beside a box) too, against their own refined distances, to 1e-6."""
    rows = scene.rows(Q_NEAR)
    selected = [k for k, d in enumerate(rows.distances) if d < 0.3]
    assert len(selected) >= 5
    numeric = _central_differences(lambda q: scene.rows(q).distances[selected], Q_NEAR, 1e-6)
    np.testing.assert_allclose(rows.jacobian[selected], numeric, atol=1e-6)


def _shelf(enabled: bool):
    scenario = load_scenario("tiago_shelf")
    return dataclasses.replace(scenario, avoidance=dataclasses.replace(scenario.avoidance, enabled=enabled))


@pytest.fixture(scope="module")
def shelf():
    return simulate(_shelf(True))


@pytest.fixture(scope="module")
def shelf_without_avoidance():
    return simulate(_shelf(False))


BOARDS = ("shelf_bottom", "shelf_top", "shelf_left", "shelf_right", "shelf_back")


def test_tiago_shelf_reaches_into_the_shelf_and_keeps_the_safety_margin(shelf):
    summary = summarize(shelf)
    assert shelf.success and summary["failure_kind"] is None, summary["failure_reason"]
    np.testing.assert_allclose(shelf.signals["end_effector_position"][-1], [1.0, 0.0, 0.70], atol=1e-3)
    per_obstacle = summary["obstacles"]["per_obstacle"]
    assert set(per_obstacle) == set(BOARDS)
    # The smallest signed distance over the run, to every board, stays at least the safety distance, 2 cm.
    for name in BOARDS:
        assert per_obstacle[name]["min_signed_distance"] >= 0.02, (name, per_obstacle[name])
        assert 0 <= per_obstacle[name]["time"] <= shelf.final_time
    # The robot's own pairs are watched (avoidance.self_collision: watch): no row, the smallest distance reported.
    own = summary["obstacles"]["self_collision"]
    assert own["pairs"] == 217 and 0 < own["min_signed_distance"] < 0.1 and len(own["robot_parts"]) == 2
    assert np.min(shelf.signals["self_collision_distance"][:, 0]) == own["min_signed_distance"]


def test_without_avoidance_tiago_collides_with_the_shelf(shelf_without_avoidance):
    result = shelf_without_avoidance
    summary = summarize(result)
    assert not result.success and summary["failure_kind"] == "collision"
    assert summary["failure_reason"].startswith("collision: ")
    assert min(summary["obstacles"]["per_obstacle"][b]["min_signed_distance"] for b in BOARDS) < 0
    np.testing.assert_allclose(result.signals["end_effector_position"][-1], [1.0, 0.0, 0.70], atol=1e-3)


SHELF_TEXT = (SCENARIOS / "tiago_shelf.yaml").read_text()


@pytest.mark.parametrize(
    ("old", "new", "field"),
    [
        ("  gain: 2.0\n", "  gain: 2.0\n  self_collision: maybe\n", "avoidance.self_collision"),
        ("tiago_no_hand.urdf", "tiago_no_hand.sdf", "obstacles"),
    ],
    ids=["unknown-self-collision", "sdf-arm"],
)
def test_bad_input_of_a_file_robot_with_obstacles_is_refused_in_one_line(old, new, field, tmp_path, capsys):
    from .test_bad_input import assert_refused, run_main

    assert old in SHELF_TEXT
    path = tmp_path / "shelf.yaml"
    path.write_text(SHELF_TEXT.replace(old, new))
    status, _, err = run_main(["simulate", str(path), "--out", str(tmp_path / "out"), "--no-figures"], capsys)
    assert_refused(status, err, field)
    assert not (tmp_path / "out").exists()
