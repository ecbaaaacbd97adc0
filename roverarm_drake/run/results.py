"""What a run writes: the trajectory table, the summary metrics and verdict, and the files.

``trajectory.csv`` columns, in order (SI units: m, rad, s):
``t``; ``x_f, y_f, phi`` (front-axle midpoint P and heading); ``theta_1..theta_n`` (an arm of a model
file: its joints' names); ``x_e, y_e`` (the plant's end-effector position; ``x_e, y_e, z_e`` for an arm of
a model file with ``tip_task: position``; with ``tip_task: pose`` also ``rx_e, ry_e, rz_e``, the tip frame's
world orientation as a rotation vector, then ``qw_e, qx_e, qy_e, qz_e``, the same as a unit quaternion
with ``qw_e >= 0``; with ``tip_task: position_and_axis`` ``x_e, y_e, z_e, swing_x_e, swing_y_e``, the approach
axis's swing from the world's down, then ``axis_x_e, axis_y_e, axis_z_e``, its unit world direction) and the same
names with ``_desired``;
``v, gamma`` (front-wheel speed and steering angle) for the car-like rover, or
``v, omega, omega_left, omega_right`` (forward speed of the axle midpoint R, yaw rate, and
the left and right wheel speeds in rad/s) for a differential drive; ``rear_axle_lateral_speed``
(sideways speed of the axle that cannot slip);
then one column per extra task, named after the task (see :func:`task_column_names`,
e.g. ``RoverHeading``, ``ElbowAngle_2``), in the task vector's order, followed by the
same names with ``_desired``; with obstacles, ``distance_<name>`` per obstacle (the smallest signed
distance to the robot, m).

The end-effector error of the summary is always the distance of the plant's
``end_effector_position`` output from the target: eq. 11 on the kinematic plant,
the arm tip's pose (so with the chassis's roll and pitch) on the multibody plant.
``planar_end_effector_error`` is eq. 11 on the measured configuration, the
quantity the controller regulates; the two differ only on the multibody plant.
"""

from __future__ import annotations

import csv
import dataclasses
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from pydrake.math import RotationMatrix

from roverarm_drake.control.motion import PhaseMotion
from roverarm_drake.model.arm import TipTask, tip_task_of
from roverarm_drake.model.robot import RoverArm
from roverarm_drake.model.rotations import rotation_matrix, swing_direction
from roverarm_drake.model.tasks import task_column_names
from roverarm_drake.run.obstacle_results import COLLISION, collision, obstacle_distance_columns, obstacle_metrics
from roverarm_drake.run.output_set import replace_atomically
from roverarm_drake.scenario.schema import END_EFFECTOR_TASK, LimitsConfig, Scenario, SuccessConfig

if TYPE_CHECKING:
    from roverarm_drake.run.simulation import SimulationResult


#: Figure file names of a run, by figure (drawn by :mod:`roverarm_drake.run.plotting`).
FIGURE_FILES = {
    "3a": "fig3a_end_effector_path.png",
    "3b": "fig3b_extra_tasks.png",
    "3c": "fig3c_rover_path.png",
    "3d": "fig3d_joint_angles.png",
    "controls": "rover_controls.png",
}
#: The files of a run's output set besides its figures (``diagram.svg`` with Graphviz only).
RUN_FILES = ("trajectory.csv", "diagnostics.csv", "summary.json", "diagram.dot", "diagram.svg")


def joint_column_names(robot: RoverArm) -> list[str]:
    """The names of the arm's joints in ``trajectory.csv``: ``theta_1..theta_n``, or an arm of a model file's
    joint names."""
    names = getattr(robot.arm, "joint_names", None)
    return list(names) if names else [f"theta_{k}" for k in range(1, robot.num_links + 1)]


#: The columns of a pose task's orientation as a unit quaternion, after its rotation vector's.
QUATERNION_COLUMNS = ("qw_e", "qx_e", "qy_e", "qz_e")


#: The columns of an approach-axis task's axis as a unit world direction, after its swing entries.
AXIS_COLUMNS = ("axis_x_e", "axis_y_e", "axis_z_e")


def quaternions_wxyz(rotation_vectors: np.ndarray) -> np.ndarray:
    """The unit quaternions ``[w, x, y, z]`` (``w >= 0``) of rotation vectors (rad, one a row), by Drake's
    ``RotationMatrix.ToQuaternion``."""
    quaternions = np.array(
        [RotationMatrix(rotation_matrix(vector)).ToQuaternion().wxyz() for vector in np.asarray(rotation_vectors)]
    ).reshape(-1, 4)
    return np.where(quaternions[:, :1] < 0.0, -quaternions, quaternions)


def end_effector_task(result: SimulationResult) -> TipTask:
    """The run's end-effector task (its entries' names and how many are positions)."""
    return tip_task_of(result.plan.robot.arm)


def trajectory_columns(result: SimulationResult) -> dict[str, np.ndarray]:
    """The ``trajectory.csv`` columns, in order (listed in the module docstring and docs/cli.md), SI units."""
    signals = result.signals
    robot = result.plan.robot
    layout, drive = robot.layout, robot.drive
    q, ee, desired = signals["configuration"], signals["end_effector_position"], signals["desired_task"]
    command, task = signals["command"], signals["task"]
    names = task_column_names(result.tasks)
    columns = {"t": result.times, "x_f": q[:, layout.x], "y_f": q[:, layout.y], "phi": q[:, layout.heading]}
    columns.update({name: q[:, layout.joint(k)] for k, name in enumerate(joint_column_names(robot), start=1)})
    tip = end_effector_task(result)
    columns.update({name: ee[:, k] for k, name in enumerate(tip.entry_names)})
    if tip.orientation:  # the orientation as a quaternion too, beside its rotation vector
        columns.update(zip(QUATERNION_COLUMNS, quaternions_wxyz(ee[:, tip.orientation_entries]).T, strict=True))
    if tip.axis is not None:  # the axis as a unit direction too, beside its swing entries
        axes = np.array([swing_direction(entries) for entries in ee[:, tip.axis_entries]]).reshape(-1, 3)
        columns.update(zip(AXIS_COLUMNS, axes.T, strict=True))
    columns.update({f"{name}_desired": desired[:, k] for k, name in enumerate(tip.entry_names)})
    if tip.axis is not None:
        axes = np.array([swing_direction(entries) for entries in desired[:, tip.axis_entries]]).reshape(-1, 3)
        columns.update({f"{name}_desired": column for name, column in zip(AXIS_COLUMNS, axes.T, strict=True)})
    if tip.orientation:
        quaternions = quaternions_wxyz(desired[:, tip.orientation_entries]).T
        columns.update(
            {f"{name}_desired": column for name, column in zip(QUATERNION_COLUMNS, quaternions, strict=True)}
        )
    columns.update({name: command[:, k] for k, name in enumerate(drive.command_names)})
    if "wheel_speeds" in signals:  # the drive's plant outputs, as logged
        wheels = signals["wheel_speeds"]
        columns.update({"omega_left": wheels[:, 0], "omega_right": wheels[:, 1]})
    if "rear_axle_lateral_speed" in signals:
        columns["rear_axle_lateral_speed"] = signals["rear_axle_lateral_speed"][:, 0]
    first = layout.extra_tasks.start
    columns.update({name: task[:, first + k] for k, name in enumerate(names)})
    columns.update({f"{name}_desired": desired[:, first + k] for k, name in enumerate(names)})
    if "obstacle_distances" in signals:  # with obstacles: the smallest signed distance to each
        columns.update(obstacle_distance_columns(result))
    return columns


def distance_from_segment(points: np.ndarray, start: np.ndarray, end: np.ndarray) -> np.ndarray:
    """Distance of each row of ``points`` (N, 2 or 3) from the segment ``start``-``end`` (m)."""
    direction = end - start
    length_squared = float(direction @ direction)
    if length_squared == 0.0:
        return np.linalg.norm(points - start, axis=1)
    along = np.clip((points - start) @ direction / length_squared, 0.0, 1.0)
    return np.linalg.norm(points - (start + along[:, None] * direction), axis=1)


def _max_abs(values: np.ndarray) -> float | None:
    return float(np.max(np.abs(values))) if values.size else None


def _no_slip_axle_metrics(scenario: Scenario, signals: dict[str, np.ndarray]) -> dict:
    """``max_abs_rear_axle_lateral_speed``: of the drive's no-slip axle, or null with its reason."""
    if "rear_axle_lateral_speed" in signals:
        return {"max_abs_rear_axle_lateral_speed": _max_abs(signals["rear_axle_lateral_speed"])}
    reason = (
        "the plant has no rear_axle_lateral_speed output"
        if "rear_axle_lateral_speed" in scenario.drive.plant_outputs
        else f"a {scenario.drive.label} has no axle that cannot slip"
    )
    return {"max_abs_rear_axle_lateral_speed": None, "max_abs_rear_axle_lateral_speed_null_reason": reason}


def _rover_command_metrics(scenario: Scenario, signals: dict[str, np.ndarray]) -> dict:
    """The largest rover controls: ``max_abs_speed`` (m/s, of P for a holonomic base) and the drive's
    second control (``max_abs_steering_angle``, or ``max_abs_yaw_rate`` and a differential drive's
    ``max_abs_wheel_speed``)."""
    command, names = signals["command"], scenario.drive.command_names
    columns = {name: command[:, k] for k, name in enumerate(names)}
    if "v_x" in columns:
        metrics = {"max_abs_speed": _max_abs(np.hypot(columns["v_x"], columns["v_y"]))}
    else:
        metrics = {"max_abs_speed": _max_abs(columns["v"])}
    if "gamma" in columns:
        metrics["max_abs_steering_angle"] = _max_abs(columns["gamma"])
    if "omega" in columns:
        metrics["max_abs_yaw_rate"] = _max_abs(columns["omega"])
    if "wheel_speeds" in signals:
        metrics["max_abs_wheel_speed"] = _max_abs(signals["wheel_speeds"])
    return metrics


#: Largest error of every active task (m or rad) for ``targets_reached`` in the summary.
TARGET_TOLERANCE = SuccessConfig().tolerance
#: A smallest singular value of J below this counts as near a singularity in ``why_targets_not_reached``.
NEAR_SINGULAR = 0.01
#: A configuration or command entry beyond this magnitude (m, rad, m/s, rad/s) means the run diverged.
DIVERGED = 1e6


def integrator_label(scenario: Scenario, plant: str) -> str:
    """How a run advances time: the integrator of a kinematic run, the plant's step of a multibody one."""
    if plant == "multibody":
        config = scenario.multibody
        return f"discrete MultibodyPlant ({config.discrete_contact_approximation}, step {config.time_step:g} s)"
    config = scenario.simulator_config
    control = (
        f"error control, accuracy {config.accuracy:g}"
        if config.use_error_control
        else f"fixed {config.max_step_size:g} s"
    )
    return f"{config.integration_scheme} ({control})"


def speed_sign_changes(speeds: np.ndarray, deadband: float = 1e-6) -> int:
    """How often the front-wheel speed ``v`` changes sign, ignoring ``|v| <= deadband`` (m/s)."""
    signs = np.sign(speeds[np.abs(speeds) > deadband])
    return int(np.count_nonzero(np.diff(signs)))


def task_errors(tip: TipTask, task: np.ndarray, target: np.ndarray) -> np.ndarray:
    """``X - X_target`` of a task vector whose first entries are the end effector's (``tip``), or of the end
    effector's entries alone; on a pose task's orientation ``log(R R_target^T)`` (world frame, rad), whose norm
    is the angle between the two orientations."""
    errors = np.asarray(task, float) - target[: len(task)]
    e = tip.dimension
    if tip.orientation:
        errors[:e] = -tip.error(target[:e], np.asarray(task[:e], float))
    return errors


def _task_errors(
    task: np.ndarray | None, position: np.ndarray | None, motion: PhaseMotion, tip: TipTask
) -> dict | None:
    """Errors at one instant against ``motion``'s targets (None when the run did not get there).

    ``task`` is the controller's task vector (eq. 11 on the measured ``q`` for E),
    ``position`` the plant's end-effector position, ``tip`` the end-effector task.
    """
    if task is None or position is None:
        return None
    e, p = tip.dimension, tip.num_position
    errors = task_errors(tip, task, motion.target)
    errors_of_plant = np.concatenate([task_errors(tip, position, motion.target), errors[e:]])
    extra = [float(x) if a else None for x, a in zip(errors[e:], motion.active[e:], strict=True)]
    entries = {
        "end_effector_error": float(np.linalg.norm(errors_of_plant[:p])),
        "planar_end_effector_error": float(np.linalg.norm(errors[:p])),
        "extra_task_errors": extra,
        "max_abs_active_task_error": float(np.max(np.abs(errors_of_plant[motion.active]))),
        "task": [float(x) for x in task],
        "end_effector_position": [float(x) for x in position],
    }
    if tip.orientation:  # the angle between the tip frame's orientation and its target
        orientation = tip.orientation_entries
        entries["end_effector_orientation_error"] = float(np.linalg.norm(errors_of_plant[orientation]))
    if tip.axis is not None:  # the angle between the approach axis and its target
        axis, target = swing_direction(position[tip.axis_entries]), swing_direction(motion.target[tip.axis_entries])
        entries["end_effector_axis_error"] = float(np.arctan2(np.linalg.norm(np.cross(axis, target)), axis @ target))
    if None in extra:
        entries["extra_task_errors_null_reason"] = "null for an extra task that is not active in this phase"
    return entries


#: Slip is judged after the rover settled on its wheels (s) ...
SLIP_SETTLING_TIME = 0.1
#: ... and, as a ratio, only where R moves at least this fraction of its peak forward speed.
SLIP_MOVING_FRACTION = 0.1


def rear_axle_slip_ratios(result: SimulationResult) -> tuple[np.ndarray, np.ndarray]:
    """``(times, |lateral| / |forward|)`` of R's speed where slip is judged: at t >= 0.1 s, while R moves
    at >= 10 % of its peak forward speed. Needs a plant that logs ``rear_axle_forward_speed``."""
    times = result.times
    lateral = result.signals["rear_axle_lateral_speed"][:, 0]
    forward = result.signals["rear_axle_forward_speed"][:, 0]
    peak = _max_abs(forward) or 0.0
    moving = (times >= SLIP_SETTLING_TIME) & (np.abs(forward) >= SLIP_MOVING_FRACTION * peak) & (np.abs(forward) > 0)
    return times[moving], np.abs(lateral[moving]) / np.abs(forward[moving])


def multibody_metrics(result: SimulationResult) -> dict:
    """Extra ``summary.json`` entries of a run whose plant reports R's forward speed and the chassis tilt.

    Keys: ``peak_rear_axle_forward_speed`` (m/s); ``max_abs_rear_axle_lateral_speed_after_settling``
    (m/s, t >= 0.1 s) and its ratio to the peak forward speed; ``max_rear_axle_lateral_slip_ratio``:
    the largest ``|lateral| / |forward|`` at t >= 0.1 s while R moves at >= 10 % of its peak
    forward speed; ``max_slip_ratio``: the scenario's threshold on it (``multibody.max_slip_ratio``)
    and ``slip_within_threshold``; ``max_abs_chassis_tilt`` (rad); ``time_step`` (s).
    """
    signals, times = result.signals, result.times
    lateral = signals["rear_axle_lateral_speed"][:, 0]
    forward = signals["rear_axle_forward_speed"][:, 0]
    settled = times >= SLIP_SETTLING_TIME
    peak = _max_abs(forward) or 0.0
    slip = rear_axle_slip_ratios(result)[1]
    after = _max_abs(lateral[settled])
    ratio = float(np.max(slip)) if slip.size else None
    threshold = result.scenario.multibody.max_slip_ratio
    ended = f"the run's logs end at t = {times[-1]:g} s" if len(times) else "the run logged no samples"
    unjudged = (
        f"R never moved at >= {SLIP_MOVING_FRACTION:.0%} of its peak forward speed at t >= {SLIP_SETTLING_TIME:g} s"
        if np.any(settled)
        else f"no sample at t >= {SLIP_SETTLING_TIME:g} s, where slip is judged: {ended}"
    )
    metrics = {
        "time_step": result.scenario.multibody.time_step,
        "discrete_contact_approximation": result.scenario.multibody.discrete_contact_approximation,
        "peak_rear_axle_forward_speed": peak,
        "max_abs_rear_axle_lateral_speed_after_settling": after,
        "lateral_speed_after_settling_over_peak_forward_speed": (after / peak) if after is not None and peak else None,
        "max_rear_axle_lateral_slip_ratio": ratio,
        "max_slip_ratio": threshold,
        "slip_within_threshold": ratio is None or ratio <= threshold,
        "max_abs_chassis_tilt": _max_abs(signals["chassis_tilt"]),
    }
    no_lateral = f"no sample at t >= {SLIP_SETTLING_TIME:g} s: {ended}"
    return explain_nulls(
        metrics,
        {
            "peak_rear_axle_forward_speed": ended,
            "max_abs_rear_axle_lateral_speed_after_settling": no_lateral,
            "lateral_speed_after_settling_over_peak_forward_speed": no_lateral if after is None else "R never moved",
            "max_rear_axle_lateral_slip_ratio": unjudged,
            "max_abs_chassis_tilt": ended,
        },
    )


def explain_nulls(entries: dict, reasons: dict[str, str]) -> dict:
    """``entries`` with ``<key>_null_reason`` set for each key of ``reasons`` whose value is None
    (a reason already there stays); returns ``entries``."""
    for key, reason in reasons.items():
        if key in entries and entries[key] is None:
            entries.setdefault(f"{key}_null_reason", reason)
    return entries


def _error_at(times: np.ndarray, errors: np.ndarray, time: float) -> float | None:
    """``errors`` at the logged sample nearest to ``time`` (None when not logged)."""
    if not len(times) or time > times[-1] + 1e-9:
        return None
    return float(errors[int(np.argmin(np.abs(times - time)))])


def _why_not_reached(result: SimulationResult, final: dict | None) -> list[str]:
    """What kept a run from its targets: the stop, an unfinished motion, limits, damping, the plant.

    Never empty: when nothing in the logs explains it, the last entry states the error left.
    """
    signals, scenario = result.signals, result.scenario
    plan = result.plan
    layout = plan.robot.layout
    command, theta = signals["command"], signals["configuration"][:, layout.arm]
    reasons = []
    if not result.completed:
        reasons.append(f"the run stopped early ({result.stop_reason})")
    for signal in ("configuration", "command"):
        beyond = np.flatnonzero(np.any(np.abs(signals[signal]) > DIVERGED, axis=1))
        if beyond.size:
            reasons.append(
                f"the run diverged: the {signal} exceeded {DIVERGED:g} (SI) at t = {result.times[beyond[0]]:g} s "
                f"and reached {np.max(np.abs(signals[signal])):.3g}"
            )
            break
    config = scenario.simulator_config
    largest_gain = max(float(np.max(weights.gains)) for weights in plan.phase_weights)
    euler = config.integration_scheme == "explicit_euler" and not config.use_error_control
    if euler and largest_gain * config.max_step_size > 2:
        reasons.append(
            f"explicit Euler at a fixed {config.max_step_size:g} s step with a feedback gain of "
            f"{largest_gain:g} 1/s: K dt = {largest_gain * config.max_step_size:g} > 2 makes the error grow"
        )
    last = plan.phase_motions[-1]
    if result.completed and last.start_time + last.duration > result.final_time + 1e-9:
        reasons.append(
            f"the motion ends at t = {last.start_time + last.duration:g} s, after the run's end "
            f"at t = {result.final_time:g} s"
        )
    period = scenario.controller.sample_period
    if result.plant == "multibody" and period is not None and period >= result.final_time:
        reasons.append(
            f"controller.sample_period ({period:g} s) is not shorter than the run ({result.final_time:g} s): "
            "the plant held the command of t = 0"
        )
    scaling = signals["limit_scaling"]
    if len(scaling) and np.min(scaling[:, 0]) < 1.0:
        reasons.append(f"rate limits scaled the command down to {np.min(scaling[:, 0]):.3g} of the solved rates")
    if np.any(scaling[:, 1]):
        reasons.append(f"the steering angle was clipped at its limit in {int(np.count_nonzero(scaling[:, 1]))} samples")
    limits = plan.limits
    at_limit = {check.name: check.at_limit() for check in scenario.geometry.drive.limit_checks(command, limits)}
    if limits.max_joint_rates is not None:
        at_limit["joint rate"] = np.any(
            np.abs(command[:, layout.arm_command]) >= (1 - 1e-6) * limits.max_joint_rates, axis=1
        )
    for bound in (limits.joint_lower, limits.joint_upper):
        if bound is not None:
            at_limit["joint position"] = at_limit.get("joint position", False) | np.any(
                np.abs(theta - bound) <= 1e-6, axis=1
            )
    for name, samples in at_limit.items():
        if np.any(samples):
            reasons.append(f"the {name} was at its limit in {int(np.count_nonzero(samples))} samples")
    damping = signals["damping"]
    if len(damping) and np.max(damping) > 0:
        reasons.append(f"singularity-robust damping was active (largest lambda^2 {np.max(damping):.3g})")
    measure = signals["singularity_measure"]
    if len(measure) and np.min(measure) < NEAR_SINGULAR:
        reasons.append(f"J came close to a singularity (smallest singular value {np.min(measure):.3g})")
    if final is not None and final["end_effector_error"] > TARGET_TOLERANCE >= final["planar_end_effector_error"]:
        reasons.append(
            f"the plant's end effector is {final['end_effector_error']:.3g} m from the target while the "
            f"controller's planar model of it is within {TARGET_TOLERANCE:g} m"
        )
    if "rear_axle_forward_speed" in signals and len(command):
        commanded, moved = _max_abs(command[:, 0]), _max_abs(signals["rear_axle_forward_speed"][:, 0])
        if commanded and moved < 0.5 * commanded:
            reasons.append(
                f"the multibody rover did not follow the command: its rear axle moved at most {moved:.3g} m/s "
                f"while the command asked for up to {commanded:.3g} m/s"
            )
    if final is None:
        reasons.append("no task was measured at the final time")
    else:
        tip = end_effector_task(result)
        names = [*tip.entry_names, *task_column_names(result.tasks)]
        actual = np.concatenate([final["end_effector_position"], final["task"][tip.dimension :]])
        errors = task_errors(tip, actual, last.target)
        active = last.active
        worst = int(np.flatnonzero(active)[np.argmax(np.abs(errors[active]))])
        reasons.append(
            f"largest active task error at t = {result.final_time:g} s: {final['max_abs_active_task_error']:.3g} "
            f"in {names[worst]} (tolerance {TARGET_TOLERANCE:g} m or rad)"
        )
    return reasons


@dataclass(frozen=True)
class Verdict:
    """How a run ended.

    Attributes:
        completed: the run reached its end time with every logged signal finite.
        targets_reached: every active task of the last phase ended within ``TARGET_TOLERANCE``.
        slip_within_threshold: multibody: the rear-axle slip ratio stayed within
            ``multibody.max_slip_ratio``; None on the kinematic plant.
        success: completed, targets reached, and slip within the threshold.
        failure_reason: None on success, else the first reason it is not one.
        why_targets_not_reached: the evidence, empty when the targets were reached.
        criterion: the success criterion the verdict judged, in words (the scenario's ``success``).
        failure_kind: ``collision`` when a signed distance to an obstacle fell below zero, else None.
    """

    completed: bool
    targets_reached: bool
    slip_within_threshold: bool | None
    success: bool
    failure_reason: str | None
    why_targets_not_reached: tuple[str, ...]
    criterion: str
    failure_kind: str | None = None


def _final_errors(result: SimulationResult) -> dict | None:
    return _task_errors(
        result.final_task, result.final_position, result.plan.phase_motions[-1], end_effector_task(result)
    )


def assess(result: SimulationResult) -> Verdict:
    """The verdict of a run: completed, targets reached, slip within its threshold."""
    with np.errstate(over="ignore", invalid="ignore"):  # a diverged run's norms overflow to inf: reported as such
        return _assess(result)


def limit_violations(result: SimulationResult, limits: LimitsConfig | None, tolerance: float = 1e-6) -> list[str]:
    """Each limit of ``limits`` that the run's logged command or joint angles exceed by more than
    ``tolerance`` (in the limit's unit): the quantity, its worst value, the time, the limit.

    Checked on every drive: each of the drive's limits (its ``limit_checks``: ``max_speed`` on ``|v|``, P's
    speed on a holonomic base, ``max_steering_angle``, ``max_yaw_rate``, a differential drive's commanded
    wheel speeds), ``max_joint_rates`` and the joint position limits. The limits are those a scenario with
    ``limits`` (None: no ``limits:`` section) plans for the run's robot: for an arm of a model file the
    file's joint limits, tightened by ``limits`` (``roverarm_drake.run.plan.model_file_joint_limits``).

    Raises:
        ScenarioError: limits that do not belong to the run's drive, or that widen a model file's joint limits,
            as a scenario file with them is refused.
    """
    from roverarm_drake.run.plan import make_control_plan

    scenario = dataclasses.replace(result.scenario, limits=limits)  # checked as a file with these limits is
    robot = result.plan.robot
    bounds = make_control_plan(scenario, robot).limits
    drive, layout = robot.drive, robot.layout
    command, theta = result.signals["command"], result.signals["configuration"][:, layout.arm]
    # (quantity, unit, values per sample, limit, whether the limit is an upper one)
    checks = [
        (check.label, check.unit, check.values, check.bound, True) for check in drive.limit_checks(command, bounds)
    ]
    arm_rates = command[:, layout.arm_command]
    names, types = getattr(robot.arm, "joint_names", None), getattr(robot.arm, "joint_types", None)
    for k in range(theta.shape[1]):
        if names:  # an arm of a model file: its joints by name, a prismatic one in m and m/s
            unit = "m" if types[k] == "prismatic" else "rad"
            rate_label, rate_unit, label = f"joint rate |d {names[k]}/dt|", f"{unit}/s", f"joint {names[k]}"
        else:
            rate_label, rate_unit = f"joint rate |thetadot_{k + 1}|", "rad/s"
            label, unit = f"joint angle theta_{k + 1}", "rad"
        if bounds.max_joint_rates is not None:
            checks.append((rate_label, rate_unit, np.abs(arm_rates[:, k]), bounds.max_joint_rates[k], True))
        if bounds.joint_upper is not None:
            checks.append((label, unit, theta[:, k], bounds.joint_upper[k], True))
        if bounds.joint_lower is not None:
            checks.append((label, unit, theta[:, k], bounds.joint_lower[k], False))
    failures = []
    for label, unit, values, bound, upper in checks:
        if not np.isfinite(bound):  # a joint of a model file without this limit
            continue
        excess = np.nan_to_num(values - bound if upper else bound - values, nan=np.inf)
        worst = int(np.argmax(excess))
        if excess[worst] > tolerance:
            failures.append(
                f"{label} reached {values[worst]:.6g} {unit} at t = {result.times[worst]:.4g} s, "
                f"{'above' if upper else 'below'} its limit {bound:.6g} {unit}"
            )
    return failures


def _assess(result: SimulationResult) -> Verdict:
    final = _final_errors(result)
    reached = bool(
        final is not None
        and np.isfinite(final["max_abs_active_task_error"])
        and final["max_abs_active_task_error"] <= TARGET_TOLERANCE
    )
    slip = multibody_metrics(result) if "rear_axle_forward_speed" in result.signals else None
    slip_ok = None if slip is None else bool(slip["slip_within_threshold"])
    why = () if reached else tuple(_why_not_reached(result, final))
    criterion = result.scenario.success
    reasons = []
    if criterion.expect_stop is not None:
        reasons += _expected_stop_failures(result, criterion)
    elif not result.completed:
        reasons.append(result.stop_reason)
    elif criterion == SuccessConfig():
        if not reached:
            # The error left, then the first piece of evidence of what held the run back.
            reasons.append(f"targets not reached: {why[-1]}" + (f"; {why[0]}" if len(why) > 1 else ""))
    else:
        reasons += _criterion_failures(result, criterion)
    if slip_ok is False:
        reasons.append(
            f"rear-axle slip {slip['max_rear_axle_lateral_slip_ratio']:.3%} exceeds multibody.max_slip_ratio "
            f"({slip['max_slip_ratio']:.3%})"
        )
    collided = collision(result) if "obstacle_distances" in result.signals else None
    if collided is not None:
        reasons.insert(0, collided)
    reason = "; ".join(reasons) if reasons else None
    return Verdict(
        result.completed,
        reached,
        slip_ok,
        reason is None,
        reason,
        why,
        describe_criterion(criterion),
        COLLISION if collided is not None else None,
    )


#: What each ``success.expect_stop`` looks for in the run's stop reason.
EXPECTED_STOP_TEXT = {"singular_jacobian": "singular Jacobian"}


def describe_criterion(criterion: SuccessConfig) -> str:
    """The success criterion in words (``summary.json``'s ``success_criterion``)."""
    if criterion.expect_stop is not None:
        expected = EXPECTED_STOP_TEXT[criterion.expect_stop]
        return f"the run stops early on a {expected} (success.expect_stop: what it shows)"
    own = ", ".join(f"{entry.task} {entry.tolerance:g}" for entry in criterion.task_tolerances)
    parts = [
        f"the run completes with every active task within {criterion.tolerance:g} m or rad of its target at the end"
        + (f" ({own})" if own else "")
    ]
    if criterion.held_short:
        parts.append(f"{', '.join(criterion.held_short)} held short of its target by the limits")
    if criterion.within_limits:
        parts.append("every limit of the scenario holds")
    if criterion.max_joint_rate is not None:
        parts.append(f"every joint rate at most {criterion.max_joint_rate:g} rad/s")
    if criterion.max_tracking_error is not None:
        parts.append(f"the tip within {criterion.max_tracking_error:g} m of its desired position during the motion")
    return "; ".join(parts)


def _expected_stop_failures(result: SimulationResult, criterion: SuccessConfig) -> list[str]:
    """Why the run did not stop as ``success.expect_stop`` says (empty when it did)."""
    expected = EXPECTED_STOP_TEXT[criterion.expect_stop]
    if result.interrupted:
        return [f"{result.stop_reason}, before the expected stop on a {expected}"]
    if result.completed:
        return [f"expected a stop on a {expected} (success.expect_stop); the run completed"]
    if expected not in (result.stop_reason or ""):
        return [f"expected a stop on a {expected} (success.expect_stop); {result.stop_reason}"]
    return []


def _criterion_failures(result: SimulationResult, criterion: SuccessConfig) -> list[str]:
    """Why a completed run does not meet the scenario's own criterion (empty when it does)."""
    failures = []
    motion = result.plan.phase_motions[-1]
    if result.final_task is None or result.final_position is None:
        return ["the run logged no final task vector"]
    tip = end_effector_task(result)
    e = tip.dimension
    errors = task_errors(tip, np.concatenate([result.final_position, result.final_task[e:]]), motion.target)
    names = [*tip.entry_names, *task_column_names(result.tasks)]
    own = {entry.task: entry.tolerance for entry in criterion.task_tolerances}
    for k, (name, error, active) in enumerate(zip(names, errors, motion.active, strict=True)):
        task = END_EFFECTOR_TASK if k < e else name
        if not active or task in criterion.held_short:
            continue
        tolerance = own.get(task, criterion.tolerance)
        if not abs(error) <= tolerance:
            failures.append(f"{name} ends {abs(error):.3g} from its target (tolerance {tolerance:g} m or rad)")
    if criterion.within_limits:
        failures += [f"limit exceeded: {text}" for text in limit_violations(result, result.scenario.limits)]
    if criterion.max_joint_rate is not None:
        rates = np.abs(result.signals["command"][:, result.scenario.geometry.layout.arm_command])
        if rates.size and not rates.max() <= criterion.max_joint_rate:
            failures.append(
                f"a joint rate reached {rates.max():.3g} rad/s (success.max_joint_rate {criterion.max_joint_rate:g})"
            )
    if criterion.max_tracking_error is not None:
        tracking, during_motion = _tracking_errors(result)
        largest = float(tracking[during_motion].max()) if np.any(during_motion) else 0.0
        if not largest <= criterion.max_tracking_error:
            failures.append(
                f"the tip's tracking error reached {largest:.3g} m during the motion "
                f"(success.max_tracking_error {criterion.max_tracking_error:g})"
            )
    return failures


def _tracking_errors(result: SimulationResult) -> tuple[np.ndarray, np.ndarray]:
    """The distance of the tip's position from its desired position at every logged sample (m), and which
    samples lie within a phase's motion."""
    p = end_effector_task(result).num_position
    signals = result.signals
    tracking = np.linalg.norm(signals["end_effector_position"][:, :p] - signals["desired_task"][:, :p], axis=1)
    during_motion = np.zeros(len(result.times), bool)
    for motion in result.plan.phase_motions:
        during_motion |= (result.times >= motion.start_time - 1e-9) & (
            result.times <= motion.start_time + motion.duration + 1e-9
        )
    return tracking, during_motion


def _phase_metrics(result: SimulationResult, motions: tuple[PhaseMotion, ...]) -> list[dict]:
    """Per phase: the largest distance of E from the phase's own straight line, and E's error
    against the phase's target 1 s after its motion ends (when that is still inside the phase)."""
    p = end_effector_task(result).num_position
    times, ee = result.times, result.signals["end_effector_position"][:, :p]
    desired = result.signals["desired_task"]
    ends = [m.start_time for m in motions[1:]] + [math.inf]
    metrics = []
    for motion, next_start in zip(motions, ends, strict=True):
        inside = (times >= motion.start_time - 1e-9) & (times < next_start - 1e-9)
        entry: dict = {"motion_end_time": motion.start_time + motion.duration}
        if np.any(inside):
            start = desired[np.flatnonzero(inside)[0], :p]
            entry["max_path_deviation_from_straight_line"] = _max_abs(
                distance_from_segment(ee[inside], start, motion.target[:p])
            )
            entry["line_start"] = [float(x) for x in start]
        else:
            entry["max_path_deviation_from_straight_line"] = None
            entry["max_path_deviation_from_straight_line_null_reason"] = "the run ended before this phase"
        later = motion.start_time + motion.duration + 1.0
        error = np.linalg.norm(ee - motion.target[:p], axis=1)
        entry["end_effector_error_1s_after_motion"] = _error_at(times, error, later) if later <= next_start else None
        if entry["end_effector_error_1s_after_motion"] is None:
            ended = f"the run's logs end at t = {times[-1]:g} s" if len(times) else "the run logged no samples"
            entry["end_effector_error_1s_after_motion_null_reason"] = (
                f"the next phase starts before t = {later:g} s"
                if later > next_start
                else f"{ended}, before t = {later:g} s"
            )
        metrics.append(entry)
    return metrics


def _worst(phases: list[dict], key: str) -> tuple[float | None, int | None]:
    """The largest ``metrics[key]`` over the phases, and its phase number (from 1, as ``phase`` says)."""
    values = [(phase["metrics"][key], phase["phase"]) for phase in phases if phase["metrics"][key] is not None]
    return max(values) if values else (None, None)


#: What the summary's names mean (written into ``summary.json`` as ``definitions``).
DEFINITIONS = {
    "end_effector_error": "distance of the plant's end_effector_position output from the target (m); on the "
    "multibody plant from the arm tip's pose",
    "planar_end_effector_error": "distance of eq. 11 on the measured configuration from the target (m), what the "
    "controller regulates; equals end_effector_error on the kinematic plant",
    "end_effector_orientation_error": "a pose task's: the angle of log(R R_target^T) between the tip frame's "
    "orientation and its target (rad)",
    "end_effector_axis_error": "a position_and_axis task's: the angle between the approach axis and its target (rad)",
    "completed": "the run reached its end time with every logged signal finite",
    "targets_reached": "every active task of the last phase within target_tolerance (m or rad) at the final time, "
    "E measured as end_effector_error per axis",
    "success": "the scenario's success_criterion holds (by default: completed and targets_reached) "
    "and (multibody) slip_within_threshold",
    "phases": "per phase (its phase number from 1): its own straight line (from the desired E at the phase start "
    "to its target) and target",
    "at_motion_end": "at t = motion_duration, the end of the first phase's motion",
    "target_task": "the last phase's targets",
    "max_path_deviation_from_straight_line": "the largest over the phases, each against its own line (its _phase "
    "key: which phase, numbered from 1)",
    "end_effector_error_1s_after_motion": "the largest over the phases of E's distance from the phase's target 1 s "
    "after its motion ends, where that instant is still in the phase and logged (its _phase key: which phase, "
    "numbered from 1)",
}


def summarize(result: SimulationResult) -> dict:
    """The ``summary.json`` content: verdict, errors, residuals, limits, bookkeeping (SI units).

    Every float is finite or None; a None that stands for a value that could not be
    computed has a ``<key>_null_reason`` beside it (see :func:`strict_json_values`).
    """
    with np.errstate(over="ignore", invalid="ignore"):  # a diverged run's norms overflow to inf: reported as such
        return strict_json_values(_summary(result))


def _summary(result: SimulationResult) -> dict:
    scenario = result.scenario
    signals = result.signals
    motions = result.plan.phase_motions
    first, last = motions[0], motions[-1]
    tip = end_effector_task(result)
    command = signals["command"]
    has_samples = len(result.times) > 0
    tracking, during_motion = _tracking_errors(result)
    verdict = assess(result)

    def extreme(signal: str, reduce=np.max, column: int = 0) -> float | None:
        return float(reduce(signals[signal][:, column])) if has_samples else None

    phase_metrics = _phase_metrics(result, motions)
    phases = [
        {
            "phase": number,
            "start_time": motion.start_time,
            "extra_tasks": [t.label for t, a in zip(result.tasks, motion.active[tip.dimension :], strict=True) if a],
            "target_task": motion.target.tolist(),
            "at_phase_end": _task_errors(task, position, motion, tip),
            "metrics": metrics,
        }
        for number, (motion, task, position, metrics) in enumerate(
            zip(motions, result.phase_end_tasks, result.phase_end_positions, phase_metrics, strict=True), start=1
        )
    ]
    deviation, deviation_phase = _worst(phases, "max_path_deviation_from_straight_line")
    settled, settled_phase = _worst(phases, "end_effector_error_1s_after_motion")
    multibody = result.plant == "multibody"
    summary = {
        "scenario": result.scenario_name,
        "plant": result.plant,
        "success": verdict.success,
        "success_criterion": verdict.criterion,
        "failure_reason": verdict.failure_reason,
        "completed": verdict.completed,
        "stop_reason": result.stop_reason,
        "targets_reached": verdict.targets_reached,
        "target_tolerance": TARGET_TOLERANCE,
        "why_targets_not_reached": list(verdict.why_targets_not_reached),
        "units": "SI: m, rad, s",
        "definitions": DEFINITIONS,
        "simulation_duration": scenario.simulation_duration,
        "final_time": result.final_time,
        "motion_duration": scenario.motion.duration,
        "num_links": scenario.geometry.num_links,
        "extra_tasks": [task.label for task in result.tasks],
        "extra_task_columns": task_column_names(result.tasks),
        "target_task": last.target.tolist(),
        "at_motion_end": _task_errors(result.motion_end_task, result.motion_end_position, first, tip),
        "at_final_time": _final_errors(result),
        "phases": phases,
        "max_end_effector_tracking_error": _max_abs(tracking),
        "max_end_effector_tracking_error_during_motion": _max_abs(tracking[during_motion]),
        "end_effector_error_1s_after_motion": settled,
        "end_effector_error_1s_after_motion_phase": settled_phase,
        "max_path_deviation_from_straight_line": deviation,
        "max_path_deviation_from_straight_line_phase": deviation_phase,
        "max_abs_nonholonomic_residual": _max_abs(signals["nonholonomic_residual"]),
        **_no_slip_axle_metrics(scenario, signals),
        "min_abs_jacobian_determinant": extreme("jacobian_determinant", lambda x: np.min(np.abs(x))),
        "min_singularity_measure": extreme("singularity_measure", np.min),
        "max_damping": extreme("damping", np.max),
        "min_limit_scaling": extreme("limit_scaling", np.min),
        "steering_clipped_samples": int(np.count_nonzero(signals["limit_scaling"][:, 1])),
        **_rover_command_metrics(scenario, signals),
        "max_abs_joint_rate": _max_abs(command[:, scenario.geometry.layout.arm_command]),
        "speed_sign_changes": speed_sign_changes(command[:, 0]),
        "controller_solver": scenario.controller.solver,
        "time_stepping": integrator_label(scenario, result.plant),
        "integration_scheme": None if multibody else scenario.simulator_config.integration_scheme,
        "num_steps": result.num_steps,
        "num_derivative_evaluations": result.num_derivative_evaluations,
        "wall_time": result.wall_time,
        "real_time_factor": result.real_time_factor,
        "num_samples": len(result.times),
    }
    ended = (
        f"the run stopped at t = {result.final_time:g} s"
        if not result.completed
        else f"the run ended at t = {result.final_time:g} s"
    )
    for k, phase in enumerate(phases):
        end = f"phase {k + 1}'s end at t = {motions[k + 1].start_time:g} s" if k + 1 < len(motions) else "its end time"
        explain_nulls(phase, {"at_phase_end": f"{ended}, before {end}"})

    def over_phases(key: str) -> str:
        why = [phase["metrics"].get(f"{key}_null_reason") for phase in phases]
        return "no phase has one: " + "; ".join(f"phase {k + 1}: {reason}" for k, reason in enumerate(why) if reason)

    no_samples = "the run logged no samples" + (f" ({result.stop_reason})" if result.stop_reason else "")
    explain_nulls(
        summary,
        {
            "failure_reason": "the run is a success",
            "stop_reason": "the run completed: it did not stop early",
            "at_motion_end": f"{ended}, before the first motion's end at t = {first.duration:g} s",
            "end_effector_error_1s_after_motion": over_phases("end_effector_error_1s_after_motion"),
            "end_effector_error_1s_after_motion_phase": over_phases("end_effector_error_1s_after_motion"),
            "max_path_deviation_from_straight_line": over_phases("max_path_deviation_from_straight_line"),
            "max_path_deviation_from_straight_line_phase": over_phases("max_path_deviation_from_straight_line"),
            "integration_scheme": (
                "no integrator ran: the multibody diagram has discrete state only and advances by the plant's step"
            ),
            "real_time_factor": "no wall time was measured",
            "max_end_effector_tracking_error_during_motion": (
                "no logged sample falls inside a motion" if has_samples else no_samples
            ),
        },
    )
    if not has_samples:  # every extreme over the samples
        explain_nulls(summary, {key: no_samples for key, value in summary.items() if value is None})
    if "rear_axle_forward_speed" in signals:
        summary["multibody"] = multibody_metrics(result)
    if "obstacle_distances" in signals:
        summary["failure_kind"] = verdict.failure_kind
        summary["obstacles"] = obstacle_metrics(result)
    return summary


def strict_json_values(value, key: str = "value"):
    """A copy of ``value`` (dicts, lists, numbers) in which every non-finite float is None.

    In a dict, ``<key>_null_reason`` beside the key says what the value was; a list with a
    non-finite entry gets one for the whole list.
    """
    if isinstance(value, dict):
        cleaned = {}
        for name, item in value.items():
            cleaned[name] = strict_json_values(item, name)
            if _has_non_finite(item) and f"{name}_null_reason" not in value:
                cleaned[f"{name}_null_reason"] = f"not finite ({_non_finite_text(item)})"
        return cleaned
    if isinstance(value, list | tuple):
        return [strict_json_values(item, key) for item in value]
    if isinstance(value, float | np.floating) and not math.isfinite(value):
        return None
    return value


def _has_non_finite(value) -> bool:
    if isinstance(value, float | np.floating):
        return not math.isfinite(value)
    if isinstance(value, list | tuple):
        return any(_has_non_finite(item) for item in value)
    return False


def _non_finite_text(value) -> str:
    if isinstance(value, list | tuple):
        return "an entry was " + next(_non_finite_text(item) for item in value if _has_non_finite(item))
    return "NaN" if math.isnan(value) else ("Infinity" if value > 0 else "-Infinity")


def diagnostics_columns(result: SimulationResult) -> dict[str, np.ndarray]:
    """The ``diagnostics.csv`` columns: the controller's diagnostics, one row per log sample;
    ``active_phase`` numbered from 1, as ``summary.json``'s phases (the signal counts from 0)."""
    signals = result.signals
    return {
        "t": result.times,
        "nonholonomic_residual": signals["nonholonomic_residual"][:, 0],
        "jacobian_determinant": signals["jacobian_determinant"][:, 0],
        "singularity_measure": signals["singularity_measure"][:, 0],
        "damping": signals["damping"][:, 0],
        "limit_scaling": signals["limit_scaling"][:, 0],
        "steering_clipped": signals["limit_scaling"][:, 1],
        "active_phase": signals["active_phase"][:, 0] + 1,  # numbered from 1, as summary.json's phases
    }


def _replace_atomically(path: Path, write) -> None:
    """Write through a temporary file in the same folder, then rename: no half-written file, no symlink followed."""
    replace_atomically(path, write)


def write_trajectory_csv(result: SimulationResult, path: Path) -> None:
    """``trajectory.csv``: one row per logged sample, full double precision."""
    write_columns_csv(trajectory_columns(result), path)


def write_diagnostics_csv(result: SimulationResult, path: Path) -> None:
    """``diagnostics.csv``: the controller's diagnostics per logged sample."""
    write_columns_csv(diagnostics_columns(result), path)


def write_columns_csv(columns: dict[str, np.ndarray], path: Path) -> None:
    """Named columns of equal length as CSV, full double precision."""

    def write(stream) -> None:
        writer = csv.writer(stream)
        writer.writerow(columns)
        for row in zip(*columns.values(), strict=True):
            writer.writerow(repr(float(x)) for x in row)

    _replace_atomically(Path(path), write)


def write_summary_json(summary: dict, path: Path) -> None:
    """``summary.json``, indented, strict JSON (raises ``ValueError`` on a NaN or infinity)."""
    _replace_atomically(Path(path), lambda stream: json.dump(summary, stream, indent=2, allow_nan=False))


def read_trajectory_csv(path: Path) -> dict[str, np.ndarray]:
    """Read a ``trajectory.csv`` back into named columns."""
    with open(path, newline="") as stream:
        reader = csv.reader(stream)
        header = next(reader)
        rows = np.array([[float(x) for x in row] for row in reader])
    rows = rows.reshape(-1, len(header))
    return {name: rows[:, k] for k, name in enumerate(header)}
