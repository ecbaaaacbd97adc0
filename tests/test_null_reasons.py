"""Every null in summary.json has its reason: a walker over the summaries of runs that stop early,
end before their motion, tip over or diverge (docs/cli.md: a value that cannot be computed is null,
with ``<key>_null_reason`` beside it)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from roverarm_drake.run.results import summarize, write_summary_json
from roverarm_drake.run.simulation import simulate
from roverarm_drake.scenario.schema import load_scenario

from .test_cli import run_cli


def nulls_without_a_reason(value: object, path: str = "") -> list[str]:
    """The path of every null in ``value`` whose dict has no ``<key>_null_reason`` (a non-empty string)
    beside it; a null inside a list needs the reason of the list's key."""
    found = []
    if isinstance(value, dict):
        for key, item in value.items():
            reason = value.get(f"{key}_null_reason")
            explained = isinstance(reason, str) and reason.strip()
            if (item is None or (isinstance(item, list) and None in item)) and not explained:
                found.append(f"{path}{key}")
            found += nulls_without_a_reason(item, f"{path}{key}.")
    elif isinstance(value, list):
        for k, item in enumerate(value):
            if isinstance(item, dict | list):
                found += nulls_without_a_reason(item, f"{path}[{k}].")
    return found


def test_the_walker_finds_a_null_without_its_reason():
    assert nulls_without_a_reason({"a": None, "b": {"c": [1, None]}, "d": [{"e": None}]}) == ["a", "b.c", "d.[0].e"]
    assert nulls_without_a_reason({"a": None, "a_null_reason": "why", "b": [None], "b_null_reason": "why"}) == []


#: (name, simulate_scenario arguments): runs that end before their motion, stop, tip over or diverge.
CASES = {
    "the undamped crossing stops at its singularity": ("singularity_crossing_undamped", {}),
    "the paper ends before its motion": ("paper", {"duration": 0.5}),
    "the paper completes": ("paper", {}),
    "the phases complete": ("phases", {}),
    "the multibody rover tips over on ice": (
        "paper_multibody",
        {"duration": 1.5, "overrides": {"multibody.friction": 0.001}},
    ),
    "the multibody rover tips over before slip is judged": (
        "paper_multibody",
        {"duration": 0.5, "overrides": {"multibody.tip_over_angle": 0.0002}},
    ),
    "the multibody run ends before slip is judged": ("paper_multibody", {"duration": 0.05}),
}


@pytest.mark.parametrize("case", CASES)
def test_every_null_of_a_summary_has_its_reason(simulate_scenario, tmp_path, case):
    name, arguments = CASES[case]
    result = simulate_scenario(name, **arguments)
    write_summary_json(summarize(result), tmp_path / "summary.json")
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert nulls_without_a_reason(summary) == [], case


def test_the_reasons_say_why(simulate_scenario):
    stopped = summarize(simulate_scenario("singularity_crossing_undamped"))
    assert stopped["at_motion_end"] is None
    assert stopped["at_motion_end_null_reason"].startswith("the run stopped at t = 0.8627")
    assert "before the first motion's end at t = 1 s" in stopped["at_motion_end_null_reason"]
    assert stopped["phases"][0]["at_phase_end_null_reason"].startswith("the run stopped at t = 0.8627")
    assert stopped["end_effector_error_1s_after_motion_null_reason"] == (
        "no phase has one: phase 1: the run's logs end at t = 0.86 s, before t = 2 s"
    )
    short = summarize(simulate_scenario("paper_multibody", duration=0.05))["multibody"]
    assert short["max_rear_axle_lateral_slip_ratio"] is None
    assert short["max_rear_axle_lateral_slip_ratio_null_reason"] == (
        "no sample at t >= 0.1 s, where slip is judged: the run's logs end at t = 0.04 s"
    )


def test_the_cli_summary_of_a_short_paper_run_explains_its_nulls(tmp_path):
    completed = run_cli("simulate", "paper", "--duration", "0.5", "--out", str(tmp_path), "--no-figures")
    assert completed.returncode == 1, completed.stderr
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["at_motion_end"] is None and nulls_without_a_reason(summary) == []


def test_a_diverged_run_explains_its_nulls(tmp_path):
    """The unstable Euler loop (K dt = 10, edited in after loading), cut at its first non-finite sample."""
    scenario = load_scenario("paper_euler")
    scenario.feedback_gains = [0.0, 1000.0, 1000.0, 0.0, 0.0]
    scenario.simulation_duration = 6.0
    with np.errstate(all="ignore"):  # the loop diverges on purpose
        result = simulate(scenario, name="unstable")
    assert not result.completed and "no longer finite" in result.stop_reason
    summary = summarize(result)
    json.dumps(summary, allow_nan=False)
    assert nulls_without_a_reason(summary) == []
    assert math.isfinite(result.final_time)
