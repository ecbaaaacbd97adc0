"""An arm whose kinematics come from a Drake ``MultibodyPlant``: any arm of a URDF or SDFormat model.

:class:`MultibodyArm` is an :class:`~roverarm_drake.model.arm.ArmKinematics`: it parses the model
with pydrake's ``Parser`` into a ``MultibodyPlant`` of the arm alone (no ``SceneGraph``), welds the
arm's base frame B to that plant's world, locks every joint that is not controlled at a given
position, and reads the tip's pose and Jacobian from the plant. The base frame sits on the rover at
the mount pose ``X_PB``; the rover's planar pose ``[x_P, y_P, phi]`` is the transform ``X_WP`` of P
in the world, so the tip E is at ``p_WE = p_WP + R_WP (p_PB + R_PB p_BE)``.

The Jacobian with respect to ``q = [base coordinates, controlled joints]`` has the base columns of
composing the planar pose (``x_P``, ``y_P``: the unit x and y vectors; ``phi``: ``z x (p_WE - p_WP)``;
any further base coordinate of the drive: zero) and the joint columns of the plant's
``CalcJacobianTranslationalVelocity`` with respect to ``qdot`` at the controlled joints, turned into
the world by ``R_WB = R_WP R_PB``.

Scalars: float ``q`` uses the float plant, object arrays of ``AutoDiffXd`` its ``ToAutoDiffXd()``
conversion, each with its own context made once. ``Expression`` is not supported (a symbolic
``MultibodyPlant`` would be a third conversion; the kinematic plant's ``ToSymbolic()`` does not reach
the arm). An instance is not thread-safe: its contexts are set at every call.

:func:`planar_arm_urdf` writes the paper's n-link planar arm as URDF text.
"""

from __future__ import annotations

import contextlib
import functools
import importlib.metadata
import itertools
import logging
import math
import operator
import os
import xml.etree.ElementTree as ElementTree
from collections.abc import Callable, Collection, Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pydrake.autodiffutils import AutoDiffXd
from pydrake.math import RigidTransform
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import FrameIndex, JacobianWrtVariable

from roverarm_drake.model.arm import TIP_TASKS, TipTask
from roverarm_drake.model.layout import Layout
from roverarm_drake.model.rotations import rotation_vector_of_rows, swing_entries, swing_rate_rows

#: Joint types a controlled joint may have (Drake's ``Joint.type_name()``): single-DOF, ``qdot = v``.
CONTROLLED_JOINT_TYPES = ("revolute", "prismatic")
#: At most this many names are listed in a refusal.
_LISTED_NAMES = 24

__all__ = ["CONTROLLED_JOINT_TYPES", "TIP_TASKS", "JointLimits", "MultibodyArm", "TipTask", "planar_arm_urdf"]


@dataclass(frozen=True)
class JointLimits:
    """Lower and upper limits of the controlled joints, one entry a joint (rad or m, rad/s or m/s;
    infinite where the model gives none)."""

    lower: np.ndarray
    upper: np.ndarray


def _listed(names: Sequence[str]) -> str:
    shown = ", ".join(names[:_LISTED_NAMES])
    more = len(names) - _LISTED_NAMES
    return f"{shown}, ... ({more} more)" if more > 0 else shown or "(none)"


def _first_line(error: Exception) -> str:
    text = str(error).strip()
    return text.splitlines()[0] if text else type(error).__name__


def _frozen(array: np.ndarray) -> np.ndarray:
    array.setflags(write=False)
    return array


def installed_packages() -> dict[str, Path]:
    """The model packages of installed Python distributions, by ``package://`` name: ``example-robot-data``
    (its robots, TIAGo and the Panda among them, under ``robots/``) when that distribution is installed.

    Found through ``importlib.metadata`` where the distribution installed its files; a package whose folder
    is missing is left out.
    """
    packages = {}
    for distribution, package, folder in _PYTHON_MODEL_PACKAGES:
        try:
            root = Path(importlib.metadata.distribution(distribution).locate_file(folder))
        except importlib.metadata.PackageNotFoundError:
            continue
        if root.is_dir():
            packages[package] = root
    return packages


#: ``(distribution, package name, folder in the distribution)`` of the model packages :func:`installed_packages`
#: registers: its URDFs name their meshes ``package://example-robot-data/robots/...``.
_PYTHON_MODEL_PACKAGES = (("example-robot-data", "example-robot-data", "cmeel.prefix/share/example-robot-data"),)
#: The URL scheme of a model file in a package.
PACKAGE_SCHEME = "package://"


@contextlib.contextmanager
def _collected_parser_warnings() -> Iterator[list[str]]:
    """The parser's warnings (tags of the file Drake ignores), kept in a list rather than logged."""
    collected: list[str] = []

    def keep(record: logging.LogRecord) -> bool:
        if record.levelno == logging.WARNING:
            collected.append(record.getMessage())
            return False
        return True

    logger = logging.getLogger("drake")
    logger.addFilter(keep)
    try:
        yield collected
    finally:
        logger.removeFilter(keep)


def _add_packages(parser: Parser, packages: Mapping[str, str | os.PathLike] | None) -> None:
    """Register ``packages`` (name -> folder), then the :func:`installed_packages` not named there."""
    package_map = parser.package_map()
    for name, path in (packages or {}).items():
        if not Path(path).is_dir():
            raise ValueError(f"packages: {name!r} -> {os.fspath(path)!r} is not a folder")
        package_map.Add(name, os.fspath(path))
    for name, path in installed_packages().items():
        if not package_map.Contains(name):
            package_map.Add(name, os.fspath(path))


def _load_model(
    model_file: str | os.PathLike | None,
    model_text: str | None,
    file_type: str | None,
    packages: Mapping[str, str | os.PathLike] | None,
) -> tuple[MultibodyPlant, Callable[[], list], Path | None]:
    """A float plant, the function that adds the model to it (parsed when called) and the model's file
    (None for model text)."""
    plant = MultibodyPlant(time_step=0.0)
    parser = Parser(plant)
    _add_packages(parser, packages)
    package_map = parser.package_map()
    if (model_file is None) == (model_text is None):
        raise ValueError("model: give either model_file or model_text (with its file_type)")
    if model_text is not None:
        if file_type is None:
            raise ValueError("file_type: model text needs its file type, 'urdf' or 'sdf'")
        return plant, lambda: parser.AddModelsFromString(model_text, file_type), None
    if isinstance(model_file, str) and model_file.startswith(PACKAGE_SCHEME):
        package = model_file.removeprefix(PACKAGE_SCHEME).split("/", 1)[0]
        if not package_map.Contains(package):
            known = _listed(sorted(name for name in package_map.GetPackageNames() if "drake" not in name))
            installable = {name: distribution for distribution, name, _ in _PYTHON_MODEL_PACKAGES}
            hint = (
                f"install it with pip install {installable[package]}, the robots extra"
                if package in installable
                else f"known packages: {known}"
            )
            raise ValueError(f"model_file: {model_file!r}: no package {package!r} ({hint})")
        path = Path(package_map.GetPath(package)) / model_file.removeprefix(PACKAGE_SCHEME).partition("/")[2]
        if not path.is_file():
            raise ValueError(f"model_file: {model_file!r} is not a file of package {package!r} ({path.parent})")
    else:
        path = Path(model_file)
    if not path.is_file():
        raise ValueError(f"model_file: {os.fspath(model_file)!r} is not a file")
    return plant, lambda: parser.AddModels(os.fspath(path)), path


#: Drake's XML namespace in URDF and SDFormat files (``drake:`` tags), kept as ``drake:`` when rewritten.
DRAKE_NAMESPACE = "http://drake.mit.edu"


def physical_model_text(text: str, file_type: str, folder: Path | None, keep_collisions: Collection[str] = ()) -> str:
    """The model text ``text`` (``"urdf"`` or ``"sdf"``) without what the physical rover leaves out.

    The physical rover carries the arm without collision geometry and holds every uncontrolled joint on
    its own: each link's ``<collision>`` elements (but those of the links named in ``keep_collisions``),
    every ``<mimic>`` element (a joint that follows another) and every URDF ``<transmission>`` (the actuators
    Drake's parser would add: the rover adds its own servos) are dropped. Mesh files given by paths (a
    URDF ``<mesh filename>``, an SDFormat ``<uri>``) become ``file://`` URLs, relative ones against ``folder``,
    the model file's folder, since the text is parsed from a string.

    Raises:
        ValueError: the text is not XML (one line).
    """
    ElementTree.register_namespace("drake", DRAKE_NAMESPACE)
    try:
        root = ElementTree.fromstring(text)
    except ElementTree.ParseError as error:
        raise ValueError(f"model_file: not readable as XML: {error}") from None
    for parent in root.iter():
        for child in list(parent):
            collision = child.tag == "collision" and parent.tag == "link"
            if (collision and parent.get("name") not in keep_collisions) or child.tag in ("mimic", "transmission"):
                parent.remove(child)
    if folder is not None:

        def absolute(reference: str) -> str:  # a file:// URL: Drake takes no bare path in a string's model
            if "://" in reference:
                return reference
            return (folder / reference).resolve().as_uri()

        for mesh in root.iter("mesh"):
            if file_type == "urdf" and mesh.get("filename"):
                mesh.set("filename", absolute(mesh.get("filename")))
            for uri in mesh.iter("uri"):
                if uri.text:
                    uri.text = absolute(uri.text.strip())
    return ElementTree.tostring(root, encoding="unicode")


class MultibodyArm:
    """The kinematics of an arm of a URDF or SDFormat model, mounted on the rover at P.

    Args:
        model_file: a ``.urdf`` or ``.sdf`` file, a path or a ``package://name/..`` URL (``package://`` URLs, this
            one and those inside the model, are resolved through the parser's ``PackageMap``, with ``packages``
            and :func:`installed_packages` added); None with ``model_text``.
        base_frame: the frame B of the arm that is mounted on the rover (welded to the arm plant's world).
        tip_frame: the frame T of the tip.
        joints: the controlled joints, by name, in the order of ``q``'s arm coordinates (from the base
            to the tip: :attr:`reach` follows this order); each a single-DOF revolute or prismatic joint.
        model_text: the model as text instead of a file (with ``file_type``).
        file_type: ``"urdf"`` or ``"sdf"``, for ``model_text``.
        packages: package name -> folder, added to the parser's ``PackageMap`` (before the
            :func:`installed_packages`, so a name given here wins).
        tip_offset: the tool point E in the tip frame, ``p_TE`` (m); the tip frame's origin when None.
        locked: positions of joints that are not controlled, by name (rad or m; a multi-DOF joint's
            whole position vector); every other single-DOF joint is locked at 0 and a multi-DOF joint
            at its default position.
        mount: ``X_PB``, the pose of the base frame in the rover frame at P; the identity when None.
        tip_task: the end-effector task, a key of :data:`TIP_TASKS` (``"planar_position"``: the
            tip's world x, y; ``"position"``: x, y, z; ``"pose"``: x, y, z and the tip frame's world
            orientation as a rotation vector; ``"position_and_axis"``: x, y, z and the world direction of the
            approach axis ``tip_axis``, two entries).
        tip_axis: the approach axis ``a_T`` in the tip frame of a ``"position_and_axis"`` task (normalised;
            the tip frame's z axis when None); refused with another task.

    Attributes:
        num_joints: the controlled joints n.
        tip_dimension: rows of the end-effector task.
        joint_names: the controlled joints' names.
        joint_types: their Drake joint types (``"revolute"``, ``"prismatic"``).
        joint_position_limits, joint_velocity_limits: their limits from the model (:class:`JointLimits`).
        plant, autodiff_plant: the arm's finalized float plant and its ``ToAutoDiffXd()`` conversion.
        parse_warnings: the parser's warnings about the model (parts of the file Drake ignores), kept here
            rather than logged.

    Raises:
        ValueError: one line naming the argument: a model that does not parse, an unknown frame or
            joint (listing the model's names), a controlled joint that is not single-DOF revolute or
            prismatic, a locked position of the wrong size, an unknown ``tip_task``.
    """

    def __init__(
        self,
        model_file: str | os.PathLike | None,
        base_frame: str,
        tip_frame: str,
        joints: Sequence[str],
        *,
        model_text: str | None = None,
        file_type: str | None = None,
        packages: Mapping[str, str | os.PathLike] | None = None,
        tip_offset: Sequence[float] | np.ndarray | None = None,
        locked: Mapping[str, float | Sequence[float]] | None = None,
        mount: RigidTransform | None = None,
        tip_task: str = "planar_position",
        tip_axis: Sequence[float] | np.ndarray | None = None,
    ) -> None:
        if tip_task not in TIP_TASKS:
            raise ValueError(f"tip_task: {tip_task!r} is not one of {', '.join(TIP_TASKS)}")
        self.tip_task = TIP_TASKS[tip_task] if tip_axis is None else TIP_TASKS[tip_task].with_axis(tip_axis)
        self.tip_dimension = self.tip_task.dimension
        plant, add_models, path = _load_model(model_file, model_text, file_type, packages)
        self._source = (path, model_text, file_type, dict(packages or {}))
        try:
            with _collected_parser_warnings() as warnings:
                instances = add_models()
        except RuntimeError as error:
            raise ValueError(
                f"{'model_text' if model_text is not None else 'model_file'}: {_first_line(error)}"
            ) from None
        self.parse_warnings = tuple(warnings)
        frames = self._frames_of(plant, instances)
        self._named_frames = frames
        base = self._frame(plant, frames, base_frame, "base_frame")
        tip = self._frame(plant, frames, tip_frame, "tip_frame")
        try:
            mounting = plant.WeldFrames(plant.world_frame(), base)
            plant.Finalize()
        except RuntimeError as error:  # the model already joins the base frame's link to the world
            raise ValueError(
                f"base_frame: {base_frame!r} cannot be welded to the world: {_first_line(error)}"
            ) from None
        self.plant = plant
        self.base_frame_name, self.tip_frame_name = base_frame, tip_frame

        named_joints = self._joints_of(plant, instances, mounting.index())
        joints = list(joints)
        if not joints:
            raise ValueError("joints: name at least one controlled joint")
        if len(set(joints)) != len(joints):
            raise ValueError(f"joints: each joint once, got {joints}")
        controlled = []
        for name in joints:
            joint = named_joints.get(name)
            if joint is None:
                raise ValueError(
                    f"joints: {name!r} is not a joint of the model; its joints: {_listed(list(named_joints))}"
                )
            if joint.type_name() not in CONTROLLED_JOINT_TYPES or joint.num_positions() != 1:
                raise ValueError(
                    f"joints: {name!r} is a {joint.type_name()} joint; a controlled joint must be a "
                    f"single-DOF {' or '.join(CONTROLLED_JOINT_TYPES)} joint"
                )
            controlled.append(joint)
        self.joint_names = tuple(joints)
        self.joint_types = tuple(joint.type_name() for joint in controlled)
        self.num_joints = len(controlled)
        self._position_indices = np.array([joint.position_start() for joint in controlled], dtype=int)

        # The plant's positions: the defaults, the locked joints at theirs; the controlled ones set per call.
        context = plant.CreateDefaultContext()
        positions = plant.GetPositions(context).copy()
        for joint in named_joints.values():
            if joint.num_positions() == 1 and joint.name() not in self.joint_names:
                positions[joint.position_start()] = 0.0
        for name, value in (locked or {}).items():
            joint = named_joints.get(name)
            if joint is None:
                raise ValueError(
                    f"locked: {name!r} is not a joint of the model; its joints: {_listed(list(named_joints))}"
                )
            if name in self.joint_names:
                raise ValueError(f"locked: {name!r} is also among the controlled joints")
            value = np.atleast_1d(np.asarray(value, float))
            if value.shape != (joint.num_positions(),) or not np.all(np.isfinite(value)):
                raise ValueError(
                    f"locked: {name!r} ({joint.type_name()}) takes {joint.num_positions()} finite position(s), "
                    f"got {value.tolist()}"
                )
            positions[joint.position_start() : joint.position_start() + joint.num_positions()] = value
        self._positions = _frozen(positions)
        #: Every joint that is not controlled, by name: its held position (rad or m; a multi-DOF joint's vector).
        self.held_joint_positions = {
            name: tuple(positions[joint.position_start() : joint.position_start() + joint.num_positions()].tolist())
            for name, joint in named_joints.items()
            if name not in self.joint_names and joint.num_positions() > 0
        }
        self.held_joint_types = {
            name: joint.type_name() for name, joint in named_joints.items() if name in self.held_joint_positions
        }

        offset = np.zeros(3) if tip_offset is None else np.asarray(tip_offset, float)
        if offset.shape != (3,) or not np.all(np.isfinite(offset)):
            raise ValueError(f"tip_offset: three finite numbers p_TE (m), got {np.asarray(tip_offset).tolist()}")
        self.tip_offset = _frozen(offset.copy())
        self.mount = RigidTransform() if mount is None else RigidTransform(mount)
        self._mount_rotation = self.mount.rotation().matrix()
        self._mount_translation = self.mount.translation()

        self.joint_position_limits = JointLimits(
            _frozen(np.array([j.position_lower_limits()[0] for j in controlled])),
            _frozen(np.array([j.position_upper_limits()[0] for j in controlled])),
        )
        self.joint_velocity_limits = JointLimits(
            _frozen(np.array([j.velocity_lower_limits()[0] for j in controlled])),
            _frozen(np.array([j.velocity_upper_limits()[0] for j in controlled])),
        )

        self.autodiff_plant = plant.ToAutoDiffXd()
        self._float = (plant, context, tip)
        self._float_positions = positions.copy()  # the fast path's buffer: only the controlled entries change
        self._float_world = plant.world_frame()
        autodiff_context = self.autodiff_plant.CreateDefaultContext()
        self._autodiff = (self.autodiff_plant, autodiff_context, self.autodiff_plant.get_frame(tip.index()))
        self._autodiff_offset = np.array([AutoDiffXd(v) for v in offset], dtype=object)
        self.reach = self._zero_posture_reach(controlled)

    def add_to_plant(self, plant: MultibodyPlant, keep_collisions: Collection[str] = ()) -> list:
        """Parse this arm's model into ``plant`` (a rover's, with its ``SceneGraph``) as
        :func:`physical_model_text` has it: no collision geometry (but the links' in ``keep_collisions``),
        no joint following another.

        Returns:
            The model instances added.

        Raises:
            ValueError: one line naming ``model_file`` (or ``model_text``): the model does not parse there,
                a mesh file that does not load among them.
        """
        path, text, file_type, packages = self._source
        field = "model_text" if path is None else "model_file"
        if path is not None:
            text, file_type = path.read_text(), path.suffix.removeprefix(".").lower()
        if file_type not in ("urdf", "sdf"):
            raise ValueError(f"{field}: the physical rover reads .urdf and .sdf files, got {file_type!r}")
        parser = Parser(plant)
        _add_packages(parser, packages)
        physical = physical_model_text(text, file_type, None if path is None else path.parent, keep_collisions)
        try:
            with _collected_parser_warnings():
                return parser.AddModelsFromString(physical, file_type)
        except RuntimeError as error:
            raise ValueError(f"{field}: {_first_line(error)}") from None

    @classmethod
    def from_text(cls, model_text: str, file_type: str, base_frame: str, tip_frame: str, joints, **options):
        """The arm of a model given as text (``file_type`` ``"urdf"`` or ``"sdf"``); ``options`` as for the
        constructor."""
        return cls(None, base_frame, tip_frame, joints, model_text=model_text, file_type=file_type, **options)

    def __repr__(self) -> str:
        return (
            f"MultibodyArm(base_frame={self.base_frame_name!r}, tip_frame={self.tip_frame_name!r}, "
            f"joints={list(self.joint_names)}, tip_task={self.tip_task.name!r})"
        )

    @staticmethod
    def _frames_of(plant: MultibodyPlant, instances) -> dict[str, object]:
        """The frames of the parsed model instances by name (and by scoped name)."""
        frames: dict[str, object] = {}
        for index in range(plant.num_frames()):
            frame = plant.get_frame(FrameIndex(index))
            if frame.model_instance() in instances and not frame.name().startswith("__"):
                frames.setdefault(frame.name(), frame)
                frames[frame.scoped_name().get_full()] = frame
        return frames

    @staticmethod
    def _frame(plant: MultibodyPlant, frames: dict[str, object], name: str, field: str):
        frame = frames.get(name)
        if frame is None:
            # The links' frames first, then the model's other frames (and those Drake adds for its joints).
            names = sorted((n for n in frames if "::" not in n), key=lambda n: not frames[n].is_body_frame())
            raise ValueError(f"{field}: {name!r} is not a frame of the model; its frames: {_listed(names)}")
        return frame

    @staticmethod
    def _joints_of(plant: MultibodyPlant, instances, mounting) -> dict[str, object]:
        """The joints of the parsed model instances by name (with the free bodies' floating joints), without
        the weld of the base frame to the world."""
        joints = {}
        for index in plant.GetJointIndices():
            joint = plant.get_joint(index)
            if joint.model_instance() in instances and index != mounting:
                joints.setdefault(joint.name(), joint)
        return joints

    def _zero_posture_reach(self, controlled) -> float:
        """Sum of the distances P -> joint 1 -> ... -> joint n -> tip at the zero posture (m)."""
        plant, context, tip = self._float
        plant.SetPositions(context, self._positions)
        points = [np.zeros(3)]
        for joint in controlled:
            points.append(self.mount @ joint.frame_on_child().CalcPoseInWorld(context).translation())
        points.append(self.mount @ (tip.CalcPoseInWorld(context) @ self.tip_offset))
        return float(sum(np.linalg.norm(b - a) for a, b in itertools.pairwise(points)))

    def _scalar_parts(self, q: np.ndarray):
        """The plant, its context, the tip frame and the tip offset for ``q``'s scalar type."""
        if q.dtype == np.float64:
            return (*self._float, self.tip_offset)
        if q.dtype == object and any(isinstance(v, AutoDiffXd) for v in q.flat):
            return (*self._autodiff, self._autodiff_offset)
        raise TypeError(
            f"MultibodyArm runs on float and AutoDiffXd arrays, not on {q.dtype} "
            f"({type(q.flat[0]).__name__ if q.size else 'empty'}): Expression is not supported"
        )

    def _set_joints(self, q: np.ndarray, layout: Layout):
        """The plant set at ``q``'s joints: ``(plant, context, tip frame, tip offset)``."""
        plant, context, _, _ = parts = self._scalar_parts(q)
        positions = self._positions.astype(q.dtype)
        if q.dtype == object:
            positions = np.array([v if isinstance(v, AutoDiffXd) else AutoDiffXd(float(v)) for v in positions])
        positions[self._position_indices] = q[layout.arm]
        plant.SetPositions(context, positions)
        return parts

    def _base_pose(self, q: np.ndarray, layout: Layout) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``R_WP``, ``p_WP`` and ``R_WB = R_WP R_PB`` of the rover's planar pose."""
        phi = q[layout.heading]
        cos, sin = np.cos(phi), np.sin(phi)
        zero = 0.0 * cos
        rotation = np.array([[cos, -sin, zero], [sin, cos, zero], [zero, zero, zero + 1.0]])
        position = np.array([q[layout.x], q[layout.y], zero])
        return rotation, position, rotation @ self._mount_rotation

    def base_frame_rotation(self, q: np.ndarray, layout: Layout) -> np.ndarray:
        """``R_WB = R_WP R_PB``: the arm's base frame's world rotation on the rover (3 x 3), of ``q``'s scalar."""
        return self._base_pose(np.asarray(q), layout)[2]

    def tip_pose(self, q: np.ndarray, layout: Layout) -> tuple[np.ndarray, np.ndarray]:
        """``(R_WT, p_WE)``: the tip frame's world rotation and the tool point's world position (m)."""
        q = np.asarray(q)
        _, context, tip, offset = self._set_joints(q, layout)
        pose = tip.CalcPoseInWorld(context).GetAsMatrix34()  # [R_BT | p_BT]: the arm plant's world is B
        rotation, position, base_rotation = self._base_pose(q, layout)
        in_base = pose[:, :3] @ offset + pose[:, 3]
        tool = position + rotation @ (self._mount_translation + self._mount_rotation @ in_base)
        return base_rotation @ pose[:, :3], tool

    def tip_kinematics(self, q: np.ndarray, layout: Layout) -> tuple[np.ndarray, np.ndarray]:
        """The tool point's world position ``p_WE`` (3, m) and ``d p_WE / dq`` (3 x size of q), of ``q``'s scalar."""
        q = np.asarray(q)
        plant, context, tip, offset = self._set_joints(q, layout)
        return self._point_kinematics(q, layout, plant, context, tip, offset)

    def check_frame(self, name: str, field: str = "frame") -> None:
        """Raise ``ValueError`` (one line naming ``field`` and listing the model's frames) unless ``name`` is a
        frame of the model."""
        self._frame(self.plant, self._named_frames, name, field)

    def frame_kinematics(
        self, q: np.ndarray, layout: Layout, frame: str, offset: Sequence[float] | np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """The world position (3, m) of the point ``offset`` (m; the origin when None) of the model's frame
        ``frame``, on the rover as the tip (:meth:`tip_kinematics`), and its Jacobian (3 x size of q), of ``q``'s
        scalar.

        Raises:
            ValueError: ``frame`` is not a frame of the model (one line listing its frames).
        """
        q = np.asarray(q)
        float_frame = self._frame(self.plant, self._named_frames, frame, "frame")
        plant, context, _, _ = self._set_joints(q, layout)
        point = np.zeros(3) if offset is None else np.asarray(offset, float)
        if plant is self.autodiff_plant:
            autodiff_point = np.array([AutoDiffXd(v) for v in point], dtype=object)
            return self._point_kinematics(
                q, layout, plant, context, plant.get_frame(float_frame.index()), autodiff_point
            )
        return self._point_kinematics(q, layout, plant, context, float_frame, point)

    def arm_spatial_jacobian(self, q: np.ndarray, layout: Layout) -> np.ndarray:
        """The joint columns (6 x n) of the tool point's spatial velocity, angular rows then translational,
        expressed in the arm's base frame B (``R_WB`` turns them into the world), of ``q``'s scalar."""
        q = np.asarray(q)
        plant, context, tip, offset = self._set_joints(q, layout)
        return plant.CalcJacobianSpatialVelocity(
            context, JacobianWrtVariable.kQDot, tip, offset, plant.world_frame(), plant.world_frame()
        )[:, self._position_indices]

    def _point_kinematics(
        self, q: np.ndarray, layout: Layout, plant, context, frame, offset: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """The world position of the point ``offset`` of ``frame`` (set at ``q``'s joints) and its Jacobian."""
        pose = frame.CalcPoseInWorld(context).GetAsMatrix34()  # [R_BF | p_BF]: the arm plant's world is B
        in_base = pose[:, :3] @ offset + pose[:, 3]
        joint_columns = plant.CalcJacobianTranslationalVelocity(
            context, JacobianWrtVariable.kQDot, frame, offset, plant.world_frame(), plant.world_frame()
        )[:, self._position_indices]
        rotation, position, base_rotation = self._base_pose(q, layout)
        tool = position + rotation @ (self._mount_translation + self._mount_rotation @ in_base)
        jacobian = np.zeros((3, layout.num_configurations), dtype=tool.dtype)
        jacobian[0, layout.x] = 1.0
        jacobian[1, layout.y] = 1.0
        # phi turns everything about P's vertical axis: z x (p_WE - p_WP).
        jacobian[0, layout.heading] = -(tool[1] - position[1])
        jacobian[1, layout.heading] = tool[0] - position[0]
        jacobian[:, layout.arm] = base_rotation @ joint_columns
        return tool, jacobian

    def tip_orientation_kinematics(self, q: np.ndarray, layout: Layout) -> tuple[np.ndarray, np.ndarray]:
        """``R_WT`` (3 x 3) and the Jacobian of the tip frame's spatial angular velocity in the world,
        ``omega_WT = J_w qdot`` (3 x size of q), of ``q``'s scalar: the heading turns it about z, the joints
        by the plant's ``CalcJacobianAngularVelocity`` turned into the world."""
        q = np.asarray(q)
        plant, context, tip, _ = self._set_joints(q, layout)
        rotation_in_base = tip.CalcPoseInWorld(context).GetAsMatrix34()[:, :3]
        joint_columns = plant.CalcJacobianAngularVelocity(
            context, JacobianWrtVariable.kQDot, tip, plant.world_frame(), plant.world_frame()
        )[:, self._position_indices]
        _, _, base_rotation = self._base_pose(q, layout)
        jacobian = np.zeros((3, layout.num_configurations), dtype=base_rotation.dtype)
        jacobian[2, layout.heading] = 1.0
        jacobian[:, layout.arm] = base_rotation @ joint_columns
        return base_rotation @ rotation_in_base, jacobian

    def tip_position_and_jacobian(self, q: np.ndarray, layout: Layout) -> tuple[np.ndarray, np.ndarray]:
        """The end-effector task's value and its Jacobian (``tip_dimension`` x size of q), of ``q``'s scalar.

        For ``tip_task="pose"`` the value is ``[p_WE, r]``, ``r = log(R_WT)`` the rotation vector of the tip
        frame's world orientation, and the last three rows of the Jacobian are those of the spatial angular
        velocity ``omega_WT`` (not of ``r``: the controller's feedback on them is
        :meth:`~roverarm_drake.model.arm.TipTask.error`, ``log(R_d R_WT^T)``, whose rate near zero is
        ``omega_d - omega_WT``).
        """
        position, jacobian = self.tip_kinematics(q, layout)
        rows = list(self.tip_task.position_rows)
        if not self.tip_task.orientation and self.tip_task.axis is None:
            return self.tip_task.value(position), jacobian[rows]
        rotation, angular = self.tip_orientation_kinematics(q, layout)
        if self.tip_task.axis is not None:  # the swing entries' rates: swing_rate_rows(a) omega_WT
            angular = swing_rate_rows(rotation @ np.array(self.tip_task.axis)) @ angular
        return self.tip_task.value(position, rotation), np.vstack([jacobian[rows], angular])

    def write_tip_jacobian(self, q: np.ndarray, layout: Layout, jacobian: np.ndarray) -> tuple[float, ...]:
        """Float fast path of :meth:`tip_position_and_jacobian` (its plain form, which ``tests/test_multibody_arm.py``
        holds equal to this to round-off): writes the Jacobian into ``jacobian`` (a float array or view of shape
        (tip_dimension, size of q)) and returns the task's value.

        One ``SetPositions`` into a buffer kept for it, one ``CalcPoseInWorld`` and one
        ``CalcJacobianSpatialVelocity`` (angular rows, then the tool point's translational ones) give the pose and
        every joint column. ``diag(R_WB, R_WB)`` turns that whole Jacobian into the world in one product, into a
        buffer that also holds the base columns' entries (0, 1, ``-(y_E - y_P)``, ``x_E - x_P``), and one ``take``
        with an index table made once for the layout writes the Jacobian from it (an approach axis's two rows, the
        swing rates of the angular velocity's, after it).

        Raises:
            ValueError: ``jacobian`` has another shape.
        """
        shape = (self.tip_dimension, layout.num_configurations)
        if jacobian.shape != shape:
            raise ValueError(f"jacobian must have shape {shape}, got {jacobian.shape}")
        q = np.asarray(q, float)
        plant, context, tip = self._float
        buffer, turned, rotations, tables, pick, planar_rotation = self._fast_path
        positions = self._float_positions
        positions[self._position_indices] = q[layout.arm]
        plant.SetPositions(context, positions)
        pose = tip.CalcPoseInWorld(context).GetAsMatrix34()  # [R_BT | p_BT]: the arm plant's world is B
        spatial = plant.CalcJacobianSpatialVelocity(
            context, JacobianWrtVariable.kQDot, tip, self.tip_offset, self._float_world, self._float_world
        )
        base = q.tolist()
        cos, sin = math.cos(base[layout.heading]), math.sin(base[layout.heading])
        # rotations: diag(R_WB, R_WB) (6 x 6); its first block is R_WP = R_WB on a mount that does not turn
        # (R_PB = I: exact), else R_WP has a buffer of its own.
        if planar_rotation is not None:
            entries = planar_rotation.reshape(9)
            entries[0], entries[1], entries[3], entries[4] = cos, -sin, sin, cos
            rotation = planar_rotation
            rotations[:3, :3] = rotations[3:, 3:] = base_rotation = np.dot(rotation, self._mount_rotation)
        else:
            flat = rotations.reshape(36)
            flat[0], flat[1], flat[6], flat[7] = cos, -sin, sin, cos
            flat[21], flat[22], flat[27], flat[28] = cos, -sin, sin, cos
            rotation = base_rotation = rotations[:3, :3]
        # Every column of omega_WT and of the tool point's velocity, turned into the world in one product.
        np.dot(rotations, spatial, out=turned)
        # p_WE - p_WP = R_WP (p_PB + R_PB p_BE)
        tool = np.dot(pose[:, :3], self.tip_offset) + pose[:, 3]
        if planar_rotation is not None:
            tool = np.dot(self._mount_rotation, tool)
        arm_x, arm_y, arm_z = np.dot(rotation, self._mount_translation + tool).tolist()
        buffer[-2] = -arm_y  # z x (p_WE - p_WP), the heading's column
        buffer[-1] = arm_x
        table = tables.get(layout.num_base)
        if table is None:
            table = tables[layout.num_base] = self._jacobian_table(layout)
        buffer.take(table, out=jacobian, mode="clip")
        task = self.tip_task
        value = pick((base[layout.x] + arm_x, base[layout.y] + arm_y, arm_z))
        if task.axis is not None:  # swing_rate_rows(a) omega_WT, the heading's column of omega_WT being z
            first = task.num_position
            direction = base_rotation @ (pose[:, :3] @ task.axis)
            swing_rows = swing_rate_rows(direction)
            jacobian[first : first + 2, layout.arm] = swing_rows @ turned[:3, self._position_indices]
            jacobian[first : first + 2, layout.heading] = swing_rows[:, 2]
            return value + tuple(swing_entries(direction).tolist())
        if not task.orientation:
            return value
        return value + tuple(rotation_vector_of_rows(np.dot(base_rotation, pose[:, :3]).tolist()))

    @functools.cached_property
    def _fast_path(self) -> tuple:
        """What :meth:`write_tip_jacobian` keeps, made at its first call: the buffer of the world-frame spatial
        Jacobian (6 x the plant's positions) followed by ``[0, 1, -(y_E - y_P), x_E - x_P]``, that Jacobian as a
        (6, positions) view of it, ``diag(R_WB, R_WB)`` (its constant entries set), the index tables by the
        layout's base size, the task's position rows as a function of ``p_WE``, and ``R_WP`` (its constant entries
        set) where ``R_PB`` turns, else None."""
        size = 6 * self.plant.num_positions()
        buffer = np.zeros(size + 4)
        buffer[size + 1] = 1.0
        turned = buffer[:size].reshape(6, -1)
        rows = self.tip_task.position_rows
        pick = operator.itemgetter(*rows) if len(rows) > 1 else lambda position: (position[rows[0]],)
        turns = not np.array_equal(self._mount_rotation, np.eye(3))
        return buffer, turned, np.eye(6), {}, pick, np.eye(3) if turns else None

    def _jacobian_table(self, layout: Layout) -> np.ndarray:
        """The index into :attr:`_fast_path`'s buffer of every entry of the task's Jacobian for ``layout``."""
        buffer = self._fast_path[0]
        count = self.plant.num_positions()
        zero, one, minus_y, plus_x = range(len(buffer) - 4, len(buffer))
        task = self.tip_task
        table = np.full((self.tip_dimension, layout.num_configurations), zero, dtype=np.intp)
        joints = np.arange(layout.num_configurations)[layout.arm]
        for row, axis in enumerate(task.position_rows):  # the spatial Jacobian's translational rows: 3, 4, 5
            table[row, joints] = (3 + axis) * count + self._position_indices
            if axis == 0:
                table[row, layout.x], table[row, layout.heading] = one, minus_y
            elif axis == 1:
                table[row, layout.y], table[row, layout.heading] = one, plus_x
        if task.orientation:  # then omega_WT, the angular rows 0, 1, 2; the heading turns it about z
            for axis in range(3):
                table[task.num_position + axis, joints] = axis * count + self._position_indices
            table[task.num_position + 2, layout.heading] = one
        return table

    def tip_orientation(self, q: np.ndarray, layout: Layout) -> np.ndarray:
        """``R_WT``, the tip frame's world rotation matrix (3 x 3), of ``q``'s scalar."""
        return self.tip_pose(q, layout)[0]

    def tip_value(self, q: np.ndarray, layout: Layout) -> np.ndarray:
        """The end-effector task's value alone, of ``q``'s scalar: the first result of
        :meth:`tip_position_and_jacobian` from :meth:`tip_pose`, the same operations without the Jacobians (the
        plant's logged ``end_effector_position``)."""
        rotation, position = self.tip_pose(q, layout)
        return self.tip_task.value(position, rotation)


def planar_arm_urdf(
    link_lengths: Sequence[float],
    *,
    name: str = "planar_arm",
    mass_per_length: float = 1.0,
    link_radius: float = 0.005,
) -> str:
    """The paper's n-link planar arm as URDF text: frames ``base``, ``link1`` .. ``linkn`` and ``tip``.

    Joint k (``joint1`` .. ``jointn``, ``continuous``: revolute about z without limits) turns link k
    about the end of link k-1 (joint 1 about ``base``'s origin); ``tip`` is welded at the end of the
    last link. Each link is a uniform rod along its x axis, ``mass_per_length`` (kg/m) times its
    length, of radius ``link_radius`` (m), for a plausible inertia; there is no geometry. With
    ``MultibodyArm.from_text(text, "urdf", "base", "tip", ["joint1", ..])`` it is the
    :class:`~roverarm_drake.model.planar_arm.PlanarArm` of ``link_lengths``.

    Raises:
        ValueError: no link, or a length that is not a finite number > 0.
    """
    lengths = [float(length) for length in link_lengths]
    if not lengths or not all(math.isfinite(length) and length > 0 for length in lengths):
        raise ValueError(f"link_lengths must be one or more finite numbers > 0 (m), got {lengths}")
    parts = [f'<?xml version="1.0"?>\n<robot name="{name}">', '  <link name="base"/>']
    previous_length = 0.0
    for k, length in enumerate(lengths, start=1):
        mass = mass_per_length * length
        axial = 0.5 * mass * link_radius**2
        transverse = mass * (3 * link_radius**2 + length**2) / 12
        parent = "base" if k == 1 else f"link{k - 1}"
        parts += [
            f'  <link name="link{k}">',
            "    <inertial>",
            f'      <origin xyz="{length / 2!r} 0 0"/>',
            f'      <mass value="{mass!r}"/>',
            f'      <inertia ixx="{axial!r}" ixy="0" ixz="0" iyy="{transverse!r}" iyz="0" izz="{transverse!r}"/>',
            "    </inertial>",
            "  </link>",
            f'  <joint name="joint{k}" type="continuous">',
            f'    <parent link="{parent}"/>',
            f'    <child link="link{k}"/>',
            f'    <origin xyz="{previous_length!r} 0 0"/>',
            '    <axis xyz="0 0 1"/>',
            "  </joint>",
        ]
        previous_length = length
    parts += [
        '  <link name="tip"/>',
        '  <joint name="tip_joint" type="fixed">',
        f'    <parent link="link{len(lengths)}"/>',
        '    <child link="tip"/>',
        f'    <origin xyz="{previous_length!r} 0 0"/>',
        "  </joint>",
        "</robot>",
        "",
    ]
    return "\n".join(parts)
