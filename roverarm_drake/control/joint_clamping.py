"""Joint limits in eq. 25 as inequality rows: a joint that would cross a position or rate limit is clamped.

Seraji's configuration control treats a joint limit as a kinematic inequality: nothing while it holds,
an equality once it would be violated. :func:`clamp_at_joint_limits` applies that to the solution of
eq. 25 (``limits.clamp_joints: true`` with the ``dls`` solver): each arm joint ``k`` has the rate bounds
of :meth:`~roverarm_drake.model.limits.RateLimits.joint_rate_bounds`, its ``max_joint_rates`` and what its
position limits allow within ``position_horizon``. A joint whose solved rate leaves them gets the row
``thetadot_k = bound`` instead, held exactly: its column leaves ``J``, its contribution moves to the
right-hand side, and eq. 25 is solved again for the other coordinates with the same weights and damping.
That repeats while a free joint leaves its bounds (at most once per joint), the joint that leaves them by
the most first, as the saturation in the null space of Flacco et al. does. The motion near a limit thereby
goes on with the other joints, where scaling the whole command into the limits would stop or slow it.

The drive's limits (speed, wheel speeds, steering) are applied afterwards by the controller's scaling, as
without clamping; a clamped joint is at its bound, so the joint limits do not scale the command.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import lapack

from roverarm_drake.control.law import ConfigurationControlLaw, ControlWeights, RateSolution, SingularityRobustness
from roverarm_drake.model.limits import RateLimits


def clamp_at_joint_limits(
    law: ConfigurationControlLaw,
    q: np.ndarray,
    desired_task: np.ndarray,
    desired_task_rate: np.ndarray,
    weights: ControlWeights,
    robustness: SingularityRobustness | None,
    limits: RateLimits,
    solution: RateSolution,
) -> RateSolution:
    """``solution`` (eq. 25 at ``q``) with every arm joint that would leave its rate bounds clamped to its
    bound and eq. 25 solved again for the rest (the module's rule); ``solution`` itself when no joint
    leaves them, or when the reduced system cannot be solved (the scaling then holds the limits)."""
    if limits.joint_lower is None and limits.joint_upper is None and limits.max_joint_rates is None:
        return solution
    q = np.asarray(q, float)
    arm = law.layout.arm
    lower, upper = limits.joint_rate_bounds(q[arm])
    rates = solution.configuration_rate
    if np.all((rates[arm] <= upper) & (rates[arm] >= lower)):
        return solution
    _, jacobian, rhs, task_weights, _ = law.active_system(q, desired_task, desired_task_rate, weights)
    num = len(q)
    fixed = np.zeros(num, bool)
    values = np.zeros(num)
    first_joint = arm.start
    for _ in range(arm.stop - arm.start):
        arm_rates = rates[arm]
        leaving = ~fixed[arm] & ((arm_rates > upper) | (arm_rates < lower))
        if not np.any(leaving):
            break
        # The joint that leaves its bounds by the most first (as the saturation in the null space of
        # Flacco et al. does): clamping one can bring the others back inside.
        excess = np.where(leaving, np.maximum(arm_rates - upper, lower - arm_rates), -np.inf)
        joint = int(np.argmax(excess))
        fixed[first_joint + joint] = True
        values[first_joint + joint] = min(max(arm_rates[joint], lower[joint]), upper[joint])
        free = ~fixed
        reduced = jacobian[:, free]
        weighted_transpose = reduced.T * task_weights
        normal_matrix = weighted_transpose @ reduced + np.diag(weights.velocity[free])
        normal_matrix += solution.damping * np.eye(int(np.count_nonzero(free)))
        reduced_rhs = rhs - jacobian[:, fixed] @ values[fixed]
        _, free_rates, info = lapack.dposv(normal_matrix, weighted_transpose @ reduced_rhs)
        if info != 0:
            return solution
        rates = values.copy()
        rates[free] = free_rates
    return RateSolution(
        rates,
        solution.full_jacobian,
        solution.jacobian,
        solution.damping,
        None,
        solution.task,
        solution.constraint_rows,
    )
