"""The robot model (RoverArm: a drive model, an arm model and their Layout), the drive registry,
the holonomic base, and AutoDiffXd gradients through the phased, the limited and the holonomic loops."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from pydrake.autodiffutils import AutoDiffXd, ExtractGradient, InitializeAutoDiff
from pydrake.systems.analysis import Simulator, Simulator_

from roverarm_drake.model import DRIVES, Ackermann, DifferentialDrive, Omnidirectional, planar_rover_arm
from roverarm_drake.run.builders import make_kinematic_diagram
from roverarm_drake.run.results import summarize, trajectory_columns
from roverarm_drake.run.simulation import simulate
from roverarm_drake.scenario.schema import ScenarioError, load_scenario, parse_scenario

from .conftest import SCENARIOS
from .test_bad_input import assert_refused, assert_untouched, prior_out, run_main

DRIVE_MODELS = [Ackermann(0.2), DifferentialDrive(0.1, 0.3, 0.05), Omnidirectional()]


def test_the_registry_holds_every_shipped_drive_by_its_tag():
    assert {"Ackermann", "DifferentialDrive", "Omnidirectional"} <= set(DRIVES)
    assert all(DRIVES[name].__name__ == name for name in DRIVES)


@pytest.mark.parametrize("drive", DRIVE_MODELS, ids=lambda d: type(d).__name__)
def test_each_drive_owns_its_limits_and_refuses_another_drives(drive):
    from roverarm_drake.model.limits import RateLimits
    from roverarm_drake.scenario.schema import LimitsConfig

    limits_type = type(drive).limits_type
    assert drive.limit_names == tuple(item.name for item in dataclasses.fields(limits_type))
    assert set(drive.limit_names) <= {item.name for item in dataclasses.fields(LimitsConfig)}  # keys of the format
    assert limits_type().unlimited and RateLimits(limits_type()).unlimited
    other = next(kind for kind in DRIVES.values() if kind.limits_type is not limits_type).limits_type
    command = np.zeros(drive.num_controls + 2)
    with pytest.raises(TypeError, match=r"^limits\.drive: a \w+Limits does not belong to a "):
        drive.limit(command, np.zeros(2), RateLimits(other()))
    # Every limit set is checked on a run's commands: one check per limit (two for the wheel speeds).
    tight = limits_type(**{name: 0.1 for name in drive.limit_names})
    checks = drive.limit_checks(np.ones((3, drive.num_controls + 2)), RateLimits(tight))
    assert len(checks) == len(drive.limit_names) + ("max_wheel_speed" in drive.limit_names)
    assert all(check.bound == 0.1 and check.values.shape == (3,) for check in checks)


@pytest.mark.parametrize("drive", DRIVE_MODELS, ids=lambda d: type(d).__name__)
def test_the_layout_names_every_slice_once(drive):
    robot = planar_rover_arm(drive, (0.1, 0.1, 0.1))
    layout = robot.with_tasks(2)
    # Rows: constraints, end effector, tasks; contiguous, covering J exactly once.
    slices = [layout.constraint_rows, layout.end_effector_rows, layout.task_rows]
    assert [s.start for s in slices[1:]] == [s.stop for s in slices[:-1]]
    assert slices[0].start == 0 and slices[-1].stop == layout.num_rows == drive.num_constraints + 2 + 2
    # X has no entry for a constraint row: entry k of X is row num_constraints + k of J.
    assert layout.task_in_rows == slice(drive.num_constraints, layout.num_rows)
    assert layout.num_tasks == 4
    # q = [x, y, phi, theta]; the command = [the drive's controls, thetadot].
    assert (layout.base, layout.arm) == (slice(0, 3), slice(3, 6))
    assert [layout.joint(k) for k in (1, 2, 3)] == [3, 4, 5]
    assert layout.num_commands == drive.num_controls + 3


@pytest.mark.parametrize("drive", DRIVE_MODELS, ids=lambda d: type(d).__name__)
def test_each_drives_constraint_rows_vanish_on_the_rates_its_commands_make(drive):
    robot = planar_rover_arm(drive, (0.1, 0.1))
    rng = np.random.default_rng(7)
    for _ in range(10):
        q = rng.uniform(-2, 2, robot.num_configurations)
        command = rng.uniform(-1, 1, robot.layout.num_commands)
        rates = drive.configuration_rate(q[robot.layout.heading], command)
        rows = drive.constraint_rows(q, robot.num_configurations)
        assert rows.shape == (drive.num_constraints, robot.num_configurations)
        np.testing.assert_allclose(rows @ rates, 0.0, atol=1e-15)
        # The float fast path writes the same rows.
        written = np.zeros_like(rows)
        drive.write_constraint_rows(q, written)
        np.testing.assert_array_equal(written, rows)


def test_the_holonomic_base_inverts_its_command_exactly():
    drive = Omnidirectional()
    rng = np.random.default_rng(3)
    for _ in range(10):
        phi = rng.uniform(-3, 3)
        command = rng.uniform(-1, 1, 5)
        rates = drive.configuration_rate(phi, command)
        np.testing.assert_allclose(drive.controls(phi, rates, (0.0, 1.0), 1e-9), command[:3], atol=1e-15)
        # P moves sideways at v_y: no constraint ties its lateral speed to the heading rate.
        lateral = -np.sin(phi) * rates[0] + np.cos(phi) * rates[1]
        assert lateral == pytest.approx(command[1], abs=1e-15)


@pytest.fixture(scope="module")
def omni_run():
    return simulate(load_scenario("omni"), name="omni")


def test_the_holonomic_base_reaches_the_papers_targets_on_the_straight_line(omni_run):
    summary = summarize(omni_run)
    assert omni_run.success, omni_run.failure_reason
    # The numbers: the tip within 0.01 mm at tau, on a path within 0.01 mm of the straight line.
    assert summary["at_motion_end"]["end_effector_error"] < 1e-5
    assert summary["max_path_deviation_from_straight_line"] < 1e-5
    np.testing.assert_allclose(omni_run.motion_end_task[2:], [np.radians(30), np.radians(90), 0.40], atol=1e-9)
    # No constraint row: no residual, no rear axle, and P moved sideways at some point.
    assert summary["max_abs_nonholonomic_residual"] == 0.0
    assert summary["max_abs_rear_axle_lateral_speed"] is None
    assert summary["max_abs_rear_axle_lateral_speed_null_reason"]
    columns = trajectory_columns(omni_run)
    assert {"v_x", "v_y", "omega"} <= set(columns) and "gamma" not in columns
    assert "rear_axle_lateral_speed" not in columns
    assert np.max(np.abs(columns["v_y"])) > 0.05


def _with_robot(text: str, replacements: dict[str, str]) -> str:
    for old, new in replacements.items():
        assert old in text
        text = text.replace(old, new)
    return text


OMNI_TEXT = (SCENARIOS / "omni.yaml").read_text()


#: The omni scenario with two extra tasks only: J then has 4 rows for 5 unknowns with W_v = 0.
NOT_SQUARE = {
    ", !RoverPosition {axis: y}]": "]",
    "[0.5235987756, 1.5707963268, 0.40]": "[0.5235987756, 1.5707963268]",
    "extra_tasks: [1.0, 1.0, 1.0]": "extra_tasks: [1.0, 1.0]",
    "[0.1, 0.1, 0.0, 0.0, 0.0]": "[0.1, 0.1, 0.0, 0.0]",
}


@pytest.mark.parametrize(
    ("replacements", "field"),
    [
        ({"  end_effector: [1.0, 1.0]\n": "  nonholonomic: 1.0\n  end_effector: [1.0, 1.0]\n"}, "weights.nonholonomic"),
        ({"log_period: 0.01": "log_period: 0.01\nlimits: {max_steering_angle: 0.3}"}, "limits.max_steering_angle"),
        ({"[0.1, 0.1, 0.0, 0.0, 0.0]": "[0.0, 0.1, 0.1, 0.0, 0.0, 0.0]"}, "feedback_gains"),
        (NOT_SQUARE, "extra_tasks"),
    ],
    ids=["nonholonomic-weight", "steering-limit", "gain-of-no-row", "not-square"],
)
def test_a_holonomic_scenario_is_refused_where_it_names_what_the_base_lacks(replacements, field):
    with pytest.raises(ScenarioError, match=rf"^{field}"):
        parse_scenario(_with_robot(OMNI_TEXT, replacements))


def test_a_holonomic_base_has_no_multibody_rover(tmp_path, capsys):
    out = prior_out(tmp_path)
    code, _, err = run_main(["simulate", "omni", "--plant", "multibody", "--out", str(out)], capsys)
    assert_refused(code, err, "robot.drive")
    assert_untouched(out)


# Gradients through whole runs: ToAutoDiffXd of the phased, the limited and the holonomic loops.

STEP = 0.01


def _tip_at(diagram, scalar, q0, end_time):
    """The tip at ``end_time`` of a run from ``q0`` with fixed-step RK3 (the Simulator's default)."""
    simulator = Simulator_[scalar](diagram) if scalar is not float else Simulator(diagram)
    integrator = simulator.get_mutable_integrator()
    integrator.set_fixed_step_mode(True)
    integrator.set_maximum_step_size(STEP)
    context = simulator.get_mutable_context()
    plant = diagram.GetSubsystemByName("nonholonomic_rover_arm_plant")
    plant.GetMyMutableContextFromRoot(context).SetContinuousState(q0)
    simulator.Initialize()
    simulator.AdvanceTo(end_time)
    return plant.GetOutputPort("end_effector_position").Eval(plant.GetMyContextFromRoot(context))


def _phase_switch_while_moving():
    """The phased scenario with its first switch at 0.6 s, while the rover still drives (at rest the
    car-like rover holds its steering, a switch of branch that moves with the start)."""
    scenario = load_scenario("phases")
    phases = [dataclasses.replace(scenario.phases[0], start_time=0.6), *scenario.phases[1:]]
    return dataclasses.replace(scenario, phases=phases)


@pytest.mark.parametrize(
    ("make_scenario", "end_time"),
    [(_phase_switch_while_moving, 1.2), (lambda: load_scenario("limits"), 0.6), (lambda: load_scenario("omni"), 1.0)],
    ids=["phased", "speed-and-steering-limits", "holonomic"],
)
def test_autodiff_gradients_of_the_tip_agree_with_central_differences(make_scenario, end_time):
    scenario = make_scenario()
    diagram = make_kinematic_diagram(scenario).diagram
    converted = diagram.ToAutoDiffXd()
    q0 = np.asarray(scenario.initial_configuration, float)
    gradient = ExtractGradient(_tip_at(converted, AutoDiffXd, InitializeAutoDiff(q0).flatten(), end_time))
    h, differences = 1e-6, np.zeros((2, len(q0)))
    for k in range(len(q0)):
        for sign in (1.0, -1.0):
            shifted = q0.copy()
            shifted[k] += sign * h
            differences[:, k] += sign * _tip_at(diagram, float, shifted, end_time) / (2 * h)
    # 1e-6 relative to the largest entry (some entries are 0 to round-off).
    np.testing.assert_allclose(gradient, differences, rtol=1e-6, atol=1e-6 * np.abs(differences).max())
    assert np.abs(gradient).max() > 1e-3  # not vacuous: the tip depends on where the run starts


def test_the_limited_loop_scales_and_clips_the_same_way_in_autodiff():
    # The scaling path in AutoDiffXd: at the same contexts, the converted controller's command and
    # limit scaling have the float controller's values (clipped steering at 0.1 s, scaled speed at 0.5 s).
    built = make_kinematic_diagram(load_scenario("limits"))
    converted = built.diagram.ToAutoDiffXd()
    converted_controller = converted.GetSubsystemByName("configuration_controller")
    simulator = Simulator(built.diagram)
    for time, limited in ((0.1, lambda scaling: scaling[1] == 1.0), (0.5, lambda scaling: scaling[0] < 1.0)):
        simulator.AdvanceTo(time)
        float_context = built.controller.GetMyContextFromRoot(simulator.get_context())
        converted_root = converted.CreateDefaultContext()
        converted_root.SetTimeStateAndParametersFrom(simulator.get_context())
        autodiff_context = converted_controller.GetMyContextFromRoot(converted_root)
        expected = built.controller.GetOutputPort("limit_scaling").Eval(float_context)
        assert limited(expected), expected  # the limit is at work at this instant
        for port in ("limit_scaling", "command"):
            got = converted_controller.GetOutputPort(port).Eval(autodiff_context)
            want = built.controller.GetOutputPort(port).Eval(float_context)
            np.testing.assert_allclose([x.value() for x in got], want, rtol=1e-14, atol=1e-15)


def test_a_drive_with_its_own_dimensions_is_checked_by_the_schema():
    paper = load_scenario("paper")
    robot = dataclasses.replace(paper.robot, rover_length=None, drive=DifferentialDrive(-0.1, 0.3, 0.05))
    with pytest.raises(ScenarioError, match=r"^robot\.drive\.axle_offset"):
        dataclasses.replace(paper, robot=robot)


def test_the_plugin_checks_the_holonomic_bases_own_limits(omni_run):
    from roverarm_drake.scenario.schema import LimitsConfig
    from roverarm_drake.testing import assert_within_limits

    with pytest.raises(AssertionError, match=r"speed \|\(v_x, v_y\)\| reached 0\.34"):
        assert_within_limits(omni_run, LimitsConfig(max_speed=0.1))
    with pytest.raises(AssertionError, match=r"yaw rate \|omega\| reached 0\.52"):
        assert_within_limits(omni_run, LimitsConfig(max_yaw_rate=0.1))
    with pytest.raises(ValueError, match=r"limits\.max_steering_angle"):
        assert_within_limits(omni_run, LimitsConfig(max_steering_angle=0.3))


def test_a_limited_holonomic_run_stays_inside_its_limits():
    from roverarm_drake.scenario.schema import LimitsConfig
    from roverarm_drake.testing import assert_within_limits

    scenario = dataclasses.replace(load_scenario("omni"), limits=LimitsConfig(max_speed=0.2, max_yaw_rate=0.3))
    result = simulate(scenario, name="omni_limited")
    assert result.completed
    assert_within_limits(result, tolerance=1e-9)
    assert result.signals["limit_scaling"][:, 0].min() < 0.9  # the limits scale the command
    unlimited_speed = np.hypot(*simulate(load_scenario("omni")).signals["command"][:, :2].T).max()
    assert unlimited_speed > 0.3  # without them P would go faster than 0.2 m/s
