"""Meshcat: draw a diagram's SceneGraph, the desired end-effector path, and record animations.

Pass a Meshcat in (``pydrake.geometry.StartMeshcat()``), or, for an offline recording,
start one with :func:`start_quiet_meshcat`.
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
from pydrake.geometry import Meshcat, MeshcatParams, MeshcatVisualizer, MeshcatVisualizerParams, Rgba
from pydrake.systems.framework import DiagramBuilder, OutputPort
from pydrake.trajectories import Trajectory

from roverarm_drake.run.output_set import write_text_atomically

#: Where :func:`start_quiet_meshcat` listens: this machine's loopback alone (Meshcat's own default, ``*``,
#: is every interface).
MESHCAT_HOST = "127.0.0.1"
#: Meshcat path of the desired end-effector line.
DESIRED_PATH = "desired_end_effector_path"


def desired_path_points(
    trajectory: Trajectory, height: float, num_points: int = 101, height_row: int | None = None
) -> np.ndarray:
    """The desired end-effector path ``(x_e, y_e)`` at ``height``, shape (3, num_points) (m); with
    ``height_row``, its height is that row of the trajectory (a tip task with z)."""
    times = np.linspace(trajectory.start_time(), trajectory.end_time(), num_points)
    values = np.column_stack([trajectory.value(t)[:, 0] for t in times])
    z = values[height_row] if height_row is not None else np.full(num_points, height)
    return np.vstack([values[:2], z])


def add_meshcat_visualizer(
    builder: DiagramBuilder,
    query_object_port: OutputPort,
    meshcat: Meshcat,
    task_trajectory: Trajectory,
    line_height: float | None = None,
    height_row: int | None = None,
) -> MeshcatVisualizer:
    """Add a MeshcatVisualizer of the illustration geometry and draw the desired path as a line.

    Args:
        builder: the builder holding ``query_object_port``'s system.
        query_object_port: a SceneGraph's ``query`` output (or one exported from a plant block).
        meshcat: where to draw.
        task_trajectory: the desired task trajectory; its first two rows are the tip's path.
        line_height: height of the line (m), e.g. the arm's plane; on the ground when None.
        height_row: the trajectory's row of the tip's height (a tip task with z), which then sets the
            line's height instead.
    """
    meshcat.Delete()
    points = desired_path_points(task_trajectory, 0.001 if line_height is None else line_height, height_row=height_row)
    meshcat.SetLine(DESIRED_PATH, points, line_width=3.0, rgba=Rgba(0.85, 0.1, 0.1, 1.0))
    # Look at the motion from behind and above its start, close enough to see the rover (m).
    middle = points.mean(axis=1)
    span = max(float(np.ptp(points[0])), float(np.ptp(points[1])), 0.2)
    meshcat.SetCameraPose(middle + span * np.array([-0.9, -1.6, 1.3]), middle)
    params = MeshcatVisualizerParams()
    return MeshcatVisualizer.AddToBuilder(builder, query_object_port, meshcat, params)


def write_static_html(meshcat: Meshcat, path: Path) -> Path:
    """Write Meshcat's self-contained HTML (scene and recorded animation; no internet needed)."""
    path = Path(path)
    write_text_atomically(path, meshcat.StaticHtml())
    return path


def start_quiet_meshcat() -> Meshcat:
    """A Meshcat started without logging its URL: for a recording written with :func:`write_static_html`,
    whose server stops with the program, so nobody should open it. It listens on :data:`MESHCAT_HOST` alone.

    Meshcat logs its URL at INFO level through Drake's logger (``logging.getLogger("drake")``); the level
    is raised to WARNING while it starts, and restored.
    """
    drake_logger = logging.getLogger("drake")
    level = drake_logger.level
    drake_logger.setLevel(logging.WARNING)
    try:
        return Meshcat(MeshcatParams(host=MESHCAT_HOST))
    finally:
        drake_logger.setLevel(level)
