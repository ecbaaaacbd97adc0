"""An arm of a model file on the physical rover: welded at the mount, its joints servoed, gravity compensated.

:func:`mount_model_arm` parses the :class:`~roverarm_drake.model.multibody_arm.MultibodyArm`'s model into the
rover's ``MultibodyPlant`` (with its ``SceneGraph``: the model's visual geometry, no collision geometry,
:func:`~roverarm_drake.model.multibody_arm.physical_model_text`) and welds its base frame B to the chassis at
the mount pose: ``X_PB`` of ``robot.arm.mount`` has P on the ground plane, the plant's frame ``P`` sits at axle
height (one wheel radius up), so the weld is ``X = [0, 0, -wheel_radius] X_PB`` in the plant's ``P``.

Every joint of the arm gets a ``JointActuator`` with the PD gains of ``multibody.arm_gains`` (SAP applies them
implicitly): the controlled joints follow the integrated command as the planar arm's do
(:func:`~roverarm_drake.multibody.plant.add_desired_state`), the uncontrolled joints are held at the arm's
locked positions. :func:`add_gravity_compensation` adds, as the actuators' feed-forward, the generalized
forces that cancel gravity at the plant's state (Drake's ``InverseDynamics`` in gravity-compensation mode on the
whole plant, so the chassis's tilt counts), every plant step, in C++.
"""

from __future__ import annotations

from collections.abc import Collection
from dataclasses import dataclass

import numpy as np
from pydrake.math import RigidTransform
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import PdControllerGains
from pydrake.systems.controllers import InverseDynamics
from pydrake.systems.framework import DiagramBuilder, OutputPort
from pydrake.systems.primitives import MatrixGain

from roverarm_drake.model.multibody_arm import CONTROLLED_JOINT_TYPES, MultibodyArm
from roverarm_drake.multibody.sdf import RoverDimensions
from roverarm_drake.scenario.multibody_config import MultibodyConfigError, PdGains

#: Mesh files Meshcat draws (Drake's ``Meshcat`` skips any other with a warning).
MESHCAT_MESH_EXTENSIONS = (".obj", ".gltf", ".glb", ".dae")


@dataclass(frozen=True)
class MountedArm:
    """The arm's parts in the rover's plant (names are the model's, looked up in its instance).

    Attributes:
        instance: the arm's model instance.
        controlled: the controlled joints, in the order of ``q``'s arm coordinates.
        held: every other joint of the arm and its held position (rad or m).
        tip_frame: the tip frame T's name.
        tip_offset: the tool point in T, ``p_TE`` (m).
    """

    instance: object
    controlled: tuple[str, ...]
    held: dict[str, float]
    tip_frame: str
    tip_offset: tuple[float, float, float]


def check_mount(height: float, size: RoverDimensions) -> None:
    """The rover can carry the arm only with its base frame (``height`` above the ground, m) on or above the
    chassis's top.

    Raises:
        MultibodyConfigError: one line naming ``robot.arm.mount``.
    """
    if height < size.chassis_top - 1e-12:
        raise MultibodyConfigError(
            f"robot.arm.mount: the arm's base frame must sit on or above the chassis top "
            f"(z >= {size.chassis_top:.4g} m above the ground) on the multibody rover, got z = {height:.4g} m"
        )


def mount_model_arm(plant: MultibodyPlant, arm: MultibodyArm, wheel_radius: float, gains: PdGains) -> MountedArm:
    """Parse ``arm``'s model into the rover's ``plant`` (before ``Finalize``), weld it at the mount, actuate its joints.

    Raises:
        MultibodyConfigError: one line naming the field of ``robot.arm``: a model of more than one model
            instance, a joint the rover cannot hold still (not single-DOF revolute or prismatic).
        ValueError: from :meth:`MultibodyArm.add_to_plant` (a model or mesh that does not load).
    """
    instance = add_model_arm(plant, arm)
    chassis_p = plant.GetFrameByName("P")
    # The plant's P is at axle height, the mount's P on the ground plane below it.
    mount_in_plant_p = RigidTransform([0.0, 0.0, -wheel_radius]) @ arm.mount
    plant.WeldFrames(chassis_p, plant.GetFrameByName(arm.base_frame_name, instance), mount_in_plant_p)
    return actuate_model_arm(plant, arm, instance, gains)


def add_model_arm(plant: MultibodyPlant, arm: MultibodyArm, keep_collisions: Collection[str] = ()) -> object:
    """Parse ``arm``'s model into ``plant`` (before ``Finalize``): no collision geometry but the links' in
    ``keep_collisions``. Returns its model instance.

    Raises:
        MultibodyConfigError: a model of more than one model instance (one line naming ``robot.arm.file``).
        ValueError: from :meth:`MultibodyArm.add_to_plant` (a model or mesh that does not load).
    """
    instances = arm.add_to_plant(plant, keep_collisions)
    if len(instances) != 1:
        raise MultibodyConfigError(
            f"robot.arm.file: the multibody rover carries a model file of one model, this one has {len(instances)}"
        )
    return instances[0]


def actuate_model_arm(
    plant: MultibodyPlant, arm: MultibodyArm, instance: object, gains: PdGains, free: Collection[str] = ()
) -> MountedArm:
    """A servo of ``gains`` on every joint of the arm's ``instance`` but those in ``free`` (before ``Finalize``):
    the controlled joints, and the others held at the arm's locked positions.

    Raises:
        MultibodyConfigError: one line naming ``robot.arm.locked``: a held joint the rover cannot hold still
            (not single-DOF revolute or prismatic).
    """
    held_joints = {name: value for name, value in arm.held_joint_positions.items() if name not in free}
    for name in held_joints:
        joint_type = arm.held_joint_types[name]
        if joint_type not in CONTROLLED_JOINT_TYPES or len(held_joints[name]) != 1:
            raise MultibodyConfigError(
                f"robot.arm.locked: the multibody rover holds only single-DOF revolute or prismatic joints still; "
                f"{name!r} is a {joint_type} joint"
            )
    held = {name: positions[0] for name, positions in held_joints.items()}
    for name in (*arm.joint_names, *held):
        joint = plant.GetJointByName(name, instance)
        actuator = plant.AddJointActuator(f"{name}_servo", joint, np.inf)
        actuator.set_controller_gains(PdControllerGains(p=gains.p, d=gains.d))
    return MountedArm(instance, arm.joint_names, held, arm.tip_frame_name, tuple(arm.tip_offset.tolist()))


def set_arm_defaults(plant: MultibodyPlant, mounted: MountedArm, angles: np.ndarray) -> None:
    """The arm's default positions: the controlled joints at ``angles``, the others at their held positions."""
    for name, value in (*zip(mounted.controlled, angles, strict=True), *mounted.held.items()):
        plant.GetJointByName(name, mounted.instance).set_default_positions([float(value)])


def arm_actuator_order(plant: MultibodyPlant, mounted: MountedArm) -> list[str]:
    """The joints of the arm's actuators in the order of its instance's actuation and desired-state ports."""
    return [plant.get_joint_actuator(index).joint().name() for index in plant.GetJointActuatorIndices(mounted.instance)]


def held_desired_state(plant: MultibodyPlant, mounted: MountedArm) -> np.ndarray:
    """The held joints' desired positions in the arm instance's desired state ``[q_d, v_d]`` (zero elsewhere)."""
    order = arm_actuator_order(plant, mounted)
    state = np.zeros(2 * len(order))
    for name, value in mounted.held.items():
        state[order.index(name)] = value
    return state


def check_meshcat_meshes(plant: MultibodyPlant, scene_graph, mounted: MountedArm) -> None:
    """Make every mesh of the arm's visual geometry one that Meshcat draws.

    Meshcat draws :data:`MESHCAT_MESH_EXTENSIONS` as they are. A ``.stl`` mesh (TIAGo's visuals) is read with
    trimesh (the ``robots`` extra) and handed to ``SceneGraph.ChangeShape`` as an in-memory ``.obj`` of the same
    triangles and scale (:func:`stl_as_obj_mesh`): nothing is written to disk. Call it before the diagram's
    context is made.

    Raises:
        MultibodyConfigError: one line naming ``robot.arm.file`` and the first mesh file that is missing,
            unreadable, or of another kind.
    """
    from pathlib import Path

    from pydrake.geometry import Role

    inspector = scene_graph.model_inspector()
    converted = {}  # (path, scale) -> its in-memory .obj Mesh: a mesh used by several links is read once
    for body in plant.GetBodyIndices(mounted.instance):
        frame = plant.GetBodyFrameIdIfExists(body)
        if frame is None:
            continue
        for geometry in inspector.GetGeometries(frame, Role.kIllustration):
            shape = inspector.GetShape(geometry)
            if not hasattr(shape, "source"):
                continue
            source = shape.source()
            if not source.is_path():
                continue
            path = Path(source.path())
            suffix = path.suffix.lower()
            if path.is_file() and suffix in MESHCAT_MESH_EXTENSIONS:
                continue
            if path.is_file() and suffix == ".stl":
                key = (path, tuple(shape.scale3()))
                if key not in converted:
                    converted[key] = stl_as_obj_mesh(path, shape.scale3())
                scene_graph.ChangeShape(plant.get_source_id(), geometry, converted[key])
                continue
            kinds = ", ".join((*MESHCAT_MESH_EXTENSIONS, ".stl"))
            why = "is missing" if not path.is_file() else f"is not one of {kinds}"
            raise MultibodyConfigError(f"robot.arm.file: the visual mesh {path} {why}; Meshcat cannot draw it")


def stl_as_obj_mesh(path, scale: np.ndarray):
    """The ``.stl`` file ``path`` as a Drake ``Mesh`` of in-memory ``.obj`` text (trimesh reads it), at ``scale``.

    Raises:
        MultibodyConfigError: one line: trimesh is not installed, or the file holds no triangles.
    """
    from pydrake.common import MemoryFile
    from pydrake.geometry import InMemoryMesh, Mesh

    try:
        import trimesh
    except ImportError:
        raise MultibodyConfigError(
            f"robot.arm.file: the visual mesh {path} is .stl, which Meshcat draws once trimesh converts it: "
            "pip install 'roverarm-drake[robots]'"
        ) from None
    try:
        triangles = trimesh.load_mesh(str(path), file_type="stl")
    except Exception as error:  # trimesh raises many kinds for a damaged file
        raise MultibodyConfigError(f"robot.arm.file: the visual mesh {path} is not readable as STL: {error}") from None
    if len(triangles.faces) == 0:
        raise MultibodyConfigError(f"robot.arm.file: the visual mesh {path} holds no triangles")
    text = trimesh.exchange.obj.export_obj(triangles, include_normals=True, include_color=False, include_texture=False)
    return Mesh(InMemoryMesh(mesh_file=MemoryFile(text, ".obj", str(path))), np.asarray(scale, dtype=float))


def add_gravity_compensation(builder: DiagramBuilder, plant: MultibodyPlant, mounted: MountedArm) -> OutputPort:
    """Connect the forces that cancel gravity on the arm's joints to the arm instance's actuation input.

    Drake's ``InverseDynamics`` (gravity-compensation mode) of the whole plant at its state gives
    ``-tau_g(q)`` for every generalized velocity; a 0/1 ``MatrixGain`` takes the arm's actuated joints, in its
    actuators' order, as their feed-forward (the actuators' PD terms add to it). Both C++.

    Returns:
        The port of the compensating joint forces (N m or N, the arm's actuator order).
    """
    gravity = builder.AddNamedSystem(
        "arm_gravity_compensation", InverseDynamics(plant, InverseDynamics.InverseDynamicsMode.kGravityCompensation)
    )
    builder.Connect(plant.get_state_output_port(), gravity.get_input_port_estimated_state())
    order = arm_actuator_order(plant, mounted)
    selection = np.zeros((len(order), plant.num_velocities()))
    for row, name in enumerate(order):
        selection[row, plant.GetJointByName(name, mounted.instance).velocity_start()] = 1.0
    joints = builder.AddNamedSystem("arm_gravity_forces", MatrixGain(selection))
    builder.Connect(gravity.get_output_port_generalized_force(), joints.get_input_port())
    builder.Connect(joints.get_output_port(), plant.get_actuation_input_port(mounted.instance))
    return joints.get_output_port()
