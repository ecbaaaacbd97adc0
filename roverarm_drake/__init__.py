"""roverarm_drake: configuration control of rover-mounted manipulators on Drake.

After H. Seraji, "Motion control of rover-mounted manipulators" (JPL). The
public API, by job:

- kinematics: :mod:`roverarm_drake.model.kinematics` (one module for everything)
- extra tasks: :mod:`roverarm_drake.model.tasks`
- the control law as functions: :mod:`roverarm_drake.control.law`; its solvers:
  :mod:`roverarm_drake.control.solvers`
- drive models: :class:`Ackermann`, :class:`DifferentialDrive` (:mod:`roverarm_drake.model`)
- the closed loop's Jacobian through ``ToAutoDiffXd``: :func:`closed_loop_jacobian`
- LeafSystems: :class:`TaskTrajectorySource`, :class:`ConfigurationController`,
  :class:`NonholonomicRoverArmPlant`
- scenarios (:func:`load_scenario`, :class:`Scenario`), builders, :func:`simulate` and its
  :class:`SimulationResult`.
- outputs: :func:`summarize`, :func:`write_trajectory_csv`, :func:`write_diagnostics_csv`,
  :func:`write_summary_json`, :func:`read_trajectory_csv`, and :func:`plot_figures`.
- assertions and a fixture for pytest: :mod:`roverarm_drake.testing`.
- the physical rover: :mod:`roverarm_drake.multibody` (:func:`make_multibody_plant`,
  :func:`make_multibody_diagram`, :class:`MultibodyConfig`), Meshcat in
  :mod:`roverarm_drake.run.visualization`.

``roverarm_drake.__version__`` is the installed version (``roverarm-drake --version``).

Each name is imported on first use (``from roverarm_drake import simulate`` imports
what ``simulate`` needs), so ``import roverarm_drake`` and the pytest plugin load
neither Drake nor matplotlib until something asks for them.
"""

from __future__ import annotations

import importlib

#: Public name -> the module that defines it.
_EXPORTS = {
    "RoverArmDiagram": "run.builders",
    "build_rover_arm_diagram": "run.builders",
    "make_controller": "run.builders",
    "make_kinematic_diagram": "run.builders",
    "make_kinematic_plant": "run.builders",
    "make_task_trajectory": "run.builders",
    "ConfigurationControlLaw": "control.law",
    "ControlWeights": "control.law",
    "RateSolution": "control.law",
    "SingularJacobianError": "control.law",
    "Ackermann": "model",
    "DifferentialDrive": "model",
    "DriveModel": "model",
    "RoverArmGeometry": "model.kinematics",
    "closed_loop_jacobian": "control.linearization",
    "MultibodyConfig": "scenario.multibody_config",
    "make_multibody_diagram": "multibody.diagram",
    "make_multibody_plant": "multibody.plant",
    "plot_figures": "run.plotting",
    "diagnostics_columns": "run.results",
    "read_trajectory_csv": "run.results",
    "summarize": "run.results",
    "trajectory_columns": "run.results",
    "write_diagnostics_csv": "run.results",
    "write_summary_json": "run.results",
    "write_trajectory_csv": "run.results",
    "Scenario": "scenario.schema",
    "ScenarioError": "scenario.schema",
    "load_scenario": "scenario.schema",
    "parse_scenario": "scenario.schema",
    "validate_scenario": "scenario.schema",
    "SimulationResult": "run.simulation",
    "simulate": "run.simulation",
    "ConfigurationController": "systems.configuration_controller",
    "NonholonomicRoverArmPlant": "systems.rover_arm_plant",
    "TaskTrajectorySource": "systems.task_trajectory_source",
    "straight_line_task_trajectory": "systems.task_trajectory_source",
    "ElbowAngle": "model.tasks",
    "ExtraTask": "model.tasks",
    "JointAngle": "model.tasks",
    "RoverHeading": "model.tasks",
}

__all__ = sorted(_EXPORTS)


def _installed_version() -> str:
    """The installed package's version, from its metadata ("unknown" for a checkout that is not installed)."""
    import importlib.metadata

    try:
        return importlib.metadata.version(__name__)
    except importlib.metadata.PackageNotFoundError:
        return "unknown"


def __getattr__(name: str) -> object:
    """A public name, imported from its module on first use; ``__version__`` from the package metadata."""
    if name == "__version__":
        globals()[name] = _installed_version()
        return globals()[name]
    if name not in _EXPORTS:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f"{__name__}.{_EXPORTS[name]}"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})
