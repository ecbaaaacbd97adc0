"""``roverarm-drake bench``: it runs and writes well-formed outputs; what it compares is the same computation.

No test here looks at a timing value beyond its being a positive number.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from roverarm_drake.apps.bench import LINK_COUNTS, BenchSettings, controller_case
from roverarm_drake.apps.bench_report import (
    controller_ratios,
    evaluate_targets,
    memory_target,
    obstacle_ratios,
    obstacle_target,
    solver_cost_lines,
    solver_cost_target,
)
from roverarm_drake.apps.plain_loop import PlainClosedLoop
from roverarm_drake.apps.study.reaching import random_reaching_scenarios
from roverarm_drake.apps.timing import Candidate, Figure, time_candidates
from roverarm_drake.run.builders import make_kinematic_diagram
from roverarm_drake.scenario.schema import load_scenario, parse_scenario

from .conftest import REPO


def _figures(value: object, path: str = ""):
    """Every figure dict (one with a ``median``) inside ``value``, with where it is."""
    if isinstance(value, dict):
        if "median" in value:
            yield path, value
        else:
            for key, item in value.items():
                yield from _figures(item, f"{path}.{key}")
    elif isinstance(value, list):
        for k, item in enumerate(value):
            yield from _figures(item, f"{path}[{k}]")


@pytest.fixture(scope="module")
def quick_bench(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("bench")
    environment = {**os.environ, "PYTHONPATH": os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")])}
    completed = subprocess.run(
        [sys.executable, "-m", "roverarm_drake", "bench", "--out", str(folder), "--quick"],
        capture_output=True,
        text=True,
        timeout=300,
        env=environment,
    )
    assert completed.returncode == 0, completed.stderr
    assert "| target | measured | met |" in completed.stdout
    return folder


def test_quick_bench_writes_well_formed_json(quick_bench):
    data = json.loads((quick_bench / "bench.json").read_text())
    assert set(data) >= {
        "machine",
        "settings",
        "controller_step",
        "solver_cost",
        "closed_loop_derivative",
        "paper_simulations",
        "whole_runs",
        "multibody",
        "sweep",
        "targets",
    }
    machine = data["machine"]
    assert machine["cpu_count"] == os.cpu_count()
    assert {"python", "drake", "numpy"} <= set(machine)
    assert Path(machine["package"]) == REPO / "roverarm_drake", "the bench measured another tree"
    assert data["settings"]["quick"] is True

    figures = list(_figures(data))
    assert len(figures) > 30
    for where, figure in figures:
        assert figure["unit"], where
        # A timing is there and finite; its size is the machine's (a loaded one may drive a difference to 0).
        assert all(math.isfinite(figure[key]) for key in ("min", "median", "max")), where
        assert figure["min"] <= figure["median"] <= figure["max"], where
        assert figure["repeats"] >= 1 and figure["batch"] >= 1, where

    assert [step["num_links"] for step in data["controller_step"]] == list(LINK_COUNTS)
    for step in data["controller_step"]:
        assert set(step["figures"]) >= {"pure_solve", "port_evaluation", "qp_unconstrained", "qp_bounded"}
        assert all(isinstance(name, str) and name for name in step["qp_solvers"].values())
        assert all(math.isfinite(ratio) for key, ratio in step["ratios"].items() if not key.endswith("_us"))
    cost = data["solver_cost"]  # the controller's qp against its dls, on the same states, and the plain QP
    assert cost["scenario"] == "limits_qp" and cost["states"] == 16
    assert set(cost["figures"]) == {
        f"{solver}_{case}" for solver in ("dls", "qp", "qp_plain") for case in ("steering_limit", "no_steering_limit")
    }
    assert all(0 <= difference <= 1e-3 for difference in cost["qp_max_abs_rate_difference_to_plain"].values())
    assert all(math.isfinite(ratio) and ratio > 0 for ratio in cost["ratios"].values())
    loop = data["closed_loop_derivative"]
    assert loop["max_abs_difference"] <= 1e-12 and math.isfinite(loop["ratio_diagram_over_plain"])
    assert [run["scenario"] for run in data["paper_simulations"]] == ["paper", "paper_euler"]
    for run in data["paper_simulations"]:
        assert run["success"] and run["num_steps"] > 0 and run["num_derivative_evaluations"] >= run["num_steps"]
    assert [run["scenario"] for run in data["whole_runs"]] == ["paper", "long_arm_20"]
    for run in data["whole_runs"]:
        assert run["final_state_difference"] <= 1e-6 and run["solve_ivp_evaluations"] > 0
        assert run["num_derivative_evaluations"] >= run["num_steps"] > 0
        assert math.isfinite(run["ratios"]["per_evaluation_us"])
        logging = run["logging"]  # the same diagram logging every signal, the configuration, nothing
        assert set(logging) == {"all", "configuration", "none"} and math.isfinite(run["ratios"]["logging_share"])
        # Logging the configuration ends a step at every sample, as logging every signal does: the same steps.
        assert logging["all"]["num_steps"] == logging["configuration"]["num_steps"] == run["num_steps"]
        assert 0 < logging["none"]["num_steps"] <= run["num_steps"]
        floor = run["floor"]  # the empty-calc diagram, the plain math, and the loggers of Python ports
        assert floor["log_samples"] == round(run["simulated_time"] / 0.01) + 1  # both log every 0.01 s
        assert floor["python_loggers"] == 5 and math.isfinite(run["ratios"]["floor_ms"])
    multibody = data["multibody"]
    assert multibody["success"] and multibody["time_step"] == 1e-3 and multibody["num_steps"] > 0
    for key in ("controller_1khz", "diff_drive"):  # the other multibody runs, with their own plant step
        assert multibody[key]["success"] and multibody[key]["time_step"] == 1e-3, key
    assert multibody["plant_block"]["simulated_time"] > 0 and multibody["step_time"]["unit"] == "ms"
    model_arm = multibody["model_arm"]  # the Panda on the differential drive, or why it was not measured
    assert model_arm.get("skipped") or (model_arm["success"] and model_arm["step_time"]["unit"] == "ms")
    obstacles = data["obstacles"]  # the distance path of obstacle_course, at states with a row active
    assert obstacles["scenario"] == "obstacle_course" and min(obstacles["rows"]) >= 1
    assert set(obstacles["figures"]) == {"with_obstacles", "distance_rows", "without_obstacles"}
    assert set(obstacles["ratios"]) == {"extra_over_controller", "distance_rows_over_controller"}
    assert "obstacles" in {target["name"] for target in data["targets"]}
    model_arm = data["model_arm"]  # TIAGo against the paper, in the same run (skipped without its package)
    assert model_arm["scenario"] == "tiago_reach"
    if "skipped" not in model_arm:
        assert set(model_arm["controller_evaluation"]) == {"paper", "model_arm"}
        assert model_arm["num_joints"] == 8 and model_arm["tip_task"] == "pose"
        assert model_arm["model_arm_simulated_time"] > 0 and model_arm["model_arm_steps"] > 0
        assert all(math.isfinite(ratio) and ratio > 0 for ratio in model_arm["ratios"].values())
    sweep = data["sweep"]
    assert sweep["count"] == BenchSettings.quick_settings().sweep_count
    assert 0 <= sweep["targets_reached"] <= sweep["completed"] <= sweep["count"]
    assert sweep["same_outcomes_serial_and_parallel"] and sweep["speed_up"] > 0
    memory = sweep["memory"]
    assert memory["rows"] == memory["runs_per_worker"] * sweep["workers"] and memory["lost"] == 0
    assert memory["budget_mb"] == BenchSettings.quick_settings().sweep_memory_budget_mb and memory["replacements"] >= 0
    assert len(memory["rss_at_start_mb"]) == len(memory["rss_at_end_mb"]) == sweep["workers"]
    assert len(memory["worker_rss_at_start_mb"]) == len(memory["worker_rss_at_end_mb"]) == sweep["workers"]
    assert memory["largest_rss_after_a_run_mb"] > 0
    assert {target["name"] for target in data["targets"]} == {
        "closed_loop",
        "port_overhead_n2",
        "paper_run_vs_solve_ivp",
        "paper_run_per_evaluation",
        "long_arm_20_run_vs_solve_ivp",
        "port_n20",
        "vs_bounded_qp",
        "qp_over_dls",
        "obstacles",
        "multibody",
        "multibody_overhead",
        "multibody_controller_1khz",
        "multibody_diff_drive",
        "multibody_model_arm",
        "model_arm_controller",
        "model_arm_run",
        "sweep",
        "sweep_dask_cost",
        "sweep_memory",
    }
    assert all(target["met"] in (True, False, None) and target["measured"] for target in data["targets"])


def test_quick_bench_draws_the_plot_and_writes_the_table(quick_bench):
    plot = quick_bench / "controller_step_vs_n.png"
    assert plot.stat().st_size > 10_000
    assert plot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    table = (quick_bench / "bench.md").read_text()
    assert "| n | pure solve | port evaluation |" in table
    if "skipped" not in json.loads((quick_bench / "bench.json").read_text())["model_arm"]:
        assert "| controller evaluation, command port (µs) |" in table


@pytest.mark.parametrize("time", [0.0, 0.5, 1.0, 2.5])
def test_plain_function_equals_the_diagram_derivative(time):
    scenario = load_scenario("paper")
    diagram = make_kinematic_diagram(scenario).diagram
    context = diagram.CreateDefaultContext()
    plain = PlainClosedLoop(scenario)
    rng = np.random.default_rng(7)
    start = np.asarray(scenario.initial_configuration, float)
    for x in (start, start + 0.05 * rng.standard_normal(start.size)):
        context.SetTime(time)
        context.SetContinuousState(x)
        derivative = diagram.EvalTimeDerivatives(context).CopyToVector()
        np.testing.assert_allclose(plain.time_derivatives(time, x), derivative, rtol=0, atol=1e-12)


def test_plain_function_refuses_what_it_does_not_model():
    with pytest.raises(ValueError, match="no limits"):
        PlainClosedLoop(load_scenario("limits"))


def test_sweep_generator_is_reproducible_and_its_scenarios_validate():
    first = random_reaching_scenarios(6, seed=3)
    assert first == random_reaching_scenarios(6, seed=3)
    assert first != random_reaching_scenarios(6, seed=4)
    assert len(set(first)) == 6
    links = set()
    for text in first:
        scenario = parse_scenario(text)
        links.add(scenario.geometry.num_links)
        assert 1 <= scenario.geometry.num_links <= 3
        assert scenario.simulator_config.integration_scheme == "runge_kutta3"
    assert len(links) > 1


def test_controller_cases_are_square_and_far_from_singular():
    for n in LINK_COUNTS:
        case = controller_case(n)
        jacobian = case.law.jacobian(case.configurations[0])
        assert jacobian.shape == (n + 3, n + 3)
        assert np.linalg.svd(jacobian, compute_uv=False)[-1] > 1e-3


def test_time_candidates_give_positive_figures():
    figures = time_candidates(
        {"sum": Candidate(sum, [[1, 2], [3, 4]]), "abs": Candidate(abs, [-1.0])}, repeats=3, batch_seconds=1e-4
    )
    for figure in figures.values():
        assert figure.repeats == 3 and figure.batch >= 1 and 0 < figure.min <= figure.median <= figure.max
    assert figures["sum"].batch % 2 == 0
    assert Figure.from_samples([3.0, 1.0, 2.0], "us").as_dict()["median"] == 2.0


def _synthetic_step(n: int, pure: float, port: float, update: float, qp_bounded: float) -> dict:
    def figure(value: float) -> dict:
        return {"median": value, "min": value, "max": value, "unit": "us"}

    names = {"pure_solve": pure, "port_evaluation": port, "input_update_only": update}
    names |= {"qp_unconstrained": 2 * pure, "qp_bounded": qp_bounded}
    return {"num_links": n, "figures": {name: figure(value) for name, value in names.items()}}


def test_targets_score_the_port_net_of_the_input_change_and_the_qp_against_the_solve():
    steps = [_synthetic_step(2, 12.0, 23.0, 1.5, 61.0), _synthetic_step(20, 24.0, 36.0, 1.5, 250.0)]
    ratios = controller_ratios(steps[0])
    assert ratios["port_minus_pure_us"] == pytest.approx(11.0, abs=1e-12)
    assert ratios["port_net_minus_pure_us"] == pytest.approx(9.5, abs=1e-12)
    assert ratios["qp_bounded_over_pure"] == pytest.approx(61.0 / 12.0, rel=1e-12)
    data = {
        "controller_step": steps,
        "closed_loop_derivative": {"figures": {"diagram": {"median": 24.0}, "plain": {"median": 16.0}}},
        "multibody": {"real_time_factor": {"median": 5.2}, "time_step": 1e-3, "success": True},
        "sweep": {"parallel": {"median": 29.0}, "serial": {"median": 16.0}, "workers": 2},
    }
    met = {target.name: target.met for target in evaluate_targets(data)}
    assert met == {
        "closed_loop": True,  # 1.5x
        "port_overhead_n2": True,  # 9.5 us net, 11.0 as timed
        "port_n20": True,
        "vs_bounded_qp": True,  # 5.08x the pure solve at n = 2 (2.65x the port)
        "multibody": True,
        "sweep": True,  # 1.81x
    }
    steps[0] = _synthetic_step(2, 12.0, 23.0, 0.5, 59.0)  # 10.5 us net; 4.92x
    data["closed_loop_derivative"]["figures"]["diagram"]["median"] = 24.5  # 1.53x
    met = {target.name: target.met for target in evaluate_targets(data)}
    assert not met["port_overhead_n2"] and not met["vs_bounded_qp"] and not met["closed_loop"]


def _solver_cost(dls: float, qp: float, qp_no_steering: float) -> dict:
    def figure(value: float) -> dict:
        return {"median": value, "min": value, "max": value, "unit": "us"}

    medians = {"dls_steering_limit": dls, "qp_steering_limit": qp, "qp_plain_steering_limit": 6 * dls}
    medians |= {"dls_no_steering_limit": dls, "qp_no_steering_limit": qp_no_steering}
    medians |= {"qp_plain_no_steering_limit": 3 * dls}
    return {
        "scenario": "limits_qp",
        "states": 16,
        "figures": {name: figure(value) for name, value in medians.items()},
        "qp_max_abs_rate_difference_to_plain": {"steering_limit": 2e-5, "no_steering_limit": 6e-7},
    }


def test_the_qp_over_dls_target_holds_with_and_without_a_steering_limit():
    target = solver_cost_target(_solver_cost(40.0, 80.0, 120.0))  # 2x and 3x: both at most 3x
    assert target.met and target.measured == "2.00x with a steering limit, 3.00x without a steering limit"
    assert not solver_cost_target(_solver_cost(40.0, 80.0, 121.0)).met  # 3.03x without
    assert not solver_cost_target(_solver_cost(40.0, 121.0, 80.0)).met  # 3.03x with
    table = "\n".join(solver_cost_lines(_solver_cost(40.0, 80.0, 120.0)))
    row = "| with a steering limit | 40.0 (40.0-40.0) | 80.0 (80.0-80.0) | 2.00 | 240.0 (240.0-240.0) | 6.00 |"
    assert row in table


def _obstacles(with_obstacles: float, distance_rows: float, without: float) -> dict:
    def figure(median: float) -> dict:
        return {"median": median, "min": median, "max": median, "unit": "us", "repeats": 1, "batch": 1}

    figures = {"with_obstacles": with_obstacles, "distance_rows": distance_rows, "without_obstacles": without}
    return {"scenario": "obstacle_course", "figures": {key: figure(value) for key, value in figures.items()}}


def test_the_obstacle_target_scores_the_extra_cost_against_the_controller_without_obstacles():
    ratios = obstacle_ratios(_obstacles(300.0, 150.0, 100.0))  # 200 µs above 100 µs
    assert ratios["extra_over_controller"] == pytest.approx(2.0, rel=1e-12)
    assert ratios["distance_rows_over_controller"] == pytest.approx(1.5, rel=1e-12)
    target = obstacle_target(_obstacles(300.0, 150.0, 100.0))
    assert target.met and target.measured.startswith("2.00x (200.0 µs above 100.0 µs")
    assert not obstacle_target(_obstacles(301.0, 150.0, 100.0)).met  # 2.01x


def _memory(peak: float, end: float, lost: int = 0, budget: float = 800.0, worker_end: float = 182.0) -> dict:
    return {
        "runs_per_worker": 500,
        "rss_at_start_mb": [440.0, 390.0],
        "rss_at_end_mb": [end, 450.0],
        "worker_rss_at_start_mb": [180.0, 178.0],
        "worker_rss_at_end_mb": [worker_end, 179.0],
        "budget_mb": budget,
        "largest_rss_after_a_run_mb": peak,
        "replacements": 3,
        "lost": lost,
    }


@pytest.mark.parametrize(
    ("memory", "met"),
    [
        (_memory(peak=802.0, end=610.0), True),  # one run past the budget, then replaced
        (_memory(peak=790.0, end=790.0), True),
        (_memory(peak=841.0, end=610.0), False),  # 5.1 % past the budget: the replacement came too late
        (_memory(peak=802.0, end=801.0), False),  # over the budget at the end
        (_memory(peak=700.0, end=610.0, lost=1), False),
        (_memory(peak=700.0, end=610.0, worker_end=188.0), True),  # the worker process 4.4 % up
        (_memory(peak=700.0, end=610.0, worker_end=190.0), False),  # 5.6 %: the worker itself grows
    ],
)
def test_worker_memory_is_flat_when_bounded_by_the_budget(memory, met):
    assert memory_target(memory).met is met


def test_worker_memory_without_a_budget_is_flat_at_5_percent_growth():
    flat = {"runs_per_worker": 1000, "rss_at_end_mb": [460.0, 400.0], "largest_growth_fraction": 0.045}
    assert memory_target(flat).met is True
    assert memory_target({**flat, "largest_growth_fraction": 5.77}).met is False
