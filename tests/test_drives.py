"""Drive models: the car-like rover as before, and a differential drive on the same control law."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from roverarm_drake.model import Ackermann, DifferentialDrive, planar_rover_arm
from roverarm_drake.model.drives import INITIAL_MEMORY
from roverarm_drake.model.kinematics import RoverArmGeometry, configuration_rate_from_command, nonholonomic_row
from roverarm_drake.run.simulation import simulate
from roverarm_drake.scenario.schema import ScenarioError, load_scenario, parse_scenario

from .conftest import SCENARIOS
from .test_bad_input import assert_refused, assert_untouched, prior_out, run_main

#: The issue's done-when numbers: tip within 0.01 mm at tau (RK3 at 1e-6), axle lateral speed 0 to 1e-12 m/s.
TIP_TOLERANCE = 1e-5
LATERAL_TOLERANCE = 1e-12


@pytest.fixture(scope="module")
def diff_drive_runs():
    return {name: simulate(load_scenario(name), name=name) for name in ("diff_drive", "turn_in_place")}


@pytest.mark.parametrize("name", ["diff_drive", "turn_in_place"])
def test_the_differential_drive_scenarios_reach_their_targets_without_slip(diff_drive_runs, name):
    result = diff_drive_runs[name]
    assert result.success, result.failure_reason
    target = result.plan.phase_motions[0].target
    assert np.linalg.norm(result.motion_end_task[:2] - target[:2]) < TIP_TOLERANCE
    np.testing.assert_allclose(result.motion_end_task[2:], target[2:], atol=1e-9)
    assert np.max(np.abs(result.signals["rear_axle_lateral_speed"])) < LATERAL_TOLERANCE


def test_the_base_turns_in_place(diff_drive_runs):
    result = diff_drive_runs["turn_in_place"]
    q = result.signals["configuration"]
    assert q[-1, 2] == pytest.approx(np.pi / 2, abs=1e-9)
    # P stays within 2 cm of its start while the heading turns 90 deg (the tip runs on a chord).
    assert np.max(np.linalg.norm(q[:, :2] - q[0, :2], axis=1)) < 0.02
    # Wheel speeds are (v -/+ omega w / 2) / rho, and here of opposite sign: the rover spins.
    wheels, command = result.signals["wheel_speeds"], result.signals["command"]
    drive = result.scenario.robot.drive
    np.testing.assert_allclose(wheels[:, 0], (command[:, 0] - command[:, 1] * drive.track_width / 2) / 0.05)
    np.testing.assert_allclose(wheels[:, 1], (command[:, 0] + command[:, 1] * drive.track_width / 2) / 0.05)
    spinning = np.abs(command[:, 1]) > 1.0
    assert spinning.any() and np.all(wheels[spinning, 0] * wheels[spinning, 1] < 0)


@pytest.mark.parametrize("offset", [0.0, 0.15])
def test_differential_drive_rates_satisfy_the_no_slip_row_and_invert(offset):
    drive = DifferentialDrive(axle_offset=offset, track_width=0.3, wheel_radius=0.05)
    geometry = planar_rover_arm(drive, (0.1, 0.1))
    rng = np.random.default_rng(3)
    for _ in range(20):
        q = rng.uniform(-3, 3, 5)
        command = rng.uniform(-1, 1, 4)
        rates = drive.configuration_rate(q[2], command)
        assert abs(nonholonomic_row(q, geometry) @ rates) < 1e-15
        np.testing.assert_allclose(drive.controls(q[2], rates, INITIAL_MEMORY, 1e-9), command[:2], atol=1e-15)
        np.testing.assert_array_equal(rates[3:], command[2:])


def test_ackermann_is_eq_8_and_the_short_form_runs_the_same(paper):
    drive = Ackermann(rover_length=0.2)
    command = np.array([0.3, 0.2, 1.0, -1.0])
    np.testing.assert_array_equal(
        drive.configuration_rate(0.4, command), configuration_rate_from_command(0.4, command, 0.2)
    )
    long_form = dataclasses.replace(paper, robot=dataclasses.replace(paper.robot, rover_length=None, drive=drive))
    assert long_form.geometry == paper.geometry == RoverArmGeometry(0.2, (0.1, 0.1))
    short, long = simulate(paper, duration=0.5), simulate(long_form, duration=0.5)
    np.testing.assert_array_equal(short.signals["configuration"], long.signals["configuration"])


def test_trajectory_columns_are_named_for_the_drive(diff_drive_runs, tmp_path):
    from roverarm_drake.run.results import read_trajectory_csv, write_trajectory_csv

    write_trajectory_csv(diff_drive_runs["diff_drive"], tmp_path / "trajectory.csv")
    columns = read_trajectory_csv(tmp_path / "trajectory.csv")
    assert {"v", "omega", "omega_left", "omega_right"} <= set(columns) and "gamma" not in columns
    np.testing.assert_allclose(columns["omega"], diff_drive_runs["diff_drive"].signals["command"][:, 1])


@pytest.mark.parametrize("solver", ["dls", "qp"])
def test_the_wheel_speed_limit_holds(solver):
    text = (SCENARIOS / "turn_in_place.yaml").read_text()
    text += f"controller: {{solver: {solver}}}\nlimits: {{max_wheel_speed: 3.0}}\n"
    result = simulate(parse_scenario(text))
    assert result.completed, result.stop_reason
    wheels = result.signals["wheel_speeds"]
    assert np.max(np.abs(wheels)) <= 3.0 * (1 + 1e-6)
    assert np.max(np.abs(wheels)) > 2.9  # the limit binds


DIFF = "drive: !DifferentialDrive {axle_offset: 0.0, track_width: 0.3, wheel_radius: 0.05}"
BAD_DRIVES = [
    (DIFF, "drive: !Omni {radius: 0.1}", "robot.drive"),
    (DIFF, "drive: {axle_offset: 0.0}", "robot.drive"),
    (DIFF, "drive: !DifferentialDrive {axle_offset: 0.0, track_width: 0.3}", "robot.drive.wheel_radius"),
    (DIFF, "drive: !Ackermann {}", "robot.drive.rover_length"),
    (DIFF, DIFF.replace("track_width: 0.3", "track_width: 0.0"), "robot.drive.track_width"),
    (DIFF, DIFF.replace("wheel_radius: 0.05", "wheel_radius: -0.05"), "robot.drive.wheel_radius"),
    (DIFF, DIFF.replace("axle_offset: 0.0", "axle_offset: -0.1"), "robot.drive.axle_offset"),
    (DIFF, DIFF + "\n  rover_length: 0.2", "robot.drive"),
    ("log_period: 0.01", "log_period: 0.01\nlimits: {max_steering_angle: 0.3}", "limits.max_steering_angle"),
]


@pytest.mark.parametrize(("old", "new", "field"), BAD_DRIVES, ids=[case[2] + ":" + case[1][:20] for case in BAD_DRIVES])
def test_a_bad_drive_is_refused_in_one_line_naming_the_field(tmp_path, capsys, old, new, field):
    text = (SCENARIOS / "diff_drive.yaml").read_text()
    assert old in text
    with pytest.raises(ScenarioError) as error:
        parse_scenario(text.replace(old, new, 1))
    assert field in str(error.value) and "\n" not in str(error.value), str(error.value)
    path = tmp_path / "bad.yaml"
    path.write_text(text.replace(old, new, 1))
    out = prior_out(tmp_path)
    status, _, err = run_main(["simulate", str(path), "--out", str(out), "--no-figures"], capsys)
    assert_refused(status, err, field)
    assert_untouched(out)


def test_a_wheel_speed_limit_on_a_car_like_rover_is_refused(paper_yaml):
    with pytest.raises(ScenarioError, match=r"^limits\.max_wheel_speed: does not belong to a car-like rover"):
        parse_scenario(paper_yaml + "limits: {max_wheel_speed: 3.0}\n")
