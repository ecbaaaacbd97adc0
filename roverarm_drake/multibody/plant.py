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

from roverarm_drake.model.robot import RoverArm
from roverarm_drake.multibody.bases import RoverBase, base_of
from roverarm_drake.multibody.model import ROVER_MODEL, check_model_geometry, ground_sdf, rover_arm_sdf
from roverarm_drake.scenario.multibody_config import MultibodyConfig, MultibodyConfigError
from roverarm_drake.scenario.schema import MODEL_ARM_PLANT, Scenario, ScenarioError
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
    """

    diagram: Diagram
    plant: MultibodyPlant
    scene_graph: SceneGraph
    sampler: ZeroOrderHold
    setpoints: LeafSystem
    measurement: RoverArmMeasurement


def check_multibody_scenario(scenario: Scenario) -> None:
    """The checks that need both the geometry and the ``multibody:`` section.

    Raises:
        ScenarioError: one line naming the field.
    """
    if scenario.model_arm is not None:
        raise ScenarioError(MODEL_ARM_PLANT)
    try:
        check_model_geometry(scenario.geometry, scenario.multibody)
    except MultibodyConfigError as error:
        raise ScenarioError(str(error)) from None


def _plant_config(config: MultibodyConfig) -> MultibodyPlantConfig:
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


def _set_initial_configuration(plant: MultibodyPlant, geometry: RoverArm, q0: np.ndarray, radius: float):
    floating = plant.GetJointByName("chassis_floating")
    layout = geometry.layout
    floating.set_default_angles([0.0, 0.0, q0[layout.heading]])
    floating.set_default_translation([q0[layout.x], q0[layout.y], radius])
    for k in range(geometry.num_links):
        plant.GetJointByName(f"arm_joint_{k + 1}").set_default_angle(q0[layout.joint(k + 1)])


def actuator_slots(plant: MultibodyPlant, geometry: RoverArm, base: RoverBase) -> ActuatorSlots:
    """Where the base's wheel joints and the arm joints sit in the finalized ``plant``'s actuator order."""
    order = [plant.get_joint_actuator(index).joint().name() for index in plant.GetJointActuatorIndices()]
    return ActuatorSlots(
        wheel_angles=tuple(order.index(name) for name in base.angle_joints),
        wheel_rates=tuple(order.index(name) for name in base.rate_joints),
        arm=tuple(order.index(f"arm_joint_{k + 1}") for k in range(geometry.num_links)),
        num_actuators=len(order),
    )


def _state_layout(plant: MultibodyPlant, geometry: RoverArm, base: RoverBase) -> StateLayout:
    floating = plant.GetJointByName("chassis_floating")
    tip = plant.GetFrameByName("end_effector")
    return StateLayout(
        floating_position_start=floating.position_start(),
        floating_velocity_start=floating.velocity_start(),
        arm_position_starts=tuple(
            plant.GetJointByName(f"arm_joint_{k + 1}").position_start() for k in range(geometry.num_links)
        ),
        num_positions=plant.num_positions(),
        end_effector_body=int(tip.body().index()),
        p_LE=tuple(tip.GetFixedPoseInBodyFrame().translation()),
        wheel_velocity_starts=tuple(plant.GetJointByName(name).velocity_start() for name in base.measured_wheels),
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


def tip_and_axle_speed_system(plant: MultibodyPlant, layout: StateLayout, rover_length: float) -> LeafSystem:
    """``[x_e, y_e, lateral, forward]`` of the plant's state ``[q, v]`` in C++: a ``SymbolicVectorSystem``.

    The tip is the ``end_effector`` frame's origin by Drake's own kinematics on the plant converted to
    ``Expression``; the axle speeds are :func:`~roverarm_drake.systems.rover_arm_measurement.axle_speeds`
    on the symbolic state. The plain form is the ``tip_and_axle_speeds`` output of
    :class:`RoverArmMeasurement` (the body poses); a test holds the two equal.
    """
    symbolic = plant.ToSymbolic()
    context = symbolic.CreateDefaultContext()
    state = MakeVectorVariable(2 * layout.num_positions, "x")
    x = np.array([Expression(variable) for variable in state])
    symbolic.SetPositionsAndVelocities(context, x)
    tip = symbolic.CalcPointsPositions(
        context, symbolic.GetFrameByName("end_effector"), [0.0, 0.0, 0.0], symbolic.world_frame()
    )[:2, 0]
    start = layout.floating_position_start
    velocity = layout.num_positions + layout.floating_velocity_start
    lateral, forward = axle_speeds(
        x[start : start + 3], x[velocity : velocity + 3], x[velocity + 3 : velocity + 6], rover_length, Expression
    )
    return SymbolicVectorSystem(input=state, output=[*tip, lateral, forward])


def add_desired_state(
    builder: DiagramBuilder,
    slots: ActuatorSlots,
    time_step: float,
    initial_arm_angles: np.ndarray,
    wheel_setpoints: OutputPort,
    held_command: OutputPort,
    *,
    fused: bool = True,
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

    Returns:
        The port that carries the desired state.
    """
    n, w = len(slots.arm), slots.num_wheel_setpoints
    placement = slots.desired_state_matrix()
    if fused:
        placed_wheels, placed_rates, placed_angles = placement[:, :w], placement[:, w : w + n], placement[:, w + n :]
        rover_entries = np.zeros((len(placement), 2))
        rates_of_input = np.hstack([np.zeros((n, w + 2)), np.eye(n)])
        servo = builder.AddNamedSystem(
            "desired_state_order",
            AffineSystem(
                A=np.eye(n),
                B=time_step * rates_of_input,
                f0=np.zeros(n),
                C=placed_angles,
                D=np.hstack([placed_wheels, rover_entries, placed_rates]),
                y0=placed_angles @ np.asarray(initial_arm_angles, float),
                time_period=time_step,
            ),
        )
        inputs = builder.AddNamedSystem("setpoints", Multiplexer([w, 2 + n]))
        builder.Connect(wheel_setpoints, inputs.get_input_port(0))
        builder.Connect(held_command, inputs.get_input_port(1))
        builder.Connect(inputs.get_output_port(0), servo.get_input_port())
        return servo.get_output_port()
    held = builder.AddNamedSystem("held_command_parts", Demultiplexer([2, n]))
    arm_integral = builder.AddNamedSystem("arm_rate_integrator", DiscreteTimeIntegrator(n, time_step))
    initial_arm = builder.AddNamedSystem("initial_arm_angles", ConstantVectorSource(initial_arm_angles))
    arm_angles = builder.AddNamedSystem("arm_angle_setpoints", Adder(2, n))
    stacked = builder.AddNamedSystem("setpoints", Multiplexer([w, n, n]))
    placed = builder.AddNamedSystem("desired_state_order", MatrixGain(placement))
    builder.Connect(held_command, held.get_input_port())
    arm_rates = held.get_output_port(1)
    builder.Connect(arm_rates, arm_integral.get_input_port())
    builder.Connect(initial_arm.get_output_port(), arm_angles.get_input_port(0))
    builder.Connect(arm_integral.get_output_port(), arm_angles.get_input_port(1))
    builder.Connect(wheel_setpoints, stacked.get_input_port(0))
    builder.Connect(arm_rates, stacked.get_input_port(1))
    builder.Connect(arm_angles.get_output_port(), stacked.get_input_port(2))
    builder.Connect(stacked.get_output_port(0), placed.get_input_port())
    return placed.get_output_port()


def make_multibody_plant(scenario: Scenario) -> MultibodyRoverArm:
    """The physical rover-mounted arm of ``scenario`` as one block with the kinematic plant's ports.

    Raises:
        ScenarioError: the geometry and the ``multibody:`` section do not fit together.
    """
    check_multibody_scenario(scenario)
    geometry = scenario.geometry
    base = base_of(geometry, scenario.multibody)
    config = base.config  # with the drive's defaults and wheel sizes
    q0 = np.asarray(scenario.initial_configuration, float)
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlant(_plant_config(config), builder)
    parser = Parser(plant)
    parser.AddModelsFromString(rover_arm_sdf(geometry, scenario.multibody), "sdf")
    parser.AddModelsFromString(ground_sdf(config), "sdf")
    plant.AddJoint(RpyFloatingJoint("chassis_floating", plant.world_frame(), plant.GetFrameByName("P")))
    plant.Finalize()
    _set_initial_configuration(plant, geometry, q0, config.wheel_radius)

    rover = plant.GetModelInstanceByName(ROVER_MODEL)
    # The low-level controller samples its command once per plant step, or at the controller's
    # sample period when the scenario sets one (a digital servo loop): a C++ ZeroOrderHold. All of
    # it is C++: the wheel set-points of the held command (wheel_setpoint_system, once per sample),
    # the arm angle set-points that integrate the held rates at the plant's step, and a 0/1 matrix
    # that places every set-point in the plant's desired-state order.
    slots = actuator_slots(plant, geometry, base)
    n = geometry.num_links
    sample_period = scenario.controller.sample_period or config.time_step
    sampler = builder.AddNamedSystem("command_sampler", ZeroOrderHold(sample_period, geometry.layout.num_commands))
    setpoints = builder.AddNamedSystem("wheel_setpoints", wheel_setpoint_system(base, n, slots.num_wheel_setpoints))
    builder.Connect(sampler.get_output_port(), setpoints.get_input_port())
    desired_state = add_desired_state(
        builder,
        slots,
        config.time_step,
        q0[geometry.layout.arm],
        setpoints.get_output_port(),
        sampler.get_output_port(),
    )
    builder.Connect(desired_state, plant.get_desired_state_input_port(rover))
    layout = _state_layout(plant, geometry, base)
    measurement = builder.AddNamedSystem(
        "rover_arm_measurement", RoverArmMeasurement(geometry, layout, config.tip_over_angle, sample_period)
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
    # The tip and the axle speeds in C++ too (tested equal to the measurement's own output).
    tip_and_speeds = builder.AddNamedSystem(
        "tip_and_axle_speeds", tip_and_axle_speed_system(plant, layout, geometry.rover_length)
    )
    builder.Connect(plant.get_state_output_port(), tip_and_speeds.get_input_port())
    parts = builder.AddNamedSystem("tip_and_axle_speed_parts", Demultiplexer([2, 1, 1]))
    builder.Connect(tip_and_speeds.get_output_port(), parts.get_input_port())
    for k, name in enumerate(("end_effector_position", "rear_axle_lateral_speed", "rear_axle_forward_speed")):
        outputs[name] = parts.get_output_port(k)
    for name in ("configuration", "end_effector_position", "rear_axle_lateral_speed", *EXTRA_OUTPUTS, "wheel_speeds"):
        if name in outputs:
            builder.ExportOutput(outputs[name], name)
    builder.ExportOutput(plant.get_state_output_port(), "multibody_state")
    builder.ExportOutput(scene_graph.get_query_output_port(), "query_object")
    diagram = builder.Build()
    diagram.set_name(PLANT_NAME)
    return MultibodyRoverArm(diagram, plant, scene_graph, sampler, setpoints, measurement)
