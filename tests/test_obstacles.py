"""Obstacles: the robot's collision primitives in a SceneGraph, the distance rows and their Jacobians, the
scenario's obstacles and avoidance settings, and the obstacle course run with and without avoidance."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from pydrake.geometry import Box, Capsule, Cylinder, SceneGraph, Sphere
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.framework import DiagramBuilder

from roverarm_drake.model.collision import (
    CollisionGeometry,
    Obstacle,
    closest_point,
    collision_primitives,
    nearest_pair_at,
    point_jacobian,
    refined_witness_points,
)
from roverarm_drake.model.kinematics import RoverArmGeometry, arm_points
from roverarm_drake.systems.obstacle_distances import ObstacleDistances
from roverarm_drake.systems.robot_geometry_poses import RobotGeometryPoses

from .conftest import SCENARIOS

ROBOT = RoverArmGeometry(0.2, (0.1, 0.1))
#: A post and a crate (a turned box) near the paper's start, and a ball in the arm's plane.
OBSTACLES = (
    Obstacle("post", Cylinder(0.03, 0.3), RigidTransform([0.45, 0.28, 0.15])),
    Obstacle("crate", Box(0.1, 0.06, 0.2), RigidTransform(RotationMatrix.MakeZRotation(0.4), [0.2, 0.3, 0.1])),
    Obstacle("ball", Sphere(0.02), RigidTransform([0.36, 0.02, 0.09])),
)
Q = np.array([0.30, 0.15, 0.3, -1.0, 2.0])
#: Pairs whose SceneGraph distance has a closed form in Drake (box-box, sphere-anything): their distances
#: are smooth to rounding. The others (a capsule or a cylinder beside a box, a capsule beside a cylinder)
#: come from GJK, accurate to about 1e-6 m with a rough gradient.
CLOSED_FORM = {("body", "crate"), ("body", "ball"), ("link_1", "ball"), ("link_2", "ball")}


class Scene:
    """The SceneGraph of the robot and ``OBSTACLES`` with ``q`` an exported input, and its distances system."""

    def __init__(self, influence: float = 10.0) -> None:
        builder = DiagramBuilder()
        self.scene_graph = builder.AddSystem(SceneGraph())
        poses = builder.AddSystem(RobotGeometryPoses(ROBOT, CollisionGeometry(), self.scene_graph, OBSTACLES))
        self.distances = builder.AddSystem(
            ObstacleDistances(
                ROBOT,
                poses.robot_geometry_ids,
                poses.primitive_frames,
                poses.primitive_names,
                [p.shape for p in collision_primitives(ROBOT, CollisionGeometry())],
                poses.obstacle_geometry_ids,
                OBSTACLES,
                influence,
            )
        )
        builder.Connect(poses.GetOutputPort("geometry_pose"), self.scene_graph.get_source_pose_port(poses.source_id))
        builder.Connect(self.scene_graph.get_query_output_port(), self.distances.GetInputPort("query"))
        builder.ExportInput(poses.GetInputPort("configuration"), "configuration")
        builder.ConnectInput("configuration", self.distances.GetInputPort("configuration"))
        self.diagram = builder.Build()
        self.context = self.diagram.CreateDefaultContext()

    def rows(self, q: np.ndarray):
        self.diagram.get_input_port(0).FixValue(self.context, q)
        return self.distances.GetOutputPort("distance_rows").Eval(self.distances.GetMyContextFromRoot(self.context))

    def scene_graph_distances(self, q: np.ndarray) -> dict[tuple[str, str], float]:
        """SceneGraph's own signed distances, by (primitive, obstacle)."""
        self.diagram.get_input_port(0).FixValue(self.context, q)
        query = self.scene_graph.get_query_output_port().Eval(self.scene_graph.GetMyContextFromRoot(self.context))
        inspector = query.inspector()
        robot = {"body", "link_1", "link_2"}
        found = {}
        for pair in query.ComputeSignedDistancePairwiseClosestPoints(math.inf):
            a, b = inspector.GetName(pair.id_A), inspector.GetName(pair.id_B)
            found[(a, b) if a in robot else (b, a)] = pair.distance
        return found

    def obstacle_distances(self, q: np.ndarray) -> np.ndarray:
        self.diagram.get_input_port(0).FixValue(self.context, q)
        port = self.distances.GetOutputPort("obstacle_distances")
        return port.Eval(self.distances.GetMyContextFromRoot(self.context)).reshape(-1, 4)


@pytest.fixture(scope="module")
def scene() -> Scene:
    return Scene()


def test_every_pair_has_a_row_and_no_self_pairs(scene):
    rows = scene.rows(Q)
    assert sorted(rows.pairs) == sorted((p, o.name) for p in ("body", "link_1", "link_2") for o in OBSTACLES)
    assert rows.jacobian.shape == (9, 5)
    # The rows' distances are SceneGraph's (to its GJK accuracy, 1e-5 m here, exactly for the closed forms).
    drake = scene.scene_graph_distances(Q)
    for pair, distance in zip(rows.pairs, rows.distances, strict=True):
        assert distance == pytest.approx(drake[pair], abs=1e-12 if pair in CLOSED_FORM else 1e-5), pair


def _central_differences(values, q: np.ndarray, step: float) -> np.ndarray:
    columns = []
    for i in range(len(q)):
        e = np.zeros(len(q))
        e[i] = step
        columns.append((values(q + e) - values(q - e)) / (2 * step))
    return np.array(columns).T


def test_distance_jacobians_match_central_differences_of_scene_graph_distances(scene):
    """The closed-form pairs' rows against central differences of SceneGraph's distances, to 1e-6."""
    rows = scene.rows(Q)
    pairs = sorted(CLOSED_FORM)

    def drake_distances(q):
        found = scene.scene_graph_distances(q)
        return np.array([found[p] for p in pairs])

    numeric = _central_differences(drake_distances, Q, 1e-6)
    analytic = np.array([rows.jacobian[rows.pairs.index(p)] for p in pairs])
    np.testing.assert_allclose(analytic, numeric, atol=1e-6)


def test_distance_jacobians_match_central_differences_of_the_rows_distances(scene):
    """Every pair, the GJK pairs too: the rows against central differences of their own distances (the witness
    points refined from SceneGraph's), to 1e-6."""
    rows = scene.rows(Q)
    numeric = _central_differences(lambda q: scene.rows(q).distances, Q, 1e-6)
    np.testing.assert_allclose(rows.jacobian, numeric, atol=1e-6)


def test_the_rows_change_smoothly_and_only_inside_the_influence_distance():
    near = Scene(influence=0.1)
    rows = near.rows(Q)
    everything = Scene().rows(Q)
    inside = [p for p, d in zip(everything.pairs, everything.distances, strict=True) if d < 0.1]
    assert list(rows.pairs) == inside and 0 < len(inside) < 9


def test_obstacle_distances_are_the_smallest_per_obstacle_with_its_primitive_and_point(scene):
    rows = scene.rows(Q)
    table = scene.obstacle_distances(Q)
    names = ["body", "link_1", "link_2"]
    for k, obstacle in enumerate(OBSTACLES):
        candidates = {p: d for (p, o), d in zip(rows.pairs, rows.distances, strict=True) if o == obstacle.name}
        nearest = min(candidates, key=candidates.get)
        assert table[k, 0] == pytest.approx(candidates[nearest], abs=1e-15)
        assert names[int(table[k, 1])] == nearest
    # The post's witness point on link_2: within the link radius (1 cm) of the link's axis, to 1e-9 m.
    points = arm_points(Q, ROBOT)
    start, end = points[1], points[2]
    along = np.clip(np.dot(table[0, 2:] - start, end - start) / np.dot(end - start, end - start), 0, 1)
    assert names[int(table[0, 1])] == "link_2"
    assert np.linalg.norm(table[0, 2:] - (start + along * (end - start))) == pytest.approx(0.01, abs=1e-9)


def test_point_jacobian_against_central_differences_of_the_frame_poses():
    """A point fixed in link 2's frame, moved by q: its x, y against ``point_jacobian`` to 1e-8."""
    from roverarm_drake.model.collision import frame_poses

    offset = np.array([0.03, 0.004, 0.09])

    def point(q):
        return (frame_poses(ROBOT, q)[2] @ offset)[:2]

    numeric = _central_differences(point, Q, 1e-6)
    np.testing.assert_allclose(point_jacobian(ROBOT, Q, 2, point(Q)), numeric, atol=1e-8)


@pytest.mark.parametrize(
    "shape",
    [Sphere(0.05), Box(0.1, 0.2, 0.3), Capsule(0.03, 0.2), Cylinder(0.04, 0.2)],
    ids=["sphere", "box", "capsule", "cylinder"],
)
def test_closest_point_is_on_the_surface_and_nearest(shape):
    pose = RigidTransform(RotationMatrix.MakeXRotation(0.3) @ RotationMatrix.MakeZRotation(0.7), [0.1, -0.2, 0.3])
    rng = np.random.default_rng(3)
    for point in pose.multiply(rng.normal(size=(3, 20)) * 0.3).T:
        nearest = closest_point(shape, pose, point)
        # Every nearby point of the solid is no nearer (the nearest point's optimality, sampled).
        for probe in rng.normal(size=(10, 3)) * 1e-3:
            candidate = closest_point(shape, pose, nearest + probe)
            assert np.linalg.norm(point - candidate) >= np.linalg.norm(point - nearest) - 1e-12
        # A point inside is its own nearest point.
        np.testing.assert_array_equal(closest_point(shape, pose, pose.translation()), pose.translation())


def test_refined_witness_points_of_two_balls_are_exact():
    a, b = Sphere(0.1), Sphere(0.2)
    pose_a, pose_b = RigidTransform([0.0, 0.0, 0.0]), RigidTransform([1.0, 1.0, 0.0])
    on_a, on_b = refined_witness_points(a, pose_a, b, pose_b, np.array([0.8, 0.9, 0.1]))
    direction = np.array([1.0, 1.0, 0.0]) / math.sqrt(2)
    np.testing.assert_allclose(on_a, 0.1 * direction, atol=1e-12)
    np.testing.assert_allclose(on_b, [1.0, 1.0, 0.0] - 0.2 * direction, atol=1e-12)


def test_nearest_pair_at_a_start_inside_an_obstacle():
    inside = Q.copy()
    inside[:2] = [0.45, 0.28]  # P in the post
    distance, primitive, obstacle = nearest_pair_at(ROBOT, CollisionGeometry(), OBSTACLES, inside)
    assert distance < 0 and obstacle == "post" and primitive in {"body", "link_1"}
    clear, *_ = nearest_pair_at(ROBOT, CollisionGeometry(), OBSTACLES, Q)
    assert clear == pytest.approx(Scene().rows(Q).distances.min(), abs=1e-5)


def test_collision_geometry_sizes():
    geometry = CollisionGeometry()
    assert geometry.length_of_body(ROBOT) == pytest.approx(0.2, abs=0)
    assert dataclasses.replace(geometry, body_length=0.3).length_of_body(ROBOT) == pytest.approx(0.3, abs=0)


# The distance rows in the damped least squares.

from roverarm_drake.control.avoidance import (  # noqa: E402
    AvoidanceSettings,
    DistanceRows,
    one_sided_least_squares,
    solve_with_distance_rows,
)
from roverarm_drake.control.law import ConfigurationControlLaw, ControlWeights  # noqa: E402
from roverarm_drake.model.tasks import ElbowAngle, RoverHeading  # noqa: E402

SETTINGS = AvoidanceSettings(safety_distance=0.02, influence_distance=0.1, max_weight=1e3, gain=1.0)


def test_weight_schedule_rises_smoothly_from_zero_at_the_influence_distance():
    d = np.linspace(0.0, 0.15, 3001)
    w = SETTINGS.weight(d)
    assert np.all(w[d >= 0.1] == 0) and np.all(w[d <= 0.02] == 1e3)
    assert np.all(np.diff(w) <= 0)  # falls as the distance grows
    # Zero slope at the influence distance: h inside it the weight is 3 w_max (h / (d_i - d_s))^2, to 1e-3.
    h = 1e-4
    assert SETTINGS.weight(0.1 - h) == pytest.approx(1e3 * 3 * (h / 0.08) ** 2, rel=1e-3)
    assert SETTINGS.weight(0.06) == pytest.approx(500.0, abs=1e-9)  # the ramp's middle: half the weight


def test_influence_distance_must_exceed_the_safety_distance():
    with pytest.raises(ValueError, match=r"avoidance\.influence_distance"):
        AvoidanceSettings(safety_distance=0.05, influence_distance=0.05)


def _paper_law():
    law = ConfigurationControlLaw(ROBOT, [RoverHeading(), ElbowAngle(joint=2)])
    weights = ControlWeights(np.full(5, 1e-4), np.ones(5), np.array([0.0, 1.0, 1.0, 1.0, 1.0]))
    desired = law.task_vector(Q) + np.array([0.05, 0.0, 0.0, 0.0])
    return law, weights, desired, np.array([0.1, 0.0, 0.0, 0.0])


def test_a_row_the_free_motion_keeps_safe_changes_nothing():
    law, weights, desired, rate = _paper_law()
    free = law.solve(Q, desired, rate, weights)
    system = law.active_system(Q, desired, rate, weights)
    row = np.array([[-1.0, 0.0, 0.0, 0.0, 0.0]])  # d grows as x falls: the free motion (x ahead) approaches
    receding = DistanceRows(np.array([0.05]), -row, (("link_2", "post"),))
    unchanged = solve_with_distance_rows(system, weights.velocity, free, receding, SETTINGS)
    np.testing.assert_allclose(unchanged.configuration_rate, free.configuration_rate, atol=1e-12)
    # Outside the influence distance the free solution itself is returned.
    far = DistanceRows(np.array([0.2]), row, (("link_2", "post"),))
    assert solve_with_distance_rows(system, weights.velocity, free, far, SETTINGS) is free


def test_a_row_approached_too_fast_is_slowed_to_its_rate_near_the_safety_distance():
    law, weights, desired, rate = _paper_law()
    free = law.solve(Q, desired, rate, weights)
    system = law.active_system(Q, desired, rate, weights)
    row = np.array([[-1.0, 0.0, 0.0, 0.0, 0.0]])
    assert (row @ free.configuration_rate)[0] < -0.01  # the free motion approaches at more than 1 cm/s
    for distance in (0.03, 0.021):
        rows = DistanceRows(np.array([distance]), row, (("link_2", "post"),))
        solved = solve_with_distance_rows(system, weights.velocity, free, rows, SETTINGS)
        approach = (row @ solved.configuration_rate)[0]
        allowed = -SETTINGS.gain * (distance - 0.02)
        # The row's weight (1e3) against the task weights (1) holds the approach to within 1 % of the task's pull.
        assert allowed - 1e-3 * abs((row @ free.configuration_rate)[0]) * 10 <= approach
        assert approach > (row @ free.configuration_rate)[0]


def _one_sided_cost(x, hessian, offset, rows, weights, targets):
    short = np.maximum(targets - rows @ x, 0.0)
    return 0.5 * x @ hessian @ x - offset @ x + 0.5 * np.sum(weights * short**2)


def test_the_one_sided_solve_is_the_minimizer():
    """On random problems the rates zero the gradient of the one-sided cost (to 1e-9 of its terms' scale) and
    no nearby point costs less."""
    rng = np.random.default_rng(3)
    for _ in range(200):
        n, m = rng.integers(2, 8), rng.integers(1, 12)
        root = rng.normal(size=(n, n))
        hessian = root @ root.T + 1e-3 * np.eye(n)
        offset, rows = rng.normal(size=n), rng.normal(size=(m, n))
        weights = rng.uniform(0.0, 1e3, size=m) * (rng.uniform(size=m) > 0.2)
        problem = (hessian, offset, rows, weights, rng.normal(size=m))
        x = one_sided_least_squares(*problem, np.linalg.solve(hessian, offset))
        gradient = hessian @ x - offset - rows.T @ (weights * np.maximum(problem[4] - rows @ x, 0.0))
        scale = np.abs(hessian @ x).max() + np.abs(offset).max() + np.abs(rows.T * weights).sum(axis=1).max()
        assert np.abs(gradient).max() <= 1e-9 * scale
        least = _one_sided_cost(x, *problem)
        for step in rng.normal(size=(20, n)) * 1e-4:
            assert _one_sided_cost(x + step, *problem) >= least - 1e-12 * abs(least)


def test_a_row_the_solve_leaves_does_not_pull_towards_its_obstacle():
    """Two pairs the free motion approaches (x ahead): the first faster than its slowest approach allows, the
    second inside the safety distance, which asks for x to fall. The second's push leaves the first pair,
    whose row then costs nothing: it does not hold its pair at its slowest approach (which would pull x
    ahead against the second) and the second gets its rate to within 1 % of the task's pull."""
    law, weights, desired, rate = _paper_law()
    free = law.solve(Q, desired, rate, weights)
    system = law.active_system(Q, desired, rate, weights)
    row = np.array([-1.0, 0.0, 0.0, 0.0, 0.0])  # d grows as x falls
    rows = DistanceRows(np.array([0.05, 0.015]), np.array([row, row]), (("body", "a"), ("link_2", "b")))
    approaches = rows.jacobian @ free.configuration_rate
    allowed = -SETTINGS.gain * (rows.distances - 0.02)  # -0.03 m/s and +0.005 m/s
    assert approaches[0] < allowed[0] and approaches[1] < allowed[1]
    solved = rows.jacobian @ solve_with_distance_rows(system, weights.velocity, free, rows, SETTINGS).configuration_rate
    assert solved[0] > allowed[0]  # the first pair is left: its row is inactive
    assert solved[1] >= allowed[1] - 1e-2 * abs(approaches[1] - allowed[1])


def test_the_solve_is_continuous_as_a_row_enters():
    """The row's weight is 0 at the influence distance: just inside it, the rates differ from the free ones
    by the square of the depth (the schedule's zero slope)."""
    law, weights, desired, rate = _paper_law()
    free = law.solve(Q, desired, rate, weights)
    system = law.active_system(Q, desired, rate, weights)
    row = np.array([[-1.0, 0.0, 0.0, 0.0, 0.0]])
    changes = []
    for depth in (1e-5, 1e-6):
        rows = DistanceRows(np.array([0.1 - depth]), row, (("link_2", "post"),))
        solved = solve_with_distance_rows(system, weights.velocity, free, rows, SETTINGS)
        changes.append(np.abs(solved.configuration_rate - free.configuration_rate).max())
    assert changes[0] > 0
    assert changes[1] == pytest.approx(changes[0] / 100, rel=0.05)


# The obstacle course, with and without avoidance.

from roverarm_drake import load_scenario, simulate  # noqa: E402
from roverarm_drake.run.results import summarize  # noqa: E402


def _course(enabled: bool = True, **changes):
    scenario = load_scenario("obstacle_course")
    avoidance = dataclasses.replace(scenario.avoidance, enabled=enabled)
    return dataclasses.replace(scenario, avoidance=avoidance, **changes)


@pytest.fixture(scope="module")
def course():
    return simulate(_course())


@pytest.fixture(scope="module")
def course_without_avoidance():
    return simulate(_course(enabled=False))


def test_obstacle_course_reaches_its_target_and_keeps_the_safety_margin(course):
    summary = summarize(course)
    assert course.success and summary["success"] and summary["failure_kind"] is None
    final = course.signals["end_effector_position"][-1]
    np.testing.assert_allclose(final, [0.995, 0.298], atol=1e-3)
    post = summary["obstacles"]["per_obstacle"]["post"]
    # The smallest signed distance over the run stays above the safety distance, 2 cm.
    assert post["min_signed_distance"] >= 0.02
    assert np.min(course.signals["obstacle_distances"][:, 0]) == pytest.approx(post["min_signed_distance"], abs=0)
    assert post["robot_part"] in {"body", "link_1", "link_2"} and 0 < post["time"] < course.final_time


def test_without_avoidance_the_course_collides(course_without_avoidance):
    result = course_without_avoidance
    summary = summarize(result)
    assert not result.success and summary["failure_kind"] == "collision"
    assert summary["failure_reason"].startswith("collision: link_2 touches post at (")
    assert summary["obstacles"]["per_obstacle"]["post"]["min_signed_distance"] < 0
    assert summary["obstacles"]["avoidance"] is False
    # It still reaches the target: the kinematic plant drives through the post.
    np.testing.assert_allclose(result.signals["end_effector_position"][-1], [0.995, 0.298], atol=1e-3)


def test_the_command_has_no_jump_when_the_rows_switch(course, course_without_avoidance):
    """The largest step of the command from one 10 ms sample to the next, with the rows and without: v (m/s)
    and the joint rates (rad/s) stay below the bounds docs/obstacles.md states."""
    steps = np.array(summarize(course)["obstacles"]["max_command_step"])
    assert steps[0] <= 0.1 and steps[2] <= 0.25 and steps[3] <= 0.25
    # The rows enter where the weight is zero: the samples where a pair crosses the influence distance.
    distances = course.signals["obstacle_distances"][:, 0]
    crossing = np.flatnonzero(np.diff(np.sign(distances - 0.12)) != 0)
    assert len(crossing) >= 1  # the post's pair enters (and ends inside, at rest)
    command = course.signals["command"]
    at_crossing = np.abs(command[crossing + 1] - command[crossing])
    without = np.abs(np.diff(course_without_avoidance.signals["command"], axis=0)).max(axis=0)
    # There the step is that of the run without the rows, to 1 mm/s and 10 mrad/s.
    assert np.all(at_crossing[:, [0, 2, 3]] <= without[[0, 2, 3]] + np.array([1e-3, 1e-2, 1e-2]))


def test_a_course_diagram_with_meshcat_draws_the_obstacles():
    from pydrake.systems.analysis import Simulator

    from roverarm_drake.run.builders import make_kinematic_diagram
    from roverarm_drake.run.visualization import DESIRED_PATH, start_quiet_meshcat

    meshcat = start_quiet_meshcat()
    built = make_kinematic_diagram(_course(), meshcat=meshcat)
    Simulator(built.diagram).AdvanceTo(0.02)
    assert built.visualizer is not None
    assert meshcat.HasPath("/drake/visualizer/post") and meshcat.HasPath(DESIRED_PATH)


def test_a_scenario_without_obstacles_builds_no_scene_graph(paper):
    from roverarm_drake.run.builders import make_kinematic_diagram

    built = make_kinematic_diagram(paper)
    assert built.scene_graph is None and "obstacle_distances" not in built.loggers
    assert not built.controller.HasInputPort("distance_rows")


# Bad input: each refused in one line naming the field.

COURSE_TEXT = (SCENARIOS / "obstacle_course.yaml").read_text()


@pytest.mark.parametrize(
    ("old", "new", "field"),
    [
        ("pose: {xyz: [0.65, 0.305, 0.15]}", "pose: {xyz: [0.30, 0.15, 0.15]}", "initial_configuration"),
        ("radius: 0.02, length", "radius: 0.0, length", "obstacles[0].radius"),
        ("radius: 0.02, length: 0.3", "radius: 0.02, length: -0.3", "obstacles[0].length"),
        (
            "!Cylinder {name: post, radius: 0.02, length: 0.3,",
            "!Box {name: post, size: [0.1, 0.0, 0.3],",
            "obstacles[0].size",
        ),
        ("influence_distance: 0.12", "influence_distance: 0.01", "avoidance.influence_distance"),
        ("safety_distance: 0.02", "safety_distance: -0.02", "avoidance.safety_distance"),
        ("!Cylinder {name: post,", "!Cone {name: post,", "obstacles[0]"),
        ("!Cylinder {name: post,", "!Cylinder {colour: red, name: post,", "obstacles[0].colour"),
        ("gain: 1.0 ", "damper_speed: 0.0\n  gain: 1.0 ", "avoidance.damper_speed"),
    ],
    ids=[
        "start-inside",
        "zero-radius",
        "negative-length",
        "zero-box-size",
        "influence-below-safety",
        "negative-safety",
        "unknown-shape",
        "unknown-key",
        "zero-damper-speed",
    ],
)
def test_bad_obstacle_input_is_refused_in_one_line(old, new, field, tmp_path, capsys):
    from .test_bad_input import assert_refused, run_main

    assert old in COURSE_TEXT
    path = tmp_path / "course.yaml"
    path.write_text(COURSE_TEXT.replace(old, new))
    status, _, err = run_main(["simulate", str(path), "--out", str(tmp_path / "out"), "--no-figures"], capsys)
    assert_refused(status, err, field)
    assert not (tmp_path / "out").exists()


def test_the_path_figures_draw_the_obstacles(course):
    from roverarm_drake.run.plotting import make_figures, obstacle_outline

    figures = make_figures(course)
    for key in ("3a", "3c"):
        patches = [p for p in figures[key].axes[0].patches if p.get_label() == "obstacles"]
        assert len(patches) == 1
    # The post's outline from above: its 2 cm circle around (65, 30.5) cm, to 1e-9 m.
    outline = obstacle_outline(course.plan.obstacles[0])
    np.testing.assert_allclose(np.hypot(outline[:, 0] - 0.65, outline[:, 1] - 0.305), 0.02, atol=1e-9)
    box = Obstacle("crate", Box(0.2, 0.1, 0.3), RigidTransform(RotationMatrix.MakeZRotation(0.5), [1.0, 2.0, 0.15]))
    assert len(obstacle_outline(box)) == 4


# The QP's velocity dampers.

from roverarm_drake.control.avoidance import velocity_dampers  # noqa: E402


def test_velocity_dampers_enter_unbounded_and_close_at_the_safety_distance():
    settings = AvoidanceSettings(safety_distance=0.02, influence_distance=0.1, damper_speed=0.1)
    row = np.array([[1.0, 0.0, 0.0, 0.0, 0.0]])
    for distance, bound in [(0.06, -0.1 * 0.04 / 0.04), (0.02, 0.0), (0.01, 0.1 * 0.01 / 0.09)]:
        rows, bounds = velocity_dampers(DistanceRows(np.array([distance]), row, (("body", "post"),)), settings)
        assert bounds[0] == pytest.approx(bound, abs=1e-15) and rows.shape == (1, 5)
    # Just inside d_i the bound is below -MAX_DAMPED_APPROACH (-0.1 * 0.08 / 1e-6 m/s): not in the QP yet.
    rows, bounds = velocity_dampers(DistanceRows(np.array([0.1 - 1e-6]), row, (("body", "post"),)), settings)
    assert len(bounds) == 0 and rows.shape == (0, 5)


@pytest.fixture(scope="module")
def course_qp():
    scenario = load_scenario("obstacle_course")
    controller = dataclasses.replace(scenario.controller, solver="qp")
    # The QP holds the no-slip row as an equality: its weight in the cost stays 1 (1e6 stalls Clarabel).
    weights = dataclasses.replace(scenario.weights, nonholonomic=1.0)
    return simulate(dataclasses.replace(scenario, controller=controller, weights=weights))


def test_the_qp_with_velocity_dampers_passes_the_post(course_qp):
    summary = summarize(course_qp)
    assert course_qp.success and summary["controller_solver"] == "qp"
    assert summary["obstacles"]["per_obstacle"]["post"]["min_signed_distance"] >= 0.02
    np.testing.assert_allclose(course_qp.signals["end_effector_position"][-1], [0.995, 0.298], atol=1e-3)
    # Its command steps per 10 ms sample, the steering angle's too (the rover does not reverse here).
    steps = np.array(summary["obstacles"]["max_command_step"])
    assert np.all(steps <= [0.06, 0.03, 0.25, 0.2])


def test_the_obstacle_systems_ports_and_feedthrough(scene):
    from roverarm_drake.systems.configuration_controller import ConfigurationController

    poses = scene.diagram.GetSystems()[1]
    assert [poses.get_input_port(i).get_name() for i in range(poses.num_input_ports())] == ["configuration"]
    assert [poses.get_output_port(i).get_name() for i in range(poses.num_output_ports())] == ["geometry_pose"]
    distances = scene.distances
    inputs = [distances.get_input_port(i).get_name() for i in range(distances.num_input_ports())]
    outputs = [distances.get_output_port(i).get_name() for i in range(distances.num_output_ports())]
    assert inputs == ["configuration", "query"] and outputs == ["distance_rows", "obstacle_distances"]
    assert distances.GetOutputPort("obstacle_distances").size() == 4 * len(OBSTACLES)
    assert all(distances.HasDirectFeedthrough(i, o) for i in range(2) for o in range(2))
    law = ConfigurationControlLaw(ROBOT, [RoverHeading(), ElbowAngle(joint=2)])
    weights = ControlWeights(np.full(5, 1e-4), np.ones(5), np.zeros(5))
    controller = ConfigurationController(ROBOT, law.tasks, weights, avoidance=SETTINGS)
    rows = controller.GetInputPort("distance_rows")
    command = controller.GetOutputPort("command")
    assert controller.HasDirectFeedthrough(rows.get_index(), command.get_index())
    with pytest.raises(RuntimeError, match="dls, qp or holistic"):
        ConfigurationController(ROBOT, law.tasks, weights, avoidance=SETTINGS, solver="diffik")


def test_trajectory_csv_has_the_distance_to_each_obstacle(course):
    from roverarm_drake.run.results import trajectory_columns

    columns = trajectory_columns(course)
    np.testing.assert_array_equal(columns["distance_post"], course.signals["obstacle_distances"][:, 0])
    assert list(columns)[-1] == "distance_post"


def test_the_prepared_qp_with_dampers_equals_the_plain_form(course_qp):
    # The controller's QP (DAQP) with the velocity dampers against the plain form (Clarabel to tight
    # tolerances) at the logged states of the qp course where a damper is in the QP: rates to 1e-8 (m/s, rad/s).
    from roverarm_drake.control.qp import LimitedRatesQP, solve_limited_rates
    from roverarm_drake.run.builders import make_kinematic_diagram
    from roverarm_drake.run.plan import make_control_plan

    from .test_solvers import _tight_clarabel

    scenario = load_scenario("obstacle_course")
    scenario = dataclasses.replace(
        scenario,
        controller=dataclasses.replace(scenario.controller, solver="qp"),
        weights=dataclasses.replace(scenario.weights, nonholonomic=1.0),
    )
    built = make_kinematic_diagram(scenario)
    controller = built.controller
    context = built.diagram.CreateDefaultContext()
    own = controller.GetMyContextFromRoot(context)
    prepared = LimitedRatesQP(controller.law, controller.limits, controller.robustness)
    settings = make_control_plan(scenario).avoidance
    compared, worst = 0, 0.0
    for k in range(0, len(course_qp.times), 5):
        context.SetTime(float(course_qp.times[k]))
        context.SetContinuousState(course_qp.signals["configuration"][k])
        dampers = velocity_dampers(controller.GetInputPort("distance_rows").Eval(own), settings)
        if not len(dampers[1]):
            continue
        inputs = [
            controller.GetInputPort(name).Eval(own) for name in ("configuration", "desired_task", "desired_task_rate")
        ]
        weights = controller.weights(own)
        for direction in (1, -1):
            fast, fast_direction = prepared(*inputs, weights, direction, inequalities=dampers)
            plain, plain_direction = solve_limited_rates(
                controller.law,
                *inputs,
                weights,
                controller.limits,
                direction,
                controller.robustness,
                _tight_clarabel(),
                inequalities=dampers,
            )
            assert fast_direction == plain_direction
            worst = max(worst, float(np.max(np.abs(fast.configuration_rate - plain.configuration_rate))))
        compared += 1
    assert compared >= 5 and worst <= 1e-8, (compared, worst)


def test_neo_dampers_bound_the_approach_from_xi_at_the_influence_distance_to_zero_at_the_safety_distance():
    from roverarm_drake.control.avoidance import neo_velocity_dampers

    settings = AvoidanceSettings(safety_distance=0.02, influence_distance=0.1, damper_speed=0.1)
    row = np.array([[1.0, 0.0, 0.0, 0.0, 0.0]] * 3)
    rows, bounds = neo_velocity_dampers(
        DistanceRows(np.array([0.1, 0.06, 0.02]), row, (("body", "post"),) * 3), settings
    )
    np.testing.assert_allclose(bounds, [-0.1, -0.05, 0.0], rtol=0, atol=1e-15)
    assert rows.shape == (3, 5)


@pytest.fixture(scope="module")
def course_holistic():
    scenario = load_scenario("obstacle_course")
    return scenario, simulate(
        dataclasses.replace(scenario, controller=dataclasses.replace(scenario.controller, solver="holistic"))
    )


def test_the_holistic_qp_with_neo_dampers_passes_the_post(course_holistic):
    _, run = course_holistic
    summary = summarize(run)
    assert run.success and summary["controller_solver"] == "holistic"
    assert summary["obstacles"]["per_obstacle"]["post"]["min_signed_distance"] >= 0.02
    np.testing.assert_allclose(run.signals["end_effector_position"][-1], [0.995, 0.298], atol=1e-3)


def test_the_prepared_holistic_qp_with_dampers_equals_the_plain_form(course_holistic):
    # The holistic QP (DAQP) with NEO's dampers against its plain form (Clarabel to tight tolerances) at the
    # logged states of the holistic course where a damper is in the QP: rates to 1e-8 (m/s, rad/s).
    from roverarm_drake.control.avoidance import neo_velocity_dampers
    from roverarm_drake.control.holistic import HolisticQP, solve_holistic_plain
    from roverarm_drake.run.builders import make_kinematic_diagram
    from roverarm_drake.run.plan import make_control_plan

    from .test_solvers import _tight_clarabel

    scenario, run = course_holistic
    scenario = dataclasses.replace(scenario, controller=dataclasses.replace(scenario.controller, solver="holistic"))
    built = make_kinematic_diagram(scenario)
    controller = built.controller
    context = built.diagram.CreateDefaultContext()
    own = controller.GetMyContextFromRoot(context)
    prepared = HolisticQP(controller.law, controller.limits)
    settings = make_control_plan(scenario).avoidance
    compared, worst = 0, 0.0
    for k in range(0, len(run.times), 5):
        context.SetTime(float(run.times[k]))
        context.SetContinuousState(run.signals["configuration"][k])
        dampers = neo_velocity_dampers(controller.GetInputPort("distance_rows").Eval(own), settings)
        if not len(dampers[1]):
            continue
        names = ("configuration", "desired_task", "desired_task_rate")
        inputs = [controller.GetInputPort(name).Eval(own) for name in names]
        weights = controller.weights(own)
        for direction in (1, -1):
            fast, fast_direction = prepared(*inputs, weights, direction, inequalities=dampers)
            plain, plain_direction = solve_holistic_plain(
                controller.law,
                *inputs,
                weights,
                controller.limits,
                direction,
                options=_tight_clarabel(),
                inequalities=dampers,
            )
            assert fast_direction == plain_direction
            worst = max(worst, float(np.max(np.abs(fast.configuration_rate - plain.configuration_rate))))
        compared += 1
    assert compared >= 5 and worst <= 1e-8, (compared, worst)
