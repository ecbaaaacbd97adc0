"""The ``roverarm-drake`` command line: ``simulate``, ``compare``, ``model``, ``diagrams`` and ``bench``.

Exit status: 0 when every run is a success (completed, targets reached and, on
the multibody plant, slip within ``multibody.max_slip_ratio``); 1 when a run is
not (its outputs are still written, the reason is in ``summary.json`` and on
stdout); 2 on bad input or an output that cannot be written (one line on stderr
naming the field, argument or path; nothing is written); 130 after SIGINT or
SIGTERM (the run stops at its next step, what was computed is written and marked
``interrupted`` in ``summary.json``).

The files of a command are written as one set (:mod:`roverarm_drake.run.output_set`):
staged inside ``--out``, moved in together, ``run.json`` listing them written last.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import typing
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

import roverarm_drake
from roverarm_drake.apps.study.cli import add_sweep_parser, run_sweep_command
from roverarm_drake.multibody.bases import has_multibody_rover
from roverarm_drake.multibody.diagram import make_multibody_diagram
from roverarm_drake.multibody.obstacles import check_multibody_obstacles
from roverarm_drake.multibody.plant import check_multibody_scenario, make_multibody_plant
from roverarm_drake.run.graphs import export_diagram_graph
from roverarm_drake.run.output_set import MANIFEST_NAME, OutputError, OutputSet, write_text_atomically
from roverarm_drake.run.plan import make_control_plan
from roverarm_drake.run.results import (
    FIGURE_FILES,
    RUN_FILES,
    summarize,
    write_diagnostics_csv,
    write_summary_json,
    write_trajectory_csv,
)
from roverarm_drake.run.run_control import INTERRUPTED_EXIT_STATUS, Interrupted, RunControl, stop_on_signals
from roverarm_drake.run.simulation import PLANTS, SimulationResult, simulate
from roverarm_drake.scenario.safe_yaml import one_line, shown
from roverarm_drake.scenario.schema import (
    Scenario,
    ScenarioError,
    builtin_scenario_names,
    check_run_cost,
    load_scenario,
    looks_like_a_path,
    resolve_scenario_path,
)


class UsageError(Exception):
    """Bad input found by the CLI itself (not the scenario)."""


#: Wall-clock seconds after which a run prints its progress on stderr.
PROGRESS_AFTER = 5.0


def _warn(message: str) -> None:
    print(f"roverarm-drake: {message}", file=sys.stderr, flush=True)


#: The messages :func:`_warn_once` printed in this command (cleared by :func:`main`).
_SAID: set[str] = set()


def _warn_once(message: str) -> None:
    """:func:`_warn`, once per command for each message (a missing Graphviz, for every graph)."""
    if message not in _SAID:
        _SAID.add(message)
        _warn(message)


def _load(name_or_path: str, say: Callable[[str], object] = print) -> tuple[Scenario, str]:
    """The scenario and its name; ``say`` tells when a built-in name hides a file or folder here."""
    path = resolve_scenario_path(name_or_path)
    if not looks_like_a_path(name_or_path) and os.path.lexists(name_or_path):
        say(f"scenario: the built-in {name_or_path!r} (./{name_or_path} names the one in this folder)")
    try:
        scenario = load_scenario(path)
        make_control_plan(scenario)  # the planning step's checks (a singular start) refuse at load too
    except ScenarioError:
        raise
    except Exception as error:  # last resort: every known bad input has its own message
        raise ScenarioError(f"scenario: cannot be loaded: {type(error).__name__}: {one_line(error, 160)}") from None
    return scenario, path.stem


def _check_output_file(path: str, option: str, out: str | None = None) -> Path:
    """An output file name: not empty, not a folder, in a folder that exists (or inside the output
    folder ``out``, which its set creates)."""
    if path == "":
        raise UsageError(f"{option}: must not be empty (give a file name)")
    file = Path(path)
    try:
        if file.is_dir():
            raise UsageError(f"{option}: {shown(path)} is a folder, expected a file name")
        if file.exists() and not file.is_file():
            raise UsageError(f"{option}: {shown(path)} is not a regular file (a device, FIFO or socket)")
        for parent in file.parents:
            if parent.exists():
                if not parent.is_dir():
                    raise UsageError(f"{option}: {shown(str(parent))} is not a folder")
                break
        if not file.parent.is_dir() and (out is None or _relative_inside(file, Path(out)) is None):
            raise UsageError(f"{option}: the folder {shown(str(file.parent))} does not exist; create it first")
    except OSError as error:
        raise UsageError(f"{option}: cannot write {shown(path)}: {error.strerror}") from None
    return file


def _write_file(path: Path, text: str, option: str) -> None:
    try:
        write_text_atomically(path, text)
    except OSError as error:
        raise OutputError(f"{option}: cannot write {shown(str(error.filename or path))}: {error.strerror}") from None


def _print_summary(summary: dict, folder: Path) -> None:
    def mm(value: float | None) -> str:
        if value is None:
            return "n/a"
        return f"{value * 1e3:.6f} mm" if abs(value) < 1e3 else f"{value * 1e3:.3e} mm"

    def phase_note(key: str) -> str:
        phase, count = summary[f"{key}_phase"], len(summary["phases"])
        if count < 2 or phase is None:
            return ""
        return f" (phase {phase} of {count}, each against its own line and target)"

    motion_end, final = summary["at_motion_end"], summary["at_final_time"]
    multibody = summary.get("multibody")
    stepping = (
        f"{multibody['discrete_contact_approximation']}, {multibody['time_step'] * 1e3:g} ms step"
        if multibody
        else summary["integration_scheme"]
    )
    factor = summary["real_time_factor"]
    lines = [
        f"scenario {summary['scenario']} ({summary['plant']} plant, {stepping}): "
        + ("success" if summary["success"] else f"FAILED, {summary['failure_reason']}"),
        f"  success criterion: {summary['success_criterion']}",
        f"  end-effector error at t = tau: {mm(motion_end and motion_end['end_effector_error'])}, "
        f"at t = {summary['final_time']:g} s: {mm(final and final['end_effector_error'])}",
        f"  end-effector error 1 s after the motion: {mm(summary['end_effector_error_1s_after_motion'])}"
        + phase_note("end_effector_error_1s_after_motion"),
        f"  largest distance from the straight line: {mm(summary['max_path_deviation_from_straight_line'])}"
        + phase_note("max_path_deviation_from_straight_line"),
        f"  largest |non-holonomic residual|: {_number(summary['max_abs_nonholonomic_residual'])} m/s, "
        f"largest |rear-axle lateral speed|: {_number(summary['max_abs_rear_axle_lateral_speed'])} m/s",
        f"  wall time {summary['wall_time']:.3f} s ("
        + ("real-time factor n/a" if factor is None else f"{factor:.1f}x real time")
        + f"), {summary['num_steps']} steps",
    ]
    if multibody:
        ratio = multibody["max_rear_axle_lateral_slip_ratio"]
        lines.append(
            f"  rear-axle lateral / forward speed after 0.1 s: {'n/a' if ratio is None else f'{ratio:.3%}'} "
            f"(threshold {multibody['max_slip_ratio']:.3%}), "
            f"largest chassis tilt {_number(multibody['max_abs_chassis_tilt'])} rad"
        )
    if not summary["completed"]:
        lines.append(f"  stopped early: {summary['stop_reason']}")
    if not summary["targets_reached"]:
        lines.append(f"  targets not reached (tolerance {summary['target_tolerance']:g} m or rad):")
        lines.extend(f"    - {reason}" for reason in summary["why_targets_not_reached"])
    lines.append(f"  outputs in {folder}")
    print("\n".join(lines))


def _number(value: float | None) -> str:
    return "n/a" if value is None else f"{value:.3g}"


def _note_unsampled_controller(scenario: Scenario) -> None:
    """One line on stderr when a multibody run will solve the controller at every plant step."""
    if scenario.controller.sample_period is None:
        print(
            "roverarm-drake: note: no controller.sample_period, so the controller is solved at every plant step "
            f"({scenario.multibody.time_step:g} s), which makes the run slower; e.g. controller.sample_period: 0.01",
            file=sys.stderr,
        )


def _check_duration(duration: float | None, scenario: Scenario) -> None:
    if duration is None:
        return
    if not (math.isfinite(duration) and duration > 0):
        raise UsageError(f"--duration: must be a finite number > 0 s, got {duration}")
    check_run_cost(scenario, duration, "--duration")


def _run_plant(
    scenario: Scenario,
    name: str,
    plant: str,
    duration: float | None,
    control: RunControl,
    html: Path | None = None,
) -> tuple[SimulationResult, str | None]:
    """Simulate on one plant; with ``html``, record the run in Meshcat and return the HTML too."""
    if html is None:
        try:
            result = simulate(scenario, name=name, plant=plant, duration=duration, control=control)
        except (RuntimeError, ValueError, ArithmeticError) as error:
            # Last resort: a run that fails returns its reason; raising means the diagram could not be built.
            raise ScenarioError(f"scenario: cannot be simulated: {one_line(error, 200)}") from None
        return result, None
    # Local import: Meshcat is only started for --html (without printing a URL that dies with the run).
    from roverarm_drake.run.visualization import start_quiet_meshcat

    meshcat = start_quiet_meshcat()
    built = []

    def make_recorded_diagram(scenario: Scenario):
        built.append(make_multibody_diagram(scenario, meshcat=meshcat))
        built[-1].visualizer.StartRecording()
        return built[-1]

    result = simulate(
        scenario, name=name, plant=plant, duration=duration, make_diagram=make_recorded_diagram, control=control
    )
    visualizer = built[-1].visualizer
    visualizer.StopRecording()
    visualizer.PublishRecording()
    return result, meshcat.StaticHtml()


def _write_outputs(result: SimulationResult, output: OutputSet, folder: str, figures: bool) -> dict:
    """Stage a run's files in ``output`` under ``folder`` ("" for the top); returns the summary."""
    trajectory, diagnostics, summary_file, graph, _ = RUN_FILES
    stage = output.path(Path(folder) / summary_file).parent
    write_trajectory_csv(result, stage / trajectory)
    write_diagnostics_csv(result, stage / diagnostics)
    summary = summarize(result)
    summary["interrupted"] = result.interrupted
    write_summary_json(summary, stage / summary_file)
    if figures:
        # Local import: matplotlib is only needed when figures are drawn.
        from roverarm_drake.run.plotting import plot_figures

        try:
            with np.errstate(all="ignore"):
                plot_figures(result, stage)
        except OSError:
            raise
        except Exception as error:  # a figure that cannot be drawn must not cost the data
            _warn(f"figures skipped: {type(error).__name__}: {one_line(error, 160)}")
    export_diagram_graph(result.diagram, (stage / graph).with_suffix(""), on_error=_warn_once)
    return summary


def _relative_inside(path: Path, folder: Path) -> Path | None:
    """``path`` relative to ``folder`` when it lies inside it, else None."""
    try:
        return path.resolve().relative_to(folder.resolve())
    except (ValueError, OSError):
        return None


def _interrupted(control: RunControl, folder: Path | None) -> int:
    if folder is None:
        _warn(f"{control.stop_reason} before the run started; nothing written")
    else:
        _warn(f"{control.stop_reason}: wrote what was computed so far to {folder} (marked interrupted)")
    return INTERRUPTED_EXIT_STATUS


def _command_simulate(arguments: argparse.Namespace, control: RunControl) -> int:
    scenario, name = _load(arguments.scenario)
    _check_duration(arguments.duration, scenario)
    plant = arguments.plant or scenario.plant  # the scenario's plant unless --plant says otherwise
    html = _check_output_file(arguments.html, "--html", arguments.out) if arguments.html is not None else None
    if html is not None and plant != "multibody":
        raise UsageError("--html: needs the multibody plant (the kinematic plant has no geometry to draw)")
    inside = _relative_inside(html, Path(arguments.out)) if html is not None else None
    if inside is not None and inside.as_posix() in {*RUN_FILES, *FIGURE_FILES.values(), MANIFEST_NAME}:
        own = inside.as_posix()
        raise UsageError(f"--html: {shown(str(html))} is the run's own {own}, a file of the run's own set in --out")
    if plant == "multibody":
        check_multibody_obstacles(scenario)
        check_multibody_scenario(scenario)
    with OutputSet(arguments.out) as output:
        if control.stop_requested:
            return _interrupted(control, None)
        if plant == "multibody":
            _note_unsampled_controller(scenario)  # once every input is known to be good
        result, page = _run_plant(scenario, name, plant, arguments.duration, control, html)
        summary = _write_outputs(result, output, "", not arguments.no_figures)
        inside = _relative_inside(html, output.folder) if html is not None else None
        if page is not None and inside is not None:
            write_text_atomically(output.path(inside), page)  # part of the set
        info = {"command": "simulate", "scenario": name, "plant": plant, "interrupted": result.interrupted}
        output.commit(info)
        if page is not None and inside is None:
            _write_file(html, page, "--html")
    if control.stop_requested:
        return _interrupted(control, output.folder)
    _print_summary(summary, output.folder)
    if html is not None:
        print(f"  animation in {html}")
    if not result.success:
        print(f"roverarm-drake: {name} on the {result.plant} plant: {result.failure_reason}", file=sys.stderr)
        return 1
    return 0


def _command_compare(arguments: argparse.Namespace, control: RunControl) -> int:
    # Local import: matplotlib is only needed here.
    from roverarm_drake.run.comparison import comparison_table, plot_comparison

    scenario, name = _load(arguments.scenario)
    _check_duration(arguments.duration, scenario)
    check_multibody_obstacles(scenario)
    check_multibody_scenario(scenario)
    with OutputSet(arguments.out) as output:
        _note_unsampled_controller(scenario)  # once every input is known to be good
        results = {}
        for plant in PLANTS:
            if control.stop_requested:
                break
            results[plant], _ = _run_plant(scenario, name, plant, arguments.duration, control)
        summaries = {plant: _write_outputs(result, output, plant, False) for plant, result in results.items()}
        if results:
            plot_comparison(results, output.path("comparison.png"))
            table = comparison_table(summaries) if len(results) == len(PLANTS) else ""
            if table:
                write_text_atomically(
                    output.path("comparison.md"), f"# {name}: kinematic and multibody plants\n\n{table}"
                )
        output.commit({"command": "compare", "scenario": name, "interrupted": control.stop_requested})
    folder = output.folder
    if control.stop_requested:
        return _interrupted(control, folder)
    print(table + f"wrote {folder / 'comparison.png'} and {folder / 'comparison.md'}")
    failed = [f"{plant}: {result.failure_reason}" for plant, result in results.items() if not result.success]
    if failed:
        print(f"roverarm-drake: not a success: {'; '.join(failed)}", file=sys.stderr)
        return 1
    return 0


def _command_model(arguments: argparse.Namespace, control: RunControl) -> int:
    # Local import: only this command prints the model.
    from roverarm_drake.multibody.model import ground_sdf, rover_arm_sdf

    scenario, _ = _load(arguments.scenario, print if arguments.out is not None else _warn)
    check_multibody_scenario(scenario)
    path = _check_output_file(arguments.out, "--out") if arguments.out is not None else None
    text = rover_arm_sdf(scenario.geometry, scenario.multibody)
    if arguments.ground:
        text = ground_sdf(scenario.multibody)
    if path is None:
        sys.stdout.write(text)
        return 0
    _write_file(path, text, "--out")
    print(f"wrote {path}")
    return 0


#: The diagrams of each drive: scenario -> prefix of its graphs' names (the paper's car-like rover has none).
DIAGRAM_SCENARIOS = {"paper": "", "diff_drive_multibody": "diff_drive_", "omni": "omni_"}


def _command_diagrams(arguments: argparse.Namespace, control: RunControl) -> int:
    scenario = load_scenario("paper")
    with OutputSet(arguments.out) as output:
        for name, prefix in DIAGRAM_SCENARIOS.items():
            drive_scenario = load_scenario(name)
            for plant, make_diagram in PLANTS.items():
                if plant == "multibody" and not has_multibody_rover(drive_scenario.drive):
                    continue
                diagram = make_diagram(drive_scenario).diagram
                export_diagram_graph(diagram, output.path(f"{prefix}{plant}_diagram"), on_error=_warn_once)
        # Inside the multibody plant block: MultibodyPlant, SceneGraph, set-points and measurement.
        plant_block = make_multibody_plant(scenario).diagram
        export_diagram_graph(plant_block, output.path("multibody_plant_block"), on_error=_warn_once)
        written = output.commit({"command": "diagrams"})
    for path in written[:-1]:
        print(f"wrote {path}")
    return 0


def _command_bench(arguments: argparse.Namespace, control: RunControl) -> int:
    # Local imports: the benchmark starts Dask, and the report draws with matplotlib.
    from roverarm_drake.apps.bench import BenchSettings, run_benchmark
    from roverarm_drake.apps.bench_report import BLOCK_NAME, JSON_NAME, PLOT_NAME, write_markdown_page, write_report
    from roverarm_drake.apps.doc_blocks import check_page_has_block

    if arguments.markdown is not None:
        try:
            check_page_has_block(Path(arguments.markdown), BLOCK_NAME)
        except ValueError as error:
            raise UsageError(f"--markdown: {error}") from None
    settings = BenchSettings.quick_settings() if arguments.quick else BenchSettings()

    with OutputSet(arguments.out) as output:
        measured: dict = {}
        try:
            with stop_on_signals(control, raise_at_once=True):
                if control.stop_requested:
                    return _interrupted(control, None)
                data = run_benchmark(settings, progress=_warn_progress, collected=measured)
        except Interrupted:
            measured.update(interrupted=True, interrupted_reason=control.stop_reason)
            _write_file(output.path(JSON_NAME), json.dumps(measured, indent=2, allow_nan=False) + "\n", "--out")
            output.commit({"command": "bench", "interrupted": True})
            return _interrupted(control, output.folder)
        tables = write_report(data, output.staging)
        output.commit({"command": "bench", "interrupted": False})
    print(tables)
    print(f"wrote {output.folder / JSON_NAME} and {output.folder / PLOT_NAME}")
    if arguments.markdown is not None:
        print(f"wrote the tables into {write_markdown_page(tables, Path(arguments.markdown))}")
    return 0


def _command_sweep(arguments: argparse.Namespace, control: RunControl) -> int:
    """``roverarm-drake sweep``: SIGINT or SIGTERM stops it at once; every stored row stays."""
    try:
        with stop_on_signals(control, raise_at_once=True):
            return run_sweep_command(arguments)
    except Interrupted:
        _warn(f"sweep {control.stop_reason}: the stored runs stay; the same command resumes")
        return INTERRUPTED_EXIT_STATUS


def _warn_progress(message: str) -> None:
    print(message, file=sys.stderr, flush=True)


class _OneLineParser(argparse.ArgumentParser):
    """An argument parser whose usage errors are one line (exit status 2), pointing at ``--help``."""

    def error(self, message: str) -> typing.NoReturn:
        self.exit(2, f"{self.prog}: error: {one_line(message, 300)} (see {self.prog} --help)\n")


def make_parser() -> argparse.ArgumentParser:
    """The argument parser of ``roverarm-drake``."""
    parser = _OneLineParser(
        prog="roverarm-drake", description="Configuration control of rover-mounted manipulators on Drake."
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {roverarm_drake.__version__}")
    commands = parser.add_subparsers(dest="command", required=True)
    sim = commands.add_parser("simulate", help="simulate a scenario and write its outputs")
    sim.add_argument(
        "scenario", help=f"a scenario YAML file, or a built-in name ({', '.join(builtin_scenario_names())})"
    )
    sim.add_argument("--out", required=True, help="output folder (created if missing; run.json lists the set)")
    sim.add_argument(
        "--plant", choices=sorted(PLANTS), help="which plant to drive; default: the scenario's plant (kinematic)"
    )
    sim.add_argument("--duration", type=float, help="simulated time (s); default: the scenario's")
    sim.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    sim.add_argument(
        "--html", metavar="FILE", help="record the run in Meshcat into a self-contained HTML animation (multibody)"
    )
    sim.add_argument(
        "--progress-after",
        type=float,
        default=PROGRESS_AFTER,
        metavar="S",
        help=f"report progress on stderr once the run takes this many wall-clock seconds (default {PROGRESS_AFTER:g})",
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
    bench.add_argument(
        "--markdown",
        metavar="PAGE",
        help="also write the tables into the 'bench' generated block of PAGE (docs/performance.md)",
    )
    bench.set_defaults(run=_command_bench)
    add_sweep_parser(commands).set_defaults(run=_command_sweep)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit status.

    0: success; 1: a run that is not a success (its outputs are written); 2: bad input or an
    output that cannot be written (one line on stderr, nothing written); 130: stopped by
    SIGINT or SIGTERM (what was computed is written, marked interrupted).
    """
    _SAID.clear()
    arguments = make_parser().parse_args(argv)
    progress_after = getattr(arguments, "progress_after", PROGRESS_AFTER)
    if not (math.isfinite(progress_after) and progress_after >= 0):
        print(
            f"roverarm-drake: error: --progress-after: must be a finite number >= 0 s, got {progress_after}",
            file=sys.stderr,
        )
        return 2
    control = RunControl(progress_after=progress_after)
    try:
        with stop_on_signals(control):
            return arguments.run(arguments, control)
    except (ScenarioError, UsageError, OutputError) as error:
        print(f"roverarm-drake: error: {one_line(error, 400)}", file=sys.stderr)
        return 2
    except OSError as error:
        where = f" {shown(str(error.filename))}" if error.filename is not None else ""
        print(f"roverarm-drake: error: cannot write{where}: {error.strerror or error}", file=sys.stderr)
        return 2
    except Interrupted:
        print(f"roverarm-drake: {control.stop_reason}; nothing written", file=sys.stderr)
        return INTERRUPTED_EXIT_STATUS


if __name__ == "__main__":
    sys.exit(main())
