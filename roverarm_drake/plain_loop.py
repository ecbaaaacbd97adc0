"""The kinematic closed loop as one plain numpy function, with no Drake framework.

It computes what ``EvalTimeDerivatives`` of the kinematic diagram computes
(source, controller, plant), from the package's own functions: the
straight-line motion of eq. 30 at time t, :meth:`ConfigurationControlLaw.solve`
(eq. 25), eq. 9 and eq. 8 back to ``qdot``. It is the yardstick of the
framework's overhead in the benchmark.

Scope: one motion (no phases), no limits, the ``dls`` solver, and the
controller's discrete state at its default (steering memory 0, driving
forward): the rule that makes a reversal slower than 1 mm/s wait at ``v = 0``
is not modelled, so compare at states that do not reverse slowly.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from roverarm_drake.control import ConfigurationControlLaw, command_from_rates
from roverarm_drake.kinematics import PHI, configuration_rate_from_command, controls_from_rover_rates
from roverarm_drake.plan import make_control_plan
from roverarm_drake.scenario import Scenario
from roverarm_drake.systems.task_trajectory_source import time_scaling_progress


@dataclass(frozen=True)
class StraightLineMotion:
    """Eq. 30: each task coordinate on a straight line over ``duration`` from ``start_time``, then held.

    Attributes:
        start: task vector at ``start_time``.
        target: task vector at ``start_time + duration``.
        duration: of the motion (s), > 0.
        start_time: when the motion starts (s).
        time_scaling: ``linear`` or ``quintic`` progress along the line.
    """

    start: np.ndarray
    target: np.ndarray
    duration: float
    start_time: float = 0.0
    time_scaling: str = "linear"

    def at(self, time: float) -> tuple[np.ndarray, np.ndarray]:
        """``(X_d, Xdot_d)`` at ``time``: the rate is the line's inside the motion (ends included), else zero."""
        fraction = min(max((time - self.start_time) / self.duration, 0.0), 1.0)
        progress, progress_rate = time_scaling_progress(self.time_scaling, fraction)
        inside = 0.0 <= time - self.start_time <= self.duration
        rate = progress_rate * (self.target - self.start) / self.duration
        return self.start + progress * (self.target - self.start), rate if inside else np.zeros_like(rate)


class PlainClosedLoop:
    """``qdot = f(t, q)`` of the kinematic closed loop of ``scenario``, in numpy.

    Raises:
        ValueError: the scenario has phases, limits or the ``qp`` solver.
    """

    def __init__(self, scenario: Scenario) -> None:
        if scenario.phases or scenario.limits is not None or scenario.controller.solver != "dls":
            raise ValueError("the plain closed loop covers one motion, no limits and the dls solver")
        plan = make_control_plan(scenario)
        self.law = ConfigurationControlLaw(scenario.geometry, plan.tasks)
        self.weights = plan.phase_weights[0]
        self.robustness = plan.robustness
        motion = plan.phase_motions[0]
        start = self.law.task_vector(np.asarray(scenario.initial_configuration, float))
        self.motion = StraightLineMotion(start, motion.target, motion.duration, motion.start_time, motion.time_scaling)

    def time_derivatives(self, time: float, configuration: np.ndarray) -> np.ndarray:
        """``qdot`` at ``(time, q)``: eq. 30, eq. 25, eq. 9, then eq. 8 as the plant integrates it."""
        q = np.asarray(configuration, float)
        desired, desired_rate = self.motion.at(time)
        solution = self.law.solve(q, desired, desired_rate, self.weights, self.robustness)
        rates = solution.configuration_rate
        rover_length = self.law.geometry.rover_length
        speed, steering = controls_from_rover_rates(q[PHI], rates, rover_length)
        return configuration_rate_from_command(q[PHI], command_from_rates(speed, steering, rates), rover_length)
