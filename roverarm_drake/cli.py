"""The ``roverarm-drake`` command line: ``simulate``, ``compare``, ``model``, ``diagrams`` and ``bench``.

Exit status: 0 on success, 1 when a simulation stopped early (its outputs are
still written, the reason is in ``summary.json``), 2 on bad input (one line
on stderr naming the field; nothing is written).
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from collections.abc import Sequence
from pathlib import Path

from roverarm_drake.bench import BenchSettings, run_benchmark
from roverarm_drake.builders import make_kinematic_diagram
from roverarm_drake.graphs import export_diagram_graph, graphviz_available
from roverarm_drake.multibody.diagram import make_multibody_diagram
from roverarm_drake.multibody.plant import check_multibody_scenario, make_multibody_plant
from roverarm_drake.results import summarize, write_diagnostics_csv, write_summary_json, write_trajectory_csv
from roverarm_drake.scenario import (
    Scenario,
    ScenarioError,
    builtin_scenario_names,
    load_scenario,
    resolve_scenario_path,
)
from roverarm_drake.simulation import SimulationResult, simulate
from roverarm_drake.study.cli import add_sweep_parser

#: Plants the CLI can simulate, and the builder of each diagram.
PLANTS = {"kinematic": make_kinematic_diagram, "multibody": make_multibody_diagram}


class UsageError(Exception):
    """Bad input found by the CLI itself (not the scenario)."""


def _output_folder(path: str, option: str = "--out") -> Path:
    """The folder, created if missing and checked writable before anything runs."""
    folder = Path(path)
    if folder.exists() and not folder.is_dir():
        raise UsageError(f"{option}: {path!r} exists and is not a folder")
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise UsageError(f"{option}: cannot create the folder {path!r}: {error.strerror}") from None
    if not os.access(folder, os.W_OK):
        raise UsageError(f"{option}: the folder {path!r} is not writable")
    return folder


def _scenario_name(name_or_path: str) -> str:
    return resolve_scenario_path(name_or_path).stem


def _print_summary(summary: dict, folder: Path) -> None:
    def mm(value: float | None) -> str:
        return "n/a" if value is None else f"{value * 1e3:.6f} mm"

    motion_end, final = summary["at_motion_end"], summary["at_final_time"]
    multibody = summary.get("multibody")
    stepping = (
        f"{multibody['discrete_contact_approximation']}, {multibody['time_step'] * 1e3:g} ms step"
        if multibody
        else summary["integration_scheme"]
    )
    lines = [
        f"scenario {summary['scenario']} ({summary['plant']} plant, {stepping}): "
        + ("success" if summary["success"] else f"FAILED, {summary['failure_reason']}"),
        f"  end-effector error at t = tau: {mm(motion_end and motion_end['end_effector_error'])}, "
        f"at t = {summary['final_time']:g} s: {mm(final['end_effector_error'])}",
        f"  largest distance from the straight line: {mm(summary['max_path_deviation_from_straight_line'])}",
        f"  largest |non-holonomic residual|: {summary['max_abs_nonholonomic_residual']:.3g} m/s, "
        f"largest |rear-axle lateral speed|: {summary['max_abs_rear_axle_lateral_speed']:.3g} m/s",
        f"  wall time {summary['wall_time']:.3f} s ({summary['real_time_factor']:.1f}x real time), "
        f"{summary['num_steps']} steps",
    ]
    if multibody:
        ratio = multibody["max_rear_axle_lateral_slip_ratio"]
        lines.append(
            f"  rear-axle lateral / forward speed after 0.1 s: {'n/a' if ratio is None else f'{ratio:.3%}'}, "
            f"largest chassis tilt {multibody['max_abs_chassis_tilt']:.3g} rad"
        )
    lines.append(f"  outputs in {folder}")
    print("\n".join(lines))


def _check_duration(duration: float | None) -> None:
    if duration is not None and not (math.isfinite(duration) and duration > 0):
        raise UsageError(f"--duration: must be a finite number > 0 s, got {duration}")


def _run_plant(
    scenario: Scenario, name: str, plant: str, duration: float | None, html: Path | None = None
) -> SimulationResult:
    """Simulate on one plant; with ``html``, record the run in Meshcat and write it as one HTML file."""
    if html is None:
        return simulate(scenario, name=name, plant=plant, duration=duration, make_diagram=PLANTS[plant])
    # Local imports: Meshcat is only started for --html.
    from pydrake.geometry import StartMeshcat

    from roverarm_drake.visualization import write_static_html

    meshcat = StartMeshcat()
    built = []

    def make_recorded_diagram(scenario: Scenario):
        built.append(make_multibody_diagram(scenario, meshcat=meshcat))
        built[-1].visualizer.StartRecording()
        return built[-1]

    result = simulate(scenario, name=name, plant=plant, duration=duration, make_diagram=make_recorded_diagram)
    visualizer = built[-1].visualizer
    visualizer.StopRecording()
    visualizer.PublishRecording()
    write_static_html(meshcat, html)
    return result


def _write_outputs(result: SimulationResult, folder: Path, figures: bool) -> dict:
    folder.mkdir(parents=True, exist_ok=True)
    write_trajectory_csv(result, folder / "trajectory.csv")
    write_diagnostics_csv(result, folder / "diagnostics.csv")
    summary = summarize(result)
    write_summary_json(summary, folder / "summary.json")
    if figures:
        # Local import: matplotlib is only needed when figures are drawn.
        from roverarm_drake.plotting import plot_figures

        plot_figures(result, folder)
    export_diagram_graph(result.diagram, folder / "diagram")
    _print_summary(summary, folder)
    return summary


def _command_simulate(arguments: argparse.Namespace) -> int:
    scenario = load_scenario(arguments.scenario)
    name = _scenario_name(arguments.scenario)
    _check_duration(arguments.duration)
    html = Path(arguments.html) if arguments.html else None
    if html is not None:
        if arguments.plant != "multibody":
            raise UsageError("--html: needs --plant multibody (the kinematic plant has no geometry to draw)")
        if html.exists() and html.is_dir():
            raise UsageError(f"--html: {arguments.html!r} is a folder, expected a file name")
    if arguments.plant == "multibody":
        check_multibody_scenario(scenario)
    folder = _output_folder(arguments.out)
    if html is not None:
        _output_folder(str(html.parent), "--html")
    result = _run_plant(scenario, name, arguments.plant, arguments.duration, html)
    _write_outputs(result, folder, not arguments.no_figures)
    if html is not None:
        print(f"  animation in {html}")
    if not result.success:
        print(f"roverarm-drake: simulation stopped early: {result.failure_reason}", file=sys.stderr)
        return 1
    return 0


def _command_compare(arguments: argparse.Namespace) -> int:
    # Local import: matplotlib is only needed here.
    from roverarm_drake.comparison import comparison_table, plot_comparison

    scenario = load_scenario(arguments.scenario)
    name = _scenario_name(arguments.scenario)
    _check_duration(arguments.duration)
    check_multibody_scenario(scenario)
    folder = _output_folder(arguments.out)
    results = {plant: _run_plant(scenario, name, plant, arguments.duration) for plant in PLANTS}
    summaries = {plant: _write_outputs(result, folder / plant, False) for plant, result in results.items()}
    figure = plot_comparison(results, folder / "comparison.png")
    table = comparison_table(summaries)
    (folder / "comparison.md").write_text(f"# {name}: kinematic and multibody plants\n\n{table}")
    print(table + f"wrote {figure} and {folder / 'comparison.md'}")
    failed = [f"{plant}: {result.failure_reason}" for plant, result in results.items() if not result.success]
    if failed:
        print(f"roverarm-drake: simulation stopped early: {'; '.join(failed)}", file=sys.stderr)
        return 1
    return 0


def _command_model(arguments: argparse.Namespace) -> int:
    # Local import: only this command prints the model.
    from roverarm_drake.multibody.model import ground_sdf, rover_arm_sdf

    scenario = load_scenario(arguments.scenario)
    check_multibody_scenario(scenario)
    text = rover_arm_sdf(scenario.geometry, scenario.multibody)
    if arguments.ground:
        text = ground_sdf(scenario.multibody)
    if arguments.out is None:
        sys.stdout.write(text)
        return 0
    path = Path(arguments.out)
    if path.is_dir():
        raise UsageError(f"--out: {arguments.out!r} is a folder, expected a file name")
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    print(f"wrote {path}")
    return 0


def _command_diagrams(arguments: argparse.Namespace) -> int:
    folder = _output_folder(arguments.out)
    scenario = load_scenario("paper")
    for plant, make_diagram in PLANTS.items():
        for path in export_diagram_graph(make_diagram(scenario).diagram, folder / f"{plant}_diagram"):
            print(f"wrote {path}")
    # Inside the multibody plant block: MultibodyPlant, SceneGraph, set-points and measurement.
    for path in export_diagram_graph(make_multibody_plant(scenario).diagram, folder / "multibody_plant_block"):
        print(f"wrote {path}")
    if not graphviz_available():
        print("Graphviz 'dot' is not installed: wrote .dot files only (apt-get install graphviz for .svg)")
    return 0


def _command_bench(arguments: argparse.Namespace) -> int:
    folder = _output_folder(arguments.out)
    settings = BenchSettings.quick_settings() if arguments.quick else BenchSettings()
    # Local import: the report draws with matplotlib.
    from roverarm_drake.bench_report import JSON_NAME, PLOT_NAME, write_report

    data = run_benchmark(settings, progress=lambda message: print(message, file=sys.stderr, flush=True))
    print(write_report(data, folder))
    print(f"wrote {folder / JSON_NAME} and {folder / PLOT_NAME}")
    return 0


def make_parser() -> argparse.ArgumentParser:
    """The argument parser of ``roverarm-drake``."""
    parser = argparse.ArgumentParser(
        prog="roverarm-drake", description="Configuration control of rover-mounted manipulators on Drake."
    )
    commands = parser.add_subparsers(dest="command", required=True)
    sim = commands.add_parser("simulate", help="simulate a scenario and write its outputs")
    sim.add_argument(
        "scenario", help=f"a scenario YAML file, or a built-in name ({', '.join(builtin_scenario_names())})"
    )
    sim.add_argument("--out", required=True, help="output folder (created if missing)")
    sim.add_argument("--plant", choices=sorted(PLANTS), default="kinematic", help="which plant to drive")
    sim.add_argument("--duration", type=float, help="simulated time (s); default: the scenario's")
    sim.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    sim.add_argument(
        "--html", metavar="FILE", help="record the run in Meshcat into a self-contained HTML animation (multibody)"
    )
    sim.set_defaults(run=_command_simulate)
    compare = commands.add_parser("compare", help="run both plants and plot them over each other")
    compare.add_argument("scenario", help="a scenario YAML file, or a built-in name")
    compare.add_argument("--out", required=True, help="output folder: kinematic/, multibody/, comparison.png, .md")
    compare.add_argument("--duration", type=float, help="simulated time (s); default: the scenario's")
    compare.set_defaults(run=_command_compare)
    model = commands.add_parser("model", help="write the multibody rover's SDFormat model of a scenario")
    model.add_argument("scenario", help="a scenario YAML file, or a built-in name")
    model.add_argument("--out", help="output file (default: standard output)")
    model.add_argument("--ground", action="store_true", help="the ground's model instead of the rover's")
    model.set_defaults(run=_command_model)
    graphs = commands.add_parser("diagrams", help="write the block diagrams' graphs (.dot, and .svg with Graphviz)")
    graphs.add_argument("--out", default="diagrams", help="output folder (default: diagrams)")
    graphs.set_defaults(run=_command_diagrams)
    bench = commands.add_parser("bench", help="measure the controller, the diagram and simulations; write bench.json")
    bench.add_argument("--out", required=True, help="output folder (created if missing)")
    bench.add_argument("--quick", action="store_true", help="few repeats and a tiny sweep (for tests, not numbers)")
    bench.set_defaults(run=_command_bench)
    add_sweep_parser(commands)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit status."""
    arguments = make_parser().parse_args(argv)
    try:
        return arguments.run(arguments)
    except (ScenarioError, UsageError) as error:
        print(f"roverarm-drake: error: {error}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
