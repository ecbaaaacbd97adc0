"""Extra tasks of a spatial arm: joint centering, the swivel angle, the 6-D manipulability, joint-limit margin
and torso height.

Each is an :class:`~roverarm_drake.model.task_base.ExtraTask` (one scalar ``z = g(q)`` and its row
``dg/dq``) registered in :data:`~roverarm_drake.model.tasks.TASK_TYPES`, so a scenario file names it by its
class name as YAML tag. Joints are named as ``trajectory.csv`` names them: an arm of a model file's joint
names (``robot.arm.joints``), ``theta_1 .. theta_n`` for the planar arm. The tasks of frames
(:class:`SwivelAngle`, :class:`SpatialManipulability`, :class:`TorsoHeight` of a frame) need an arm of a model
file (:class:`~roverarm_drake.model.multibody_arm.MultibodyArm`); their frames are checked when the planning
step has built it. Every value and row runs on float and ``AutoDiffXd`` arrays except
:meth:`SpatialManipulability.jacobian`, float only (it is the autodiff gradient of the value).
"""

import math
from dataclasses import dataclass, field

import numpy as np
from pydrake.autodiffutils import ExtractGradient, InitializeAutoDiff

from roverarm_drake.model.arm import ArmOutline
from roverarm_drake.model.robot import RoverArm
from roverarm_drake.model.task_base import ExtraTask, sparse_row


def arm_joint_names(robot: RoverArm) -> tuple[str, ...]:
    """The names of the arm's joints in the order of ``q``: its ``joint_names`` (an arm of a model file), or
    ``theta_1 .. theta_n`` (the planar arm), as ``trajectory.csv``'s columns."""
    names = getattr(robot.arm, "joint_names", None)
    return tuple(names) if names else tuple(f"theta_{k}" for k in range(1, robot.num_links + 1))


def _listed(names) -> str:
    return ", ".join(names) or "(none)"


def _joint_slots(task: ExtraTask, robot: RoverArm, joints: list[str]) -> list[int]:
    """The arm joints (from 0) of ``joints`` (every one when empty), refusing an unknown or repeated name."""
    names = arm_joint_names(robot)
    kind = type(task).__name__
    if len(set(joints)) != len(joints):
        raise ValueError(f"extra_tasks: {kind}.joints: each joint once, got {list(joints)}")
    for name in joints:
        if name not in names:
            raise ValueError(
                f"extra_tasks: {kind}.joints: {name!r} is not a joint of the arm; its joints: {_listed(names)}"
            )
    return [names.index(name) for name in joints] if joints else list(range(len(names)))


def _model_arm(task: ExtraTask, robot: RoverArm):
    """The arm of a model file of ``robot`` (its frames' kinematics), or None while the schema sizes the scenario
    (an :class:`~roverarm_drake.model.arm.ArmOutline`: the frames are checked on the built arm)."""
    arm = robot.arm
    if isinstance(arm, ArmOutline):
        return None
    if not hasattr(arm, "frame_kinematics"):
        raise ValueError(
            f"extra_tasks: {type(task).__name__} needs an arm of a model file (robot.arm: !ModelArm); "
            f"this robot's arm is a {type(arm).__name__}"
        )
    return arm


def _three_numbers(task: ExtraTask, name: str, values) -> np.ndarray:
    vector = np.asarray(values, float)
    if vector.shape != (3,) or not np.all(np.isfinite(vector)) or not np.linalg.norm(vector) > 1e-9:
        raise ValueError(
            f"extra_tasks: {type(task).__name__}.{name} must be three finite numbers, length > 0, got {list(values)}"
        )
    return vector / np.linalg.norm(vector)


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a x b`` of two 3-vectors, any scalar."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


@dataclass
class JointCentering(ExtraTask):
    """Distance of the arm's posture from a nominal one: ``z = |theta_J - theta_nominal|`` (rad), target 0.

    ``theta_J`` are the joints named in ``joints`` (every arm joint when empty), ``theta_nominal`` their
    ``nominal`` positions (one each); a prismatic joint's metres count as radians. The row is
    ``(theta_J - theta_nominal)^T / z`` on those joints, a unit row, so its feedback ``K (0 - z)`` alone has the
    least-norm solution ``thetadot_J = -K (theta_J - theta_nominal)``: every joint is drawn to its nominal
    position at the rate of Drake's differential IK's nominal-posture term, in one row (the task vector has
    one entry a task), while the other tasks keep their rows. At ``z = 0`` the row is zero (the direction is
    undefined there), so weight it below the end effector and give ``W_v > 0``.

    Attributes:
        joints: the joints by name (``robot.arm.joints`` or ``theta_k``); every arm joint when empty.
        nominal: their nominal positions (rad or m), one per joint.
    """

    joints: list[str] = field(default_factory=list)
    nominal: list[float] = field(default_factory=list)
    unit = "rad"

    def validate(self, robot: RoverArm) -> None:
        slots = _joint_slots(self, robot, list(self.joints))
        nominal = np.asarray(self.nominal, float)
        if nominal.shape != (len(slots),) or not np.all(np.isfinite(nominal)):
            raise ValueError(
                f"extra_tasks: JointCentering.nominal must be {len(slots)} finite numbers (one per joint), "
                f"got {list(self.nominal)}"
            )

    def _offsets(self, robot: RoverArm, q: np.ndarray) -> tuple[list[int], np.ndarray]:
        slots = _joint_slots(self, robot, list(self.joints))
        indices = [robot.layout.joint(slot + 1) for slot in slots]
        return indices, np.asarray(q)[indices] - np.asarray(self.nominal, float)

    def value(self, robot: RoverArm, q: np.ndarray):
        _, offsets = self._offsets(robot, q)
        return np.sqrt(offsets @ offsets)

    def jacobian(self, robot: RoverArm, q: np.ndarray) -> np.ndarray:
        indices, offsets = self._offsets(robot, q)
        distance = np.sqrt(offsets @ offsets)
        if not distance > 0:
            return np.zeros(robot.num_configurations)
        return sparse_row(robot, dict(zip(indices, offsets / distance, strict=True)))


@dataclass
class SwivelAngle(ExtraTask):
    """The swivel (elbow) angle of a 7-DOF arm: the angle of the arm's plane about its shoulder-wrist axis (rad).

    With S, E and W the world positions of the origins of the frames ``shoulder``, ``elbow`` and ``wrist``,
    ``u = (W - S) / |W - S|`` the shoulder-wrist axis and ``v = R_WB reference`` the reference direction (fixed
    in the arm's base frame B, so it turns with the rover), the elbow's offset from the axis is
    ``d = (E - S)`` less its component along ``u`` and the reference's is ``r = v`` less its own. Then

        z = atan2(u . (r x d), r . d) = atan2(u . (v x a), v . a - (v . u)(a . u)),  a = E - S,

    the angle from the reference plane (through the axis and ``v``) to the arm's plane (through the axis and
    E), positive by the right hand about ``u``, in (-pi, pi]. For an upright arm with ``reference`` up (B's z,
    the default), ``z = 0`` with the elbow straight above the shoulder-wrist axis. The row is
    ``(x dy - y dx) / (x^2 + y^2)`` of ``x = r . d``, ``y = u . (r x d)`` through the frames' translational
    Jacobians (:meth:`~roverarm_drake.model.multibody_arm.MultibodyArm.frame_kinematics`) and ``v``'s turn with
    the heading. Undefined with the arm straight (E on the axis) or the axis along ``v``; the value jumps by
    2 pi through +-pi.

    Attributes:
        shoulder, elbow, wrist: frames of the model (for the Panda ``panda_link2``, ``panda_link4``,
            ``panda_link6``; for TIAGo ``arm_2_link``, ``arm_4_link``, ``arm_6_link``).
        reference: the reference direction in the arm's base frame B; B's z when absent.
    """

    shoulder: str = ""
    elbow: str = ""
    wrist: str = ""
    reference: list[float] = field(default_factory=lambda: [0.0, 0.0, 1.0])
    unit = "rad"

    def validate(self, robot: RoverArm) -> None:
        for name in ("shoulder", "elbow", "wrist"):
            if not isinstance(getattr(self, name), str) or not getattr(self, name):
                raise ValueError(f"extra_tasks: SwivelAngle.{name} must name a frame of the arm's model")
        _three_numbers(self, "reference", self.reference)
        arm = _model_arm(self, robot)
        if arm is not None:
            for name in ("shoulder", "elbow", "wrist"):
                arm.check_frame(getattr(self, name), f"extra_tasks: SwivelAngle.{name}")

    def _parts(self, robot: RoverArm, q: np.ndarray, rows: bool):
        arm, layout = robot.arm, robot.layout
        shoulder, shoulder_rows = arm.frame_kinematics(q, layout, self.shoulder)
        elbow, elbow_rows = arm.frame_kinematics(q, layout, self.elbow)
        wrist, wrist_rows = arm.frame_kinematics(q, layout, self.wrist)
        reference = np.asarray(self.reference, float) / np.linalg.norm(np.asarray(self.reference, float))
        v = arm.base_frame_rotation(q, layout) @ reference
        a, b = elbow - shoulder, wrist - shoulder
        length = np.sqrt(b @ b)
        u = b / length
        va, vu, au = v @ a, v @ u, a @ u
        v_cross_a = _cross(v, a)
        x, y = va - vu * au, u @ v_cross_a
        if not rows:
            return x, y, None
        a_rows, b_rows = elbow_rows - shoulder_rows, wrist_rows - shoulder_rows
        u_rows = (b_rows - np.outer(u, u @ b_rows)) / length
        # v turns with the heading only: dv/dphi = z x v.
        v_rows = np.zeros((3, layout.num_configurations), dtype=np.result_type(v.dtype, float))
        v_rows[0, layout.heading], v_rows[1, layout.heading] = -v[1], v[0]
        dx = v @ a_rows + a @ v_rows - au * (u @ v_rows + v @ u_rows) - vu * (u @ a_rows + a @ u_rows)
        dy = v_cross_a @ u_rows + _cross(a, u) @ v_rows + _cross(u, v) @ a_rows
        return x, y, (x * dy - y * dx) / (x * x + y * y)

    def value(self, robot: RoverArm, q: np.ndarray):
        x, y, _ = self._parts(robot, np.asarray(q), rows=False)
        return np.arctan2(y, x)

    def jacobian(self, robot: RoverArm, q: np.ndarray) -> np.ndarray:
        return self._parts(robot, np.asarray(q), rows=True)[2]


def _spd_determinant(matrix: np.ndarray):
    """The determinant of a symmetric positive semi-definite matrix, by elimination without pivoting (its
    pivots are positive), any scalar: the product of the pivots."""
    m = np.array(matrix)
    determinant = 1.0
    for k in range(m.shape[0]):
        pivot = m[k, k]
        if not (pivot.value() if hasattr(pivot, "value") else pivot) > 0:  # singular (or negative by round-off)
            return 0.0 * pivot
        determinant = determinant * pivot
        m[k + 1 :, k + 1 :] = m[k + 1 :, k + 1 :] - np.outer(m[k + 1 :, k], m[k, k + 1 :]) / pivot
    return determinant


@dataclass
class SpatialManipulability(ExtraTask):
    """Yoshikawa's manipulability of a spatial arm alone, ``z = w = sqrt(det(J J^T))`` (m^3 for revolute joints).

    ``J`` is the 6 x n Jacobian of the tool point's spatial velocity (angular rows, then translational) with
    respect to the arm's joints only (:meth:`~roverarm_drake.model.multibody_arm.MultibodyArm.arm_spatial_jacobian`),
    expressed in the arm's base frame: ``w`` does not depend on the rover's pose, and is zero for ``n < 6``
    (refused). A prismatic joint mixes its unit in. The determinant is written out (elimination of the
    positive semi-definite ``J J^T``), so the value runs on float and ``AutoDiffXd``; the row is the autodiff
    gradient of that value at float ``q`` (float only: ``AutoDiffXd`` has no second derivatives) and zero on
    the base coordinates. As :class:`~roverarm_drake.model.tasks.Manipulability` (the planar arm's), the
    feedback ``K (w_d - w)`` toward a ``w_d`` above ``w`` is a gradient-ascent step, with damping (``W_v > 0``).
    """

    unit = "m^3"

    def validate(self, robot: RoverArm) -> None:
        _model_arm(self, robot)
        if robot.num_links < 6:
            raise ValueError(
                f"extra_tasks: SpatialManipulability needs at least 6 arm joints (det(J J^T) of the 6-D Jacobian "
                f"is 0 with fewer), got {robot.num_links}"
            )

    def value(self, robot: RoverArm, q: np.ndarray):
        jacobian = robot.arm.arm_spatial_jacobian(np.asarray(q), robot.layout)
        return np.sqrt(_spd_determinant(jacobian @ jacobian.T))

    def jacobian(self, robot: RoverArm, q: np.ndarray) -> np.ndarray:
        q = np.asarray(q)
        if q.dtype != np.float64:
            raise TypeError("SpatialManipulability.jacobian runs on float q only (the autodiff gradient of w)")
        arm = robot.layout.arm
        seeded = q.astype(object)
        seeded[arm] = InitializeAutoDiff(q[arm]).ravel()
        row = np.zeros(robot.num_configurations)
        row[arm] = ExtractGradient(np.atleast_1d(self.value(robot, seeded))).ravel()
        return row


@dataclass
class JointLimitMargin(ExtraTask):
    """The arm's margin to its joint limits, a smooth minimum over joints (dimensionless, 1 centred, 0 at a limit).

    Each joint i has ``d_i = 1 - s_i^2``, ``s_i = (theta_i - m_i) / h_i`` its offset from the middle ``m_i`` of
    its range in half ranges ``h_i``: 1 at the middle, 0 at either limit, negative past it. The task is their
    soft minimum

        z = -(1 / beta) log((1 / N) sum_i exp(-beta d_i)),   min_i d_i <= z <= min_i d_i + log(N) / beta,

    with ``beta`` the ``sharpness``: ``z`` follows the joint nearest its limit and is smooth. Its row is
    ``dz/dtheta_i = -2 p_i s_i / h_i`` with ``p_i`` the softmax weights ``exp(-beta d_i) / sum``. A target above
    the current ``z`` (e.g. 0.5) pushes the nearest joints inward; the target 1 is the all-centred maximum,
    where the row vanishes (use damping). The limits are ``lower`` and ``upper`` when given, else an arm of a
    model file's own (:attr:`~roverarm_drake.model.multibody_arm.MultibodyArm.joint_position_limits`), whose
    joints without finite limits are left out.

    Attributes:
        joints: the joints by name (``robot.arm.joints`` or ``theta_k``); every arm joint when empty.
        lower, upper: their limits (rad or m), one per joint, lower < upper; the model file's when empty.
        sharpness: ``beta`` (> 0).
    """

    joints: list[str] = field(default_factory=list)
    lower: list[float] = field(default_factory=list)
    upper: list[float] = field(default_factory=list)
    sharpness: float = 50.0
    unit = "1"

    def validate(self, robot: RoverArm) -> None:
        if not (isinstance(self.sharpness, int | float) and math.isfinite(self.sharpness) and self.sharpness > 0):
            raise ValueError(
                f"extra_tasks: JointLimitMargin.sharpness must be a finite number > 0, got {self.sharpness}"
            )
        slots = _joint_slots(self, robot, list(self.joints))
        given = bool(self.lower) or bool(self.upper)
        if given:
            lower, upper = np.asarray(self.lower, float), np.asarray(self.upper, float)
            if lower.shape != (len(slots),) or upper.shape != (len(slots),):
                raise ValueError(
                    f"extra_tasks: JointLimitMargin.lower and .upper must have {len(slots)} entries (one per joint), "
                    f"got {len(lower)} and {len(upper)}"
                )
            if not (np.all(np.isfinite(lower)) and np.all(np.isfinite(upper)) and np.all(lower < upper)):
                raise ValueError("extra_tasks: JointLimitMargin.lower and .upper must be finite with lower < upper")
        elif not isinstance(robot.arm, ArmOutline):
            if not hasattr(robot.arm, "joint_position_limits"):
                raise ValueError(
                    "extra_tasks: JointLimitMargin needs lower and upper for an arm without joint limits of its own"
                )
            if not self._limits(robot)[0]:
                raise ValueError(
                    "extra_tasks: JointLimitMargin: none of its joints has finite limits in the model file"
                )

    def _limits(self, robot: RoverArm) -> tuple[list[int], np.ndarray, np.ndarray]:
        """The indices in ``q`` of the joints it counts, and their lower and upper limits."""
        slots = _joint_slots(self, robot, list(self.joints))
        if self.lower or self.upper:
            lower, upper = np.asarray(self.lower, float), np.asarray(self.upper, float)
        else:
            limits = robot.arm.joint_position_limits
            lower, upper = limits.lower[slots], limits.upper[slots]
            finite = np.isfinite(lower) & np.isfinite(upper)
            slots, lower, upper = [s for s, f in zip(slots, finite, strict=True) if f], lower[finite], upper[finite]
        return [robot.layout.joint(slot + 1) for slot in slots], lower, upper

    def _margins(self, robot: RoverArm, q: np.ndarray):
        indices, lower, upper = self._limits(robot)
        middle, half_range = 0.5 * (lower + upper), 0.5 * (upper - lower)
        offsets = (np.asarray(q)[indices] - middle) / half_range
        margins = 1.0 - offsets * offsets
        # exp(-beta (d_i - d_min)): the same z, without underflow (the shift's derivative cancels exactly).
        values = [d.value() if hasattr(d, "value") else float(d) for d in margins]
        nearest = margins[int(np.argmin(values))]
        weights = np.exp(-self.sharpness * (margins - nearest))
        total = weights.sum()
        margin = nearest - np.log(total / len(indices)) / self.sharpness
        return indices, offsets, half_range, weights / total, margin

    def value(self, robot: RoverArm, q: np.ndarray):
        return self._margins(robot, q)[-1]

    def jacobian(self, robot: RoverArm, q: np.ndarray) -> np.ndarray:
        indices, offsets, half_range, weights, _ = self._margins(robot, q)
        return sparse_row(robot, dict(zip(indices, -2.0 * weights * offsets / half_range, strict=True)))


@dataclass
class TorsoHeight(ExtraTask):
    """The height of the torso: the world z of the origin of the frame ``frame`` (TIAGo's ``torso_lift_link``),
    or the position of the controlled joint ``joint`` (a prismatic joint: TIAGo's ``torso_lift_joint``) (m).

    Exactly one of the two. The frame's height comes from the arm's kinematics on the rover
    (:meth:`~roverarm_drake.model.multibody_arm.MultibodyArm.frame_kinematics`; the rover is planar, so its
    row is zero on the base coordinates); the joint's position is affine, its row a unit entry.

    Attributes:
        frame: a frame of the arm's model, or empty.
        joint: a controlled joint by name (``robot.arm.joints`` or ``theta_k``), or empty.
    """

    frame: str = ""
    joint: str = ""
    unit = "m"

    @property
    def affine(self) -> bool:
        """A joint's position is affine in ``q``; a frame's height is not."""
        return bool(self.joint)

    def validate(self, robot: RoverArm) -> None:
        if bool(self.frame) == bool(self.joint):
            raise ValueError("extra_tasks: TorsoHeight takes exactly one of frame (a frame of the model) and joint")
        if self.joint:
            slot = _joint_slots(self, robot, [self.joint])[0]
            types = getattr(robot.arm, "joint_types", None)
            if types is None and not isinstance(robot.arm, ArmOutline):  # the planar arm's joints are revolute
                raise ValueError(
                    f"extra_tasks: TorsoHeight.joint needs a prismatic joint; this robot's arm is a "
                    f"{type(robot.arm).__name__} of revolute joints"
                )
            if types is not None and types[slot] != "prismatic":
                raise ValueError(
                    f"extra_tasks: TorsoHeight.joint: {self.joint!r} is a {types[slot]} joint; it must be prismatic"
                )
            return
        arm = _model_arm(self, robot)
        if arm is not None:
            arm.check_frame(self.frame, "extra_tasks: TorsoHeight.frame")

    def value(self, robot: RoverArm, q: np.ndarray):
        if self.joint:
            return np.asarray(q)[robot.layout.joint(_joint_slots(self, robot, [self.joint])[0] + 1)]
        return robot.arm.frame_kinematics(np.asarray(q), robot.layout, self.frame)[0][2]

    def jacobian(self, robot: RoverArm, q: np.ndarray) -> np.ndarray:
        if self.joint:
            return sparse_row(robot, {robot.layout.joint(_joint_slots(self, robot, [self.joint])[0] + 1): 1.0})
        return robot.arm.frame_kinematics(np.asarray(q), robot.layout, self.frame)[1][2]


#: The spatial tasks, registered in :data:`~roverarm_drake.model.tasks.TASK_TYPES`.
SPATIAL_TASK_TYPES: tuple[type[ExtraTask], ...] = (
    JointCentering,
    SwivelAngle,
    SpatialManipulability,
    JointLimitMargin,
    TorsoHeight,
)
