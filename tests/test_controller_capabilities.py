"""Issue 4 capabilities on simulation outputs: phases, on-line retuning, singularity
robustness, limits (scaling and QP), reverse driving."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from numpy.testing import assert_allclose
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator

from roverarm_drake.apps.study.runner import run_sample
from roverarm_drake.apps.study.spec import load_spec
from roverarm_drake.control.law import ConfigurationControlLaw, ControlWeights, SingularityRobustness
from roverarm_drake.control.qp import solve_limited_rates
from roverarm_drake.model.drives.ackermann import AckermannLimits, limit_command
from roverarm_drake.model.kinematics import RoverArmGeometry, controls_from_rover_rates, rover_rates_from_controls
from roverarm_drake.model.limits import RateLimits
from roverarm_drake.model.tasks import ElbowAngle, RoverHeading
from roverarm_drake.run.builders import make_kinematic_diagram
from roverarm_drake.run.results import speed_sign_changes, summarize
from roverarm_drake.scenario.schema import load_scenario
from roverarm_drake.testing import assert_reaches, assert_within_limits

from .conftest import REPO


@pytest.fixture(scope="module")
def run(simulate_scenario):
    """A shipped scenario's run (once per session, see roverarm_drake.testing) and its summary."""

    def run_and_summarize(name: str, **settings):
        result = simulate_scenario(name, **settings)
        return result, summarize(result)

    return run_and_summarize


@pytest.fixture(scope="module")
def phases(run):
    return run("phases")


def test_each_phase_reaches_its_new_targets(phases):
    result, summary = phases
    assert result.success, result.failure_reason
    assert [p["start_time"] for p in summary["phases"]] == [0.0, 2.0, 4.5]
    assert summary["phases"][1]["extra_tasks"] == ["ElbowAngle(joint=2)", "JointAngle(joint=1)"]
    for phase in summary["phases"]:
        # RK3 at accuracy 1e-6 and K = 2/s over at least a second after each motion.
        assert phase["at_phase_end"]["max_abs_active_task_error"] < 1e-6, phase
    # The switches happened in the diagram at the scheduled times.
    active = result.signals["active_phase"][:, 0]
    assert_allclose(result.times[np.argmax(active >= 1)], 2.01, atol=1e-9)
    assert_allclose(result.times[np.argmax(active >= 2)], 4.51, atol=1e-9)


def test_a_freed_task_is_no_longer_held(phases):
    """In phase 1 the heading is not a task: it moves although its last target (30 deg) stands."""
    result, summary = phases
    heading = result.signals["task"][:, 2]
    in_phase_1 = (result.times > 2.0) & (result.times < 4.5)
    assert np.ptp(heading[in_phase_1]) > 0.05
    assert summary["phases"][1]["at_phase_end"]["extra_task_errors"][0] is None


def test_weights_retuned_from_python_between_advances():
    """Paper with Euler: at t = tau, raise K from 0.1 to 2 on the end-effector rows.
    After tau the tip error follows Euler's e_{k+1} = (1 - K dt) e_k."""
    scenario = load_scenario("paper_euler")
    built = make_kinematic_diagram(scenario)
    simulator = Simulator(built.diagram)
    ApplySimulatorConfig(scenario.simulator_config, simulator)
    context = built.controller.GetMyMutableContextFromRoot(simulator.get_mutable_context())
    ee_context = built.plant.GetMyContextFromRoot(simulator.get_context())
    target = np.array(scenario.motion.end_effector_target)
    simulator.AdvanceTo(1.0)
    error_at_tau = np.linalg.norm(built.plant.GetOutputPort("end_effector_position").Eval(ee_context) - target)
    weights = built.controller.weights(context)
    built.controller.set_weights(context, dataclasses.replace(weights, gains=20.0 * weights.gains))
    assert_allclose(built.controller.weights(context).gains, [0, 2, 2, 0, 0])
    simulator.AdvanceTo(3.0)
    error_end = np.linalg.norm(built.plant.GetOutputPort("end_effector_position").Eval(ee_context) - target)
    assert_allclose(error_end / error_at_tau, (1 - 2.0 * 0.01) ** 200, rtol=0.05)


@pytest.fixture(scope="module")
def crossing(run):
    return run("singularity_crossing"), run("singularity_crossing_undamped")


def test_undamped_crossing_stops_naming_time_and_configuration(crossing):
    _, (result, summary) = crossing
    assert not result.completed and result.success  # the stop its criterion expects (success.expect_stop)
    assert "stopped at t = 0.86" in result.stop_reason and "q = [" in result.stop_reason
    assert 80 <= len(result.times) <= 87
    assert summary["max_abs_joint_rate"] > 10.0  # rates blow up as J turns singular


def test_singularity_robust_mode_completes_with_bounded_rates(crossing):
    (result, summary), (_, undamped) = crossing
    assert result.completed, result.stop_reason
    assert summary["max_abs_joint_rate"] < 2.5 < undamped["max_abs_joint_rate"] / 4
    assert summary["max_damping"] > 0
    assert summary["min_singularity_measure"] > 0.005
    damping = result.signals["damping"][:, 0]
    assert damping[0] == 0.0  # far from the singularity W_v stays zero


@pytest.fixture
def paper_step():
    """One controller step at the paper's start: the law, q, W_v = 0 weights, desired task and rate."""
    law = ConfigurationControlLaw(RoverArmGeometry(0.2, (0.1, 0.1)), [RoverHeading(), ElbowAngle(2)])
    q = np.array([0.3, 0.15, 0.0, -1.3089969390, 2.6179938780])
    weights = ControlWeights(np.zeros(5), np.ones(5), np.zeros(5))
    return law, q, weights, law.task_vector(q), np.array([0.3, 0.3, 0.5, 1.0])


def test_singularity_robust_solve_equals_the_exact_one_far_from_singularities(paper_step):
    law, q, weights, desired, rate = paper_step
    exact = law.solve(q, desired, rate, weights)
    robust = law.solve(q, desired, rate, weights, SingularityRobustness(0.02, 1e-3))
    assert robust.damping == 0.0
    assert_allclose(robust.configuration_rate, exact.configuration_rate, atol=0)


@pytest.fixture(scope="module")
def limited(run):
    return run("limits"), run("limits_qp")


@pytest.mark.parametrize("which", [0, 1], ids=["scaling", "qp"])
def test_limits_hold(limited, which):
    result, summary = limited[which]
    assert result.completed, result.stop_reason
    limits = result.scenario.limits
    assert (limits.max_speed, limits.max_steering_angle, limits.max_joint_rates) == (0.3, 0.3490658504, [4.0, 4.0])
    assert_within_limits(result, tolerance=1e-6)
    command = result.signals["command"]
    # Unlimited, the paper's motion starts at 27.8 deg and 0.35 m/s: the limits were active.
    assert np.max(np.abs(command[:, 1])) > 0.3490658504 - 1e-6
    assert summary["at_final_time"]["end_effector_error"] < 0.01


def test_scaling_keeps_the_direction_of_the_command():
    limits = RateLimits(AckermannLimits(max_speed=0.3), max_joint_rates=np.array([1.0, 1.0]))
    command = np.array([0.6, 0.2, 0.5, -1.5])
    limited = limit_command(command, np.zeros(2), limits)
    # The speed (0.6 against 0.3) is the tighter limit: everything moves at half speed.
    assert_allclose(limited.scaling, 0.5)
    assert_allclose(limited.command[[0, 2, 3]], 0.5 * command[[0, 2, 3]])
    assert limited.command[1] == command[1] and not limited.steering_clipped


def _weighted_cost(law, q, desired, rate, weights, rates):
    system = law.active_system(q, desired, rate, weights)
    residual = system.jacobian @ rates - system.rhs
    return float(residual @ (system.task_weights * residual) + rates @ (weights.velocity * rates))


def test_qp_equals_dls_when_no_limit_is_active_and_beats_scaling_when_one_is(paper_step):
    law, q, weights, desired, rate = paper_step
    exact = law.solve(q, desired, rate, weights).configuration_rate
    loose = RateLimits(AckermannLimits(max_speed=10.0, max_steering_angle=1.5), max_joint_rates=np.array([50.0, 50.0]))
    qp, direction = solve_limited_rates(law, q, desired, rate, weights, loose)
    assert direction == 1
    assert_allclose(qp.configuration_rate, exact, atol=1e-6)

    tight = RateLimits(AckermannLimits(max_speed=0.3, max_steering_angle=0.35), max_joint_rates=np.array([0.8, 0.8]))
    qp, _ = solve_limited_rates(law, q, desired, rate, weights, tight)
    speed, steering = controls_from_rover_rates(q[2], qp.configuration_rate[:3], 0.2)
    assert abs(steering) <= 0.35 + 1e-6 and abs(speed) <= 0.3 * 1.01
    assert np.all(np.abs(qp.configuration_rate[3:]) <= 0.8 + 1e-6)
    # The scaled DLS command, as rates, is feasible for the QP: the QP costs no more.
    v, gamma = controls_from_rover_rates(q[2], exact[:3], 0.2)
    scaled = limit_command(np.array([v, gamma, *exact[3:]]), q[3:], tight).command
    scaled_rates = np.concatenate([rover_rates_from_controls(q[2], scaled[0], scaled[1], 0.2), scaled[2:]])
    qp_cost = _weighted_cost(law, q, desired, rate, weights, qp.configuration_rate)
    assert qp_cost <= _weighted_cost(law, q, desired, rate, weights, scaled_rates) + 1e-9


@pytest.mark.parametrize("solver", ["dls", "qp"])
def test_reverse_driving_reaches_a_target_behind_without_chattering(run, solver):
    result, summary = run("reverse", overrides={"controller.solver": solver})
    scenario = result.scenario
    assert result.completed, result.stop_reason
    speed, steering = result.signals["command"][:, 0], result.signals["command"][:, 1]
    moving = result.times <= scenario.motion.duration
    assert np.min(speed[moving]) < -0.2  # backwards, up to 0.25 m/s
    assert np.all(speed[moving] <= 1e-3)  # and never forwards faster than the switch speed
    assert scenario.limits.max_steering_angle == 0.09
    assert_within_limits(result, tolerance=1e-6)
    assert np.max(np.abs(steering[moving & (speed < -0.05)])) > 0.09 - 1e-6  # the limit binds in reverse
    assert speed_sign_changes(speed) <= 1
    assert summary["at_final_time"]["end_effector_error"] < 2e-3


@pytest.mark.parametrize("solver", ["qp", "holistic"])
def test_a_limited_qp_reverses_only_at_the_memory_update(solver):
    # reverse.yaml's target lies behind the rover: reversing is far cheaper than driving on. The evaluations
    # between two memory updates solve the remembered direction alone (forward, at the start: P's forward
    # speed >= 0); the update at the start of the first step solves both and takes the reverse.
    scenario = load_scenario("reverse")
    scenario = dataclasses.replace(scenario, controller=dataclasses.replace(scenario.controller, solver=solver))
    built = make_kinematic_diagram(scenario)
    controller = built.controller
    simulator = Simulator(built.diagram)
    ApplySimulatorConfig(scenario.simulator_config, simulator)
    simulator.Initialize()
    command = controller.GetOutputPort("command")
    before = command.Eval(controller.GetMyContextFromRoot(simulator.get_context()))[0]
    simulator.AdvanceTo(1e-3)
    after = command.Eval(controller.GetMyContextFromRoot(simulator.get_context()))[0]
    assert before >= -1e-9 and after < -0.01, (before, after)  # held forward before the update, then reversing


def test_a_planar_task_where_the_stage_by_stage_direction_choice_stalled_now_reaches():
    # Task 4 of the planar study under the QP with steering and speed limits: while the driving direction was
    # chosen at every evaluation, the two costs met within the integrator's stages, its steps shrank to
    # 0.5 ms at the switch and the run stalled at t = 1.23 s. Decided at the memory updates, it reaches.
    spec = load_spec(REPO / "sims" / "sweeps" / "reaching_planar.yaml")
    row = run_sample(spec, 4, "tip_only_qp_limits")
    assert row["success"], row["failure_message"]
    assert row["early_end"] != "stalled" and row["num_steps"] < 1000, (row["early_end"], row["num_steps"])


def test_shipped_manipulability_scenario_climbs_to_the_maximum(run):
    result, summary = run("manipulability")
    assert result.success, result.failure_reason
    final = summary["at_final_time"]
    assert 0.01 - final["task"][3] < 1e-5  # within 0.1 % of l1 l2 = 0.01 m^2
    assert final["end_effector_error"] < 1e-6
    assert abs(np.degrees(result.signals["configuration"][-1][4]) - 90.0) < 2.0


@pytest.mark.parametrize("solver", ["qp", "dls"])
def test_joint_position_limits_hold_and_the_qp_trades_off_only_the_infeasible_task(run, solver):
    """theta_2 in [2.0, 3.0] rad against an elbow target at theta_2 = 1.57 rad."""
    result, summary = run("joint_limits", overrides={"controller.solver": solver})
    assert result.completed, result.stop_reason
    # The elbow target lies beyond the joint limit: not reached, held short as the scenario's criterion expects.
    assert not summary["targets_reached"] and result.success == (solver == "qp")
    assert (result.scenario.limits.joint_lower[1], result.scenario.limits.joint_upper[1]) == (2.0, 3.0)
    assert_within_limits(result, tolerance=1e-6)
    final = summary["at_final_time"]
    if solver == "qp":
        assert final["end_effector_error"] < 1e-5
        assert abs(final["extra_task_errors"][0]) < 1e-6  # the heading reaches 30 deg
        assert_allclose(final["extra_task_errors"][1], (np.pi - 2.0) - np.pi / 2, atol=1e-5)  # elbow at its limit
    else:
        # Scaling keeps the direction of the command, so at the limit the whole motion stops.
        assert summary["min_limit_scaling"] < 1e-6
        assert final["end_effector_error"] > 0.05 and not summary["targets_reached"]
        # The elbow stays at its limit, 0.43 rad from its target: the worst task error.
        message = r"ElbowAngle\(joint=2\) error at the final time t = 3 s is 0\.4\d+ rad, above tolerance 0\.05"
        with pytest.raises(AssertionError, match=message):
            assert_reaches(result, tolerance=0.05)
