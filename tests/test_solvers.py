"""One solver interface: every solver takes the same inputs, none drops a setting silently."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from pydrake.solvers import ClarabelSolver, SolverOptions

import roverarm_drake.control.qp as qp_module
from roverarm_drake.control.law import ConfigurationControlLaw, SingularityRobustness
from roverarm_drake.control.qp import LimitedRatesQP, solve_limited_rates
from roverarm_drake.control.solvers import SOLVERS, RateProblem
from roverarm_drake.model.drives.ackermann import Ackermann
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
    with pytest.raises(ScenarioError, match=r"^controller\.solver: 'newton' is not one of dls, qp, holistic, diffik$"):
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
    known = r"dls, qp, holistic, diffik, counting"
    with pytest.raises(ValueError, match=rf"^controller\.solver: 'newton' is not one of {known}$"):
        ConfigurationController(paper.geometry, plan.tasks, plan.phase_weights[0], solver="newton")
    other = dataclasses.replace(plan.phase_weights[0], gains=2 * plan.phase_weights[0].gains)
    ConfigurationController(paper.geometry, plan.tasks, other, **arguments, solver_settings=plan.solver_settings)
    assert len(checks) == 3  # the plan's settings do not hold these weights: checked again


#: Drake's default solver of the plain form (Clarabel) run to tight tolerances: the reference the prepared QP
#: (an active-set solve, exact up to rounding) must equal.
def _tight_clarabel() -> SolverOptions:
    options = SolverOptions()
    for name, value in {"tol_gap_abs": 1e-12, "tol_gap_rel": 1e-12, "tol_feas": 1e-12, "tol_ktratio": 1e-10}.items():
        options.SetOption(ClarabelSolver.id(), name, value)
    return options


def _qp_cost(law, q, desired, rate, weights, solution) -> float:
    """The QP's cost of ``solution``'s rates: ``|J qdot - rhs|^2_{W_t} + |qdot|^2_{W_v + lambda^2}``."""
    system = law.active_system(q, desired, rate, weights)
    rates = solution.configuration_rate
    residual = system.jacobian @ rates - system.rhs
    return float(residual @ (system.task_weights * residual) + rates @ ((weights.velocity + solution.damping) * rates))


def _limits_for(drive, n: int) -> list[RateLimits]:
    """Limit sets of ``drive``: its rover limits (tight and loose) with joint rate limits, and joint position limits."""
    rover = {
        "Ackermann": [dict(max_speed=0.3, max_steering_angle=0.35), dict(max_speed=0.1, max_steering_angle=1.2)],
        "DifferentialDrive": [dict(max_speed=0.2, max_yaw_rate=0.5, max_wheel_speed=3.0), dict(max_speed=0.05)],
        "Omnidirectional": [dict(max_speed=0.2, max_yaw_rate=0.5), dict(max_speed=0.05)],
    }[type(drive).__name__]
    rates = (4.0, 0.5)
    limits = [
        RateLimits(drive=drive.limits_type(**kwargs), max_joint_rates=np.full(n, r))
        for kwargs, r in zip(rover, rates, strict=True)
    ]
    return [*limits, RateLimits(joint_lower=np.full(n, -2.5), joint_upper=np.full(n, 3.0), position_horizon=0.05)]


def _random_problems(name: str, count: int, seed: int):
    """``count`` random states of scenario ``name``'s law away from singular ``J``, each with desired motion,
    weights (``W_v`` zero or not) and a previous driving direction, under each limit set and damping."""
    scenario = load_scenario(name)
    plan = make_control_plan(scenario)
    law = ConfigurationControlLaw(scenario.geometry, plan.tasks)
    size, rng = law.layout.num_configurations, np.random.default_rng(seed)
    for limits in _limits_for(scenario.geometry.drive, scenario.geometry.num_links):
        for robustness in (None, SingularityRobustness(threshold=0.05, max_damping=1e-3)):
            problems = []
            while len(problems) < count:
                q = np.asarray(scenario.initial_configuration, float) + rng.uniform(-0.5, 0.5, size)
                if np.linalg.svd(law.jacobian(q), compute_uv=False)[-1] < 0.02:
                    continue
                weights = plan.phase_weights[0]
                if rng.random() < 0.5:
                    weights = dataclasses.replace(weights, velocity=rng.uniform(0.0, 0.1, size))
                desired = law.task_vector(q) + rng.uniform(-0.3, 0.3, law.num_tasks)
                rate = rng.uniform(-0.5, 0.5, law.num_tasks)
                problems.append((q, desired, rate, weights, int(rng.choice([-1, 1]))))
            yield law, limits, robustness, problems


@pytest.mark.parametrize("name", ["limits_qp", "diff_drive", "omni"])
def test_the_prepared_qp_equals_the_plain_form_on_random_states(name, monkeypatch):
    # The controller's QP (DAQP, an active set: exact up to rounding) against the plain form (a
    # MathematicalProgram per solve), rates in m/s and rad/s: to 1e-8 against the plain form run to
    # tight tolerances (measured here 1.9e-9), to 5e-4 at Drake's defaults, where its interior point
    # stops short of an active bound (measured here 3.1e-5, and 1.9e-4 at worst over 3600 states);
    # the same driving direction, and never a higher cost.
    calls = []
    solve = qp_module.daqp.solve
    monkeypatch.setattr(qp_module.daqp, "solve", lambda *a, **k: calls.append(1) or solve(*a, **k))
    worst = {"tight": 0.0, "default": 0.0}
    directions_solved = set()
    for law, limits, robustness, problems in _random_problems(name, 30, seed=3):
        prepared = LimitedRatesQP(law, limits, robustness)
        for q, desired, rate, weights, direction in problems:
            calls.clear()
            fast, fast_direction = prepared(q, desired, rate, weights, direction)
            directions_solved.add((law.robot.drive.solves_both_directions(limits), len(calls)))
            arguments = (law, q, desired, rate, weights, limits, direction, robustness)
            tight, tight_direction = solve_limited_rates(*arguments, _tight_clarabel())
            plain, plain_direction = solve_limited_rates(*arguments)
            assert fast_direction == tight_direction == plain_direction
            assert fast.damping == pytest.approx(plain.damping, rel=1e-12, abs=1e-15)
            for key, other in (("tight", tight), ("default", plain)):
                difference = np.abs(fast.configuration_rate - other.configuration_rate)
                worst[key] = max(worst[key], float(np.max(difference)))
            fast_cost, plain_cost = (_qp_cost(law, q, desired, rate, weights, s) for s in (fast, plain))
            assert fast_cost <= plain_cost * (1 + 1e-9) + 1e-12, (fast_cost, plain_cost)
    assert worst["tight"] <= 1e-8 and worst["default"] <= 5e-4, worst
    if name == "limits_qp":
        # With a steering limit the other direction is solved only where a drive row is active: both happen.
        assert {(True, 1), (True, 2)} <= directions_solved, directions_solved


def test_the_controller_binds_the_prepared_qp_and_it_equals_the_registered_solver_through_its_problem():
    scenario = load_scenario("limits_qp")
    plan = make_control_plan(scenario)
    law = ConfigurationControlLaw(scenario.geometry, plan.tasks)
    robustness = SingularityRobustness(threshold=0.05, max_damping=1e-3)
    fast = rate_solver(SOLVERS["qp"], law, robustness, plan.limits)
    plain = rate_solver_plain(SOLVERS["qp"], law, robustness, plan.limits)
    assert isinstance(fast, LimitedRatesQP)
    rng = np.random.default_rng(7)
    for _ in range(10):
        q = np.asarray(scenario.initial_configuration) + rng.uniform(-0.3, 0.3, 5)
        desired, rate = law.task_vector(q) + rng.uniform(-0.2, 0.2, 4), rng.uniform(-0.5, 0.5, 4)
        (a, direction_a), (b, direction_b) = (
            solve(q, desired, rate, plan.phase_weights[0], -1) for solve in (fast, plain)
        )
        # The plain form at Drake's defaults: within its interior point's accuracy (see the test above).
        np.testing.assert_allclose(a.configuration_rate, b.configuration_rate, rtol=0, atol=5e-4)
        assert direction_a == direction_b


class _HeadingDependentArmRow(Ackermann):
    """The car-like drive with one more rate constraint whose arm entry depends on the heading: rows that
    do not turn with the heading (not registered: a test's drive)."""

    def rate_constraints(self, phi, size, limits, direction):
        rows, bounds = super().rate_constraints(phi, size, limits, direction)
        row = np.zeros(size)
        row[3] = 1.0 + 0.5 * np.cos(phi)
        return [*rows, row], [*bounds, 0.5]


@pytest.mark.parametrize("name", ["limits_qp", "diff_drive", "omni"])
def test_the_prepared_rows_of_every_drive_turn_with_the_heading_into_the_drives_own(name):
    scenario = load_scenario(name)
    drive, n = scenario.geometry.drive, scenario.geometry.num_links
    layout = scenario.geometry.layout
    rng = np.random.default_rng(11)
    for limits in _limits_for(drive, n):
        for direction in (1, -1):
            prepared = qp_module._Direction(drive, layout, limits, direction)
            assert prepared.turns
            for phi in rng.uniform(-np.pi, np.pi, 5):
                rows, _ = drive.rate_constraints(phi, layout.num_configurations, limits, direction)
                expected = np.array(rows).reshape(len(rows), layout.num_configurations)
                np.testing.assert_allclose(prepared.drive_rows(phi), expected, rtol=0, atol=1e-12)


def test_rows_that_do_not_turn_with_the_heading_are_asked_of_the_drive_at_every_solve():
    scenario = load_scenario("limits_qp")
    robot = dataclasses.replace(
        scenario.geometry, drive=_HeadingDependentArmRow(**dataclasses.asdict(scenario.geometry.drive))
    )
    plan = make_control_plan(scenario)
    law = ConfigurationControlLaw(robot, plan.tasks)
    limits = RateLimits(drive=robot.drive.limits_type(max_speed=0.3, max_steering_angle=0.35))
    prepared = LimitedRatesQP(law, limits)
    assert not any(direction.turns for direction in prepared._directions.values())
    rows, _ = robot.drive.rate_constraints(0.8, 5, limits, 1)
    np.testing.assert_array_equal(prepared._directions[1].drive_rows(0.8), np.array(rows))
    # The extra row binds (theta_1 dot <= 0.5 / (1 + 0.5 cos phi)), and the answer is the plain form's.
    q = np.asarray(scenario.initial_configuration, float)
    desired, rate = law.task_vector(q), np.array([0.3, 0.3, 0.5, 1.0])
    fast, _ = prepared(q, desired, rate, plan.phase_weights[0], 1)
    plain, _ = solve_limited_rates(law, q, desired, rate, plan.phase_weights[0], limits, 1, None, _tight_clarabel())
    assert fast.configuration_rate[3] == pytest.approx(0.5 / 1.5, abs=1e-9)
    np.testing.assert_allclose(fast.configuration_rate, plain.configuration_rate, rtol=0, atol=1e-8)


@pytest.mark.parametrize("name", ["limits_qp", "joint_limits"])
def test_the_shipped_qp_scenarios_meet_their_success_criteria(simulate_scenario, name):
    result = simulate_scenario(name)
    assert result.scenario.controller.solver == "qp"
    assert result.success, result.failure_reason
