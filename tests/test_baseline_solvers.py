"""The baseline solvers ``holistic`` (Haviland et al.'s QP) and ``diffik`` (Drake's differential IK): what
they reach, the prepared holistic QP against its plain form, the drive constraint and the limits, refusals."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from pydrake.solvers import ClarabelSolver, SolverOptions

import roverarm_drake.control.holistic as holistic_module
from roverarm_drake import simulate
from roverarm_drake.control.diffik import DifferentialIk, DiffIkSettings, reduced_velocity_bounds
from roverarm_drake.control.holistic import (
    HolisticParameters,
    HolisticQP,
    damper_bounds,
    damper_scales,
    manipulability_gradient,
    solve_holistic_plain,
)
from roverarm_drake.control.law import ConfigurationControlLaw, ControlWeights, SingularityRobustness
from roverarm_drake.control.qp import InfeasibleRatesError
from roverarm_drake.control.solvers import SOLVERS, RateProblem, SolverSettings, SolverSettingsError
from roverarm_drake.model.base_velocities import reduced_velocity_basis
from roverarm_drake.model.drives.ackermann import Ackermann
from roverarm_drake.model.drives.differential_drive import DifferentialDrive
from roverarm_drake.model.limits import RateLimits
from roverarm_drake.model.multibody_arm import MultibodyArm
from roverarm_drake.model.robot import RoverArm
from roverarm_drake.model.rotations import orientation_error
from roverarm_drake.model.tasks import Manipulability
from roverarm_drake.run.plan import make_control_plan
from roverarm_drake.scenario.schema import ScenarioError, load_scenario, parse_scenario
from roverarm_drake.systems.configuration_controller import rate_solver, rate_solver_plain

from .test_bad_input import assert_refused, assert_untouched, prior_out, run_main

BASELINES = ("holistic", "diffik")
#: The paper's end-effector target (m) and extra-task target (rad): phi 30 deg, psi 90 deg.
TIP_TARGET = np.array([0.6518, 0.45])
EXTRA_TARGET = np.array([0.5235987756, 1.5707963268])


def _tip_only(paper_yaml: str, solver: str) -> str:
    """The paper's scenario with the tip's rows alone (the extra tasks' weights 0, W_v > 0: redundant), 5 s."""
    text = paper_yaml.replace("extra_tasks: [1.0, 1.0]", "extra_tasks: [0.0, 0.0]")
    text = text.replace("rover_rates: [0.0, 0.0, 0.0]", "rover_rates: [0.01, 0.01, 0.01]")
    text = text.replace("arm_rates: [0.0, 0.0]", "arm_rates: [0.01, 0.01]")
    text = text.replace("simulation_duration: 3.0", "simulation_duration: 5.0")
    return text + f"controller: {{solver: {solver}}}\n"


@pytest.fixture(scope="module")
def paper_runs(simulate_scenario):
    return {solver: simulate_scenario("paper", overrides={"controller.solver": solver}) for solver in BASELINES}


@pytest.fixture(scope="module")
def tip_only_runs(paper_yaml):
    return {solver: simulate(parse_scenario(_tip_only(paper_yaml, solver))) for solver in BASELINES}


# Measured at the end of the paper's 3 s run: holistic 6.3e-5 m and 7.7e-5 m from the tip target, 5.3e-5 rad
# in phi (its terminal error is set by the floor of e, 1e-4 m: the slack then balances the base-angle
# term); diffik (a square J S) 1.1e-8 m and 1e-14 rad.
@pytest.mark.parametrize(
    ("solver", "tip_tolerance", "angle_tolerance"), [("holistic", 2e-4, 2e-4), ("diffik", 1e-6, 1e-6)]
)
def test_each_baseline_reaches_the_papers_target_on_the_paper_scenario(
    paper_runs, solver, tip_tolerance, angle_tolerance
):
    result = paper_runs[solver]
    assert result.completed, result.stop_reason
    final = result.signals["task"][-1]
    assert np.max(np.abs(final[:2] - TIP_TARGET)) <= tip_tolerance, final
    assert np.max(np.abs(final[2:] - EXTRA_TARGET)) <= angle_tolerance, final
    # The no-slip row holds exactly on every answer (qdot = S u), to rounding.
    assert np.max(np.abs(result.signals["nonholonomic_residual"])) <= 1e-12


# Measured at 5 s: holistic 2.1e-5 m (its tip lags the moving reference while the arm stretches, then
# converges), diffik 2.8e-9 m.
@pytest.mark.parametrize(("solver", "tolerance"), [("holistic", 1e-4), ("diffik", 1e-6)])
def test_each_baseline_reaches_the_tip_target_of_a_tip_only_problem(tip_only_runs, solver, tolerance):
    result = tip_only_runs[solver]
    assert result.completed, result.stop_reason
    error = float(np.linalg.norm(result.signals["task"][-1, :2] - TIP_TARGET))
    assert error <= tolerance, error
    assert np.max(np.abs(result.signals["nonholonomic_residual"])) <= 1e-12


def _tight_clarabel() -> SolverOptions:
    options = SolverOptions()
    for name, value in {"tol_gap_abs": 1e-12, "tol_gap_rel": 1e-12, "tol_feas": 1e-12, "tol_ktratio": 1e-10}.items():
        options.SetOption(ClarabelSolver.id(), name, value)
    return options


def _limit_sets(drive, n: int) -> list[RateLimits]:
    """The drive's limits (its rate constraints in the QP) with joint rate limits, and joint position limits."""
    rover = {
        "Ackermann": dict(max_speed=0.3, max_steering_angle=0.35),
        "DifferentialDrive": dict(max_speed=0.2, max_yaw_rate=0.5, max_wheel_speed=3.0),
        "Omnidirectional": dict(max_speed=0.2, max_yaw_rate=0.5),
    }[type(drive).__name__]
    return [
        RateLimits(drive=drive.limits_type(**rover), max_joint_rates=np.full(n, 2.0)),
        RateLimits(joint_lower=np.full(n, -2.0), joint_upper=np.full(n, 2.8), position_horizon=0.05),
    ]


def _random_states(name: str, count: int, seed: int):
    """``count`` random problems of scenario ``name`` under each limit set, with the drive's own limits filled in;
    each joint inside its position limits."""
    scenario = load_scenario(name)
    plan = make_control_plan(scenario)
    law = ConfigurationControlLaw(scenario.geometry, plan.tasks)
    size, rng = law.layout.num_configurations, np.random.default_rng(seed)
    for limits in _limit_sets(scenario.geometry.drive, scenario.geometry.num_links):
        limits = scenario.geometry.drive.with_own_limits(limits)
        problems = []
        for _ in range(count):
            q = np.asarray(scenario.initial_configuration, float) + rng.uniform(-0.4, 0.4, size)
            if limits.joint_lower is not None:
                q[law.layout.arm] = np.clip(q[law.layout.arm], limits.joint_lower + 0.01, limits.joint_upper - 0.01)
            desired = law.task_vector(q) + rng.uniform(-0.2, 0.2, law.num_tasks)
            rate = rng.uniform(-0.3, 0.3, law.num_tasks)
            problems.append((q, desired, rate, plan.phase_weights[0], int(rng.choice([-1, 1]))))
        yield law, limits, problems


@pytest.mark.parametrize("name", ["limits_qp", "diff_drive", "omni"])
def test_the_prepared_holistic_qp_equals_its_plain_form_on_random_states(name, monkeypatch):
    # DAQP (an active set, exact up to rounding) against the MathematicalProgram of the same QP solved by
    # Clarabel to tight tolerances, rates in m/s and rad/s: to 2e-8 (measured 7.3e-9 on the holonomic base,
    # 1e-10 on the others), the same driving direction.
    calls = []
    solve = holistic_module.daqp.solve
    monkeypatch.setattr(holistic_module.daqp, "solve", lambda *a, **k: calls.append(1) or solve(*a, **k))
    worst, directions = 0.0, set()
    for law, limits, problems in _random_states(name, 25, seed=5):
        prepared = HolisticQP(law, limits)
        for q, desired, rate, weights, direction in problems:
            fast, fast_direction = prepared(q, desired, rate, weights, direction)
            plain, plain_direction = solve_holistic_plain(
                law, q, desired, rate, weights, limits, direction, options=_tight_clarabel()
            )
            assert fast_direction == plain_direction
            directions.add(fast_direction)
            worst = max(worst, float(np.max(np.abs(fast.configuration_rate - plain.configuration_rate))))
    assert calls, "the prepared form solves through DAQP"
    assert worst <= 2e-8, worst
    assert directions == {-1, 1}


def test_the_holistic_answer_keeps_its_limits_dampers_and_the_no_slip_row():
    for law, limits, problems in _random_states("diff_drive", 25, seed=8):
        prepared, layout = HolisticQP(law, limits), law.layout
        for q, desired, rate, weights, direction in problems:
            solution, _ = prepared(q, desired, rate, weights, direction)
            rates = solution.configuration_rate
            row = law.jacobian(q)[layout.constraint_rows]
            assert np.max(np.abs(row @ rates)) <= 1e-12
            lower, upper = damper_bounds(q[layout.arm], limits, HolisticParameters())
            assert np.all(rates[layout.arm] >= lower - 1e-9) and np.all(rates[layout.arm] <= upper + 1e-9)
            rows, bounds = law.robot.drive.rate_constraints(q[layout.heading], layout.num_configurations, limits, 1)
            if rows:
                assert np.all(np.array(rows) @ rates <= np.array(bounds) + 1e-9)


def test_a_prismatic_joints_dampers_are_its_travels_fractions_of_a_revolute_turn():
    # TIAGo's torso (prismatic, 0..0.35 m) and a revolute joint (-2..2 rad): the revolute one keeps 0.1 and 0.9 rad,
    # the torso 0.1 and 0.9 times 0.35 m / (2 pi) (5.6 mm and 50 mm), so its mid-travel is outside the dampers.
    arm = dataclasses.make_dataclass("Arm", ["joint_types"])(("prismatic", "revolute"))
    limits = RateLimits(max_joint_rates=(0.07, 2.0), joint_lower=(0.0, -2.0), joint_upper=(0.35, 2.0))
    scales = damper_scales(arm, limits, 2)
    np.testing.assert_allclose(scales, [0.35 / (2 * np.pi), 1.0], rtol=1e-15)
    parameters = HolisticParameters()
    lower, upper = damper_bounds(np.array([0.175, 0.0]), limits, parameters, scales)
    np.testing.assert_array_equal(lower, [-0.07, -2.0])  # only the rate limits
    np.testing.assert_array_equal(upper, [0.07, 2.0])
    # 20 mm from the top: xi s (rho - rho_s) / (s (rho_i - rho_s)) = 0.0557 (0.02 - 0.00557) / 0.0446 = 0.0180 m/s.
    s = scales[0]
    _, upper = damper_bounds(np.array([0.33, 1.5]), limits, parameters, scales)
    expected = s * (0.02 - 0.1 * s) / (0.8 * s)
    np.testing.assert_allclose(upper, [expected, (0.5 - 0.1) / 0.8], rtol=1e-12)
    # Unscaled (metres read as radians) the whole travel is inside the influence of 0.9 m and the top 0.1 m
    # past the stop: 50 mm from the top the torso is driven down at (0.05 - 0.1) / 0.8 = -0.0625 m/s.
    _, upper = damper_bounds(np.array([0.30, 0.0]), limits, parameters)
    np.testing.assert_allclose(upper[0], -0.0625, rtol=1e-12)
    _, upper = damper_bounds(np.array([0.30, 0.0]), limits, parameters, scales)
    assert upper[0] > 0


def test_the_manipulability_gradient_equals_the_analytic_one_of_the_planar_arm():
    scenario = load_scenario("three_link")
    plan = make_control_plan(scenario)
    law = ConfigurationControlLaw(scenario.geometry, plan.tasks)
    rng = np.random.default_rng(2)
    for _ in range(20):
        q = np.asarray(scenario.initial_configuration) + rng.uniform(-0.5, 0.5, law.layout.num_configurations)
        analytic = Manipulability().jacobian(scenario.geometry, q)[law.layout.arm]
        # Central differences of step 1e-6 rad: to 1e-9 m^2/rad on a gradient of the size of l_1 l_2 (1e-2).
        np.testing.assert_allclose(manipulability_gradient(law, q), analytic, rtol=0, atol=1e-9)


@pytest.mark.parametrize("name", ["paper", "diff_drive", "omni"])
def test_the_reduced_velocities_are_the_drives_own_controls(name):
    scenario = load_scenario(name)
    drive, layout = scenario.geometry.drive, scenario.geometry.layout
    rng = np.random.default_rng(4)
    for _ in range(10):
        q = np.asarray(scenario.initial_configuration) + rng.uniform(-1.0, 1.0, layout.num_configurations)
        rows = drive.constraint_rows(q, layout.num_configurations)
        basis = reduced_velocity_basis(rows, layout)
        np.testing.assert_allclose(rows @ basis, 0.0, atol=1e-15)
        command = rng.uniform(-1.0, 1.0, layout.num_commands)
        if name == "paper":
            # eq. 8: P moves at v (cos gamma, sin gamma) in the rover's frame, phidot = v sin gamma / l.
            speed, steering = command[0], 0.5 * command[1]
            command[1] = steering
            u = [speed * np.cos(steering), speed * np.sin(steering) / drive.rover_length, *command[2:]]
        else:
            u = command  # [v, omega, thetadot] and [v_x, v_y, omega, thetadot]: the controls are u
        expected = drive.configuration_rate(q[layout.heading], command)
        if name == "omni":
            # The holonomic base's u is qdot itself: its controls are in the rover frame.
            u = expected
        np.testing.assert_allclose(basis @ np.asarray(u), expected, rtol=0, atol=1e-14)


def test_the_differential_ik_gives_osqp_a_fixed_rho():
    # OSQP's default adapts rho on a timer (run-dependent; near TIAGo's singular J S it cycled to its iteration
    # limit, and Drake reported no solution): the parameters fix rho and allow 40000 iterations.
    from roverarm_drake.control.diffik import OSQP_OPTIONS

    scenario = load_scenario("diff_drive")
    plan = make_control_plan(scenario)
    solve = DifferentialIk(ConfigurationControlLaw(scenario.geometry, plan.tasks), plan.limits)
    options = solve._parameters.get_mutable_solver_options().options["OSQP"]
    assert OSQP_OPTIONS == {"adaptive_rho": 0, "max_iter": 40000}
    assert {name: options[name] for name in OSQP_OPTIONS} == OSQP_OPTIONS


@pytest.mark.parametrize("name", ["limits_qp", "diff_drive", "joint_limits"])
def test_the_differential_ik_keeps_the_no_slip_row_and_its_limits(name):
    scenario = load_scenario(name)
    plan = make_control_plan(scenario)
    law = ConfigurationControlLaw(scenario.geometry, plan.tasks)
    limits, layout = plan.limits, law.layout
    solve = DifferentialIk(law, limits)
    rng = np.random.default_rng(6)
    for _ in range(25):
        q = np.asarray(scenario.initial_configuration) + rng.uniform(-0.3, 0.3, layout.num_configurations)
        if limits.joint_lower is not None:
            q[layout.arm] = np.clip(q[layout.arm], limits.joint_lower, limits.joint_upper)
        desired = law.task_vector(q) + rng.uniform(-0.2, 0.2, law.num_tasks)
        solution, direction = solve(q, desired, rng.uniform(-0.3, 0.3, law.num_tasks), plan.phase_weights[0], -1)
        assert direction == -1  # passed through: the controller takes it from the command
        rates = solution.configuration_rate
        assert np.max(np.abs(law.jacobian(q)[layout.constraint_rows] @ rates)) <= 1e-12
        basis = reduced_velocity_basis(law.jacobian(q)[layout.constraint_rows], layout)
        lower, upper = reduced_velocity_bounds(law, q, basis, limits)
        u = np.linalg.pinv(basis) @ rates
        # OSQP's accuracy (Drake's defaults): bounds within 1e-4 rad/s and m/s, positions within 1e-5 rad.
        assert np.all(u >= lower - 1e-4) and np.all(u <= upper + 1e-4), (u, lower, upper)
        if limits.joint_lower is not None:
            after = q[layout.arm] + limits.position_horizon * rates[layout.arm]
            assert np.all(after >= limits.joint_lower - 1e-5) and np.all(after <= limits.joint_upper + 1e-5)


def test_the_differential_ik_takes_the_drives_bounds_on_one_reduced_velocity():
    scenario = load_scenario("diff_drive")
    law = ConfigurationControlLaw(scenario.geometry, make_control_plan(scenario).tasks)
    drive = scenario.geometry.drive
    limits = RateLimits(drive=drive.limits_type(max_speed=0.2, max_yaw_rate=0.5, max_wheel_speed=3.0))
    q = np.asarray(scenario.initial_configuration) + 0.3
    basis = reduced_velocity_basis(drive.constraint_rows(q, 5), law.layout)
    lower, upper = reduced_velocity_bounds(law, q, basis, limits)
    # v and omega bounded (the wheel speeds, two entries of u each, are the controller's scaling's).
    np.testing.assert_allclose(upper, [0.2, 0.5, np.inf, np.inf], rtol=1e-12)
    np.testing.assert_allclose(lower, [-0.2, -0.5, -np.inf, -np.inf], rtol=1e-12)


@pytest.mark.parametrize("solver", BASELINES)
def test_the_controller_binds_the_prepared_baseline_and_it_equals_the_registered_solver(solver):
    scenario = load_scenario("limits_qp")
    plan = make_control_plan(scenario)
    law = ConfigurationControlLaw(scenario.geometry, plan.tasks)
    fast = rate_solver(SOLVERS[solver], law, None, plan.limits)
    plain = rate_solver_plain(SOLVERS[solver], law, None, plan.limits)
    assert isinstance(fast, HolisticQP if solver == "holistic" else DifferentialIk)
    rng = np.random.default_rng(9)
    for _ in range(10):
        q = np.asarray(scenario.initial_configuration) + rng.uniform(-0.3, 0.3, 5)
        desired, rate = law.task_vector(q) + rng.uniform(-0.2, 0.2, 4), rng.uniform(-0.5, 0.5, 4)
        (a, direction_a), (b, direction_b) = (
            solve(q, desired, rate, plan.phase_weights[0], -1) for solve in (fast, plain)
        )
        # The plain holistic form at Clarabel's defaults (on the random states above within 3.2e-5); the
        # same Drake call for diffik.
        np.testing.assert_allclose(a.configuration_rate, b.configuration_rate, rtol=0, atol=1e-4)
        assert direction_a == direction_b


def test_every_baseline_takes_the_same_problem_as_dls(paper):
    plan = make_control_plan(paper)
    law = ConfigurationControlLaw(paper.geometry, plan.tasks)
    q = np.asarray(paper.initial_configuration, float)
    desired = law.task_vector(q) + np.array([0.01, -0.01, 0.02, 0.0])
    problem = RateProblem(law, q, desired, np.zeros(4), plan.phase_weights[0], None, RateLimits(), 1)
    for solver in BASELINES:
        solution, direction = SOLVERS[solver].solve(problem)
        assert direction == 1 and solution.configuration_rate.shape == (5,)
        # Each moves the tip toward X_d: a positive share of the error's direction.
        assert solution.full_jacobian[1:3] @ solution.configuration_rate @ (desired - law.task_vector(q))[:2] > 0


def _settings(scenario, solver: str, **changes) -> SolverSettings:
    plan = make_control_plan(scenario)
    arguments = dict(
        solver=solver,
        phase_weights=plan.phase_weights,
        robustness=None,
        limits=plan.limits,
        constraint_rows=plan.robot.layout.constraint_rows,
    )
    return SolverSettings(**{**arguments, **changes})


@pytest.mark.parametrize("solver", BASELINES)
def test_settings_a_baseline_cannot_honour_are_refused_naming_the_field(paper, solver):
    assert _settings(paper, solver).solver == solver
    with pytest.raises(SolverSettingsError, match=rf"^controller\.singularity_robust: the {solver} solver"):
        _settings(paper, solver, robustness=SingularityRobustness(threshold=0.02, max_damping=1e-3))
    weights = make_control_plan(paper).phase_weights[0]
    slipping = dataclasses.replace(weights, task=np.concatenate([[0.0], weights.task[1:]]))
    with pytest.raises(SolverSettingsError, match=rf"^weights\.nonholonomic: the {solver} solver holds"):
        _settings(paper, solver, phase_weights=[slipping])


@pytest.mark.parametrize("solver", BASELINES)
def test_the_cli_refuses_a_baseline_with_singularity_robustness_in_one_line(paper_yaml, solver, tmp_path, capsys):
    path = tmp_path / "bad.yaml"
    path.write_text(paper_yaml + f"controller: {{solver: {solver}, singularity_robust: {{threshold: 0.02}}}}\n")
    with pytest.raises(ScenarioError):
        make_control_plan(parse_scenario(path.read_text()))
    out = prior_out(tmp_path)
    status, _, err = run_main(["simulate", str(path), "--out", str(out), "--no-figures"], capsys)
    assert_refused(status, err, "controller.singularity_robust")
    assert_untouched(out)


@pytest.mark.parametrize(
    ("make", "field"),
    [
        (lambda: HolisticParameters(servo_gain=0.0), "HolisticParameters.servo_gain"),
        (lambda: HolisticParameters(min_error=float("nan")), "HolisticParameters.min_error"),
        (lambda: HolisticParameters(damper_influence=0.05), "HolisticParameters.damper_influence"),
        (lambda: HolisticParameters(base_angle_gain=-1.0), "HolisticParameters.base_angle_gain"),
        (lambda: DiffIkSettings(centering_gain=-1.0), "DiffIkSettings.centering_gain"),
    ],
)
def test_bad_baseline_parameters_are_refused_naming_the_field(make, field):
    with pytest.raises(ValueError, match=rf"^{field}: "):
        make()


def test_a_base_of_more_than_one_constraint_row_is_refused(paper):
    with pytest.raises(SolverSettingsError, match=r"^robot\.drive: the holistic solver takes a drive of at most one"):
        _settings(paper, "holistic", constraint_rows=slice(0, 2))
    with pytest.raises(ValueError, match="at most one constraint row"):
        reduced_velocity_basis(np.zeros((2, 6)), dataclasses.replace(paper.geometry.layout, num_constraints=2))


def _spatial_arm_urdf() -> str:
    """A 6R arm as URDF text (yaw, pitch, pitch, roll, pitch, roll; links 5 to 15 cm): frames ``base`` and ``tip``."""
    axes = ["0 0 1", "0 1 0", "0 1 0", "1 0 0", "0 1 0", "1 0 0"]
    offsets = ["0 0 0.1", "0 0 0.05", "0.15 0 0", "0.12 0 0", "0.05 0 0", "0.05 0 0"]
    inertial = (
        '<inertial><mass value="0.1"/><inertia ixx="1e-4" iyy="1e-4" izz="1e-4" ixy="0" ixz="0" iyz="0"/></inertial>'
    )
    parts = ['<?xml version="1.0"?>', '<robot name="spatial">', '  <link name="base"/>']
    for k, (axis, xyz) in enumerate(zip(axes, offsets, strict=True), start=1):
        parent = "base" if k == 1 else f"link{k - 1}"
        parts += [
            f'  <link name="link{k}">{inertial}</link>',
            f'  <joint name="joint{k}" type="continuous"><parent link="{parent}"/><child link="link{k}"/>'
            f'<origin xyz="{xyz}"/><axis xyz="{axis}"/></joint>',
        ]
    parts += [
        '  <link name="tip"/>',
        '  <joint name="tool" type="fixed"><parent link="link6"/><child link="tip"/><origin xyz="0.04 0 0"/></joint>',
        "</robot>",
    ]
    return "\n".join(parts)


# After 8 s of Euler steps of 10 ms toward a fixed reachable target (gain 2 /s), measured on both drives: holistic
# 4.5e-6 m (position), 2.4e-6 m and 1.2e-7 rad (pose), held off by the floor of e; diffik 2.6e-8 m and 4.1e-8 rad.
@pytest.mark.parametrize("tip_task", ["position", "pose"])
@pytest.mark.parametrize("drive", [Ackermann(0.3), DifferentialDrive(0.1, 0.3, 0.05)], ids=lambda d: type(d).__name__)
@pytest.mark.parametrize(("solver", "tolerance"), [("holistic", 1e-5), ("diffik", 1e-7)])
def test_each_baseline_servos_a_spatial_arm_to_a_3d_position_and_a_6d_pose(tip_task, drive, solver, tolerance):
    arm = MultibodyArm.from_text(
        _spatial_arm_urdf(), "urdf", "base", "tip", [f"joint{k}" for k in range(1, 7)], tip_task=tip_task
    )
    law = ConfigurationControlLaw(RoverArm(drive, arm), [])
    layout = law.layout
    assert layout.num_end_effector == (3 if tip_task == "position" else 6)
    start = np.array([0.0, 0.0, 0.0, 0.3, 0.6, -0.9, 0.4, 0.7, 0.2])
    target = law.task_vector(start + np.array([0.3, -0.2, 0.4, -0.3, 0.2, -0.2, 0.3, -0.2, 0.1]))
    gains = np.full(layout.num_rows, 2.0)
    gains[layout.constraint_rows] = 0.0
    weights = ControlWeights(np.full(9, 1e-3), np.ones(layout.num_rows), gains)
    limits = drive.with_own_limits(RateLimits())
    solve = rate_solver(SOLVERS[solver], law, None, limits)
    q, direction = start.copy(), 1
    for _ in range(800):
        solution, direction = solve(q, target, np.zeros(layout.num_tasks), weights, direction)
        assert abs(float(law.jacobian(q)[0] @ solution.configuration_rate)) <= 1e-12  # the no-slip row
        q = q + 0.01 * solution.configuration_rate
    reached = law.task_vector(q)
    assert np.max(np.abs(reached[:3] - target[:3])) <= tolerance, reached - target
    if tip_task == "pose":
        assert np.max(np.abs(orientation_error(target[3:], reached[3:]))) <= tolerance
    assert np.max(np.abs(start[:3] - q[:3])) > 0.05  # not vacuous: the base moved


def test_a_state_no_rates_can_honour_raises_in_every_form():
    # The elbow 0.5 rad past its upper limit: its damper asks thetadot <= -0.75 rad/s, its rate limit allows
    # -0.5 at most, and the differential IK's look-ahead (0.1 s) asks -5 rad/s.
    scenario = load_scenario("paper")
    plan = make_control_plan(scenario)
    law = ConfigurationControlLaw(scenario.geometry, plan.tasks)
    limits = scenario.geometry.drive.with_own_limits(
        RateLimits(max_joint_rates=np.full(2, 0.5), joint_lower=np.full(2, -3.0), joint_upper=np.full(2, 2.0))
    )
    q = np.asarray(scenario.initial_configuration, float)
    q[law.layout.joint(2)] = 2.5
    arguments = (q, law.task_vector(q), np.zeros(4), plan.phase_weights[0], 1)
    for solve in (HolisticQP(law, limits), DifferentialIk(law, limits)):
        with pytest.raises(InfeasibleRatesError, match=r"at q = \["):
            solve(*arguments)
    with pytest.raises(InfeasibleRatesError):
        solve_holistic_plain(law, *arguments[:4], limits)


@pytest.mark.parametrize("solver", BASELINES)
def test_the_diagnostics_are_of_the_rows_dls_reports(paper, solver):
    plan = make_control_plan(paper)
    law = ConfigurationControlLaw(paper.geometry, plan.tasks)
    q = np.asarray(paper.initial_configuration, float)
    weights = plan.phase_weights[0]
    problem = RateProblem(law, q, law.task_vector(q) + 0.01, np.zeros(4), weights, None, RateLimits(), 1)
    baseline, _ = SOLVERS[solver].solve(problem)
    dls, _ = SOLVERS["dls"].solve(problem)
    np.testing.assert_array_equal(baseline.jacobian, dls.jacobian)
    assert baseline.singularity_measure == pytest.approx(dls.singularity_measure, rel=1e-12)
    assert baseline.jacobian_determinant == pytest.approx(dls.jacobian_determinant, rel=1e-12)


# reverse.yaml (a 0.09 rad steering limit, the target behind the rover), measured at 4 s: holistic 7.6e-5 m
# from the tip target and 1.4e-3 rad from the heading's, diffik 7.4e-4 m and 2.3e-3 rad (the clipped steering
# slows the heading's last correction; the dls run's criterion allows 5e-3 rad).
@pytest.mark.parametrize(("solver", "tip_tolerance"), [("holistic", 2e-4), ("diffik", 2e-3)])
def test_each_baseline_reverses_the_car_like_rover_under_a_steering_limit(simulate_scenario, solver, tip_tolerance):
    result = simulate_scenario("reverse", overrides={"controller.solver": solver})
    assert result.completed, result.stop_reason
    final = result.signals["task"][-1]
    assert np.max(np.abs(final[:2] - [-0.35, 0.08])) <= tip_tolerance, final
    assert abs(final[2] - 0.2) <= 5e-3, final
    command = result.signals["command"]
    assert command[:, 0].min() < -0.1  # it drove in reverse
    assert np.abs(command[:, 1]).max() <= 0.09 + 1e-12  # and the steering limit held


def test_the_steering_cone_of_one_driving_direction_bounds_no_reduced_velocity():
    scenario = load_scenario("reverse")
    plan = make_control_plan(scenario)
    law = ConfigurationControlLaw(scenario.geometry, plan.tasks)
    q = np.asarray(scenario.initial_configuration, float)
    basis = reduced_velocity_basis(law.jacobian(q)[law.layout.constraint_rows], law.layout)
    lower, upper = reduced_velocity_bounds(law, q, basis, plan.limits)
    # Forward-only (v >= 0) would come from the forward cone's row -forward . qdot <= 0.
    assert np.all(np.isinf(lower)) and np.all(np.isinf(upper)), (lower, upper)
