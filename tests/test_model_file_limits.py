"""The joint limits of a model file (``robot.arm: !ModelArm``) are the controller's: the file's unless ``limits:``
tightens them; the success criterion ``within_limits`` and ``assert_within_limits`` check them."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from roverarm_drake import load_scenario, simulate
from roverarm_drake.model.multibody_arm import planar_arm_urdf
from roverarm_drake.run.plan import make_control_plan
from roverarm_drake.run.results import assess
from roverarm_drake.scenario.schema import LimitsConfig, ScenarioError
from roverarm_drake.testing import assert_within_limits

#: The file's limits of joint1 and joint2: position (rad) and velocity (rad/s).
LOWER, UPPER, VELOCITY = (-1.5, 1.0), (0.5, 3.0), (2.0, 10.0)

#: The paper's scenario with its arm as a model file whose joints have limits, and no ``limits:`` section.
SCENARIO = """
robot:
  rover_length: 0.20
  arm: !ModelArm {file: arm.urdf, base_frame: base, tip_frame: tip, joints: [joint1, joint2]}
initial_configuration: [0.30, 0.15, 0.0, -1.3089969390, 2.6179938780]
extra_tasks: [!RoverHeading {}, !ElbowAngle {joint: 2}]
motion: {duration: 1.0, end_effector_target: [0.6518, 0.45], extra_task_target: [0.5235987756, 1.5707963268]}
weights:
  rover_rates: [0.0, 0.0, 0.0]
  arm_rates: [0.0, 0.0]
  nonholonomic: 1.0
  end_effector: [1.0, 1.0]
  extra_tasks: [1.0, 1.0]
feedback_gains: [0.0, 0.1, 0.1, 0.0, 0.0]
simulator_config: {integration_scheme: runge_kutta3, max_step_size: 0.01, accuracy: 1.0e-6, use_error_control: true}
simulation_duration: 1.0
log_period: 0.01
"""


def limited_arm_urdf() -> str:
    """The paper's two-link arm as URDF, its joints revolute with the limits above."""
    text = planar_arm_urdf([0.1, 0.1])
    for k in (1, 2):
        joint = f'<joint name="joint{k}" type="continuous">'
        limit = f'<limit lower="{LOWER[k - 1]}" upper="{UPPER[k - 1]}" velocity="{VELOCITY[k - 1]}" effort="1"/>'
        assert joint in text
        text = text.replace(joint, f'<joint name="joint{k}" type="revolute">\n    {limit}')
    return text


def _scenario(folder: Path, *extra: str, urdf: str | None = None):
    (folder / "arm.urdf").write_text(limited_arm_urdf() if urdf is None else urdf, encoding="utf-8")
    path = folder / "scenario.yaml"
    path.write_text(SCENARIO + "".join(f"{line}\n" for line in extra), encoding="utf-8")
    return load_scenario(path)


def test_the_file_limits_are_the_plans_without_a_limits_section(tmp_path):
    limits = make_control_plan(_scenario(tmp_path)).limits
    np.testing.assert_array_equal(limits.joint_lower, LOWER)
    np.testing.assert_array_equal(limits.joint_upper, UPPER)
    np.testing.assert_array_equal(limits.max_joint_rates, VELOCITY)


def test_a_limits_section_tightens_the_file_limits_key_by_key(tmp_path):
    scenario = _scenario(tmp_path, "limits: {max_joint_rates: [1.0, 10.0], joint_upper: [0.2, 2.9]}")
    limits = make_control_plan(scenario).limits
    np.testing.assert_array_equal(limits.max_joint_rates, [1.0, 10.0])
    np.testing.assert_array_equal(limits.joint_upper, [0.2, 2.9])
    np.testing.assert_array_equal(limits.joint_lower, LOWER)  # a key the scenario does not give: the file's


@pytest.mark.parametrize(
    ("limits", "message"),
    [
        (
            "{max_joint_rates: [3.0, 1.0]}",
            r"^limits.max_joint_rates\[0\]: 3 rad/s is above the model file's limit 2 rad/s of joint1; "
            "limits may tighten",
        ),
        ("{joint_lower: [-1.5, 0.9]}", r"^limits.joint_lower\[1\]: 0.9 rad is below the model file's limit 1 rad of"),
        ("{joint_upper: [0.6, 3.0]}", r"^limits.joint_upper\[0\]: 0.6 rad is above the model file's limit 0.5 rad"),
    ],
)
def test_a_limit_wider_than_the_files_is_refused_by_the_plan(tmp_path, limits, message):
    scenario = _scenario(tmp_path, f"limits: {limits}")
    with pytest.raises(ScenarioError, match=message) as raised:
        make_control_plan(scenario)
    assert "\n" not in str(raised.value)


def test_a_start_outside_the_file_limits_is_refused_by_the_plan(tmp_path):
    scenario = _scenario(tmp_path)
    outside = SCENARIO.replace("-1.3089969390, 2.6179938780]", "-1.6, 2.6179938780]")
    (tmp_path / "scenario.yaml").write_text(outside, encoding="utf-8")
    with pytest.raises(ScenarioError, match=r"^initial_configuration: joint1 starts at -1.6 rad, outside the model "):
        make_control_plan(load_scenario(tmp_path / "scenario.yaml"))
    assert make_control_plan(scenario).limits.joint_lower is not None


def test_the_controller_holds_the_file_velocity_limit_and_within_limits_checks_it(tmp_path):
    (tmp_path / "free").mkdir()
    unlimited = simulate(_scenario(tmp_path / "free", urdf=planar_arm_urdf([0.1, 0.1])))
    # Not vacuous: without the file's limits joint 1 turns faster than its limit of 2 rad/s.
    assert np.max(np.abs(unlimited.signals["command"][:, 2])) > 3.0
    result = simulate(_scenario(tmp_path, "success: {tolerance: 0.001, within_limits: true}"))
    rates = np.abs(result.signals["command"][:, 2:])
    # The dls solver scales the whole command into the limit: at most 2 rad/s, to round-off.
    assert np.max(rates[:, 0]) <= VELOCITY[0] + 1e-12 and np.max(rates[:, 0]) > VELOCITY[0] - 1e-6
    verdict = assess(result)
    assert "every limit of the scenario holds" in verdict.criterion
    # The limit held: the criterion finds no limit exceeded (the run ends short of its targets, held back by it).
    assert "limit exceeded" not in verdict.failure_reason
    assert any(reason.startswith("the joint rate was at its limit") for reason in verdict.why_targets_not_reached)
    assert_within_limits(result)  # no limits: section; the file's limits are checked
    with pytest.raises(
        AssertionError, match=r"joint rate \|d joint1/dt\| reached 2 rad/s at t = .* above its limit 1 rad/s"
    ):
        assert_within_limits(result, LimitsConfig(max_joint_rates=[1.0, 10.0]))
    with pytest.raises(ScenarioError, match=r"^limits.max_joint_rates\[0\]: 5 rad/s is above the model file's"):
        assert_within_limits(result, LimitsConfig(max_joint_rates=[5.0, 10.0]))


def test_within_limits_needs_some_limit_of_the_file_or_the_scenario(tmp_path):
    scenario = _scenario(tmp_path, "success: {within_limits: true}", urdf=planar_arm_urdf([0.1, 0.1]))
    with pytest.raises(ScenarioError, match=r"^success.within_limits: the scenario has no limits to hold"):
        make_control_plan(scenario)
