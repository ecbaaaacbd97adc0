"""The physical differential-drive rover: its model, servo loop, measurement and the issue's targets."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest
from numpy.testing import assert_allclose
from pydrake.systems.analysis import Simulator

from roverarm_drake.model import DifferentialDrive
from roverarm_drake.model.kinematics import RoverArmGeometry, end_effector_position
from roverarm_drake.multibody.bases import base_of
from roverarm_drake.multibody.model import ROVER_MODEL
from roverarm_drake.multibody.plant import make_multibody_plant
from roverarm_drake.run.results import summarize
from roverarm_drake.scenario.multibody_config import MultibodyConfig, MultibodyConfigError
from roverarm_drake.scenario.schema import load_scenario, parse_scenario
from roverarm_drake.testing import assert_no_slip, assert_reaches

from .conftest import SCENARIOS

YAML = (SCENARIOS / "diff_drive_multibody.yaml").read_text()


@pytest.fixture(scope="module")
def scenario():
    return load_scenario("diff_drive_multibody")


@pytest.fixture(scope="module")
def diff_multibody(simulate_scenario):
    return simulate_scenario("diff_drive_multibody")


@pytest.fixture(scope="module")
def diff_kinematic(simulate_scenario):
    return simulate_scenario("diff_drive_multibody", plant="kinematic")


def test_the_scenario_has_the_physical_motion_settings(scenario):
    assert scenario.plant == "multibody"
    assert isinstance(scenario.geometry.drive, DifferentialDrive)
    assert scenario.motion.time_scaling == "quintic"
    assert scenario.controller.sample_period == 0.01
    assert_allclose(scenario.feedback_gains[1:], 5.0, atol=0)


ANY_ARM = """
robot:
  drive: !DifferentialDrive {{axle_offset: {offset}, track_width: 0.3, wheel_radius: 0.05}}
  link_lengths: {links}
initial_configuration: {q0}
extra_tasks: [!RoverHeading {{}}]
motion: {{duration: 1.0, time_scaling: quintic, end_effector_target: [0.5, 0.3], extra_task_target: [0.3]}}
weights: {{rover_rates: [1, 1, 1], arm_rates: {ones}, nonholonomic: 1, end_effector: [1, 1], extra_tasks: [1]}}
feedback_gains: [0, 5, 5, 5]
simulator_config: {{integration_scheme: runge_kutta3, max_step_size: 0.01, accuracy: 1.0e-6, use_error_control: true}}
simulation_duration: 1.5
log_period: 0.01
multibody: {{arm_height: 0.12}}
"""


@pytest.mark.parametrize(
    ("offset", "links"), [(0.0, [0.10, 0.10]), (0.06, [0.10, 0.10]), (0.03, [0.15]), (0.0, [0.08, 0.06, 0.05])]
)
def test_the_model_is_built_for_any_axle_offset_and_arm(offset, links):
    n = len(links)
    q0 = [0.30, 0.15, 0.2, *np.linspace(-1.0, 0.6, n).tolist()]
    text = ANY_ARM.format(offset=offset, links=links, q0=q0, ones=[1] * n)
    scenario = parse_scenario(text)
    rover = make_multibody_plant(scenario)
    plant = rover.plant
    assert plant.num_actuators() == 2 + n  # two wheel drives, n arm joints; the caster is passive
    config = scenario.multibody
    instance = plant.GetModelInstanceByName(ROVER_MODEL)
    expected_mass = config.chassis_mass + 2 * config.wheel_mass + n * config.arm_link_mass
    assert_allclose(plant.CalcTotalMass(plant.CreateDefaultContext(), [instance]), expected_mass, rtol=1e-12)
    # The wheel centres are the drive's: axle_offset behind P, track_width apart, wheel_radius high.
    context = plant.CreateDefaultContext()
    pose_p = plant.GetFrameByName("P").CalcPoseInWorld(context)
    centres = [
        pose_p.inverse() @ plant.EvalBodyPoseInWorld(context, plant.GetBodyByName(f"{side}_wheel")).translation()
        for side in ("left", "right")
    ]
    assert_allclose(centres, [[-offset, 0.15, 0.0], [-offset, -0.15, 0.0]], atol=1e-12)
    assert_allclose(pose_p.translation()[2], 0.05, atol=1e-12)
    block_context = rover.diagram.CreateDefaultContext()
    assert_allclose(rover.diagram.GetOutputPort("configuration").Eval(block_context), q0, atol=1e-12)
    tip = rover.diagram.GetOutputPort("end_effector_position").Eval(block_context)
    assert_allclose(tip, end_effector_position(np.asarray(q0), scenario.geometry), atol=1e-12)
    assert_allclose(rover.diagram.GetOutputPort("wheel_speeds").Eval(block_context), [0.0, 0.0], atol=0)


def test_each_wheel_tracks_its_own_speed(scenario):
    """The sampled set-points: ``(v -/+ omega w / 2) / rho`` on the two drives, the arm rates on the arm."""
    rover = make_multibody_plant(scenario)
    block, plant = rover.diagram, rover.plant
    context = block.CreateDefaultContext()
    speed, yaw_rate, arm_rates = 0.2, 0.8, np.array([0.5, -0.3])
    block.GetInputPort("command").FixValue(context, [speed, yaw_rate, *arm_rates])
    Simulator(block, context).AdvanceTo(0.0)
    plant_context = plant.GetMyContextFromRoot(context)
    desired = plant.get_desired_state_input_port(plant.GetModelInstanceByName(ROVER_MODEL)).Eval(plant_context)
    names = [plant.get_joint_actuator(index).joint().name() for index in plant.GetJointActuatorIndices()]
    m = len(names)
    v_d = dict(zip(names, desired[m:], strict=True))
    q_d = dict(zip(names, desired[:m], strict=True))
    w, rho = 0.3, 0.05
    assert_allclose(v_d["left_drive"], (speed - yaw_rate * w / 2) / rho, rtol=1e-12)
    assert_allclose(v_d["right_drive"], (speed + yaw_rate * w / 2) / rho, rtol=1e-12)
    assert q_d["left_drive"] == q_d["right_drive"] == 0.0
    assert_allclose([v_d["arm_joint_1"], v_d["arm_joint_2"]], arm_rates, atol=0)


def test_the_linear_wheel_setpoints_in_cpp_are_the_drives_own(scenario):
    """The differential drive's set-points come from a MatrixGain: equal to ``wheel_setpoints``."""
    base = base_of(scenario.geometry, scenario.multibody)
    gain = make_multibody_plant(scenario).setpoints
    context = gain.CreateDefaultContext()
    for command in ([0.2, 0.8, 0.5, -0.3], [-0.35, -1.7, 0.0, 2.0], [0.0, 0.4, 0.1, 0.1]):
        gain.get_input_port().FixValue(context, command)
        assert_allclose(gain.get_output_port().Eval(context), base.wheel_setpoints(*command[:2]), rtol=1e-14)


def test_the_measured_wheel_speeds_are_the_drive_joints_rates(scenario):
    """``wheel_speeds`` is read off the state in C++: the drive joints' own rates, left first."""
    rover = make_multibody_plant(scenario)
    block, plant = rover.diagram, rover.plant
    context = block.CreateDefaultContext()
    plant_context = plant.GetMyMutableContextFromRoot(context)
    state = plant.GetPositionsAndVelocities(plant_context)
    plant.SetPositionsAndVelocities(plant_context, state + np.random.default_rng(1).uniform(-2.0, 2.0, state.size))
    rates = [plant.GetJointByName(f"{side}_drive").get_angular_rate(plant_context) for side in ("left", "right")]
    assert_allclose(block.GetOutputPort("wheel_speeds").Eval(context), rates, atol=0)


def test_diff_drive_multibody_meets_the_issues_numbers(diff_multibody):
    """The issue's limits: 2 mm 1 s after the motion, 1 cm during it, 1 % lateral / forward speed of R."""
    result = diff_multibody
    assert result.success, result.failure_reason
    summary = summarize(result)
    assert summary["end_effector_error_1s_after_motion"] < 2e-3
    assert summary["max_end_effector_tracking_error_during_motion"] < 1e-2
    multibody = summary["multibody"]
    assert_no_slip(result, ratio=0.01)
    assert multibody["lateral_speed_after_settling_over_peak_forward_speed"] < 0.01
    assert multibody["peak_rear_axle_forward_speed"] > 0.1  # it did drive: the ratio is not 0 / 0
    assert multibody["max_abs_chassis_tilt"] < np.radians(1.0)
    assert_reaches(result, tolerance=2e-3)


def test_diff_drive_multibody_follows_the_kinematic_diff_drive(diff_multibody, diff_kinematic):
    """P's path within 2 mm, the heading within 0.2 deg; the measured wheel speeds follow the model's."""
    assert_allclose(diff_multibody.times, diff_kinematic.times, atol=1e-9)
    q_m, q_k = diff_multibody.signals["configuration"], diff_kinematic.signals["configuration"]
    assert np.max(np.linalg.norm(q_m[:, :2] - q_k[:, :2], axis=1)) < 2e-3
    assert np.max(np.abs(q_m[:, 2] - q_k[:, 2])) < np.radians(0.2)
    wheels_m, wheels_k = diff_multibody.signals["wheel_speeds"], diff_kinematic.signals["wheel_speeds"]
    peak = np.max(np.abs(wheels_k))
    assert peak > 5.0  # rad/s: the wheels did turn
    assert np.max(np.abs(wheels_m - wheels_k)) < 0.1 * peak


def test_the_axle_skids_without_friction(simulate_scenario):
    """With friction 0.001 the wheels slide sideways: nothing but contact friction holds the axle."""
    result = simulate_scenario("diff_drive_multibody", duration=1.0, overrides={"multibody.friction": 0.001})
    assert result.scenario.multibody.friction == 0.001
    assert summarize(result)["multibody"]["max_rear_axle_lateral_slip_ratio"] > 0.05
    with pytest.raises(AssertionError, match=r"rear-axle lateral / forward speed reached \d"):
        assert_no_slip(result, ratio=0.05)


def test_a_drive_without_a_multibody_module_is_refused_naming_robot_drive():
    """The bases are found by the drive model's type: a drive with no physical rover is refused in one line."""

    @dataclass(unsafe_hash=True)
    class SkidSteer(DifferentialDrive):
        """A drive model of one's own (the differential drive's kinematics) with no multibody rover."""

    geometry = RoverArmGeometry(0.1, (0.1, 0.1), SkidSteer(0.1, 0.3, 0.05))
    with pytest.raises(MultibodyConfigError, match=r"^robot\.drive: SkidSteer has no multibody rover"):
        base_of(geometry, MultibodyConfig())
    assert type(base_of(load_scenario("diff_drive_multibody").geometry, MultibodyConfig())).__name__ == (
        "DifferentialDriveBase"
    )
