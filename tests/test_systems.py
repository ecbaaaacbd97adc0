"""Each LeafSystem against its own contract, with fixed inputs."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose
from pydrake.systems.analysis import Simulator

from roverarm_drake.control.law import ControlWeights, SingularJacobianError
from roverarm_drake.model.kinematics import RoverArmGeometry, end_effector_position, rover_rates_from_controls
from roverarm_drake.model.tasks import ElbowAngle, JointAngle, RoverHeading
from roverarm_drake.multibody.diagram import make_multibody_diagram
from roverarm_drake.run.builders import make_kinematic_diagram
from roverarm_drake.run.simulation import simulate
from roverarm_drake.scenario.schema import load_scenario
from roverarm_drake.systems.configuration_controller import ConfigurationController
from roverarm_drake.systems.rover_arm_plant import NonholonomicRoverArmPlant
from roverarm_drake.systems.task_trajectory_source import TaskTrajectorySource, straight_line_task_trajectory

from .conftest import REPO, SCENARIOS, shipped_scenarios

CONTROLLER_DIAGNOSTICS = (
    "nonholonomic_residual",
    "jacobian_determinant",
    "singularity_measure",
    "damping",
    "limit_scaling",
    "active_phase",
)
GEOMETRY = RoverArmGeometry(0.2, (0.1, 0.1))
TASKS = [RoverHeading(), ElbowAngle(2)]
Q0 = np.array([0.30, 0.15, 0.0, np.radians(-75), np.radians(150)])
PAPER_WEIGHTS = ControlWeights(np.zeros(5), np.ones(5), np.array([0, 0.1, 0.1, 0, 0]))


def fixed_controller(weights=PAPER_WEIGHTS, q=Q0, desired=None, rate=None, tasks=TASKS):
    controller = ConfigurationController(GEOMETRY, tasks, weights)
    context = controller.CreateDefaultContext()
    law = controller.law
    desired = law.task_vector(q) + 0.01 if desired is None else desired
    rate = np.array([0.3, 0.3, 0.5, 1.0][: law.num_tasks]) if rate is None else rate
    controller.GetInputPort("configuration").FixValue(context, q)
    controller.GetInputPort("desired_task").FixValue(context, desired)
    controller.GetInputPort("desired_task_rate").FixValue(context, rate)
    return controller, context, desired, rate


def test_plant_derivatives_follow_eq8():
    plant = NonholonomicRoverArmPlant(GEOMETRY, Q0)
    context = plant.CreateDefaultContext()
    rng = np.random.default_rng(0)
    for _ in range(10):
        q = rng.uniform(-2, 2, 5)
        command = rng.uniform(-1, 1, 4)
        plant.set_configuration(context, q)
        plant.GetInputPort("command").FixValue(context, command)
        derivatives = plant.EvalTimeDerivatives(context).CopyToVector()
        expected_rover = [
            command[0] * np.cos(q[2] + command[1]),
            command[0] * np.sin(q[2] + command[1]),
            command[0] * np.sin(command[1]) / GEOMETRY.rover_length,
        ]
        assert_allclose(derivatives[:3], expected_rover, atol=1e-15)
        assert_allclose(derivatives[3:], command[2:], atol=0)
        assert_allclose(plant.GetOutputPort("configuration").Eval(context), q, atol=0)
        assert_allclose(
            plant.GetOutputPort("end_effector_position").Eval(context), end_effector_position(q, GEOMETRY), atol=0
        )
        assert abs(plant.GetOutputPort("rear_axle_lateral_speed").Eval(context)[0]) < 1e-15


def test_plant_has_no_direct_feedthrough_to_its_state_outputs():
    plant = NonholonomicRoverArmPlant(GEOMETRY, Q0)
    command = plant.GetInputPort("command").get_index()
    for name in ("configuration", "end_effector_position"):
        assert not plant.HasDirectFeedthrough(command, plant.GetOutputPort(name).get_index()), name
    assert plant.HasDirectFeedthrough(command, plant.GetOutputPort("rear_axle_lateral_speed").get_index())


def test_controller_has_direct_feedthrough_from_configuration_to_command():
    controller, _, _, _ = fixed_controller()
    q_index = controller.GetInputPort("configuration").get_index()
    command = controller.GetOutputPort("command").get_index()
    assert controller.HasDirectFeedthrough(q_index, command)
    assert controller.HasDirectFeedthrough(controller.GetInputPort("desired_task_rate").get_index(), command)


def test_square_controller_solves_j_qdot_equals_rhs():
    controller, context, desired, rate = fixed_controller()
    law = controller.law
    qdot = controller.GetOutputPort("configuration_rate").Eval(context)
    rhs = np.concatenate([[0.0], rate + PAPER_WEIGHTS.gains[1:] * (desired - law.task_vector(Q0))])
    assert_allclose(law.jacobian(Q0) @ qdot, rhs, atol=1e-14)
    assert abs(controller.GetOutputPort("nonholonomic_residual").Eval(context)[0]) < 1e-15
    tip_x = 0.1 * np.cos(Q0[3]) + 0.1 * np.cos(Q0[3] + Q0[4])
    assert_allclose(controller.GetOutputPort("jacobian_determinant").Eval(context)[0], tip_x, rtol=1e-12)


def test_command_reproduces_the_solved_rates_through_eq8():
    controller, context, _, _ = fixed_controller()
    qdot = controller.GetOutputPort("configuration_rate").Eval(context)
    command = controller.GetOutputPort("command").Eval(context)
    assert_allclose(rover_rates_from_controls(Q0[2], command[0], command[1], 0.2), qdot[:3], atol=1e-14)
    assert_allclose(command[2:], qdot[3:], atol=0)


def test_damped_controller_minimises_the_weighted_cost():
    """With W_v > 0, eq. 24 is the least-squares solution of the stacked, weighted system."""
    weights = ControlWeights(np.array([0.5, 0.5, 0.1, 0.01, 0.02]), np.array([10, 1, 2, 0.5, 0.3]), PAPER_WEIGHTS.gains)
    controller, context, desired, rate = fixed_controller(weights)
    law = controller.law
    rhs = np.concatenate([[0.0], rate + weights.gains[1:] * (desired - law.task_vector(Q0))])
    stacked = np.vstack([np.sqrt(weights.task)[:, None] * law.jacobian(Q0), np.diag(np.sqrt(weights.velocity))])
    expected, *_ = np.linalg.lstsq(stacked, np.concatenate([np.sqrt(weights.task) * rhs, np.zeros(5)]), rcond=None)
    assert_allclose(controller.GetOutputPort("configuration_rate").Eval(context), expected, atol=1e-12)


def test_non_square_task_set_with_damping():
    """One extra task on a two-link arm: J is 4 x 5, solvable only with W_v > 0."""
    weights = ControlWeights(np.full(5, 1e-3), np.ones(4), np.zeros(4))
    controller, context, _, _ = fixed_controller(weights, tasks=[JointAngle(1)])
    qdot = controller.GetOutputPort("configuration_rate").Eval(context)
    assert qdot.shape == (5,) and np.all(np.isfinite(qdot))
    with pytest.raises(ValueError, match="square"):
        ConfigurationController(GEOMETRY, [JointAngle(1)], ControlWeights(np.zeros(5), np.ones(4), np.zeros(4)))


def test_weights_change_on_a_live_context():
    controller, context, _, _ = fixed_controller()
    before = controller.GetOutputPort("command").Eval(context).copy()
    damped = ControlWeights(np.full(5, 10.0), np.ones(5), PAPER_WEIGHTS.gains)
    controller.set_weights(context, damped)
    after = controller.GetOutputPort("command").Eval(context)
    assert_allclose(controller.weights(context).velocity, damped.velocity)
    assert np.linalg.norm(after[2:]) < 0.5 * np.linalg.norm(before[2:])
    with pytest.raises(ValueError, match="gains"):
        controller.set_weights(context, ControlWeights(np.zeros(5), np.ones(5), np.array([0.1, 0, 0, 0, 0])))


def test_singular_jacobian_without_damping_raises():
    q = Q0.copy()
    # Tip on the vehicle's lateral axis: l1 cos(th1) + l2 cos(th1 + th2) = 0 with th2 = 150 deg at th1 = -165 deg.
    q[3] = np.radians(-165)
    controller, context, _, _ = fixed_controller(q=q)
    with pytest.raises(SingularJacobianError, match="det J"):
        controller.GetOutputPort("command").Eval(context)


def test_steering_angle_is_kept_while_at_rest():
    controller, context, _, _ = fixed_controller()
    moving = controller.GetOutputPort("command").Eval(context).copy()
    context.SetDiscreteState(0, [moving[1], 1.0])  # group 0: [steering memory, direction]
    # At the target with zero desired rate the rover stops: v = 0 and gamma holds.
    controller.GetInputPort("desired_task").FixValue(context, controller.law.task_vector(Q0))
    controller.GetInputPort("desired_task_rate").FixValue(context, np.zeros(4))
    resting = controller.GetOutputPort("command").Eval(context)
    assert resting[0] == 0.0
    assert resting[1] == moving[1]


def test_trajectory_source_follows_eq30_then_holds():
    start, target = np.array([0.0, 1.0, 2.0]), np.array([1.0, 3.0, 2.5])
    source = TaskTrajectorySource(straight_line_task_trajectory(start, target, 2.0))
    simulator = Simulator(source)
    context = simulator.get_mutable_context()
    simulator.AdvanceTo(0.5)
    assert_allclose(source.GetOutputPort("desired_task").Eval(context), start + 0.25 * (target - start), atol=1e-15)
    assert_allclose(source.GetOutputPort("desired_task_rate").Eval(context), (target - start) / 2.0, atol=1e-15)
    simulator.AdvanceTo(2.0)
    # At t = tau the step that ends there still sees the motion's rate (the left limit) ...
    assert_allclose(source.GetOutputPort("desired_task").Eval(context), target, atol=1e-15)
    assert_allclose(source.GetOutputPort("desired_task_rate").Eval(context), (target - start) / 2.0, atol=1e-15)
    # ... and once the end-of-motion event has run, every later step sees zero.
    simulator.AdvanceTo(2.0 + 1e-9)
    assert_allclose(source.GetOutputPort("desired_task_rate").Eval(context), 0.0, atol=0)
    simulator.AdvanceTo(5.0)
    assert_allclose(source.GetOutputPort("desired_task").Eval(context), target, atol=1e-15)
    assert_allclose(source.GetOutputPort("desired_task_rate").Eval(context), 0.0, atol=0)


@pytest.mark.parametrize("time_scaling", ["linear", "quintic"])
def test_the_trajectory_is_the_phase_motions_eq30_as_polynomials(time_scaling):
    from roverarm_drake.control.motion import PhaseMotion

    start, target, duration = np.array([0.3, -0.2, 1.5]), np.array([0.65, 0.45, 0.52]), 0.7
    trajectory = straight_line_task_trajectory(start, target, duration, time_scaling=time_scaling)
    rate = trajectory.MakeDerivative(1)
    motion = PhaseMotion(0.0, duration, target, np.ones(3, bool), time_scaling)
    for time in np.linspace(0.0, duration, 29):
        # The same line (one formula, evaluated as PhaseMotion does or as Drake's polynomials): to rounding.
        assert_allclose(trajectory.value(time)[:, 0], motion.desired(start, time), rtol=0, atol=1e-14)
        assert_allclose(rate.value(time)[:, 0], motion.desired_rate(start, time), rtol=0, atol=1e-13)


def test_trajectory_source_rejects_a_zero_duration():
    with pytest.raises(ValueError, match=r"motion\.duration"):
        straight_line_task_trajectory(np.zeros(2), np.ones(2), 0.0)


def test_hadamard_ratio_with_known_row_norms_equals_the_generic_one():
    from scipy.linalg import lapack

    from roverarm_drake.control.law import ConfigurationControlLaw, hadamard_ratio
    from roverarm_drake.model.tasks import Manipulability

    rng = np.random.default_rng(3)
    for tasks in ([RoverHeading(), ElbowAngle(2)], [Manipulability(), JointAngle(1)]):
        law = ConfigurationControlLaw(GEOMETRY, tasks)
        for q in rng.uniform(-2, 2, size=(5, 5)):
            jacobian = law.jacobian(q)
            lu_factors = lapack.dgetrf(jacobian)[0]
            assert_allclose(law._hadamard_ratio(jacobian, lu_factors), hadamard_ratio(jacobian), rtol=1e-12)


@pytest.mark.parametrize(
    "weights", [PAPER_WEIGHTS, ControlWeights(np.full(5, 0.01), np.ones(4), np.array([0, 1, 1, 0]))]
)
def test_the_diagnostics_port_holds_each_diagnostic_port_s_value(weights):
    """The one vector a logger records equals, slice by slice, the named ports it stands for (exactly)."""
    tasks = TASKS if weights is PAPER_WEIGHTS else TASKS[:1]
    for q in (Q0, Q0 + np.array([0.1, -0.2, 0.3, 0.2, -0.4])):
        controller, context, _, _ = fixed_controller(weights=weights, q=q, tasks=tasks)
        diagnostics = controller.GetOutputPort("diagnostics").Eval(context)
        layout = controller.diagnostics_layout
        assert list(layout) == ["task", *CONTROLLER_DIAGNOSTICS]
        assert sum(cut.stop - cut.start for cut in layout.values()) == diagnostics.size == 9 + len(tasks)
        for name, cut in layout.items():
            np.testing.assert_array_equal(diagnostics[cut], controller.GetOutputPort(name).Eval(context), err_msg=name)


def test_a_diagram_logs_only_the_ports_asked_for_and_the_same_values():
    scenario = load_scenario("paper")
    full = make_kinematic_diagram(scenario)
    lean = make_kinematic_diagram(scenario, logged_ports=("configuration", "diagnostics"))
    assert set(lean.loggers) == {"configuration", "diagnostics"}
    results = []
    for built in (full, lean):
        simulator = Simulator(built.diagram)
        simulator.AdvanceTo(0.5)
        results.append(built.logged_signals(simulator.get_context()))
    (times, signals), (lean_times, lean_signals) = results
    assert set(lean_signals) == {"configuration", "task", *CONTROLLER_DIAGNOSTICS}
    np.testing.assert_array_equal(lean_times, times)
    for name, values in lean_signals.items():
        np.testing.assert_array_equal(values, signals[name], err_msg=name)
    with pytest.raises(ValueError, match="logged_ports: torque not among configuration"):
        make_kinematic_diagram(scenario, logged_ports=("configuration", "torque"))


def test_a_multibody_diagram_logs_its_measurements_unless_told_otherwise():
    scenario = load_scenario("paper_multibody")
    assert {"rear_axle_forward_speed", "chassis_tilt"} <= set(make_multibody_diagram(scenario).loggers)
    lean = make_multibody_diagram(scenario, logged_ports=("configuration", "chassis_tilt"))
    assert set(lean.loggers) == {"configuration", "chassis_tilt"}


KINEMATIC_SCENARIOS = [
    param for param in shipped_scenarios() if load_scenario(SCENARIOS / f"{param.values[0]}.yaml").plant == "kinematic"
]


@pytest.mark.parametrize("name", KINEMATIC_SCENARIOS)
def test_the_diagnostics_port_holds_the_named_ports_in_every_shipped_scenario(name):
    """Phases, limits, the QP, damping, a differential drive: 0.3 s into each run, each slice of the
    logged vector equals its named port exactly; converted to AutoDiffXd where the scenario converts."""
    scenario = load_scenario(REPO / "sims" / "scenarios" / f"{name}.yaml")
    built = make_kinematic_diagram(scenario)
    simulator = Simulator(built.diagram)
    simulator.AdvanceTo(0.3)
    diagrams = [(built.diagram, simulator.get_context())]
    try:
        autodiff = built.diagram.ToAutoDiffXd()
    except RuntimeError:  # limits, the QP or damping: the controller converts without them only
        autodiff = None
    assert autodiff is not None or name not in {"paper", "diff_drive", "three_link"}
    if autodiff is not None:
        context = autodiff.CreateDefaultContext()
        context.SetTimeStateAndParametersFrom(simulator.get_context())
        diagrams.append((autodiff, context))
    for diagram, root in diagrams:
        controller = diagram.GetSubsystemByName("configuration_controller")
        context = controller.GetMyContextFromRoot(root)

        vector = _port_values(controller, context, "diagnostics")
        for signal, cut in controller.diagnostics_layout.items():
            np.testing.assert_array_equal(vector[cut], _port_values(controller, context, signal), err_msg=signal)


def _port_values(system, context, port_name: str) -> np.ndarray:
    """An output port's value as floats (the values of AutoDiffXd entries)."""
    value = system.GetOutputPort(port_name).Eval(context)
    return np.array([entry.value() for entry in value]) if value.dtype == object else value


def test_the_controller_solves_once_per_state_for_every_port_and_the_memory_update(monkeypatch):
    import dataclasses

    from roverarm_drake.control.solvers import SOLVERS, SolverEntry, solve_damped_least_squares
    from roverarm_drake.run.simulation import simulate

    solves = []

    def counted(problem):
        solves.append(
            b"".join(np.asarray(v).tobytes() for v in (problem.q, problem.desired_task, problem.desired_task_rate))
        )
        return solve_damped_least_squares(problem)

    monkeypatch.setitem(SOLVERS, "counted", SolverEntry(counted, "eq. 25, its calls counted"))
    paper = load_scenario("paper")
    scenario = dataclasses.replace(paper, controller=dataclasses.replace(paper.controller, solver="counted"))
    built = make_kinematic_diagram(scenario)
    context = built.diagram.CreateDefaultContext()
    controller_context = built.controller.GetMyContextFromRoot(context)
    for port in ("command", "diagnostics", "limit_scaling", "configuration_rate", "command"):
        built.controller.GetOutputPort(port).Eval(controller_context)
    assert len(solves) == 1  # one cache entry behind every output
    solves.clear()
    result = simulate(scenario, name="counted")
    assert result.success, result.failure_reason
    # Every derivative evaluation, log sample and memory update at a state shares one solve; arguments
    # met again (the first stage of each error-controlled step, the rover at rest) are not solved again.
    assert len(solves) <= result.num_derivative_evaluations, (len(solves), result.num_derivative_evaluations)
    assert len(solves) == len(set(solves))


def test_the_controllers_lazy_memory_reads_what_its_plain_form_reads():
    # _MemoryOf (the command path's memory, read only when the drive asks) against _memory_plain, on a
    # context whose memory was written: the same floats, entry by entry, and the same length.
    from roverarm_drake.systems.configuration_controller import _memory_plain, _MemoryOf

    built = make_kinematic_diagram(load_scenario("reverse"))
    controller = built.controller
    context = controller.CreateDefaultContext()
    index = controller._memory_index
    for written in ([0.0, 1.0], [0.25, -1.0], [-1.2, 1.0]):
        context.get_mutable_discrete_state(index).SetFromVector(written)
        lazy, plain = _MemoryOf(context, index), _memory_plain(context, index)
        assert plain == written
        assert [lazy[1], lazy[0]] == [plain[1], plain[0]] and len(lazy) == len(plain) == 2
        assert all(type(lazy[k]) is type(plain[k]) is float for k in range(2))


@pytest.mark.parametrize("name", ["paper", "three_link", "omni", "diff_drive", "turn_in_place", "phases", "reverse"])
def test_the_command_port_writes_the_limited_entrys_command(name):
    # Without limits the float command port computes its command in its own calc (no tuple); the limited
    # entry (which the diagnostics read) builds it through _make_limit. The same floats, bit for bit, at
    # states spread over the motion and after it (the rover at rest) and with each memory a drive may
    # hold; reverse (with limits) holds the limited path to it too.
    scenario = load_scenario(name)
    built = make_kinematic_diagram(scenario)
    controller, plant = built.controller, built.plant
    assert controller.limits.unlimited == (name != "reverse")
    context = built.diagram.CreateDefaultContext()
    own, plant_context = controller.GetMyContextFromRoot(context), plant.GetMyContextFromRoot(context)
    run = simulate(scenario, name=name)
    samples = [*range(0, len(run.times), 40), len(run.times) - 1]
    speeds = []
    for k in samples:
        context.SetTime(float(run.times[k]))
        plant.set_configuration(plant_context, run.signals["configuration"][k])
        for memory in ([0.0, 1.0], [0.3, -1.0]):
            own.get_mutable_discrete_state(controller._memory_index).SetFromVector(memory)
            command = controller.GetOutputPort("command").Eval(own)
            assert np.array_equal(command, controller._solved(own).limited.command), (name, k, memory)
            speeds.append(abs(command[0]))
    # The last sample is the rover at rest (where the car-like rover's memory decides gamma).
    assert len(speeds) == 2 * len(samples) >= 8 and min(speeds) < 1e-3, (len(speeds), min(speeds))
