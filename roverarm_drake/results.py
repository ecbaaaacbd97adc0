"""What a run writes: the trajectory table, the summary metrics, and the files."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np

from roverarm_drake.output_set import replace_atomically
from roverarm_drake.plan import PhaseMotion, make_control_plan
from roverarm_drake.simulation import SimulationResult


def trajectory_columns(result: SimulationResult) -> dict[str, np.ndarray]:
    """The ``trajectory.csv`` columns, in order (DESIGN.md section 4), SI units."""
    signals = result.signals
    n = result.scenario.geometry.num_links
    r = len(result.tasks)
    q, ee, desired = signals["configuration"], signals["end_effector_position"], signals["desired_task"]
    command, task = signals["command"], signals["task"]
    columns = {"t": result.times, "x_f": q[:, 0], "y_f": q[:, 1], "phi": q[:, 2]}
    columns.update({f"theta_{k + 1}": q[:, 3 + k] for k in range(n)})
    columns.update({"x_e": ee[:, 0], "y_e": ee[:, 1], "x_e_desired": desired[:, 0], "y_e_desired": desired[:, 1]})
    columns.update({"v": command[:, 0], "gamma": command[:, 1]})
    columns["rear_axle_lateral_speed"] = signals["rear_axle_lateral_speed"][:, 0]
    columns.update({f"z_{k + 1}": task[:, 2 + k] for k in range(r)})
    columns.update({f"z_{k + 1}_desired": desired[:, 2 + k] for k in range(r)})
    return columns


def distance_from_segment(points: np.ndarray, start: np.ndarray, end: np.ndarray) -> np.ndarray:
    """Distance of each row of ``points`` (N, 2) from the segment ``start``-``end`` (m)."""
    direction = end - start
    length_squared = float(direction @ direction)
    if length_squared == 0.0:
        return np.linalg.norm(points - start, axis=1)
    along = np.clip((points - start) @ direction / length_squared, 0.0, 1.0)
    return np.linalg.norm(points - (start + along[:, None] * direction), axis=1)


def _max_abs(values: np.ndarray) -> float | None:
    return float(np.max(np.abs(values))) if values.size else None


#: Largest error of every active task (m or rad) for ``targets_reached`` in the summary.
TARGET_TOLERANCE = 1e-3
#: A smallest singular value of J below this counts as near a singularity in ``why_targets_not_reached``.
NEAR_SINGULAR = 0.01


def speed_sign_changes(speeds: np.ndarray, deadband: float = 1e-6) -> int:
    """How often the front-wheel speed ``v`` changes sign, ignoring ``|v| <= deadband`` (m/s)."""
    signs = np.sign(speeds[np.abs(speeds) > deadband])
    return int(np.count_nonzero(np.diff(signs)))


def _task_errors(task: np.ndarray | None, motion: PhaseMotion) -> dict | None:
    """Errors of the active entries of ``task`` against ``motion``'s targets (None for inactive tasks)."""
    if task is None:
        return None
    errors = task - motion.target
    return {
        "end_effector_error": float(np.linalg.norm(errors[:2])),
        "extra_task_errors": [float(e) if a else None for e, a in zip(errors[2:], motion.active[2:], strict=True)],
        "max_abs_active_task_error": float(np.max(np.abs(errors[motion.active]))),
        "task": [float(x) for x in task],
    }


#: Slip is judged after the rover settled on its wheels (s) ...
SLIP_SETTLING_TIME = 0.1
#: ... and, as a ratio, only where R moves at least this fraction of its peak forward speed.
SLIP_MOVING_FRACTION = 0.1


def multibody_metrics(result: SimulationResult) -> dict:
    """Extra ``summary.json`` entries of a run whose plant reports R's forward speed and the chassis tilt.

    Keys: ``peak_rear_axle_forward_speed`` (m/s); ``max_abs_rear_axle_lateral_speed_after_settling``
    (m/s, t >= 0.1 s) and its ratio to the peak forward speed; ``max_rear_axle_lateral_slip_ratio``:
    the largest ``|lateral| / |forward|`` at t >= 0.1 s while R moves at >= 10 % of its peak
    forward speed; ``max_abs_chassis_tilt`` (rad); ``time_step`` (s).
    """
    signals, times = result.signals, result.times
    lateral = signals["rear_axle_lateral_speed"][:, 0]
    forward = signals["rear_axle_forward_speed"][:, 0]
    settled = times >= SLIP_SETTLING_TIME
    peak = _max_abs(forward) or 0.0
    moving = settled & (np.abs(forward) >= SLIP_MOVING_FRACTION * peak) & (np.abs(forward) > 0)
    after = _max_abs(lateral[settled])
    return {
        "time_step": result.scenario.multibody.time_step,
        "discrete_contact_approximation": result.scenario.multibody.discrete_contact_approximation,
        "peak_rear_axle_forward_speed": peak,
        "max_abs_rear_axle_lateral_speed_after_settling": after,
        "lateral_speed_after_settling_over_peak_forward_speed": (after / peak) if after is not None and peak else None,
        "max_rear_axle_lateral_slip_ratio": (
            float(np.max(np.abs(lateral[moving]) / np.abs(forward[moving]))) if np.any(moving) else None
        ),
        "max_abs_chassis_tilt": _max_abs(signals["chassis_tilt"]),
    }


def _error_at(times: np.ndarray, errors: np.ndarray, time: float) -> float | None:
    """``errors`` at the logged sample nearest to ``time`` (None when not logged)."""
    if not len(times) or time > times[-1] + 1e-9:
        return None
    return float(errors[int(np.argmin(np.abs(times - time)))])


def _why_not_reached(result: SimulationResult) -> list[str]:
    """Evidence in the logs of what kept a run that ended from its targets: active limits, damping."""
    signals, scenario = result.signals, result.scenario
    command, theta = signals["command"], signals["configuration"][:, 3:]
    reasons = []
    scaling = signals["limit_scaling"]
    if len(scaling) and np.min(scaling[:, 0]) < 1.0:
        reasons.append(f"rate limits scaled the command down to {np.min(scaling[:, 0]):.3g} of the solved rates")
    if np.any(scaling[:, 1]):
        reasons.append(f"the steering angle was clipped at its limit in {int(np.count_nonzero(scaling[:, 1]))} samples")
    limits = make_control_plan(scenario).limits
    at_limit = {
        "speed": np.abs(command[:, 0]) >= (1 - 1e-6) * limits.max_speed,
        "steering angle": np.abs(command[:, 1]) >= limits.max_steering_angle - 1e-6,
    }
    if limits.max_joint_rates is not None:
        at_limit["joint rate"] = np.any(np.abs(command[:, 2:]) >= (1 - 1e-6) * limits.max_joint_rates, axis=1)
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
    return reasons


def summarize(result: SimulationResult) -> dict:
    """The ``summary.json`` content: errors, residuals, limits, bookkeeping (SI units)."""
    scenario = result.scenario
    signals = result.signals
    motions = make_control_plan(scenario).phase_motions
    first, last = motions[0], motions[-1]
    ee = signals["end_effector_position"]
    desired = signals["desired_task"]
    start = desired[0, :2] if len(desired) else first.target[:2]
    command = signals["command"]
    has_samples = len(result.times) > 0
    tracking = np.linalg.norm(ee - desired[:, :2], axis=1)
    during_motion = result.times <= scenario.motion.duration + 1e-9
    target_error = np.linalg.norm(ee - first.target[:2], axis=1)

    def extreme(signal: str, reduce=np.max, column: int = 0) -> float | None:
        return float(reduce(signals[signal][:, column])) if has_samples else None

    phases = [
        {
            "start_time": motion.start_time,
            "extra_tasks": [t.label for t, a in zip(result.tasks, motion.active[2:], strict=True) if a],
            "target_task": motion.target.tolist(),
            "at_phase_end": _task_errors(task, motion),
        }
        for motion, task in zip(motions, result.phase_end_tasks, strict=True)
    ]
    final = _task_errors(result.final_task, last)
    reached = bool(final is not None and final["max_abs_active_task_error"] <= TARGET_TOLERANCE)
    summary = {
        "scenario": result.scenario_name,
        "plant": result.plant,
        "success": result.success,
        "failure_reason": result.failure_reason,
        "units": "SI: m, rad, s",
        "simulation_duration": scenario.simulation_duration,
        "final_time": result.final_time,
        "motion_duration": scenario.motion.duration,
        "num_links": scenario.geometry.num_links,
        "extra_tasks": [task.label for task in result.tasks],
        "target_task": last.target.tolist(),
        "at_motion_end": _task_errors(result.motion_end_task, first),
        "at_final_time": final,
        "targets_reached": reached,
        "why_targets_not_reached": [] if reached or not result.success else _why_not_reached(result),
        "target_tolerance": TARGET_TOLERANCE,
        "phases": phases,
        "max_end_effector_tracking_error": _max_abs(tracking),
        "max_end_effector_tracking_error_during_motion": _max_abs(tracking[during_motion]),
        "end_effector_error_1s_after_motion": _error_at(result.times, target_error, scenario.motion.duration + 1.0),
        "max_path_deviation_from_straight_line": _max_abs(distance_from_segment(ee, start, first.target[:2])),
        "max_abs_nonholonomic_residual": _max_abs(signals["nonholonomic_residual"]),
        "max_abs_rear_axle_lateral_speed": _max_abs(signals["rear_axle_lateral_speed"]),
        "min_abs_jacobian_determinant": extreme("jacobian_determinant", lambda x: np.min(np.abs(x))),
        "min_singularity_measure": extreme("singularity_measure", np.min),
        "max_damping": extreme("damping", np.max),
        "min_limit_scaling": extreme("limit_scaling", np.min),
        "steering_clipped_samples": int(np.count_nonzero(signals["limit_scaling"][:, 1])),
        "max_abs_speed": _max_abs(command[:, 0]),
        "max_abs_steering_angle": _max_abs(command[:, 1]),
        "max_abs_joint_rate": _max_abs(command[:, 2:]),
        "speed_sign_changes": speed_sign_changes(command[:, 0]),
        "controller_solver": scenario.controller.solver,
        "integration_scheme": scenario.simulator_config.integration_scheme,
        "num_steps": result.num_steps,
        "num_derivative_evaluations": result.num_derivative_evaluations,
        "wall_time": result.wall_time,
        "real_time_factor": result.real_time_factor,
        "num_samples": len(result.times),
    }
    if "rear_axle_forward_speed" in signals:
        summary["multibody"] = multibody_metrics(result)
    return summary


def diagnostics_columns(result: SimulationResult) -> dict[str, np.ndarray]:
    """The ``diagnostics.csv`` columns: the controller's diagnostics, one row per log sample."""
    signals = result.signals
    return {
        "t": result.times,
        "nonholonomic_residual": signals["nonholonomic_residual"][:, 0],
        "jacobian_determinant": signals["jacobian_determinant"][:, 0],
        "singularity_measure": signals["singularity_measure"][:, 0],
        "damping": signals["damping"][:, 0],
        "limit_scaling": signals["limit_scaling"][:, 0],
        "steering_clipped": signals["limit_scaling"][:, 1],
        "active_phase": signals["active_phase"][:, 0],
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
    """``summary.json``, indented."""
    _replace_atomically(Path(path), lambda stream: json.dump(summary, stream, indent=2, allow_nan=True))


def read_trajectory_csv(path: Path) -> dict[str, np.ndarray]:
    """Read a ``trajectory.csv`` back into named columns."""
    with open(path, newline="") as stream:
        reader = csv.reader(stream)
        header = next(reader)
        rows = np.array([[float(x) for x in row] for row in reader])
    rows = rows.reshape(-1, len(header))
    return {name: rows[:, k] for k, name in enumerate(header)}
