"""Tip-only reaching: the generator's two modes, the sweep's early ends and further measures, and a small
study of each kind whose tables are checked against its stored rows."""

from __future__ import annotations

import csv
import os
import random
import sqlite3
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from roverarm_drake.apps.study.metrics import PACE_WINDOW, ReachWatch
from roverarm_drake.apps.study.reaching import (
    MIN_TARGET_DISTANCE,
    random_reaching_task,
    random_tip_only_task,
    reaching_task_at,
)
from roverarm_drake.apps.study.report import wilson_interval
from roverarm_drake.apps.study.spec import SpecError, parse_spec
from roverarm_drake.model.kinematics import RoverArmGeometry
from roverarm_drake.model.reaching_tasks import TIP_ONLY_WEIGHTS, TipOnlyWeights, tip_only_soft_tasks
from roverarm_drake.model.tasks import HeadingToward, Manipulability
from roverarm_drake.scenario.schema import parse_scenario

from .conftest import REPO

ENVIRONMENT = {**os.environ, "PYTHONPATH": os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")])}
# The shipped planar study's settings, on 8 tasks.
SMALL = (REPO / "sims" / "sweeps" / "reaching_planar.yaml").read_text().replace("samples: 500", "samples: 8")


def test_the_soft_tasks_are_the_heading_toward_the_target_and_optionally_the_manipulability():
    robot = RoverArmGeometry(0.2, (0.1, 0.1))
    soft = tip_only_soft_tasks(robot, (1.0, -0.5))
    assert len(soft.tasks) == 1 and isinstance(soft.tasks[0], HeadingToward)
    assert soft.tasks[0].target == [1.0, -0.5] and soft.targets == (0.0,)
    assert soft.weights == (TIP_ONLY_WEIGHTS.heading,)
    with_manipulability = tip_only_soft_tasks(robot, (1.0, -0.5), TipOnlyWeights(manipulability=1e-3))
    assert isinstance(with_manipulability.tasks[1], Manipulability)
    # The largest manipulability of two 10 cm links is l_1 l_2 = 0.01 m^2; its weight is per relative error.
    assert with_manipulability.targets[1] == pytest.approx(0.01, abs=1e-12)
    assert with_manipulability.weights[1] == pytest.approx(1e-3 / 0.01**2, rel=1e-12)
    one_link = tip_only_soft_tasks(RoverArmGeometry(0.2, (0.1,)), (1.0, 0.0), TipOnlyWeights(manipulability=1e-3))
    assert len(one_link.tasks) == 1, "a one-link arm has no manipulability"


def test_a_tip_only_draw_has_the_rover_of_the_fixed_task_draw_and_a_target_in_the_disc():
    for index in range(20):
        fixed = random_reaching_task(random.Random(f"reaching/0/{index}"))
        tip_only = random_tip_only_task(random.Random(f"reaching/0/{index}"), 1.0)
        assert (tip_only.rover_length, tip_only.link_lengths) == (fixed.rover_length, fixed.link_lengths)
        assert tip_only.initial_configuration == fixed.initial_configuration
        distance = np.hypot(*(np.array(tip_only.tip_target) - fixed.initial_configuration[:2]))
        assert MIN_TARGET_DISTANCE - 1e-12 <= distance <= 1.0 + 1e-12


def test_a_tip_only_task_is_seeded_and_its_scenario_names_the_tip_and_the_soft_tasks():
    task, text = reaching_task_at(5, 3, 10.0, mode="tip_only", target_radius=0.8, motion_duration=2.0)
    options = {"mode": "tip_only", "target_radius": 0.8, "motion_duration": 2.0}
    again, text_again = reaching_task_at.__wrapped__(5, 3, 10.0, **options)  # drawn again, not the kept one
    assert (task, text) == (again, text_again)
    scenario = parse_scenario(text)
    assert scenario.motion.end_effector_target == pytest.approx(list(task.tip_target), abs=0)
    assert [type(t) for t in scenario.tasks] == [HeadingToward]
    assert scenario.tasks[0].target == pytest.approx(list(task.tip_target), abs=0)
    assert min(scenario.weights.rover_rates) > 0 and min(scenario.weights.arm_rates) > 0  # W_v > 0: J not square


@pytest.mark.parametrize(
    ("change", "field"),
    [
        ("reaching: {mode: tip_only, motion_duration: 2.0, target_radius: 1.0}", None),
        ("reaching: {mode: sideways}", "reaching.mode"),
        ("reaching: {target_radius: 0.0}", "reaching.target_radius"),
        ("judged: elbow", "judged"),
        ("strict_tolerance: 0.5", "strict_tolerance"),
        ("hold_time: -1.0", "hold_time"),
        ("no_progress_time: .nan", "no_progress_time"),
    ],
)
def test_the_spec_s_tip_only_keys_are_checked(change, field):
    key = change.split(":")[0]
    lines = [line for line in SMALL.splitlines() if not line.startswith(f"{key}:")]
    text = "\n".join(lines) + f"\n{change}\n"
    if field is None:
        assert parse_spec(text).reaching.mode == "tip_only"
        return
    with pytest.raises(SpecError) as error:
        parse_spec(text)
    assert str(error.value).startswith(f"{field}:") and "\n" not in str(error.value)


def test_a_variant_s_generator_setting_is_checked():
    with pytest.raises(SpecError, match=r"^variants\.bad: reaching\.mode takes one of fixed_tasks, tip_only"):
        parse_spec(SMALL.replace("tip_only: {}", "bad: {reaching.mode: sideways}"))
    with pytest.raises(SpecError, match=r"^variants\.bad: 'reaching\.speed' is not a reaching setting"):
        parse_spec(SMALL.replace("tip_only: {}", "bad: {reaching.speed: 1.0}"))
    paper = "base: paper\nsamples: 2\nvariants:\n  bad: {reaching.mode: tip_only}\n"
    with pytest.raises(SpecError, match=r"^variants\.bad: reaching\.mode is a setting of the reaching generator"):
        parse_spec(paper)


def _watch(**changes) -> ReachWatch:
    settings = dict(
        target=np.array([1.0, 0.0, 0.0]),
        judged=np.array([True, True, False]),
        settled_after=1.0,
        hold_tolerance=1e-3,
        hold_time=0.25,
        no_progress_time=1.0,
    )
    return ReachWatch(**(settings | changes))


def test_the_watch_ends_a_held_run_a_settled_one_and_a_stalled_one_and_nothing_else():
    # Held: within 1 mm (the soft task's entry is not judged) from the motion's end at 1 s, for 0.25 s (a run
    # ends at the first end the watch returns).
    watch = _watch()
    ends = {t: watch(t, np.array([1.0 + 5e-4, 0.0, 3.0]), int(t * 50)) for t in np.arange(0.0, 1.5, 0.05).round(2)}
    assert min(t for t, end in ends.items() if end) == 1.25 and watch.ended == "held"
    # Before the motion ends nothing is judged; a target 1 cm off that comes no closer is "no progress" 1 s later.
    watch = _watch()
    ends = {t: watch(t, np.array([1.01, 0.0, 0.0]), int(t * 50)) for t in np.arange(0.0, 2.5, 0.05).round(2)}
    assert min(t for t, end in ends.items() if end) == 2.0 and watch.ended == "no progress"
    assert ends[2.0].startswith("no progress: the largest judged task error 0.01 fell by less than 1% in 1 s")
    # An error that falls by 5 % a second is progress.
    watch = _watch()
    assert not any(watch(t, np.array([1.0 + 0.02 * 0.95**t, 0.0, 0.0]), 0) for t in np.arange(0.0, 4.0, 0.05))
    # A pace that would pass the step limit stalls the run after two windows of PACE_WINDOW s.
    watch = _watch(max_steps=1000, end_time=10.0)
    ends = {round(t, 2): watch(t, np.array([2.0, 0.0, 0.0]), int(t * 2000)) for t in np.arange(0.0, 1.0, 0.05)}
    first = min(t for t, end in ends.items() if end)
    assert first == pytest.approx(2 * PACE_WINDOW, abs=1e-9) and watch.ended == "stalled"
    assert ends[first].startswith(f"stalled: 2 windows of {PACE_WINDOW:g} s in a row at a pace of 2000 integrator")
    # The pace a step limit allows does not.
    watch = _watch(max_steps=1000, end_time=10.0, no_progress_time=None)
    assert not any(watch(t, np.array([2.0, 0.0, 0.0]), int(t * 90)) for t in np.arange(0.0, 10.0, 0.05))


def _sweep(*arguments: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "roverarm_drake", "sweep", *arguments],
        env=ENVIRONMENT,
        text=True,
        capture_output=True,
        timeout=900,
    )


@pytest.fixture(scope="module")
def small_study(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("planar")
    spec = folder / "reaching_planar.yaml"
    spec.write_text(SMALL)
    completed = _sweep(str(spec), "--out", str(folder / "out"), "--workers", "2", "--quiet")
    assert completed.returncode == 0, completed.stderr
    return folder / "out"


def _rows(folder: Path) -> list[dict]:
    with sqlite3.connect(folder / "sweep.sqlite") as connection:
        connection.row_factory = sqlite3.Row
        return [dict(row) for row in connection.execute("SELECT * FROM runs ORDER BY sample, variant")]


def _markdown_tables(text: str) -> list[dict[str, list[str]]]:
    """Each markdown table of ``text``: variant -> its cells."""
    tables, current = [], None
    for line in text.splitlines():
        if line.startswith("| variant |"):
            current = {}
            tables.append(current)
        elif line.startswith("|---"):
            continue
        elif line.startswith("| ") and current is not None:
            cells = [cell.strip() for cell in line.strip("|").split("|")]
            current[cells[0]] = cells[1:]
        else:
            current = None
    return tables


def test_the_small_study_s_tables_are_its_stored_rows(small_study):
    rows = _rows(small_study)
    variants = ("fixed_tasks", "tip_only", "tip_only_qp_limits", "holistic")
    assert sorted({r["variant"] for r in rows}) == sorted(variants) and len(rows) == 8 * len(variants)
    main, further = _markdown_tables((small_study / "summary.md").read_text())
    with open(small_study / "summary.csv", newline="") as stream:
        table = {line["variant"]: line for line in csv.DictReader(stream)}
    for variant in variants:
        mine = [r for r in rows if r["variant"] == variant]
        reached, strict = sum(r["success"] for r in mine), sum(bool(r["strict_success"]) for r in mine)
        low, high = wilson_interval(reached, len(mine))
        assert main[variant][:3] == [str(len(mine)), str(reached), f"{reached / len(mine):.1%} ({low:.1%}-{high:.1%})"]
        kinds: dict[str, int] = {}
        for r in mine:
            if not r["success"]:
                kinds[r["failure_kind"]] = kinds.get(r["failure_kind"], 0) + 1
        shown = dict(part.split(": ") for part in main[variant][-1].split("; ")) if kinds else {}
        assert {kind: int(count) for kind, count in shown.items()} == kinds
        strict_low, strict_high = wilson_interval(strict, len(mine))
        expected = f"{strict} of {len(mine)}: {strict / len(mine):.1%} ({strict_low:.1%}-{strict_high:.1%})"
        assert further[variant][0] == expected
        assert int(table[variant]["strict_successes"]) == strict and int(table[variant]["successes"]) == reached
        steps = [r["control_step_median"] for r in mine if r["control_step_median"] is not None]
        assert float(table[variant]["control_step_median"]) == pytest.approx(np.median(steps), rel=1e-5)
        paths = [r["base_path_length"] for r in mine if r["success"]]
        if paths:
            assert float(table[variant]["median_base_path_length"]) == pytest.approx(np.median(paths), rel=1e-5)
        # A success is within the tolerance at its end, a strict success within the strict one.
        for r in mine:
            assert r["success"] == (r["failure_kind"] is None)
            if r["success"]:
                assert r["max_abs_final_task_error"] <= 0.02 and r["time_to_target"] <= r["final_time"] + 1e-12
            if r["strict_success"]:
                assert r["success"] and r["max_abs_final_task_error"] <= 1e-3
            assert r["joint_limit_violations"] is None  # the planar study sets no joint limits
    tip_only = [r for r in rows if r["variant"] == "tip_only"]
    assert all(r["success"] for r in tip_only), "tip-only configuration control reaches each of these 8 tasks"
    # Runs end early where the sweep's rules end them: a reached tip-only task once it holds 1 mm for 0.25 s.
    assert all(r["early_end"] == "held" and r["final_time"] < 10.0 for r in tip_only if r["strict_success"])
