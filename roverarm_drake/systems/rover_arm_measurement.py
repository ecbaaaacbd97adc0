"""RoverArmMeasurement: the divergence check and the plain form of the tip and axle speeds, from a
MultibodyPlant's state; axle_speeds, shared with their C++ form; StateLayout: where the measured
quantities sit in the state, for Drake-native selection."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from pydrake.common.value import Value
from pydrake.math import RigidTransform, RollPitchYaw_
from pydrake.systems.framework import BasicVector, Context, EventStatus, LeafSystem

from roverarm_drake.model.robot import RoverArm


class RoverDivergedError(RuntimeError):
    """The multibody simulation left the physical range: non-finite state, or the rover tipped over."""


@dataclass(frozen=True)
class StateLayout:
    """Where the measured quantities sit in the plant and its state ``[q, v]``.

    Attributes:
        floating_position_start: first of ``[roll, pitch, yaw, x, y, z]`` of the
            chassis's floating joint (child frame P) in ``q``.
        floating_velocity_start: first of ``[w_WP, v_WP]`` (world frame) in ``v``.
        arm_position_starts: ``theta_k``'s index in ``q``, joint 1 first.
        num_positions: size of ``q``.
        end_effector_body: index (in the body-poses list) of the last arm link.
        p_LE: the arm tip in that link's frame (m).
        wheel_velocity_starts: the measured wheels' spin rates' indices in ``v``, left
            first (empty: no ``wheel_speeds`` output).
    """

    floating_position_start: int
    floating_velocity_start: int
    arm_position_starts: tuple[int, ...]
    num_positions: int
    end_effector_body: int
    p_LE: tuple[float, float, float]
    wheel_velocity_starts: tuple[int, ...] = ()

    @property
    def configuration_indices(self) -> tuple[int, ...]:
        """Where ``q = [x_f, y_f, phi, theta_1..n]`` sits in ``[q, v]``: P's ``x, y``, the yaw, the arm angles."""
        start = self.floating_position_start
        return (start + 3, start + 4, start + 2, *self.arm_position_starts)

    @property
    def tilt_indices(self) -> tuple[int, ...]:
        """Where the chassis's ``[roll, pitch]`` sits in ``[q, v]``."""
        return (self.floating_position_start, self.floating_position_start + 1)

    @property
    def wheel_speed_indices(self) -> tuple[int, ...]:
        """Where the measured wheels' spin rates sit in ``[q, v]``, left first."""
        return tuple(self.num_positions + start for start in self.wheel_velocity_starts)

    def selection_matrix(self, indices: tuple[int, ...]) -> np.ndarray:
        """The 0/1 matrix ``S`` with ``S @ x == x[indices]`` for a state ``x = [q, v]`` (for a MatrixGain)."""
        matrix = np.zeros((len(indices), 2 * self.num_positions))
        matrix[np.arange(len(indices)), list(indices)] = 1.0
        return matrix


class RoverArmMeasurement(LeafSystem):
    """Arm tip and axle speeds of the physical rover from its state, and the divergence check.

    The tip comes from the last link's pose (so it includes roll and pitch); the speeds of
    R, the midpoint of the axle that cannot slip sideways (the car's rear axle, a
    differential drive's wheel axle), ``geometry.rover_length`` behind P, from P's
    velocity and the chassis's angular velocity, ``v_WR = v_WP + w_WC x p_PR``, along the
    chassis's lateral and forward axes (the ports keep the car's name ``rear_axle_*``).
    This output is the plain form: the plant block computes the same four numbers in C++
    (a ``SymbolicVectorSystem`` of the state, tested equal), and reads the outputs that are
    entries of the state (configuration, tilt, wheel speeds) off by Drake-native selections
    (:meth:`StateLayout.selection_matrix`).

    Every ``check_period`` (the servo loop's sample period, so before every sample the
    controller acts on), a state that is no longer finite, or a chassis that rolls or
    pitches beyond ``tip_over_angle``, raises :class:`RoverDivergedError`: the simulation
    stops there with a clear reason, and the logs up to then are kept.

    Input ports:
        multibody_state: the plant's ``[q, v]``.
        body_poses: the plant's body poses in the world (abstract, list of RigidTransform).

    Output ports:
        tip_and_axle_speeds: ``[x_e, y_e, lateral, forward]``, size 4: the tip ``p_WE`` (m), the
            sideways speed of R, positive to the left, and its speed along the chassis axis (m/s).
    """

    def __init__(self, geometry: RoverArm, layout: StateLayout, tip_over_angle: float, check_period: float) -> None:
        super().__init__()
        self._geometry = geometry
        self._layout = layout
        self._tip_over_angle = float(tip_over_angle)
        self._rover_length = geometry.rover_length
        self._state_port = self.DeclareVectorInputPort("multibody_state", 2 * layout.num_positions)
        self._poses_port = self.DeclareAbstractInputPort("body_poses", Value[list[RigidTransform]]([]))
        self.DeclareVectorOutputPort(
            "tip_and_axle_speeds",
            4,
            self._calc_tip_and_axle_speeds,
            prerequisites_of_calc={self._state_port.ticket(), self._poses_port.ticket()},
        )
        self.DeclarePeriodicPublishEvent(float(check_period), 0.0, self._check_state)

    def _floating(self, context: Context) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``([roll, pitch, yaw], p_WP, [w_WC, v_WP])`` of the chassis."""
        x = self._state_port.Eval(context)
        start = self._layout.floating_position_start
        velocity_start = self._layout.num_positions + self._layout.floating_velocity_start
        return x[start : start + 3], x[start + 3 : start + 6], x[velocity_start : velocity_start + 6]

    def check_state(self, context: Context) -> None:
        """Raise :class:`RoverDivergedError` for a state that is not finite or a chassis past ``tip_over_angle``."""
        # Plain Python on a list, no numpy ufunc: this runs at every sample, between plant steps that
        # leave the interpreter's caches cold, where each numpy call costs several microseconds.
        x = self._state_port.Eval(context).tolist()
        if not math.isfinite(sum(map(abs, x))):  # a NaN or an infinity (or an overflow) anywhere
            raise RoverDivergedError(f"the multibody state is no longer finite at t = {context.get_time():.4f} s")
        start = self._layout.floating_position_start
        roll, pitch = abs(x[start]), abs(x[start + 1])
        if max(roll, pitch) > self._tip_over_angle:
            axis, tilt = ("roll", roll) if roll >= pitch else ("pitch", pitch)
            raise RoverDivergedError(
                f"the rover tipped over at t = {context.get_time():.4f} s: chassis {axis} "
                f"{math.degrees(tilt):.6g} deg exceeds multibody.tip_over_angle "
                f"({math.degrees(self._tip_over_angle):.6g} deg)"
            )

    def _check_state(self, context: Context) -> EventStatus:
        self.check_state(context)
        return EventStatus.Succeeded()

    def _calc_tip_and_axle_speeds(self, context: Context, output: BasicVector) -> None:
        """``[x_e, y_e, lateral, forward]``: the tip ``p_WE`` (m) and R's speeds along the chassis axes (m/s)."""
        X_WL = self._poses_port.Eval(context)[self._layout.end_effector_body]
        x_e, y_e = (X_WL @ np.asarray(self._layout.p_LE))[:2]
        rpy, _, velocity = self._floating(context)
        lateral, forward = axle_speeds(rpy, velocity[:3], velocity[3:], self._rover_length)
        output.SetFromVector([x_e, y_e, float(lateral), float(forward)])


def axle_speeds(
    rpy: Sequence, angular_velocity: Sequence, velocity: Sequence, rover_length: float, scalar: type = float
) -> tuple:
    """``(lateral, forward)``: the speeds of R, ``rover_length`` behind P, along the chassis's ``y`` and ``x`` axes.

    ``v_WR = v_WP + w_WC x p_PR`` with ``p_PR = -l Cx``: along ``Cx`` the cross term vanishes, and along
    ``Cy`` it is ``-l (w_WC . Cz)``. ``scalar`` is ``float`` or ``pydrake.symbolic.Expression`` (the
    entries' type): the plain measurement and its C++ form (a ``SymbolicVectorSystem``) share these lines.

    Args:
        rpy: the chassis's roll, pitch and yaw (rad).
        angular_velocity: ``w_WC``, its angular velocity in the world frame (rad/s).
        velocity: ``v_WP``, P's velocity in the world frame (m/s).
        rover_length: ``l`` (m).
        scalar: the entries' type.
    """
    R_WC = RollPitchYaw_[scalar](np.asarray(rpy)).ToRotationMatrix().matrix()
    # Sums of products, not numpy's matmul: the same lines for floats and for an object array.
    along = [sum(R_WC[k, axis] * v for k, v in enumerate(velocity)) for axis in (0, 1)]
    spin = sum(R_WC[k, 2] * w for k, w in enumerate(angular_velocity))
    return along[1] - rover_length * spin, along[0]
