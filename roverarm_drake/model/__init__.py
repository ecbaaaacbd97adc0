"""The robot model: :class:`RoverArm` (a drive model and an arm model) and the :class:`Layout` of its vectors.

- :mod:`~roverarm_drake.model.layout`: named slices of ``q``, the rows of ``J``, ``X`` and the command;
- :mod:`~roverarm_drake.model.drives`: the drive models, one module each, and their registry;
- :mod:`~roverarm_drake.model.arm`: the arm interface; :mod:`~roverarm_drake.model.planar_arm`: the paper's arm;
- :mod:`~roverarm_drake.model.robot`: :class:`RoverArm`.
"""

from roverarm_drake.model.arm import ArmKinematics
from roverarm_drake.model.drives import DRIVES, DriveModel, register_drive
from roverarm_drake.model.drives.ackermann import Ackermann
from roverarm_drake.model.drives.differential_drive import DifferentialDrive
from roverarm_drake.model.drives.omnidirectional import Omnidirectional
from roverarm_drake.model.layout import Layout
from roverarm_drake.model.planar_arm import PlanarArm
from roverarm_drake.model.robot import RoverArm, planar_rover_arm

__all__ = [
    "DRIVES",
    "Ackermann",
    "ArmKinematics",
    "DifferentialDrive",
    "DriveModel",
    "Layout",
    "Omnidirectional",
    "PlanarArm",
    "RoverArm",
    "planar_rover_arm",
    "register_drive",
]
