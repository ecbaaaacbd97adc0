"""NonholonomicRoverArmPlant: kinematic rover (car-like or differential drive) with a planar arm."""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector_, Context, ContinuousState, LeafSystem_
from pydrake.systems.scalar_conversion import TemplateSystem

from roverarm_drake.drives import drive_of
from roverarm_drake.kinematics import (
    PHI,
    RoverArmGeometry,
    end_effector_position,
    rear_axle_lateral_speed,
)


@TemplateSystem.define("NonholonomicRoverArmPlant_")
def NonholonomicRoverArmPlant_(T):  # noqa: N803 - Drake's template naming
    """The plant for one scalar type ``T`` (float, ``AutoDiffXd``, ``Expression``): ``ToAutoDiffXd()``
    and ``ToSymbolic()`` convert it, and the tests read eq. 8 back from its symbolic derivatives."""

    class Impl(LeafSystem_[T]):
        """Continuous state ``q``; the rover follows its drive model (eq. 8 for the car-like
        rover, :class:`~roverarm_drake.drives.DifferentialDrive`'s equations for a differential
        drive: ``geometry.drive``), the arm integrates ``thetadot``.

        The input holds the physical controls, not ``qdot``, so the wheels cannot
        slip: the no-slip constraint holds by construction and a controller is
        judged by what the rover can really do.

        Input ports:
            command: ``[v, gamma, thetadot_1..n]`` (m/s, rad, rad/s) for the car-like rover,
                ``[v, omega, thetadot_1..n]`` (m/s, rad/s, rad/s) for a differential drive; size 2 + n.

        Output ports:
            configuration: ``q = [x_f, y_f, phi, theta_1..n]`` (m, rad), size n + 3 (state).
            end_effector_position: ``[x_e, y_e]`` in the world frame (m), size 2 (state only).
            rear_axle_lateral_speed: sideways speed of the midpoint R of the axle that cannot
                slip (the rear axle; a differential drive's wheel axle) (m/s), size 1; depends on ``command``.
            wheel_speeds: differential drive only: ``[left, right]`` wheel speeds
                ``(v -/+ omega w / 2) / rho`` (rad/s), size 2; depends on ``command``.
        """

        def _construct(
            self, geometry: RoverArmGeometry, initial_configuration: np.ndarray | None = None, converter=None
        ) -> None:
            LeafSystem_[T].__init__(self, converter)
            self._geometry = geometry
            self._drive = drive_of(geometry)
            n = geometry.num_links
            if initial_configuration is None:
                initial_configuration = np.zeros(geometry.num_configurations)
            initial_configuration = np.asarray(initial_configuration, float)
            if initial_configuration.shape != (geometry.num_configurations,):
                raise ValueError(
                    f"initial_configuration must have {geometry.num_configurations} entries, "
                    f"got {initial_configuration.shape}"
                )
            self._initial_configuration = initial_configuration
            self._command_port = self.DeclareVectorInputPort("command", 2 + n)
            state_index = self.DeclareContinuousState(BasicVector_[T]([T(v) for v in initial_configuration]))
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
            if hasattr(self._drive, "wheel_speeds"):
                self.DeclareVectorOutputPort(
                    "wheel_speeds",
                    2,
                    self._calc_wheel_speeds,
                    prerequisites_of_calc={self._command_port.ticket()},
                )

        def _construct_copy(self, other, converter=None) -> None:
            Impl._construct(self, other._geometry, other._initial_configuration, converter=converter)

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
            return self._drive.configuration_rate(phi, self._command_port.Eval(context))

        def DoCalcTimeDerivatives(self, context: Context, derivatives: ContinuousState) -> None:
            derivatives.get_mutable_vector().SetFromVector(self._configuration_rate(context))

        def _calc_rear_axle_lateral_speed(self, context: Context, output) -> None:
            phi = context.get_continuous_state_vector().GetAtIndex(PHI)
            rates = self._configuration_rate(context)
            output.SetAtIndex(0, rear_axle_lateral_speed(phi, rates, self._geometry.rover_length))

        def _calc_wheel_speeds(self, context: Context, output) -> None:
            command = self._command_port.Eval(context)
            output.SetFromVector(self._drive.wheel_speeds(command[0], command[1]))

    return Impl


#: The float plant (``NonholonomicRoverArmPlant_[float]``).
NonholonomicRoverArmPlant = NonholonomicRoverArmPlant_[None]
