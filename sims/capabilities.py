"""Run the controller-capability scenarios and print their table (and draw their figures).

Run:  python sims/capabilities.py [--figures docs/figures] [--markdown docs/capabilities.md]

One row per capability: on-line task switching (phases.yaml), singularity
robustness (singularity_crossing*.yaml), limits by scaling and as a QP
(limits*.yaml), joint position limits (joint_limits.yaml), reverse driving
(reverse.yaml, both solvers), manipulability (manipulability.yaml), a differential
drive (diff_drive.yaml, turn_in_place.yaml), a holonomic base (omni.yaml). With
--markdown the table goes into that page's ``capabilities`` generated block, and
a second table, every shipped scenario as ``roverarm-drake simulate NAME`` runs it
(on the scenario's plant) with its exit status and verdict, into its ``outcomes``
block. The command line exits 0 exactly when ``SimulationResult.success`` holds, else 1.
"""

import argparse
import copy
import dataclasses
import math
from pathlib import Path

import numpy as np

from roverarm_drake.apps.doc_blocks import write_generated_block
from roverarm_drake.run.plotting import plot_figures, plot_run_comparison
from roverarm_drake.run.results import summarize
from roverarm_drake.run.simulation import simulate
from roverarm_drake.scenario.schema import load_scenario

SCENARIOS = Path(__file__).parent / "scenarios"


def format_table(rows: list[tuple[str, str, str, str]]) -> str:
    """The markdown table of ``(capability, scenario, figure, number)`` rows."""
    lines = ["| capability | scenario | figure | the number that proves it |", "|---|---|---|---|"]
    lines += [
        f"| {capability} | `{scenario}` | `{figure}` | {number} |" for capability, scenario, figure, number in rows
    ]
    return "\n".join(lines) + "\n"


def format_outcomes(results: dict) -> str:
    """The markdown table of every shipped scenario's run: plant, exit status of the CLI, the criterion the
    scenario states (``success``) and the verdict on it."""
    lines = ["| scenario | plant | exit status | success criterion | verdict |", "|---|---|---|---|---|"]
    for name, result in results.items():
        summary = summarize(result)
        if result.success and result.scenario.success.expect_stop is not None:
            verdict = f"success: {result.stop_reason.split(' at q = ')[0]}"
        elif result.success:
            final, held = summary["at_final_time"], result.scenario.success.held_short
            judged = [final["end_effector_error"]] + [
                abs(error)
                for name, error in zip(summary["extra_task_columns"], final["extra_task_errors"], strict=True)
                if error is not None and name not in held
            ]
            verdict = (
                f"success: largest error of a judged task {max(judged):.1e} m or rad at t = {result.final_time:g} s"
                + (
                    f" ({', '.join(held)} held short: {max(abs(e) for e in final['extra_task_errors']):.3g})"
                    if held
                    else ""
                )
            )
            if "multibody" in summary:
                slip = summary["multibody"]
                verdict += (
                    f", rear-axle slip {100 * slip['max_rear_axle_lateral_slip_ratio']:.3f} % "
                    f"(threshold {100 * slip['max_slip_ratio']:g} %)"
                )
        else:
            # The reason's first clause, without the configuration a singular stop appends.
            verdict = result.failure_reason.split("; ")[0].split(" at q = ")[0]
        criterion = summary["success_criterion"]
        lines.append(f"| `{name}` | {result.plant} | {0 if result.success else 1} | {criterion} | {verdict} |")
    return "\n".join(lines) + "\n"


RUNS: dict = {}


def run(name: str, solver: str | None = None, clamp_joints: bool = False):
    """Simulate a shipped scenario on its own plant, optionally with another solver (and the dls solver's joints
    clamped at their position limits); each as-is run once."""
    if solver is None and name in RUNS:
        return RUNS[name], summarize(RUNS[name])
    scenario = load_scenario(SCENARIOS / f"{name}.yaml")
    if solver is not None:
        scenario = copy.copy(scenario)
        scenario.controller = copy.copy(scenario.controller)
        scenario.controller.solver = solver
        if clamp_joints:
            scenario.limits = dataclasses.replace(scenario.limits, clamp_joints=True)
    result = simulate(scenario, name=name if solver is None else f"{name} ({solver})")
    if solver is None:
        RUNS[name] = result
    return result, summarize(result)


def run_shipped(name: str):
    """A shipped scenario as ``roverarm-drake simulate NAME`` runs it: on the scenario's own plant, as it stands."""
    return run(name)[0]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--figures", type=Path, help="also draw the figures into this folder")
    parser.add_argument("--markdown", type=Path, help="write the table into this page's generated block")
    arguments = parser.parse_args()
    rows = []

    phases, phases_summary = run("phases")
    errors = ", ".join(f"{p['at_phase_end']['max_abs_active_task_error']:.1e}" for p in phases_summary["phases"])
    rows.append(
        (
            "task and weight switches at 2 s and 4.5 s",
            "phases.yaml",
            "phases_fig3b_extra_tasks.png",
            f"largest active-task error at the end of each of the 3 phases: {errors}",
        )
    )

    damped, damped_summary = run("singularity_crossing")
    undamped, undamped_summary = run("singularity_crossing_undamped")
    rows.append(
        (
            "singularity robustness",
            "singularity_crossing.yaml, singularity_crossing_undamped.yaml",
            "singularity_crossing.png",
            f"largest joint rate {damped_summary['max_abs_joint_rate']:.2f} rad/s with the robust mode "
            f"(smallest singular value {damped_summary['min_singularity_measure']:.4f}; runs to its end, "
            f"E error at 2 s {damped_summary['at_final_time']['end_effector_error'] * 1e3:.1f} mm); "
            f"{undamped_summary['max_abs_joint_rate']:.1f} rad/s without, "
            f"{undamped_summary['stop_reason'].split(':')[0]}",
        )
    )

    paper, _ = run("paper")
    scaled, scaled_summary = run("limits")
    qp, qp_summary = run("limits_qp")
    for label, summary in (("limits, scaling (dls)", scaled_summary), ("limits, QP", qp_summary)):
        rows.append(
            (
                label,
                "limits.yaml" if "dls" in label else "limits_qp.yaml",
                "limits.png",
                f"largest abs gamma {math.degrees(summary['max_abs_steering_angle']):.2f} deg (limit 20), "
                f"abs v {summary['max_abs_speed']:.3f} m/s (limit 0.3), abs thetadot "
                f"{summary['max_abs_joint_rate']:.2f} rad/s (limit 4); E error at 3 s "
                f"{summary['at_final_time']['end_effector_error'] * 1e3:.1f} mm",
            )
        )

    limited_joints = {solver: run("joint_limits", solver) for solver in ("qp", "dls")}
    limited_joints["dls, joints clamped"] = run("joint_limits", "dls", clamp_joints=True)
    for solver, (result, summary) in limited_joints.items():
        final = summary["at_final_time"]
        rows.append(
            (
                f"joint position limits ({solver})",
                "joint_limits.yaml",
                "-",
                f"min theta_2 {result.signals['configuration'][:, 4].min():.6f} rad (limit 2.0); E error at 3 s "
                f"{final['end_effector_error'] * 1e3:.4f} mm; elbow error {final['extra_task_errors'][1]:.3f} rad "
                f"(the infeasible part); smallest scaling {summary['min_limit_scaling']:.2g}",
            )
        )

    reverse = {solver: run("reverse", solver) for solver in ("dls", "qp")}
    for solver, (result, summary) in reverse.items():
        rows.append(
            (
                f"reverse driving ({solver})",
                "reverse.yaml",
                "reverse_fig3c_rover_path.png",
                f"min v {result.signals['command'][:, 0].min():.3f} m/s, largest abs gamma "
                f"{summary['max_abs_steering_angle']:.4f} rad (limit 0.09), "
                f"{summary['speed_sign_changes']} sign changes of v, E error at 4 s "
                f"{summary['at_final_time']['end_effector_error'] * 1e3:.2f} mm",
            )
        )

    manipulability, manipulability_summary = run("manipulability")
    final = manipulability_summary["at_final_time"]
    theta_2 = math.degrees(manipulability.signals["configuration"][-1][4])
    rows.append(
        (
            "task library: manipulability by gradient projection",
            "manipulability.yaml",
            "manipulability_fig3b_extra_tasks.png",
            f"w = {final['task'][3]:.7f} m^2 at 5 s (maximum 0.01), elbow at {theta_2:.2f} deg, "
            f"E error {final['end_effector_error']:.1e} m",
        )
    )

    drives = {name: run(name) for name in ("diff_drive", "turn_in_place")}
    for name, what in (("diff_drive", "the paper's targets"), ("turn_in_place", "turning in place")):
        result, summary = drives[name]
        q = result.signals["configuration"]
        moved = float(np.max(np.linalg.norm(q[:, :2] - q[0, :2], axis=1)))
        rows.append(
            (
                f"differential drive (d = 0): {what}",
                f"{name}.yaml",
                f"{name}_fig3c_rover_path.png",
                f"E error at tau {summary['at_motion_end']['end_effector_error'] * 1e3:.5f} mm, largest abs axle "
                f"lateral speed {summary['max_abs_rear_axle_lateral_speed']:.1e} m/s, "
                f"heading {math.degrees(q[-1, 2]):.1f} deg, P moved at most {moved * 1e2:.2f} cm, "
                f"largest abs wheel speed {summary['max_abs_wheel_speed']:.2f} rad/s",
            )
        )

    omni, omni_summary = run("omni")
    q = omni.signals["configuration"]
    rows.append(
        (
            "holonomic base (`!Omnidirectional`): the paper's targets",
            "omni.yaml",
            "omni_fig3c_rover_path.png",
            f"E error at tau {omni_summary['at_motion_end']['end_effector_error'] * 1e3:.5f} mm, largest distance "
            f"from the straight line {omni_summary['max_path_deviation_from_straight_line'] * 1e3:.5f} mm, "
            f"heading {math.degrees(q[-1, 2]):.1f} deg, largest abs sideways speed of P "
            f"{np.max(np.abs(omni.signals['command'][:, 1])):.3f} m/s",
        )
    )

    table = format_table(rows)
    print(table, end="")
    outcomes = format_outcomes({path.stem: run_shipped(path.stem) for path in sorted(SCENARIOS.glob("*.yaml"))})
    print(outcomes, end="")
    if arguments.markdown:
        print(f"wrote the table into {write_generated_block(arguments.markdown, 'capabilities', table)}")
        print(f"wrote the outcomes into {write_generated_block(arguments.markdown, 'outcomes', outcomes)}")

    if arguments.figures:
        plot_figures(phases, arguments.figures, prefix="phases_")
        plot_figures(reverse["dls"][0], arguments.figures, prefix="reverse_")
        plot_figures(manipulability, arguments.figures, prefix="manipulability_")
        for name, (result, _) in drives.items():
            plot_figures(result, arguments.figures, prefix=f"{name}_")
        plot_figures(omni, arguments.figures, prefix="omni_")
        plot_run_comparison(
            {"robust mode": damped, "W_v = 0 (stops)": undamped},
            arguments.figures / "singularity_crossing.png",
            "Singularity crossing",
        )
        plot_run_comparison(
            {"no limits (paper)": paper, "scaling": scaled, "QP": qp},
            arguments.figures / "limits.png",
            "Limits",
            {"max_speed": 0.3, "max_steering_angle": math.radians(20), "max_joint_rate": 4.0},
        )


if __name__ == "__main__":
    main()
