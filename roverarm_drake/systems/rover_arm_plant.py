"""NonholonomicRoverArmPlant: kinematic car-like rover with a planar arm."""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, Context, ContinuousState, LeafSystem

from roverarm_drake.kinematics import (
    PHI,
    RoverArmGeometry,
    configuration_rate_from_command,
    end_effector_position,
    rear_axle_lateral_speed,
)


class NonholonomicRoverArmPlant(LeafSystem):
    """Continuous state ``q``; the rover follows eq. 8, the arm integrates ``thetadot``.

    The input holds the physical controls, not ``qdot``, so the rear wheels
    cannot slip: the no-slip constraint holds by construction and a controller
    is judged by what the rover can really do.

    Input ports:
        command: ``[v, gamma, thetadot_1..n]`` (m/s, rad, rad/s), size 2 + n.

    Output ports:
        configuration: ``q = [x_f, y_f, phi, theta_1..n]`` (m, rad), size n + 3 (state).
        end_effector_position: ``[x_e, y_e]`` in the world frame (m), size 2 (state only).
        rear_axle_lateral_speed: sideways speed of the rear-axle midpoint (m/s), size 1;
            depends on ``command``.
    """

    def __init__(self, geometry: RoverArmGeometry, initial_configuration: np.ndarray | None = None) -> None:
        super().__init__()
        self._geometry = geometry
        n = geometry.num_links
        if initial_configuration is None:
            initial_configuration = np.zeros(geometry.num_configurations)
        initial_configuration = np.asarray(initial_configuration, float)
        if initial_configuration.shape != (geometry.num_configurations,):
            raise ValueError(
                f"initial_configuration must have {geometry.num_configurations} entries, "
                f"got {initial_configuration.shape}"
            )
        self._command_port = self.DeclareVectorInputPort("command", 2 + n)
        state_index = self.DeclareContinuousState(BasicVector(initial_configuration))
        self.DeclareStateOutputPort("configuration", state_index)
        self.DeclareVectorOutputPort(
            "end_effector_position",
            2,
            lambda context, out: out.SetFromVector(end_effector_position(self._configuration(context), geometry)),
            prerequisites_of_calc={self.xc_ticket()},
        )
        self.DeclareVectorOutputPort(
            "rear_axle_lateral_speed",
            1,
            self._calc_rear_axle_lateral_speed,
            prerequisites_of_calc={self.xc_ticket(), self._command_port.ticket()},
        )

    @property
    def geometry(self) -> RoverArmGeometry:
        """Rover and arm lengths."""
        return self._geometry

    def set_configuration(self, context: Context, configuration: np.ndarray) -> None:
        """Set ``q`` in this plant's ``context``."""
        context.get_mutable_continuous_state_vector().SetFromVector(configuration)

    @staticmethod
    def _configuration(context: Context) -> np.ndarray:
        return context.get_continuous_state_vector().CopyToVector()

    def _configuration_rate(self, context: Context) -> np.ndarray:
        phi = context.get_continuous_state_vector().GetAtIndex(PHI)
        return configuration_rate_from_command(phi, self._command_port.Eval(context), self._geometry.rover_length)

    def DoCalcTimeDerivatives(self, context: Context, derivatives: ContinuousState) -> None:
        derivatives.get_mutable_vector().SetFromVector(self._configuration_rate(context))

    def _calc_rear_axle_lateral_speed(self, context: Context, output: BasicVector) -> None:
        phi = context.get_continuous_state_vector().GetAtIndex(PHI)
        rates = self._configuration_rate(context)
        output.SetAtIndex(0, rear_axle_lateral_speed(phi, rates, self._geometry.rover_length))
