"""The multibody variant: the model, its two LeafSystems, the plant block's contract, the full paper run."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, SymbolicVectorSystem, ZeroOrderHold

from roverarm_drake.apps.bench import plant_block_simulator
from roverarm_drake.model.kinematics import ackermann_front_wheels, end_effector_position
from roverarm_drake.multibody.bases import base_of
from roverarm_drake.multibody.diagram import make_multibody_diagram, sampled_commands
from roverarm_drake.multibody.model import ROVER_MODEL
from roverarm_drake.multibody.plant import (
    PLANT_NAME,
    actuator_slots,
    add_desired_state,
    make_multibody_plant,
    wheel_setpoint_system,
)
from roverarm_drake.run.builders import make_kinematic_diagram
from roverarm_drake.run.results import summarize
from roverarm_drake.run.simulation import first_non_finite_state, simulate
from roverarm_drake.scenario.schema import ScenarioError, load_scenario, parse_scenario
from roverarm_drake.systems.configuration_controller import ConfigurationController
from roverarm_drake.systems.rover_arm_measurement import RoverDivergedError
from roverarm_drake.systems.task_trajectory_source import TaskTrajectorySource, straight_line_task_trajectory
from roverarm_drake.systems.wheel_and_arm_setpoints import WheelSetpoints
from roverarm_drake.testing import assert_no_slip, assert_nonholonomic, assert_reaches

from .conftest import SCENARIOS


@pytest.fixture(scope="module")
def scenario():
    return load_scenario("paper_multibody")


@pytest.fixture(scope="module")
def paper_multibody(simulate_scenario):
    """The one full multibody run of the suite (about 0.6 s of wall time on 2 cores); the file names its plant."""
    return simulate_scenario("paper_multibody")


@pytest.fixture(scope="module")
def paper_multibody_kinematic(simulate_scenario):
    return simulate_scenario("paper_multibody", plant="kinematic")


def test_paper_multibody_names_its_plant(scenario, paper_multibody, paper_multibody_kinematic):
    assert scenario.plant == "multibody"
    assert paper_multibody.plant == "multibody" and "rear_axle_forward_speed" in paper_multibody.signals
    assert paper_multibody_kinematic.plant == "kinematic"
    assert "rear_axle_forward_speed" not in paper_multibody_kinematic.signals


def test_the_same_controller_class_with_the_same_parameters_drives_both_plants(scenario):
    kinematic, multibody = make_kinematic_diagram(scenario), make_multibody_diagram(scenario)
    assert type(kinematic.controller) is ConfigurationController
    assert type(multibody.controller) is type(kinematic.controller)
    contexts = [built.controller.CreateDefaultContext() for built in (kinematic, multibody)]
    weights = [
        built.controller.weights(context) for built, context in zip((kinematic, multibody), contexts, strict=True)
    ]
    for name in ("velocity", "task", "gains"):
        assert_allclose(getattr(weights[1], name), getattr(weights[0], name), atol=0, err_msg=name)
    assert multibody.controller.law.robot == kinematic.controller.law.robot
    assert multibody.controller.law.tasks == kinematic.controller.law.tasks
    for setting in ("limits", "solver", "sample_period", "robustness", "num_phases"):
        assert getattr(multibody.controller, setting) == getattr(kinematic.controller, setting), setting
    assert multibody.controller.sample_period == scenario.controller.sample_period
    assert kinematic.plant.get_name() == "nonholonomic_rover_arm_plant"
    assert multibody.plant.get_name() == PLANT_NAME
    for built in (kinematic, multibody):
        assert built.diagram.GetSubsystemByName("configuration_controller") is built.controller


def test_plant_block_has_the_kinematic_plants_ports(scenario):
    block = make_multibody_plant(scenario).diagram
    kinematic = make_kinematic_diagram(scenario).plant
    command = block.GetInputPort("command")
    assert command.size() == kinematic.GetInputPort("command").size() == 4
    for name in ("configuration", "end_effector_position", "rear_axle_lateral_speed"):
        assert block.GetOutputPort(name).size() == kinematic.GetOutputPort(name).size(), name
        # The contract's outputs are measured from the state: no direct feedthrough from the command.
        assert not block.HasDirectFeedthrough(command.get_index(), block.GetOutputPort(name).get_index()), name


def test_plant_block_starts_at_the_initial_configuration(scenario):
    block = make_multibody_plant(scenario).diagram
    context = block.CreateDefaultContext()
    q0 = np.asarray(scenario.initial_configuration)
    assert_allclose(block.GetOutputPort("configuration").Eval(context), q0, atol=1e-12)
    # The tip from the MultibodyPlant's kinematics agrees with kinematics.py at rest on flat ground.
    expected = end_effector_position(q0, scenario.geometry)
    assert_allclose(block.GetOutputPort("end_effector_position").Eval(context), expected, atol=1e-12)
    assert_allclose(block.GetOutputPort("rear_axle_lateral_speed").Eval(context), [0.0], atol=0)


def test_setpoints_are_ackermann_angles_wheel_speeds_and_integrated_arm_rates(scenario):
    """The sampled set-points, placed in the plant's desired state, then the arm angles one plant step on."""
    rover = make_multibody_plant(scenario)
    block, plant = rover.diagram, rover.plant
    context = block.CreateDefaultContext()
    speed, steering, arm_rates = 0.3, 0.4, np.array([1.0, -0.5])
    block.GetInputPort("command").FixValue(context, [speed, steering, *arm_rates])
    simulator = Simulator(block, context)
    simulator.AdvanceTo(0.0)  # the sample at t = 0
    plant_context = plant.GetMyContextFromRoot(context)
    rover_instance = plant.GetModelInstanceByName(ROVER_MODEL)
    desired = plant.get_desired_state_input_port(rover_instance).Eval(plant_context)
    names = [plant.get_joint_actuator(index).joint().name() for index in plant.GetJointActuatorIndices()]
    m = len(names)
    q_d = dict(zip(names, desired[:m], strict=True))
    v_d = dict(zip(names, desired[m:], strict=True))
    config, length = base_of(scenario.geometry, scenario.multibody).config, scenario.geometry.rover_length
    half_track = config.track_width / 2
    # Ackermann: each front wheel's axle line passes through the one turning centre on the rear axle line,
    # at l / tan(gamma) to the left of R.
    centre = length / np.tan(steering)
    for side, offset in (("left", half_track), ("right", -half_track)):
        angle = q_d[f"front_{side}_steering"]
        assert_allclose(offset + length / np.tan(angle), centre, rtol=1e-12, err_msg=side)
        # Each wheel rolls at its own speed: the turning rate times its distance from the centre.
        rate = speed * np.sin(steering) / length
        ground_speed = rate * np.hypot(length, centre - offset)
        assert_allclose(v_d[f"front_{side}_drive"] * config.wheel_radius, ground_speed, rtol=1e-12, err_msg=side)
        assert v_d[f"front_{side}_steering"] == 0.0 and q_d[f"front_{side}_drive"] == 0.0
    assert q_d["front_left_steering"] > steering > q_d["front_right_steering"]  # inner wheel turns more
    assert_allclose([v_d["arm_joint_1"], v_d["arm_joint_2"]], arm_rates, atol=0)
    assert_allclose([q_d["arm_joint_1"], q_d["arm_joint_2"]], scenario.initial_configuration[3:], atol=0)
    # At t = 3 h the integrator has made its updates at 0, h and 2 h; the one at 0 saw the
    # set-points from before the first sample (zero), so the arm set-points moved by 2 h thetadot.
    simulator.AdvanceTo(3 * config.time_step)
    desired = plant.get_desired_state_input_port(rover_instance).Eval(plant_context)
    q_d = dict(zip(names, desired[:m], strict=True))
    expected = np.asarray(scenario.initial_configuration[3:]) + 2 * config.time_step * arm_rates
    assert_allclose([q_d["arm_joint_1"], q_d["arm_joint_2"]], expected, atol=1e-15)


def test_the_cars_wheel_setpoints_in_cpp_are_the_bases_own(scenario):
    """The car's set-points come from a SymbolicVectorSystem: equal to ``wheel_setpoints`` (the plain form)
    over speeds of both signs and steering angles past where the inner wheel's line points backwards."""
    base = base_of(scenario.geometry, scenario.multibody)
    block = make_multibody_plant(scenario).setpoints
    assert isinstance(block, SymbolicVectorSystem)
    plain = wheel_setpoint_system(_WithoutExpressions(base), 2, 4)
    assert isinstance(plain, WheelSetpoints)
    contexts = block.CreateDefaultContext(), plain.CreateDefaultContext()
    length, half_track = scenario.geometry.rover_length, base.config.track_width / 2
    inner_wheel_reversed = 0
    for speed in (-0.4, -0.01, 0.0, 0.05, 0.3):
        for steering in np.linspace(-1.5707963268, 1.5707963268, 41):
            command = [speed, steering, 0.7, -0.2]
            values = []
            for system, context in zip((block, plain), contexts, strict=True):
                system.get_input_port().FixValue(context, command)
                values.append(system.get_output_port().Eval(context).copy())
            assert_allclose(values[0], values[1], rtol=1e-14, atol=1e-14, err_msg=str(command))
            inner_wheel_reversed += length * np.cos(steering) < half_track * abs(np.sin(steering))
    assert inner_wheel_reversed > 0  # the grid reaches the branch where a wheel's line points backwards


@pytest.mark.parametrize("name", ["paper_multibody", "diff_drive_multibody"])
def test_the_tip_and_axle_speeds_in_cpp_are_the_measurements_own(name):
    """The block's tip and axle-speed ports (a SymbolicVectorSystem of the state) equal the plain form,
    RoverArmMeasurement's output from the body poses, on states away from the start (roll and pitch too)."""
    rover = make_multibody_plant(load_scenario(name))
    block, plant = rover.diagram, rover.plant
    context = block.CreateDefaultContext()
    plant_context = plant.GetMyMutableContextFromRoot(context)
    measurement_context = rover.measurement.GetMyContextFromRoot(context)
    start = plant.GetPositionsAndVelocities(plant_context)
    rng = np.random.default_rng(3)
    ports = ("end_effector_position", "rear_axle_lateral_speed", "rear_axle_forward_speed")
    for _ in range(20):
        plant.SetPositionsAndVelocities(plant_context, start + rng.uniform(-0.5, 0.5, start.size))
        fast = np.concatenate([block.GetOutputPort(port).Eval(context) for port in ports])
        plain = rover.measurement.GetOutputPort("tip_and_axle_speeds").Eval(measurement_context)
        assert np.abs(plain[2:]).min() > 1e-3  # the speeds are not trivially zero
        assert_allclose(fast, plain, rtol=0, atol=1e-14)


def test_the_plant_block_replaying_the_runs_commands_makes_the_runs_motion(scenario):
    """The bench's second yardstick: the block alone, fed the run's sampled commands by a C++ source,
    ends in the whole run's multibody state (the same problem, without the controller)."""
    built = make_multibody_diagram(scenario, logged_ports=())
    whole = Simulator(built.diagram)
    whole.AdvanceTo(scenario.simulation_duration)
    expected = built.plant.GetOutputPort("multibody_state").Eval(built.plant.GetMyContextFromRoot(whole.get_context()))
    replay = plant_block_simulator(scenario, sampled_commands(scenario))
    replay.AdvanceTo(scenario.simulation_duration)
    block = next(system for system in replay.get_system().GetSystems() if system.get_name() == PLANT_NAME)
    state = block.GetOutputPort("multibody_state").Eval(block.GetMyContextFromRoot(replay.get_context()))
    assert replay.get_num_steps_taken() == whole.get_num_steps_taken()
    assert np.abs(state - expected).max() <= 1e-12
    moved = block.GetOutputPort("configuration").Eval(block.GetMyContextFromRoot(replay.get_context()))
    assert np.linalg.norm(moved[:3] - scenario.initial_configuration[:3]) > 0.1  # x_f, y_f, phi: it drove


def test_the_fused_servo_setpoints_are_the_plain_chains(scenario):
    """add_desired_state's one AffineSystem gives the plain chain's desired state (integrator, adder,
    multiplexer, placement), step by step, while the held command changes."""
    rover = make_multibody_plant(scenario)
    slots = actuator_slots(rover.plant, scenario.geometry, base_of(scenario.geometry, scenario.multibody))
    step, start = scenario.multibody.time_step, np.asarray(scenario.initial_configuration[3:])
    wheels = np.array([0.1, -0.05, 3.0, 2.5])
    outputs = []
    for fused in (True, False):
        builder = DiagramBuilder()
        held = builder.AddSystem(ZeroOrderHold(5 * step, 4))
        source = builder.AddSystem(ConstantVectorSource(wheels))
        port = add_desired_state(
            builder, slots, step, start, source.get_output_port(), held.get_output_port(), fused=fused
        )
        builder.ExportInput(held.get_input_port(), "command")
        builder.ExportOutput(port, "desired_state")
        diagram = builder.Build()
        context = diagram.CreateDefaultContext()
        simulator = Simulator(diagram, context)
        values = []
        for k in range(40):
            diagram.get_input_port().FixValue(context, [0.2, 0.1, np.sin(k), np.cos(3 * k)])
            simulator.AdvanceTo(k * step)
            values.append(diagram.get_output_port().Eval(context).copy())
        outputs.append(np.array(values))
    assert np.ptp(outputs[1][:, slots.arm[0]]) > 1e-3  # the arm's angle set-points moved
    assert_allclose(outputs[0], outputs[1], rtol=0, atol=1e-15)


@pytest.mark.parametrize(
    ("values", "found"),
    [((0.0, 0.0), False), ((1e308, 1e308), False), ((np.nan, 0.0), True), ((0.0, -np.inf), True)],
    ids=["finite", "finite-but-the-sum-overflows", "nan", "minus-infinity"],
)
def test_the_runs_finite_check_names_exactly_the_non_finite_states(scenario, values, found):
    """simulate's monitor check on the multibody diagram's state: its quick sum decides only "all finite";
    anything else goes to the entry-by-entry walk, so a huge finite state is never reported."""
    built = make_multibody_diagram(scenario, logged_ports=())
    context = built.diagram.CreateDefaultContext()
    plant = built.plant.GetSubsystemByName("plant")  # the MultibodyPlant inside the block
    plant_context = plant.GetMyMutableContextFromRoot(context)
    state = plant.GetPositionsAndVelocities(plant_context)
    state[-2:] = values
    plant_context.get_mutable_discrete_state(0).SetFromVector(state)  # the plant's [q, v]
    with np.errstate(over="ignore"):
        where = first_non_finite_state(built.diagram, context)
    assert (where is not None) == found
    if found:
        entry = len(state) - 2 + int(np.isfinite(values[0]))
        assert f"discrete state group 0 entry {entry} = " in where and "of plant)" in where


def test_ackermann_straight_ahead_and_reverse():
    angles, speeds = ackermann_front_wheels(0.2, 0.0, 0.2, 0.14)
    assert_allclose(angles, 0.0, atol=0)
    assert_allclose(speeds, 0.2, atol=0)
    angles_back, speeds_back = ackermann_front_wheels(-0.2, 0.3, 0.2, 0.14)
    assert_allclose(angles_back, ackermann_front_wheels(0.2, 0.3, 0.2, 0.14)[0], atol=0)
    assert np.all(speeds_back < 0)


class _WithoutExpressions:
    """A base as given, without a symbolic form of its set-points (so the Python block is used)."""

    def __init__(self, base):
        self._base = base

    def __getattr__(self, name):
        return getattr(self._base, name)

    def wheel_setpoint_expressions(self, speed, second):
        return None


def _check_at_start(rover, state):
    """The measurement alone on ``state``: its check runs at t = 0 (a periodic event at offset 0)."""
    measurement = rover.measurement
    context = measurement.CreateDefaultContext()
    measurement.GetInputPort("multibody_state").FixValue(context, state)
    Simulator(measurement, context).Initialize()


@pytest.mark.parametrize(
    ("entry", "value", "message"),
    [
        (0, np.nan, "no longer finite"),
        (-1, np.inf, "no longer finite"),
        (0, 0.8, r"tipped over at t = 0\.0000 s: chassis roll 45\.8366 deg exceeds multibody\.tip_over_angle"),
        (1, -0.9, r"chassis pitch 51\.5662 deg exceeds"),
    ],
)
def test_measurement_stops_a_non_finite_or_tipped_state(scenario, entry, value, message):
    rover = make_multibody_plant(scenario)
    state = rover.plant.GetPositionsAndVelocities(rover.plant.CreateDefaultContext())
    _check_at_start(rover, state)  # the initial state passes
    state[entry] = value  # entries 0 and 1 are the chassis's roll and pitch
    with pytest.raises(RoverDivergedError, match=message):
        _check_at_start(rover, state)


def test_quintic_time_scaling_is_smooth_and_ends_at_rest():
    start, target, duration = np.array([0.0, 1.0, 2.0]), np.array([1.0, 3.0, 2.5]), 2.0
    trajectory = straight_line_task_trajectory(start, target, duration, time_scaling="quintic")
    rate, acceleration = trajectory.MakeDerivative(1), trajectory.MakeDerivative(2)
    assert_allclose(trajectory.value(0.0)[:, 0], start, atol=1e-15)
    assert_allclose(trajectory.value(duration)[:, 0], target, atol=1e-14)
    assert_allclose(trajectory.value(duration / 2)[:, 0], (start + target) / 2, atol=1e-14)
    for time in (0.0, duration):
        assert_allclose(rate.value(time)[:, 0], 0.0, atol=1e-14, err_msg=f"rate at {time}")
        assert_allclose(acceleration.value(time)[:, 0], 0.0, atol=1e-13, err_msg=f"acceleration at {time}")
    assert_allclose(rate.value(duration / 2)[:, 0], 1.875 * (target - start) / duration, rtol=1e-13)
    # The source: value and rate continuous across the end of the motion (the hold starts at rest).
    source = TaskTrajectorySource(trajectory)
    simulator = Simulator(source)
    context = simulator.get_mutable_context()
    simulator.AdvanceTo(duration - 1e-6)
    before = source.GetOutputPort("desired_task").Eval(context).copy()
    rate_before = source.GetOutputPort("desired_task_rate").Eval(context).copy()
    simulator.AdvanceTo(duration + 1e-6)
    assert_allclose(source.GetOutputPort("desired_task").Eval(context), before, atol=1e-12)
    assert_allclose(source.GetOutputPort("desired_task_rate").Eval(context), 0.0, atol=0)
    assert_allclose(rate_before, 0.0, atol=1e-10)
    # Samples on a fine grid: no jump of value or rate anywhere inside the motion.
    times = np.linspace(0.0, duration, 2001)
    values = np.array([trajectory.value(t)[:, 0] for t in times])
    rates = np.array([rate.value(t)[:, 0] for t in times])
    assert np.max(np.abs(np.diff(values, axis=0))) < 2e-3 and np.max(np.abs(np.diff(rates, axis=0))) < 3e-3


def test_linear_stays_the_default(paper):
    assert paper.motion.time_scaling == "linear"
    with pytest.raises(ScenarioError, match=r"motion\.time_scaling"):
        parse_scenario(
            (SCENARIOS / "paper.yaml").read_text().replace("duration: 1.0", "duration: 1.0\n  time_scaling: cubic")
        )


def test_paper_multibody_meets_the_issues_numbers(paper_multibody):
    """Thresholds at half the issue's limits (2 mm, 1 cm, 1 %), as a margin."""
    result = paper_multibody
    assert result.success, result.failure_reason
    summary = summarize(result)
    assert summary["end_effector_error_1s_after_motion"] < 1e-3
    assert summary["max_end_effector_tracking_error_during_motion"] < 5e-3
    multibody = summary["multibody"]
    assert_no_slip(result, ratio=0.005)
    assert_nonholonomic(result, tolerance=0.005 * multibody["peak_rear_axle_forward_speed"])
    assert multibody["lateral_speed_after_settling_over_peak_forward_speed"] < 0.005
    assert multibody["peak_rear_axle_forward_speed"] > 0.1  # it did drive: the ratio is not 0 / 0
    assert multibody["max_abs_chassis_tilt"] < np.radians(1.0)
    # The end-effector reaches the task targets (heading and elbow angle too).
    assert_reaches(result, tolerance=1e-3)


def test_multibody_rover_follows_the_kinematic_rover(paper_multibody, paper_multibody_kinematic):
    """Same scenario, both plants: P's path and the heading within 2 mm / 0.1 deg of the bicycle model."""
    assert_allclose(paper_multibody.times, paper_multibody_kinematic.times, atol=1e-9)
    q_m, q_k = paper_multibody.signals["configuration"], paper_multibody_kinematic.signals["configuration"]
    assert np.max(np.linalg.norm(q_m[:, :2] - q_k[:, :2], axis=1)) < 2e-3
    assert np.max(np.abs(q_m[:, 2] - q_k[:, 2])) < np.radians(0.1)


def test_rear_axle_slip_comes_from_contact_not_from_a_constraint(simulate_scenario):
    """With almost no friction the rear wheels skid sideways: nothing else holds the rear axle."""
    result = simulate_scenario("paper_multibody", duration=1.0, overrides={"multibody.friction": 0.001})
    assert result.scenario.multibody.friction == 0.001
    grip = summarize(result)["multibody"]
    assert grip["max_rear_axle_lateral_slip_ratio"] > 0.05
    with pytest.raises(AssertionError, match=r"rear-axle lateral / forward speed reached \d"):
        assert_no_slip(result, ratio=0.05)


ONE_LINK = """
robot: {rover_length: 0.3, link_lengths: [0.15]}
initial_configuration: [0.0, 0.0, 0.2, 0.5]
extra_tasks: [!RoverHeading {}]
motion: {duration: 1.0, time_scaling: quintic, end_effector_target: [0.3, 0.1], extra_task_target: [0.3]}
weights: {rover_rates: [0, 0, 0], arm_rates: [0], nonholonomic: 1, end_effector: [1, 1], extra_tasks: [1]}
feedback_gains: [0, 5, 5, 5]
simulator_config: {integration_scheme: runge_kutta3, max_step_size: 0.01, accuracy: 1.0e-6, use_error_control: true}
simulation_duration: 1.5
log_period: 0.01
"""


@pytest.mark.parametrize("name", ["one_link", "three_link"])
def test_the_model_is_generated_for_any_number_of_links(name):
    scenario = parse_scenario(ONE_LINK) if name == "one_link" else load_scenario(name)
    rover = make_multibody_plant(scenario)
    n = scenario.geometry.num_links
    assert rover.plant.num_actuators() == 4 + n  # two steering, two drive, n arm joints
    config = base_of(scenario.geometry, scenario.multibody).config  # the car's defaults filled in
    expected_mass = config.chassis_mass + 4 * config.wheel_mass + 2 * config.steering_knuckle_mass
    expected_mass += n * config.arm_link_mass
    context = rover.plant.CreateDefaultContext()
    instance = rover.plant.GetModelInstanceByName("rover_arm")
    assert_allclose(rover.plant.CalcTotalMass(context, [instance]), expected_mass, rtol=1e-12)
    block_context = rover.diagram.CreateDefaultContext()
    q0 = np.asarray(scenario.initial_configuration)
    assert_allclose(rover.diagram.GetOutputPort("configuration").Eval(block_context), q0, atol=1e-12)
    tip = rover.diagram.GetOutputPort("end_effector_position").Eval(block_context)
    assert_allclose(tip, end_effector_position(q0, scenario.geometry), atol=1e-12)


def test_one_link_arm_on_the_physical_rover_reaches_its_target():
    scenario = parse_scenario(ONE_LINK)
    result = simulate(scenario, plant="multibody", make_diagram=make_multibody_diagram)
    assert_reaches(result, tolerance=2e-3)


def test_the_command_is_sampled_and_the_state_entries_are_read_off_the_plant(scenario):
    """A ZeroOrderHold samples the command; configuration and tilt are the plant's own joint values."""
    rover = make_multibody_plant(scenario)
    block, plant = rover.diagram, rover.plant
    command = block.GetInputPort("command").get_index()
    for name in ("configuration", "end_effector_position", "rear_axle_lateral_speed", "chassis_tilt"):
        assert not block.HasDirectFeedthrough(command, block.GetOutputPort(name).get_index()), name
    assert rover.sampler.period() == scenario.controller.sample_period
    context = block.CreateDefaultContext()
    plant_context = plant.GetMyMutableContextFromRoot(context)
    state = plant.GetPositionsAndVelocities(plant_context)
    plant.SetPositionsAndVelocities(plant_context, state + np.random.default_rng(0).uniform(-0.3, 0.3, state.size))
    floating = plant.GetJointByName("chassis_floating")
    x_f, y_f, _ = floating.get_translation(plant_context)
    roll, pitch, yaw = floating.get_angles(plant_context)
    arm = [plant.GetJointByName(f"arm_joint_{k}").get_angle(plant_context) for k in (1, 2)]
    assert_allclose(block.GetOutputPort("configuration").Eval(context), [x_f, y_f, yaw, *arm], atol=0)
    assert_allclose(block.GetOutputPort("chassis_tilt").Eval(context), [roll, pitch], atol=0)


@pytest.mark.parametrize(
    ("file", "args"), [("paper_multibody_rover.sdf", ()), ("ground.sdf", ("--ground",))], ids=["rover", "ground"]
)
def test_the_shipped_model_files_are_what_the_generator_writes(tmp_path, file, args):
    from .test_cli import run_cli

    completed = run_cli("model", "paper_multibody", *args, "--out", str(tmp_path / file))
    assert completed.returncode == 0, completed.stderr
    committed = SCENARIOS.parents[1] / "roverarm_drake" / "multibody" / "models" / file
    assert committed.read_text() == (tmp_path / file).read_text(), (
        f"{committed} is stale: roverarm-drake model paper_multibody {' '.join(args)} --out {committed}"
    )
