"""The robot's collision primitives and the obstacles, and the planar Jacobian of a point on the robot.

The rover's body is a box from the ground up to the arm's plane, centred between R and P (the drive's
lever behind P) and turned with the heading; each link of the planar arm is a capsule in the arm's
plane (height ``arm_height``) from its joint to the next. Every primitive is fixed in one frame: the
body's frame turns with ``phi`` about P, link k's frame with ``phi + theta_1 + .. + theta_k`` about
joint k. A point fixed in frame ``f`` at world position ``p`` then moves with

    d p / d x_P = [1, 0],  d p / d y_P = [0, 1],  d p / d phi = perp(p - P),
    d p / d theta_j = perp(p - joint_j) for j <= k (0 after k),   perp([x, y]) = [-y, x]

(:func:`point_jacobian`), the rows a signed distance's witness point needs: ``d dot = n^T J_C q dot``.
Obstacles are Drake shapes anchored in the world (:class:`Obstacle`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from pydrake.geometry import (
    Box,
    Capsule,
    CollisionFilterDeclaration,
    Cylinder,
    FramePoseVector,
    GeometryFrame,
    GeometryId,
    GeometryInstance,
    GeometrySet,
    IllustrationProperties,
    ProximityProperties,
    Rgba,
    SceneGraph,
    Shape,
    Sphere,
)
from pydrake.math import RigidTransform, RotationMatrix

from roverarm_drake.model.file_collision import link_shapes, moving_link_pairs
from roverarm_drake.model.multibody_arm import MultibodyArm
from roverarm_drake.model.planar_arm import PlanarArm
from roverarm_drake.model.robot import RoverArm

#: The frame of the rover's body (the frame of link k is ``k``, from 1).
BODY_FRAME = 0


@dataclass(frozen=True)
class CollisionGeometry:
    """The sizes of the robot's collision primitives (m).

    Attributes:
        link_radius: each link's capsule radius.
        body_width: the body box's width, across the rover's axis.
        body_length: the body box's length along the axis; None: the drive's lever (R to P), which
            must then be > 0.
        arm_height: the arm's plane above the ground; the body box reaches from the ground up to it.
    """

    link_radius: float = 0.01
    body_width: float = 0.14
    body_length: float | None = None
    arm_height: float = 0.09

    def length_of_body(self, robot: RoverArm) -> float:
        """The body box's length (m): ``body_length``, or the drive's lever."""
        return float(getattr(robot.drive, "lever", 0.0)) if self.body_length is None else float(self.body_length)


@dataclass(frozen=True)
class CollisionPrimitive:
    """One primitive of the robot: its name, its Drake shape, its frame (:data:`BODY_FRAME` or a link
    number from 1) and its pose in that frame."""

    name: str
    shape: Shape
    frame: int
    pose_in_frame: RigidTransform


@dataclass(frozen=True)
class Obstacle:
    """A shape anchored in the world: its name, its Drake shape and its pose ``X_WO``."""

    name: str
    shape: Shape
    pose: RigidTransform


def _planar_arm(robot: RoverArm) -> PlanarArm:
    if not isinstance(robot.arm, PlanarArm):
        raise ValueError("obstacles: the robot's collision geometry needs the planar arm (robot.link_lengths)")
    return robot.arm


def _file_arm(robot: RoverArm) -> MultibodyArm | None:
    return robot.arm if isinstance(robot.arm, MultibodyArm) else None


def frame_names(robot: RoverArm) -> list[str]:
    """The robot's collision frames: ``body``, ``link_1`` .. of the planar arm; a model file's arm's links
    that have collision shapes, in the file's order (:func:`~roverarm_drake.model.file_collision.link_shapes`)."""
    arm = _file_arm(robot)
    if arm is None:
        return ["body", *(f"link_{k}" for k in range(1, robot.num_links + 1))]
    return list(dict.fromkeys(shape.link for shape in link_shapes(arm)))


def collision_primitives(robot: RoverArm, geometry: CollisionGeometry) -> list[CollisionPrimitive]:
    """The planar arm's: the body box and one capsule a link, each in its frame: the body's origin is at P,
    its x axis along the rover; link k's origin is at joint k, its x axis along the link. A capsule's axis
    is its frame's z axis in Drake, so it is turned onto x. A model file's arm's: its links' collision shapes
    (:func:`~roverarm_drake.model.file_collision.link_shapes`; ``geometry`` unused), frame k the k-th of
    :func:`frame_names`."""
    file_arm = _file_arm(robot)
    if file_arm is not None:
        frames = {name: k for k, name in enumerate(frame_names(robot))}
        return [CollisionPrimitive(s.name, s.shape, frames[s.link], s.pose_in_link) for s in link_shapes(file_arm)]
    arm = _planar_arm(robot)
    length = geometry.length_of_body(robot)
    height = geometry.arm_height
    body = CollisionPrimitive(
        "body",
        Box(length, geometry.body_width, height),
        BODY_FRAME,
        RigidTransform([-0.5 * length, 0.0, 0.5 * height]),
    )
    onto_x = RotationMatrix.MakeYRotation(math.pi / 2)
    links = [
        CollisionPrimitive(
            f"link_{k}",
            Capsule(geometry.link_radius, link_length),
            k,
            RigidTransform(onto_x, [0.5 * link_length, 0.0, height]),
        )
        for k, link_length in enumerate(arm.link_lengths, start=1)
    ]
    return [body, *links]


def frame_origins_and_angles(robot: RoverArm, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The planar pose of every frame at float ``q``: origins (frames 0..n: P, then joint k for link k),
    shape (n + 1, 2), m, and angles (``phi``, then each link's world angle), rad."""
    origins, angles = _planar_frames(robot, q)
    return np.array(origins), np.array(angles)


def _planar_frames(robot: RoverArm, q: np.ndarray) -> tuple[list[tuple[float, float]], list[float]]:
    """:func:`frame_origins_and_angles` as plain floats (scalar ``math``: the distance rows' hot path, as
    the planar arm's :meth:`~roverarm_drake.model.planar_arm.PlanarArm.write_tip_jacobian`)."""
    arm = _planar_arm(robot)
    layout = robot.layout
    values = np.asarray(q, float).tolist()
    x, y, angle = values[layout.x], values[layout.y], values[layout.heading]
    origins, angles = [(x, y)], [angle]
    for theta, length in zip(values[layout.arm], arm.link_lengths, strict=True):
        angle += theta
        origins.append((x, y))
        angles.append(angle)
        x, y = x + length * math.cos(angle), y + length * math.sin(angle)
    # Frame k (link k) is at joint k: P for link 1, the end of link k - 1 for the others.
    return origins, angles


def frame_poses(robot: RoverArm, q: np.ndarray) -> list[RigidTransform]:
    """``X_WF`` of every frame of :func:`frame_names` at ``q``: the planar arm's on the ground plane, a model
    file's arm's from its kinematics (:meth:`~roverarm_drake.model.multibody_arm.MultibodyArm.frame_poses`)."""
    file_arm = _file_arm(robot)
    if file_arm is not None:
        return file_arm.frame_poses(np.asarray(q, float), robot.layout, frame_names(robot))
    origins, angles = _planar_frames(robot, q)
    return [
        # An array, not a list, for the translation: pydrake converts it several times faster.
        RigidTransform(RotationMatrix.MakeZRotation(angle), np.array([x, y, 0.0]))
        for (x, y), angle in zip(origins, angles, strict=True)
    ]


def point_jacobian(robot: RoverArm, q: np.ndarray, frame: int, point: np.ndarray) -> np.ndarray:
    """``d p / d q`` of a point fixed in ``frame`` at world position ``point`` (m): of the planar arm its x and
    y, shape (2, size of q), the rows of the module's docstring; of a model file's arm x, y and z, shape
    (3, size of q), from the arm's frame kinematics (the point's offset in its link's frame)."""
    file_arm = _file_arm(robot)
    if file_arm is not None:
        q = np.asarray(q, float)
        name = frame_names(robot)[frame]
        pose = file_arm.frame_poses(q, robot.layout, [name])[0]
        offset = pose.inverse() @ np.asarray(point, float)
        return file_arm.frame_kinematics(q, robot.layout, name, offset)[1]
    layout = robot.layout
    origins, _ = _planar_frames(robot, q)
    px, py = float(point[0]), float(point[1])
    jacobian = np.zeros((2, layout.num_configurations))
    jacobian[0, layout.x] = jacobian[1, layout.y] = 1.0
    # perp(C - origin) of P (the heading's column) and of each joint up to the frame's link.
    columns = [layout.heading] + [layout.joint(j) for j in range(1, frame + 1)]
    for column, (x, y) in zip(columns, origins, strict=False):
        jacobian[0, column], jacobian[1, column] = y - py, px - x
    return jacobian


def distance_row(robot: RoverArm, q: np.ndarray, frame: int, point: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """``n^T J_C``, a signed distance's rate per unit rate of each entry of ``q``: the world ``normal`` ``n`` (unit)
    times :func:`point_jacobian` of the point fixed in ``frame`` at world ``point`` (the plain form, a model file's
    arm's); of the planar arm in closed form, ``n_x`` and ``n_y`` on x and y and ``n . perp(C - origin)`` on the
    heading and each joint up to the frame's link, in floats (equal to the plain form to rounding)."""
    if _file_arm(robot) is not None:
        jacobian = point_jacobian(robot, q, frame, point)
        return np.dot(normal[: len(jacobian)], jacobian)
    layout = robot.layout
    origins, _ = _planar_frames(robot, q)
    px, py = float(point[0]), float(point[1])
    nx, ny = float(normal[0]), float(normal[1])
    row = [0.0] * layout.num_configurations
    row[layout.x], row[layout.y] = nx, ny
    columns = [layout.heading] + [layout.joint(j) for j in range(1, frame + 1)]
    for column, (x, y) in zip(columns, origins, strict=False):
        row[column] = nx * (y - py) + ny * (px - x)
    return np.array(row)


def in_world(pose: RigidTransform, point: np.ndarray) -> np.ndarray:
    """``pose @ point``, ``X_WG p_G`` (m), of one point, from the pose's 3x4 matrix: pydrake's ``@`` of a point
    goes through a Python wrapper matching the input's shape, several times dearer."""
    matrix = pose.GetAsMatrix34()
    return matrix[:, :3] @ point + matrix[:, 3]


def closest_point(shape: Shape, pose: RigidTransform, point: np.ndarray) -> np.ndarray:
    """The point of the solid ``shape`` at ``pose`` (``X_WG``) nearest to the world ``point`` (``point``
    itself inside): a sphere, a box, a capsule or a cylinder (Drake's axes: a capsule's and a cylinder's
    along z)."""
    return np.array(_projection(shape, pose)(tuple(float(v) for v in np.asarray(point, float))))


Point = tuple[float, float, float]


def _onto_segment_ball(x: float, y: float, z: float, half: float, radius: float) -> Point:
    """The point of the ball of ``radius`` about the segment ``|z| <= half`` of the z axis nearest ``(x, y, z)``."""
    centre = min(max(z, -half), half)
    dz = z - centre
    length = math.sqrt(x * x + y * y + dz * dz)
    if length <= radius:
        return x, y, z
    scale = radius / length
    return x * scale, y * scale, centre + dz * scale


def _projection(shape: Shape, pose: RigidTransform):
    """``closest_point`` of ``shape`` at ``pose`` as a function of a world point ``(x, y, z)`` in plain floats
    (the pose's rotation and translation read once: the alternating projections call it many times)."""
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = pose.rotation().matrix().tolist()
    px, py, pz = pose.translation().tolist()
    if isinstance(shape, Sphere):
        radius = shape.radius()

        def local(x: float, y: float, z: float) -> Point:
            return _onto_segment_ball(x, y, z, 0.0, radius)
    elif isinstance(shape, Box):
        hx, hy, hz = (0.5 * shape.size()).tolist()

        def local(x: float, y: float, z: float) -> Point:
            return min(max(x, -hx), hx), min(max(y, -hy), hy), min(max(z, -hz), hz)
    elif isinstance(shape, Capsule):
        radius, half = shape.radius(), 0.5 * shape.length()

        def local(x: float, y: float, z: float) -> Point:
            return _onto_segment_ball(x, y, z, half, radius)
    elif isinstance(shape, Cylinder):
        radius, half = shape.radius(), 0.5 * shape.length()

        def local(x: float, y: float, z: float) -> Point:
            radial = math.hypot(x, y)
            scale = min(1.0, radius / radial) if radial > 0 else 1.0
            return scale * x, scale * y, min(max(z, -half), half)
    else:
        raise ValueError(f"closest_point: no {type(shape).__name__}")

    def project(point: Point) -> Point:
        dx, dy, dz = point[0] - px, point[1] - py, point[2] - pz
        # R^T (p_W - p): the point in the shape's frame, projected, and back.
        x, y, z = local(r00 * dx + r10 * dy + r20 * dz, r01 * dx + r11 * dy + r21 * dz, r02 * dx + r12 * dy + r22 * dz)
        return (
            px + r00 * x + r01 * y + r02 * z,
            py + r10 * x + r11 * y + r12 * z,
            pz + r20 * x + r21 * y + r22 * z,
        )

    return project


def closed_form(shape_a: Shape, shape_b: Shape) -> bool:
    """Whether Drake computes the signed distance of the pair in closed form, witness points exact: two boxes,
    or a sphere beside any shape (the others come from GJK)."""
    return (
        isinstance(shape_a, Sphere)
        or isinstance(shape_b, Sphere)
        or (isinstance(shape_a, Box) and isinstance(shape_b, Box))
    )


#: Alternating projections of :func:`refined_witness_points`: at most this many, to this change (m).
REFINEMENT_STEPS = 100
REFINEMENT_TOLERANCE = 1e-15


def refined_witness_points(
    shape_a: Shape, pose_a: RigidTransform, shape_b: Shape, pose_b: RigidTransform, point_b: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The closest points of two disjoint convex solids, from a point near ``b``'s witness point by
    alternating projections (:func:`closest_point`), which converge to a closest pair for disjoint
    convex sets. Drake's signed distances of pairs without a closed form (GJK: a capsule or a cylinder
    beside a box, a capsule beside a cylinder) are accurate, their witness points to about 1e-3 m; these
    are accurate to rounding, so that ``n^T J_C`` is the distance's gradient."""
    onto_a, onto_b = _projection(shape_a, pose_a), _projection(shape_b, pose_b)
    on_b = tuple(float(v) for v in np.asarray(point_b, float))
    on_a = onto_a(on_b)
    for _ in range(REFINEMENT_STEPS):
        next_b = onto_b(on_a)
        next_a = onto_a(next_b)
        change = max(
            abs(next_a[0] - on_a[0]),
            abs(next_a[1] - on_a[1]),
            abs(next_a[2] - on_a[2]),
            abs(next_b[0] - on_b[0]),
            abs(next_b[1] - on_b[1]),
            abs(next_b[2] - on_b[2]),
        )
        on_a, on_b = next_a, next_b
        if change <= REFINEMENT_TOLERANCE:
            break
    return np.array(on_a), np.array(on_b)


#: A frame's axis is taken as vertical (along world z) or horizontal where its z entry is within this of 1 or 0.
LEVEL_TOLERANCE = 1e-12

#: A solid reduced to the ground plane (:func:`_on_ground_plane`): the kind of its convex core in the plane (a
#: point, a segment or a rectangle), the core's data (the point; the segment's ends; the rectangle's centre, axes
#: and half sizes), its vertices, the solid's radius about the core, and the heights it spans (``lo == hi``: flat,
#: a segment or ball at one height).
_Planar = tuple[str, tuple[float, ...], list[tuple[float, float]], float, float, float]


def _ground_plane_form(shape: Shape) -> Callable[[list[list[float]]], _Planar | None]:
    """``shape`` at the pose of the 3x4 ``rows`` ``[R | p]`` as the product of a convex core in the ground plane
    and heights, or None, as a function of ``rows`` (the shape's kind and sizes read once): an upright box (its z
    axis vertical) or cylinder spans its heights; a horizontal capsule (its axis level) and a ball are flat."""
    if isinstance(shape, Cylinder):
        radius, half = shape.radius(), 0.5 * shape.length()

        def cylinder(rows: list[list[float]]) -> _Planar | None:
            (_, _, _, px), (_, _, _, py), (r20, r21, _, pz) = rows
            if abs(r20) > LEVEL_TOLERANCE or abs(r21) > LEVEL_TOLERANCE:
                return None
            return "point", (px, py), [(px, py)], radius, pz - half, pz + half

        return cylinder
    if isinstance(shape, Box):
        hx, hy, hz = (0.5 * shape.size()).tolist()

        def box(rows: list[list[float]]) -> _Planar | None:
            (r00, r01, _, px), (r10, r11, _, py), (r20, r21, _, pz) = rows
            if abs(r20) > LEVEL_TOLERANCE or abs(r21) > LEVEL_TOLERANCE:
                return None
            ax, ay, bx, by = hx * r00, hx * r10, hy * r01, hy * r11  # the half sizes along the box's x and y axes
            corners = [(px + ax + bx, py + ay + by), (px - ax + bx, py - ay + by), (px - ax - bx, py - ay - by)]
            corners.append((px + ax - bx, py + ay - by))
            return "rectangle", (px, py, r00, r10, r01, r11, hx, hy), corners, 0.0, pz - hz, pz + hz

        return box
    if isinstance(shape, Capsule):
        radius, half = shape.radius(), 0.5 * shape.length()

        def capsule(rows: list[list[float]]) -> _Planar | None:
            (_, _, r02, px), (_, _, r12, py), (_, _, r22, pz) = rows
            if abs(r22) > LEVEL_TOLERANCE:
                return None
            ends = [(px - half * r02, py - half * r12), (px + half * r02, py + half * r12)]
            return "segment", (*ends[0], *ends[1]), ends, radius, pz, pz

        return capsule
    if isinstance(shape, Sphere):
        radius = shape.radius()

        def ball(rows: list[list[float]]) -> _Planar | None:
            (_, _, _, px), (_, _, _, py), (_, _, _, pz) = rows
            return "point", (px, py), [(px, py)], radius, pz, pz

        return ball
    return _no_ground_plane_form


def _no_ground_plane_form(rows: list[list[float]]) -> None:
    return None


def _on_ground_plane(shape: Shape, rows: list[list[float]]) -> _Planar | None:
    """:func:`_ground_plane_form` of ``shape`` at the pose of ``rows``."""
    return _ground_plane_form(shape)(rows)


def _onto_core(kind: str, core: tuple[float, ...], x: float, y: float) -> tuple[float, float]:
    """The point of a planar core nearest ``(x, y)``."""
    if kind == "point":
        return core
    if kind == "segment":
        ax, ay, bx, by = core
        dx, dy = bx - ax, by - ay
        squared = dx * dx + dy * dy
        t = min(max(((x - ax) * dx + (y - ay) * dy) / squared, 0.0), 1.0) if squared > 0 else 0.0
        return ax + t * dx, ay + t * dy
    cx, cy, ux, uy, vx, vy, hx, hy = core
    a = min(max((x - cx) * ux + (y - cy) * uy, -hx), hx)
    b = min(max((x - cx) * vx + (y - cy) * vy, -hy), hy)
    return cx + a * ux + b * vx, cy + a * uy + b * vy


def _planar_closest_points(
    planar_a: _Planar, planar_b: _Planar, height: float
) -> tuple[float, float, float, float, float] | None:
    """The closest points ``(x_a, y_a, x_b, y_b, z)`` of two solids on the ground plane (:func:`_on_ground_plane`),
    or None (see :func:`planar_witness_points`); ``height``: the z where both span heights."""
    kind_a, core_a, vertices_a, radius_a, lo_a, hi_a = planar_a
    kind_b, core_b, vertices_b, radius_b, lo_b, hi_b = planar_b
    if max(lo_a, lo_b) > min(hi_a, hi_b) or (lo_a == hi_a and lo_b == hi_b and lo_a != lo_b):
        return None  # no height in common, or two flat solids at different heights
    if lo_a == hi_a:
        z = lo_a
    elif lo_b == hi_b:
        z = lo_b
    else:
        z = min(max(min(max(height, lo_a), hi_a), lo_b), hi_b)
    best = math.inf
    for x, y in vertices_a:
        bx, by = _onto_core(kind_b, core_b, x, y)
        squared = (x - bx) ** 2 + (y - by) ** 2
        if squared < best:
            best, ax, ay, cx, cy = squared, x, y, bx, by
    for x, y in vertices_b:
        px, py = _onto_core(kind_a, core_a, x, y)
        squared = (px - x) ** 2 + (py - y) ** 2
        if squared < best:
            best, ax, ay, cx, cy = squared, px, py, x, y
    gap = math.sqrt(best)
    if not gap > radius_a + radius_b:
        return None
    nx, ny = (ax - cx) / gap, (ay - cy) / gap
    if kind_a != "point" and kind_b != "point":
        # A closest pair of the cores where neither is a point (whose projection is the distance itself): every
        # vertex of a on its side of the gap along n, every vertex of b on its own (else the cores cross).
        slack = LEVEL_TOLERANCE * (1.0 + abs(ax) + abs(ay))
        side_a, side_b = nx * ax + ny * ay - slack, nx * cx + ny * cy + slack
        for x, y in vertices_a:
            if nx * x + ny * y < side_a:
                return None
        for x, y in vertices_b:
            if nx * x + ny * y > side_b:
                return None
    return ax - radius_a * nx, ay - radius_a * ny, cx + radius_b * nx, cy + radius_b * ny, z


def planar_witness_points(
    shape_a: Shape, pose_a: RigidTransform, shape_b: Shape, pose_b: RigidTransform, point_b: np.ndarray
) -> tuple[np.ndarray, np.ndarray] | None:
    """:func:`refined_witness_points` in closed form where the pair reduces to the ground plane, else None.

    Where one solid is an upright box or cylinder and the other an upright box or cylinder whose heights
    overlap its own, or a horizontal capsule or a ball at a height it spans (the planar robot's primitives
    beside upright obstacles), the distance of the two is that of their planar cores less their radii, and
    the closest points of two disjoint convex polygons include a vertex of one of them: the nearest of the
    vertices' projections onto the other core, checked to be separated along the normal. The height is the
    flat solid's, else that of ``point_b`` brought into both solids' heights, as the alternating projections
    leave it. None where the cores are not separated by more than the radii (the alternating projections
    decide)."""
    planar_a = _on_ground_plane(shape_a, pose_a.GetAsMatrix34().tolist())
    if planar_a is None:
        return None
    planar_b = _on_ground_plane(shape_b, pose_b.GetAsMatrix34().tolist())
    if planar_b is None:
        return None
    found = _planar_closest_points(planar_a, planar_b, float(point_b[2]))
    if found is None:
        return None
    ax, ay, bx, by, z = found
    return np.array([ax, ay, z]), np.array([bx, by, z])


def witness_points(
    shape_a: Shape, pose_a: RigidTransform, shape_b: Shape, pose_b: RigidTransform, point_b: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The closest points of two disjoint convex solids: :func:`planar_witness_points` where the pair reduces
    to the ground plane, else :func:`refined_witness_points` (the plain form, equal to rounding)."""
    found = planar_witness_points(shape_a, pose_a, shape_b, pose_b, point_b)
    return refined_witness_points(shape_a, pose_a, shape_b, pose_b, point_b) if found is None else found


class AnchoredWitnessPoints:
    """:func:`witness_points` of a moving solid ``shape_a`` and a solid ``shape_b`` anchored at ``pose_b``
    (``X_WB``), what does not move read once here: a's kind and sizes, b's pose and its planar form
    (:func:`planar_witness_points`). The robot-obstacle pairs' hot path; equal to :func:`refined_witness_points`
    to rounding (tests hold it)."""

    def __init__(self, shape_a: Shape, shape_b: Shape, pose_b: RigidTransform) -> None:
        self._shape_a, self._shape_b, self._pose_b = shape_a, shape_b, pose_b
        self._form_a = _ground_plane_form(shape_a)
        self._rows_b = pose_b.GetAsMatrix34().tolist()
        self._planar_b = _on_ground_plane(shape_b, self._rows_b)

    def __call__(self, pose_a: RigidTransform, p_b: np.ndarray) -> tuple[Point, Point, float, Point] | None:
        """The closest points ``(on_a, on_b)`` (world, m), their distance (m) and the unit normal from b to a, each
        point and the normal as three floats, at a's pose ``X_WA``; ``p_b``: a point of b near its witness point,
        in b's frame (Drake's ``p_BCb``). None where the projections meet (the solids touch: no normal)."""
        (r00, r01, r02, px), (r10, r11, r12, py), (r20, r21, r22, pz) = self._rows_b
        x, y, z = p_b.tolist()
        height = r20 * x + r21 * y + r22 * z + pz
        if self._planar_b is not None:
            planar_a = self._form_a(pose_a.GetAsMatrix34().tolist())
            found = None if planar_a is None else _planar_closest_points(planar_a, self._planar_b, height)
            if found is not None:
                ax, ay, bx, by, level = found
                gx, gy = ax - bx, ay - by
                distance = math.sqrt(gx * gx + gy * gy)
                return (ax, ay, level), (bx, by, level), distance, (gx / distance, gy / distance, 0.0)
        point_b = np.array([r00 * x + r01 * y + r02 * z + px, r10 * x + r11 * y + r12 * z + py, height])
        on_a, on_b = refined_witness_points(self._shape_a, pose_a, self._shape_b, self._pose_b, point_b)
        gap = (on_a - on_b).tolist()
        distance = math.sqrt(gap[0] * gap[0] + gap[1] * gap[1] + gap[2] * gap[2])
        if distance == 0.0:
            return None
        normal = (gap[0] / distance, gap[1] / distance, gap[2] / distance)
        return tuple(on_a.tolist()), tuple(on_b.tolist()), distance, normal


#: The colours of the illustration role: the robot's primitives and the obstacles.
ROBOT_COLOUR = Rgba(0.2, 0.4, 0.8, 1.0)
OBSTACLE_COLOUR = Rgba(0.55, 0.35, 0.2, 1.0)


@dataclass(frozen=True)
class RegisteredScene:
    """What :func:`register_scene` registered: the source, the frames (body, link 1..n), the robot's
    primitives (with their geometry ids, in order) and the obstacles' geometry ids."""

    source_id: object
    frames: tuple
    primitives: tuple[CollisionPrimitive, ...]
    robot_ids: tuple[GeometryId, ...]
    obstacle_ids: tuple[GeometryId, ...]

    def frame_pose_vector(
        self, robot: RoverArm, q: np.ndarray, poses: FramePoseVector | None = None
    ) -> FramePoseVector:
        """The frames' poses at ``q`` (into ``poses`` when given)."""
        poses = FramePoseVector() if poses is None else poses
        for frame, pose in zip(self.frames, frame_poses(robot, q), strict=True):
            poses.set_value(frame, pose)
        return poses


def _instance(pose: RigidTransform, shape: Shape, name: str, colour: Rgba) -> GeometryInstance:
    instance = GeometryInstance(pose, shape, name)
    instance.set_proximity_properties(ProximityProperties())
    illustration = IllustrationProperties()
    illustration.AddProperty("phong", "diffuse", colour)
    instance.set_illustration_properties(illustration)
    return instance


def register_scene(
    scene_graph: SceneGraph,
    robot: RoverArm,
    geometry: CollisionGeometry,
    obstacles: Sequence[Obstacle],
    self_pairs: Sequence[tuple[int, int]] = (),
) -> RegisteredScene:
    """Register the robot's primitives on frames of a new source ``rover_arm`` and the obstacles as anchored
    geometry, with the proximity and illustration roles; the robot's own pairs are filtered out but those
    of ``self_pairs`` (primitive indices: the self-collision pairs, :func:`self_collision_pairs`)."""
    primitives = tuple(collision_primitives(robot, geometry))
    source_id = scene_graph.RegisterSource("rover_arm")
    names = frame_names(robot)
    frames = tuple(scene_graph.RegisterFrame(source_id, GeometryFrame(name)) for name in names)
    robot_ids = tuple(
        scene_graph.RegisterGeometry(
            source_id, frames[p.frame], _instance(p.pose_in_frame, p.shape, p.name, ROBOT_COLOUR)
        )
        for p in primitives
    )
    obstacle_ids = tuple(
        scene_graph.RegisterAnchoredGeometry(source_id, _instance(o.pose, o.shape, o.name, OBSTACLE_COLOUR))
        for o in obstacles
    )
    declaration = CollisionFilterDeclaration().ExcludeWithin(GeometrySet(robot_ids))
    for a, b in self_pairs:
        declaration.AllowBetween(GeometrySet([robot_ids[a]]), GeometrySet([robot_ids[b]]))
    scene_graph.collision_filter_manager().Apply(declaration)
    return RegisteredScene(source_id, frames, primitives, robot_ids, obstacle_ids)


def nearest_pair_at(
    robot: RoverArm, geometry: CollisionGeometry, obstacles: Sequence[Obstacle], q: np.ndarray
) -> tuple[float, str, str]:
    """The smallest signed distance (m) between the robot at ``q`` and the obstacles, from a SceneGraph of
    its own, with the primitive's and the obstacle's names (``inf`` and empty names without obstacles)."""
    scene_graph = SceneGraph()
    scene = register_scene(scene_graph, robot, geometry, obstacles)
    context = scene_graph.CreateDefaultContext()
    scene_graph.get_source_pose_port(scene.source_id).FixValue(context, scene.frame_pose_vector(robot, q))
    query = scene_graph.get_query_output_port().Eval(context)
    names = {gid: p.name for gid, p in zip(scene.robot_ids, scene.primitives, strict=True)}
    names.update({gid: o.name for gid, o in zip(scene.obstacle_ids, obstacles, strict=True)})
    best = (math.inf, "", "")
    for pair in query.ComputeSignedDistancePairwiseClosestPoints(math.inf):
        robot_id, other = (pair.id_A, pair.id_B) if pair.id_A in scene.robot_ids else (pair.id_B, pair.id_A)
        if pair.distance < best[0]:
            best = (pair.distance, names[robot_id], names[other])
    return best


def self_collision_pairs(
    robot: RoverArm, geometry: CollisionGeometry, q: np.ndarray, clearance: float
) -> tuple[tuple[int, int], ...]:
    """The robot's own pairs of primitives (indices) whose signed distance is watched: of an arm of a model
    file, the shapes of links that a controlled joint moves against each other and that no joint joins
    (:func:`~roverarm_drake.model.file_collision.moving_link_pairs`), and farther apart than ``clearance``
    (m) at ``q`` (the start; nearer pairs, a conservative box beside the next link's, are left out, as an
    SRDF's disabled pairs). None of the planar robot (its links meet at their joints)."""
    file_arm = _file_arm(robot)
    if file_arm is None:
        return ()
    primitives = collision_primitives(robot, geometry)
    links = set(moving_link_pairs(file_arm, frame_names(robot)))
    candidates = [
        (a, b)
        for a in range(len(primitives))
        for b in range(a + 1, len(primitives))
        if tuple(sorted((primitives[a].frame, primitives[b].frame))) in links
    ]
    scene_graph = SceneGraph()
    scene = register_scene(scene_graph, robot, geometry, (), candidates)
    context = scene_graph.CreateDefaultContext()
    scene_graph.get_source_pose_port(scene.source_id).FixValue(context, scene.frame_pose_vector(robot, q))
    query = scene_graph.get_query_output_port().Eval(context)
    index = {gid: k for k, gid in enumerate(scene.robot_ids)}
    kept = []
    for pair in query.ComputeSignedDistancePairwiseClosestPoints(math.inf):
        if pair.distance > clearance:
            kept.append(tuple(sorted((index[pair.id_A], index[pair.id_B]))))
    return tuple(sorted(kept))
