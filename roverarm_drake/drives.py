"""The drive models a scenario can name (``robot.drive: !Tag {...}``): the public path to
:mod:`roverarm_drake.model.drives`, where each drive is one module and :data:`DRIVES` is their registry."""

from roverarm_drake.model.drives import DRIVES, DriveModel, register_drive
from roverarm_drake.model.drives.ackermann import Ackermann
from roverarm_drake.model.drives.differential_drive import DifferentialDrive
from roverarm_drake.model.drives.omnidirectional import Omnidirectional

__all__ = ["DRIVES", "Ackermann", "DifferentialDrive", "DriveModel", "Omnidirectional", "register_drive"]
