"""ConfigurationController: the paper's weighted damped-least-squares configuration control."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from pydrake.common.value import Value
from pydrake.systems.framework import (
    BasicVector,
    Context,
    DiscreteValues,
    EventStatus,
    LeafSystem,
    ValueProducer,
)

from roverarm_drake.control import ConfigurationControlLaw, ControlWeights, RateSolution, split_rates
from roverarm_drake.kinematics import PHI, RoverArmGeometry, controls_from_rover_rates
from roverarm_drake.tasks import ExtraTask


class ConfigurationController(LeafSystem):
    """Eq. 25 on the stacked Jacobian, turned into rover and arm commands.

    Each evaluation solves
    ``qdot = (J^T W_t J + W_v)^-1 J^T W_t (Xdot_d + K (X_d - X))`` (directly
    ``J qdot = rhs`` when ``W_v = 0`` and ``J`` is square), then converts the
    rover rates to front-wheel speed and steering angle (eq. 9, generalised to
    reverse driving; see :func:`~roverarm_drake.kinematics.controls_from_rover_rates`).

    ``W_v``, ``W_t`` and ``K`` are numeric parameters of the context: change them
    on a live context between ``AdvanceTo`` calls with :meth:`set_weights`.
    One discrete state holds the last steering angle, kept while the rover is
    at rest (updated once per simulator step).

    Input ports:
        configuration: ``q = [x_f, y_f, phi, theta_1..n]`` (m, rad), size n + 3.
        desired_task: ``X_d = [x_e, y_e, z_1..r]``, size 2 + r.
        desired_task_rate: ``Xdot_d``, size 2 + r.

    Output ports:
        command: ``[v, gamma, thetadot_1..n]`` (m/s, rad, rad/s), size 2 + n.
        configuration_rate: the solved ``qdot``, size n + 3.
        task: the actual task vector ``X(q)``, size 2 + r.
        nonholonomic_residual: ``[sin phi, -cos phi, l, 0..] . qdot`` (m/s), size 1.
        jacobian_determinant: ``det J`` (``sqrt(det J J^T)`` if not square), size 1.
    """

    def __init__(
        self,
        geometry: RoverArmGeometry,
        tasks: Sequence[ExtraTask],
        weights: ControlWeights,
        speed_deadband: float = 1e-9,
        singular_tolerance: float = 1e-6,
    ) -> None:
        super().__init__()
        self._law = ConfigurationControlLaw(geometry, tasks, singular_tolerance)
        self._speed_deadband = speed_deadband
        law = self._law
        self._check_weights(weights)

        self._configuration_port = self.DeclareVectorInputPort("configuration", geometry.num_configurations)
        self._desired_task_port = self.DeclareVectorInputPort("desired_task", law.num_tasks)
        self._desired_task_rate_port = self.DeclareVectorInputPort("desired_task_rate", law.num_tasks)

        self._velocity_weights_index = self.DeclareNumericParameter(BasicVector(weights.velocity))
        self._task_weights_index = self.DeclareNumericParameter(BasicVector(weights.task))
        self._gains_index = self.DeclareNumericParameter(BasicVector(weights.gains))
        self._steering_memory_index = self.DeclareDiscreteState(1)
        self.DeclarePerStepDiscreteUpdateEvent(self._remember_steering_angle)

        inputs = {
            self._configuration_port.ticket(),
            self._desired_task_port.ticket(),
            self._desired_task_rate_port.ticket(),
        }
        self._solution_cache = self.DeclareCacheEntry(
            "rate solution of eq. 25",
            ValueProducer(allocate=Value[object]().Clone, calc=self._calc_solution),
            prerequisites_of_calc=inputs | {self.all_parameters_ticket()},
        )
        solution_ticket = {self._solution_cache.ticket()}
        n = geometry.num_links
        self.DeclareVectorOutputPort(
            "command",
            2 + n,
            self._calc_command,
            prerequisites_of_calc=solution_ticket | {self._configuration_port.ticket(), self.xd_ticket()},
        )
        self.DeclareVectorOutputPort(
            "configuration_rate",
            geometry.num_configurations,
            lambda context, out: out.SetFromVector(self._solution(context).configuration_rate),
            prerequisites_of_calc=solution_ticket,
        )
        self.DeclareVectorOutputPort(
            "task",
            law.num_tasks,
            lambda context, out: out.SetFromVector(law.task_vector(self._configuration_port.Eval(context))),
            prerequisites_of_calc={self._configuration_port.ticket()},
        )
        self.DeclareVectorOutputPort(
            "nonholonomic_residual",
            1,
            lambda context, out: out.SetAtIndex(0, self._solution(context).nonholonomic_residual),
            prerequisites_of_calc=solution_ticket,
        )
        self.DeclareVectorOutputPort(
            "jacobian_determinant",
            1,
            lambda context, out: out.SetAtIndex(0, self._solution(context).jacobian_determinant),
            prerequisites_of_calc=solution_ticket,
        )

    @property
    def law(self) -> ConfigurationControlLaw:
        """The control law: geometry, tasks, task vector and Jacobian."""
        return self._law

    def _check_weights(self, weights: ControlWeights) -> None:
        law = self._law
        sizes = {
            "velocity": (weights.velocity, law.geometry.num_configurations),
            "task": (weights.task, law.num_rows),
            "gains": (weights.gains, law.num_rows),
        }
        for name, (values, size) in sizes.items():
            values = np.asarray(values, float)
            if values.shape != (size,):
                raise ValueError(f"weights.{name} must have {size} entries, got {values.shape}")
            if not np.all(np.isfinite(values)) or np.any(values < 0):
                raise ValueError(f"weights.{name} must be finite and >= 0, got {values.tolist()}")
        if weights.gains[0] != 0:
            raise ValueError("feedback_gains[0] (the non-holonomic row) must be 0: the constraint is not integrable")
        if not np.any(weights.velocity):
            if not law.is_square:
                raise ValueError(
                    f"with W_v = 0 the Jacobian must be square: {law.num_rows} rows for "
                    f"{law.geometry.num_configurations} unknowns; use {law.geometry.num_links} extra_tasks "
                    "or give weights.rover_rates / weights.arm_rates a positive entry"
                )
            if np.any(weights.task <= 0):
                raise ValueError("with W_v = 0 every task weight must be > 0")

    def weights(self, context: Context) -> ControlWeights:
        """The weights and gains in this controller's ``context``."""
        return ControlWeights(
            velocity=context.get_numeric_parameter(self._velocity_weights_index).CopyToVector(),
            task=context.get_numeric_parameter(self._task_weights_index).CopyToVector(),
            gains=context.get_numeric_parameter(self._gains_index).CopyToVector(),
        )

    def set_weights(self, context: Context, weights: ControlWeights) -> None:
        """Replace the weights and gains in this controller's ``context`` (on-line retuning).

        Raises:
            ValueError: wrong sizes, negative entries, or ``W_v = 0`` on a non-square ``J``.
        """
        self._check_weights(weights)
        context.get_mutable_numeric_parameter(self._velocity_weights_index).SetFromVector(weights.velocity)
        context.get_mutable_numeric_parameter(self._task_weights_index).SetFromVector(weights.task)
        context.get_mutable_numeric_parameter(self._gains_index).SetFromVector(weights.gains)

    def _solution(self, context: Context) -> RateSolution:
        return self._solution_cache.Eval(context)

    def _calc_solution(self, context: Context, value) -> None:
        solution = self._law.solve(
            self._configuration_port.Eval(context),
            self._desired_task_port.Eval(context),
            self._desired_task_rate_port.Eval(context),
            self.weights(context),
        )
        value.set_value(solution)

    def _calc_command(self, context: Context, output: BasicVector) -> None:
        rover_rates, arm_rates = split_rates(self._solution(context).configuration_rate)
        phi = self._configuration_port.Eval(context)[PHI]
        previous = context.get_discrete_state(self._steering_memory_index).GetAtIndex(0)
        speed, steering = controls_from_rover_rates(
            phi, rover_rates, self._law.geometry.rover_length, previous, self._speed_deadband
        )
        output.SetAtIndex(0, speed)
        output.SetAtIndex(1, steering)
        for k, rate in enumerate(arm_rates):
            output.SetAtIndex(2 + k, rate)

    def _remember_steering_angle(self, context: Context, discrete_state: DiscreteValues) -> EventStatus:
        steering = self.get_output_port(0).Eval(context)[1]
        discrete_state.get_mutable_vector(self._steering_memory_index).SetAtIndex(0, steering)
        return EventStatus.Succeeded()
