"""The distance rows' fast forms against their plain forms: the closed-form planar witness points against the
alternating projections, the closed-form distance row against ``n^T`` times the point's Jacobian, the rows' solve
on the free solve's Cholesky factor against the normal equations, and the rows' bounded query against the full
one."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pydrake.geometry import Box, Capsule, Cylinder, Sphere
from pydrake.math import RigidTransform, RotationMatrix

from roverarm_drake.control.avoidance import (
    AvoidanceSettings,
    DistanceRows,
    solve_adding_distance_rows,
    solve_with_distance_rows,
)
from roverarm_drake.control.law import ConfigurationControlLaw, ControlWeights
from roverarm_drake.model import collision
from roverarm_drake.model.collision import (
    AnchoredWitnessPoints,
    closest_point,
    distance_row,
    planar_witness_points,
    point_jacobian,
    refined_witness_points,
    witness_points,
)
from roverarm_drake.model.kinematics import RoverArmGeometry
from roverarm_drake.model.tasks import ElbowAngle, RoverHeading

from .test_obstacles import OBSTACLES, Scene

ROBOT = RoverArmGeometry(0.2, (0.1, 0.1))
KINDS = ("capsule", "box", "cylinder", "sphere")
#: Random pairs of each ordered pair of kinds.
POSES_PER_PAIR = 40


def _solid(kind: str, rng: np.random.Generator) -> tuple:
    """A solid as the planar robot and its obstacles have them: a level capsule in the arm's plane, an upright
    box from about the ground, an upright cylinder on the ground, a ball in the arm's plane; turned at random."""
    yaw = RotationMatrix.MakeZRotation(rng.uniform(-math.pi, math.pi))
    x, y = rng.uniform(-0.3, 0.3, 2)
    if kind == "capsule":
        level = yaw @ RotationMatrix.MakeYRotation(math.pi / 2)
        return Capsule(rng.uniform(0.005, 0.03), rng.uniform(0.05, 0.3)), RigidTransform(level, [x, y, 0.09])
    if kind == "box":
        size = rng.uniform(0.02, 0.3, 3)
        return Box(*size), RigidTransform(yaw, [x, y, size[2] / 2 + rng.uniform(-0.05, 0.05)])
    if kind == "cylinder":
        length = rng.uniform(0.1, 0.4)
        return Cylinder(rng.uniform(0.01, 0.1), length), RigidTransform(yaw, [x, y, length / 2])
    return Sphere(rng.uniform(0.01, 0.05)), RigidTransform([x, y, 0.09])


@pytest.fixture
def converged(monkeypatch):
    """The alternating projections run to their tolerance (1e-15 m), not stopped at the production bound: near
    parallel faces they converge slowly (the closed form is exact there)."""
    monkeypatch.setattr(collision, "REFINEMENT_STEPS", 200_000)


@pytest.mark.parametrize("kind_b", KINDS)
@pytest.mark.parametrize("kind_a", KINDS)
def test_planar_witness_points_are_the_alternating_projections_limit(kind_a, kind_b, converged):
    """Over random poses, where the pair reduces to the ground plane: the closed form's points lie on their solids
    (1e-12 m) and are those of the alternating projections run to convergence, to 1e-12 m; the anchored form and
    the dispatching ``witness_points`` give the same points."""
    rng = np.random.default_rng(sum(map(ord, kind_a + kind_b)))
    planar = 0
    for _ in range(POSES_PER_PAIR):
        (shape_a, pose_a), (shape_b, pose_b) = _solid(kind_a, rng), _solid(kind_b, rng)
        p_b = rng.normal(size=3) * 0.01  # near b's centre, in b's frame
        start = pose_b.multiply(p_b)
        found = planar_witness_points(shape_a, pose_a, shape_b, pose_b, start)
        plain = refined_witness_points(shape_a, pose_a, shape_b, pose_b, start)
        if found is None:
            continue  # touching or overlapping cores: the alternating projections decide
        planar += 1
        for shape, pose, point in ((shape_a, pose_a, found[0]), (shape_b, pose_b, found[1])):
            np.testing.assert_allclose(closest_point(shape, pose, point), point, rtol=0, atol=1e-12)
        np.testing.assert_allclose(found[0], plain[0], rtol=0, atol=1e-12)
        np.testing.assert_allclose(found[1], plain[1], rtol=0, atol=1e-12)
        on_a, on_b, distance, normal = AnchoredWitnessPoints(shape_a, shape_b, pose_b)(pose_a, p_b)
        np.testing.assert_allclose(on_a, found[0], rtol=0, atol=1e-15)
        np.testing.assert_allclose(on_b, found[1], rtol=0, atol=1e-15)
        assert distance == pytest.approx(np.linalg.norm(found[0] - found[1]), abs=1e-15)
        np.testing.assert_allclose(np.multiply(normal, distance), found[0] - found[1], rtol=0, atol=1e-15)
        np.testing.assert_array_equal(
            np.concatenate(witness_points(shape_a, pose_a, shape_b, pose_b, start)),
            [
                *found[0],
                *found[1],
            ],
        )
    assert planar >= POSES_PER_PAIR // 2  # most random pairs are apart


def test_anchored_witness_points_off_the_ground_plane_are_the_alternating_projections(converged):
    """A box tilted off upright (no planar form) beside capsules apart from it: the anchored form is the plain one."""
    rng = np.random.default_rng(7)
    tilted = RigidTransform(RotationMatrix.MakeXRotation(0.3) @ RotationMatrix.MakeZRotation(0.5), [0.3, 0.1, 0.1])
    crate = Box(0.1, 0.06, 0.2)
    apart = 0
    for _ in range(40):
        shape_a, pose_a = _solid("capsule", rng)
        p_b = rng.normal(size=3) * 0.01
        plain = refined_witness_points(shape_a, pose_a, crate, tilted, tilted.multiply(p_b))
        if np.linalg.norm(plain[0] - plain[1]) < 1e-3:
            continue  # touching or overlapping: not a row's pair
        apart += 1
        on_a, on_b, distance, _ = AnchoredWitnessPoints(shape_a, crate, tilted)(pose_a, p_b)
        np.testing.assert_allclose(on_a, plain[0], rtol=0, atol=1e-15)
        np.testing.assert_allclose(on_b, plain[1], rtol=0, atol=1e-15)
        assert distance == pytest.approx(np.linalg.norm(plain[0] - plain[1]), abs=1e-15)
    assert apart >= 20


def test_distance_row_is_the_normal_times_the_point_jacobian():
    """Random ``q``, frames, points and unit normals: the closed-form row against ``n^T J_C``, to 1e-14."""
    rng = np.random.default_rng(11)
    for _ in range(200):
        q = rng.uniform(-2.0, 2.0, 5)
        frame = int(rng.integers(0, 3))
        point = rng.uniform(-0.5, 0.5, 3)
        angle = rng.uniform(-math.pi, math.pi)
        normal = np.array([math.cos(angle), math.sin(angle), 0.0])
        plain = normal[:2] @ point_jacobian(ROBOT, q, frame, point)
        np.testing.assert_allclose(distance_row(ROBOT, q, frame, point, normal), plain, rtol=0, atol=1e-14)


SETTINGS = AvoidanceSettings(safety_distance=0.02, influence_distance=0.1, max_weight=1e3, gain=1.0)


def _random_rows(rng: np.random.Generator) -> DistanceRows:
    count = int(rng.integers(1, 4))
    distances = rng.uniform(0.0, 0.12, count)
    if rng.uniform() < 0.3:
        distances[0] = 0.1  # a row at the influence distance: no weight
    return DistanceRows(distances, rng.normal(size=(count, 5)), tuple(("link_2", "post") for _ in range(count)))


def test_the_rows_solve_on_the_free_factor_is_the_normal_equations_solve():
    """Random ``q``, targets and one to three rows (some at the influence distance, some approached too fast): the
    Woodbury solve on the free solve's Cholesky factor against the normal equations with the rows, to 1e-10 of
    the largest rate."""
    law = ConfigurationControlLaw(ROBOT, [RoverHeading(), ElbowAngle(joint=2)])
    weights = ControlWeights(np.full(5, 1e-4), np.ones(5), np.array([0.0, 1.0, 1.0, 1.0, 1.0]))
    rng = np.random.default_rng(5)
    changed = 0
    for _ in range(200):
        q = rng.uniform(-1.0, 1.0, 5)
        desired = law.task_vector(q) + rng.normal(size=4) * 0.05
        rate = rng.normal(size=4) * 0.1
        free = law.solve(q, desired, rate, weights)
        assert free.normal_factor is not None
        rows = _random_rows(rng)
        plain = solve_with_distance_rows(
            law.active_system(q, desired, rate, weights), weights.velocity, free, rows, SETTINGS
        )
        fast = solve_adding_distance_rows(law, free, desired, rate, weights, rows, SETTINGS)
        scale = np.abs(plain.configuration_rate).max()
        np.testing.assert_allclose(fast.configuration_rate, plain.configuration_rate, rtol=0, atol=1e-10 * scale)
        changed += not np.allclose(plain.configuration_rate, free.configuration_rate, rtol=0, atol=1e-6 * scale)
    assert changed > 50  # rows that bind, not only the free motion kept


def test_the_rows_solve_without_a_factor_is_the_plain_form():
    """A square undamped solve (``W_v = 0``: ``J qdot = rhs``, no normal equations): the plain form itself."""
    law = ConfigurationControlLaw(ROBOT, [RoverHeading(), ElbowAngle(joint=2)])
    weights = ControlWeights(np.zeros(5), np.ones(5), np.array([0.0, 1.0, 1.0, 1.0, 1.0]))
    rng = np.random.default_rng(8)
    q = np.array([0.30, 0.15, 0.3, -1.0, 2.0])
    desired, rate = law.task_vector(q) + 0.02, np.full(4, 0.05)
    free = law.solve(q, desired, rate, weights)
    assert free.normal_factor is None
    rows = DistanceRows(np.array([0.05]), rng.normal(size=(1, 5)), (("link_2", "post"),))
    plain = solve_with_distance_rows(
        law.active_system(q, desired, rate, weights), weights.velocity, free, rows, SETTINGS
    )
    fast = solve_adding_distance_rows(law, free, desired, rate, weights, rows, SETTINGS)
    np.testing.assert_array_equal(fast.configuration_rate, plain.configuration_rate)


def test_the_nearest_pairs_outside_the_bounded_query_are_scene_graph_s():
    """With an influence distance of 0.1 m some pairs are rows and some not: each obstacle's logged nearest
    distance is the smallest of its rows' (refined) distances and SceneGraph's distances of its other pairs
    (GJK's, exactly as the query gives them)."""
    near = Scene(influence=0.1)
    q = np.array([0.30, 0.15, 0.3, -1.0, 2.0])
    rows = near.rows(q)
    drake = near.scene_graph_distances(q)
    table = near.obstacle_distances(q)
    assert 0 < len(rows.pairs) < len(drake)
    for k, obstacle in enumerate(OBSTACLES):
        candidates = {pair: d for pair, d in drake.items() if pair[1] == obstacle.name and d >= 0.1}
        candidates.update(
            {pair: d for pair, d in zip(rows.pairs, rows.distances, strict=True) if pair[1] == obstacle.name}
        )
        assert table[k, 0] == min(candidates.values())
