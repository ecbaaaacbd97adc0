"""roverarm_drake: configuration control of rover-mounted manipulators on Drake.

After H. Seraji, "Motion control of rover-mounted manipulators" (JPL). The
public API, by job:

- kinematics: :mod:`roverarm_drake.kinematics` (one module for everything)
- extra tasks: :mod:`roverarm_drake.tasks`
- the control law as functions: :mod:`roverarm_drake.control`; its solvers:
  :mod:`roverarm_drake.solvers`
- drive models: :class:`Ackermann`, :class:`DifferentialDrive` (:mod:`roverarm_drake.drives`)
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
  :mod:`roverarm_drake.visualization`.

``roverarm_drake.__version__`` is the installed version (``roverarm-drake --version``).

Each name is imported on first use (``from roverarm_drake import simulate`` imports
what ``simulate`` needs), so ``import roverarm_drake`` and the pytest plugin load
neither Drake nor matplotlib until something asks for them.
"""

from __future__ import annotations

import importlib

#: Public name -> the module that defines it.
_EXPORTS = {
    "RoverArmDiagram": "builders",
    "build_rover_arm_diagram": "builders",
    "make_controller": "builders",
    "make_kinematic_diagram": "builders",
    "make_kinematic_plant": "builders",
    "make_task_trajectory": "builders",
    "ConfigurationControlLaw": "control",
    "ControlWeights": "control",
    "RateSolution": "control",
    "SingularJacobianError": "control",
    "Ackermann": "drives",
    "DifferentialDrive": "drives",
    "DriveModel": "drives",
    "RoverArmGeometry": "kinematics",
    "closed_loop_jacobian": "linearization",
    "MultibodyConfig": "multibody_config",
    "make_multibody_diagram": "multibody.diagram",
    "make_multibody_plant": "multibody.plant",
    "plot_figures": "plotting",
    "diagnostics_columns": "results",
    "read_trajectory_csv": "results",
    "summarize": "results",
    "trajectory_columns": "results",
    "write_diagnostics_csv": "results",
    "write_summary_json": "results",
    "write_trajectory_csv": "results",
    "Scenario": "scenario",
    "ScenarioError": "scenario",
    "load_scenario": "scenario",
    "parse_scenario": "scenario",
    "validate_scenario": "scenario",
    "SimulationResult": "simulation",
    "simulate": "simulation",
    "ConfigurationController": "systems.configuration_controller",
    "NonholonomicRoverArmPlant": "systems.rover_arm_plant",
    "TaskTrajectorySource": "systems.task_trajectory_source",
    "straight_line_task_trajectory": "systems.task_trajectory_source",
    "ElbowAngle": "tasks",
    "ExtraTask": "tasks",
    "JointAngle": "tasks",
    "RoverHeading": "tasks",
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
