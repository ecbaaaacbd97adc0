"""Sweep specs, draws and the report's statistics: no Dask, few simulations."""

from __future__ import annotations

import json
import math
import re
import sqlite3

import numpy as np
import pytest
from pydrake.common.yaml import yaml_dump_typed, yaml_load

from roverarm_drake.apps.study.parsed import parse_scenario_once
from roverarm_drake.apps.study.reaching import reaching_parameters, reaching_task_at
from roverarm_drake.apps.study.report import summarize_variants, wilson_interval
from roverarm_drake.apps.study.runner import ROW_FIELDS, failure_kind, run_sample, time_to_target
from roverarm_drake.apps.study.sampling import grid_point, run_scenario_text
from roverarm_drake.apps.study.spec import SpecError, parse_spec
from roverarm_drake.apps.study.store import SweepStore
from roverarm_drake.scenario.schema import ScenarioError, parse_scenario

SPEC = """
base: paper
samples: 3
seed: 7
simulation_duration: 0.5
vary:
  motion.end_effector_target: {uniform: [[0.6, 0.7], [0.4, 0.5]]}
  feedback_gains: {choice: [[0, 0.1, 0.1, 0, 0], [0, 1, 1, 1, 1]]}
  limits.max_steering_angle: {grid: [0.5, 1.0]}
variants:
  dls: {}
  qp: {controller.solver: qp}
"""


def test_a_grid_multiplies_the_samples_and_every_variant_runs_each():
    spec = parse_spec(SPEC)
    assert (spec.samples, spec.grid_size, spec.num_samples, spec.num_runs) == (3, 2, 6, 12)
    assert list(spec.variants) == ["dls", "qp"] and spec.paired == ("dls", "qp")


def test_draws_are_reproducible_paired_and_inside_their_ranges():
    spec = parse_spec(SPEC)
    texts = {(k, v): run_scenario_text(spec, k, v) for k in range(spec.num_samples) for v in spec.variants}
    assert texts == {(k, v): run_scenario_text(spec, k, v) for k, v in texts}
    for (k, variant), (text, parameters) in texts.items():
        scenario = parse_scenario(text)
        x, y = scenario.motion.end_effector_target
        assert 0.6 <= x <= 0.7 and 0.4 <= y <= 0.5
        assert parameters["motion.end_effector_target"] == [x, y]
        assert scenario.limits.max_steering_angle == (0.5 if k % 2 == 0 else 1.0)
        assert scenario.controller.solver == variant
        assert scenario.simulation_duration == 0.5
    # Grid point 1 of a draw repeats its random draws (samples 0 and 1 are draw 0); another draw differs.
    first, second = texts[(0, "dls")][1], texts[(1, "dls")][1]
    assert first["motion.end_effector_target"] == second["motion.end_effector_target"]
    assert texts[(2, "dls")][1]["motion.end_effector_target"] != first["motion.end_effector_target"]
    # Another seed draws other values.
    other = parse_spec(SPEC.replace("seed: 7", "seed: 8"))
    assert run_scenario_text(other, 0, "dls")[1] != first
    assert other.fingerprint() != spec.fingerprint()
    assert parse_spec(SPEC.replace("samples: 3", "samples: 5")).fingerprint() == spec.fingerprint()


def test_raising_samples_on_a_grid_only_adds_runs():
    # Stored with samples: 2, resumed with samples: 3 (the same fingerprint, so the same folder): every
    # stored sample index keeps its parameters, and the new indices are the third draw at each grid point.
    two, three = parse_spec(SPEC.replace("samples: 3", "samples: 2")), parse_spec(SPEC)
    assert two.fingerprint() == three.fingerprint()
    before = [run_scenario_text(two, k, "dls")[1] for k in range(two.num_samples)]
    after = [run_scenario_text(three, k, "dls")[1] for k in range(three.num_samples)]
    assert after[: len(before)] == before
    key = json.dumps
    assert len({key(p, sort_keys=True) for p in after}) == len(after) == 6  # no parameter set twice
    assert [p["limits.max_steering_angle"] for p in after[4:]] == [0.5, 1.0]


def test_a_grid_point_is_found_without_listing_the_grid():
    # A 1000 x 1000 grid (1e6 points): sample k is grid point k, the last key varying fastest.
    speeds = ", ".join(str(k / 1000) for k in range(1, 1001))
    accuracies = ", ".join(f"{k}.0e-9" for k in range(1, 1001))
    spec = parse_spec(
        f"base: paper\nsamples: 1\nvary:\n  limits.max_speed: {{grid: [{speeds}]}}\n"
        f"  simulator_config.accuracy: {{grid: [{accuracies}]}}\n"
    )
    assert spec.num_samples == 1_000_000
    assert grid_point(spec, 999_999) == {"limits.max_speed": 1.0, "simulator_config.accuracy": 1.0e-6}
    assert grid_point(spec, 1) == {"limits.max_speed": 0.001, "simulator_config.accuracy": 2.0e-9}
    assert grid_point(spec, 1000) == {"limits.max_speed": 0.002, "simulator_config.accuracy": 1.0e-9}


def test_reaching_tasks_depend_only_on_seed_and_index():
    first = [reaching_task_at(0, k)[1] for k in range(4)]
    assert first == [reaching_task_at(0, k)[1] for k in range(4)]
    assert len(set(first)) == 4
    assert reaching_task_at(1, 0)[1] != first[0]
    assert all(1 <= parse_scenario(text).geometry.num_links <= 3 for text in first)


@pytest.mark.parametrize(
    ("replace", "by", "field"),
    [
        ("motion.end_effector_target: {uniform", "motion.end_efector_target: {uniform", "motion.end_efector_target"),
        ("limits.max_steering_angle: {grid", "limits.steering: {grid", "limits.steering"),
        ("samples: 3", "samples: 0", "samples"),
        ("samples: 3", "samples: -2", "samples"),
        ("samples: 3", "samples: 1000000000", "samples: 1000000000 samples x 2 grid points x 2 variants"),
        ("feedback_gains: {choice: [[0, 0.1, 0.1, 0, 0],", "feedback_gains: {choice: [[0, 0.1, 0.1, 0],", "5 entries"),
        ("[[0.6, 0.7], [0.4, 0.5]]", "[[0.6, 0.7], [0.4, 0.5], [0, 1]]", "motion.end_effector_target"),
        ("{grid: [0.5, 1.0]}", "{grid: [0.5, fast]}", "limits.max_steering_angle"),
        ("qp: {controller.solver: qp}", "qp: {controller.solver: [qp]}", "controller.solver"),
        ("qp: {controller.solver: qp}", "qp: {controller.solvr: qp}", "controller.solvr"),
        ("{grid: [0.5, 1.0]}", "{normal: [0.5, 1.0]}", "uniform"),
        ("base: paper", "base: no_such_scenario", "base"),
        ("seed: 7", "seed: 7\nsamplez: 3", "samplez"),
    ],
)
def test_bad_specs_are_refused_with_one_line_naming_the_field(replace, by, field):
    assert replace in SPEC
    with pytest.raises(SpecError) as caught:
        parse_spec(SPEC.replace(replace, by))
    message = str(caught.value)
    assert field in message and "\n" not in message


def test_uniform_does_not_fit_a_string_key():
    with pytest.raises(SpecError, match=r"controller\.solver.*choice or grid"):
        parse_spec("base: paper\nsamples: 2\nvary:\n  controller.solver: {uniform: [0, 1]}\n")


def test_an_invalid_drawn_scenario_is_a_row_not_a_crash():
    spec = parse_spec(
        "base: paper\nsamples: 1\nsimulation_duration: 0.1\nvary:\n  robot.link_lengths: {grid: [[0.1, -0.1]]}\n"
    )
    row = run_sample(spec, 0, "base")
    assert row["failure_kind"] == "invalid" and not row["success"]
    assert "robot.link_lengths" in row["failure_message"]
    assert row["parameters"] == {"robot.link_lengths": [0.1, -0.1]}


def test_a_stalled_run_stops_at_the_step_limit():
    spec = parse_spec("base: paper\nsamples: 1\nmax_steps: 20\n")
    row = run_sample(spec, 0, "base")
    assert row["failure_kind"] == "step limit" and row["num_steps"] == 20 and row["final_time"] < 3.0


def test_a_run_row_holds_what_its_simulation_gives():
    spec = parse_spec("base: paper\nsamples: 1\n")
    row = run_sample(spec, 0, "base")
    assert row["success"] and row["failure_kind"] is None
    assert row["max_abs_final_task_error"] <= 1e-3 and len(row["final_task_errors"]) == 4
    # The paper's motion reaches its targets at tau = 1 s and holds them.
    assert 0.0 < row["time_to_target"] <= 3.0
    assert row["max_abs_no_slip_residual"] < 1e-9 and row["max_slip_ratio"] is None
    assert row["final_time"] == pytest.approx(3.0, abs=1e-12) and row["num_steps"] > 0


def test_success_is_the_spec_s_tolerance_at_the_end_of_a_completed_run():
    # 0.6 s of the paper's 1 s motion: the run completes, its tip some centimetres from the target,
    # which the run's own verdict (1 mm) calls not reached.
    short = "base: paper\nsamples: 1\nsimulation_duration: 0.6\n"
    wide, tight = (run_sample(parse_spec(short + f"tolerance: {t}\n"), 0, "base") for t in (0.5, 1e-3))
    assert 1e-2 < wide["max_abs_final_task_error"] < 0.5 and wide["final_time"] == pytest.approx(0.6, abs=1e-12)
    assert wide["success"] and wide["failure_kind"] is None and wide["time_to_target"] is not None
    assert not tight["success"] and tight["failure_kind"] == "not reached"
    assert tight["max_abs_final_task_error"] == wide["max_abs_final_task_error"]


def test_time_to_target_is_when_the_errors_enter_the_tolerance_for_good():
    times = np.arange(6) * 0.5
    errors = np.array([[1.0, 0.0], [0.0, 0.0], [0.0, 2.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0]])
    assert time_to_target(times, errors, 0.5) == 1.5
    assert time_to_target(times, np.zeros((6, 2)), 0.5) == 0.0
    assert time_to_target(times, errors[::-1], 0.5) is None


def test_failure_kinds_drop_times_and_numbers():
    assert failure_kind("stopped at t = 0.41 s: singular Jacobian (det J = 1e-9)") == "singular Jacobian"
    stalled = 'stopped at t = 0.4 s: Simulator stopped at time 0.4 because System failed with message: "step limit: 9"'
    assert failure_kind(stalled) == "step limit"
    tipped = "stopped at t = 1.3 s: the rover tipped over at t = 1.3 s: chassis pitch 47 deg exceeds (45 deg)"
    assert failure_kind(tipped) == "the rover tipped over"
    assert failure_kind("no rates satisfy the limits at q = [ 0.1 -0.2]") == "no rates satisfy the limits"
    assert failure_kind("not reached") == "not reached" and failure_kind("invalid") == "invalid"


@pytest.mark.parametrize(("successes", "runs"), [(0, 10), (5, 10), (37, 50), (50, 50)])
def test_wilson_interval_matches_its_formula(successes, runs):
    z = 1.959963984540054
    p = successes / runs
    centre = (p + z * z / (2 * runs)) / (1 + z * z / runs)
    half = z * math.sqrt(p * (1 - p) / runs + z * z / (4 * runs * runs)) / (1 + z * z / runs)
    low, high = wilson_interval(successes, runs)
    assert low == pytest.approx(max(0.0, centre - half), abs=1e-9)
    assert high == pytest.approx(min(1.0, centre + half), abs=1e-9)


def test_variant_summary_counts_rates_times_and_failure_kinds():
    spec = parse_spec(SPEC)
    rows = [
        {"sample": 0, "variant": "dls", "success": True, "time_to_target": 1.0, "failure_kind": None},
        {"sample": 1, "variant": "dls", "success": True, "time_to_target": 2.0, "failure_kind": None},
        {"sample": 2, "variant": "dls", "success": False, "time_to_target": None, "failure_kind": "invalid"},
        {"sample": 0, "variant": "qp", "success": False, "time_to_target": None, "failure_kind": "step limit"},
    ]
    dls, qp = summarize_variants(spec, rows)
    assert (dls.runs, dls.successes, dls.median_time, dls.failures) == (3, 2, 1.5, {"invalid": 1})
    assert dls.p95_time == pytest.approx(1.95, abs=1e-12)
    assert (qp.runs, qp.successes, qp.median_time, qp.failures) == (1, 0, None, {"step limit": 1})


def test_the_shipped_specs_load():
    from .conftest import REPO

    for name in ("reaching_success", "multibody_reaching"):
        text = (REPO / "sims" / "sweeps" / f"{name}.yaml").read_text()
        spec = parse_spec(text)
        assert spec.generator == "reaching" and yaml_load(data=text)["samples"] == spec.samples
    assert parse_spec((REPO / "sims" / "sweeps" / "reaching_success.yaml").read_text()).num_runs == 2000


def test_a_text_parsed_once_gives_what_a_fresh_parse_gives_and_a_copy_to_each_caller():
    text = reaching_task_at(0, 1, 1.0)[1]
    first = parse_scenario_once(text)
    assert yaml_dump_typed(first) == yaml_dump_typed(parse_scenario(text))
    first.initial_configuration[0] += 1.0  # a caller's change stays its own
    second = parse_scenario_once(text)
    assert second.initial_configuration[0] == parse_scenario(text).initial_configuration[0]
    assert yaml_dump_typed(second) == yaml_dump_typed(parse_scenario(text))
    bad = re.sub(r"rover_length: [0-9.e-]+", "rover_length: -1.0", text)
    for _ in range(2):  # a refusal is raised each time, not kept
        with pytest.raises(ScenarioError, match=r"robot\.rover_length: must be a finite number > 0"):
            parse_scenario_once(bad)


def test_a_reaching_run_without_overrides_runs_the_generator_s_text():
    spec = parse_spec("generator: reaching\nsamples: 3\nseed: 5\nsimulation_duration: 0.5\n")
    for sample in range(3):
        text, parameters = run_scenario_text(spec, sample, "base")
        task, generated = reaching_task_at(5, sample, 0.5)
        assert text == generated and parameters == reaching_parameters(task)
        assert parse_scenario(text).simulation_duration == 0.5


def test_the_stores_json_columns_are_strict_json(tmp_path):
    """A run whose final errors are not finite is stored as JSON that jq and JSON.parse read (null)."""

    def refuse(constant: str) -> None:
        raise ValueError(f"not strict JSON: {constant}")

    store = SweepStore(tmp_path, "fingerprint", "samples: 1\n")
    row = dict.fromkeys(ROW_FIELDS) | {"sample": 0, "variant": "dls", "success": False}
    row |= {"parameters": {"limits.max_speed": math.inf}, "final_task_errors": [math.nan, -math.inf, 0.5]}
    store.add(row)
    (stored,) = store.rows()
    store.close()
    assert stored["parameters"] == {"limits.max_speed": None}
    assert stored["final_task_errors"] == [None, None, 0.5]
    with sqlite3.connect(tmp_path / "sweep.sqlite") as connection:
        texts = connection.execute("SELECT parameters, final_task_errors FROM runs").fetchone()
    parsed = [json.loads(text, parse_constant=refuse) for text in texts]
    assert parsed == [{"limits.max_speed": None}, [None, None, 0.5]]


def test_a_slow_block_is_a_pace_that_needs_over_100_times_the_steps_left():
    from roverarm_drake.run.simulation import STALL_BLOCKS, STALL_FACTOR, STALL_WINDOW, _slow_block

    # 50 steps advanced 1e-4 s: the 2 s left need 1e6 steps, over 100 times the 800 left.
    assert (STALL_WINDOW, STALL_FACTOR, STALL_BLOCKS) == (50, 100, 3)
    reason = _slow_block(1.0001, 1.0, 3.0001, 200, 1000)
    assert reason.startswith("stalled: 3 blocks of 50 integrator steps in a row") and "1e+06 steps" in reason
    # 100 times the 800 steps left is 80,000 steps for 2 s: 1.3 ms a block needs 76,923 (not slow), 1.2 ms 83,333.
    assert _slow_block(1.0013, 1.0, 3.0013, 200, 1000) is None
    assert "8.3e+04 steps" in _slow_block(1.0012, 1.0, 3.0012, 200, 1000)
    assert "endless" in _slow_block(1.0, 1.0, 3.0, 200, 1000)
    assert _slow_block(3.0, 2.9999, 3.0, 200, 1000) is None  # at its end: nothing left to stall


def test_a_run_whose_step_size_collapses_stops_as_stalled_and_the_table_says_so():
    # Reaching task 2 under the QP: its square J turns singular at once, the steps collapse to about 1e-6 s
    # by t = 0.012 s, and the run stops at step 200 (three slow blocks of 50), far short of max_steps.
    spec = parse_spec(
        "generator: reaching\nsamples: 3\nmax_steps: 1000\nvariants:\n"
        "  qp: {controller.solver: qp}\n"
        "  dls_robust: {controller.singularity_robust: {threshold: 0.02, max_damping: 1.0e-3}}\n"
        "  dls: {}\n"
    )
    stalled = run_sample(spec, 2, "qp")
    assert stalled["failure_kind"] == "stalled" and not stalled["success"]
    assert stalled["num_steps"] == 200 and stalled["final_time"] < 0.2
    assert re.search(r"the last one advanced [0-9.e-]+ s: at that pace", stalled["failure_message"])
    # Task 0 under damping slows near the singularity (steps of 5e-4 s) and recovers: not a stall.
    slowed = run_sample(spec, 0, "dls_robust")
    assert slowed["failure_kind"] != "stalled" and slowed["final_time"] == pytest.approx(3.0, abs=1e-12)
    # Task 2 under dls slows for one block towards its singular J, and stops there for that reason.
    assert run_sample(spec, 2, "dls")["failure_kind"] == "singular Jacobian"
    (summary,) = [s for s in summarize_variants(spec, [stalled]) if s.runs]
    assert summary.failures == {"stalled": 1}
