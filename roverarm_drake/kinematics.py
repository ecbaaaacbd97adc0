"""Kinematics of a car-like rover carrying an n-link planar arm.

One module serves the controller, the plants, the tests and the plots.

Configuration ``q = [x_f, y_f, phi, theta_1, ..., theta_n]`` (m, m, rad, rad...):
``(x_f, y_f)`` is the front-axle midpoint P in the world frame W, ``phi`` the
rover heading, ``theta_k`` the arm joint angles (joint 1 at P, relative to the
rover's main axis; joint k relative to link k-1). The rover length ``l`` runs
from the rear-axle midpoint R to P.

Every function that takes ``q`` is written with numpy operations only, so it
also runs on object arrays of ``AutoDiffXd`` (or ``Expression``); the tests
check each analytic Jacobian against autodiff of the position functions.
The controls conversion (eq. 8 and its inverse) works on floats.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from itertools import accumulate

import numpy as np

#: Index of x_f, y_f and phi in the configuration vector.
X_F, Y_F, PHI = 0, 1, 2
#: Number of rover coordinates before the arm joints.
NUM_ROVER_COORDINATES = 3


@dataclass(frozen=True)
class RoverArmGeometry:
    """Lengths of the rover and of its arm (m).

    Attributes:
        rover_length: ``l``, from the rear-axle midpoint R to the front-axle
            midpoint P, where the arm is mounted; in general the lever ``c`` of the
            no-slip row ``[sin phi, -cos phi, c, 0..]``: from the midpoint R of the axle
            that cannot slip sideways to P (a differential drive's axle offset, may be 0).
        link_lengths: ``l_1 .. l_n`` of the planar arm, n >= 1.
        drive: the drive model (:mod:`roverarm_drake.drives`), or None for the car-like
            rover of ``rover_length``; its lever must equal ``rover_length``.
    """

    rover_length: float
    link_lengths: tuple[float, ...]
    drive: object | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "link_lengths", tuple(float(x) for x in self.link_lengths))
        object.__setattr__(self, "rover_length", float(self.rover_length))
        turns_in_place = self.drive is not None and not getattr(self.drive, "steers", True)
        if (
            not np.isfinite(self.rover_length)
            or self.rover_length < 0
            or (self.rover_length == 0 and not turns_in_place)
        ):
            raise ValueError(f"robot.rover_length must be a finite number > 0, got {self.rover_length}")
        if self.drive is not None and float(self.drive.lever) != self.rover_length:
            raise ValueError(
                f"robot.drive: its lever {self.drive.lever} m differs from rover_length {self.rover_length}"
            )
        if len(self.link_lengths) < 1:
            raise ValueError("robot.link_lengths must hold at least one link length")
        lengths = np.asarray(self.link_lengths)
        if not np.all(np.isfinite(lengths)) or np.any(lengths <= 0):
            raise ValueError(f"robot.link_lengths must be finite numbers > 0, got {list(self.link_lengths)}")

    @property
    def num_links(self) -> int:
        """n, the number of arm links (and joints)."""
        return len(self.link_lengths)

    @property
    def num_configurations(self) -> int:
        """n + 3, the size of ``q``."""
        return self.num_links + NUM_ROVER_COORDINATES

    @cached_property
    def link_length_array(self) -> np.ndarray:
        """``[l_1 .. l_n]`` as an array (m), built once."""
        return np.array(self.link_lengths)

    @property
    def reach(self) -> float:
        """Sum of the link lengths: the arm's largest reach from P (m)."""
        return float(sum(self.link_lengths))


def absolute_link_angles(q: np.ndarray) -> np.ndarray:
    """Angle of each link in the world frame, ``phi + theta_1 + ... + theta_j`` (rad)."""
    q = np.asarray(q)
    return q[PHI] + np.cumsum(q[NUM_ROVER_COORDINATES:])


def _reverse_cumsum(x: np.ndarray) -> np.ndarray:
    """``out[k] = sum(x[k:])``: the contribution of links k..n to joint k."""
    return np.cumsum(x[::-1])[::-1]


def link_vectors(q: np.ndarray, geometry: RoverArmGeometry) -> np.ndarray:
    """Each link as a world vector, ``l_j [cos, sin](phi + theta_1 + .. + theta_j)``, shape (2, n), m.

    The one forward-kinematics formula that the positions and the numpy Jacobian build on.
    """
    angles = absolute_link_angles(q)
    return geometry.link_length_array * np.array([np.cos(angles), np.sin(angles)])


def arm_points(q: np.ndarray, geometry: RoverArmGeometry) -> np.ndarray:
    """World positions of P, of each joint after the first, and of the tip, shape (n + 1, 2), m."""
    q = np.asarray(q)
    joints = q[:2, np.newaxis] + np.cumsum(link_vectors(q, geometry), axis=1)
    return np.column_stack([q[:2], joints]).T


def end_effector_position_and_jacobian(q: np.ndarray, geometry: RoverArmGeometry) -> tuple[np.ndarray, np.ndarray]:
    """Arm tip ``p_WE`` (eq. 11, m) and ``J_m = d p_WE / dq`` (eq. 13 as corrected in docs/paper.md item 3,
    shape (2, n + 3)), from one evaluation of the links' sines and cosines.

    With ``r_k = sum_{j >= k} l_j [cos, sin](phi + theta_1 + .. + theta_j)``, the vector from
    joint k to the tip, ``p_WE = P + r_1`` and the columns of ``phi`` and of joint k are
    ``perp(r_1)`` and ``perp(r_k)``, ``perp([x, y]) = [-y, x]``.

    Float arrays take a scalar fast path (:func:`write_end_effector_jacobian`, the
    controller's hot path); object arrays (AutoDiffXd, Expression) the numpy form
    below. The tests hold the two equal.
    """
    q = np.asarray(q)
    if q.dtype == np.float64:
        jacobian = np.empty((2, geometry.num_configurations))
        return np.array(write_end_effector_jacobian(q, geometry, jacobian)), jacobian
    to_tip = np.cumsum(link_vectors(q, geometry)[:, ::-1], axis=1)[:, ::-1]
    position = q[:2] + to_tip[:, 0]
    jacobian = np.zeros((2, geometry.num_configurations), dtype=to_tip.dtype)
    jacobian[0, X_F] = 1.0
    jacobian[1, Y_F] = 1.0
    jacobian[0, PHI:] = -np.concatenate([to_tip[1, :1], to_tip[1]])
    jacobian[1, PHI:] = np.concatenate([to_tip[0, :1], to_tip[0]])
    return position, jacobian


def write_end_effector_jacobian(q: np.ndarray, geometry: RoverArmGeometry, jacobian: np.ndarray) -> tuple[float, float]:
    """Float fast path of :func:`end_effector_position_and_jacobian`: writes ``J_m`` into ``jacobian``
    (a (2, n + 3) float array or view) and returns ``p_WE`` as ``(x_e, y_e)``.

    Scalar ``math`` in a Python loop and one flat assignment: for the arm sizes
    of interest this is several times faster than a dozen numpy calls on tiny
    arrays (the controller's hot path).

    Raises:
        ValueError: ``jacobian`` is not (2, n + 3) (a flat write would fill it wrongly, silently).
    """
    if jacobian.shape != (2, geometry.num_configurations):
        raise ValueError(f"jacobian must have shape (2, {geometry.num_configurations}), got {jacobian.shape}")
    values = q.tolist()
    angle = values[PHI]
    x_steps, y_steps = [], []
    for theta, length in zip(values[NUM_ROVER_COORDINATES:], geometry.link_lengths, strict=True):
        angle += theta
        x_steps.append(length * math.cos(angle))
        y_steps.append(length * math.sin(angle))
    to_tip_x = list(accumulate(reversed(x_steps)))[::-1]
    to_tip_y = list(accumulate(reversed(y_steps)))[::-1]
    # Columns x_f, y_f, phi, theta_1..n of both rows; .flat writes through any view.
    jacobian.flat[:] = [1.0, 0.0, -to_tip_y[0], *[-y for y in to_tip_y], 0.0, 1.0, to_tip_x[0], *to_tip_x]
    return values[X_F] + to_tip_x[0], values[Y_F] + to_tip_y[0]


def end_effector_position(q: np.ndarray, geometry: RoverArmGeometry) -> np.ndarray:
    """Arm tip ``p_WE = [x_e, y_e]`` in the world frame (eq. 11), m."""
    return end_effector_position_and_jacobian(q, geometry)[0]


def end_effector_in_vehicle_frame(q: np.ndarray, geometry: RoverArmGeometry) -> np.ndarray:
    """Arm tip ``[x_hat_e, y_hat_e]`` in the vehicle frame V at P (eq. 10), m.

    ``x_hat_e`` is the determinant of the paper's square Jacobian (docs/paper.md item 6):
    the configuration is singular when the tip lies on V's lateral axis.
    """
    q = np.asarray(q)
    in_vehicle_frame = np.concatenate([np.zeros(NUM_ROVER_COORDINATES, dtype=q.dtype), q[NUM_ROVER_COORDINATES:]])
    return link_vectors(in_vehicle_frame, geometry).sum(axis=1)


def rear_axle_position(q: np.ndarray, geometry: RoverArmGeometry) -> np.ndarray:
    """Rear-axle midpoint ``p_WR = [x_r, y_r]`` (eq. 3), m."""
    q = np.asarray(q)
    length = geometry.rover_length
    return np.array([q[X_F] - length * np.cos(q[PHI]), q[Y_F] - length * np.sin(q[PHI])])


def end_effector_jacobian(q: np.ndarray, geometry: RoverArmGeometry) -> np.ndarray:
    """``J_m = d p_WE / dq``, shape (2, n + 3) (eq. 13 as corrected in docs/paper.md item 3)."""
    return end_effector_position_and_jacobian(q, geometry)[1]


def arm_jacobian(q: np.ndarray, geometry: RoverArmGeometry) -> np.ndarray:
    """``J_a = d p_WE / d theta``: the arm-joint columns of :func:`end_effector_jacobian`, shape (2, n), m/rad.

    Column k is the tip velocity per unit rate of joint k alone,
    ``perp(r_k) = [-r_k,y, r_k,x]`` with ``r_k`` the vector from joint k to the tip.
    """
    return end_effector_jacobian(q, geometry)[:, NUM_ROVER_COORDINATES:]


def arm_jacobian_derivatives(q: np.ndarray, geometry: RoverArmGeometry) -> np.ndarray:
    """``dJ_a / dq_i`` for every coordinate of ``q``, shape (n + 3, 2, n), m/rad^2.

    The analytic second derivatives of the planar tip position: with ``r_k``
    the vector from joint k to the tip (world frame), ``dJ_a[:, k] / d theta_m
    = -r_max(k, m)``; phi turns every link, ``dJ_a[:, k] / d phi = -r_k``;
    ``x_f`` and ``y_f`` do not enter ``J_a`` (zero slices).
    """
    jacobian = arm_jacobian(q, geometry)
    n = geometry.num_links
    to_tip = np.array([jacobian[1], -jacobian[0]])  # r_k as columns, shape (2, n)
    later = np.maximum.outer(np.arange(n), np.arange(n))  # [m, k] -> max(k, m)
    derivatives = np.zeros((geometry.num_configurations, 2, n), dtype=to_tip.dtype)
    derivatives[PHI] = -to_tip
    derivatives[NUM_ROVER_COORDINATES:] = np.transpose(-to_tip[:, later], (1, 0, 2))
    return derivatives


def nonholonomic_row(q: np.ndarray, geometry: RoverArmGeometry, out: np.ndarray | None = None) -> np.ndarray:
    """The no-side-slip row ``[sin phi, -cos phi, l, 0 ... 0]`` (eq. 6), shape (n + 3,).

    Its product with ``qdot`` is zero for every motion the rover can make.
    With ``out`` (a zeroed row of a float array) it is written there.
    """
    q = np.asarray(q)
    if out is not None:
        out[X_F], out[Y_F], out[PHI] = math.sin(q[PHI]), -math.cos(q[PHI]), geometry.rover_length
        return out
    row = np.zeros(geometry.num_configurations, dtype=np.result_type(q.dtype, float))
    row[X_F] = np.sin(q[PHI])
    row[Y_F] = -np.cos(q[PHI])
    row[PHI] = geometry.rover_length
    return row


def configuration_rate_from_command(phi: float, command: np.ndarray, rover_length: float) -> np.ndarray:
    """``qdot`` from the command ``[v, gamma, thetadot_1..n]``: eq. 8 for the rover, the arm rates as they are.

    What the kinematic plant integrates (one array from scalars: it runs at every derivative).
    A float command takes the scalar ``math`` path; an object array (``AutoDiffXd``,
    ``Expression``) the same formula in numpy, with ``qdot`` of that type.
    """
    if command.dtype != np.float64:
        speed, steering_angle = command[0], command[1]
        heading = phi + steering_angle
        rover = [speed * np.cos(heading), speed * np.sin(heading), speed * np.sin(steering_angle) / rover_length]
        return np.array([*rover, *command[2:]], dtype=object)
    speed, steering_angle, *arm_rates = command.tolist()
    return np.array((*_rover_rates(phi, speed, steering_angle, rover_length), *arm_rates))


def rover_rates_from_controls(phi: float, speed: float, steering_angle: float, rover_length: float) -> np.ndarray:
    """Eq. 8: ``[xdot_f, ydot_f, phidot]`` from front-wheel speed ``v`` (m/s) and steering ``gamma`` (rad)."""
    return np.array(_rover_rates(phi, speed, steering_angle, rover_length))


def _rover_rates(phi: float, speed: float, steering_angle: float, rover_length: float) -> tuple[float, float, float]:
    heading = phi + steering_angle
    return (
        speed * math.cos(heading),
        speed * math.sin(heading),
        speed * math.sin(steering_angle) / rover_length,
    )


def controls_from_rover_rates(
    phi: float,
    rover_rates: np.ndarray,
    rover_length: float,
    previous_steering_angle: float = 0.0,
    speed_deadband: float = 1e-9,
) -> tuple[float, float]:
    """Front-wheel speed ``v`` and steering ``gamma`` for rover rates (eq. 9, generalised).

    The rates the rover can make, for heading ``phi``, are ``s a + w n_`` for P
    (``a`` the main axis, ``n_`` the lateral axis) with ``phidot = w / l``.
    The solved rates need not lie exactly in that set, so ``w`` is the
    nearest feasible one in the metric ``(xdot_f, ydot_f, l phidot)``: the
    mean of P's lateral speed and ``l phidot``. Then ``v cos gamma = s`` and
    ``v sin gamma = w`` with ``gamma`` in (-pi/2, pi/2]:
    ``v < 0`` drives backwards. Below ``speed_deadband`` (m/s) the rover is at
    rest, ``v = 0`` and ``gamma`` keeps ``previous_steering_angle``.

    Args:
        phi: heading (rad).
        rover_rates: ``[xdot_f, ydot_f, phidot]``; only the first three entries are read, so a
            whole ``qdot`` may be passed.
        rover_length: ``l`` (m).
        previous_steering_angle: ``gamma`` to keep at rest (rad).
        speed_deadband: speed below which the rover is at rest (m/s).

    Returns:
        ``(v, gamma)`` in m/s and rad.
    """
    if np.asarray(rover_rates).dtype == object:
        return _controls_any_scalar(phi, rover_rates, rover_length, previous_steering_angle, speed_deadband)
    xdot, ydot, phidot = float(rover_rates[0]), float(rover_rates[1]), float(rover_rates[2])
    cos_phi, sin_phi = math.cos(phi), math.sin(phi)
    forward = xdot * cos_phi + ydot * sin_phi
    lateral = 0.5 * ((-xdot * sin_phi + ydot * cos_phi) + rover_length * phidot)
    magnitude = math.hypot(forward, lateral)
    if magnitude < speed_deadband:
        return 0.0, float(previous_steering_angle)
    if abs(forward) <= 1e-12 * magnitude:
        # Front wheels across the main axis: only gamma = +pi/2 is in the range, v carries the sign.
        return lateral, float(np.pi / 2)
    return math.copysign(magnitude, forward), math.atan(lateral / forward)


def _controls_any_scalar(phi, rover_rates, rover_length, previous_steering_angle, speed_deadband):
    """:func:`controls_from_rover_rates` for ``AutoDiffXd`` entries: the same formula and branches
    (decided on the values), with numpy functions that carry the derivatives."""
    xdot, ydot, phidot = rover_rates[0], rover_rates[1], rover_rates[2]
    forward = xdot * np.cos(phi) + ydot * np.sin(phi)
    lateral = 0.5 * ((-xdot * np.sin(phi) + ydot * np.cos(phi)) + rover_length * phidot)
    magnitude = np.sqrt(forward * forward + lateral * lateral)
    if magnitude < speed_deadband:
        return 0.0 * magnitude, previous_steering_angle
    if abs(forward) <= 1e-12 * magnitude:
        return lateral, 0.0 * magnitude + np.pi / 2
    return (magnitude if forward > 0 else -magnitude), np.arctan(lateral / forward)


def rear_axle_lateral_speed(phi: float, rover_rates: np.ndarray, rover_length: float) -> float:
    """Sideways speed of the rear-axle midpoint R, positive to the rover's left (m/s).

    It is minus the non-holonomic residual ``xdot_f sin phi - ydot_f cos phi + l phidot``:
    zero when the rear wheels do not slip.
    """
    xdot, ydot, phidot = rover_rates[0], rover_rates[1], rover_rates[2]
    return -(xdot * np.sin(phi) - ydot * np.cos(phi) + rover_length * phidot)


def ackermann_front_wheels(
    speed: float, steering_angle: float, rover_length: float, track_width: float
) -> tuple[np.ndarray, np.ndarray]:
    """Steering angles and ground speeds of the left and right front wheels (Ackermann).

    Eq. 8 gives P the velocity ``v (cos gamma, sin gamma)`` in the vehicle frame and
    the rover the rate ``phidot = v sin(gamma) / l``; a front wheel at ``(0, s)``
    (``s = +w/2`` left, ``-w/2`` right) then moves with
    ``(v / l) (l cos gamma - s sin gamma, l sin gamma)``. Each wheel points along
    its own velocity, so neither tyre slips sideways and the rear axle turns
    about the same point (its speed sign flips when it would point backwards).

    Args:
        speed: ``v``, P's speed (m/s).
        steering_angle: ``gamma`` (rad), in (-pi/2, pi/2].
        rover_length: ``l`` (m).
        track_width: lateral distance between the front wheel centres (m).

    Returns:
        ``(angles, speeds)``: ``[left, right]`` steering angles (rad) and ground
        speeds (m/s) of the wheel centres.
    """
    angles, speeds = [], []
    cos_gamma, sin_gamma = math.cos(steering_angle), math.sin(steering_angle)
    lateral = rover_length * sin_gamma
    for offset in (0.5 * track_width, -0.5 * track_width):
        forward = rover_length * cos_gamma - offset * sin_gamma
        direction = -1.0 if forward < 0 else 1.0
        angles.append(math.atan2(lateral * direction, abs(forward)))
        speeds.append(direction * math.hypot(forward, lateral) * speed / rover_length)
    return np.array(angles), np.array(speeds)
