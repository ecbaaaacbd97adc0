"""Figures of a run: the paper's Figures 3a-3d (in the paper's cm and degrees), and the controls."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from pydrake.geometry import Box, Cylinder, Sphere
from scipy.spatial import ConvexHull

from roverarm_drake.model.collision import Obstacle
from roverarm_drake.model.kinematics import arm_points, rear_axle_position
from roverarm_drake.model.robot import RoverArm
from roverarm_drake.model.rotations import orientation_error
from roverarm_drake.run.results import (
    FIGURE_FILES,
    end_effector_task,
    joint_column_names,
    task_column_names,
    trajectory_columns,
)
from roverarm_drake.run.simulation import SimulationResult

CM = 100.0  # m -> cm, for figures compared with the paper


def _task_scale(unit: str) -> tuple[float, str]:
    """Scale and label of a task unit in the figures: rad in deg, m in cm, m^2 in cm^2, others as they are."""
    scales = {"rad": (np.degrees(1.0), "deg"), "m": (CM, "cm"), "m^2": (CM**2, "cm^2")}
    return scales.get(unit, (1.0, unit))


def draw_rover_arm(axes, q: np.ndarray, geometry: RoverArm, color: str, label: str | None = None) -> None:
    """Draw the rover and the arm at ``q``, in cm, from above: a drive with an axle that cannot slip as a bar
    from that axle's midpoint R to P with axle ticks, a holonomic base as a square about P; the planar arm's
    links, or a line from P to the tip of an arm of a model file."""
    layout = geometry.layout
    if hasattr(geometry.arm, "points"):  # the planar arm
        points = arm_points(q, geometry) * CM
    else:
        tip = geometry.tip_position_and_jacobian(np.asarray(q, float))[0][:2]
        points = np.array([[q[layout.x], q[layout.y]], tip]) * CM
    front, heading = points[0], q[layout.heading]
    along, lateral = np.array([np.cos(heading), np.sin(heading)]), np.array([-np.sin(heading), np.cos(heading)])
    if geometry.drive.num_constraints:
        rear = rear_axle_position(q, geometry) * CM
        lateral = lateral * 0.25 * geometry.rover_length * CM
        for axle in (rear, front):
            axes.plot(*np.column_stack([axle - lateral, axle + lateral]), color=color, lw=3, alpha=0.5)
        axes.plot(*np.column_stack([rear, front]), color=color, lw=5, alpha=0.35, label=label)
    else:
        half = 0.25 * geometry.reach * CM
        corners = [front + half * (a * along + b * lateral) for a, b in ((1, 1), (-1, 1), (-1, -1), (1, -1), (1, 1))]
        axes.plot(*np.array(corners).T, color=color, lw=3, alpha=0.5, label=label)
    axes.plot(points[:, 0], points[:, 1], "-o", color=color, lw=1.5, ms=3)


#: The desired paths are drawn dashed in black over the actual ones, so that both stay visible.
DESIRED_STYLE = {"color": "k", "ls": "--", "lw": 1.0, "zorder": 3}


def obstacle_outline(obstacle: Obstacle) -> np.ndarray:
    """The obstacle's outline seen from above: the convex hull of its surface's points in x, y, shape (k, 2), m."""
    shape, angles = obstacle.shape, np.linspace(0.0, 2 * np.pi, 65)[:-1]
    if isinstance(shape, Box):
        half = 0.5 * np.asarray(shape.size())
        local = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * half
    elif isinstance(shape, Cylinder):
        ring = np.column_stack([shape.radius() * np.cos(angles), shape.radius() * np.sin(angles)])
        local = np.vstack([np.column_stack([ring, np.full(64, z)]) for z in (-0.5, 0.5) * np.array(shape.length())])
    elif isinstance(shape, Sphere):
        local = np.column_stack([shape.radius() * np.cos(angles), shape.radius() * np.sin(angles), np.zeros(64)])
    else:
        raise ValueError(f"obstacle_outline: no {type(shape).__name__}")
    points = obstacle.pose.multiply(local.T).T[:, :2]
    return points[ConvexHull(points).vertices]


def draw_obstacles(axes, obstacles) -> None:
    """Each obstacle's outline from above, filled, with its name (cm)."""
    for k, obstacle in enumerate(obstacles):
        outline = obstacle_outline(obstacle) * CM
        axes.fill(outline[:, 0], outline[:, 1], color="0.55", alpha=0.6, label="obstacles" if k == 0 else None)
        centre = obstacle.pose.translation()[:2] * CM
        axes.annotate(obstacle.name, centre, fontsize=7, ha="center", va="center")


def make_figures(result: SimulationResult) -> dict[str, Figure]:
    """The run's figures by ``FIGURE_FILES`` key, not yet written (see :func:`plot_figures`)."""
    columns = trajectory_columns(result)
    geometry = result.plan.robot
    tip = end_effector_task(result)
    t = columns["t"]
    q = result.signals["configuration"]
    title = f"{result.scenario_name} ({result.plant} plant)"
    figures = {}

    def finish(axes, **settings) -> None:
        axes.set(**settings)
        axes.grid(alpha=0.3)
        if axes.get_legend_handles_labels()[0]:
            axes.legend(fontsize=8)
        else:  # nothing drawn: a scenario without extra tasks
            axes.text(0.5, 0.5, "none", transform=axes.transAxes, ha="center", va="center", color="0.5")

    def draw_start_and_end(axes) -> None:
        draw_obstacles(axes, result.plan.obstacles)
        if len(q):
            draw_rover_arm(axes, q[0], geometry, "C2", "start")
            draw_rover_arm(axes, q[-1], geometry, "C3", "end")

    # 3a: end-effector path.
    figure = Figure(figsize=(5.5, 5))
    axes = figure.subplots()
    axes.plot(columns["x_e"] * CM, columns["y_e"] * CM, "C0", lw=2, label="end effector E")
    axes.plot(columns["x_e_desired"] * CM, columns["y_e_desired"] * CM, **DESIRED_STYLE, label="desired (eq. 30)")
    draw_start_and_end(axes)
    finish(axes, xlabel="x (cm)", ylabel="y (cm)", title="Fig. 3a: end-effector path", aspect="equal")
    figures["3a"] = figure

    # 3b: extra tasks (the paper's phi and psi), each named by its trajectory.csv column; below them the
    # end-effector error of a tip that is not the paper's planar one.
    planar_tip = tip.name == "planar_position"
    figure = Figure(figsize=(6, 4) if planar_tip else (6, 6.5))
    axes, error_axes = (figure.subplots(), None) if planar_tip else figure.subplots(2, 1, sharex=True)
    units = []
    names = task_column_names(result.tasks)
    for k, (task, name) in enumerate(zip(result.tasks, names, strict=True)):
        scale, unit = _task_scale(task.unit)
        units += [unit] if unit not in units else []
        axes.plot(t, columns[name] * scale, f"C{k}", lw=2, label=f"{name} ({unit})")
        last = k == len(names) - 1  # one legend entry for the desired paths, after the tasks
        axes.plot(t, columns[f"{name}_desired"] * scale, **DESIRED_STYLE, label="desired" if last else None)
    ylabel = f"extra task value ({', '.join(units)})" if units else "extra task value"
    finish(axes, xlabel="t (s)", ylabel=ylabel, title="Fig. 3b: extra tasks (dashed: desired)")
    if error_axes is not None:
        positions = tip.entry_names[: tip.num_position]
        error = np.sqrt(sum((columns[name] - columns[f"{name}_desired"]) ** 2 for name in positions))
        error_axes.semilogy(t, np.maximum(error * CM, 1e-9), "C0", lw=2, label="|E - E_desired| (cm)")
        if tip.orientation:
            names = tip.entry_names[tip.orientation_entries]
            actual = np.column_stack([columns[name] for name in names])
            desired = np.column_stack([columns[f"{name}_desired"] for name in names])
            angle = np.array([np.linalg.norm(orientation_error(d, a)) for d, a in zip(desired, actual, strict=True)])
            error_axes.semilogy(t, np.maximum(np.degrees(angle), 1e-9), "C1", lw=2, label="orientation error (deg)")
        finish(error_axes, xlabel="t (s)", ylabel="end-effector error", title="end-effector error")
    figures["3b"] = figure

    # 3c: rover front midpoint path.
    figure = Figure(figsize=(5.5, 5))
    axes = figure.subplots()
    axes.plot(columns["x_f"] * CM, columns["y_f"] * CM, "C1", lw=2, label="front midpoint P")
    if len(q) and geometry.drive.num_constraints:  # a drive with an axle that cannot slip
        rear = np.array([rear_axle_position(row, geometry) for row in q]) * CM
        axes.plot(rear[:, 0], rear[:, 1], "C4", lw=1, label="rear midpoint R")
    draw_start_and_end(axes)
    finish(axes, xlabel="x (cm)", ylabel="y (cm)", title="Fig. 3c: rover path", aspect="equal")
    figures["3c"] = figure

    # 3d: joint angles.
    figure = Figure(figsize=(6, 4))
    axes = figure.subplots()
    types = getattr(geometry.arm, "joint_types", ("revolute",) * geometry.num_links)
    for name, kind in zip(joint_column_names(geometry), types, strict=True):
        scale, unit = (CM, "cm") if kind == "prismatic" else (np.degrees(1.0), "deg")
        axes.plot(t, columns[name] * scale, lw=2, label=f"{name} ({unit})")
    finish(
        axes,
        xlabel="t (s)",
        ylabel=f"joint {'position (deg, cm)' if 'prismatic' in types else 'angle (deg)'}",
        title="Fig. 3d: arm joint angles",
    )
    figures["3d"] = figure

    # Rover controls: v and gamma (eq. 9), or v and omega of a differential drive.
    figure = Figure(figsize=(6, 5))
    top, bottom = figure.subplots(2, 1, sharex=True)
    speeds = [name for name in ("v", "v_x", "v_y") if name in columns]  # a holonomic base has v_x and v_y
    for k, name in enumerate(speeds):
        top.plot(t, columns[name] * CM, f"C{k}", lw=2, label=name)
    top.set(ylabel=f"speed {', '.join(speeds)} (cm/s)", title="Rover controls")
    if len(speeds) > 1:
        top.legend(fontsize=8)
    if "gamma" in columns:
        bottom.plot(t, np.degrees(columns["gamma"]), "C1", lw=2)
        bottom.set(ylabel="steering angle gamma (deg)")
    else:
        bottom.plot(t, np.degrees(columns["omega"]), "C1", lw=2)
        bottom.set(ylabel="yaw rate omega (deg/s)")
    bottom.set(xlabel="t (s)")
    for axes in (top, bottom):
        axes.grid(alpha=0.3)
    figures["controls"] = figure
    for figure in figures.values():
        figure.suptitle(title, fontsize=9)
        figure.tight_layout()
    return figures


def plot_figures(result: SimulationResult, folder: Path, prefix: str = "") -> list[Path]:
    """Write the run's figures into ``folder`` as PNG files; returns the paths written.

    The figures are the paper's Figures 3a-3d (end-effector path, extra tasks, rover path,
    joint angles; in cm and degrees) and the rover's controls, named as in ``FIGURE_FILES``.
    The desired paths are dashed, drawn over the actual ones.

    Args:
        result: the run, as :func:`~roverarm_drake.run.simulation.simulate` returns it.
        folder: where to write (created if missing).
        prefix: put before each file name (for example ``"paper_"``).
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    written = []
    for key, figure in make_figures(result).items():
        path = folder / f"{prefix}{FIGURE_FILES[key]}"
        figure.savefig(path, dpi=110)
        written.append(path)
    return written


def plot_run_comparison(
    results: dict[str, SimulationResult], path: Path, title: str, limits: dict[str, float] | None = None
) -> Path:
    """Speed, steering angle, largest joint rate and smallest singular value of ``J`` of several runs.

    Args:
        results: label -> run.
        path: the PNG to write.
        title: the figure's title.
        limits: optional ``max_speed`` (m/s), ``max_steering_angle`` (rad), ``max_joint_rate`` (rad/s)
            drawn as dashed lines.
    """
    limits = limits or {}
    figure = Figure(figsize=(9, 6))
    axes = figure.subplots(2, 2, sharex=True).ravel()
    for k, (label, result) in enumerate(results.items()):
        command = result.signals["command"]
        t = result.times
        style = {"color": f"C{k}", "lw": 1.8, "label": label}
        axes[0].plot(t, command[:, 0] * CM, **style)
        axes[1].plot(t, np.degrees(command[:, 1]), **style)
        axes[2].plot(t, np.max(np.abs(command[:, 2:]), axis=1), **style)
        axes[3].plot(t, result.signals["singularity_measure"][:, 0], **style)
    for key, index, scale in (
        ("max_speed", 0, CM),
        ("max_steering_angle", 1, np.degrees(1.0)),
        ("max_joint_rate", 2, 1),
    ):
        if key in limits:
            for sign in (1, -1) if index < 2 else (1,):
                axes[index].axhline(sign * limits[key] * scale, color="k", ls="--", lw=1)
    labels = [
        "speed v (cm/s)",
        "steering angle gamma (deg)",
        "largest joint rate |thetadot_k| (rad/s)",
        "smallest singular value of J (SI units of J)",
    ]
    for ax, label in zip(axes, labels, strict=True):
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    for ax in axes[2:]:
        ax.set_xlabel("t (s)")
    axes[0].legend(fontsize=8)
    figure.suptitle(title, fontsize=10)
    figure.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(path, dpi=110)
    return path
