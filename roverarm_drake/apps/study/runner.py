"""One run of a sweep, on whichever process runs it: scenario, simulation and the row it stores.

:func:`run_sample` never raises for a run that goes wrong: an invalid drawn
scenario is a row of failure kind ``invalid``, a run that stops early one of
the kind of its stop (``singular Jacobian``...), a run that ends outside the
tolerance ``not reached``, and anything unexpected ``error``, each with its
message.
"""

from __future__ import annotations

import logging
import re
import statistics
import time
import traceback
from collections.abc import Callable, Iterable

import numpy as np

from roverarm_drake.apps.study.metrics import (
    ReachWatch,
    base_path_length,
    control_step_times,
    joint_limit_violations,
    judged_errors,
    smallest_manipulability,
)
from roverarm_drake.apps.study.parsed import parse_scenario_once
from roverarm_drake.apps.study.sampling import reaching_error, run_scenario_text
from roverarm_drake.apps.study.spec import SpecError, SweepSpec
from roverarm_drake.model.arm import tip_task_of
from roverarm_drake.multibody.diagram import make_multibody_diagram
from roverarm_drake.multibody.plant import check_multibody_scenario
from roverarm_drake.run.obstacle_results import COLLISION, collision, smallest_signed_distance
from roverarm_drake.run.plan import make_control_plan
from roverarm_drake.run.results import multibody_metrics
from roverarm_drake.run.simulation import SimulationResult, simulate
from roverarm_drake.scenario.schema import Scenario, ScenarioError

#: The columns of a run's row, in order (SI units; see docs/sweeps.md).
ROW_FIELDS = (
    "sample",
    "variant",
    "parameters",
    "success",
    "failure_kind",
    "failure_message",
    "time_to_target",
    "final_task_errors",
    "max_abs_final_task_error",
    "max_abs_joint_rate",
    "max_abs_steering_angle",
    "max_abs_speed",
    "max_abs_no_slip_residual",
    "max_slip_ratio",
    "min_singularity_measure",
    "min_limit_scaling",
    "final_time",
    "wall_time",
    "num_steps",
    "strict_success",
    "strict_time_to_target",
    "early_end",
    "base_path_length",
    "min_manipulability",
    "joint_limit_violations",
    "control_step_median",
    "control_step_p99",
    "min_signed_distance",
)
#: The columns that are timings (s): they differ run to run, the rest of a row is the same anywhere.
TIMING_FIELDS = ("wall_time", "control_step_median", "control_step_p99")


def failure_kind(reason: str) -> str:
    """The kind of an early stop, without time and numbers.

    ``stopped at t = 0.4 s: singular Jacobian (det J = ...)`` gives ``singular Jacobian``,
    ``... the rover tipped over at t = 1.3 s: chassis pitch ...`` gives ``the rover tipped over``,
    ``no rates satisfy the limits at q = [...]`` gives ``no rates satisfy the limits``, and
    a failed monitor's ``... failed with message: "step limit: 2000 integrator steps"`` gives ``step limit``.
    """
    text = reason.split(": ", 1)[-1]
    if 'with message: "' in text:
        text = text.split('with message: "', 1)[1]
    text = re.sub(r"\s+at \w+ = [^:]*", "", text)
    return text.split(":")[0].split(" (")[0].strip().strip('"') or "stopped"


def time_to_target(times: np.ndarray, errors: np.ndarray, tolerance: float) -> float | None:
    """The first logged time after which every error stays within ``tolerance`` (None if the last is not).

    Args:
        times: sample times (s), shape (N,).
        errors: absolute errors of the active tasks, shape (N, m).
        tolerance: the largest error allowed (m or rad).
    """
    within = np.all(errors <= tolerance, axis=1)
    if not len(within) or not within[-1]:
        return None
    outside = np.flatnonzero(~within)
    return float(times[outside[-1] + 1]) if len(outside) else float(times[0])


def _largest(values: np.ndarray) -> float | None:
    return float(np.max(np.abs(values))) if values.size else None


def judged_entries(plan_active: np.ndarray, num_end_effector: int, judged: str) -> np.ndarray:
    """Which entries of the task vector a sweep judges: the active ones (``all``), or the tip's alone."""
    active = np.asarray(plan_active, bool).copy()
    if judged == "end_effector":
        active[num_end_effector:] = False
    return active


def reach_watch(spec: SweepSpec, scenario: Scenario) -> ReachWatch | None:
    """The spec's hold and no-progress rules for a run of ``scenario``, None when the spec has neither."""
    if spec.hold_time is None and spec.no_progress_time is None:
        return None
    plan = make_control_plan(scenario)
    last = plan.phase_motions[-1]
    judged = judged_entries(last.active, plan.robot.layout.num_end_effector, spec.judged)
    return ReachWatch(
        target=np.asarray(last.target, float),
        judged=judged,
        settled_after=last.start_time + last.duration,
        hold_tolerance=min(spec.tolerances),
        hold_time=spec.hold_time,
        no_progress_time=spec.no_progress_time,
        max_steps=spec.max_steps,
        end_time=scenario.simulation_duration,
        tip=tip_task_of(plan.robot.arm),
    )


def _row_from_result(result: SimulationResult, spec: SweepSpec, watch: ReachWatch | None = None) -> dict[str, object]:
    """The metrics of a simulated run (success at each tolerance, errors, rates, slip, path, cost)."""
    tolerance = spec.tolerance
    last = result.plan.phase_motions[-1]  # the plan the run's diagram was built from
    active = judged_entries(last.active, result.plan.robot.layout.num_end_effector, spec.judged)
    tip = tip_task_of(result.plan.robot.arm)
    final_errors = np.abs(judged_errors(tip, result.final_task, last.target))[active]
    logged = np.abs(judged_errors(tip, result.signals["task"], last.target))[:, active]
    signals = result.signals
    command = signals["command"]
    # A run the watch ended (held, or no progress) ended as the sweep's rules end it: judged on its errors then.
    ended = result.completed or (watch is not None and watch.ended in ("held", "no progress"))
    finite = bool(np.all(np.isfinite(final_errors)))

    def within(limit: float) -> bool:
        return bool(ended and finite and np.max(final_errors) <= limit)

    # The sweep's success: the run ends (completes, or is ended by the watch) with every judged task within
    # the spec's tolerance (not the run's own verdict, whose tolerance is TARGET_TOLERANCE and which also
    # judges the slip: a sweep reports the slip in its own column).
    reached = within(tolerance)
    if not ended:
        kind, message = failure_kind(result.stop_reason or ""), result.stop_reason
    elif not reached:
        kind = "no progress" if watch is not None and watch.ended == "no progress" else "not reached"
        message = f"largest final task error {np.max(final_errors):.3g} > tolerance {tolerance:g}"
        if kind == "no progress":
            message = f"{result.stop_reason}; {message}"
    else:
        kind, message = None, None
    obstacles = "obstacle_distances" in signals
    collided = collision(result) if obstacles else None
    if collided is not None:  # a run that touched an obstacle failed, whatever its end
        reached, kind, message = False, COLLISION, collided
    slip = None
    if "rear_axle_forward_speed" in signals:
        slip = multibody_metrics(result)["max_rear_axle_lateral_slip_ratio"]
    strict = spec.strict_tolerance
    steps = control_step_times(result)
    return {
        "success": reached,
        "failure_kind": kind,
        "failure_message": message,
        "time_to_target": time_to_target(result.times, logged, tolerance) if reached else None,
        "final_task_errors": [float(e) for e in final_errors],
        "max_abs_final_task_error": float(np.max(final_errors)),
        "max_abs_joint_rate": _largest(command[:, 2:]),
        "max_abs_steering_angle": _largest(command[:, 1]),
        "max_abs_speed": _largest(command[:, 0]),
        "max_abs_no_slip_residual": _largest(signals["nonholonomic_residual"]),
        "max_slip_ratio": slip,
        "min_singularity_measure": float(np.min(signals["singularity_measure"])) if len(result.times) else None,
        "min_limit_scaling": float(np.min(signals["limit_scaling"][:, 0])) if len(result.times) else None,
        "final_time": result.final_time,
        "wall_time": result.wall_time,
        "num_steps": result.num_steps,
        "strict_success": None if strict is None else within(strict) and collided is None,
        "strict_time_to_target": (
            time_to_target(result.times, logged, strict)
            if strict is not None and within(strict) and collided is None
            else None
        ),
        "early_end": None if watch is None else watch.ended,
        "base_path_length": base_path_length(result),
        "min_manipulability": smallest_manipulability(result),
        "joint_limit_violations": joint_limit_violations(result),
        "control_step_median": float(np.median(steps)) if steps.size else None,
        "control_step_p99": float(np.percentile(steps, 99)) if steps.size else None,
        "min_signed_distance": smallest_signed_distance(result) if obstacles else None,
    }


def checked_scenario(spec: SweepSpec, text: str) -> Scenario:
    """The scenario of a run's text, validated for the spec's plant (the multibody checks on ``multibody``).

    Raises:
        ScenarioError: one line naming the scenario key.
    """
    scenario = parse_scenario_once(text)
    if spec.plant == "multibody":
        check_multibody_scenario(scenario)
    return scenario


def check_runnable(spec: SweepSpec) -> None:
    """Refuse a spec whose runs can never run, before any of them is sent.

    Under each variant, sample 0 must validate, or else the base (the generator's first task) with
    the variant's overrides and no drawn value: a drawn value that makes a run invalid is a result
    (a row of kind ``invalid``), a base or a variant that does so makes every run invalid.

    Raises:
        SpecError: one line naming the spec's field (``base``, ``reaching.*``, ``variants.NAME``, ``vary.*``).
    """
    for variant in spec.variants:
        try:
            make_control_plan(checked_scenario(spec, run_scenario_text(spec, 0, variant)[0]))
            continue
        except ScenarioError as error:
            if str(error).startswith("vary."):  # a draw that cannot be applied to the base at all
                raise SpecError(str(error)) from None
        for name in (None, variant):
            try:
                make_control_plan(checked_scenario(spec, run_scenario_text(spec, 0, name, drawn=False)[0]))
            except ScenarioError as error:
                if name is None:
                    raise SpecError(reaching_error(str(error)) if spec.generator else f"base: {error}") from None
                raise SpecError(f"variants.{variant}: {error}") from None


def run_sample(spec: SweepSpec, sample: int, variant: str) -> dict[str, object]:
    """Build and simulate sample ``sample`` under ``variant`` on the spec's plant (whatever the scenario's
    ``plant`` says); the row to store (keys :data:`ROW_FIELDS`)."""
    row: dict[str, object] = dict.fromkeys(ROW_FIELDS)
    row.update(sample=sample, variant=variant, parameters={}, success=False)
    start = time.perf_counter()
    try:
        text, row["parameters"] = run_scenario_text(spec, sample, variant)
        scenario = checked_scenario(spec, text)
        watch = reach_watch(spec, scenario)
        if spec.plant == "multibody":
            result = simulate(
                scenario,
                name="sweep",
                plant="multibody",
                make_diagram=make_multibody_diagram,
                max_steps=spec.max_steps,
                watch=watch,
            )
        else:
            result = simulate(scenario, name="sweep", plant="kinematic", max_steps=spec.max_steps, watch=watch)
        row.update(_row_from_result(result, spec, watch))
    except ScenarioError as error:
        row.update(failure_kind="invalid", failure_message=str(error))
    except Exception as error:  # one bad run is a row, not the end of the sweep
        where = traceback.extract_tb(error.__traceback__)[-1]
        row.update(failure_kind="error", failure_message=f"{type(error).__name__}: {error} ({where.name})")
    if row["wall_time"] is None:
        row["wall_time"] = time.perf_counter() - start
    return row


def seconds_per_run(
    spec: SweepSpec, rows: Iterable[dict[str, object]], add: Callable[[dict[str, object]], object]
) -> tuple[dict[str, float], int]:
    """What a run of each variant costs (s): the median wall time of its stored ``rows``, else of its
    sample 0, run here and stored with ``add`` (a run the sweep needs anyway). Also how many runs were
    run here."""
    times: dict[str, list[float]] = {variant: [] for variant in spec.variants}
    for row in rows:
        if row["variant"] in times and row["wall_time"] is not None:
            times[str(row["variant"])].append(float(row["wall_time"]))
    # As in the run processes: a QP solver's INFO lines (many in a sweep whose QP runs stall) stay off
    # the terminal; the row holds how the run failed.
    logging.getLogger("drake").setLevel(logging.WARNING)
    seconds, ran = {}, 0
    for variant, stored in times.items():
        if not stored:
            row = run_sample(spec, 0, variant)
            add(row)
            stored, ran = [float(row["wall_time"])], ran + 1
        seconds[variant] = statistics.median(stored)
    return seconds, ran


def expected_cost(spec: SweepSpec, done: set[tuple[int, str]], seconds: dict[str, float], workers: int) -> str:
    """One line: how many runs are left, and what they should cost on ``workers`` workers at ``seconds``
    a run of each variant (:func:`seconds_per_run`)."""
    left = dict.fromkeys(spec.variants, spec.num_samples)
    for sample, variant in done:
        if sample < spec.num_samples and variant in left:
            left[variant] -= 1
    total = sum(left[variant] * seconds[variant] for variant in spec.variants) / max(workers, 1)
    each = ", ".join(f"{variant} {seconds[variant]:.2g} s" for variant in spec.variants)
    about = f"{total:.0f} s" if total < 120 else f"{total / 60:.0f} min" if total < 7200 else f"{total / 3600:.1f} h"
    return (
        f"expected: {sum(left.values())} runs left, about {about} on {workers} workers at the median run of each "
        f"variant ({each}; from its stored runs, else its sample 0 run here)"
    )
