"""The robot's own base from its model file as the plant (``multibody.own_base``): TIAGo on its own wheels.

Instead of the generated rover, the whole model of ``robot.arm``'s file is the ``MultibodyPlant``: its base frame
B floats on the ground (the ``chassis_floating`` joint on the frame ``P``, one wheel radius under B's mount,
so the state and the measurements are the generated rover's), and the model's own wheels and casters touch
the ground. Drake 1.51's proximity engine reads no ``.stl`` mesh, so the model keeps no collision geometry of
its own (:func:`~roverarm_drake.model.multibody_arm.physical_model_text`) but that of the links named in
``multibody.own_base``, and even that is replaced (:func:`add_contact_spheres`):

- each drive wheel's collision cylinder (or sphere) by a sphere of its radius at its centre, with
  ``multibody.friction``: one contact point under the wheel centre, as the generated rover's wheels have;
- each caster's collision sphere by the same sphere with ``multibody.caster_friction`` (the casters are
  balls: their joints are the file's, fixed in TIAGo's).

The wheels' radius is their collision shape's, their track and axle position the wheel joints' origins;
:func:`wheel_links` and :func:`check_wheel_radii` hold them to ``robot.drive`` (the controller's model),
which must state the same. The wheel joints are speed servos (``multibody.drive_gains``) on the
differential drive's set-points of the held ``[v, omega]``
(:func:`~roverarm_drake.multibody.plant.wheel_setpoint_system`); every other joint is the arm's
(:func:`~roverarm_drake.multibody.arm_mount.actuate_model_arm`: servoed on the controller's rates, or
held, gravity compensated); the measurements are those of an arm of a model file on the generated rover
(:func:`~roverarm_drake.multibody.plant.add_measurements`).
"""

from __future__ import annotations

import dataclasses

import numpy as np
from pydrake.geometry import AddContactMaterial, ProximityProperties, Role, SceneGraph, Sphere
from pydrake.math import RigidTransform
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import AddMultibodyPlant, CoulombFriction, MultibodyPlant
from pydrake.multibody.tree import FixedOffsetFrame, PdControllerGains, RpyFloatingJoint
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ZeroOrderHold

from roverarm_drake.model import DifferentialDrive
from roverarm_drake.model.multibody_arm import MultibodyArm
from roverarm_drake.model.robot import RoverArm
from roverarm_drake.multibody import arm_mount
from roverarm_drake.multibody.bases import base_of
from roverarm_drake.multibody.bases import differential_drive as generated_differential_drive
from roverarm_drake.multibody.model import ground_sdf
from roverarm_drake.multibody.plant import (
    MultibodyRoverArm,
    add_desired_state,
    add_measurements,
    arm_file_refusal,
    plant_config,
    set_initial_configuration,
    state_layout,
    wheel_setpoint_system,
)
from roverarm_drake.run.plan import build_robot
from roverarm_drake.scenario.multibody_config import MultibodyConfig, MultibodyConfigError, drive_specific_keys
from roverarm_drake.scenario.schema import Scenario, ScenarioError
from roverarm_drake.systems.wheel_and_arm_setpoints import ActuatorSlots

#: How far the model's wheels may be from ``robot.drive``'s (m) and their axes from the base's y axis.
WHEEL_TOLERANCE = 1e-6
#: The drive-specific ``multibody:`` key the own base reads (the casters' friction); the others are the
#: generated rover's.
OWN_BASE_KEYS = ("caster_friction",)


def check_own_base(scenario: Scenario) -> None:
    """What the own base needs of the scenario without reading the file: an arm of a model file on a
    differential drive, and none of the generated rover's own keys.

    Raises:
        ScenarioError: one line naming the field.
    """
    if scenario.model_arm is None:
        raise ScenarioError(
            "multibody.own_base: the base comes from robot.arm's model file; needs robot.arm: !ModelArm"
        )
    if not isinstance(scenario.drive, DifferentialDrive):
        raise ScenarioError(
            f"multibody.own_base: the own base drives its two wheels as a DifferentialDrive; "
            f"robot.drive is a {type(scenario.drive).__name__}"
        )
    for key in drive_specific_keys():
        if key not in OWN_BASE_KEYS and getattr(scenario.multibody, key) is not None:
            raise ScenarioError(
                f"multibody.{key}: does not apply to the robot's own base (its wheels and casters are the file's); "
                f"remove it"
            )


def own_base_config(config: MultibodyConfig) -> MultibodyConfig:
    """``config`` with the own base's default caster friction (the generated differential drive's)."""
    if config.caster_friction is not None:
        return config
    return dataclasses.replace(config, caster_friction=generated_differential_drive.DEFAULTS["caster_friction"])


def _contact_properties(friction: float) -> ProximityProperties:
    properties = ProximityProperties()
    AddContactMaterial(friction=CoulombFriction(friction, friction), properties=properties)
    return properties


def add_contact_spheres(
    plant: MultibodyPlant, scene_graph: SceneGraph, instance: object, links: dict[str, float], field: str
) -> dict[str, float]:
    """Put a contact sphere of each collision shape's radius, at its centre, in place of the collision
    geometry of each link of ``links`` (link name -> Coulomb friction), before ``Finalize``.

    A link's collision shapes must be cylinders or spheres: the file's geometry loses its proximity role
    (it stays registered, without contact), and the sphere is registered in its place.

    Returns:
        Each link's contact radius (m): that of its first collision shape.

    Raises:
        MultibodyConfigError: a link that is not in the model, or has no collision cylinder or sphere (one
            line naming ``field``).
    """
    inspector = scene_graph.model_inspector()
    radii = {}
    for name, friction in links.items():
        if not plant.HasBodyNamed(name, instance):
            raise MultibodyConfigError(f"{field}: {name!r} is not a link of the model")
        body = plant.GetBodyByName(name, instance)
        geometries = plant.GetCollisionGeometriesForBody(body)
        shapes = [inspector.GetShape(geometry) for geometry in geometries]
        if not geometries or not all(isinstance(shape, Sphere) or hasattr(shape, "length") for shape in shapes):
            kinds = ", ".join(type(shape).__name__ for shape in shapes) or "none"
            raise MultibodyConfigError(
                f"{field}: link {name!r} needs a collision cylinder or sphere in the model "
                f"(its collision geometry: {kinds})"
            )
        for k, (geometry, shape) in enumerate(zip(geometries, shapes, strict=True)):
            pose = inspector.GetPoseInFrame(geometry)
            scene_graph.RemoveRole(plant.get_source_id(), geometry, Role.kProximity)
            plant.RegisterCollisionGeometry(
                body, pose, Sphere(shape.radius()), f"{name}_contact_{k}", _contact_properties(friction)
            )
        radii[name] = shapes[0].radius()
    return radii


def wheel_links(arm: MultibodyArm, drive: DifferentialDrive, wheels: tuple[str, str]) -> dict[str, str]:
    """The wheel joints' links, once the model's wheels are found to be ``drive``'s (on the arm's own plant,
    before the rover's is built): revolute joints that ``robot.arm.joints`` does not control, spinning about
    +y of P, centres at ``(-axle_offset, +/- track_width / 2, 0)`` in P (at axle height), left first, within
    :data:`WHEEL_TOLERANCE`. Their radius is :func:`check_wheel_radii`'s.

    Raises:
        MultibodyConfigError: one line naming ``robot.drive``'s field or ``multibody.own_base.wheels``, with
            the model's value.
    """
    plant = arm.plant  # its world is the base frame B
    context = plant.CreateDefaultContext()
    # P under B: X_PB is the mount with P on the ground, the plant's P one wheel radius up.
    mount_in_p = RigidTransform([0.0, 0.0, -drive.wheel_radius]) @ arm.mount
    links, centres = {}, []
    for name in wheels:
        if not plant.HasJointNamed(name):
            raise MultibodyConfigError(f"multibody.own_base.wheels: {name!r} is not a joint of the model")
        joint = plant.GetJointByName(name)
        if name in arm.joint_names:
            raise MultibodyConfigError(
                f"multibody.own_base.wheels: {name!r} is controlled (robot.arm.joints), not a drive wheel"
            )
        if joint.type_name() != "revolute":
            raise MultibodyConfigError(f"multibody.own_base.wheels: {name!r} is a {joint.type_name()} joint")
        axis = (
            mount_in_p.rotation() @ joint.frame_on_parent().CalcPoseInWorld(context).rotation() @ joint.revolute_axis()
        )
        if np.linalg.norm(axis - [0.0, 1.0, 0.0]) > WHEEL_TOLERANCE:
            raise MultibodyConfigError(
                f"multibody.own_base.wheels: {name!r} spins about {np.round(axis, 6).tolist()} in P; "
                f"the drive wheels spin about its y axis [0, 1, 0]"
            )
        centres.append(mount_in_p @ joint.frame_on_child().CalcPoseInWorld(context).translation())
        links[name] = joint.child_body().name()
    left, right = centres
    if left[1] <= right[1]:
        raise MultibodyConfigError(
            f"multibody.own_base.wheels: left first: {wheels[0]!r} is at y = {left[1]:.6g} m in P, "
            f"{wheels[1]!r} at y = {right[1]:.6g} m"
        )
    for key, value in {"axle_offset": -(left[0] + right[0]) / 2, "track_width": left[1] - right[1]}.items():
        if abs(value - getattr(drive, key)) > WHEEL_TOLERANCE:
            raise MultibodyConfigError(
                f"robot.drive.{key}: the model's wheels ({', '.join(wheels)}) have {key} {value:.6g} m; "
                f"got {getattr(drive, key)}"
            )
    height = drive.wheel_radius + max(left[2], right[2], key=abs)  # above the ground, as robot.arm.mount has it
    if abs(height - drive.wheel_radius) > WHEEL_TOLERANCE:
        raise MultibodyConfigError(
            f"robot.drive.wheel_radius: the model's wheel centres stand {height:.6g} m above the ground "
            f"(robot.arm.mount); got {drive.wheel_radius}"
        )
    if abs(left[0] - right[0]) > WHEEL_TOLERANCE or abs(left[2] - right[2]) > WHEEL_TOLERANCE:
        raise MultibodyConfigError(
            "multibody.own_base.wheels: the wheel centres are not on one axle, "
            f"got {np.round(left, 6).tolist()} and {np.round(right, 6).tolist()} m in P"
        )
    return links


def check_wheel_radii(drive: DifferentialDrive, wheels: tuple[str, str], radii: tuple[float, float]) -> None:
    """The model's wheels (the radius of their collision shapes) are ``drive.wheel_radius``.

    Raises:
        MultibodyConfigError: one line naming ``robot.drive.wheel_radius`` with the model's radius.
    """
    for name, radius in zip(wheels, radii, strict=True):
        if abs(radius - drive.wheel_radius) > WHEEL_TOLERANCE:
            raise MultibodyConfigError(
                f"robot.drive.wheel_radius: the model's wheels ({name} first) have wheel_radius {radius:.6g} m; "
                f"got {drive.wheel_radius}"
            )


def _add_model(plant: MultibodyPlant, arm: MultibodyArm, contact_links: tuple[str, ...]) -> object:
    """:func:`~roverarm_drake.multibody.arm_mount.add_model_arm` with the contact links' collision geometry.

    Raises:
        MultibodyConfigError: the model loads without that geometry and not with it (one line naming
            ``multibody.own_base``: a mesh Drake's proximity engine cannot read).
        ValueError: the model does not load at all (as on the generated rover).
    """
    try:
        return arm_mount.add_model_arm(plant, arm, keep_collisions=contact_links)
    except ValueError as error:
        arm_mount.add_model_arm(AddMultibodyPlant(plant_config(MultibodyConfig()), DiagramBuilder())[0], arm)
        message = str(error).partition(": ")[2]
        raise MultibodyConfigError(
            f"multibody.own_base: the collision geometry of {', '.join(contact_links)} does not load: {message}"
        ) from None


def make_own_base_plant(
    scenario: Scenario, robot: RoverArm | None = None, *, check_meshes: bool = False
) -> MultibodyRoverArm:
    """The whole model of ``robot.arm``'s file on its own wheels and casters, as the plant block
    (:func:`~roverarm_drake.multibody.plant.make_multibody_plant`'s ports; see the module docstring).

    Raises:
        ScenarioError: one line naming the field: :func:`check_own_base`, the wheels and casters of
            ``multibody.own_base``, the model's wheels against ``robot.drive`` (:func:`wheel_links`,
            :func:`check_wheel_radii`).
    """
    check_own_base(scenario)
    geometry = scenario.geometry
    drive = geometry.drive
    model_arm: MultibodyArm = (robot or build_robot(scenario)).arm
    config = own_base_config(scenario.multibody)
    own = config.own_base
    wheels = tuple(own.wheels)
    q0 = np.asarray(scenario.initial_configuration, float)
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlant(plant_config(config), builder)
    try:
        links = wheel_links(model_arm, drive, wheels)
        instance = _add_model(plant, model_arm, (*links.values(), *own.casters))
        Parser(plant).AddModelsFromString(ground_sdf(config), "sdf")
        radii = add_contact_spheres(
            plant,
            scene_graph,
            instance,
            {link: config.friction for link in links.values()},
            "multibody.own_base.wheels",
        )
        add_contact_spheres(
            plant,
            scene_graph,
            instance,
            dict.fromkeys(own.casters, config.caster_friction),
            "multibody.own_base.casters",
        )
        # P under the base frame B, at axle height (as the mount has it: wheel_links).
        mount_in_p = RigidTransform([0.0, 0.0, -drive.wheel_radius]) @ model_arm.mount
        base_frame = plant.GetFrameByName(model_arm.base_frame_name, instance)
        frame_p = plant.AddFrame(FixedOffsetFrame("P", base_frame, mount_in_p.inverse(), instance))
        plant.AddJoint(RpyFloatingJoint("chassis_floating", plant.world_frame(), frame_p))
        check_wheel_radii(drive, wheels, tuple(radii[links[name]] for name in wheels))
        mounted = arm_mount.actuate_model_arm(plant, model_arm, instance, config.arm_gains, free=wheels)
        for name in wheels:
            actuator = plant.AddJointActuator(f"{name}_drive", plant.GetJointByName(name, instance), np.inf)
            actuator.set_controller_gains(PdControllerGains(p=config.drive_gains.p, d=config.drive_gains.d))
        plant.Finalize()
        if check_meshes:
            arm_mount.check_meshcat_meshes(plant, scene_graph, mounted)
    except MultibodyConfigError as error:
        raise ScenarioError(str(error)) from None
    except ValueError as error:  # from the model's parsing: name the file as the arm's refusals do
        raise arm_file_refusal(error) from None
    set_initial_configuration(plant, geometry, q0, drive.wheel_radius, mounted)

    # The servo loop: the held command's wheel speeds (a MatrixGain of the generated differential drive's
    # set-points), the controlled joints' integrated rates and the held joints, placed in the model's actuator
    # order; gravity compensated as the actuators' feed-forward.
    n = len(mounted.controlled)
    sample_period = scenario.controller.sample_period or config.time_step
    sampler = builder.AddNamedSystem("command_sampler", ZeroOrderHold(sample_period, geometry.layout.num_commands))
    base = base_of(geometry, dataclasses.replace(config, own_base=None))
    setpoints = builder.AddNamedSystem("wheel_setpoints", wheel_setpoint_system(base, n, len(wheels)))
    builder.Connect(sampler.get_output_port(), setpoints.get_input_port())
    order = arm_mount.arm_actuator_order(plant, mounted)
    slots = ActuatorSlots(
        (), tuple(order.index(name) for name in wheels), tuple(map(order.index, mounted.controlled)), len(order)
    )
    desired = add_desired_state(
        builder,
        slots,
        config.time_step,
        q0[geometry.layout.arm],
        setpoints.get_output_port(),
        sampler.get_output_port(),
        constant=arm_mount.held_desired_state(plant, mounted),
    )
    builder.Connect(desired, plant.get_desired_state_input_port(instance))
    arm_mount.add_gravity_compensation(builder, plant, mounted)

    layout = state_layout(plant, geometry, wheels, mounted)
    return add_measurements(
        builder, plant, scene_graph, scenario, layout, sampler, setpoints, sample_period, mounted, model_arm
    )
