"""The collision geometry of a model file's arm (a URDF's links' ``<collision>`` elements) as Drake primitives.

Drake's proximity engine takes spheres, boxes, cylinders, capsules and ``.obj`` / ``.vtk`` / ``.gltf``
meshes (as their convex hulls), not the ``.stl`` and ``.dae`` meshes that robot files such as TIAGo's
use for their links. Every ``<mesh>`` (whatever its format) therefore becomes a box: the minimum-volume
oriented bounding box of its vertices (``trimesh``, the robots extra; ``.dae`` files need ``pycollada``),
posed in the link's frame. A box rather than the mesh's convex hull because Drake computes the signed
distance of two boxes and of a sphere and a box in closed form, so that the witness points of a box
link beside a box obstacle are exact and their Jacobian rows are the distance's gradient, and because
the box's nearest point is closed-form for the refinement of the other pairs
(:func:`~roverarm_drake.model.collision.refined_witness_points`); a hull would leave every pair to GJK.
The box is conservative: it holds the mesh. ``<box>``, ``<cylinder>`` and ``<sphere>`` elements are kept
as they are (a URDF cylinder's axis is its z axis, as Drake's).

Only URDF files: an SDFormat model has no collision geometry here.
"""

from __future__ import annotations

import os
import weakref
import xml.etree.ElementTree as ElementTree
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pydrake.geometry import Box, Cylinder, Shape, Sphere
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant

from roverarm_drake.model.multibody_arm import PACKAGE_SCHEME, MultibodyArm


@dataclass(frozen=True)
class LinkShape:
    """One collision shape of a link: its name, its Drake shape, the link (a frame of the model) and its
    pose in the link's frame; ``mesh`` is the mesh file a box replaced (None for a primitive of the file)."""

    name: str
    shape: Shape
    link: str
    pose_in_link: RigidTransform
    mesh: str | None = None


def _floats(text: str | None, count: int, default: float = 0.0) -> list[float]:
    values = [float(v) for v in (text or "").split()] or [default] * count
    if len(values) != count:
        raise ValueError(f"model_file: expected {count} numbers in a <collision> element, got {text!r}")
    return values


def _mesh_path(reference: str, folder: Path | None, parser: Parser) -> Path:
    if reference.startswith(PACKAGE_SCHEME):
        package, _, rest = reference.removeprefix(PACKAGE_SCHEME).partition("/")
        if not parser.package_map().Contains(package):
            raise ValueError(f"model_file: collision mesh {reference!r}: no package {package!r}")
        return Path(parser.package_map().GetPath(package)) / rest
    if reference.startswith("file://"):
        return Path(reference.removeprefix("file://"))
    if folder is None:
        raise ValueError(f"model_file: collision mesh {reference!r} is a relative path in model text")
    return folder / reference


def mesh_bounding_box(path: Path, scale: np.ndarray) -> tuple[Box, RigidTransform]:
    """The minimum-volume oriented bounding box of the mesh file's vertices (scaled by ``scale``) and its
    pose in the mesh's frame.

    Raises:
        ValueError: the file does not load (one line naming it).
    """
    import trimesh  # the robots extra

    try:
        mesh = trimesh.load(os.fspath(path), force="mesh")
    except (ImportError, ValueError, OSError) as error:
        raise ValueError(f"model_file: collision mesh {os.fspath(path)!r} does not load: {error}") from None
    vertices = np.asarray(mesh.vertices, float) * scale
    transform, extents = trimesh.bounds.oriented_bounds(vertices)
    # oriented_bounds gives the transform that moves the points into the box's frame: its inverse poses the box.
    return Box(*np.maximum(extents, 1e-6)), RigidTransform(np.linalg.inv(transform))


_CACHE: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def link_shapes(arm: MultibodyArm) -> tuple[LinkShape, ...]:
    """Every ``<collision>`` shape of the arm's model file, in the file's order, meshes replaced by their
    bounding boxes (made once per arm). A shape's name is its link's, with ``_<k>`` from 0 where a link has
    several.

    Raises:
        ValueError: the model is no URDF, a collision geometry of another kind, a mesh that does not load.
    """
    cached = _CACHE.get(arm)
    if cached is not None:
        return cached
    text, file_type, folder = arm.model_source()
    if file_type != "urdf":
        raise ValueError(f"obstacles: a model arm's collision geometry is read from URDF files, got {file_type!r}")
    parser = Parser(MultibodyPlant(0.0))
    arm.add_packages(parser)
    found: list[tuple[str, Shape, RigidTransform, str | None]] = []
    for link in ElementTree.fromstring(text).iter("link"):
        for collision in link.findall("collision"):
            origin = collision.find("origin")
            xyz = _floats(None if origin is None else origin.get("xyz"), 3)
            rpy = _floats(None if origin is None else origin.get("rpy"), 3)
            pose = RigidTransform(RollPitchYaw(rpy), xyz)
            geometry = collision.find("geometry")
            element = None if geometry is None or len(geometry) == 0 else geometry[0]
            kind = None if element is None else element.tag
            mesh = None
            if kind == "box":
                shape = Box(*_floats(element.get("size"), 3))
            elif kind == "cylinder":
                shape = Cylinder(float(element.get("radius")), float(element.get("length")))
            elif kind == "sphere":
                shape = Sphere(float(element.get("radius")))
            elif kind == "mesh":
                mesh = element.get("filename", "")
                scale = np.array(_floats(element.get("scale"), 3, 1.0))
                shape, in_mesh = mesh_bounding_box(_mesh_path(mesh, folder, parser), scale)
                pose = pose @ in_mesh
            else:
                raise ValueError(f"model_file: link {link.get('name')!r} has a collision geometry {kind!r}")
            found.append((link.get("name"), shape, pose, mesh))
    counts: dict[str, int] = {}
    for name, *_ in found:
        counts[name] = counts.get(name, 0) + 1
    seen: dict[str, int] = {}
    shapes = []
    for name, shape, pose, mesh in found:
        arm.check_frame(name, "model_file")
        index = seen[name] = seen.get(name, -1) + 1
        shapes.append(LinkShape(name if counts[name] == 1 else f"{name}_{index}", shape, name, pose, mesh))
    result = tuple(shapes)
    _CACHE[arm] = result
    return result


def moving_link_pairs(arm: MultibodyArm, links: list[str]) -> list[tuple[int, int]]:
    """The pairs ``(i, j)``, ``i < j``, of ``links`` (frames of the model, by index) that a controlled joint
    moves against each other and that no joint joins directly (non-adjacent): the candidates of
    self-collision. Links welded together, or moved only by held joints, keep their distance."""
    plant = arm.plant
    parent: dict[int, tuple[int, str]] = {}
    for index in plant.GetJointIndices():
        joint = plant.get_joint(index)
        parent[int(joint.child_body().index())] = (int(joint.parent_body().index()), joint.name())
    controlled = set(arm.joint_names)
    bodies = [int(plant.GetFrameByName(name).body().index()) for name in links]

    def controlled_above(body: int) -> set[str]:
        found = set()
        while body in parent:
            body, joint = parent[body]
            found |= {joint} & controlled
        return found

    above = [controlled_above(body) for body in bodies]
    pairs = []
    for i in range(len(links)):
        for j in range(i + 1, len(links)):
            adjacent = parent.get(bodies[i], (None,))[0] == bodies[j] or parent.get(bodies[j], (None,))[0] == bodies[i]
            if above[i] != above[j] and not adjacent:
                pairs.append((i, j))
    return pairs
