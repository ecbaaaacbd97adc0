"""Why the fixed-task reaching study reaches half of its tasks and the tip-only one nearly all: one figure.

Run:  python sims/tip_only_figure.py [--sample 9] [--out docs/figures/sweep_reaching_planar_why.png]

One task of sims/sweeps/reaching_planar.yaml (the same rover and start) under its fixed_tasks and tip_only
variants, drawn in the plane: the rover (R to P) at the start and at the end, P's path and the tip's. With
the heading and every elbow angle prescribed, ``J`` is square; only the rover's travel along its axis and
the first joint move the tip, and where the tip crosses the rover's lateral axis through P both move it
along the rover's axis only: ``det J = 0`` and the run stops (a cross). With the tip's target
alone, the soft tasks spend the rest of the coordinates: the rover turns toward the target and drives, and
the tip reaches it (a dot).
"""

import argparse
import logging
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from roverarm_drake.apps.study.runner import reach_watch
from roverarm_drake.apps.study.sampling import run_scenario_text
from roverarm_drake.apps.study.spec import load_spec
from roverarm_drake.run.simulation import simulate
from roverarm_drake.scenario.schema import parse_scenario

ROOT = Path(__file__).resolve().parents[1]


def draw_rover(axis, q: np.ndarray, rover_length: float, style: str, label: str | None = None) -> None:
    """The rover's axis from R to P at configuration ``q`` (m)."""
    x, y, heading = q[:3]
    axis.plot(
        [x - rover_length * np.cos(heading), x], [y - rover_length * np.sin(heading), y], style, lw=3, label=label
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sample", type=int, default=9, help="the task of the study to draw")
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "figures" / "sweep_reaching_planar_why.png")
    arguments = parser.parse_args()
    logging.getLogger("drake").setLevel(logging.WARNING)
    spec = load_spec(ROOT / "sims" / "sweeps" / "reaching_planar.yaml")
    figure = Figure(figsize=(9.0, 4.2))
    axes = figure.subplots(1, 2)
    for axis, variant in zip(axes, ("fixed_tasks", "tip_only"), strict=True):
        scenario = parse_scenario(run_scenario_text(spec, arguments.sample, variant)[0])
        watch = reach_watch(spec, scenario)
        result = simulate(scenario, name="why", plant="kinematic", max_steps=spec.max_steps, watch=watch)
        q, tip = result.signals["configuration"], result.signals["end_effector_position"]
        length = scenario.drive.rover_length
        draw_rover(axis, q[0], length, "k-", "rover at the start (R to P)")
        draw_rover(axis, q[-1], length, "-", "rover at the end")
        axis.plot(q[:, 0], q[:, 1], "C0-", lw=1, label="P")
        axis.plot(tip[:, 0], tip[:, 1], "C1-", lw=1, label="tip")
        start, target = result.signals["desired_task"][0, :2], np.asarray(scenario.motion.end_effector_target[:2])
        axis.plot([start[0], target[0]], [start[1], target[1]], "C1:", lw=1, label="tip's straight line")
        reached = watch is not None and watch.ended == "held"
        axis.plot(*tip[-1], "o" if reached else "x", color="C3", ms=7, label="reached" if reached else "stopped")
        axis.plot(*target, "*", color="C2", ms=10, label="target")
        why = "reached" if reached else (result.stop_reason or "").split(": ", 1)[-1].split(" (")[0]
        axis.set_title(f"{variant}: {why} at t = {result.final_time:.2f} s", fontsize=9)
        axis.set_aspect("equal", adjustable="datalim")
        axis.set_xlabel("x (m)")
        axis.grid(True, alpha=0.3)
    axes[0].set_ylabel("y (m)")
    axes[1].legend(fontsize=7, loc="best")
    figure.tight_layout()
    arguments.out.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(arguments.out, dpi=110)
    print(f"wrote {arguments.out}")


if __name__ == "__main__":
    main()
