"""roverarm_drake: configuration control of rover-mounted manipulators on Drake.

After H. Seraji, "Motion control of rover-mounted manipulators" (JPL). The
public API, by job:

- kinematics: :mod:`roverarm_drake.kinematics` (one module for everything)
- extra tasks: :mod:`roverarm_drake.tasks`
- the control law as functions: :mod:`roverarm_drake.control`
- LeafSystems: :class:`TaskTrajectorySource`, :class:`ConfigurationController`,
  :class:`NonholonomicRoverArmPlant`
- scenarios, builders, simulation and outputs.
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
from roverarm_drake.results import summarize, trajectory_columns, write_summary_json, write_trajectory_csv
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
    "load_scenario",
    "make_controller",
    "make_kinematic_diagram",
    "make_kinematic_plant",
    "make_multibody_diagram",
    "make_multibody_plant",
    "make_task_trajectory",
    "parse_scenario",
    "simulate",
    "straight_line_task_trajectory",
    "summarize",
    "trajectory_columns",
    "validate_scenario",
    "write_summary_json",
    "write_trajectory_csv",
]
