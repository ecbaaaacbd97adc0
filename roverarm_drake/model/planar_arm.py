"""The paper's n-link planar arm, mounted at P: positions, Jacobians and their derivatives (eq. 10-13).

Joint 1 turns about P relative to the rover's main axis, joint k relative to link k-1. With
``r_k = sum_{j >= k} l_j [cos, sin](phi + theta_1 + .. + theta_j)``, the vector from joint k to the
tip, the tip is ``p_WE = P + r_1`` (eq. 11) and the columns of ``phi`` and of joint k in its Jacobian
are ``perp(r_1)`` and ``perp(r_k)``, ``perp([x, y]) = [-y, x]`` (eq. 13 as corrected in docs/paper.md).

Every method is written with numpy operations, so it also runs on object arrays of ``AutoDiffXd``
(or ``Expression``); the float Jacobian has a scalar fast path (:meth:`PlanarArm.write_tip_jacobian`,
the controller's hot path) beside the plain numpy form, and a test holds the two equal.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from itertools import accumulate

import numpy as np

from roverarm_drake.model.layout import Layout


@dataclass(frozen=True)
class PlanarArm:
    """An n-link planar arm (n >= 1) of the given link lengths (m), mounted at P.

    Raises:
        ValueError: no link, or a length that is not a finite number > 0 (naming ``robot.link_lengths``).
    """

    link_lengths: tuple[float, ...]
    link_length_array: np.ndarray = field(init=False, repr=False, compare=False)

    #: Rows of the end-effector task: the tip's planar position.
    tip_dimension = 2

    def __post_init__(self) -> None:
        lengths = tuple(float(x) for x in self.link_lengths)
        object.__setattr__(self, "link_lengths", lengths)
        if len(lengths) < 1:
            raise ValueError("robot.link_lengths must hold at least one link length")
        array = np.array(lengths)
        if not np.all(np.isfinite(array)) or np.any(array <= 0):
            raise ValueError(f"robot.link_lengths must be finite numbers > 0, got {list(lengths)}")
        array.setflags(write=False)
        object.__setattr__(self, "link_length_array", array)

    def __hash__(self) -> int:
        return hash(self.link_lengths)

    @property
    def num_joints(self) -> int:
        """n, the number of links (and joints)."""
        return len(self.link_lengths)

    @property
    def reach(self) -> float:
        """Sum of the link lengths: the arm's largest reach from P (m)."""
        return float(sum(self.link_lengths))

    def absolute_link_angles(self, q: np.ndarray, layout: Layout) -> np.ndarray:
        """Angle of each link in the world frame, ``phi + theta_1 + ... + theta_j`` (rad)."""
        q = np.asarray(q)
        return q[layout.heading] + np.cumsum(q[layout.arm])

    def link_vectors(self, q: np.ndarray, layout: Layout) -> np.ndarray:
        """Each link as a world vector, ``l_j [cos, sin](phi + theta_1 + .. + theta_j)``, shape (2, n), m.

        The one forward-kinematics formula that the positions and the numpy Jacobian build on.
        """
        angles = self.absolute_link_angles(q, layout)
        return self.link_length_array * np.array([np.cos(angles), np.sin(angles)])

    def points(self, q: np.ndarray, layout: Layout) -> np.ndarray:
        """World positions of P, of each joint after the first, and of the tip, shape (n + 1, 2), m."""
        q = np.asarray(q)
        mount = q[[layout.x, layout.y]]
        joints = mount[:, np.newaxis] + np.cumsum(self.link_vectors(q, layout), axis=1)
        return np.column_stack([mount, joints]).T

    def tip_position_and_jacobian(self, q: np.ndarray, layout: Layout) -> tuple[np.ndarray, np.ndarray]:
        """Tip ``p_WE`` (eq. 11, m) and ``J_m = d p_WE / dq`` (shape (2, size of q)), from one evaluation of
        the links' sines and cosines; float arrays take the scalar fast path (:meth:`write_tip_jacobian`)."""
        q = np.asarray(q)
        if q.dtype == np.float64:
            jacobian = np.empty((2, layout.num_configurations))
            return np.array(self.write_tip_jacobian(q, layout, jacobian)), jacobian
        return self.tip_position_and_jacobian_numpy(q, layout)

    def tip_position_and_jacobian_numpy(self, q: np.ndarray, layout: Layout) -> tuple[np.ndarray, np.ndarray]:
        """The plain numpy form of :meth:`tip_position_and_jacobian`, for any scalar type."""
        q = np.asarray(q)
        to_tip = np.cumsum(self.link_vectors(q, layout)[:, ::-1], axis=1)[:, ::-1]
        position = q[[layout.x, layout.y]] + to_tip[:, 0]
        jacobian = np.zeros((2, layout.num_configurations), dtype=to_tip.dtype)
        jacobian[0, layout.x] = 1.0
        jacobian[1, layout.y] = 1.0
        jacobian[0, layout.heading] = -to_tip[1, 0]
        jacobian[1, layout.heading] = to_tip[0, 0]
        jacobian[0, layout.arm] = -to_tip[1]
        jacobian[1, layout.arm] = to_tip[0]
        return position, jacobian

    def write_tip_jacobian(self, q: np.ndarray, layout: Layout, jacobian: np.ndarray) -> tuple[float, float]:
        """Float fast path of :meth:`tip_position_and_jacobian`: writes ``J_m`` into ``jacobian`` (a
        (2, size of q) float array or view) and returns ``p_WE`` as ``(x_e, y_e)``.

        Scalar ``math`` in a Python loop and one flat assignment: for the arm sizes of interest this
        is several times faster than a dozen numpy calls on tiny arrays (the controller's hot path).

        Raises:
            ValueError: ``jacobian`` is not (2, size of q) (a flat write would fill it wrongly, silently).
        """
        size = layout.num_configurations
        if jacobian.shape != (2, size):
            raise ValueError(f"jacobian must have shape (2, {size}), got {jacobian.shape}")
        values = q.tolist()
        angle = values[layout.heading]
        x_steps, y_steps = [], []
        for theta, length in zip(values[layout.arm], self.link_lengths, strict=True):
            angle += theta
            x_steps.append(length * math.cos(angle))
            y_steps.append(length * math.sin(angle))
        to_tip_x = list(accumulate(reversed(x_steps)))[::-1]
        to_tip_y = list(accumulate(reversed(y_steps)))[::-1]
        # Columns x, y, phi, the other base coordinates (none here), then the joints: one flat write.
        others = [0.0] * (layout.num_base - 3)
        jacobian.flat[:] = [
            *(1.0, 0.0, -to_tip_y[0], *others, *[-y for y in to_tip_y]),
            *(0.0, 1.0, to_tip_x[0], *others, *to_tip_x),
        ]
        return values[layout.x] + to_tip_x[0], values[layout.y] + to_tip_y[0]

    def tip_orientation(self, q: np.ndarray, layout: Layout) -> None:
        """None: a planar tip's task is its position only."""
        return None

    def tip_in_vehicle_frame(self, q: np.ndarray, layout: Layout) -> np.ndarray:
        """Tip ``[x_hat_e, y_hat_e]`` in the vehicle frame V at P (eq. 10), m.

        ``x_hat_e`` is the determinant of the paper's square Jacobian (docs/paper.md item 6):
        the configuration is singular when the tip lies on V's lateral axis.
        """
        q = np.asarray(q)
        in_vehicle_frame = np.zeros(layout.num_configurations, dtype=q.dtype)
        in_vehicle_frame[layout.arm] = q[layout.arm]
        return self.link_vectors(in_vehicle_frame, layout).sum(axis=1)

    def joint_jacobian(self, q: np.ndarray, layout: Layout) -> np.ndarray:
        """``J_a = d p_WE / d theta``: the joint columns of the tip's Jacobian, shape (2, n), m/rad.

        Column k is the tip velocity per unit rate of joint k alone, ``perp(r_k)``.
        """
        return self.tip_position_and_jacobian(q, layout)[1][:, layout.arm]

    def joint_jacobian_derivatives(self, q: np.ndarray, layout: Layout) -> np.ndarray:
        """``dJ_a / dq_i`` for every coordinate of ``q``, shape (size of q, 2, n), m/rad^2.

        The analytic second derivatives of the planar tip position: ``dJ_a[:, k] / d theta_m =
        -r_max(k, m)``; phi turns every link, ``dJ_a[:, k] / d phi = -r_k``; ``x_P`` and ``y_P`` do
        not enter ``J_a`` (zero slices).
        """
        jacobian = self.joint_jacobian(q, layout)
        n = self.num_joints
        to_tip = np.array([jacobian[1], -jacobian[0]])  # r_k as columns, shape (2, n)
        later = np.maximum.outer(np.arange(n), np.arange(n))  # [m, k] -> max(k, m)
        derivatives = np.zeros((layout.num_configurations, 2, n), dtype=to_tip.dtype)
        derivatives[layout.heading] = -to_tip
        derivatives[layout.arm] = np.transpose(-to_tip[:, later], (1, 0, 2))
        return derivatives
