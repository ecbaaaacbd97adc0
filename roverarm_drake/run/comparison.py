"""Both plants over each other: one figure (paths, tracking error, slip) and one Markdown table."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from roverarm_drake.model.kinematics import rear_axle_position
from roverarm_drake.run.simulation import SimulationResult

MM, CM = 1e3, 1e2
#: Rows of the comparison table: (summary key path, label, scale, format).
TABLE_ROWS = (
    (("end_effector_error_1s_after_motion",), "E error 1 s after the motion (mm)", MM, ".3g"),
    (("max_end_effector_tracking_error_during_motion",), "largest tracking error during the motion (mm)", MM, ".3g"),
    (("max_path_deviation_from_straight_line",), "largest distance from the straight line (mm)", MM, ".3g"),
    (("max_abs_rear_axle_lateral_speed",), "largest abs rear-axle lateral speed (mm/s)", MM, ".3g"),
    (("multibody", "peak_rear_axle_forward_speed"), "peak rear-axle forward speed (mm/s)", MM, ".4g"),
    (
        ("multibody", "max_rear_axle_lateral_slip_ratio"),
        "largest lateral / forward speed of R after 0.1 s (%)",
        100.0,
        ".3g",
    ),
    (("multibody", "max_slip_ratio"), "slip threshold, multibody.max_slip_ratio (%)", 100.0, ".3g"),
    (("multibody", "max_abs_chassis_tilt"), "largest chassis roll or pitch (deg)", float(np.degrees(1.0)), ".3g"),
    (("num_steps",), "simulator steps", 1.0, "d"),
    (("wall_time",), "wall time (s)", 1.0, ".3g"),
    (("real_time_factor",), "real-time factor (simulated s per wall s)", 1.0, ".3g"),
)


def _lookup(summary: dict, path: tuple[str, ...]):
    value = summary
    for key in path:
        if not isinstance(value, dict) or key not in value:
            return None
        value = value[key]
    return value


def comparison_table(summaries: dict[str, dict]) -> str:
    """A Markdown table with one column per plant (``summaries``: plant -> summary.json content)."""
    plants = list(summaries)
    lines = ["| | " + " | ".join(plants) + " |", "|---|" + "---|" * len(plants)]
    verdicts = [
        "success" if summaries[plant]["success"] else f"not a success: {summaries[plant]['failure_reason']}"
        for plant in plants
    ]
    lines.append("| verdict | " + " | ".join(verdict.replace("|", "/") for verdict in verdicts) + " |")
    for path, label, scale, fmt in TABLE_ROWS:
        cells = []
        for plant in plants:
            value = _lookup(summaries[plant], path)
            cells.append("n/a" if value is None else format(int(value) if fmt == "d" else value * scale, fmt))
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def plot_comparison(results: dict[str, SimulationResult], path: Path) -> Path:
    """Draw the runs over each other (cm, mm, s): end-effector path, tracking error, rover path, slip."""
    figure = Figure(figsize=(11, 8.5))
    (paths, error), (rover, slip) = figure.subplots(2, 2)
    for k, (plant, result) in enumerate(results.items()):
        color, style = f"C{k}", "-" if k == 0 else "--"
        signals, t = result.signals, result.times
        ee, desired, q = signals["end_effector_position"], signals["desired_task"], signals["configuration"]
        if k == 0:
            paths.plot(desired[:, 0] * CM, desired[:, 1] * CM, "k:", lw=1, label="desired")
        paths.plot(ee[:, 0] * CM, ee[:, 1] * CM, color, ls=style, lw=2, label=plant)
        tracking = np.maximum(np.linalg.norm(ee - desired[:, :2], axis=1) * MM, 1e-6)
        error.semilogy(t, tracking, color, ls=style, label=plant)
        rear = np.array([rear_axle_position(row, result.scenario.geometry) for row in q]) * CM
        rover.plot(q[:, 0] * CM, q[:, 1] * CM, color, ls=style, lw=2, label=f"P, {plant}")
        rover.plot(rear[:, 0], rear[:, 1], color, ls=style, lw=1, alpha=0.6, label=f"R, {plant}")
        slip.plot(t, signals["rear_axle_lateral_speed"][:, 0] * MM, color, ls=style, label=f"lateral, {plant}")
        if "rear_axle_forward_speed" in signals:
            slip.plot(t, 0.01 * np.abs(signals["rear_axle_forward_speed"][:, 0]) * MM, "C3:", label="1 % of forward")
            slip.plot(t, -0.01 * np.abs(signals["rear_axle_forward_speed"][:, 0]) * MM, "C3:")
    tau = next(iter(results.values())).scenario.motion.duration
    paths.set(xlabel="x (cm)", ylabel="y (cm)", title="end-effector path", aspect="equal")
    error.axvline(tau, color="grey", lw=0.8)
    error.set(xlabel="t (s)", ylabel="|E - E_desired| (mm)", title="tracking error (motion ends at the grey line)")
    rover.set(xlabel="x (cm)", ylabel="y (cm)", title="rover path: front P and rear R midpoints", aspect="equal")
    slip.set(xlabel="t (s)", ylabel="mm/s", title="rear-axle lateral speed (slip)")
    for axes in (paths, error, rover, slip):
        axes.grid(alpha=0.3)
        axes.legend(fontsize=7)
    figure.suptitle(f"{next(iter(results.values())).scenario_name}: kinematic and multibody plants", fontsize=10)
    figure.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(path, dpi=100)
    return path


#: The issue's requirements for a multibody run: (label, requirement, summary key path, scale, unit).
REQUIREMENT_ROWS = (
    (
        "E distance from the target 1 s after the motion ends",
        "< 2 mm",
        ("end_effector_error_1s_after_motion",),
        MM,
        "mm",
    ),
    (
        "largest tracking error during the motion",
        "< 1 cm",
        ("max_end_effector_tracking_error_during_motion",),
        MM,
        "mm",
    ),
    (
        "largest rear-axle lateral / forward speed after 0.1 s, while R moves",
        "< 1 %",
        ("multibody", "max_rear_axle_lateral_slip_ratio"),
        100.0,
        "%",
    ),
    (
        "largest rear-axle lateral speed after 0.1 s / peak forward speed",
        "< 1 %",
        ("multibody", "lateral_speed_after_settling_over_peak_forward_speed"),
        100.0,
        "%",
    ),
)


def requirements_rows(summary: dict) -> list[str]:
    """Markdown rows ``| quantity | required | measured |`` of the issue's numbers for one multibody run."""
    rows = []
    for label, required, path, scale, unit in REQUIREMENT_ROWS:
        value = _lookup(summary, path)
        rows.append(f"| {label} | {required} | {'n/a' if value is None else f'{value * scale:.3g}'} {unit} |")
    return rows


#: The rows of the physical rovers' targets table: (label, requirement, summary key path, scale, unit).
ROVER_TARGET_ROWS = (
    ("tip from the target 1 s after the motion", "< 2 mm", ("end_effector_error_1s_after_motion",), MM, "mm"),
    (
        "largest tracking error during the motion",
        "< 1 cm",
        ("max_end_effector_tracking_error_during_motion",),
        MM,
        "mm",
    ),
    (
        "axle lateral / forward speed after 0.1 s",
        "< 1 %",
        ("multibody", "max_rear_axle_lateral_slip_ratio"),
        100.0,
        "%",
    ),
)


def largest_p_distance(kinematic: SimulationResult, multibody: SimulationResult) -> float:
    """The largest distance between P's positions in two runs of one scenario, sample by sample (m)."""
    count = min(len(kinematic.times), len(multibody.times))
    apart = kinematic.signals["configuration"][:count, :2] - multibody.signals["configuration"][:count, :2]
    return float(np.max(np.linalg.norm(apart, axis=1))) if count else float("nan")


def rover_targets_table(columns: dict[str, tuple[dict, float]]) -> str:
    """The physical rovers against their targets, one column per rover.

    Args:
        columns: column heading -> (the multibody run's summary, :func:`largest_p_distance` of its
            kinematic and multibody runs).
    """
    headings = list(columns)
    lines = ["| target | required | " + " | ".join(headings) + " |", "|---|---|" + "---|" * len(headings)]
    for label, required, path, scale, unit in ROVER_TARGET_ROWS:
        values = [_lookup(summary, path) for summary, _ in columns.values()]
        cells = ["n/a" if value is None else f"{value * scale:.3g} {unit}" for value in values]
        lines.append(f"| {label} | {required} | " + " | ".join(cells) + " |")
    distances = [f"{distance * MM:.2f} mm" for _, distance in columns.values()]
    lines.append("| P's path from the kinematic plant's | < 2 mm | " + " | ".join(distances) + " |")
    bench = ["measured by `roverarm-drake bench`"] * len(headings)
    lines.append("| real-time factor (a timing, not tested) | >= 5 | " + " | ".join(bench) + " |")
    return "\n".join(lines) + "\n"
