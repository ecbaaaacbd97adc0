"""Scenario files: strict loading, and one-line errors that name the field."""

from __future__ import annotations

import pytest

from roverarm_drake.run.plan import make_control_plan
from roverarm_drake.scenario.schema import ScenarioError, builtin_scenario_names, load_scenario, parse_scenario

from .conftest import SCENARIOS

BAD_EDITS = [
    # (what to replace, replacement, field the message must name)
    ("link_lengths: [0.10, 0.10]", "link_lengths: [0.10, 0.10, 0.1]", "initial_configuration"),
    ("link_lengths: [0.10, 0.10]", "link_lengths: [0.10, -0.10]", "robot.link_lengths"),
    ("link_lengths: [0.10, 0.10]", "link_lengths: []", "robot.link_lengths"),
    ("rover_length: 0.20", "rover_length: -0.20", "robot.rover_length"),
    ("rover_length: 0.20", "rover_length: .nan", "robot.rover_length"),
    ("rover_length: 0.20", "rover_length: 0.20\n  wheel_base: 0.1", "wheel_base"),
    (
        "initial_configuration: [0.30, 0.15, 0.0, -1.3089969390, 2.6179938780]",
        "initial_configuration: [0.3]",
        "initial_configuration",
    ),
    ("0.15, 0.0, -1.3089969390", "0.15, .nan, -1.3089969390", "initial_configuration"),
    ("!ElbowAngle {joint: 2}", "!ElbowAngle {joint: 3}", "extra_tasks"),
    ("!ElbowAngle {joint: 2}", "!ElbowAngle {joint: 0}", "extra_tasks"),
    ("!ElbowAngle {joint: 2}", "!WristAngle {joint: 2}", "WristAngle"),
    ("!ElbowAngle {joint: 2}", "!ElbowAngle {joint: 2, side: up}", "side"),
    ("extra_tasks: [!RoverHeading {}, !ElbowAngle {joint: 2}]", "extra_tasks: [!RoverHeading {}]", "extra_tasks"),
    ("extra_task_target: [0.5235987756, 1.5707963268]", "extra_task_target: [0.5]", "motion.extra_task_target"),
    ("end_effector_target: [0.6518, 0.45]", "end_effector_target: [0.6518, .inf]", "motion.end_effector_target"),
    ("duration: 1.0 ", "duration: 0.0 ", "motion.duration"),
    ("arm_rates: [0.0, 0.0]", "arm_rates: [0.0]", "weights.arm_rates"),
    ("rover_rates: [0.0, 0.0, 0.0]", "rover_rates: [0.0, -1.0, 0.0]", "weights.rover_rates"),
    ("nonholonomic: 1.0", "nonholonomic: -1.0", "weights.nonholonomic"),
    ("end_effector: [1.0, 1.0]", "end_effector: [1.0, 0.0]", "weights"),
    ("extra_tasks: [1.0, 1.0]", "extra_tasks: [1.0, 1.0, 1.0]", "weights.extra_tasks"),
    ("feedback_gains: [0.0, 0.1, 0.1, 0.0, 0.0]", "feedback_gains: [0.5, 0.1, 0.1, 0.0, 0.0]", "feedback_gains[0]"),
    ("feedback_gains: [0.0, 0.1, 0.1, 0.0, 0.0]", "feedback_gains: [0.0, 0.1, 0.1]", "feedback_gains"),
    ("feedback_gains: [0.0, 0.1, 0.1, 0.0, 0.0]", "feedback_gains: [0.0, -0.1, 0.1, 0.0, 0.0]", "feedback_gains"),
    ("integration_scheme: runge_kutta3", "integration_scheme: leapfrog", "simulator_config.integration_scheme"),
    ("max_step_size: 0.01", "max_step_size: 0.0", "simulator_config.max_step_size"),
    ("simulation_duration: 3.0", "simulation_duration: -3.0", "simulation_duration"),
    ("log_period: 0.01", "log_period: 5.0", "log_period"),
    ("log_period: 0.01", "", "log_period"),
    ("simulation_duration: 3.0", "simulation_duration: [3.0]", "simulation_duration"),
    ("robot:", "robot: [1, 2]\nrobot_old:", "robot"),
    ("motion:", "motion: {a: [1, 2}\nmotion_old:", "invalid YAML"),
]


@pytest.mark.parametrize(("old", "new", "field"), BAD_EDITS, ids=[edit[2] + ":" + edit[1][:30] for edit in BAD_EDITS])
def test_bad_scenarios_get_one_line_naming_the_field(paper_yaml, old, new, field):
    assert old in paper_yaml, old
    with pytest.raises(ScenarioError) as error:
        parse_scenario(paper_yaml.replace(old, new, 1))
    message = str(error.value)
    assert field in message, message
    assert "\n" not in message


def test_the_planning_step_refuses_a_singular_start_in_one_line(paper_yaml):
    # W_v = 0 and the tip on the vehicle's lateral axis (theta_1 = -165 deg): the schema accepts the
    # file (it runs no control law), the planning step refuses it, naming the field.
    scenario = parse_scenario(paper_yaml.replace("-1.3089969390, 2.6179938780]", "-2.8797932658, 2.6179938780]"))
    with pytest.raises(ScenarioError) as error:
        make_control_plan(scenario)
    message = str(error.value)
    assert "initial_configuration" in message and "singular" in message, message
    assert "\n" not in message


def test_every_shipped_scenario_loads_and_is_built_in():
    files = sorted(path.stem for path in SCENARIOS.glob("*.yaml"))
    assert files == builtin_scenario_names()
    assert "paper" in files
    for name in files:
        # SimulatorConfig has no __eq__: compare the printed forms.
        assert repr(load_scenario(SCENARIOS / f"{name}.yaml")) == repr(load_scenario(name))


def test_damping_allows_a_non_square_task_set(paper_yaml):
    text = paper_yaml.replace("[!RoverHeading {}, !ElbowAngle {joint: 2}]", "[!RoverHeading {}]")
    text = text.replace("extra_task_target: [0.5235987756, 1.5707963268]", "extra_task_target: [0.5235987756]")
    text = text.replace("extra_tasks: [1.0, 1.0]", "extra_tasks: [1.0]")
    text = text.replace("feedback_gains: [0.0, 0.1, 0.1, 0.0, 0.0]", "feedback_gains: [0.0, 0.1, 0.1, 0.0]")
    with pytest.raises(ScenarioError, match="extra_tasks"):
        parse_scenario(text)
    scenario = parse_scenario(text.replace("arm_rates: [0.0, 0.0]", "arm_rates: [0.001, 0.001]"))
    assert len(scenario.extra_tasks) == 1


def test_unknown_scenario_name_lists_the_built_ins():
    with pytest.raises(ScenarioError, match="paper"):
        load_scenario("no_such_scenario")
