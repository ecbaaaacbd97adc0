"""The kinematic closed loop as one plain numpy function, with no Drake framework.

It computes what ``EvalTimeDerivatives`` of the kinematic diagram computes
(source, controller, plant), from the package's own functions: the
straight-line motion of eq. 30 at time t (:class:`~roverarm_drake.control.motion.PhaseMotion`),
:meth:`ConfigurationControlLaw.solve` (eq. 25), eq. 9 and eq. 8 back to ``qdot``. It is the yardstick of the
framework's overhead in the benchmark, and :func:`solve_with_scipy` integrates it with
``scipy.integrate.solve_ivp``: the yardstick of a whole run.

Scope: one motion (no phases), no limits, the ``dls`` solver, the car-like rover, and the
controller's discrete state at its default (steering memory 0, driving
forward): the rule that makes a reversal slower than 1 mm/s wait at ``v = 0``
is not modelled, so compare at states that do not reverse slowly.
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

from roverarm_drake.control.law import ConfigurationControlLaw, command_from_rates
from roverarm_drake.model.drives.ackermann import Ackermann, configuration_rate_from_command, controls_from_rover_rates
from roverarm_drake.run.plan import make_control_plan
from roverarm_drake.scenario.schema import Scenario


class PlainClosedLoop:
    """``qdot = f(t, q)`` of the kinematic closed loop of ``scenario``, in numpy.

    Raises:
        ValueError: the scenario has phases, limits, the ``qp`` solver or a drive other than the car-like rover.
    """

    def __init__(self, scenario: Scenario) -> None:
        if (
            scenario.phases
            or scenario.limits is not None
            or scenario.controller.solver != "dls"
            or not isinstance(scenario.drive, Ackermann)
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

    def time_derivatives(self, time: float, configuration: np.ndarray, motion_finished: bool = False) -> np.ndarray:
        """``qdot`` at ``(time, q)``: eq. 30, eq. 25, eq. 9, then eq. 8 as the plant integrates it.

        ``motion_finished`` sets the desired rate to zero at ``time = tau`` itself, as the diagram's
        source does from the step that starts there (before, ``tau`` belongs to the motion).
        """
        q = np.asarray(configuration, float)
        desired, desired_rate = self.motion.at(self.start, time)
        if motion_finished:
            desired_rate = np.zeros_like(desired_rate)
        solution = self.law.solve(q, desired, desired_rate, self.weights, self.robustness)
        rates = solution.configuration_rate
        rover_length, layout = self.law.robot.rover_length, self.law.layout
        phi = q[layout.heading]
        speed, steering = controls_from_rover_rates(phi, rates, rover_length)
        return configuration_rate_from_command(phi, command_from_rates((speed, steering), rates, layout), rover_length)


#: Absolute tolerance of :func:`solve_with_scipy` (m, rad): below every error the scenarios accept.
SCIPY_ABSOLUTE_TOLERANCE = 1e-9


def solve_with_scipy(scenario: Scenario, duration: float | None = None) -> tuple[np.ndarray, np.ndarray, int]:
    """The kinematic run of ``scenario`` by ``scipy.integrate.solve_ivp`` on :class:`PlainClosedLoop`.

    RK23 with ``rtol`` the scenario's ``simulator_config.accuracy``, ``atol``
    :data:`SCIPY_ABSOLUTE_TOLERANCE` and ``max_step`` its ``max_step_size``, the states
    reported at the log times (one per ``log_period`` from t = 0), and the run split at the
    end of the motion ``tau`` (where the desired rate jumps) into two calls, the second with the
    motion finished from ``tau`` on, as the diagram's source has it.

    Args:
        scenario: a scenario :class:`PlainClosedLoop` covers.
        duration: simulated time (s); the scenario's ``simulation_duration`` when None.

    Returns:
        ``(times, states, evaluations)``: the log times (N,), the states there (N, n + 3) and
        the number of evaluations of the function.
    """
    loop = PlainClosedLoop(scenario)
    end = scenario.simulation_duration if duration is None else duration
    period = scenario.log_period
    log_times = period * np.arange(int(np.floor(end / period + 1e-9)) + 1)
    config = scenario.simulator_config
    state = np.asarray(scenario.initial_configuration, float)
    tau = min(loop.motion.start_time + loop.motion.duration, end)
    times, states, evaluations = [], [], 0
    for start, stop, finished in ((0.0, tau, False), (tau, end, True)):
        if stop <= start:
            continue
        logged = log_times[(log_times >= start - 1e-12) & (log_times <= stop + 1e-12)]
        if times and logged.size and abs(logged[0] - start) < 1e-12:
            logged = logged[1:]  # tau is logged once, by the first part
        # The part's end too, where the next part starts (dropped unless it is a log time).
        report = np.unique(np.append(logged, stop))
        solution = solve_ivp(
            lambda t, x, finished=finished: loop.time_derivatives(t, x, finished),
            (start, stop),
            state,
            method="RK23",
            rtol=config.accuracy,
            atol=SCIPY_ABSOLUTE_TOLERANCE,
            max_step=config.max_step_size,
            t_eval=report,
        )
        if not solution.success:
            raise RuntimeError(f"solve_ivp failed: {solution.message}")
        evaluations += solution.nfev
        keep = np.isin(solution.t, logged)
        times.append(solution.t[keep])
        states.append(solution.y.T[keep])
        state = solution.y[:, -1]
    return np.concatenate(times), np.concatenate(states), evaluations
