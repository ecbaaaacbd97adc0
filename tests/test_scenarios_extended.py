"""Bad input for limits, controller settings and phases; property tests over random valid scenarios."""

from __future__ import annotations

import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from roverarm_drake.apps import sweep
from roverarm_drake.run.plan import make_control_plan
from roverarm_drake.run.results import summarize
from roverarm_drake.run.simulation import simulate
from roverarm_drake.scenario.schema import ScenarioError, parse_scenario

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
        make_control_plan(parse_scenario(text.replace(old, new, 1)))  # loading, then the planning step
    assert field in str(error.value), str(error.value)
    assert "\n" not in str(error.value)


@st.composite
def reaching_scenarios(draw):
    """A random rover-arm (1 to 3 links) reaching a random nearby target, W_v = 0, square J.

    The same fields and ranges as :func:`roverarm_drake.apps.sweep.random_reaching_task`, drawn by hypothesis.
    """
    n = draw(st.integers(1, sweep.MAX_LINKS))
    links = tuple(draw(st.floats(*sweep.LINK_LENGTH_RANGE)) for _ in range(n))
    rover_length = draw(st.floats(*sweep.ROVER_LENGTH_RANGE))
    position, angle = st.floats(*sweep.POSITION_RANGE), st.floats(*sweep.ANGLE_RANGE)
    q0 = (draw(position), draw(position), draw(angle), *(draw(angle) for _ in range(n)))
    task = sweep.ReachingTask(
        rover_length=rover_length,
        link_lengths=links,
        initial_configuration=q0,
        heading_offset=draw(st.floats(*sweep.HEADING_OFFSET_RANGE)),
        elbow_offsets=tuple(draw(st.floats(*sweep.ELBOW_OFFSET_RANGE)) for _ in range(n - 1)),
        end_effector_offset=(
            draw(st.floats(*sweep.END_EFFECTOR_OFFSET_RANGE)),
            draw(st.floats(*sweep.END_EFFECTOR_OFFSET_RANGE)),
        ),
    )
    return sweep.reaching_scenario_yaml(task)


@settings(max_examples=25, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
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
    assert summary["success"] == (result.completed and summary["targets_reached"])
    if result.completed:
        assert summary["targets_reached"], (summary["at_final_time"], text)
    else:
        assert summary["failure_reason"] and "stopped at t =" in summary["failure_reason"]


@st.composite
def controlled_reaching_scenarios(draw):
    """The random reaching tasks above, with random controller settings and limits on top, and a
    fixed-step RK3 (error control at 1e-6 can take very many steps where the QP's solution kinks)."""
    text = draw(reaching_scenarios()).replace("use_error_control: true", "use_error_control: false")
    solver = draw(st.sampled_from(["dls", "qp"]))
    robust = draw(st.booleans())
    lines = [f"controller: {{solver: {solver}"]
    if robust:
        lines[0] += ", singularity_robust: {threshold: 0.02, max_damping: 1.0e-3}"
    lines[0] += "}"
    limits = []
    if draw(st.booleans()):
        limits.append(f"max_steering_angle: {draw(st.floats(0.2, 1.4))!r}")
    if draw(st.booleans()):
        limits.append(f"max_speed: {draw(st.floats(0.05, 1.0))!r}")
    if limits:
        lines.append("limits: {" + ", ".join(limits) + "}")
    return text + "\n".join(lines) + "\n"


@settings(max_examples=15, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(controlled_reaching_scenarios())
def test_random_controlled_scenarios_reach_their_targets_or_say_why(text):
    """With limits, robust damping and either solver: no crash; a run that ends without reaching its
    targets names what held it back (an active limit or damping) in the summary."""
    try:
        scenario = parse_scenario(text)
    except ScenarioError as error:
        assert "\n" not in str(error) and ":" in str(error)
        return
    result = simulate(scenario, name="random_controlled", duration=2.0)
    summary = summarize(result)
    event("stopped" if not result.completed else ("reached" if summary["targets_reached"] else "explained"))
    assert summary["success"] == (result.completed and summary["targets_reached"])
    if not result.completed:
        assert summary["stop_reason"] and "stopped at t =" in summary["stop_reason"]
    elif not summary["targets_reached"]:
        assert summary["why_targets_not_reached"], (summary["at_final_time"], text)
