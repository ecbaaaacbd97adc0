"""RoverArmMeasurement: the kinematic plant's outputs, measured from a MultibodyPlant's state."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pydrake.common.value import Value
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.systems.framework import BasicVector, Context, LeafSystem, ValueProducer

from roverarm_drake.kinematics import RoverArmGeometry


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


class RoverArmMeasurement(LeafSystem):
    """Configuration, arm tip, axle slip and wheel speeds of the physical rover, from its state.

    ``configuration`` is ``[x_f, y_f, phi, theta_1..n]`` read off the state: the
    floating joint's child frame is P, so its translation is P and its yaw the
    heading; the arm angles are the arm joints'. The tip comes from the last
    link's pose (so it includes roll and pitch); the speeds of R, the midpoint of
    the axle that cannot slip sideways (the car's rear axle, a differential drive's
    wheel axle), ``geometry.rover_length`` behind P, from P's velocity and the
    chassis's angular velocity, ``v_WR = v_WP + w_WC x p_PR``, along the chassis's
    lateral and forward axes (the ports keep the car's name ``rear_axle_*``).

    A state that is no longer finite, or a chassis that rolls or pitches beyond
    ``tip_over_angle``, raises :class:`RoverDivergedError` from ``configuration``
    (evaluated at every controller sample and log sample): the simulation stops there with
    a clear reason, and the logs up to then are kept.

    Input ports:
        multibody_state: the plant's ``[q, v]``.
        body_poses: the plant's body poses in the world (abstract, list of RigidTransform).

    Output ports:
        configuration: ``q = [x_f, y_f, phi, theta_1..n]`` (m, rad), size n + 3.
        end_effector_position: ``p_WE = [x_e, y_e]`` (m), size 2.
        rear_axle_lateral_speed: sideways speed of R, positive to the left (m/s), size 1.
        rear_axle_forward_speed: R's speed along the chassis axis (m/s), size 1.
        chassis_tilt: chassis ``[roll, pitch]`` (rad), size 2.
        wheel_speeds: when the layout names measured wheels: their spin rates relative
            to the chassis, left first (rad/s), size 2.
    """

    def __init__(self, geometry: RoverArmGeometry, layout: StateLayout, tip_over_angle: float) -> None:
        super().__init__()
        self._geometry = geometry
        self._layout = layout
        self._tip_over_angle = float(tip_over_angle)
        self._rover_length = geometry.rover_length
        self._arm_slots = np.array(layout.arm_position_starts)
        self._state_port = self.DeclareVectorInputPort("multibody_state", 2 * layout.num_positions)
        self._poses_port = self.DeclareAbstractInputPort("body_poses", Value[list[RigidTransform]]([]))
        state = {self._state_port.ticket()}
        self.DeclareVectorOutputPort(
            "configuration", geometry.num_configurations, self._calc_configuration, prerequisites_of_calc=state
        )
        self.DeclareVectorOutputPort(
            "end_effector_position",
            2,
            self._calc_end_effector_position,
            prerequisites_of_calc={self._poses_port.ticket()},
        )
        # Both speeds come from one rotation of the chassis velocity: cached once per state.
        self._rear_axle_cache = self.DeclareCacheEntry(
            "rear-axle velocity in the chassis axes",
            ValueProducer(allocate=Value[object]().Clone, calc=self._calc_rear_axle_velocity),
            prerequisites_of_calc=state,
        )
        rear_axle = {self._rear_axle_cache.ticket()}
        self.DeclareVectorOutputPort(
            "rear_axle_lateral_speed",
            1,
            lambda context, out: out.SetAtIndex(0, self._rear_axle_cache.Eval(context)[1]),
            prerequisites_of_calc=rear_axle,
        )
        self.DeclareVectorOutputPort(
            "rear_axle_forward_speed",
            1,
            lambda context, out: out.SetAtIndex(0, self._rear_axle_cache.Eval(context)[0]),
            prerequisites_of_calc=rear_axle,
        )
        self.DeclareVectorOutputPort(
            "chassis_tilt", 2, lambda context, out: out.SetFromVector(self._floating(context)[0][:2]), state
        )
        if layout.wheel_velocity_starts:
            wheels = np.array(layout.wheel_velocity_starts) + layout.num_positions
            self.DeclareVectorOutputPort(
                "wheel_speeds",
                len(wheels),
                lambda context, out: out.SetFromVector(self._state_port.Eval(context)[wheels]),
                state,
            )

    def _floating(self, context: Context) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``([roll, pitch, yaw], p_WP, [w_WC, v_WP])`` of the chassis."""
        x = self._state_port.Eval(context)
        start = self._layout.floating_position_start
        velocity_start = self._layout.num_positions + self._layout.floating_velocity_start
        return x[start : start + 3], x[start + 3 : start + 6], x[velocity_start : velocity_start + 6]

    def _calc_configuration(self, context: Context, output: BasicVector) -> None:
        # Scalars and one array: this runs at every controller and log sample.
        x = self._state_port.Eval(context)
        if not np.isfinite(x).all():
            raise RoverDivergedError(f"the multibody state is no longer finite at t = {context.get_time():.4f} s")
        start = self._layout.floating_position_start
        roll, pitch, yaw, x_f, y_f = x[start : start + 5].tolist()
        if max(abs(roll), abs(pitch)) > self._tip_over_angle:
            axis, tilt = ("roll", abs(roll)) if abs(roll) >= abs(pitch) else ("pitch", abs(pitch))
            raise RoverDivergedError(
                f"the rover tipped over at t = {context.get_time():.4f} s: chassis {axis} "
                f"{math.degrees(tilt):.6g} deg exceeds multibody.tip_over_angle "
                f"({math.degrees(self._tip_over_angle):.6g} deg)"
            )
        output.SetFromVector([x_f, y_f, yaw, *x[self._arm_slots].tolist()])

    def _calc_end_effector_position(self, context: Context, output: BasicVector) -> None:
        X_WL = self._poses_port.Eval(context)[self._layout.end_effector_body]
        output.SetFromVector((X_WL @ np.asarray(self._layout.p_LE))[:2])

    def _calc_rear_axle_velocity(self, context: Context, value) -> None:
        """``[forward, lateral]`` speed of R along the chassis axes (m/s)."""
        rpy, _, velocity = self._floating(context)
        R_WC = RollPitchYaw(rpy).ToRotationMatrix().matrix()
        w_WC, v_WP = velocity[:3], velocity[3:]
        # v_WR = v_WP + w_WC x p_PR with p_PR = -l Cx: along Cx the cross term vanishes, and
        # along Cy it is -l (w_WC . Cz) (no numpy.cross: it costs more than all the rest here).
        forward = float(R_WC[:, 0] @ v_WP)
        lateral = float(R_WC[:, 1] @ v_WP) - self._rover_length * float(w_WC @ R_WC[:, 2])
        value.set_value(np.array([forward, lateral]))
