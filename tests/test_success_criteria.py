"""A scenario states its own success criterion (``success:``): each part of it judged on real runs,
failing where it should, and every shipped scenario succeeds by the criterion it states."""

from __future__ import annotations

import dataclasses

import pytest

from roverarm_drake.run.results import summarize
from roverarm_drake.run.simulation import simulate
from roverarm_drake.scenario.schema import ScenarioError, SuccessConfig, TaskTolerance, load_scenario, parse_scenario

from .conftest import SCENARIOS, shipped_scenarios


def _with(name: str, **criterion) -> object:
    scenario = load_scenario(name)
    return dataclasses.replace(scenario, success=dataclasses.replace(scenario.success, **criterion))


@pytest.mark.parametrize("name", shipped_scenarios())
def test_every_shipped_scenario_succeeds_by_the_criterion_it_states(simulate_scenario, name):
    result = simulate_scenario(name)
    summary = summarize(result)
    assert result.success, result.failure_reason
    assert summary["success"] is True and summary["success_criterion"]


def test_a_task_tolerance_of_its_own_is_what_judges_that_task():
    # reverse ends with the heading 2.3 mrad off: its own 5 mrad passes, 1 mrad does not.
    tight = _with("reverse", task_tolerances=[TaskTolerance("RoverHeading", 1e-3)])
    result = simulate(tight)
    assert not result.success and result.failure_reason.startswith("RoverHeading ends 0.0023")
    assert "(RoverHeading 0.001)" in summarize(result)["success_criterion"]


def test_a_task_held_short_is_not_judged_and_one_not_held_short_is():
    judged = _with("joint_limits", held_short=[])
    result = simulate(judged)
    assert not result.success and "ElbowAngle_2 ends 0.429" in result.failure_reason


def test_bounded_rates_are_judged_over_the_whole_run():
    strict = _with("singularity_crossing", max_joint_rate=1.0)
    result = simulate(strict)
    assert not result.success and "a joint rate reached 2.04 rad/s (success.max_joint_rate 1)" in result.failure_reason


def test_an_expected_stop_is_a_failure_when_the_run_completes():
    result = simulate(_with("paper", expect_stop="singular_jacobian"), duration=0.2)
    assert result.completed and not result.success
    assert "expected a stop on a singular Jacobian (success.expect_stop); the run completed" in result.failure_reason


def test_the_default_criterion_is_the_standard_reach_and_says_so():
    result = simulate(load_scenario("paper"), duration=0.5)
    summary = summarize(result)
    assert summary["success_criterion"].startswith("the run completes with every active task within 0.001")
    assert not result.success and result.failure_reason.startswith("targets not reached")


@pytest.mark.parametrize(
    ("criterion", "field"),
    [
        ({"tolerance": 0.0}, "success.tolerance"),
        ({"task_tolerances": [TaskTolerance("Nowhere", 0.1)]}, r"success\.task_tolerances\[0\]\.task"),
        ({"task_tolerances": [TaskTolerance("RoverHeading", -1.0)]}, r"success\.task_tolerances\[0\]\.tolerance"),
        ({"held_short": ["ElbowAngle_3"]}, r"success\.held_short\[0\]"),
        ({"within_limits": True}, "success.within_limits"),
        ({"max_joint_rate": -1.0}, "success.max_joint_rate"),
        ({"expect_stop": "tip_over"}, "success.expect_stop"),
    ],
    ids=["tolerance", "unknown-task", "negative-tolerance", "unknown-held-short", "no-limits", "rate", "stop"],
)
def test_a_criterion_that_cannot_be_judged_is_refused_naming_its_field(criterion, field):
    paper = load_scenario("paper")
    with pytest.raises(ScenarioError, match=rf"^{field}"):
        dataclasses.replace(paper, success=SuccessConfig(**criterion))


@pytest.mark.parametrize(
    ("old", "new", "field"),
    [
        ("held_short: [ElbowAngle_2]", "held_short: 3", "success.held_short"),
        ("held_short: [ElbowAngle_2]", "held_short: [ElbowAngle_2, 5]", "success.held_short"),
        ("within_limits: true", "within_limits: 3", "success.within_limits"),
        ("within_limits: true", "within_limits: true\n  expected_stop: singular_jacobian", "success.expected_stop"),
    ],
    ids=["not-a-list", "not-a-name", "not-a-bool", "unknown-key"],
)
def test_a_criterion_of_the_wrong_kind_in_a_file_is_refused_naming_its_field(old, new, field):
    text = (SCENARIOS / "joint_limits.yaml").read_text()
    assert old in text
    with pytest.raises(ScenarioError, match=rf"^{field}"):
        parse_scenario(text.replace(old, new))
