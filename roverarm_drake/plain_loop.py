"""The kinematic closed loop as one plain numpy function, with no Drake framework.

It computes what ``EvalTimeDerivatives`` of the kinematic diagram computes
(source, controller, plant), from the package's own functions: the
straight-line motion of eq. 30 at time t (:class:`~roverarm_drake.motion.PhaseMotion`),
:meth:`ConfigurationControlLaw.solve` (eq. 25), eq. 9 and eq. 8 back to ``qdot``. It is the yardstick of the
framework's overhead in the benchmark.

Scope: one motion (no phases), no limits, the ``dls`` solver, the car-like rover, and the
controller's discrete state at its default (steering memory 0, driving
forward): the rule that makes a reversal slower than 1 mm/s wait at ``v = 0``
is not modelled, so compare at states that do not reverse slowly.
"""

from __future__ import annotations

import numpy as np

from roverarm_drake.control import ConfigurationControlLaw, command_from_rates
from roverarm_drake.kinematics import PHI, configuration_rate_from_command, controls_from_rover_rates
from roverarm_drake.plan import make_control_plan
from roverarm_drake.scenario import Scenario


class PlainClosedLoop:
    """``qdot = f(t, q)`` of the kinematic closed loop of ``scenario``, in numpy.

    Raises:
        ValueError: the scenario has phases, limits, the ``qp`` solver or a differential drive.
    """

    def __init__(self, scenario: Scenario) -> None:
        if (
            scenario.phases
            or scenario.limits is not None
            or scenario.controller.solver != "dls"
            or scenario.geometry.drive is not None
        ):
            raise ValueError(
                "the plain closed loop covers one motion, no limits, the dls solver and the car-like rover"
            )
        plan = make_control_plan(scenario)
        self.law = ConfigurationControlLaw(scenario.geometry, plan.tasks)
        self.weights = plan.phase_weights[0]
        self.robustness = plan.robustness
        self.motion = plan.phase_motions[0]
        self.start = self.law.task_vector(np.asarray(scenario.initial_configuration, float))

    def time_derivatives(self, time: float, configuration: np.ndarray) -> np.ndarray:
        """``qdot`` at ``(time, q)``: eq. 30, eq. 25, eq. 9, then eq. 8 as the plant integrates it."""
        q = np.asarray(configuration, float)
        desired, desired_rate = self.motion.at(self.start, time)
        solution = self.law.solve(q, desired, desired_rate, self.weights, self.robustness)
        rates = solution.configuration_rate
        rover_length = self.law.geometry.rover_length
        speed, steering = controls_from_rover_rates(q[PHI], rates, rover_length)
        return configuration_rate_from_command(q[PHI], command_from_rates(speed, steering, rates), rover_length)
