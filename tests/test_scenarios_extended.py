"""Bad input for limits, controller settings and phases; property tests over random valid scenarios."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from roverarm_drake.kinematics import RoverArmGeometry, end_effector_position
from roverarm_drake.results import summarize
from roverarm_drake.scenario import ScenarioError, parse_scenario
from roverarm_drake.simulation import simulate

from .conftest import SCENARIOS

PHASES = (SCENARIOS / "phases.yaml").read_text()
LIMITS = (SCENARIOS / "limits.yaml").read_text()

BAD_EDITS = [
    (LIMITS, "max_steering_angle: 0.3490658504", "max_steering_angle: 1.6", "limits.max_steering_angle"),
    (LIMITS, "max_speed: 0.3", "max_speed: 0.0", "limits.max_speed"),
    (LIMITS, "max_joint_rates: [4.0, 4.0]", "max_joint_rates: [4.0]", "limits.max_joint_rates"),
    (LIMITS, "max_joint_rates: [4.0, 4.0]", "max_joint_rates: [4.0, -1.0]", "limits.max_joint_rates"),
    (LIMITS, "max_speed: 0.3", "max_speed: 0.3\n  joint_lower: [0.0, -3.0]", "limits.joint_lower"),
    (LIMITS, "max_speed: 0.3", "max_speed: 0.3\n  joint_upper: [0.0, 2.0]", "limits.joint_upper"),
    (
        LIMITS,
        "max_speed: 0.3",
        "max_speed: 0.3\n  joint_lower: [-2.0, 2.7]\n  joint_upper: [2.0, 2.6]",
        "limits.joint_",
    ),
    (LIMITS, "max_speed: 0.3", "max_speed: 0.3\n  position_horizon: 0.0", "limits.position_horizon"),
    (LIMITS, "limits:", "controller: {solver: newton}\nlimits:", "controller.solver"),
    (
        LIMITS,
        "limits:",
        "controller: {singularity_robust: {threshold: -1.0}}\nlimits:",
        "controller.singularity_robust.threshold",
    ),
    (PHASES, "start_time: 4.5", "start_time: 1.5", "phases[1].start_time"),
    (PHASES, "start_time: 4.5", "start_time: 9.0", "phases[1].start_time"),
    (PHASES, "start_time: 2.0", "start_time: -2.0", "phases[0].start_time"),
    (
        PHASES,
        "[!ElbowAngle {joint: 2}, !JointAngle {joint: 1}]",
        "[!ElbowAngle {joint: 2}, !JointAngle {joint: 3}]",
        "phases[0].extra_tasks[1]",
    ),
    # One extra task on a two-link arm with W_v = 0: J would not be square in that phase.
    (
        PHASES,
        "extra_tasks: [!ElbowAngle {joint: 2}, !JointAngle {joint: 1}]",
        "extra_tasks: [!ElbowAngle {joint: 2}]",
        "phases[0].",
    ),
    (
        PHASES,
        "    feedback_gains: [0.0, 2.0, 2.0, 2.0, 2.0]\n  - start_time: 4.5",
        "  - start_time: 4.5",
        "phases[0].feedback_gains",
    ),
    (
        PHASES,
        "      extra_task_target: [1.5707963268, 0.0]",
        "      extra_task_target: [1.5707963268]",
        "phases[0].motion.extra_task_target",
    ),
    (
        PHASES,
        "    motion:\n      duration: 1.5\n      end_effector_target: [0.80, 0.55]",
        "    motion:\n      end_effector_target: [0.80, 0.55]",
        "phases[0].motion.duration",
    ),
]


@pytest.mark.parametrize(("text", "old", "new", "field"), BAD_EDITS, ids=[e[3] + ":" + e[2][:24] for e in BAD_EDITS])
def test_bad_limits_and_phases_get_one_line_naming_the_field(text, old, new, field):
    assert old in text, old
    with pytest.raises(ScenarioError) as error:
        parse_scenario(text.replace(old, new, 1))
    assert field in str(error.value), str(error.value)
    assert "\n" not in str(error.value)


TEMPLATE = """
robot: {{rover_length: {rover_length}, link_lengths: {links}}}
initial_configuration: {q0}
extra_tasks: {tasks}
motion: {{duration: 1.0, end_effector_target: {ee_target}, extra_task_target: {task_target}}}
weights: {{rover_rates: [0, 0, 0], arm_rates: {zeros}, nonholonomic: 1, end_effector: [1, 1], extra_tasks: {ones}}}
feedback_gains: {gains}
simulator_config: {{integration_scheme: runge_kutta3, max_step_size: 0.01, accuracy: 1.0e-6, use_error_control: true}}
simulation_duration: 3.0
log_period: 0.05
"""


@st.composite
def reaching_scenarios(draw):
    """A random rover-arm (1 to 3 links) reaching a random nearby target, W_v = 0, square J."""
    n = draw(st.integers(1, 3))
    links = [draw(st.floats(0.05, 0.2)) for _ in range(n)]
    rover_length = draw(st.floats(0.1, 0.4))
    angle = st.floats(-2.5, 2.5)
    q0 = [draw(st.floats(-1, 1)), draw(st.floats(-1, 1)), draw(angle), *[draw(angle) for _ in range(n)]]
    geometry = RoverArmGeometry(rover_length, tuple(links))
    tasks = ["!RoverHeading {}"] + [f"!ElbowAngle {{joint: {k}}}" for k in range(2, n + 1)]
    heading_target = q0[2] + draw(st.floats(-0.5, 0.5))
    elbow_targets = [np.pi - q0[2 + k] + draw(st.floats(-0.3, 0.3)) for k in range(2, n + 1)]
    offset = np.array([draw(st.floats(-0.3, 0.3)), draw(st.floats(-0.3, 0.3))])
    ee_target = (end_effector_position(np.array(q0), geometry) + offset).tolist()
    return TEMPLATE.format(
        rover_length=rover_length,
        links=links,
        q0=q0,
        tasks="[" + ", ".join(tasks) + "]",
        ee_target=ee_target,
        task_target=[heading_target, *elbow_targets],
        zeros=[0] * n,
        ones=[1] * n,
        gains=[0, 1, 1, *([1] * n)],
    )


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(reaching_scenarios())
def test_random_scenarios_reach_their_targets_or_say_why(text):
    """No crash: a scenario is refused with a one-line reason, or runs and either reaches
    its targets or stops with the reason in the summary."""
    try:
        scenario = parse_scenario(text)
    except ScenarioError as error:
        assert "\n" not in str(error) and ":" in str(error)
        return
    result = simulate(scenario, name="random")
    summary = summarize(result)
    if result.success:
        assert summary["targets_reached"], (summary["at_final_time"], text)
    else:
        assert summary["failure_reason"] and "stopped at t =" in summary["failure_reason"]
