"""Scalar conversion: the kinematic plant converts to AutoDiffXd and Expression."""

from __future__ import annotations

import numpy as np
from pydrake.autodiffutils import AutoDiffXd, ExtractGradient, InitializeAutoDiff
from pydrake.symbolic import Expression, Variable, cos, sin

from roverarm_drake.drives import DifferentialDrive, geometry_on
from roverarm_drake.kinematics import RoverArmGeometry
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
    q, (v, omega, *arm), qdot = _symbolic_derivatives(NonholonomicRoverArmPlant(geometry_on(drive, (0.1, 0.1))))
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
