"""Extra task functions ``z = g(q)`` and their Jacobians ``J_c = dg/dq`` (eq. 18/19).

Each task is a small dataclass; its class name is its YAML tag in a scenario
(``!RoverHeading {}``, ``!ElbowAngle {joint: 2}``). To add a task from Python,
subclass :class:`ExtraTask`, implement :meth:`~ExtraTask.value` and
:meth:`~ExtraTask.jacobian` with numpy operations (so autodiff can check the
Jacobian), and pass an instance to the controller; nothing in the package has
to change. Joints count from 1, as in the paper.

Besides the paper's geometric tasks (heading, joint and elbow angles) the
library holds the kinds section 3 of the paper names: more geometric variables
(:class:`RoverPosition`, :class:`HeadingToward`) and abstract functions whose
gradient the controller projects (:class:`Manipulability`,
:class:`JointLimitDistance`, :class:`ElbowSide`). Every value and Jacobian is
analytic and written with numpy operations that also run on object arrays of
``AutoDiffXd`` (no ``np.linalg`` on ``q``-dependent matrices). The tasks of a spatial arm (an arm of a
model file) are in :mod:`~roverarm_drake.model.spatial_tasks`; :data:`TASK_TYPES` ends with them.
"""

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from roverarm_drake.model.kinematics import arm_jacobian, arm_jacobian_derivatives
from roverarm_drake.model.layout import Layout
from roverarm_drake.model.robot import RoverArm
from roverarm_drake.model.spatial_tasks import SPATIAL_TASK_TYPES
from roverarm_drake.model.task_base import ExtraTask, sparse_row

X_F, Y_F, PHI = Layout.x, Layout.y, Layout.heading


class _JointTask(ExtraTask):
    """A task on one arm joint ``joint`` (from 1)."""

    joint: int

    def validate(self, robot: RoverArm) -> None:
        if not isinstance(self.joint, int) or not 1 <= self.joint <= robot.num_links:
            raise ValueError(
                f"extra_tasks: {type(self).__name__}.joint must be an integer in "
                f"1..{robot.num_links} (the arm's joints), got {self.joint!r}"
            )

    def _index(self, robot: RoverArm) -> int:
        return robot.layout.joint(self.joint)


@dataclass
class RoverHeading(ExtraTask):
    """``z = phi``, the rover heading (rad)."""

    affine = True

    def value(self, robot, q):
        return q[PHI]

    def jacobian(self, robot, q):
        row = np.zeros(robot.num_configurations)
        row[PHI] = 1.0
        return row


@dataclass
class JointAngle(_JointTask):
    """``z = theta_k``, one arm joint angle (rad)."""

    affine = True

    joint: int = 1

    def value(self, robot, q):
        return q[self._index(robot)]

    def jacobian(self, robot, q):
        row = np.zeros(robot.num_configurations)
        row[self._index(robot)] = 1.0
        return row


@dataclass
class ElbowAngle(_JointTask):
    """``z = psi = pi - theta_k``, the inner angle between links k-1 and k (rad, eq. 26)."""

    affine = True

    joint: int = 2

    def value(self, robot, q):
        return np.pi - q[self._index(robot)]

    def jacobian(self, robot, q):
        row = np.zeros(robot.num_configurations)
        row[self._index(robot)] = -1.0
        return row


@dataclass
class RoverPosition(ExtraTask):
    """``z = x_f`` or ``z = y_f``: one world coordinate of the front-axle midpoint P (m).

    P can only move along the rover's axis (and turn), so with
    :class:`RoverHeading` as the other rover row ``det J`` is ``det J_a`` times
    ``sin phi`` for ``y`` or ``cos phi`` for ``x`` (up to sign): singular when the
    rover's axis is across the prescribed coordinate.

    Attributes:
        axis: ``"x"`` or ``"y"``.
    """

    affine = True

    axis: str = "x"
    unit = "m"

    def validate(self, robot: RoverArm) -> None:
        if self.axis not in ("x", "y"):
            raise ValueError(f"extra_tasks: RoverPosition.axis must be 'x' or 'y', got {self.axis!r}")

    def _index(self, robot: RoverArm) -> int:
        """Index of the coordinate in ``q``."""
        return X_F if self.axis == "x" else Y_F

    def value(self, robot: RoverArm, q: np.ndarray):
        return q[self._index(robot)]

    def jacobian(self, robot: RoverArm, q: np.ndarray) -> np.ndarray:
        return sparse_row(robot, {self._index(robot): 1.0})


@dataclass
class HeadingToward(ExtraTask):
    """Heading error to a fixed world point: ``z = wrap(phi - atan2(y_t - y_f, x_t - x_f))`` (rad).

    The bearing is taken from P, the front-axle midpoint (where the arm is
    mounted and whose coordinates are in ``q``): ``z = 0`` means the rover's
    main axis, extended forward through P, passes through the target.
    ``wrap`` is ``atan2(sin, cos)``, so ``z`` lies in (-pi, pi] and a straight
    line to the target value 0 turns the short way; the value jumps by 2 pi
    where the target is straight behind P. The Jacobian is
    ``[-dy / rho^2, dx / rho^2, 1, 0 .. 0]`` with ``(dx, dy) = target - P``,
    ``rho = |target - P|``; it is undefined when P is on the target.

    In a scenario, ``!HeadingToward {}`` without a ``target`` faces the end-effector
    target of its motion (the rover heads toward where the arm must reach).

    Attributes:
        target: ``[x_t, y_t]``, the world point to face (m).
    """

    target: list[float] = field(default_factory=lambda: [math.nan, math.nan])
    unit = "rad"

    def validate(self, robot: RoverArm) -> None:
        point = np.asarray(self.target, dtype=float)
        if point.shape != (2,) or not np.all(np.isfinite(point)):
            raise ValueError(
                f"extra_tasks: HeadingToward.target must be two finite numbers [x, y] (m), got {list(self.target)}"
            )

    def _offset(self, q: np.ndarray) -> tuple:
        """``(x_t - x_f, y_t - y_f)`` (m)."""
        return self.target[0] - q[X_F], self.target[1] - q[Y_F]

    def value(self, robot: RoverArm, q: np.ndarray):
        dx, dy = self._offset(q)
        error = q[PHI] - np.arctan2(dy, dx)
        return np.arctan2(np.sin(error), np.cos(error))

    def jacobian(self, robot: RoverArm, q: np.ndarray) -> np.ndarray:
        dx, dy = self._offset(q)
        squared_distance = dx * dx + dy * dy
        return sparse_row(robot, {X_F: -dy / squared_distance, Y_F: dx / squared_distance, PHI: 1.0})


def _arm_gram_determinant(jacobian: np.ndarray):
    """``det(J_a J_a^T)`` of a 2 x n arm Jacobian, by Cauchy-Binet (m^4).

    The sum of the squared 2 x 2 minors ``J_0k J_1m - J_1k J_0m``: the same
    number as the 2 x 2 determinant, but a sum of squares, so it is never
    negative by round-off near a singular arm.
    """
    minors = np.outer(jacobian[0], jacobian[1]) - np.outer(jacobian[1], jacobian[0])
    return 0.5 * (minors * minors).sum()


@dataclass
class Manipulability(ExtraTask):
    """Yoshikawa's manipulability of the arm alone, ``z = w = sqrt(det(J_a J_a^T))`` (m^2).

    ``J_a`` is the 2 x n arm Jacobian with respect to the joint angles only
    (:func:`~roverarm_drake.model.kinematics.arm_jacobian`). ``w`` does not depend on
    ``x_f``, ``y_f``, ``phi`` or ``theta_1`` (a rotation of the whole arm leaves
    it unchanged), so its Jacobian is non-zero only on ``theta_2 .. theta_n``.
    For n = 2, ``w = l_1 l_2 |sin theta_2|``, largest (``l_1 l_2``) at
    ``theta_2 = +-90 deg``: the paper's target elbow angle ``psi = 90 deg``
    (section 3). :func:`maximum_manipulability` gives the largest ``w`` of any
    arm so that a scenario can target it. A one-link arm is rejected:
    ``det(J_a J_a^T)`` is 0 at every configuration.

    The gradient is analytic: ``dw/dq_i = 0.5 w tr(A^-1 dA/dq_i)`` with
    ``A = J_a J_a^T``, written as ``tr(adj(A) J_a (dJ_a/dq_i)^T) / w`` with the
    2 x 2 adjugate (no inverse) and the analytic second derivatives of
    :func:`~roverarm_drake.model.kinematics.arm_jacobian_derivatives`. At a singular
    arm (``w = 0``) ``w`` has a kink: the row is zero when ``w`` is exactly 0,
    and within round-off of it (``w`` about 1e-16 of the reach squared) it is
    one of the one-sided gradients, of the size of ``l_1 l_2``.

    Gradient projection (the paper's "abstract mathematical function", section 3):
    with ``J_c = grad w`` as a row of ``J`` and a target ``w_d`` above the current
    ``w``, eq. 25's feedback ``K (w_d - w)`` asks for ``grad w . qdot > 0``; the
    least-squares solution meets it with a rate along ``grad w`` projected through
    the stacked Jacobian, so the end effector and the other rows are kept while
    the arm climbs ``w``: a gradient-ascent step of size ``K (w_d - w)``. Since
    ``grad w = 0`` at the maximum, target the maximum with damping (``W_v > 0``);
    with ``W_v = 0`` and a square ``J`` target a value below it.
    """

    unit = "m^2"

    def validate(self, robot: RoverArm) -> None:
        if not hasattr(robot.arm, "joint_jacobian_derivatives"):
            raise ValueError(
                f"extra_tasks: Manipulability needs the planar arm of robot.link_lengths (its analytic second "
                f"derivatives); this robot's arm is a {type(robot.arm).__name__}"
            )
        if robot.num_links < 2:
            raise ValueError(
                "extra_tasks: Manipulability needs robot.link_lengths with at least 2 links; "
                f"got {robot.num_links}: a one-link arm's det(J_a J_a^T) is 0 everywhere"
            )

    def value(self, robot: RoverArm, q: np.ndarray):
        return np.sqrt(_arm_gram_determinant(arm_jacobian(q, robot)))

    def jacobian(self, robot: RoverArm, q: np.ndarray) -> np.ndarray:
        jacobian = arm_jacobian(q, robot)
        manipulability = np.sqrt(_arm_gram_determinant(jacobian))
        if not manipulability > 0:
            return np.zeros(robot.num_configurations)
        gram = jacobian @ jacobian.T
        adjugate = np.array([[gram[1, 1], -gram[0, 1]], [-gram[1, 0], gram[0, 0]]])
        # Rows x_f, y_f, phi, theta_1 are zero exactly: w is invariant to translating and turning the whole arm
        # (the general formula gives them as a cancellation, which round-off spoils near a singular arm).
        first = robot.layout.joint(2)
        derivatives = arm_jacobian_derivatives(q, robot)[first:]
        row = np.zeros(robot.num_configurations, dtype=np.result_type(jacobian.dtype, float))
        row[first:] = ((adjugate @ jacobian)[np.newaxis] * derivatives).sum(axis=(1, 2)) / manipulability
        return row


def maximum_manipulability(robot: RoverArm) -> float:
    """The largest :class:`Manipulability` ``w`` of the arm over all joint angles (m^2).

    ``l_1 l_2`` for n = 2; see :func:`maximize_manipulability` for n >= 3.
    A scenario can target it (``extra_task_target``), with damping.

    Raises:
        ValueError: for a one-link arm.
    """
    return maximize_manipulability(robot)[0]


def maximize_manipulability(robot: RoverArm, gradient_tolerance: float = 1e-10) -> tuple[float, np.ndarray]:
    """The largest :class:`Manipulability` ``w`` (m^2) and joint angles ``theta_1 .. theta_n`` (rad) reaching it.

    ``w`` does not depend on ``theta_1``, which is returned as 0.
    For n = 2 it is ``l_1 l_2`` at ``theta_2 = 90 deg`` (or -90 deg). For n >= 3 it is
    found numerically: ``scipy.optimize.minimize`` (BFGS) of ``-w`` over
    ``theta_2 .. theta_n`` (the only angles ``w`` depends on), with the analytic
    gradient, from a few deterministic starts, until the gradient's norm is
    below ``gradient_tolerance`` times the reach (m).

    Raises:
        ValueError: for a one-link arm.
    """
    from scipy.optimize import minimize  # here, not at import: it costs a CLI start 0.4 s

    task = Manipulability()
    task.validate(robot)
    lengths = robot.link_lengths
    if robot.num_links == 2:
        return lengths[0] * lengths[1], np.array([0.0, np.pi / 2])
    n, first = robot.num_links, robot.layout.joint(2)
    starts = [np.full(n - 1, np.pi / 2), np.pi / 2 * (-1.0) ** np.arange(n - 1), np.full(n - 1, 2 * np.pi / n)]
    starts += list(np.random.default_rng(0).uniform(-np.pi, np.pi, size=(4, n - 1)))

    def negative_value_and_gradient(angles: np.ndarray) -> tuple[float, np.ndarray]:
        q = np.concatenate([np.zeros(first), angles])
        return -float(task.value(robot, q)), -task.jacobian(robot, q)[first:]

    best, best_angles = 0.0, starts[0]
    for start in starts:
        solution = minimize(
            negative_value_and_gradient,
            start,
            jac=True,
            method="BFGS",
            options={"gtol": gradient_tolerance * robot.reach, "maxiter": 500},
        )
        if -solution.fun > best:
            best, best_angles = -float(solution.fun), solution.x
    return best, np.concatenate([[0.0], best_angles])


@dataclass
class JointLimitDistance(_JointTask):
    """Normalised squared distance of joint k from the middle of its range (dimensionless).

    ``z = ((theta_k - m) / h)^2`` with ``m = (lower + upper) / 2`` and
    ``h = (upper - lower) / 2``: 0 with the joint centred, 1 at either limit,
    above 1 past it (one term of Liegeois' joint-limit objective, normalised by
    the half range instead of the range). Its gradient ``2 (theta_k - m) / h^2``
    vanishes at the centre, so the target 0 is a minimum that the rows can
    only approach with damping (``W_v > 0``), slowly; with ``W_v = 0`` and a
    square ``J``, target a value in (0, 1), which keeps the joint on its side
    of the centre at that distance.

    Attributes:
        joint: the joint k (from 1).
        lower: the lower joint limit (rad).
        upper: the upper joint limit (rad), above ``lower``.
    """

    joint: int = 1
    lower: float = math.nan
    upper: float = math.nan
    unit = "1"

    def validate(self, robot: RoverArm) -> None:
        super().validate(robot)
        if not (math.isfinite(self.lower) and math.isfinite(self.upper) and self.lower < self.upper):
            raise ValueError(
                "extra_tasks: JointLimitDistance.lower and JointLimitDistance.upper must be finite numbers (rad) "
                f"with lower < upper, got lower = {self.lower}, upper = {self.upper}"
            )

    def _offset(self, robot: RoverArm, q: np.ndarray) -> tuple:
        """``((theta_k - m) / h, h)``: the normalised offset and the half range (rad)."""
        middle, half_range = 0.5 * (self.lower + self.upper), 0.5 * (self.upper - self.lower)
        return (q[self._index(robot)] - middle) / half_range, half_range

    def value(self, robot: RoverArm, q: np.ndarray):
        offset, _ = self._offset(robot, q)
        return offset * offset

    def jacobian(self, robot: RoverArm, q: np.ndarray) -> np.ndarray:
        offset, half_range = self._offset(robot, q)
        return sparse_row(robot, {self._index(robot): 2.0 * offset / half_range})


@dataclass
class ElbowSide(_JointTask):
    """``z = sin(theta_k)``: which side of link k-1 link k bends to (dimensionless).

    Positive when link k turns counterclockwise (to the left) from link k-1
    (from the rover's axis for k = 1), negative when clockwise; the paper's start
    ``theta_2 = 150 deg`` gives ``z = +0.5``. A target ``+s`` or ``-s`` with
    ``0 < s < 1`` keeps the elbow on that side (the row ``cos(theta_k)`` is
    non-zero there); at ``|z| = 1`` the row vanishes, so with ``W_v = 0`` keep
    ``|s| < 1``.

    Attributes:
        joint: the joint k (from 1).
    """

    joint: int = 2
    unit = "1"

    def value(self, robot: RoverArm, q: np.ndarray):
        return np.sin(q[self._index(robot)])

    def jacobian(self, robot: RoverArm, q: np.ndarray) -> np.ndarray:
        return sparse_row(robot, {self._index(robot): np.cos(q[self._index(robot)])})


#: The task kinds a scenario file can name, by tag.
TASK_TYPES: tuple[type[ExtraTask], ...] = (
    RoverHeading,
    JointAngle,
    ElbowAngle,
    RoverPosition,
    HeadingToward,
    Manipulability,
    JointLimitDistance,
    ElbowSide,
    *SPATIAL_TASK_TYPES,
)


def _task_base_name(task: ExtraTask) -> str:
    parts = [type(task).__name__]
    if dataclasses.is_dataclass(task):
        for item in dataclasses.fields(task):
            value = getattr(task, item.name)
            if isinstance(value, int | str) and not isinstance(value, bool) and value != "":
                parts.append(str(value))
    return "_".join(parts)


def task_column_names(tasks: tuple[ExtraTask, ...] | list[ExtraTask]) -> list[str]:
    """Column names of the extra tasks: the task's class, then its integer or (non-empty) text settings.

    For example ``RoverHeading``, ``ElbowAngle_2`` (joint 2), ``RoverPosition_x``. Tasks
    that would share a name get ``_task<k>`` (their place in the task vector, from 1).
    """
    bases = [_task_base_name(task) for task in tasks]
    return [base if bases.count(base) == 1 else f"{base}_task{k + 1}" for k, base in enumerate(bases)]
