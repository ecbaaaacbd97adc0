"""One solver interface: every solver takes the same inputs, none drops a setting silently."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from roverarm_drake.control.law import ConfigurationControlLaw, SingularityRobustness
from roverarm_drake.control.solvers import SOLVERS, RateProblem
from roverarm_drake.model.limits import RateLimits
from roverarm_drake.run.plan import make_control_plan
from roverarm_drake.scenario.schema import ScenarioError, load_scenario, parse_scenario
from roverarm_drake.systems.configuration_controller import rate_solver, rate_solver_plain

from .test_bad_input import assert_refused, assert_untouched, prior_out, run_main


def _with_solver(scenario, solver):
    return dataclasses.replace(scenario, controller=dataclasses.replace(scenario.controller, solver=solver))


@pytest.fixture(scope="module")
def crossing_runs(simulate_scenario):
    return {
        solver: simulate_scenario("singularity_crossing", overrides={"controller.solver": solver})
        for solver in ("dls", "qp")
    }


def test_the_qp_honours_singularity_robustness_through_the_crossing(crossing_runs):
    dls, qp = crossing_runs["dls"], crossing_runs["qp"]
    assert dls.completed and qp.completed, (dls.stop_reason, qp.stop_reason)
    # Both damp near the singularity (lambda^2 up to max_damping = 1e-3) ...
    for result in (dls, qp):
        assert 1e-4 < result.signals["damping"].max() <= 1e-3
    # ... and so their largest joint rates agree within 10 %.
    peak = {s: float(np.max(np.abs(r.signals["command"][:, 2:]))) for s, r in crossing_runs.items()}
    assert abs(peak["qp"] - peak["dls"]) <= 0.1 * peak["dls"], peak


def test_every_solver_takes_the_same_problem_and_agrees_without_limits(paper):
    plan = make_control_plan(paper)
    law = ConfigurationControlLaw(paper.geometry, plan.tasks)
    q = np.asarray(paper.initial_configuration, float)
    desired = law.task_vector(q) + np.array([0.01, -0.01, 0.02, 0.0])
    problem = RateProblem(law, q, desired, np.zeros(4), plan.phase_weights[0], None, RateLimits(), 1)
    rates = {name: SOLVERS[name].solve(problem)[0].configuration_rate for name in ("dls", "qp")}
    # W_v = 0 and a square J: the QP's equality-constrained optimum is the exact solve of eq. 25.
    np.testing.assert_allclose(rates["qp"], rates["dls"], atol=1e-6)


def test_an_unknown_solver_is_refused_by_the_planning_step(paper):
    with pytest.raises(ScenarioError, match=r"^controller\.solver: 'newton' is not one of dls, qp$"):
        make_control_plan(_with_solver(paper, "newton"))


def _qp_without_no_slip_weight(paper_yaml: str) -> str:
    text = paper_yaml.replace("arm_rates: [0.0, 0.0]", "arm_rates: [0.01, 0.01]")
    text = text.replace("nonholonomic: 1.0", "nonholonomic: 0.0")
    return text.replace("log_period: 0.01", "log_period: 0.01\ncontroller: {solver: qp}")


def test_a_setting_the_qp_cannot_honour_is_refused_naming_the_field(paper_yaml):
    scenario = parse_scenario(_qp_without_no_slip_weight(paper_yaml))
    with pytest.raises(ScenarioError) as error:
        make_control_plan(scenario)
    assert str(error.value).startswith("weights.nonholonomic: the qp solver"), str(error.value)
    # The dls solver honours a zero no-slip weight (the row drops out): the same file plans.
    assert make_control_plan(_with_solver(scenario, "dls")).solver == "dls"


def test_the_cli_refuses_it_at_load_and_loses_nothing(paper_yaml, tmp_path, capsys):
    path = tmp_path / "bad.yaml"
    path.write_text(_qp_without_no_slip_weight(paper_yaml))
    out = prior_out(tmp_path)
    status, _, err = run_main(["simulate", str(path), "--out", str(out), "--no-figures"], capsys)
    assert_refused(status, err, "weights.nonholonomic")
    assert_untouched(out)


def test_the_builtin_singularity_crossing_still_loads_with_either_solver():
    scenario = load_scenario("singularity_crossing")
    for name in ("dls", "qp"):
        assert make_control_plan(_with_solver(scenario, name)).robustness is not None


def test_the_controllers_dls_call_equals_the_registered_solver_through_its_problem():
    # rate_solver binds eq. 25 directly for dls (the hot path); rate_solver_plain goes through the
    # RateProblem every solver takes: the two give the same rates, bit for bit, with and without damping.
    paper = load_scenario("paper")
    plan = make_control_plan(paper)
    law = ConfigurationControlLaw(paper.geometry, plan.tasks)
    rng = np.random.default_rng(5)
    for robustness in (None, SingularityRobustness(threshold=0.5, max_damping=1e-3)):
        fast = rate_solver(SOLVERS["dls"], law, robustness, RateLimits())
        plain = rate_solver_plain(SOLVERS["dls"], law, robustness, RateLimits())
        for _ in range(20):
            q = np.asarray(paper.initial_configuration) + rng.uniform(-0.3, 0.3, 5)
            desired, rate = rng.uniform(-1, 1, 4), rng.uniform(-1, 1, 4)
            (a, direction_a), (b, direction_b) = (
                solve(q, desired, rate, plan.phase_weights[0], -1) for solve in (fast, plain)
            )
            np.testing.assert_array_equal(a.configuration_rate, b.configuration_rate)
            assert a.damping == b.damping and direction_a == direction_b == -1


def test_the_settings_are_checked_once_in_a_run_and_by_a_controller_built_alone(paper, monkeypatch):
    from roverarm_drake.control.solvers import SolverEntry, solve_damped_least_squares
    from roverarm_drake.run.builders import make_kinematic_diagram
    from roverarm_drake.systems.configuration_controller import ConfigurationController

    checks = []
    counting = SolverEntry(solve_damped_least_squares, "eq. 25, its checks counted", refuse=checks.append)
    monkeypatch.setitem(SOLVERS, "counting", counting)
    built = make_kinematic_diagram(_with_solver(paper, "counting"))
    # The plan checked the settings; the controller took them as they were (no second check).
    assert len(checks) == 1 and built.controller.solver == "counting"
    plan = built.plan
    # Built alone (or with other settings than the plan checked), the controller checks them itself ...
    arguments = dict(robustness=plan.robustness, limits=plan.limits, solver="counting")
    ConfigurationController(paper.geometry, plan.tasks, plan.phase_weights[0], **arguments)
    assert len(checks) == 2
    # ... and refuses, in the planning step's words, what the plan would refuse.
    with pytest.raises(ValueError, match=r"^controller\.solver: 'newton' is not one of dls, qp, counting$"):
        ConfigurationController(paper.geometry, plan.tasks, plan.phase_weights[0], solver="newton")
    other = dataclasses.replace(plan.phase_weights[0], gains=2 * plan.phase_weights[0].gains)
    ConfigurationController(paper.geometry, plan.tasks, other, **arguments, solver_settings=plan.solver_settings)
    assert len(checks) == 3  # the plan's settings do not hold these weights: checked again
