"""The scenario's ``robot.arm``: the paper's planar arm (``!PlanarArm``) or an arm of a model file (``!ModelArm``).

``robot.link_lengths: [..]`` is the short form of ``robot.arm: !PlanarArm {link_lengths: [..]}``. A
``!ModelArm`` names a URDF or SDFormat file and the parts of it the controller uses; the schema sizes the
scenario from its ``joints`` and ``tip_task`` and checks what needs no parser (see
:func:`~roverarm_drake.scenario.schema.validate_scenario`); the planning step
(:func:`~roverarm_drake.run.plan.make_control_plan`) reads the file into a
:class:`~roverarm_drake.model.multibody_arm.MultibodyArm` and refuses an unknown file, frame or joint there.
"""

import typing
from dataclasses import dataclass, field

_REQUIRED = {"required": True}


@dataclass
class PlanarArm:
    """The paper's n-link planar arm: ``link_lengths`` l_1..l_n (m)."""

    link_lengths: list[float] = field(default_factory=list, metadata=_REQUIRED)


@dataclass
class MountConfig:
    """The pose of the arm's base frame B on the rover at P: ``xyz`` (m) and ``rpy`` (roll, pitch, yaw about
    the fixed x, y, z axes, rad), as a URDF origin. ``xyz``'s z is the height above P's ground plane."""

    xyz: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    rpy: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])


#: The URL scheme of a file inside a package.
PACKAGE_SCHEME = "package://"


@dataclass
class ModelArm:
    """An arm of a URDF or SDFormat model file.

    Attributes:
        file: the model, a path (relative to the scenario file's folder) or a ``package://name/..`` URL.
        packages: package name -> folder (relative to the scenario file's folder), for ``package://`` URLs;
            an installed ``example-robot-data`` is known without it.
        base_frame: the frame of the model mounted on the rover.
        tip_frame: the frame of the tip.
        tip_offset: the tool point in the tip frame (m); the tip frame's origin when absent.
        joints: the controlled joints, from the base to the tip (single-DOF revolute or prismatic).
        locked: positions of other single-DOF joints (rad or m); the rest are locked at 0.
        mount: the base frame's pose on the rover at P; P itself when absent.
        tip_task: the end-effector task: ``planar_position`` (x, y), ``position`` (x, y, z), ``pose`` (x, y, z
            and the tip frame's orientation), ``position_and_axis`` (x, y, z and the approach axis's direction).
        tip_axis: the approach axis in the tip frame of ``position_and_axis`` (normalised); its z axis when absent.
    """

    file: str = field(default="", metadata=_REQUIRED)
    packages: dict[str, str] = field(default_factory=dict)
    base_frame: str = field(default="", metadata=_REQUIRED)
    tip_frame: str = field(default="", metadata=_REQUIRED)
    tip_offset: list[float] | None = None
    joints: list[str] = field(default_factory=list, metadata=_REQUIRED)
    locked: dict[str, float] = field(default_factory=dict)
    mount: MountConfig | None = None
    tip_task: str = "planar_position"
    tip_axis: list[float] | None = None

    @property
    def is_package_url(self) -> bool:
        """Whether ``file`` is a ``package://`` URL."""
        return self.file.startswith(PACKAGE_SCHEME)


#: The arm kinds of ``robot.arm``.
ARM_TYPES = (PlanarArm, ModelArm)
#: The arm of a scenario: one of the tagged arm kinds.
ArmConfig = typing.Union[ARM_TYPES]  # noqa: UP007 - yaml_load_typed reads typing.Union
