"""ConfigurationController: the paper's weighted damped-least-squares configuration control."""

from __future__ import annotations

import functools
import itertools
import sys
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
from pydrake.autodiffutils import AutoDiffXd
from pydrake.common.value import Value
from pydrake.systems.framework import (
    BasicVector_,
    Context,
    DiscreteValues,
    EventStatus,
    LeafSystem_,
    ValueProducer,
)
from pydrake.systems.scalar_conversion import TemplateSystem

from roverarm_drake.control.avoidance import (
    AvoidanceSettings,
    neo_velocity_dampers,
    solve_adding_distance_rows,
    velocity_dampers,
)
from roverarm_drake.control.law import (
    ConfigurationControlLaw,
    ControlWeights,
    RateSolution,
    SingularityRobustness,
    command_from_rates,
)
from roverarm_drake.control.solvers import RateProblem, SolverEntry, SolverSettings, solve_damped_least_squares
from roverarm_drake.model.drives import INITIAL_MEMORY
from roverarm_drake.model.limits import LimitedCommand, RateLimits, scalar_value
from roverarm_drake.model.robot import RoverArm
from roverarm_drake.model.tasks import ExtraTask
from roverarm_drake.systems.events import declare_discrete_update_at


class _Solved(NamedTuple):
    """The limited command of one state: the rates, the command inside the limits, the driving direction."""

    solution: RateSolution
    limited: LimitedCommand
    direction: int


class _MemoryOf:
    """The controller's memory ``[last steering angle, driving direction]`` in one float context, as
    the drive reads it: the discrete state is read at the first entry asked for (a drive reads it only
    near rest), once. :func:`_memory_plain` is its plain form; a test holds the two equal."""

    __slots__ = ("_context", "_index", "_values")

    def __init__(self, context: Context, index: int) -> None:
        self._context, self._index, self._values = context, index, None

    def __getitem__(self, entry: int) -> float:
        if self._values is None:
            self._values = _memory_plain(self._context, self._index)
        return self._values[entry]

    def __len__(self) -> int:
        return len(INITIAL_MEMORY)


def _memory_plain(context: Context, index: int) -> list[float]:
    """The plain form of :class:`_MemoryOf`: the memory's entries as floats."""
    return context.get_discrete_state(index).value().tolist()


#: What the solve entry holds before its first solve: ``[solution, direction, arguments, q]``, none set.
_UNSOLVED = [None, 0, None, None]


def _same_arguments(held: list, q_bytes: bytes, desired, desired_rate, weights, direction: int) -> bool:
    """Whether the solve's cache value ``held`` ``[solution, direction, its arguments, q]`` was solved from
    these arguments: ``q`` (as bytes), the weights by identity (the weights cache makes new objects when the
    parameters change), the direction by value, then ``X_d`` and ``Xdot_d`` by their bytes (compared only
    when the rest is equal: on the derivative path ``q`` differs). It keeps
    ``(q bytes, X_d, Xdot_d, weights, direction)``, the arrays as the input ports gave them (fresh copies,
    which nothing writes); before the first solve, None (:data:`_UNSOLVED`)."""
    kept = held[2]
    if kept is None:
        return False
    return (
        kept[0] == q_bytes
        and kept[3] is weights
        and kept[4] == direction
        and kept[1].tobytes() == desired.tobytes()
        and kept[2].tobytes() == desired_rate.tobytes()
    )


def rate_solver(entry: SolverEntry, law: ConfigurationControlLaw, robustness, limits: RateLimits):
    """The registered solver ``entry`` as a function ``(q, X_d, Xdot_d, weights, direction) -> (solution,
    direction)`` with the law and its settings bound: the ``dls`` entry as the eq. 25 call it makes
    (no :class:`RateProblem` per call: the controller's hot path), an entry with ``prepare`` as what
    that makes (the ``qp`` entry's prepared QP), any other through its :class:`RateProblem`. Tests
    hold each fast form equal to :func:`rate_solver_plain`."""
    if entry.solve is solve_damped_least_squares and not limits.clamp_joints:
        law_solve = law.solve
        return lambda q, desired, desired_rate, weights, direction: (
            law_solve(q, desired, desired_rate, weights, robustness),
            direction,
        )
    if entry.prepare is not None:
        return entry.prepare(law, robustness, limits)
    return rate_solver_plain(entry, law, robustness, limits)


def rate_solver_plain(entry: SolverEntry, law: ConfigurationControlLaw, robustness, limits: RateLimits):
    """The plain form of :func:`rate_solver`: every solver through its :class:`RateProblem`."""
    solve = entry.solve
    return lambda q, desired, desired_rate, weights, direction, switch_direction=True: solve(
        RateProblem(law, q, desired, desired_rate, weights, robustness, limits, direction, switch_direction)
    )


class _AnyScalarSolution:
    """The diagnostics of one ``AutoDiffXd`` solve: the residual carries derivatives; the
    determinant and the singular values are those of the values of ``J`` (constants)."""

    def __init__(self, law: ConfigurationControlLaw, q: np.ndarray, rates: np.ndarray) -> None:
        self.configuration_rate = rates
        self.task = law.task_vector(q)
        jacobian = law.jacobian_any_scalar(q)
        residuals = jacobian[law.layout.constraint_rows] @ rates
        self.nonholonomic_residual = residuals[0] if len(residuals) else 0.0 * rates[0]
        values = RateSolution(np.zeros(len(q)), np.vectorize(scalar_value, otypes=[float])(jacobian))
        self.jacobian_determinant = values.jacobian_determinant
        self.singularity_measure = values.singularity_measure
        self.damping = 0.0


@TemplateSystem.define("ConfigurationController_", T_list=[float, AutoDiffXd], scope=sys.modules[__name__])
def ConfigurationController_(T):  # noqa: N803 - Drake's template naming
    """The controller for one scalar type ``T``: float (the fast path) or ``AutoDiffXd``
    (``ToAutoDiffXd()``: the ``dls`` solver, with or without limits, and no singularity-robust damping)."""

    class Impl(LeafSystem_[T]):
        """Eq. 25 on the stacked Jacobian, turned into rover and arm commands.

        Each evaluation solves
        ``qdot = (J^T W_t J + W_v)^-1 J^T W_t (Xdot_d + K (X_d - X))`` (directly
        ``J qdot = rhs`` when ``W_v = 0`` and ``J`` is square), then converts the
        rover rates to front-wheel speed and steering angle (eq. 9, generalised to
        reverse driving; see :func:`~roverarm_drake.model.kinematics.controls_from_rover_rates`)
        and keeps the command inside the limits (:mod:`roverarm_drake.model.limits`).
        The rover reverses its driving direction only at a speed above
        ``DIRECTION_SWITCH_SPEED`` (1 mm/s); a slower reversal waits at ``v = 0``.
        ``solver`` names an entry of :data:`roverarm_drake.control.solvers.SOLVERS`, which all take
        the same inputs (active rows, weights, singularity robustness, limits): ``dls``
        (eq. 25, then scaling into the limits), ``qp`` (the same weighted problem with the
        limits as inequalities, :mod:`roverarm_drake.control.qp`), or the baselines ``holistic``
        and ``diffik`` (:mod:`roverarm_drake.control.holistic`, :mod:`roverarm_drake.control.diffik`).
        The solver settings are checked once (:class:`~roverarm_drake.control.solvers.SolverSettings`):
        ``solver_settings``, the planning step's (``make_controller`` hands them on), are taken as they
        are when they hold these very weights, damping and limits; otherwise the settings are checked here.

        With ``sample_period`` the discrete memory updates at that period (the rate at
        which a digital implementation samples the command, as the multibody block
        does) instead of once per integrator step.

        ``W_v``, ``W_t`` and ``K`` are numeric parameters of the context, one set
        per phase: change them on a live context between ``AdvanceTo`` calls with
        :meth:`set_weights`. Phases start at the times of ``weight_schedule``; a
        task whose weight is zero in a phase is switched off there. Discrete
        state holds the active phase, the last steering angle (kept while the
        rover is at rest) and the driving direction. With a steering limit the ``qp`` and ``holistic``
        solvers may reverse it only at the memory update (once per step, or per ``sample_period``): there
        both directions are solved and the other is taken with the QP's hysteresis; the evaluations in
        between solve the remembered direction alone, so the rates are smooth within a step.

        Input ports:
            configuration: ``q = [x_f, y_f, phi, theta_1..n]`` (m, rad), size n + 3.
            desired_task: ``X_d = [x_e, y_e, z_1..r]``, size 2 + r.
            desired_task_rate: ``Xdot_d``, size 2 + r.
            distance_rows: with ``avoidance`` only: the robot-obstacle pairs inside the influence distance
                (abstract :class:`~roverarm_drake.control.avoidance.DistanceRows`), weighted rows of the
                ``dls`` solve (:func:`~roverarm_drake.control.avoidance.solve_with_distance_rows`), velocity
                dampers of the ``qp`` solve (:func:`~roverarm_drake.control.avoidance.velocity_dampers`, in the
                prepared QP), NEO's of the ``holistic`` one
                (:func:`~roverarm_drake.control.avoidance.neo_velocity_dampers`).

        Output ports:
            command: ``[v, gamma, thetadot_1..n]`` (m/s, rad, rad/s) for the car-like rover,
                ``[v, omega, thetadot_1..n]`` for a differential drive (``geometry.drive``), size 2 + n,
                inside the limits.
            configuration_rate: the solved ``qdot`` before the limits, size n + 3.
            task: the actual task vector ``X(q)``, size 2 + r.
            nonholonomic_residual: ``[sin phi, -cos phi, c, 0..] . qdot`` (m/s), size 1 (``c`` the drive's lever).
            jacobian_determinant: ``det J`` (``sqrt(det J J^T)`` if not square), size 1.
            singularity_measure: smallest singular value of ``J``, size 1.
            damping: singularity-robust ``lambda^2`` in use (0 far from singularities), size 1.
            limit_scaling: ``[alpha, steering_clipped]``: the factor the limits put on
                ``v`` and ``thetadot`` (1 when none is reached), and 1 if ``gamma`` was clipped, size 2.
            active_phase: index of the active phase (0 before the first switch), size 1.
            diagnostics: ``task``, ``nonholonomic_residual``, ``jacobian_determinant``,
                ``singularity_measure``, ``damping``, ``limit_scaling`` and ``active_phase`` in one
                vector (the slices of :attr:`diagnostics_layout`), size 9 + r: what a logger
                records at each sample in one evaluation. Its ``task`` is the one the solve used.
        """

        def _construct(
            self,
            geometry: RoverArm,
            tasks: Sequence[ExtraTask],
            weights: ControlWeights,
            *,
            weight_schedule: Sequence[tuple[float, ControlWeights]] = (),
            robustness: SingularityRobustness | None = None,
            limits: RateLimits | None = None,
            solver: str = "dls",
            speed_deadband: float = 1e-9,
            singular_tolerance: float = 1e-6,
            sample_period: float | None = None,
            solver_settings: SolverSettings | None = None,
            avoidance: AvoidanceSettings | None = None,
            converter=None,
        ) -> None:
            LeafSystem_[T].__init__(self, converter)
            self._arguments = dict(
                geometry=geometry,
                tasks=tasks,
                weights=weights,
                weight_schedule=weight_schedule,
                robustness=robustness,
                limits=limits,
                solver=solver,
                speed_deadband=speed_deadband,
                singular_tolerance=singular_tolerance,
                sample_period=sample_period,
                solver_settings=solver_settings,
                avoidance=avoidance,
            )
            self._is_float = T is float
            self._avoidance = avoidance
            if avoidance is not None and (not self._is_float or solver not in ("dls", "qp", "holistic")):
                raise RuntimeError("the controller avoids obstacles with the float dls, qp or holistic solver only")
            if not self._is_float and (solver != "dls" or robustness is not None):
                raise RuntimeError(
                    "the controller converts to AutoDiffXd with the dls solver and no singularity-robust damping only"
                )
            self._law = ConfigurationControlLaw(geometry, tasks, singular_tolerance)
            self._robustness = robustness
            self._limits = geometry.drive.with_own_limits(limits or RateLimits())
            self._solver = solver
            self._speed_deadband = speed_deadband
            self._drive = geometry.drive
            self._layout = law_layout = self._law.layout
            self._limits_off = self._limits.unlimited
            law = self._law
            start_times = [time for time, _ in weight_schedule]
            if any(t <= 0 for t in start_times) or any(b <= a for a, b in itertools.pairwise(start_times)):
                raise ValueError(f"phases: start times must be > 0 and increasing, got {start_times}")
            phase_weights = [weights, *(w for _, w in weight_schedule)]
            self._single_phase = len(phase_weights) == 1
            for phase, phase_weight in enumerate(phase_weights):
                self._check_weights(phase_weight, f"phase {phase}: " if weight_schedule else "")
            # The solver settings: the plan's as they are when these are the very settings it checked,
            # else checked here as they are built (a SolverSettingsError, a ValueError).
            settings = (solver, phase_weights, robustness, self._limits, law_layout.constraint_rows)
            if solver_settings is None or not solver_settings.holds(*settings):
                solver_settings = SolverSettings(*settings)
            entry = solver_settings.entry
            self._solver_uses_direction = entry.uses_direction
            # A solver that reads the driving direction, on a drive whose feasible rates are two cones (the
            # car-like rover with a steering limit), may reverse: the memory update decides it.
            self._decides_direction = (
                self._is_float and entry.uses_direction and self._drive.solves_both_directions(self._limits)
            )
            self._solve_rates = rate_solver(entry, law, robustness, self._limits)
            # The dls entry's eq. 25 call itself, for the hot path (rate_solver's dls form without its tuple).
            clamps = self._limits.clamp_joints
            self._solve_eq25 = law.solve if entry.solve is solve_damped_least_squares and not clamps else None

            self._configuration_port = self.DeclareVectorInputPort("configuration", geometry.num_configurations)
            self._desired_task_port = self.DeclareVectorInputPort("desired_task", law.num_tasks)
            self._desired_task_rate_port = self.DeclareVectorInputPort("desired_task_rate", law.num_tasks)

            self._parameter_indices = [
                tuple(
                    self.DeclareNumericParameter(BasicVector_[T]([T(x) for x in v]))
                    for v in (w.velocity, w.task, w.gains)
                )
                for w in phase_weights
            ]
            # [last steering angle, driving direction]: read together on the hot path.
            self._memory_index = self.DeclareDiscreteState(BasicVector_[T]([T(v) for v in INITIAL_MEMORY]))
            self._phase_index = self.DeclareDiscreteState(1)
            if sample_period is None:
                self.DeclarePerStepDiscreteUpdateEvent(self._remember_steering_and_direction)
            elif not sample_period > 0:
                raise ValueError(f"controller.sample_period must be > 0 s, got {sample_period}")
            else:
                # A sampled (digital) implementation: the memory follows the command samples, and the
                # controller is not solved at plant steps between them just to refresh it.
                self.DeclarePeriodicDiscreteUpdateEvent(sample_period, 0.0, self._remember_steering_and_direction)
            self._sample_period = sample_period
            for phase, time in enumerate(start_times, start=1):
                declare_discrete_update_at(self, time, self._make_phase_switch(phase))

            inputs = {
                self._configuration_port.ticket(),
                self._desired_task_port.ticket(),
                self._desired_task_rate_port.ticket(),
            }
            if avoidance is not None:
                self._distance_rows_port = self.DeclareAbstractInputPort("distance_rows", Value[object]())
                inputs.add(self._distance_rows_port.ticket())
            # The weights of every phase change only with the parameters: cached apart (a discrete
            # update of the diagram would invalidate anything that depends on the phase index too).
            self._weights_cache = self.DeclareCacheEntry(
                "weights of every phase",
                ValueProducer(allocate=Value[object]().Clone, calc=self._calc_phase_weights),
                prerequisites_of_calc={self.all_parameters_ticket()},
            )
            # The solve of eq. 25 (or the registered solver), a cache entry of its own: a function of the
            # inputs, the weights and of the discrete state it reads, the phase (with phases) and the driving
            # direction (a solver that reads it). Drake notes every discrete group of the controller as
            # changed when an update writes any, so a single-phase dls controller (the usual one) depends
            # on none: the memory update, which writes the steering memory at every step, leaves its
            # solve valid. Drake invalidates by prerequisite, not by value: an error-controlled integrator
            # notes a change of the continuous state at the start of every step, after the memory update
            # and the loggers evaluated the controller at that very state, and a memory write invalidates
            # a solve that reads the phase or the direction. Recomputed at the arguments it was solved
            # from, the entry's calc keeps its value (its own, in Drake's cache) instead of solving again.
            solve_prerequisites = inputs | {self._weights_cache.ticket()}
            if not self._single_phase:
                solve_prerequisites.add(self.discrete_state_ticket(self._phase_index))
            if self._solver_uses_direction:
                solve_prerequisites.add(self.discrete_state_ticket(self._memory_index))
            self._solve_cache = self.DeclareCacheEntry(
                "rates of eq. 25 and the solver's driving direction",
                # Its value a list the calc writes in place (one call into Drake fewer than set_value);
                # each context's entry is its own copy (Value[object] clones by deep copy).
                ValueProducer(allocate=Value[object](_UNSOLVED).Clone, calc=self._make_calc_solve()),
                prerequisites_of_calc=solve_prerequisites,
            )
            # The command inside the limits, from the solve and the memory, with the solve's diagnostics:
            # the diagnostics ports read it; the command port computes the same from the solve entry.
            limited_prerequisites = {
                self._configuration_port.ticket(),
                self._solve_cache.ticket(),
                self.discrete_state_ticket(self._memory_index),
            }
            self._solved_cache = self.DeclareCacheEntry(
                "the limited command",
                ValueProducer(allocate=Value[object]().Clone, calc=self._make_calc_limited()),
                prerequisites_of_calc=limited_prerequisites,
            )
            solved = {self._solved_cache.ticket()}

            scalars = (lambda values: values) if self._is_float else (lambda values: [T(0.0) + v for v in values])

            evaluate_solved = self._solved_cache.EvalAbstract

            def solution_output(name: str, size: int, value) -> None:
                if self._is_float:
                    # Evaluated at every log sample: the cache entry bound once, a scalar set directly.
                    def calc(context: Context, out) -> None:
                        result = value(evaluate_solved(context).get_value())
                        if size == 1:
                            out.SetAtIndex(0, result[0])
                        else:
                            out.SetFromVector(result)
                else:

                    def calc(context: Context, out) -> None:
                        out.SetFromVector(scalars(value(self._solved(context))))

                self.DeclareVectorOutputPort(name, size, calc, solved)

            # The command (the hot path) from the solve entry in its own calc, the other outputs from the
            # limited command's entry: both limit the same solve in the same way.
            self._command_port = self.DeclareVectorOutputPort(
                "command",
                law_layout.num_commands,
                self._make_calc_command(),
                prerequisites_of_calc=limited_prerequisites,
            )
            solution_output("configuration_rate", geometry.num_configurations, lambda s: s.solution.configuration_rate)
            self.DeclareVectorOutputPort(
                "task",
                law.num_tasks,
                lambda context, out: out.SetFromVector(law.task_vector(self._configuration_port.Eval(context))),
                prerequisites_of_calc={self._configuration_port.ticket()},
            )
            # The outputs of the solve beside the command: each a port, and together (with the task vector
            # the solve used and the phase) the ``diagnostics`` vector that a logger records.
            solution_signals = {
                "nonholonomic_residual": (1, lambda s: [s.solution.nonholonomic_residual]),
                "jacobian_determinant": (1, lambda s: [s.solution.jacobian_determinant]),
                "singularity_measure": (1, lambda s: [s.solution.singularity_measure]),
                "damping": (1, lambda s: [s.solution.damping]),
                "limit_scaling": (2, lambda s: [s.limited.scaling, float(s.limited.steering_clipped)]),
            }
            for name, (size, value) in solution_signals.items():
                solution_output(name, size, value)
            self.DeclareVectorOutputPort(
                "active_phase",
                1,
                lambda context, out: out.SetAtIndex(0, T(self._active_phase(context))),
                prerequisites_of_calc={self.xd_ticket()},
            )
            sizes = {"task": law.num_tasks, **{name: size for name, (size, _) in solution_signals.items()}}
            sizes["active_phase"] = 1
            ends = list(itertools.accumulate(sizes.values()))
            self._diagnostics_layout = {
                name: slice(end - size, end) for (name, size), end in zip(sizes.items(), ends, strict=True)
            }
            values_of = [value for _, value in solution_signals.values()]
            active_phase = self._active_phase

            def solved_of(context: Context) -> _Solved:
                return evaluate_solved(context).get_value()

            def diagnostics(context: Context, out) -> None:
                solved = solved_of(context)
                values = [*solved.solution.task]
                for value in values_of:
                    values += value(solved)
                values.append(active_phase(context))
                # One array for the float controller: Eigen takes it faster than a list.
                out.SetFromVector(np.array(values) if self._is_float else scalars(values))

            self.DeclareVectorOutputPort("diagnostics", ends[-1], diagnostics, solved)

        def _construct_copy(self, other, converter=None) -> None:
            Impl._construct(self, **other._arguments, converter=converter)

        @property
        def law(self) -> ConfigurationControlLaw:
            """The control law: geometry, tasks, task vector and Jacobian."""
            return self._law

        @property
        def diagnostics_layout(self) -> dict[str, slice]:
            """The slice of each named signal in the ``diagnostics`` port's vector, in order."""
            return dict(self._diagnostics_layout)

        @property
        def num_phases(self) -> int:
            """Number of phases (1 without a schedule)."""
            return len(self._parameter_indices)

        @property
        def limits(self) -> RateLimits:
            """The rover and arm limits."""
            return self._limits

        @property
        def sample_period(self) -> float | None:
            """The period of the memory update (s), or None for once per integrator step."""
            return self._sample_period

        @property
        def solver(self) -> str:
            """Its entry of :data:`~roverarm_drake.control.solvers.SOLVERS`: ``"dls"``, ``"qp"``, ``"holistic"``
            or ``"diffik"``."""
            return self._solver

        @property
        def robustness(self) -> SingularityRobustness | None:
            """The singularity-robust damping schedule, or None."""
            return self._robustness

        def _check_weights(self, weights: ControlWeights, where: str = "") -> None:
            self._law.check_weights(weights, where)

        def _active_phase(self, context: Context) -> int:
            phase = context.get_discrete_state(self._phase_index).GetAtIndex(0)
            return int(phase if self._is_float else phase.value())

        def _resolve_phase(self, context: Context, phase: int | None) -> int:
            phase = self._active_phase(context) if phase is None else phase
            if not 0 <= phase < self.num_phases:
                raise ValueError(f"phase must be in 0..{self.num_phases - 1}, got {phase}")
            return phase

        def weights(self, context: Context, phase: int | None = None) -> ControlWeights:
            """The weights and gains of ``phase`` (default: the active one) in this controller's ``context``."""
            indices = self._parameter_indices[self._resolve_phase(context, phase)]
            velocity, task, gains = (context.get_numeric_parameter(i).CopyToVector() for i in indices)
            return ControlWeights(velocity=velocity, task=task, gains=gains)

        def set_weights(self, context: Context, weights: ControlWeights, phase: int | None = None) -> None:
            """Replace the weights and gains of ``phase`` (default: the active one): on-line retuning.

            Raises:
                ValueError: wrong sizes, negative entries, or ``W_v = 0`` on a non-square ``J``.
            """
            self._check_weights(weights)
            indices = self._parameter_indices[self._resolve_phase(context, phase)]
            for index, values in zip(indices, (weights.velocity, weights.task, weights.gains), strict=True):
                context.get_mutable_numeric_parameter(index).SetFromVector(values)

        def _solved(self, context: Context) -> _Solved:
            # EvalAbstract then get_value: cheaper than Eval, which dispatches on the value's type.
            return self._solved_cache.EvalAbstract(context).get_value()

        def _calc_phase_weights(self, context: Context, value) -> None:
            value.set_value(tuple(self.weights(context, phase) for phase in range(self.num_phases)))

        def _make_calc_solve(self):
            """The calc of the solve's cache entry: ``(solution, direction)`` of the registered solver."""
            if not self._is_float:
                return self._calc_solve_any_scalar
            if self._avoidance is not None:
                return self._make_calc_solve_avoiding()
            # The hot path: the ports, the settings and the entries bound once (an attribute lookup on a
            # pybind object costs what a dozen on a closure's cell do).
            configuration, desired_task, desired_task_rate = (
                self._configuration_port.Eval,
                self._desired_task_port.Eval,
                self._desired_task_rate_port.Eval,
            )
            solve_rates, weights_of, uses_direction = (
                self._solve_rates,
                self._weights_cache.EvalAbstract,
                (self._solver_uses_direction),
            )
            if uses_direction:  # the direction the last memory update decided, held within the step
                solve_rates = functools.partial(solve_rates, switch_direction=False)
            single_phase, active_phase, memory_index = self._single_phase, self._active_phase, self._memory_index
            same_arguments, solve_eq25, robustness = _same_arguments, self._solve_eq25, self._robustness

            def calc(context: Context, value) -> None:
                phases = weights_of(context).get_value()
                weights = phases[0] if single_phase else phases[active_phase(context)]
                direction = int(context.get_discrete_state(memory_index).GetAtIndex(1)) if uses_direction else 1
                q, desired, desired_rate = configuration(context), desired_task(context), desired_task_rate(context)
                q_bytes, held = q.tobytes(), value.get_mutable_value()
                kept = held[2]  # q first, here: on the derivative path it differs
                if (
                    kept is not None
                    and kept[0] == q_bytes
                    and same_arguments(held, q_bytes, desired, desired_rate, weights, direction)
                ):
                    return  # recomputed at the arguments it holds: its value stands
                arguments = (q_bytes, desired, desired_rate, weights, direction)
                if solve_eq25 is not None:  # dls: eq. 25, the driving direction as it is
                    held[:] = solve_eq25(q, desired, desired_rate, weights, robustness), direction, arguments, q
                    return
                solution, chosen = solve_rates(q, desired, desired_rate, weights, direction)
                held[:] = solution, chosen, arguments, q

            return calc

        def _make_calc_solve_avoiding(self):
            """The solve's calc with the distance rows: ``dls``: eq. 25, then the rows inside the influence
            distance as weighted tasks (:func:`~roverarm_drake.control.avoidance.solve_with_distance_rows`, from
            the free solve's Cholesky factor: :func:`~roverarm_drake.control.avoidance.solve_adding_distance_rows`);
            ``qp``: the prepared QP (:class:`~roverarm_drake.control.qp.LimitedRatesQP`, DAQP) with their
            velocity dampers; ``holistic``: the prepared holistic QP with NEO's
            (:func:`~roverarm_drake.control.avoidance.neo_velocity_dampers`)."""
            law, settings, rows_of = self._law, self._avoidance, self._distance_rows_port.Eval
            solve_rates, weights_of = self._solve_rates, self._weights_cache.EvalAbstract
            if self._solver in ("qp", "holistic"):
                arguments_of = self._direction_solver_arguments

                def calc_qp(context: Context, value) -> None:
                    arguments, extra = arguments_of(context)
                    solution, chosen = solve_rates(*arguments, switch_direction=False, **extra)
                    value.set_value((solution, chosen, None, arguments[0]))

                return calc_qp

            # The ports and settings bound once, as on the hot path without the rows.
            configuration, desired_task, desired_task_rate = (
                self._configuration_port.Eval,
                self._desired_task_port.Eval,
                self._desired_task_rate_port.Eval,
            )
            single_phase, active_phase = self._single_phase, self._active_phase

            def calc(context: Context, value) -> None:
                phases = weights_of(context).get_value()
                weights = phases[0] if single_phase else phases[active_phase(context)]
                q, desired, desired_rate = configuration(context), desired_task(context), desired_task_rate(context)
                solution, chosen = solve_rates(q, desired, desired_rate, weights, 1)
                rows = rows_of(context)
                if len(rows.distances):
                    solution = solve_adding_distance_rows(law, solution, desired, desired_rate, weights, rows, settings)
                value.set_value((solution, chosen, None, q))

            return calc

        def _calc_solve_any_scalar(self, context: Context, value) -> None:
            """The solve for ``AutoDiffXd``: eq. 25 (:meth:`ConfigurationControlLaw.solve_any_scalar`, the
            weights and gains as the context holds them); the solver's direction is the memory's."""
            q = self._configuration_port.Eval(context)
            desired = self._desired_task_port.Eval(context)
            desired_rate = self._desired_task_rate_port.Eval(context)
            indices = self._parameter_indices[0 if self._single_phase else self._active_phase(context)]
            velocity, task_weights, gains = (context.get_numeric_parameter(i).CopyToVector() for i in indices)
            rates = self._law.solve_any_scalar(q, desired, desired_rate, velocity, task_weights, gains)
            memory = context.get_discrete_state(self._memory_index).CopyToVector()
            value.get_mutable_value()[:] = _AnyScalarSolution(self._law, q, rates), int(memory[1].value()), None, q

        def _make_limit(self):
            """``limit(context) -> (solution, command, direction, q)``: eq. 9 (the drive's controls from the
            solve entry's rates and the memory), the command before the limits, the solver's driving
            direction, and the ``q`` the solve used (the configuration input's value: the entry is up to
            date with it). The driving direction after the command is the drive's ``direction`` of it (the
            command starts with the controls): the limited entry asks, the command port does not."""
            solve = self._solve_cache.EvalAbstract
            drive, layout, deadband = self._drive, self._layout, self._speed_deadband
            controls_of = drive.controls
            memory_index, is_float = self._memory_index, self._is_float
            heading = layout.heading

            def limit(context: Context) -> tuple:
                solution, direction, _, q = solve(context).get_value()
                memory = (
                    _MemoryOf(context, memory_index)
                    if is_float
                    else context.get_discrete_state(memory_index).CopyToVector()
                )
                rates = solution.configuration_rate
                controls = controls_of(float(q[heading]) if is_float else q[heading], rates, memory, deadband)
                return solution, command_from_rates(controls, rates, layout), direction, q

            return limit

        def _make_calc_limited(self):
            """The calc of the limited command's cache entry (the diagnostics read it): :meth:`_make_limit`'s
            command scaled into the limits, and the driving direction after it."""
            limit, drive, limits, limits_off, arm = (
                self._make_limit(),
                self._drive,
                self._limits,
                self._limits_off,
                self._layout.arm,
            )

            def calc(context: Context, value) -> None:
                solution, command, direction, q = limit(context)
                limited = LimitedCommand(command, 1.0, False) if limits_off else drive.limit(command, q[arm], limits)
                value.set_value(_Solved(solution, limited, int(drive.direction(command, direction))))

            return calc

        def _make_calc_command(self):
            """The command port's calc (the hot path): the command from the solve entry, limited as the
            limited command's entry limits it (one call into Python besides the solve's)."""
            limit, drive_limit, limits, arm = self._make_limit(), self._drive.limit, self._limits, self._layout.arm
            if self._limits_off and self._is_float:
                # No limit set (the usual controller): the drive's float command (its fused form where it
                # has one), written as it is computed (a test holds this port to the limited entry's command).
                solve, command_of = self._solve_cache.EvalAbstract, self._drive.float_command
                memory_index, heading, deadband = self._memory_index, self._layout.heading, self._speed_deadband

                def calc_unlimited(context: Context, output) -> None:
                    solution, _, _, q = solve(context).get_value()
                    memory = _MemoryOf(context, memory_index)
                    output.SetFromVector(command_of(q.item(heading), solution.configuration_rate, memory, deadband))

                return calc_unlimited
            if self._limits_off:
                return lambda context, output: output.SetFromVector(limit(context)[1])

            def calc(context: Context, output) -> None:
                _, command, _, q = limit(context)
                output.SetFromVector(drive_limit(command, q[arm], limits).command)

            return calc

        def _remember_steering_and_direction(self, context: Context, discrete_state: DiscreteValues) -> EventStatus:
            # From the command port's (cached) value: the drive says what it remembers of it.
            command = self._command_port.Eval(context)
            memory = discrete_state.get_mutable_vector(self._memory_index)
            remembered = self._drive.remembered(command, memory.CopyToVector())
            if self._decides_direction:
                remembered = (remembered[0], float(self._decide_direction(context)))
            if not self._is_float:
                memory.SetFromVector([T(0.0) + v for v in remembered])
                return EventStatus.Succeeded()
            if remembered[0] == memory.GetAtIndex(0) and remembered[1] == memory.GetAtIndex(1):
                # Unchanged (at rest, the usual case after a motion): no update, so the values cached
                # at this state stay valid (a fixed-step integrator's next step reuses them).
                return EventStatus.DidNothing()
            memory.SetFromVector(remembered)
            return EventStatus.Succeeded()

        def _decide_direction(self, context: Context) -> int:
            """The driving direction for the steps from this update on: the solver's choice at this state with
            switching allowed (both directions solved, the other taken with the hysteresis of
            :func:`~roverarm_drake.control.qp.takes_other_direction`). The continuous evaluations in between solve
            only the remembered direction, so the rates are smooth within an integrator step: a choice made
            inside the step's stages would switch between stages, and an error-controlled integrator would
            shrink its steps at the switch without ever stepping across it."""
            arguments, extra = self._direction_solver_arguments(context)
            return self._solve_rates(*arguments, switch_direction=True, **extra)[1]

        def _direction_solver_arguments(self, context: Context) -> tuple[tuple, dict]:
            """What a solver that reads the driving direction is called with at ``context``: ``(q, X_d, Xdot_d,
            weights, remembered direction)``, and with ``avoidance`` the keyword ``inequalities``: the distance
            rows' velocity dampers (``qp``: :func:`~roverarm_drake.control.avoidance.velocity_dampers`,
            ``holistic``: NEO's, :func:`~roverarm_drake.control.avoidance.neo_velocity_dampers`)."""
            phases = self._weights_cache.EvalAbstract(context).get_value()
            weights = phases[0] if self._single_phase else phases[self._active_phase(context)]
            direction = int(context.get_discrete_state(self._memory_index).GetAtIndex(1))
            q = self._configuration_port.Eval(context)
            desired, desired_rate = self._desired_task_port.Eval(context), self._desired_task_rate_port.Eval(context)
            extra = {}
            if self._avoidance is not None:
                dampers_of = velocity_dampers if self._solver == "qp" else neo_velocity_dampers
                extra["inequalities"] = dampers_of(self._distance_rows_port.Eval(context), self._avoidance)
            return (q, desired, desired_rate, weights, direction), extra

        def _make_phase_switch(self, phase: int):
            def switch(context: Context, discrete_state: DiscreteValues) -> EventStatus:
                discrete_state.get_mutable_vector(self._phase_index).SetAtIndex(0, phase)
                return EventStatus.Succeeded()

            return switch

    return Impl


#: The float controller (``ConfigurationController_[float]``).
ConfigurationController = ConfigurationController_[None]
