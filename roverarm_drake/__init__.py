"""roverarm_drake: configuration control of rover-mounted manipulators on Drake.

After H. Seraji, "Motion control of rover-mounted manipulators" (JPL). The
public API, by job:

- kinematics: :mod:`roverarm_drake.kinematics` (one module for everything)
- extra tasks: :mod:`roverarm_drake.tasks`
- the control law as functions: :mod:`roverarm_drake.control`
- LeafSystems: :class:`TaskTrajectorySource`, :class:`ConfigurationController`,
  :class:`NonholonomicRoverArmPlant`
- scenarios (:func:`load_scenario`, :class:`Scenario`), builders, :func:`simulate` and its
  :class:`SimulationResult`.
- outputs: :func:`summarize`, :func:`write_trajectory_csv`, :func:`write_diagnostics_csv`,
  :func:`write_summary_json`, :func:`read_trajectory_csv`, and :func:`plot_figures`
  (imported on first use: it needs matplotlib).
- assertions and a fixture for pytest: :mod:`roverarm_drake.testing`.
- the physical rover: :mod:`roverarm_drake.multibody` (:func:`make_multibody_plant`,
  :func:`make_multibody_diagram`, :class:`MultibodyConfig`), Meshcat in
  :mod:`roverarm_drake.visualization`.
"""

from roverarm_drake.builders import (
    RoverArmDiagram,
    build_rover_arm_diagram,
    make_controller,
    make_kinematic_diagram,
    make_kinematic_plant,
    make_task_trajectory,
)
from roverarm_drake.control import ConfigurationControlLaw, ControlWeights, RateSolution, SingularJacobianError
from roverarm_drake.kinematics import RoverArmGeometry
from roverarm_drake.multibody.config import MultibodyConfig
from roverarm_drake.multibody.diagram import make_multibody_diagram
from roverarm_drake.multibody.plant import make_multibody_plant
from roverarm_drake.results import (
    diagnostics_columns,
    read_trajectory_csv,
    summarize,
    trajectory_columns,
    write_diagnostics_csv,
    write_summary_json,
    write_trajectory_csv,
)
from roverarm_drake.scenario import Scenario, ScenarioError, load_scenario, parse_scenario, validate_scenario
from roverarm_drake.simulation import SimulationResult, simulate
from roverarm_drake.systems.configuration_controller import ConfigurationController
from roverarm_drake.systems.rover_arm_plant import NonholonomicRoverArmPlant
from roverarm_drake.systems.task_trajectory_source import TaskTrajectorySource, straight_line_task_trajectory
from roverarm_drake.tasks import ElbowAngle, ExtraTask, JointAngle, RoverHeading

__all__ = [
    "ConfigurationControlLaw",
    "ConfigurationController",
    "ControlWeights",
    "ElbowAngle",
    "ExtraTask",
    "JointAngle",
    "MultibodyConfig",
    "NonholonomicRoverArmPlant",
    "RateSolution",
    "RoverArmDiagram",
    "RoverArmGeometry",
    "RoverHeading",
    "Scenario",
    "ScenarioError",
    "SimulationResult",
    "SingularJacobianError",
    "TaskTrajectorySource",
    "build_rover_arm_diagram",
    "diagnostics_columns",
    "load_scenario",
    "make_controller",
    "make_kinematic_diagram",
    "make_kinematic_plant",
    "make_multibody_diagram",
    "make_multibody_plant",
    "make_task_trajectory",
    "parse_scenario",
    "plot_figures",
    "read_trajectory_csv",
    "simulate",
    "straight_line_task_trajectory",
    "summarize",
    "trajectory_columns",
    "validate_scenario",
    "write_diagnostics_csv",
    "write_summary_json",
    "write_trajectory_csv",
]


def __getattr__(name: str) -> object:
    """``plot_figures``, imported on first use (matplotlib loads only when figures are drawn)."""
    if name == "plot_figures":
        from roverarm_drake.plotting import plot_figures

        return plot_figures
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
