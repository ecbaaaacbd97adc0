"""The whole-run part of ``roverarm-drake bench``: the solve_ivp yardstick solves the run's problem,
the targets are scored right on synthetic figures, and what makes a run fast leaves its outputs as
the plain computation gives them. No timing is asserted."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from roverarm_drake.apps.bench import YARDSTICK_TOLERANCE, long_arm_scenario
from roverarm_drake.apps.bench_floor import measure_floor
from roverarm_drake.apps.bench_report import evaluate_targets, whole_run_ratios, whole_run_targets
from roverarm_drake.apps.plain_loop import PlainClosedLoop, solve_with_scipy
from roverarm_drake.control.law import ControlWeights, singular_values
from roverarm_drake.model.kinematics import (
    configuration_rate_from_command,
    controls_from_rover_rates,
    end_effector_position,
    rear_axle_lateral_speed,
)
from roverarm_drake.run.builders import make_controller
from roverarm_drake.run.simulation import simulate
from roverarm_drake.scenario.schema import LimitsConfig, load_scenario


@pytest.fixture(scope="module")
def paper_run():
    return simulate(load_scenario("paper"), name="paper")


@pytest.mark.parametrize("which", ["paper", "long_arm"])
def test_solve_ivp_yardstick_ends_where_the_diagram_ends(which, paper_run):
    scenario = load_scenario("paper") if which == "paper" else long_arm_scenario()
    run = paper_run if which == "paper" else simulate(scenario, name=which)
    assert run.success
    times, states, evaluations = solve_with_scipy(scenario)
    np.testing.assert_array_equal(times, run.times)
    # Two integrators at the same tolerance: the same problem to well within it.
    np.testing.assert_allclose(states[-1], run.signals["configuration"][-1], rtol=0, atol=YARDSTICK_TOLERANCE)
    np.testing.assert_allclose(states, run.signals["configuration"], rtol=0, atol=10 * YARDSTICK_TOLERANCE)
    assert evaluations > 3 * scenario.simulation_duration / scenario.simulator_config.max_step_size


def test_long_arm_is_square_and_reaches_its_targets():
    scenario = long_arm_scenario()
    assert scenario.geometry.num_links == 20 and len(scenario.tasks) == 20
    run = simulate(scenario)
    assert run.success and run.final_time == pytest.approx(2.0, abs=1e-12)
    assert np.min(run.signals["singularity_measure"]) > 1e-3


def _figure(value: float, unit: str = "s") -> dict:
    return {"median": value, "min": value, "max": value, "unit": unit}


def _run(scenario: str, diagram: float, yardstick: float, evaluations: int, isolated_us: float) -> dict:
    return {
        "scenario": scenario,
        "num_links": 2 if scenario == "paper" else 20,
        "diagram": _figure(diagram),
        "solve_ivp": _figure(yardstick),
        "num_derivative_evaluations": evaluations,
        "isolated_derivative": _figure(isolated_us, "us"),
    }


def test_whole_run_targets_on_synthetic_figures():
    runs = [_run("paper", 0.039, 0.040, 1000, 19.6), _run("long_arm_20", 0.050, 0.049, 600, 60.0)]
    ratios = whole_run_ratios(runs[0])
    assert ratios["diagram_over_solve_ivp"] == pytest.approx(0.975, rel=1e-12)
    assert ratios["per_evaluation_us"] == pytest.approx(39.0, rel=1e-12)
    assert ratios["per_evaluation_over_isolated"] == pytest.approx(39.0 / 19.6, rel=1e-12)
    met = {target.name: target.met for target in whole_run_targets(runs)}
    assert met == {
        "paper_run_vs_solve_ivp": True,
        "paper_run_per_evaluation": True,
        "long_arm_20_run_vs_solve_ivp": False,
    }
    runs[0] = _run("paper", 0.041, 0.040, 1000, 20.4)  # 1.025x; 41 us per evaluation, 2.01x
    met = {target.name: target.met for target in whole_run_targets(runs)}
    assert not met["paper_run_vs_solve_ivp"] and not met["paper_run_per_evaluation"]


def test_the_floor_of_a_run_is_its_evaluations_at_the_floor_plus_the_plain_math_and_its_python_log_reads():
    run = _run("paper", 0.080, 0.040, 1000, 30.0)
    run["floor"] = {
        "evaluation": _figure(10.0, "us"),
        "plain_evaluation": _figure(20.0, "us"),
        "python_port": _figure(2.0, "us"),
        "diagnostics_math": _figure(9.0, "us"),
        "python_loggers": 5,
        "log_samples": 301,
    }
    ratios = whole_run_ratios(run)
    # 1000 x (10 + 20) us + 301 x (5 x 2 + 9) us = 35.719 ms, over the yardstick's 40 ms.
    assert ratios["floor_ms"] == pytest.approx(35.719, rel=1e-12)
    assert ratios["floor_over_solve_ivp"] == pytest.approx(35.719 / 40.0, rel=1e-12)
    (target,) = [t for t in whole_run_targets([run]) if t.name == "paper_run_vs_solve_ivp"]
    assert not target.met and target.measured.endswith("0.89x")


def test_the_floor_diagram_costs_something_per_evaluation_and_per_python_port():
    samples = [(0.1 * k, np.full(5, 0.01 * k)) for k in range(4)]
    figures = measure_floor(5, 4, 4, samples, repeats=3, batch_seconds=0.002)
    assert set(figures) == {"evaluation", "python_port"}
    assert figures["evaluation"].median > 0 and figures["python_port"].median >= 0
    assert figures["evaluation"].unit == figures["python_port"].unit == "us"


def test_a_bench_json_without_whole_runs_gets_no_whole_run_targets():
    data = {
        "controller_step": [],
        "closed_loop_derivative": {"figures": {"diagram": {"median": 30.0}, "plain": {"median": 16.0}}},
        "multibody": {"real_time_factor": {"median": 5.2}, "time_step": 1e-3, "success": True},
        "sweep": {"parallel": {"median": 29.0}, "serial": {"median": 16.0}, "workers": 2},
    }
    names = {target.name for target in evaluate_targets({**data, "controller_step": _steps()})}
    assert not any("run" in name for name in names)


def _steps() -> list[dict]:
    def figure(value: float) -> dict:
        return _figure(value, "us")

    values = {"pure_solve": 12.0, "port_evaluation": 20.0, "input_update_only": 1.5}
    values |= {"qp_unconstrained": 24.0, "qp_bounded": 70.0}
    return [{"num_links": 2, "figures": {name: figure(v) for name, v in values.items()}}]


def test_logged_outputs_equal_the_plain_computation_at_every_sample(paper_run):
    """What the run logs, sample by sample, against the control law and the kinematics on the logged
    ``q`` and ``t`` alone (numpy's SVD and determinant): the loggers, the reuse of the last solve
    and the controller's memory leave every value as the plain computation gives it."""
    scenario = paper_run.scenario
    plain = PlainClosedLoop(scenario)
    law, geometry = plain.law, scenario.geometry
    tau = scenario.motion.duration
    signals, times = paper_run.signals, paper_run.times
    held_steering = None
    for k, (time, q) in enumerate(zip(times, signals["configuration"], strict=True)):
        desired, rate = plain.motion.at(plain.start, time)
        # A log sample at tau comes before the event that ends the motion: it still sees its rate.
        solution = law.solve(q, desired, rate if time <= tau else 0 * rate, plain.weights)
        phi = q[geometry.layout.heading]
        speed, steering = controls_from_rover_rates(phi, solution.configuration_rate, geometry.rover_length)
        if time > tau:
            # At rest after the motion, the steering angle is the one remembered from tau.
            assert speed == 0.0
            steering = held_steering
        elif abs(time - tau) < 1e-12:
            held_steering = steering
        command = np.array([speed, steering, *solution.configuration_rate[3:]])
        jacobian = law.jacobian(q)
        expected = {
            "command": command,
            "desired_task": desired,
            "task": law.task_vector(q),
            "end_effector_position": end_effector_position(q, geometry),
            "rear_axle_lateral_speed": [
                rear_axle_lateral_speed(
                    phi,
                    configuration_rate_from_command(phi, command, geometry.rover_length),
                    geometry.rover_length,
                )
            ],
            "nonholonomic_residual": [jacobian[0] @ solution.configuration_rate],
            "jacobian_determinant": [np.linalg.det(jacobian)],
            "singularity_measure": [np.linalg.svd(jacobian, compute_uv=False)[-1]],
            "damping": [0.0],
            "limit_scaling": [1.0, 0.0],
            "active_phase": [0.0],
        }
        for name, value in expected.items():
            np.testing.assert_allclose(signals[name][k], value, rtol=0, atol=1e-12, err_msg=f"{name} at t = {time}")
    assert held_steering is not None


def test_singular_values_equal_numpys():
    rng = np.random.default_rng(3)
    for shape in ((5, 5), (4, 5), (23, 23)):
        matrix = rng.standard_normal(shape)
        np.testing.assert_allclose(singular_values(matrix), np.linalg.svd(matrix, compute_uv=False), rtol=1e-13, atol=0)


def test_controller_contexts_do_not_share_a_solve(paper_run):
    """The controller reuses its last solve only for the same arguments: two contexts with different
    inputs, evaluated in turn, and a weight change on a live context each get their own command."""
    scenario = paper_run.scenario
    controller = make_controller(scenario)
    fresh = make_controller(scenario)
    contexts = [controller.CreateDefaultContext() for _ in range(2)]
    plain = PlainClosedLoop(scenario)
    desired, rate = plain.motion.at(plain.start, 0.5)
    states = [paper_run.signals["configuration"][10], paper_run.signals["configuration"][40]]
    for context, q in zip(contexts, states, strict=True):
        controller.GetInputPort("configuration").FixValue(context, q)
        controller.GetInputPort("desired_task").FixValue(context, desired)
        controller.GetInputPort("desired_task_rate").FixValue(context, rate)

    def expected(q: np.ndarray, weights: ControlWeights) -> np.ndarray:
        context = fresh.CreateDefaultContext()
        fresh.set_weights(context, weights)
        fresh.GetInputPort("configuration").FixValue(context, q)
        fresh.GetInputPort("desired_task").FixValue(context, desired)
        fresh.GetInputPort("desired_task_rate").FixValue(context, rate)
        return fresh.GetOutputPort("command").Eval(context)

    command = controller.GetOutputPort("command")
    weights = plain.weights
    for _ in range(2):
        for context, q in zip(contexts, states, strict=True):
            np.testing.assert_array_equal(command.Eval(context), expected(q, weights))
    # The same inputs with other gains: a new solve, not the last one.
    retuned = ControlWeights(weights.velocity, weights.task, 5 * weights.gains)
    controller.set_weights(contexts[0], retuned)
    np.testing.assert_array_equal(command.Eval(contexts[0]), expected(states[0], retuned))
    assert not np.array_equal(command.Eval(contexts[0]), command.Eval(contexts[1]))


def test_a_limit_that_never_binds_leaves_the_papers_run_as_it_is(paper_run):
    """A speed limit that never binds sends the paper's run through the limits' scaling: every logged
    command and configuration is the same."""
    scenario = paper_run.scenario
    assert scenario.limits is None
    loose = replace(scenario, limits=LimitsConfig(max_speed=1.0e6))
    general = simulate(loose, name="paper")
    assert general.completed and np.max(general.signals["limit_scaling"][:, 0]) == 1.0
    np.testing.assert_array_equal(general.times, paper_run.times)
    np.testing.assert_allclose(general.signals["command"], paper_run.signals["command"], rtol=0, atol=1e-12)
    np.testing.assert_allclose(general.signals["configuration"], paper_run.signals["configuration"], rtol=0, atol=1e-12)
