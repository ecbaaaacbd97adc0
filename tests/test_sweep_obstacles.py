"""Reaching among random obstacles: the generator's ``reaching.obstacles`` draws, its refusals, the rows'
``collision`` and smallest signed distance, and a small study of the shipped kind whose tables are checked
against its stored rows."""

from __future__ import annotations

import csv
import random
import sqlite3
from pathlib import Path

import numpy as np
import pytest

from roverarm_drake.apps.study.obstacle_options import ReachingObstacles, obstacle_draw_key
from roverarm_drake.apps.study.reaching import (
    MAX_OBSTACLE_DRAWS,
    OBSTACLE_HEIGHT,
    draw_obstacles,
    obstacle_gap,
    reaching_task_at,
    task_tip_target,
)
from roverarm_drake.apps.study.report import NEO_SUCCESS_RATE, wilson_interval
from roverarm_drake.apps.study.runner import ROW_FIELDS
from roverarm_drake.apps.study.sampling import run_scenario_text
from roverarm_drake.apps.study.spec import SpecError, parse_spec
from roverarm_drake.apps.study.store import DATABASE_NAME, SweepStore
from roverarm_drake.model.collision import nearest_pair_at
from roverarm_drake.model.kinematics import RoverArmGeometry, end_effector_position
from roverarm_drake.scenario.obstacles_config import AvoidanceConfig, Cylinder, to_obstacle
from roverarm_drake.scenario.schema import parse_scenario

from .conftest import REPO, assert_one_line_error
from .test_sweep_tip_only import _markdown_tables, _rows, _sweep

SHIPPED = (REPO / "sims" / "sweeps" / "reaching_obstacles.yaml").read_text()
# The shipped study's settings on 5 tasks, each run at most 4 s simulated (without avoidance each of them
# collides within 2 s).
SMALL = SHIPPED.replace("samples: 300", "samples: 5").replace("simulation_duration: 10.0", "simulation_duration: 4.0")
VARIANTS = ("tip_only", "tip_only_avoiding", "tip_only_qp_limits_avoiding", "holistic_limits_avoiding")
OPTIONS = ReachingObstacles(count=2, radius=[0.02, 0.05], along=[0.3, 0.9], lateral=0.3, clearance=0.05)


def test_the_shipped_spec_has_300_tasks_and_the_four_variants():
    spec = parse_spec(SHIPPED)
    assert spec.samples == 300 and tuple(spec.variants) == VARIANTS
    assert spec.reaching.obstacles == OPTIONS


def test_the_cylinders_are_seeded_within_their_ranges_and_clear_of_the_start_and_the_target():
    geometry = AvoidanceConfig().collision_geometry()
    key = obstacle_draw_key(OPTIONS)
    for index in range(12):
        task, text = reaching_task_at(0, index, 10.0, mode="tip_only", obstacles=key, motion_duration=2.0)
        again = reaching_task_at.__wrapped__(0, index, 10.0, mode="tip_only", obstacles=key, motion_duration=2.0)
        assert (task, text) == again, "drawn again from the seed, the same task and cylinders"
        assert len(task.obstacles) == 2
        robot = RoverArmGeometry(task.rover_length, task.link_lengths)
        q0 = np.asarray(task.initial_configuration, float)
        start, target = end_effector_position(q0, robot), task_tip_target(task)
        line = target - start
        scenario = parse_scenario(text)
        assert not scenario.avoidance.enabled, "the generator's scenarios log the distances, a variant avoids"
        for (x, y, radius), config in zip(task.obstacles, scenario.obstacles, strict=True):
            assert isinstance(config, Cylinder) and config.radius == radius and config.length == OBSTACLE_HEIGHT
            assert config.pose.xyz == [x, y, 0.5 * OBSTACLE_HEIGHT]
            assert 0.02 <= radius <= 0.05
            # The centre: between 30 % and 90 % of the line, at most 30 cm across it (1e-9 m: rounding).
            offset = np.array([x, y]) - start
            along = float(offset @ line / (line @ line))
            across = abs(float(line[0] * offset[1] - line[1] * offset[0])) / float(np.hypot(*line))
            assert 0.3 - 1e-9 <= along <= 0.9 + 1e-9 and across <= 0.3 + 1e-9
            assert np.hypot(x - target[0], y - target[1]) - radius >= 0.05 + geometry.link_radius - 1e-12
        # The robot starts at least 5 cm from every cylinder (SceneGraph's distance; 1e-9 m of its rounding).
        cylinders = [to_obstacle(o, k) for k, o in enumerate(scenario.obstacles)]
        distance = nearest_pair_at(robot, geometry, cylinders, q0)[0]
        assert distance >= 0.05 - 1e-9
        # The reported gap is the smallest distance of the tip's straight line to a cylinder's surface.
        samples = start + np.linspace(0.0, 1.0, 20001)[:, None] * line
        gaps = [np.min(np.hypot(*(samples - [x, y]).T)) - r for x, y, r in task.obstacles]
        assert obstacle_gap(task) == pytest.approx(min(gaps), abs=1e-4)  # the line sampled every 0.1 mm or less


def test_every_variant_of_a_sample_meets_the_same_cylinders():
    spec = parse_spec(SMALL)
    for sample in range(3):
        drawn = {v: parse_scenario(run_scenario_text(spec, sample, v)[0]) for v in VARIANTS}
        poses = {v: [(o.pose.xyz, o.radius) for o in s.obstacles] for v, s in drawn.items()}
        assert all(p == poses["tip_only"] for p in poses.values()) and len(poses["tip_only"]) == 2
        assert [s.avoidance.enabled for s in drawn.values()] == [False, True, True, True]


def test_a_cylinder_without_a_place_gives_up_after_bounded_draws():
    task, _ = reaching_task_at(0, 0, 10.0, mode="tip_only")
    # No cylinder of 0.9 m radius fits between a start and a target within 1 m, 5 cm clear of both.
    rng = random.Random(0)
    placed, why = draw_obstacles(rng, task, (1, (0.9, 0.9), (0.5, 0.5), 0.0, 0.05))
    assert placed is None and why.endswith(f"in {MAX_OBSTACLE_DRAWS} draws")
    assert why.startswith("reaching.obstacles: obstacle_0 found no place 0.05 m clear of the start and the target")
    # The task itself is drawn again then, up to its bounded draws: a setting that never fits is refused.
    text = SMALL.replace("radius: [0.02, 0.05]", "radius: [0.9, 0.9]")
    with pytest.raises(SpecError, match=r"^reaching\.obstacles: obstacle_0 found no place .* was refused\)$"):
        parse_spec(text)


@pytest.mark.parametrize(
    ("obstacles", "field"),
    [
        ("{count: 2, radius: [-0.02, 0.05]}", "reaching.obstacles.radius"),
        ("{count: 2, radius: [0.05, 0.02]}", "reaching.obstacles.radius"),
        ("{count: 2, radius: [0.02, two]}", "reaching.obstacles.radius"),
        ("{count: -1}", "reaching.obstacles.count"),
        ("{count: two}", "reaching.obstacles.count"),
        ("{count: 1.5}", "reaching.obstacles.count"),
        ("{count: 2, along: [0.5, 1.5]}", "reaching.obstacles.along"),
        ("{count: 2, lateral: -0.1}", "reaching.obstacles.lateral"),
        ("{count: 2, clearance: .nan}", "reaching.obstacles.clearance"),
        ("{count: 2, height: 0.3}", "reaching.obstacles.height"),
        ("[2]", "reaching.obstacles"),
    ],
)
def test_a_bad_obstacles_setting_is_refused_in_one_line_naming_the_field(obstacles, field):
    text = SMALL.replace(
        "obstacles: {count: 2, radius: [0.02, 0.05], along: [0.3, 0.9], lateral: 0.3, clearance: 0.05}",
        f"obstacles: {obstacles}",
    )
    assert text != SMALL
    with pytest.raises(SpecError) as error:
        parse_spec(text)
    assert str(error.value).startswith(f"{field}:") and "\n" not in str(error.value)


def test_obstacles_are_no_variant_setting():
    text = SMALL.replace("tip_only: {}", "tip_only: {reaching.obstacles: {count: 1}}", 1)
    with pytest.raises(SpecError, match=r"^variants\.tip_only: reaching\.obstacles is the same for every variant"):
        parse_spec(text)


def test_the_cli_refuses_a_negative_radius_with_exit_status_2(tmp_path):
    spec = tmp_path / "bad.yaml"
    spec.write_text(SMALL.replace("radius: [0.02, 0.05]", "radius: [-0.02, 0.05]"))
    completed = _sweep(str(spec), "--out", str(tmp_path / "out"), "--workers", "1")
    assert_one_line_error(completed, "reaching.obstacles.radius")
    assert not (tmp_path / "out" / DATABASE_NAME).exists()


def test_a_database_without_the_last_column_gets_it(tmp_path):
    spec = parse_spec(SMALL)
    store = SweepStore(tmp_path, spec.fingerprint(), SMALL)
    row = dict.fromkeys(ROW_FIELDS) | {"sample": 0, "variant": "tip_only", "parameters": {}, "success": True}
    store.add(row | {"min_signed_distance": 0.03})
    store.close()
    with sqlite3.connect(tmp_path / DATABASE_NAME) as connection:
        connection.execute("ALTER TABLE runs DROP COLUMN min_signed_distance")
    connection.close()
    store = SweepStore(tmp_path, spec.fingerprint(), SMALL)
    assert [(r["sample"], r["success"], r["min_signed_distance"]) for r in store.rows()] == [(0, True, None)]
    store.close()


@pytest.fixture(scope="module")
def small_study(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("obstacles")
    spec = folder / "reaching_obstacles.yaml"
    spec.write_text(SMALL)
    completed = _sweep(str(spec), "--out", str(folder / "out"), "--workers", "2", "--quiet")
    assert completed.returncode == 0, completed.stderr
    return folder / "out"


def _cell_kinds(cell: str) -> dict[str, int]:
    return {} if cell == "none" else {k: int(n) for k, n in (part.split(": ") for part in cell.split("; "))}


def test_the_small_study_s_tables_are_its_stored_rows(small_study):
    rows = _rows(small_study)
    assert sorted({r["variant"] for r in rows}) == sorted(VARIANTS) and len(rows) == 5 * len(VARIANTS)
    main, _, obstacles = _markdown_tables((small_study / "summary.md").read_text())
    with open(small_study / "summary.csv", newline="") as stream:
        table = {line["variant"]: line for line in csv.DictReader(stream)}
    for variant in VARIANTS:
        mine = [r for r in rows if r["variant"] == variant]
        reached = sum(r["success"] for r in mine)
        low, high = wilson_interval(reached, len(mine))
        assert main[variant][:3] == [str(len(mine)), str(reached), f"{reached / len(mine):.1%} ({low:.1%}-{high:.1%})"]
        kinds: dict[str, int] = {}
        for r in mine:
            if not r["success"]:
                kinds[r["failure_kind"]] = kinds.get(r["failure_kind"], 0) + 1
        assert _cell_kinds(main[variant][-1]) == kinds
        collisions = sum(1 for r in mine if r["failure_kind"] == "collision")
        distances = [r["min_signed_distance"] for r in mine]
        assert all(d is not None for d in distances), "every run with obstacles logs its smallest distance"
        assert obstacles[variant] == [
            f"{reached} of {len(mine)}: {reached / len(mine):.1%} ({low:.1%}-{high:.1%})",
            f"{NEO_SUCCESS_RATE:.1%}",
            f"{collisions} of {len(mine)}",
            f"{min(distances):.4f}",
            f"{np.median(distances):.4f}",
        ]
        assert int(table[variant]["collisions"]) == collisions and int(table[variant]["successes"]) == reached
        assert float(table[variant]["min_signed_distance"]) == pytest.approx(min(distances), rel=1e-5)
        assert float(table[variant]["median_min_signed_distance"]) == pytest.approx(np.median(distances), rel=1e-5)
        for r in mine:
            # A collision is a signed distance below zero, and a failure whatever else the run did.
            assert (r["failure_kind"] == "collision") == (r["min_signed_distance"] < 0)
            assert r["success"] == (r["failure_kind"] is None)
            if r["failure_kind"] == "collision":
                assert r["failure_message"].startswith("collision: ") and not r["strict_success"]
            if r["success"]:
                assert r["max_abs_final_task_error"] <= 0.02
    kinds = {v: {r["failure_kind"] for r in rows if r["variant"] == v} for v in VARIANTS}
    assert "collision" in kinds["tip_only"], "without avoidance some of these tasks collide"
    for variant in VARIANTS[1:]:
        assert "collision" not in kinds[variant], f"{variant} avoids every cylinder of these 5 tasks"
    text = (small_study / "summary.md").read_text()
    assert "NEO: the success rate Haviland and Corke (2021) report on 198 problems of another benchmark" in text
