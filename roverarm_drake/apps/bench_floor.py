"""The framework's floor: what the kinematic diagram's shape costs with no math in it.

A whole kinematic run spends its time in the derivative evaluations, each of which calls four
Python functions through Drake (the plant's derivative, the controller's command, the source's
two outputs), and in the loggers, each of which evaluates a Python output port at every sample.
:func:`measure_floor` times that shape with empty calcs: a diagram wired like the kinematic one
(a source with the two task outputs, a controller reading its three inputs, a plant with the
continuous state) whose calcs only set a constant, and one such Python output port.

Added to the math the run cannot skip (the plain function's evaluation, which computes the same
derivative, and the logged diagnostics' singular values and determinant), the floor bounds from
below what any implementation of this diagram, with these Python systems and these loggers, can
reach (:func:`floor_run_seconds`).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from pydrake.systems.framework import Context, ContinuousState, DiagramBuilder, LeafSystem

from roverarm_drake.apps.timing import Candidate, Figure, time_candidates


class _ConstantTaskSource(LeafSystem):
    """The source's shape: outputs ``desired_task`` and ``desired_task_rate`` (size ``num_tasks``), constants."""

    def __init__(self, num_tasks: int) -> None:
        super().__init__()
        value = np.zeros(num_tasks)
        for name in ("desired_task", "desired_task_rate"):
            self.DeclareVectorOutputPort(
                name, num_tasks, lambda context, out: out.SetFromVector(value), {self.time_ticket()}
            )


class _ReadingController(LeafSystem):
    """The controller's shape: inputs ``configuration``, ``desired_task``, ``desired_task_rate``; output
    ``command`` (size ``num_commands``), a constant set after evaluating the three inputs."""

    def __init__(self, num_configurations: int, num_tasks: int, num_commands: int) -> None:
        super().__init__()
        inputs = [
            self.DeclareVectorInputPort("configuration", num_configurations).Eval,
            self.DeclareVectorInputPort("desired_task", num_tasks).Eval,
            self.DeclareVectorInputPort("desired_task_rate", num_tasks).Eval,
        ]
        value = np.zeros(num_commands)

        def command(context: Context, out) -> None:
            for read in inputs:
                read(context)
            out.SetFromVector(value)

        self.DeclareVectorOutputPort("command", num_commands, command)


class _IdlePlant(LeafSystem):
    """The plant's shape: continuous state (size ``num_configurations``), input ``command``, the
    derivative a constant set after evaluating the command; outputs ``configuration`` (the state)
    and ``probe``, a Python port of one constant that depends on the state: what a logger of a
    Python port costs per sample at least."""

    def __init__(self, num_configurations: int, num_commands: int) -> None:
        super().__init__()
        self._command = self.DeclareVectorInputPort("command", num_commands).Eval
        self._zero = np.zeros(num_configurations)
        state = self.DeclareContinuousState(num_configurations)
        self.DeclareStateOutputPort("configuration", state)
        self.DeclareVectorOutputPort("probe", 1, lambda context, out: out.SetAtIndex(0, 0.0), {self.xc_ticket()})

    def DoCalcTimeDerivatives(self, context: Context, derivatives: ContinuousState) -> None:
        self._command(context)
        derivatives.get_mutable_vector().SetFromVector(self._zero)


def measure_floor(
    num_configurations: int,
    num_tasks: int,
    num_commands: int,
    samples: Sequence[tuple[float, np.ndarray]],
    *,
    repeats: int,
    batch_seconds: float,
) -> dict[str, Figure]:
    """Per call (us), on the empty-calc diagram of these sizes, cycling through ``samples`` of
    ``(time, configuration)`` as the isolated evaluation of the real diagram does:
    ``evaluation`` (``SetTime``, ``SetContinuousState``, ``EvalTimeDerivatives``), and
    ``python_port``: the probe port's evaluation after ``SetContinuousState``, net of that update.
    """
    builder = DiagramBuilder()
    source = builder.AddSystem(_ConstantTaskSource(num_tasks))
    controller = builder.AddSystem(_ReadingController(num_configurations, num_tasks, num_commands))
    plant = builder.AddSystem(_IdlePlant(num_configurations, num_commands))
    builder.Connect(source.GetOutputPort("desired_task"), controller.GetInputPort("desired_task"))
    builder.Connect(source.GetOutputPort("desired_task_rate"), controller.GetInputPort("desired_task_rate"))
    builder.Connect(plant.GetOutputPort("configuration"), controller.GetInputPort("configuration"))
    builder.Connect(controller.GetOutputPort("command"), plant.GetInputPort("command"))
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    plant_context = plant.GetMyContextFromRoot(context)
    probe = plant.GetOutputPort("probe")
    states = [state for _, state in samples]

    def evaluate(sample: tuple[float, np.ndarray]) -> object:
        context.SetTime(sample[0])
        context.SetContinuousState(sample[1])
        return diagram.EvalTimeDerivatives(context)

    def read_probe(state: np.ndarray) -> object:
        context.SetContinuousState(state)
        return probe.Eval(plant_context)

    figures = time_candidates(
        {
            "evaluation": Candidate(evaluate, list(samples)),
            "probe": Candidate(read_probe, states),
            "state_update_only": Candidate(context.SetContinuousState, states),
        },
        repeats=repeats,
        batch_seconds=batch_seconds,
    )
    probe_figure, update = figures.pop("probe"), figures.pop("state_update_only")
    figures["python_port"] = Figure(
        median=max(probe_figure.median - update.median, 0.0),
        min=max(probe_figure.min - update.median, 0.0),
        max=max(probe_figure.max - update.median, 0.0),
        unit=probe_figure.unit,
        repeats=probe_figure.repeats,
        batch=probe_figure.batch,
    )
    return figures


def floor_run_seconds(
    evaluations: int,
    samples: int,
    python_loggers: int,
    floor_us: float,
    plain_us: float,
    port_us: float,
    diagnostics_us: float,
) -> float:
    """The least a run can take (s): ``evaluations`` derivative evaluations, each the framework's
    floor (``floor_us``) plus the plain function's math (``plain_us``), and ``samples`` log samples,
    each ``python_loggers`` Python ports at ``port_us`` and the diagnostics' own math
    (``diagnostics_us``: the smallest singular value and the determinant of ``J``). It leaves out
    the integrator's own work and the per-step memory update."""
    return (evaluations * (floor_us + plain_us) + samples * (python_loggers * port_us + diagnostics_us)) * 1e-6
