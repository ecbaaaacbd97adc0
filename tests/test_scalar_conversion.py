"""Scalar conversion: the plant converts to AutoDiffXd and Expression, the closed loop to AutoDiffXd."""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.autodiffutils import AutoDiffXd, ExtractGradient, InitializeAutoDiff
from pydrake.symbolic import Expression, Variable, cos, sin
from pydrake.systems.analysis import Simulator, Simulator_

from roverarm_drake.control.law import ConfigurationControlLaw
from roverarm_drake.control.linearization import closed_loop_jacobian
from roverarm_drake.model import DifferentialDrive, planar_rover_arm
from roverarm_drake.model.kinematics import RoverArmGeometry
from roverarm_drake.run.builders import make_kinematic_diagram
from roverarm_drake.scenario.schema import load_scenario
from roverarm_drake.systems.rover_arm_plant import NonholonomicRoverArmPlant

GEOMETRY = RoverArmGeometry(0.2, (0.1, 0.1))


def _symbolic_derivatives(plant):
    symbolic = plant.ToSymbolic()
    context = symbolic.CreateDefaultContext()
    q = [Variable(name) for name in ("x_f", "y_f", "phi", "theta_1", "theta_2")]
    u = [Variable(name) for name in ("v", "u", "thetadot_1", "thetadot_2")]
    context.SetContinuousState([Expression(v) for v in q])
    symbolic.get_input_port(0).FixValue(context, [Expression(v) for v in u])
    return q, u, symbolic.EvalTimeDerivatives(context).CopyToVector()


def test_the_plants_symbolic_derivatives_are_eq_8():
    q, (v, gamma, *arm), qdot = _symbolic_derivatives(NonholonomicRoverArmPlant(GEOMETRY, np.zeros(5)))
    phi = q[2]
    expected = [v * cos(phi + gamma), v * sin(phi + gamma), v * sin(gamma) / 0.2, arm[0], arm[1]]
    for got, want in zip(qdot, expected, strict=True):
        assert got.EqualTo(want if isinstance(want, Expression) else Expression(want)), (got, want)


def test_a_differential_drive_plant_reads_back_its_equations():
    drive = DifferentialDrive(axle_offset=0.1, track_width=0.3, wheel_radius=0.05)
    q, (v, omega, *arm), qdot = _symbolic_derivatives(NonholonomicRoverArmPlant(planar_rover_arm(drive, (0.1, 0.1))))
    phi = q[2]
    expected = [v * cos(phi) - 0.1 * omega * sin(phi), v * sin(phi) + 0.1 * omega * cos(phi), omega, *arm]
    for got, want in zip(qdot, expected, strict=True):
        want = want if isinstance(want, Expression) else Expression(want)
        assert got.Expand().EqualTo(want.Expand()), (got, want)


def test_the_autodiff_plant_gives_the_jacobian_of_eq_8():
    plant = NonholonomicRoverArmPlant(GEOMETRY, np.zeros(5)).ToAutoDiffXd()
    context = plant.CreateDefaultContext()
    q = np.array([0.3, 0.15, 0.4, -1.3, 2.6])
    command = np.array([0.2, 0.3, 1.0, -1.0])
    context.SetContinuousState([AutoDiffXd(value) for value in q])
    plant.get_input_port(0).FixValue(context, InitializeAutoDiff(command).flatten())
    jacobian = ExtractGradient(plant.EvalTimeDerivatives(context).CopyToVector())
    v, gamma, length = command[0], command[1], 0.2
    heading = q[2] + gamma
    expected = np.zeros((5, 4))
    expected[:3, 0] = [np.cos(heading), np.sin(heading), np.sin(gamma) / length]
    expected[:3, 1] = [-v * np.sin(heading), v * np.cos(heading), v * np.cos(gamma) / length]
    expected[3, 2] = expected[4, 3] = 1.0
    np.testing.assert_allclose(jacobian, expected, atol=1e-15)


# The closed loop: ToAutoDiffXd, gradients through a simulation, and its linearization.

STEP = 0.01


def _tip_at_tau(diagram, scalar, q0, gains, tau):
    """The tip at ``tau`` of a run with fixed-step RK3 (the Simulator's default integrator)."""
    simulator = Simulator_[scalar](diagram) if scalar is not float else Simulator(diagram)
    integrator = simulator.get_mutable_integrator()
    assert "RungeKutta3" in type(integrator).__name__
    integrator.set_fixed_step_mode(True)
    integrator.set_maximum_step_size(STEP)
    context = simulator.get_mutable_context()
    plant = diagram.GetSubsystemByName("nonholonomic_rover_arm_plant")
    controller = diagram.GetSubsystemByName("configuration_controller")
    plant.GetMyMutableContextFromRoot(context).SetContinuousState(q0)
    controller.GetMyMutableContextFromRoot(context).get_mutable_numeric_parameter(2).SetFromVector(gains)
    simulator.Initialize()
    simulator.AdvanceTo(tau)
    return plant.GetOutputPort("end_effector_position").Eval(plant.GetMyContextFromRoot(context))


def test_the_kinematic_diagram_converts_to_autodiff(paper):
    float_diagram = make_kinematic_diagram(paper).diagram
    converted = float_diagram.ToAutoDiffXd()
    contexts = float_diagram.CreateDefaultContext(), converted.CreateDefaultContext()
    for context in contexts:
        context.SetTime(0.5)
    expected = float_diagram.EvalTimeDerivatives(contexts[0]).CopyToVector()
    got = np.array([x.value() for x in converted.EvalTimeDerivatives(contexts[1]).CopyToVector()])
    np.testing.assert_allclose(got, expected, rtol=1e-14, atol=1e-14)


def test_the_autodiff_simulation_gives_the_gradient_of_the_tip_wrt_q0_and_k(paper):
    # Derivatives with respect to the start q0 (the plant's initial state, the desired
    # trajectory fixed) and the end-effector gains K[1], K[2]; central differences of float runs.
    diagram = make_kinematic_diagram(paper).diagram
    q0, gains = np.asarray(paper.initial_configuration, float), np.asarray(paper.feedback_gains, float)
    x = np.concatenate([q0, gains[1:3]])
    seeded = InitializeAutoDiff(x).flatten()
    zero = AutoDiffXd(0.0)
    tip = _tip_at_tau(
        diagram.ToAutoDiffXd(), AutoDiffXd, seeded[:5], np.array([zero, seeded[5], seeded[6], zero, zero]), 1.0
    )
    gradient = ExtractGradient(tip)
    h, differences = 1e-6, np.zeros((2, 7))
    for k in range(7):
        for sign in (1.0, -1.0):
            shifted = x.copy()
            shifted[k] += sign * h
            gains_k = np.array([0.0, shifted[5], shifted[6], 0.0, 0.0])
            differences[:, k] += sign * _tip_at_tau(diagram, float, shifted[:5], gains_k, 1.0) / (2 * h)
    # 1e-6 relative to the largest entry (some entries are 0 to round-off).
    np.testing.assert_allclose(gradient, differences, rtol=1e-6, atol=1e-6 * np.abs(differences).max())
    # The tip's error decays as exp(-K t): d tip / d (x_f, y_f) = exp(-0.1) at tau = 1 s.
    np.testing.assert_allclose(np.diag(gradient[:, :2]), np.exp(-0.1), rtol=1e-6)


def test_the_linearized_closed_loop_obeys_edot_equals_minus_k_e(paper):
    # W_v = 0 and a square J: the task error e = X_d - X obeys edot = -K e, so the task rows of J
    # times qdot are Xdot_d + K e, whose derivative with respect to q is -K J_task.
    built = make_kinematic_diagram(paper)
    simulator = Simulator(built.diagram)
    simulator.AdvanceTo(0.5)
    context = simulator.get_context()
    qdot, jacobian_of_rates = closed_loop_jacobian(built.diagram, context)
    q = built.plant.GetMyContextFromRoot(context).get_continuous_state_vector().CopyToVector()
    law = ConfigurationControlLaw(paper.geometry, paper.tasks)
    task_rows = law.jacobian(q)[1:]
    seeded_rows = law.jacobian_any_scalar(InitializeAutoDiff(q).flatten())[1:]
    curvature = ExtractGradient(seeded_rows @ qdot)  # (d J_task / d q) qdot
    gains = np.diag(np.asarray(paper.feedback_gains, float)[1:])
    np.testing.assert_allclose(task_rows @ jacobian_of_rates + curvature, -gains @ task_rows, atol=1e-10)
    np.testing.assert_allclose(qdot, built.diagram.EvalTimeDerivatives(context).CopyToVector(), atol=1e-15)


def test_a_controller_that_branches_on_values_refuses_to_convert():
    # The QP and the singularity-robust schedule decide on values; the limits' scaling converts
    # (tests/test_robot_model.py).
    for name in ("limits_qp", "singularity_crossing"):
        with pytest.raises(RuntimeError, match="converts to AutoDiffXd with the dls solver and no singularity-robust"):
            make_kinematic_diagram(load_scenario(name)).diagram.ToAutoDiffXd()
