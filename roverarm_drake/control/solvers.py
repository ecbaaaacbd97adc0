"""One interface for every way of solving for the configuration rates, and the registry of them.

Every solver takes the same inputs (:class:`RateProblem`): the control law (the rows of ``J``
and the drive's no-slip row), the configuration and the desired task motion, the weights
(``W_v``, ``W_t`` with its active rows, ``K``), the singularity-robust damping, the rate limits
and the driving direction of the last step. It returns the rates and the driving direction it
chose. A solver that cannot honour a setting says so in :meth:`SolverEntry.refusal`. The settings
are checked in one place, as a :class:`SolverSettings` is built (a known solver that honours every
setting): the planning step builds them at load time and the controller takes the plan's, so that
no setting is ever dropped silently and none is checked twice.

Adding a solver: write one function with the signature of :data:`RateSolver`, and add one
:class:`SolverEntry` to :data:`SOLVERS` under its name; ``controller.solver: <name>`` then
selects it. A solver that is cheaper when prepared once per controller gives its entry a
``prepare`` (:data:`PreparedRateSolver`), which the controller calls instead; its plain
``solve`` stays beside it, and a test holds the two equal.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from roverarm_drake.control.diffik import DifferentialIk
from roverarm_drake.control.holistic import HolisticQP, solve_holistic_plain
from roverarm_drake.control.joint_clamping import clamp_at_joint_limits
from roverarm_drake.control.law import ConfigurationControlLaw, ControlWeights, RateSolution, SingularityRobustness
from roverarm_drake.control.qp import LimitedRatesQP, solve_limited_rates
from roverarm_drake.model.limits import RateLimits


class RateProblem(NamedTuple):
    """The inputs every solver takes.

    Attributes:
        law: the stacked rows of ``J`` (the drive's no-slip row, the end effector, the extra tasks).
        q: configuration ``[x_P, y_P, phi, theta_1..n]``.
        desired_task: ``X_d``.
        desired_task_rate: ``Xdot_d``.
        weights: ``W_v``, ``W_t`` (rows with weight zero are inactive) and ``K``.
        robustness: singularity-robust damping, or None.
        limits: the rover and arm limits.
        previous_direction: the driving direction of the last step (+1 forward, -1 reverse).
        switch_direction: whether a solver that reads the direction may choose the other one (the controller
            decides it at its discrete updates and holds it in between: False in its continuous evaluations).
    """

    law: ConfigurationControlLaw
    q: np.ndarray
    desired_task: np.ndarray
    desired_task_rate: np.ndarray
    weights: ControlWeights
    robustness: SingularityRobustness | None
    limits: RateLimits
    previous_direction: int
    switch_direction: bool = True


#: A solver: the rates of one problem and the driving direction it chose.
RateSolver = Callable[[RateProblem], tuple[RateSolution, int]]
#: A solver with the law and its settings bound: ``(q, X_d, Xdot_d, weights, previous direction) ->
#: (solution, direction)``, what the controller calls at every evaluation; one that reads the direction also
#: takes the keyword ``switch_direction`` (:class:`RateProblem`).
BoundRateSolver = Callable[[np.ndarray, np.ndarray, np.ndarray, ControlWeights, int], tuple[RateSolution, int]]
#: Prepares a solver once for a law, its singularity-robust damping and its limits.
PreparedRateSolver = Callable[[ConfigurationControlLaw, SingularityRobustness | None, RateLimits], BoundRateSolver]


class SolverSettingsError(ValueError):
    """Solver settings that no registered solver can honour: one line naming the field."""


#: The longest solver name a message echoes.
_SHOWN = 80


@dataclass(frozen=True, eq=False)
class SolverSettings:
    """A solver and what it may have to refuse, checked as it is built: ``solver`` names an entry of
    :data:`SOLVERS` that honours every setting (:meth:`SolverEntry.refusal`).

    Attributes:
        solver: the name of an entry of :data:`SOLVERS`.
        phase_weights: the weights of every phase, in order.
        robustness: singularity-robust damping, or None.
        limits: the rover and arm limits.
        constraint_rows: the drive's constraint rows of ``J`` (its layout's; empty for a holonomic base).

    Raises:
        SolverSettingsError: an unknown solver, or a setting it cannot honour (one line naming the field).
    """

    solver: str
    phase_weights: Sequence[ControlWeights]
    robustness: SingularityRobustness | None
    limits: RateLimits
    constraint_rows: slice

    def __post_init__(self) -> None:
        entry = SOLVERS.get(self.solver) if isinstance(self.solver, str) else None
        if entry is None:
            name = repr(self.solver)
            name = name if len(name) <= _SHOWN else name[: _SHOWN - 3] + "..."
            raise SolverSettingsError(f"controller.solver: {name} is not one of {', '.join(SOLVERS)}")
        refusal = entry.refusal(self)
        if refusal is not None:
            raise SolverSettingsError(refusal)

    @property
    def entry(self) -> SolverEntry:
        """The registered solver."""
        return SOLVERS[self.solver]

    def holds(
        self,
        solver: str,
        phase_weights: Sequence[ControlWeights],
        robustness: SingularityRobustness | None,
        limits: RateLimits,
        constraint_rows: slice,
    ) -> bool:
        """Whether these are the settings this object was checked with: the same objects (the plan's,
        handed on) and the same solver and rows, so that they need no second check."""
        return (
            solver == self.solver
            and robustness is self.robustness
            and limits is self.limits
            and constraint_rows == self.constraint_rows
            and len(phase_weights) == len(self.phase_weights)
            and all(a is b for a, b in zip(phase_weights, self.phase_weights, strict=True))
        )


def _weights_field(phase: int, name: str) -> str:
    return f"weights.{name}" if phase == 0 else f"phases[{phase - 1}].weights.{name}"


@dataclass(frozen=True)
class SolverEntry:
    """One registered solver.

    Attributes:
        solve: the solver function.
        summary: what it does, in a few words.
        uses_direction: whether it reads ``previous_direction`` (the others get +1 and ignore it).
        refuse: settings -> a one-line message naming the field it cannot honour, or None.
        prepare: the same solver prepared once per controller (the same answers, cheaper), or None.
    """

    solve: RateSolver
    summary: str
    uses_direction: bool = False
    refuse: Callable[[SolverSettings], str | None] = lambda settings: None
    prepare: PreparedRateSolver | None = None

    def refusal(self, settings: SolverSettings) -> str | None:
        """A one-line message naming the setting this solver cannot honour, or None."""
        return self.refuse(settings)


def solve_damped_least_squares(problem: RateProblem) -> tuple[RateSolution, int]:
    """Eq. 25 (:meth:`ConfigurationControlLaw.solve`), with the singularity-robust damping; with
    ``limits.clamp_joints`` the joints that would cross a position or rate limit clamped
    (:func:`~roverarm_drake.control.joint_clamping.clamp_at_joint_limits`). The controller then scales
    the command into the limits. The driving direction is not an input of eq. 25: it is passed through."""
    arguments = (problem.q, problem.desired_task, problem.desired_task_rate, problem.weights, problem.robustness)
    solution = problem.law.solve(*arguments)
    if problem.limits.clamp_joints:
        solution = clamp_at_joint_limits(problem.law, *arguments, problem.limits, solution)
    return solution, problem.previous_direction


def solve_quadratic_program(problem: RateProblem) -> tuple[RateSolution, int]:
    """The weighted problem of eq. 25 as a QP with the limits as inequalities and the no-slip row as an
    equality (:func:`~roverarm_drake.control.qp.solve_limited_rates`), with the same singularity-robust
    damping added to ``W_v``."""
    return solve_limited_rates(
        problem.law,
        problem.q,
        problem.desired_task,
        problem.desired_task_rate,
        problem.weights,
        problem.limits,
        problem.previous_direction,
        problem.robustness,
        switch_direction=problem.switch_direction,
    )


def prepare_quadratic_program(
    law: ConfigurationControlLaw, robustness: SingularityRobustness | None, limits: RateLimits
) -> BoundRateSolver:
    """:func:`solve_quadratic_program` prepared once (:class:`~roverarm_drake.control.qp.LimitedRatesQP`)."""
    return LimitedRatesQP(law, limits, robustness)


def _no_slip_refusal(settings: SolverSettings, holds: str) -> str | None:
    for phase, weights in enumerate(settings.phase_weights):
        if not np.all(weights.task[settings.constraint_rows] > 0):
            return (
                f"{_weights_field(phase, 'nonholonomic')}: {holds}, so its weight must be > 0 "
                "(or use controller.solver: dls)"
            )
    return None


def _qp_refusal(settings: SolverSettings) -> str | None:
    return _no_slip_refusal(settings, "the qp solver holds the no-slip row as an equality")


def solve_holistic(problem: RateProblem) -> tuple[RateSolution, int]:
    """Haviland et al.'s holistic QP (:mod:`~roverarm_drake.control.holistic`) in its plain form: the base's
    reduced velocities, the arm rates and a slack on the active task rows, its own P-servo gain and weights
    (``W_t`` selects the rows; ``W_v`` and ``K`` are eq. 25's and are not read)."""
    return solve_holistic_plain(
        problem.law,
        problem.q,
        problem.desired_task,
        problem.desired_task_rate,
        problem.weights,
        problem.limits,
        problem.previous_direction,
        switch_direction=problem.switch_direction,
    )


def prepare_holistic(
    law: ConfigurationControlLaw, robustness: SingularityRobustness | None, limits: RateLimits
) -> BoundRateSolver:
    """:func:`solve_holistic` prepared once (:class:`~roverarm_drake.control.holistic.HolisticQP`, DAQP)."""
    return HolisticQP(law, limits)


def solve_differential_ik(problem: RateProblem) -> tuple[RateSolution, int]:
    """Drake's ``DoDifferentialInverseKinematics`` on the reduced velocities
    (:mod:`~roverarm_drake.control.diffik`), its parameters made for this one problem: ``W_t`` selects the
    rows, ``K`` makes the desired velocity; ``W_v`` is not read."""
    return DifferentialIk(problem.law, problem.limits)(
        problem.q, problem.desired_task, problem.desired_task_rate, problem.weights, problem.previous_direction
    )


def prepare_differential_ik(
    law: ConfigurationControlLaw, robustness: SingularityRobustness | None, limits: RateLimits
) -> BoundRateSolver:
    """:func:`solve_differential_ik` with its parameters made once
    (:class:`~roverarm_drake.control.diffik.DifferentialIk`)."""
    return DifferentialIk(law, limits)


def _baseline_refusal(settings: SolverSettings, solver: str) -> str | None:
    if settings.robustness is not None:
        return (
            f"controller.singularity_robust: the {solver} solver has no singularity-robust damping "
            "(remove it, or use controller.solver: dls or qp)"
        )
    count = settings.constraint_rows.stop - settings.constraint_rows.start
    if count > 1:
        return f"robot.drive: the {solver} solver takes a drive of at most one constraint row, this one has {count}"
    return _no_slip_refusal(settings, f"the {solver} solver holds the no-slip row exactly (qdot = S(q) u)")


#: The solvers ``controller.solver`` can name.
SOLVERS: dict[str, SolverEntry] = {
    "dls": SolverEntry(solve_damped_least_squares, "eq. 25, then scaling into the limits"),
    "qp": SolverEntry(
        solve_quadratic_program,
        "a QP with the limits as inequalities",
        True,
        _qp_refusal,
        prepare_quadratic_program,
    ),
    "holistic": SolverEntry(
        solve_holistic,
        "Haviland et al.'s holistic QP: slack, manipulability, base angle, velocity dampers",
        True,
        lambda settings: _baseline_refusal(settings, "holistic"),
        prepare_holistic,
    ),
    "diffik": SolverEntry(
        solve_differential_ik,
        "Drake's DoDifferentialInverseKinematics on the base's reduced velocities",
        False,
        lambda settings: _baseline_refusal(settings, "diffik"),
        prepare_differential_ik,
    ),
}
