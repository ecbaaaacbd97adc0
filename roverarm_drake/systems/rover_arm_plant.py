"""NonholonomicRoverArmPlant: the kinematic rover (any drive model) with its arm."""

from __future__ import annotations

import sys

import numpy as np
from pydrake.systems.framework import BasicVector_, Context, ContinuousState, LeafSystem_
from pydrake.systems.scalar_conversion import TemplateSystem

from roverarm_drake.model.robot import RoverArm


@TemplateSystem.define("NonholonomicRoverArmPlant_", scope=sys.modules[__name__])
def NonholonomicRoverArmPlant_(T):  # noqa: N803 - Drake's template naming
    """The plant for one scalar type ``T`` (float, ``AutoDiffXd``, ``Expression``): ``ToAutoDiffXd()``
    and ``ToSymbolic()`` convert it, and the tests read eq. 8 back from its symbolic derivatives."""

    class Impl(LeafSystem_[T]):
        """Continuous state ``q``; the base follows its drive model (``robot.drive``: eq. 8 for the
        car-like rover, the unicycle equations of a differential drive, the free planar motion of a
        holonomic base), the arm integrates ``thetadot``.

        The input holds the physical controls, not ``qdot``, so the wheels cannot
        slip: the no-slip constraint holds by construction and a controller is
        judged by what the rover can really do.

        Input ports:
            command: the drive's controls then ``thetadot_1..n``: ``[v, gamma, ..]`` (m/s, rad, rad/s) for
                the car-like rover, ``[v, omega, ..]`` for a differential drive, ``[v_x, v_y, omega, ..]``
                for a holonomic base; size of the robot's ``layout.num_commands``.

        Output ports:
            configuration: ``q = [x_f, y_f, phi, theta_1..n]`` (m, rad), size n + 3 (state).
            end_effector_position: ``[x_e, y_e]`` in the world frame (m), size 2 (state only).
            the drive's ``plant_outputs`` (each depends on ``command``):
                rear_axle_lateral_speed: a drive with a no-slip axle (car-like, differential): the
                    sideways speed of that axle's midpoint R (m/s), size 1;
                wheel_speeds: a differential drive: ``[left, right]`` wheel speeds
                    ``(v -/+ omega w / 2) / rho`` (rad/s), size 2.
        """

        def _construct(
            self, geometry: RoverArm, initial_configuration: np.ndarray | None = None, converter=None
        ) -> None:
            LeafSystem_[T].__init__(self, converter)
            self._geometry = robot = geometry
            self._drive, layout = robot.drive, robot.layout
            self._heading = layout.heading
            size = layout.num_configurations
            if initial_configuration is None:
                initial_configuration = np.zeros(size)
            initial_configuration = np.asarray(initial_configuration, float)
            if initial_configuration.shape != (size,):
                raise ValueError(f"initial_configuration must have {size} entries, got {initial_configuration.shape}")
            self._initial_configuration = initial_configuration
            self._command_port = self.DeclareVectorInputPort("command", layout.num_commands)
            self._configuration_rate = self._make_configuration_rate()
            state_index = self.DeclareContinuousState(BasicVector_[T]([T(v) for v in initial_configuration]))
            self.DeclareStateOutputPort("configuration", state_index)
            self.DeclareVectorOutputPort(
                "end_effector_position",
                layout.num_end_effector,
                lambda context, out: out.SetFromVector(robot.tip_value(self._configuration(context))),
                prerequisites_of_calc={self.xc_ticket()},
            )
            for name, output_size in self._drive.plant_outputs.items():
                self.DeclareVectorOutputPort(
                    name,
                    output_size,
                    self._make_drive_output(name),
                    prerequisites_of_calc={self.xc_ticket(), self._command_port.ticket()},
                )

        def _construct_copy(self, other, converter=None) -> None:
            Impl._construct(self, other._geometry, other._initial_configuration, converter=converter)

        @property
        def geometry(self) -> RoverArm:
            """The robot model."""
            return self._geometry

        def set_configuration(self, context: Context, configuration: np.ndarray) -> None:
            """Set ``q`` in this plant's ``context``."""
            context.get_mutable_continuous_state_vector().SetFromVector(configuration)

        @staticmethod
        def _configuration(context: Context) -> np.ndarray:
            return context.get_continuous_state_vector().CopyToVector()

        def _make_configuration_rate(self):
            """``qdot(context)``: the drive's rates from the heading and the command, with the drive's
            function (``configuration_rate_function``), the heading's index and the input port bound once
            (it runs at every derivative evaluation)."""
            rate_of, heading = self._drive.configuration_rate_function(), self._heading
            command = self._command_port.Eval

            def configuration_rate(context: Context) -> np.ndarray:
                return rate_of(context.get_continuous_state_vector().GetAtIndex(heading), command(context))

            return configuration_rate

        def DoCalcTimeDerivatives(self, context: Context, derivatives: ContinuousState) -> None:
            # ContinuousState.SetFromVector: one call into Drake fewer than through get_mutable_vector().
            derivatives.SetFromVector(self._configuration_rate(context))

        def _make_drive_output(self, name: str):
            def calc(context: Context, output) -> None:
                phi = context.get_continuous_state_vector().GetAtIndex(self._heading)
                command = self._command_port.Eval(context)
                rates = self._drive.configuration_rate(phi, command)
                output.SetFromVector(self._drive.plant_output(name, phi, rates, command))

            return calc

    return Impl


#: The float plant (``NonholonomicRoverArmPlant_[float]``).
NonholonomicRoverArmPlant = NonholonomicRoverArmPlant_[None]
