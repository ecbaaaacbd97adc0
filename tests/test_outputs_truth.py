"""Outputs that never lie: verdicts, strict JSON, non-finite runs, per-phase metrics, plant choice, columns."""

from __future__ import annotations

import dataclasses
import functools
import json
import math
import re
from pathlib import Path

import numpy as np
import pytest

from roverarm_drake.model.tasks import ElbowAngle, HeadingToward, JointAngle, RoverHeading, RoverPosition
from roverarm_drake.run.builders import make_kinematic_diagram
from roverarm_drake.run.comparison import comparison_table
from roverarm_drake.run.plotting import plot_figures
from roverarm_drake.run.results import (
    TARGET_TOLERANCE,
    read_trajectory_csv,
    summarize,
    task_column_names,
    write_trajectory_csv,
)
from roverarm_drake.run.simulation import simulate
from roverarm_drake.scenario.schema import load_scenario

from .conftest import SCENARIOS, assert_one_line_error
from .test_cli import run_cli

EULER_YAML = (SCENARIOS / "paper_euler.yaml").read_text()
MULTIBODY_YAML = (SCENARIOS / "paper_multibody.yaml").read_text()
#: The paper with Euler at 0.01 s and K = 1000 1/s: K dt = 10, the error grows tenfold per step.
UNSTABLE_EULER = EULER_YAML.replace(
    "feedback_gains: [0.0, 0.1, 0.1, 0.0, 0.0]", "feedback_gains: [0.0, 1000.0, 1000.0, 0.0, 0.0]"
)


def strict_json(path: Path) -> dict:
    """The file parsed as strict JSON: NaN, Infinity and -Infinity are refused."""

    def refuse(constant: str):
        raise ValueError(f"{path.name} holds {constant}")

    return json.loads(path.read_text(), parse_constant=refuse)


def write(folder: Path, text: str, name: str = "scenario.yaml") -> Path:
    path = folder / name
    path.write_text(text)
    return path


def test_a_run_that_stops_at_a_singularity_says_why_in_strict_json(tmp_path):
    # Without a criterion of its own, a stop is a failure: exit 1, and the summary says why.
    text = (SCENARIOS / "singularity_crossing_undamped.yaml").read_text()
    without_criterion = write(tmp_path, text[: text.index("success:")], "undamped.yaml")
    completed = run_cli("simulate", str(without_criterion), "--out", str(tmp_path / "out"), "--no-figures")
    assert completed.returncode == 1 and "Traceback" not in completed.stderr
    summary = strict_json(tmp_path / "out" / "summary.json")
    assert summary["success"] is False and summary["completed"] is False
    assert "singular" in summary["stop_reason"] and summary["failure_reason"] == summary["stop_reason"]
    assert summary["why_targets_not_reached"] and "stopped early" in summary["why_targets_not_reached"][0]
    assert "stopped early: " in completed.stdout and "targets not reached" in completed.stdout
    assert "inf" not in completed.stdout.lower()
    factor = summary["real_time_factor"]
    assert (factor is None and summary["real_time_factor_null_reason"]) or (factor > 0 and math.isfinite(factor))


def test_the_shipped_undamped_crossing_expects_its_stop_and_exits_0_saying_why(tmp_path):
    completed = run_cli("simulate", "singularity_crossing_undamped", "--out", str(tmp_path), "--no-figures")
    assert completed.returncode == 0, completed.stderr
    summary = strict_json(tmp_path / "summary.json")
    assert summary["success"] is True and summary["completed"] is False and not summary["targets_reached"]
    assert "singular Jacobian" in summary["stop_reason"] and "singular Jacobian" in summary["success_criterion"]
    assert summary["failure_reason"] is None and summary["failure_reason_null_reason"]
    assert "stopped early: " in completed.stdout and "success criterion: the run stops early" in completed.stdout


def _unstable_euler(tmp_path: Path, duration: float):
    """The paper with Euler at K dt = 10. Loading refuses it, so the gains are set after loading:
    attribute edits of a built Scenario are not checked, and the run must still tell the truth."""
    scenario = load_scenario(write(tmp_path, EULER_YAML))
    scenario.feedback_gains = [0.0, 1000.0, 1000.0, 0.0, 0.0]
    scenario.simulation_duration = duration
    return scenario


def test_the_cli_refuses_an_unstable_euler_loop_at_load(tmp_path):
    scenario = write(tmp_path, UNSTABLE_EULER)
    completed = run_cli("simulate", str(scenario), "--out", str(tmp_path / "out"))
    assert_one_line_error(completed, "feedback_gains")
    assert "exceeds 2" in completed.stderr
    assert not (tmp_path / "out").exists()


def test_a_diverging_euler_run_is_cut_at_its_first_non_finite_sample(tmp_path):
    result = simulate(_unstable_euler(tmp_path, 6.0), name="unstable")
    assert not result.completed and not result.success
    stop = re.fullmatch(r"stopped at t = ([0-9.]+) s: (.*)", result.stop_reason)
    assert stop and "no longer finite" in stop.group(2), result.stop_reason
    stop_time = float(stop.group(1))
    assert 0 < stop_time < 6.0
    write_trajectory_csv(result, tmp_path / "trajectory.csv")
    columns = read_trajectory_csv(tmp_path / "trajectory.csv")
    assert columns["t"][-1] <= stop_time and np.isclose(columns["t"][-1], result.final_time, atol=1e-12)
    assert all(np.all(np.isfinite(values)) for values in columns.values())
    summary = summarize(result)
    json.dumps(summary, allow_nan=False)
    assert any("K dt = 10 > 2" in reason for reason in summary["why_targets_not_reached"])
    assert any("diverged" in reason for reason in summary["why_targets_not_reached"])
    # The figures come from the finite part.
    with np.errstate(all="ignore"):
        plot_figures(result, tmp_path / "figures")
    assert (tmp_path / "figures" / "fig3a_end_effector_path.png").stat().st_size > 0


def test_a_run_that_diverges_without_a_nan_is_not_a_success(tmp_path):
    """In 3 s the unstable Euler run reaches 1e295 m/s but stays finite: it is a failure all the same."""
    result = simulate(_unstable_euler(tmp_path, 3.0), name="unstable")
    assert result.completed and not result.success
    assert "diverged" in result.failure_reason
    summary = summarize(result)
    json.dumps(summary, allow_nan=False)
    # |E - target| overflows to infinity: null, with the reason beside it.
    final = summary["at_final_time"]
    assert final["end_effector_error"] is None and "Infinity" in final["end_effector_error_null_reason"]


def test_phased_metrics_use_each_phase_line_and_target(tmp_path):
    result = simulate(load_scenario("phases"), name="phases")
    summary = summarize(result)
    phases = summary["phases"]
    assert len(phases) == 3 and result.success
    for phase in phases:
        # RK3 at accuracy 1e-6 follows each phase's own straight line to within a micrometre.
        assert phase["metrics"]["max_path_deviation_from_straight_line"] < 1e-6
    worst = max(phase["metrics"]["max_path_deviation_from_straight_line"] for phase in phases)
    assert summary["max_path_deviation_from_straight_line"] == worst
    # 1 s after each motion: phase 0 at 2 s, phase 1 at 4.5 s, phase 2 at 7 s, each against its own target.
    for phase in phases:
        assert phase["metrics"]["end_effector_error_1s_after_motion"] < 1e-6
    # Against the first phase's line instead, the later phases are far off it: what the old metric reported.
    times, ee = result.times, result.signals["end_effector_position"]
    first = np.array(phases[0]["metrics"]["line_start"]), np.array(phases[0]["target_task"][:2])
    later = ee[times >= 2.0]
    direction = (first[1] - first[0]) / np.linalg.norm(first[1] - first[0])
    offsets = later - first[0]
    assert np.max(np.abs(offsets[:, 0] * direction[1] - offsets[:, 1] * direction[0])) > 0.1

    completed = run_cli("simulate", "phases", "--out", str(tmp_path), "--no-figures")
    assert completed.returncode == 0, completed.stderr
    line = next(x for x in completed.stdout.splitlines() if "largest distance from the straight line" in x)
    millimetres = float(re.search(r"line: ([0-9.e+-]+) mm", line).group(1))
    assert millimetres < 1e-3 and "of 3, each against its own line and target" in line
    # One numbering, from 1: the printed phase, the summary's *_phase keys and phases, diagnostics.csv.
    written = strict_json(tmp_path / "summary.json")
    assert [phase["phase"] for phase in written["phases"]] == [1, 2, 3]
    for key, text in (
        ("max_path_deviation_from_straight_line", line),
        ("end_effector_error_1s_after_motion", next(x for x in completed.stdout.splitlines() if "1 s after" in x)),
    ):
        number = written[f"{key}_phase"]
        assert f"(phase {number} of 3," in text, text
        assert written["phases"][number - 1]["metrics"][key] == written[key]
    diagnostics = read_trajectory_csv(tmp_path / "diagnostics.csv")
    active = diagnostics["active_phase"]
    assert active[0] == 1 and active[-1] == 3 and set(np.unique(active)) == {1.0, 2.0, 3.0}
    starts = [diagnostics["t"][np.argmax(active >= k)] for k in (2, 3)]
    np.testing.assert_allclose(starts, [2.01, 4.51], atol=1e-9)  # the first sample after each switch
    header = (tmp_path / "trajectory.csv").read_text().splitlines()[0].split(",")
    assert header[-6:] == [
        "RoverHeading",
        "ElbowAngle_2",
        "JointAngle_1",
        "RoverHeading_desired",
        "ElbowAngle_2_desired",
        "JointAngle_1_desired",
    ]


def test_an_inactive_tasks_error_is_null_with_its_reason_beside_it():
    scenario = load_scenario("phases")
    summary = summarize(simulate(scenario, name="phases"))
    columns = summary["extra_task_columns"]  # every task of any phase, in the order of extra_task_errors
    tasks_of_phase = [scenario.extra_tasks, *(phase.extra_tasks or scenario.extra_tasks for phase in scenario.phases)]
    for phase, tasks in zip(summary["phases"], tasks_of_phase, strict=True):
        at_end = phase["at_phase_end"]
        active = set(task_column_names(tasks))
        for name, error in zip(columns, at_end["extra_task_errors"], strict=True):
            assert (error is None) == (name not in active), (name, error)
            if error is not None:
                assert abs(error) < 1e-6  # each active task reached its target by the end of its phase
        assert ("extra_task_errors_null_reason" in at_end) == (len(active) < len(columns))
    assert "extra_task_errors_null_reason" in summary["phases"][1]["at_phase_end"]  # the heading is free there


def test_task_columns_are_named_after_their_tasks_and_unique():
    names = task_column_names(
        [RoverHeading(), ElbowAngle(joint=2), JointAngle(joint=1), RoverPosition(axis="y"), HeadingToward([1.0, 0.0])]
    )
    assert names == ["RoverHeading", "ElbowAngle_2", "JointAngle_1", "RoverPosition_y", "HeadingToward"]
    twice = task_column_names([HeadingToward([1.0, 0.0]), HeadingToward([0.0, 1.0])])
    assert twice == ["HeadingToward_task1", "HeadingToward_task2"]


def test_the_plant_argument_chooses_the_plant_and_a_contradiction_raises():
    scenario = load_scenario("paper_multibody")
    result = simulate(scenario, plant="multibody", duration=0.05)
    assert result.plant == "multibody" and "rear_axle_forward_speed" in result.signals
    assert "chassis_tilt" in result.signals and result.completed
    with pytest.raises(ValueError, match="contradicts make_diagram"):
        simulate(scenario, plant="multibody", duration=0.05, make_diagram=make_kinematic_diagram)
    with pytest.raises(ValueError, match="plant: 'rigid' is not one of kinematic, multibody"):
        simulate(scenario, plant="rigid", duration=0.05)
    lean = functools.partial(make_kinematic_diagram, logged_ports=("configuration", "command"))
    with pytest.raises(ValueError, match="make_diagram: the diagram does not log end_effector_position, "):
        simulate(load_scenario("paper"), duration=0.05, make_diagram=lean)


@pytest.fixture(scope="module")
def paper_multibody_run():
    return simulate(load_scenario("paper_multibody"), name="paper_multibody", plant="multibody")


def test_multibody_end_effector_error_has_one_definition(paper_multibody_run):
    result = paper_multibody_run
    summary = summarize(result)
    assert summary["success"], summary["failure_reason"]
    final = summary["at_final_time"]
    target = np.array(summary["target_task"][:2])
    # The end-effector error is the plant's end_effector_position (the tip's pose) against the target ...
    np.testing.assert_allclose(final["end_effector_position"], result.signals["end_effector_position"][-1], atol=1e-12)
    np.testing.assert_allclose(
        final["end_effector_error"], np.linalg.norm(result.signals["end_effector_position"][-1] - target), rtol=1e-9
    )
    # ... and the controller's planar model of it (eq. 11 on the measured q) has its own name.
    np.testing.assert_allclose(
        final["planar_end_effector_error"], np.linalg.norm(result.signals["task"][-1][:2] - target), rtol=1e-9
    )
    assert final["end_effector_error"] != final["planar_end_effector_error"]
    # 1 s after the motion (t = 3 s, the last sample) both metrics name the same quantity.
    np.testing.assert_allclose(summary["end_effector_error_1s_after_motion"], final["end_effector_error"], rtol=1e-9)
    assert summary["integration_scheme"] is None and summary["num_derivative_evaluations"] == 0
    assert "discrete MultibodyPlant" in summary["time_stepping"] and summary["integration_scheme_null_reason"]
    assert summary["multibody"]["max_slip_ratio"] == 0.01 and summary["multibody"]["slip_within_threshold"]


def test_a_multibody_run_that_slips_is_not_a_success(tmp_path):
    """The paper's own settings on the multibody plant: the rear axle slips sideways by tens of percent."""
    result = simulate(load_scenario("paper"), name="paper", plant="multibody")
    summary = summarize(result)
    ratio = summary["multibody"]["max_rear_axle_lateral_slip_ratio"]
    assert ratio > 0.1 and summary["multibody"]["slip_within_threshold"] is False
    assert not result.success and "exceeds multibody.max_slip_ratio (1.000%)" in result.failure_reason
    verdict = comparison_table({"multibody": summary}).splitlines()[2]
    assert verdict.startswith("| verdict | not a success: ") and "max_slip_ratio" in verdict
    # The threshold is the scenario's: above the measured slip, slip alone no longer fails the run.
    loose = load_scenario("paper")
    loose = dataclasses.replace(loose, multibody=dataclasses.replace(loose.multibody, max_slip_ratio=0.9))
    assert summarize(simulate(loose, plant="multibody"))["multibody"]["slip_within_threshold"] is True


@pytest.mark.parametrize("value", ["0.0", "1.5", "-0.01"])
def test_a_slip_threshold_outside_0_1_is_refused(tmp_path, value):
    scenario = write(tmp_path, MULTIBODY_YAML.replace("multibody:", f"multibody:\n  max_slip_ratio: {value}", 1))
    completed = run_cli("simulate", str(scenario), "--plant", "multibody", "--out", str(tmp_path / "out"))
    assert_one_line_error(completed, "multibody.max_slip_ratio")
    assert not (tmp_path / "out").exists()


def test_the_tip_over_message_prints_enough_digits(tmp_path):
    assert "tip_over_angle: 0.7853981634" in MULTIBODY_YAML
    scenario = write(tmp_path, MULTIBODY_YAML.replace("tip_over_angle: 0.7853981634", "tip_over_angle: 0.0002"))
    completed = run_cli("simulate", str(scenario), "--plant", "multibody", "--out", str(tmp_path / "out"))
    assert completed.returncode == 1, completed.stderr
    reason = strict_json(tmp_path / "out" / "summary.json")["stop_reason"]
    tilt, limit = map(
        float, re.search(r"([0-9.e-]+) deg exceeds multibody.tip_over_angle \(([0-9.e-]+) deg", reason).groups()
    )
    np.testing.assert_allclose(limit, math.degrees(0.0002), rtol=1e-5)
    assert tilt > limit


@pytest.mark.parametrize(
    ("change", "plant", "expected"),
    [
        (("duration: 2.0", "duration: 5.0"), "kinematic", "the motion ends at t = 5 s, after the run's end at t = 3 s"),
        (("sample_period: 0.01", "sample_period: 5.0"), "multibody", "controller.sample_period (5 s)"),
        (("chassis_mass: 1.0", "chassis_mass: 1.0e30"), "multibody", "did not follow the command"),
    ],
)
def test_a_run_that_cannot_finish_its_motion_says_why_and_exits_1(tmp_path, change, plant, expected):
    assert change[0] in MULTIBODY_YAML
    scenario = write(tmp_path, MULTIBODY_YAML.replace(*change, 1))
    completed = run_cli("simulate", str(scenario), "--plant", plant, "--out", str(tmp_path / "out"), "--no-figures")
    assert completed.returncode == 1 and "Traceback" not in completed.stderr, completed.stderr
    summary = strict_json(tmp_path / "out" / "summary.json")
    assert summary["completed"] and not summary["targets_reached"] and not summary["success"]
    assert any(expected in reason for reason in summary["why_targets_not_reached"]), summary["why_targets_not_reached"]
    assert summary["target_tolerance"] == TARGET_TOLERANCE and expected in completed.stdout


def test_a_shipped_scenario_held_short_by_a_limit_succeeds_by_its_own_criterion(tmp_path):
    completed = run_cli("simulate", "joint_limits", "--out", str(tmp_path), "--no-figures")
    assert completed.returncode == 0, completed.stderr
    summary = strict_json(tmp_path / "summary.json")
    # Its criterion: the elbow held short by the joint limit, which holds; the other tasks reached.
    assert summary["success"] and "ElbowAngle_2 held short" in summary["success_criterion"]
    assert summary["completed"] and not summary["targets_reached"]  # the standard 1 mm / 1 mrad check still says no
    # The QP reaches E and trades off the elbow target, which lies beyond theta_2's limit.
    assert summary["at_final_time"]["end_effector_error"] < 1e-5
    assert abs(summary["at_final_time"]["extra_task_errors"][1]) > 0.1
    why = summary["why_targets_not_reached"]
    assert any("joint position was at its limit" in reason for reason in why)
    assert "in ElbowAngle_2" in why[-1]


def test_the_tilt_that_stopped_a_run_is_in_its_log_and_summary(simulate_scenario, tmp_path):
    """On ice the rover tips over at 1.21 s, between two log samples (every 0.02 s): the stop instant
    is the last row, and the summary's largest tilt is the one the stop reason names."""
    result = simulate_scenario("paper_multibody", duration=1.5, overrides={"multibody.friction": 0.001})
    match = re.search(r"tipped over at t = ([0-9.]+) s: chassis \w+ ([0-9.]+) deg exceeds", result.stop_reason)
    assert match, result.stop_reason
    stop_time, tilt = float(match.group(1)), float(match.group(2))
    assert result.times[-1] == pytest.approx(stop_time, abs=1e-9) == result.final_time
    assert result.times[-2] < stop_time - 1e-9  # the regular samples do not hold it
    largest = summarize(result)["multibody"]["max_abs_chassis_tilt"]
    np.testing.assert_allclose(math.degrees(largest), tilt, rtol=1e-5)  # the reason prints 6 digits
    write_trajectory_csv(result, tmp_path / "trajectory.csv")
    assert read_trajectory_csv(tmp_path / "trajectory.csv")["t"][-1] == pytest.approx(stop_time, abs=1e-9)


def test_a_run_stopped_by_its_step_limit_logs_the_instant_it_stopped():
    result = simulate(load_scenario("paper"), name="paper", max_steps=25)
    assert not result.completed and "step limit" in result.stop_reason
    assert result.times[-1] == result.final_time and result.final_time % 0.01 > 1e-6
    np.testing.assert_array_equal(result.signals["task"][-1], result.final_task)
