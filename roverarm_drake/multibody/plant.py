"""The multibody plant block: a Diagram around a MultibodyPlant with the kinematic plant's ports.

:func:`make_multibody_plant` parses the generated model (:mod:`~roverarm_drake.multibody.model`),
adds the chassis's floating joint, sets the scenario's initial configuration as
the default state, and wires around it, all in C++: the servo loop (sampled command ->
PD set-points of the actuators inside the plant, :func:`wheel_setpoint_system` and
:func:`add_desired_state`) and the measurements (state -> the contract's outputs, 0/1
selections and :func:`tip_and_axle_speed_system`); the RoverArmMeasurement block checks
the state at every sample.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
from pydrake.geometry import SceneGraph
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlant, MultibodyPlantConfig
from pydrake.multibody.tree import RpyFloatingJoint
from pydrake.symbolic import Expression, MakeVectorVariable
from pydrake.systems.framework import Diagram, DiagramBuilder, LeafSystem, OutputPort
from pydrake.systems.primitives import (
    Adder,
    AffineSystem,
    ConstantVectorSource,
    Demultiplexer,
    DiscreteTimeIntegrator,
    MatrixGain,
    Multiplexer,
    SymbolicVectorSystem,
    ZeroOrderHold,
)

from roverarm_drake.model.multibody_arm import MultibodyArm
from roverarm_drake.model.robot import RoverArm
from roverarm_drake.multibody import arm_mount
from roverarm_drake.multibody.bases import RoverBase, base_of
from roverarm_drake.multibody.model import ROVER_MODEL, check_model_geometry, ground_sdf, rover_arm_sdf
from roverarm_drake.multibody.obstacles import (
    PlantObstacleGeometry,
    filter_obstacle_collisions,
    register_obstacle_geometry,
)
from roverarm_drake.multibody.sdf import RoverDimensions
from roverarm_drake.run.plan import ControlPlan, build_robot
from roverarm_drake.scenario.arm_config import MountConfig
from roverarm_drake.scenario.multibody_config import MultibodyConfig, MultibodyConfigError
from roverarm_drake.scenario.schema import Scenario, ScenarioError
from roverarm_drake.systems.model_arm_tip import ModelArmTip
from roverarm_drake.systems.rover_arm_measurement import RoverArmMeasurement, StateLayout, axle_speeds
from roverarm_drake.systems.wheel_and_arm_setpoints import ActuatorSlots, WheelSetpoints

#: The plant block's name in a diagram.
PLANT_NAME = "multibody_rover_arm_plant"
#: Outputs the block offers beyond the kinematic plant's contract.
EXTRA_OUTPUTS = ("rear_axle_forward_speed", "chassis_tilt")


@dataclass
class MultibodyRoverArm:
    """The plant block and its parts.

    Attributes:
        diagram: the block; input ``command``; outputs ``configuration``,
            ``end_effector_position``, ``rear_axle_lateral_speed`` (the contract),
            ``rear_axle_forward_speed``, ``chassis_tilt``, ``multibody_state``, ``query_object``,
            and for a differential drive ``wheel_speeds`` (measured, left first, rad/s).
        plant: the MultibodyPlant inside.
        scene_graph: its SceneGraph.
        sampler: the ZeroOrderHold that samples the command (the servo loop's sample period).
        setpoints: the held command's wheel set-points (:func:`wheel_setpoint_system`): a MatrixGain,
            a SymbolicVectorSystem, or a WheelSetpoints block.
        measurement: the RoverArmMeasurement block (tip, axle speeds, divergence check).
        mounted_arm: an arm of a model file, its parts in the plant; None for the planar arm.
        obstacle_geometry: the obstacles and the robot's collision primitives in the plant's SceneGraph
            (:mod:`~roverarm_drake.multibody.obstacles`), when the plan has obstacles.
    """

    diagram: Diagram
    plant: MultibodyPlant
    scene_graph: SceneGraph
    sampler: ZeroOrderHold
    setpoints: LeafSystem
    measurement: RoverArmMeasurement
    mounted_arm: arm_mount.MountedArm | None = None
    obstacle_geometry: PlantObstacleGeometry | None = None


def _mount_height(scenario: Scenario) -> float:
    """The height of an arm of a model file's base frame above the ground (m): ``robot.arm.mount``'s z."""
    return float((scenario.model_arm.mount or MountConfig()).xyz[2])


def rover_config(scenario: Scenario) -> MultibodyConfig:
    """The scenario's ``multibody:`` section as the rover reads it: for an arm of a model file, ``arm_height``
    is the mount's height (the turret at P reaches up to the arm's base frame)."""
    if scenario.model_arm is None:
        return scenario.multibody
    return dataclasses.replace(scenario.multibody, arm_height=_mount_height(scenario))


def check_multibody_scenario(scenario: Scenario) -> None:
    """The checks that need both the geometry and the ``multibody:`` section (and, for an arm of a model
    file, its mount; the file itself is read when the block is built).

    Raises:
        ScenarioError: one line naming the field.
    """
    if scenario.multibody.own_base is not None:
        from roverarm_drake.multibody.own_base import check_own_base  # it builds on this module

        check_own_base(scenario)
        return
    model_arm = scenario.model_arm is not None
    if model_arm and scenario.multibody.arm_height is not None:
        raise ScenarioError(
            "multibody.arm_height: an arm of a model file stands at robot.arm.mount's height; remove it"
        )
    config = rover_config(scenario)
    try:
        check_model_geometry(scenario.geometry, config, planar_arm=not model_arm)
        if model_arm:
            size = RoverDimensions.of(scenario.geometry, base_of(scenario.geometry, config).config)
            arm_mount.check_mount(_mount_height(scenario), size)
    except MultibodyConfigError as error:
        raise ScenarioError(str(error)) from None


def plant_config(config: MultibodyConfig) -> MultibodyPlantConfig:
    """The ``MultibodyPlantConfig`` of the ``multibody:`` section: its step, contact approximation and model."""
    # Unsampled output ports: nothing here reads the reaction forces and contact results that
    # sampled ports compute and store as abstract state at every step (an unrestricted update);
    # without them the run is about 15 % faster. The step is then a plain discrete update,
    # simultaneous with the servo loop's samples: a sample at t reads the state before the
    # plant's step at t and acts from the next step on.
    return MultibodyPlantConfig(
        time_step=config.time_step,
        discrete_contact_approximation=config.discrete_contact_approximation,
        contact_model=config.contact_model,
        use_sampled_output_ports=False,
    )


def set_initial_configuration(
    plant: MultibodyPlant, geometry: RoverArm, q0: np.ndarray, radius: float, mounted: arm_mount.MountedArm | None
) -> None:
    """The default state of ``plant``: P at ``q0``'s pose, ``radius`` (the axle height) above the ground, the arm
    at ``q0``'s angles (an arm of a model file's other joints at their held positions)."""
    floating = plant.GetJointByName("chassis_floating")
    layout = geometry.layout
    floating.set_default_angles([0.0, 0.0, q0[layout.heading]])
    floating.set_default_translation([q0[layout.x], q0[layout.y], radius])
    if mounted is not None:
        arm_mount.set_arm_defaults(plant, mounted, q0[layout.arm])
        return
    for k in range(geometry.num_links):
        plant.GetJointByName(f"arm_joint_{k + 1}").set_default_angle(q0[layout.joint(k + 1)])


def _arm_joints(plant: MultibodyPlant, geometry: RoverArm, mounted: arm_mount.MountedArm | None) -> list:
    """The controlled arm joints of the finalized ``plant``, joint 1 first."""
    if mounted is not None:
        return [plant.GetJointByName(name, mounted.instance) for name in mounted.controlled]
    return [plant.GetJointByName(f"arm_joint_{k + 1}") for k in range(geometry.num_links)]


def actuator_slots(
    plant: MultibodyPlant, geometry: RoverArm, base: RoverBase, *, with_arm: bool = True
) -> ActuatorSlots:
    """Where the base's wheel joints and the arm joints sit in the actuator order of the finalized ``plant``'s
    rover instance (its desired-state port's). Without ``with_arm`` (an arm of a model file, in an instance of
    its own) the arm has no slot here."""
    rover = plant.GetModelInstanceByName(ROVER_MODEL)
    order = [plant.get_joint_actuator(index).joint().name() for index in plant.GetJointActuatorIndices(rover)]
    return ActuatorSlots(
        wheel_angles=tuple(order.index(name) for name in base.angle_joints),
        wheel_rates=tuple(order.index(name) for name in base.rate_joints),
        arm=tuple(order.index(f"arm_joint_{k + 1}") for k in range(geometry.num_links)) if with_arm else (),
        num_actuators=len(order),
    )


def state_layout(
    plant: MultibodyPlant, geometry: RoverArm, wheels: tuple[str, ...], mounted: arm_mount.MountedArm | None
) -> StateLayout:
    """Where the measured quantities sit in the finalized ``plant``: its ``chassis_floating`` joint, the arm's
    controlled joints and tip, and the measured ``wheels`` (joint names, left first)."""
    floating = plant.GetJointByName("chassis_floating")
    if mounted is None:
        tip = plant.GetFrameByName("end_effector")
        body, tool_in_body = tip.body(), tip.GetFixedPoseInBodyFrame().translation()
    else:
        tip = plant.GetFrameByName(mounted.tip_frame, mounted.instance)
        body, tool_in_body = tip.body(), tip.GetFixedPoseInBodyFrame() @ np.asarray(mounted.tip_offset)
    return StateLayout(
        floating_position_start=floating.position_start(),
        floating_velocity_start=floating.velocity_start(),
        arm_position_starts=tuple(joint.position_start() for joint in _arm_joints(plant, geometry, mounted)),
        num_positions=plant.num_positions(),
        end_effector_body=int(body.index()),
        p_LE=tuple(float(v) for v in tool_in_body),
        wheel_velocity_starts=tuple(plant.GetJointByName(name).velocity_start() for name in wheels),
    )


def wheel_setpoint_system(base: RoverBase, num_links: int, num_wheel_setpoints: int) -> LeafSystem:
    """The block that turns the held command ``[u_1, u_2, thetadot]`` into the base's wheel set-points.

    In C++ where the base allows it, so that a sample costs no Python: a ``MatrixGain`` for linear
    set-points (:meth:`RoverBase.wheel_setpoint_matrix`), else a ``SymbolicVectorSystem`` of
    :meth:`RoverBase.wheel_setpoint_expressions`; else (and as the plain form the tests hold the C++
    ones to) a :class:`WheelSetpoints` calling :meth:`RoverBase.wheel_setpoints`.
    """
    matrix = base.wheel_setpoint_matrix()
    if matrix is not None:
        return MatrixGain(np.hstack([matrix, np.zeros((len(matrix), num_links))]))
    command = MakeVectorVariable(2 + num_links, "command")
    expressions = base.wheel_setpoint_expressions(command[0], command[1])
    if expressions is not None:
        return SymbolicVectorSystem(input=command, output=expressions)
    return WheelSetpoints(num_links, base.wheel_setpoints, num_wheel_setpoints)


def tip_and_axle_speed_system(
    plant: MultibodyPlant, layout: StateLayout, rover_length: float, *, tip: bool = True
) -> LeafSystem:
    """``[x_e, y_e, lateral, forward]`` of the plant's state ``[q, v]`` in C++: a ``SymbolicVectorSystem``.

    The tip is the ``end_effector`` frame's origin by Drake's own kinematics on the plant converted to
    ``Expression``; the axle speeds are :func:`~roverarm_drake.systems.rover_arm_measurement.axle_speeds`
    on the symbolic state. The plain form is the ``tip_and_axle_speeds`` output of
    :class:`RoverArmMeasurement` (the body poses); a test holds the two equal. Without ``tip`` (an arm of a
    model file: :class:`~roverarm_drake.systems.model_arm_tip.ModelArmTip` gives its tip task) the output
    is ``[lateral, forward]`` alone, which reads only the chassis's joint.
    """
    state = MakeVectorVariable(2 * layout.num_positions, "x")
    x = np.array([Expression(variable) for variable in state])
    tip_entries = []
    if tip:
        symbolic = plant.ToSymbolic()
        context = symbolic.CreateDefaultContext()
        symbolic.SetPositionsAndVelocities(context, x)
        tip_entries = symbolic.CalcPointsPositions(
            context, symbolic.GetFrameByName("end_effector"), [0.0, 0.0, 0.0], symbolic.world_frame()
        )[:2, 0]
    start = layout.floating_position_start
    velocity = layout.num_positions + layout.floating_velocity_start
    lateral, forward = axle_speeds(
        x[start : start + 3], x[velocity : velocity + 3], x[velocity + 3 : velocity + 6], rover_length, Expression
    )
    return SymbolicVectorSystem(input=state, output=[*tip_entries, lateral, forward])


def add_desired_state(
    builder: DiagramBuilder,
    slots: ActuatorSlots,
    time_step: float,
    initial_arm_angles: np.ndarray,
    wheel_setpoints: OutputPort | None,
    held_command: OutputPort,
    *,
    fused: bool = True,
    constant: np.ndarray | None = None,
) -> OutputPort:
    """The plant's desired state ``[q_d, v_d]`` from the wheel set-points and the held command ``[u_1, u_2, thetadot]``.

    The arm's desired rates are the held ``thetadot``; its desired angles start at
    ``initial_arm_angles`` and integrate those rates at ``time_step``, one update per plant step
    (from the rates held before it); a 0/1 matrix (:meth:`ActuatorSlots.desired_state_matrix`)
    places every set-point in the plant's actuator order.

    ``fused`` (the block's form): one discrete ``AffineSystem`` does all of it, ``x+ = x + h thetadot``
    and ``y = M_a x + [M_w, 0, M_r] [w; u] + M_a theta_0``, so a plant step updates and evaluates one
    system. Otherwise the plain form of the same arithmetic: a ``Demultiplexer`` of the command, a
    ``DiscreteTimeIntegrator``, an ``Adder`` with the initial angles, a ``Multiplexer`` and a
    ``MatrixGain``. A test holds the two equal.

    ``wheel_setpoints`` None: no wheel slot (``slots`` of an arm in a model instance of its own).
    ``constant``: added to the desired state (the held positions of an arm's uncontrolled joints).

    Returns:
        The port that carries the desired state.
    """
    n, w = len(slots.arm), slots.num_wheel_setpoints
    placement = slots.desired_state_matrix()
    if fused:
        placed_wheels, placed_rates, placed_angles = placement[:, :w], placement[:, w : w + n], placement[:, w + n :]
        rover_entries = np.zeros((len(placement), 2))
        rates_of_input = np.hstack([np.zeros((n, w + 2)), np.eye(n)])
        offset = placed_angles @ np.asarray(initial_arm_angles, float)
        servo = builder.AddNamedSystem(
            "desired_state_order" if wheel_setpoints is not None else "arm_desired_state",
            AffineSystem(
                A=np.eye(n),
                B=time_step * rates_of_input,
                f0=np.zeros(n),
                C=placed_angles,
                D=np.hstack([placed_wheels, rover_entries, placed_rates]),
                y0=offset if constant is None else offset + constant,
                time_period=time_step,
            ),
        )
        if wheel_setpoints is None:
            builder.Connect(held_command, servo.get_input_port())
            return servo.get_output_port()
        inputs = builder.AddNamedSystem("setpoints", Multiplexer([w, 2 + n]))
        builder.Connect(wheel_setpoints, inputs.get_input_port(0))
        builder.Connect(held_command, inputs.get_input_port(1))
        builder.Connect(inputs.get_output_port(0), servo.get_input_port())
        return servo.get_output_port()
    held = builder.AddNamedSystem("held_command_parts", Demultiplexer([2, n]))
    arm_integral = builder.AddNamedSystem("arm_rate_integrator", DiscreteTimeIntegrator(n, time_step))
    initial_arm = builder.AddNamedSystem("initial_arm_angles", ConstantVectorSource(initial_arm_angles))
    arm_angles = builder.AddNamedSystem("arm_angle_setpoints", Adder(2, n))
    stacked = builder.AddNamedSystem("setpoints", Multiplexer([w, n, n] if wheel_setpoints is not None else [n, n]))
    placed = builder.AddNamedSystem("desired_state_order", MatrixGain(placement))
    builder.Connect(held_command, held.get_input_port())
    arm_rates = held.get_output_port(1)
    builder.Connect(arm_rates, arm_integral.get_input_port())
    builder.Connect(initial_arm.get_output_port(), arm_angles.get_input_port(0))
    builder.Connect(arm_integral.get_output_port(), arm_angles.get_input_port(1))
    first = 0
    if wheel_setpoints is not None:
        builder.Connect(wheel_setpoints, stacked.get_input_port(0))
        first = 1
    builder.Connect(arm_rates, stacked.get_input_port(first))
    builder.Connect(arm_angles.get_output_port(), stacked.get_input_port(first + 1))
    builder.Connect(stacked.get_output_port(0), placed.get_input_port())
    if constant is None:
        return placed.get_output_port()
    held_positions = builder.AddNamedSystem("held_joint_positions", ConstantVectorSource(constant))
    total = builder.AddNamedSystem("arm_desired_state", Adder(2, len(constant)))
    builder.Connect(placed.get_output_port(), total.get_input_port(0))
    builder.Connect(held_positions.get_output_port(), total.get_input_port(1))
    return total.get_output_port()


def _mount(plant: MultibodyPlant, arm: MultibodyArm, config: MultibodyConfig) -> arm_mount.MountedArm:
    """:func:`~roverarm_drake.multibody.arm_mount.mount_model_arm`, its refusals as ScenarioErrors."""
    try:
        return arm_mount.mount_model_arm(plant, arm, config.wheel_radius, config.arm_gains)
    except MultibodyConfigError as error:
        raise ScenarioError(str(error)) from None
    except ValueError as error:
        raise arm_file_refusal(error) from None


def arm_file_refusal(error: ValueError) -> ScenarioError:
    """A :class:`MultibodyArm`'s refusal to load its model into the rover's plant, naming ``robot.arm.file``."""
    name, _, message = str(error).partition(": ")
    return ScenarioError(f"robot.arm.file: {message}" if name in ("model_file", "model_text") else str(error))


def make_multibody_plant(
    scenario: Scenario,
    robot: RoverArm | None = None,
    *,
    check_meshes: bool = False,
    plan: ControlPlan | None = None,
) -> MultibodyRoverArm:
    """The physical rover-mounted arm of ``scenario`` as one block with the kinematic plant's ports.

    Args:
        scenario: a validated scenario.
        robot: the robot model of the scenario's plan (an arm of a model file: its ``MultibodyArm``, built
            from the scenario when None).
        check_meshes: refuse an arm whose visual meshes Meshcat cannot draw (for a diagram with Meshcat).
        plan: the scenario's control plan; with obstacles, they and the robot's collision primitives join the
            plant's SceneGraph (:mod:`~roverarm_drake.multibody.obstacles`; the planar arm only).

    Raises:
        ScenarioError: the geometry and the ``multibody:`` section do not fit together, the rover cannot
            carry the arm of the model file, or the plan's obstacles do not fit the rover.

    With ``multibody.own_base`` the whole model of the arm's file is the plant, on its own wheels and casters
    (:func:`~roverarm_drake.multibody.own_base.make_own_base_plant`).
    """
    if scenario.multibody.own_base is not None:
        from roverarm_drake.multibody.own_base import make_own_base_plant  # it builds on this module

        return make_own_base_plant(scenario, robot, check_meshes=check_meshes)
    check_multibody_scenario(scenario)
    geometry = scenario.geometry
    model_arm = None
    if scenario.model_arm is not None:
        model_arm = (robot or build_robot(scenario)).arm
    base = base_of(geometry, rover_config(scenario))
    config = base.config  # with the drive's defaults and wheel sizes
    q0 = np.asarray(scenario.initial_configuration, float)
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlant(plant_config(config), builder)
    parser = Parser(plant)
    parser.AddModelsFromString(rover_arm_sdf(geometry, rover_config(scenario), planar_arm=model_arm is None), "sdf")
    parser.AddModelsFromString(ground_sdf(config), "sdf")
    plant.AddJoint(RpyFloatingJoint("chassis_floating", plant.world_frame(), plant.GetFrameByName("P")))
    mounted = None if model_arm is None else _mount(plant, model_arm, config)
    obstacle_geometry = None
    if plan is not None and plan.obstacles:
        try:
            obstacle_geometry = register_obstacle_geometry(
                plant, plan.robot, plan.collision_geometry, plan.obstacles, config
            )
        except MultibodyConfigError as error:
            raise ScenarioError(str(error)) from None
    plant.Finalize()
    if obstacle_geometry is not None:
        filter_obstacle_collisions(plant, scene_graph, obstacle_geometry, plan.self_collision_pairs)
    if mounted is not None and check_meshes:
        try:
            arm_mount.check_meshcat_meshes(plant, scene_graph, mounted)
        except MultibodyConfigError as error:
            raise ScenarioError(str(error)) from None
    set_initial_configuration(plant, geometry, q0, config.wheel_radius, mounted)

    rover = plant.GetModelInstanceByName(ROVER_MODEL)
    # The low-level controller samples its command once per plant step, or at the controller's
    # sample period when the scenario sets one (a digital servo loop): a C++ ZeroOrderHold. All of
    # it is C++: the wheel set-points of the held command (wheel_setpoint_system, once per sample),
    # the arm angle set-points that integrate the held rates at the plant's step, and a 0/1 matrix
    # that places every set-point in the plant's desired-state order.
    slots = actuator_slots(plant, geometry, base, with_arm=mounted is None)
    n = geometry.num_links if mounted is None else len(mounted.controlled)
    sample_period = scenario.controller.sample_period or config.time_step
    sampler = builder.AddNamedSystem("command_sampler", ZeroOrderHold(sample_period, geometry.layout.num_commands))
    setpoints = builder.AddNamedSystem("wheel_setpoints", wheel_setpoint_system(base, n, slots.num_wheel_setpoints))
    builder.Connect(sampler.get_output_port(), setpoints.get_input_port())
    if mounted is None:
        desired_state = add_desired_state(
            builder,
            slots,
            config.time_step,
            q0[geometry.layout.arm],
            setpoints.get_output_port(),
            sampler.get_output_port(),
        )
        builder.Connect(desired_state, plant.get_desired_state_input_port(rover))
    else:
        # The wheels in the rover's instance; the arm, in its own, follows the integrated rates and holds
        # its other joints, with gravity compensated as the actuators' feed-forward.
        wheels = builder.AddNamedSystem("desired_state_order", MatrixGain(slots.desired_state_matrix()))
        builder.Connect(setpoints.get_output_port(), wheels.get_input_port())
        builder.Connect(wheels.get_output_port(), plant.get_desired_state_input_port(rover))
        order = arm_mount.arm_actuator_order(plant, mounted)
        arm_slots = ActuatorSlots((), (), tuple(order.index(name) for name in mounted.controlled), len(order))
        arm_desired = add_desired_state(
            builder,
            arm_slots,
            config.time_step,
            q0[geometry.layout.arm],
            None,
            sampler.get_output_port(),
            constant=arm_mount.held_desired_state(plant, mounted),
        )
        builder.Connect(arm_desired, plant.get_desired_state_input_port(mounted.instance))
        arm_mount.add_gravity_compensation(builder, plant, mounted)
    layout = state_layout(plant, geometry, base.measured_wheels, mounted)
    block = add_measurements(
        builder, plant, scene_graph, scenario, layout, sampler, setpoints, sample_period, mounted, model_arm
    )
    return dataclasses.replace(block, obstacle_geometry=obstacle_geometry)


def add_measurements(
    builder: DiagramBuilder,
    plant: MultibodyPlant,
    scene_graph: SceneGraph,
    scenario: Scenario,
    layout: StateLayout,
    sampler: ZeroOrderHold,
    setpoints: LeafSystem,
    sample_period: float,
    mounted: arm_mount.MountedArm | None,
    model_arm: MultibodyArm | None,
) -> MultibodyRoverArm:
    """The block's measurements and ports around the finalized, servoed ``plant``; builds the block.

    The :class:`RoverArmMeasurement` (the divergence check at every sample), the entries of the state read
    off by 0/1 selections (configuration, tilt, wheel speeds), the tip and axle speeds in C++ (the tip task
    of an arm of a model file from its tip body's pose, :class:`ModelArmTip`), and the exported ports.
    """
    geometry = scenario.geometry
    measurement = builder.AddNamedSystem(
        "rover_arm_measurement", RoverArmMeasurement(geometry, layout, scenario.multibody.tip_over_angle, sample_period)
    )
    builder.Connect(plant.get_state_output_port(), measurement.GetInputPort("multibody_state"))
    builder.Connect(plant.get_body_poses_output_port(), measurement.GetInputPort("body_poses"))
    builder.ExportInput(sampler.get_input_port(), "command")
    # Entries of the state are read off in C++ (a 0/1 MatrixGain): the controller's configuration
    # at every sample costs no Python call.
    selected = {"configuration": layout.configuration_indices, "chassis_tilt": layout.tilt_indices}
    if layout.wheel_speed_indices:  # a differential drive, as the kinematic plant has it
        selected["wheel_speeds"] = layout.wheel_speed_indices
    outputs = {}
    for name, indices in selected.items():
        selection = builder.AddNamedSystem(name, MatrixGain(layout.selection_matrix(indices)))
        builder.Connect(plant.get_state_output_port(), selection.get_input_port())
        outputs[name] = selection.get_output_port()
    # The tip and the axle speeds in C++ too (tested equal to the measurement's own output); the tip task of
    # an arm of a model file from its tip body's pose.
    tip_and_speeds = builder.AddNamedSystem(
        "tip_and_axle_speeds",
        tip_and_axle_speed_system(plant, layout, geometry.rover_length, tip=mounted is None),
    )
    builder.Connect(plant.get_state_output_port(), tip_and_speeds.get_input_port())
    names = ("end_effector_position", "rear_axle_lateral_speed", "rear_axle_forward_speed")
    if mounted is not None:
        tip_frame = plant.GetFrameByName(mounted.tip_frame, mounted.instance)
        tip = builder.AddNamedSystem(
            "model_arm_tip",
            ModelArmTip(
                model_arm.tip_task,
                int(tip_frame.body().index()),
                tip_frame.GetFixedPoseInBodyFrame(),
                np.asarray(mounted.tip_offset),
            ),
        )
        builder.Connect(plant.get_body_poses_output_port(), tip.get_input_port())
        outputs["end_effector_position"] = tip.get_output_port()
        names = names[1:]
    parts = builder.AddNamedSystem("tip_and_axle_speed_parts", Demultiplexer([2, 1, 1][-len(names) :]))
    builder.Connect(tip_and_speeds.get_output_port(), parts.get_input_port())
    for k, name in enumerate(names):
        outputs[name] = parts.get_output_port(k)
    for name in ("configuration", "end_effector_position", "rear_axle_lateral_speed", *EXTRA_OUTPUTS, "wheel_speeds"):
        if name in outputs:
            builder.ExportOutput(outputs[name], name)
    builder.ExportOutput(plant.get_state_output_port(), "multibody_state")
    builder.ExportOutput(scene_graph.get_query_output_port(), "query_object")
    diagram = builder.Build()
    diagram.set_name(PLANT_NAME)
    return MultibodyRoverArm(diagram, plant, scene_graph, sampler, setpoints, measurement, mounted)
